/* GET /jobs/{id}/plots/{series}.svg|.png: the stored result drawn as a
 * chart, so curl users, reports and the page see the same picture. This is
 * presentation only: axes, ticks, paths and labels over numbers the engine
 * already put in the result (series points, sweep points, fit parameters).
 * SVG is written here as text (labels stay <text>, so they can be searched
 * and checked); PNG is that same SVG rendered by librsvg onto a cairo image
 * surface, so the two never differ.
 *
 * Plot names: any series of the result; for a sweep, "sweep" (and the
 * sweep's metric, e.g. "efficiency", when no series has that name). A series
 * NAME_model, when present, is drawn dashed over NAME; an interface series
 * with an exponential fit in the summary gets the fitted curve. Query:
 * width, height (pixels), compare=ID,ID (overlay the same plot of other jobs). */
#include <ctype.h>
#include <librsvg/rsvg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "routes_ui.h"
#include "util.h"

#define MAX_LAYERS 16
#define MAX_COMPARE 8
#define LEGEND_ROW 15 /* pixels per legend row */

typedef enum { LAYER_LINE, LAYER_DASHED, LAYER_POINTS } layer_kind;

typedef struct {
  char label[160];
  char job[32];
  layer_kind kind;
  int n;
  double *x, *y, *err; /* err may be NULL */
  /* a sweep's own markers: its optimum point and its core onset */
  bool has_opt, has_core;
  double opt_x, opt_y, core_x;
} layer;

typedef struct {
  char title[200], xlabel[160], ylabel[160];
  layer L[MAX_LAYERS];
  int nl;
} plot;

static const char *const palette[] = {"#1f6fb2", "#d1495b", "#2a9d57", "#8e5bb5",
                                      "#e07b00", "#00838f", "#6d6d6d", "#b8860b"};

static void plot_free(plot *p) {
  for (int i = 0; i < p->nl; i++) {
    free(p->L[i].x);
    free(p->L[i].y);
    free(p->L[i].err);
  }
  p->nl = 0;
}

static layer *add_layer(plot *p, const char *label, const char *job, layer_kind k, int n,
                        bool with_err) {
  if (p->nl == MAX_LAYERS || n <= 0) return NULL;
  layer *l = &p->L[p->nl];
  memset(l, 0, sizeof *l);
  l->x = calloc((size_t)n, sizeof *l->x);
  l->y = calloc((size_t)n, sizeof *l->y);
  l->err = with_err ? calloc((size_t)n, sizeof *l->err) : NULL;
  if (!l->x || !l->y || (with_err && !l->err)) {
    free(l->x);
    free(l->y);
    free(l->err);
    return NULL;
  }
  snprintf(l->label, sizeof l->label, "%s", label);
  snprintf(l->job, sizeof l->job, "%s", job);
  l->kind = k;
  p->nl++;
  return l;
}

static double num_at(const cJSON *o, const char *key) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

static const char *str_at(const cJSON *o, const char *key) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  return cJSON_IsString(v) ? v->valuestring : NULL;
}

/* Series points [[x, y], ...] as a layer (non-finite points left out). */
static layer *series_layer(plot *p, const cJSON *s, const char *label, const char *job,
                           layer_kind k) {
  const cJSON *pts = cJSON_GetObjectItemCaseSensitive(s, "points");
  layer *l = add_layer(p, label, job, k, cJSON_GetArraySize(pts), false);
  if (!l) return NULL;
  const cJSON *pt;
  cJSON_ArrayForEach(pt, pts) {
    const cJSON *x = cJSON_GetArrayItem(pt, 0), *y = cJSON_GetArrayItem(pt, 1);
    if (!cJSON_IsNumber(x) || !cJSON_IsNumber(y) || !isfinite(x->valuedouble) ||
        !isfinite(y->valuedouble))
      continue;
    l->x[l->n] = x->valuedouble;
    l->y[l->n] = y->valuedouble;
    l->n++;
  }
  return l;
}

/* The fitted I(n) = i_inf - (i_inf - i0) exp(-k n) of the geometric engine,
 * sampled over the series' own x range (the parameters are the engine's). */
static void fit_layer(plot *p, const cJSON *summary, const layer *data, const char *job) {
  const cJSON *fit = cJSON_GetObjectItemCaseSensitive(summary, "fit");
  const char *model = str_at(fit, "model");
  double k = num_at(fit, "k"), inf = num_at(fit, "i_inf"), i0 = num_at(fit, "i0");
  if (!model || !strstr(model, "exp(-k n)") || !isfinite(k) || !isfinite(inf) ||
      !isfinite(i0) || !data || data->n < 2)
    return;
  char label[160];
  snprintf(label, sizeof label, "fit: k = %.3g per rev (r\xc2\xb2 = %.3f)", k, num_at(fit, "r2"));
  const int n = 120;
  layer *l = add_layer(p, label, job, LAYER_DASHED, n, false);
  if (!l) return;
  double a = data->x[0], b = data->x[data->n - 1];
  for (int i = 0; i < n; i++) {
    double x = a + (b - a) * i / (n - 1);
    l->x[i] = x;
    l->y[i] = inf - (inf - i0) * exp(-k * x);
  }
  l->n = n;
}

static void label_of(const cJSON *doc, const char *id, char *out, size_t cap) {
  const char *lab = str_at(doc, "label");
  snprintf(out, cap, "%s", lab && lab[0] ? lab : id);
}

/* Adds the plot `name` of one job's result; the first job also sets the
 * titles and markers. Returns false when the job has no such plot. */
static bool add_job(plot *p, const cJSON *doc, const cJSON *series, const char *id,
                    const char *name, bool first) {
  char who[160];
  label_of(doc, id, who, sizeof who);
  const cJSON *s = cJSON_GetObjectItemCaseSensitive(series, name);
  const cJSON *sw = cJSON_GetObjectItemCaseSensitive(doc, "sweep");
  const char *metric = str_at(sw, "metric");
  if (cJSON_IsObject(s)) {
    const char *xl = str_at(s, "x"), *yl = str_at(s, "y");
    if (first) {
      snprintf(p->title, sizeof p->title, "%s \xe2\x80\x94 %s", name, who);
      snprintf(p->xlabel, sizeof p->xlabel, "%s", xl ? xl : "x");
      if (yl && strcmp(yl, name) != 0 && strlen(yl) > 4)
        snprintf(p->ylabel, sizeof p->ylabel, "%s", yl);
      else if (yl && strcmp(yl, name) != 0)
        snprintf(p->ylabel, sizeof p->ylabel, "%s (%s)", name, yl);
      else
        snprintf(p->ylabel, sizeof p->ylabel, "%s", name);
    }
    layer *d = series_layer(p, s, who, id, LAYER_LINE);
    char mname[128];
    snprintf(mname, sizeof mname, "%s_model", name);
    const cJSON *m = cJSON_GetObjectItemCaseSensitive(series, mname);
    if (cJSON_IsObject(m)) {
      char ml[200];
      const char *what = str_at(m, "model") ? str_at(m, "model") : str_at(m, "y");
      snprintf(ml, sizeof ml, "model: %s", what ? what : "analytic");
      series_layer(p, m, ml, id, LAYER_DASHED);
    }
    if (strncmp(name, "interface", 9) == 0)
      fit_layer(p, cJSON_GetObjectItemCaseSensitive(doc, "summary"), d, id);
    return true;
  }
  if (!cJSON_IsObject(sw) || !(strcmp(name, "sweep") == 0 || (metric && strcmp(name, metric) == 0)))
    return false;
  const char *param = str_at(sw, "parameter");
  if (!metric) metric = "efficiency";
  if (first) {
    snprintf(p->title, sizeof p->title, "%s against %s \xe2\x80\x94 %s", metric,
             param ? param : "value", who);
    snprintf(p->xlabel, sizeof p->xlabel, "%s", param ? param : "value");
    snprintf(p->ylabel, sizeof p->ylabel, "%s", metric);
  }
  const cJSON *pts = cJSON_GetObjectItemCaseSensitive(sw, "points");
  layer *l = add_layer(p, who, id, LAYER_POINTS, cJSON_GetArraySize(pts), true);
  if (!l) return true;
  const cJSON *pt;
  cJSON_ArrayForEach(pt, pts) {
    double x = num_at(pt, "value");
    double y = num_at(cJSON_GetObjectItemCaseSensitive(pt, "summary"), metric);
    double e = num_at(cJSON_GetObjectItemCaseSensitive(pt, "error"), "estimate");
    if (!isfinite(x) || !isfinite(y)) continue;
    l->x[l->n] = x;
    l->y[l->n] = y;
    l->err[l->n] = isfinite(e) ? e : 0;
    l->n++;
  }
  const cJSON *opt = cJSON_GetObjectItemCaseSensitive(sw, "optimum");
  l->opt_x = num_at(opt, "value");
  l->opt_y = num_at(opt, metric);
  l->has_opt = isfinite(l->opt_x) && isfinite(l->opt_y);
  l->core_x = num_at(sw, "core_onset");
  /* The onset is a fill level: only meaningful on a fill-level axis. */
  l->has_core = isfinite(l->core_x) && param && strncmp(param, "fill.", 5) == 0;
  return true;
}

/* ---- SVG ------------------------------------------------------------------ */

static void esc(srv_buf *b, const char *s) {
  for (; *s; s++) {
    switch (*s) {
    case '&': srv_buf_printf(b, "&amp;"); break;
    case '<': srv_buf_printf(b, "&lt;"); break;
    case '>': srv_buf_printf(b, "&gt;"); break;
    case '"': srv_buf_printf(b, "&quot;"); break;
    default:
      if ((unsigned char)*s >= 0x20 || *s == '\t') srv_buf_add(b, s, 1);
    }
  }
}

/* A tick step of 1, 2 or 5 times a power of ten, about `want` ticks. */
static double nice_step(double range, int want) {
  double raw = range / want, p = pow(10, floor(log10(raw))), f = raw / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

static void tick_text(char *out, size_t cap, double v, double step) {
  if (fabs(v) < step * 1e-9) v = 0;
  snprintf(out, cap, "%.4g", v);
}

typedef struct {
  double x0, x1, y0, y1; /* data range */
  double L, R, T, B;     /* plot area in pixels */
} frame;

static double px(const frame *f, double x) { return f->L + (x - f->x0) / (f->x1 - f->x0) * (f->R - f->L); }
static double py(const frame *f, double y) { return f->B - (y - f->y0) / (f->y1 - f->y0) * (f->B - f->T); }

static void ranges(const plot *p, frame *f) {
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (int i = 0; i < p->nl; i++)
    for (int k = 0; k < p->L[i].n; k++) {
      double e = p->L[i].err ? p->L[i].err[k] : 0;
      x0 = fmin(x0, p->L[i].x[k]);
      x1 = fmax(x1, p->L[i].x[k]);
      y0 = fmin(y0, p->L[i].y[k] - e);
      y1 = fmax(y1, p->L[i].y[k] + e);
    }
  for (int i = 0; i < p->nl; i++)
    if (p->L[i].has_core) {
      x0 = fmin(x0, p->L[i].core_x);
      x1 = fmax(x1, p->L[i].core_x);
    }
  if (!isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 - x0 < 1e-12 * fmax(1, fabs(x0))) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 < 1e-12 * fmax(1, fabs(y0))) y0 -= 0.5, y1 += 0.5;
  double dx = 0.03 * (x1 - x0), dy = 0.06 * (y1 - y0);
  f->x0 = x0 - dx;
  f->x1 = x1 + dx;
  f->y0 = y0 - dy;
  f->y1 = y1 + dy;
}

static void svg_axes(srv_buf *b, const plot *p, const frame *f, int W) {
  srv_buf_printf(b, "<g class=\"axes\" stroke=\"#333\" stroke-width=\"1\" fill=\"none\">"
                    "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\"/></g>\n",
                 f->L, f->T, f->R - f->L, f->B - f->T);
  double sx = nice_step(f->x1 - f->x0, W >= 480 ? 6 : 4), sy = nice_step(f->y1 - f->y0, 5);
  char t[40];
  srv_buf_printf(b, "<g class=\"ticks x\" font-size=\"11\" text-anchor=\"middle\" fill=\"#333\">");
  for (double v = ceil(f->x0 / sx) * sx; v <= f->x1 + 1e-9 * sx; v += sx) {
    double X = px(f, v);
    tick_text(t, sizeof t, v, sx);
    srv_buf_printf(b, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#333\"/>"
                      "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#e5e5e5\"/>"
                      "<text x=\"%.1f\" y=\"%.1f\">%s</text>",
                   X, f->B, X, f->B + 5, X, f->T, X, f->B - 0.5, X, f->B + 18, t);
  }
  srv_buf_printf(b, "</g>\n<g class=\"ticks y\" font-size=\"11\" text-anchor=\"end\" fill=\"#333\">");
  for (double v = ceil(f->y0 / sy) * sy; v <= f->y1 + 1e-9 * sy; v += sy) {
    double Y = py(f, v);
    tick_text(t, sizeof t, v, sy);
    srv_buf_printf(b, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#333\"/>"
                      "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#e5e5e5\"/>"
                      "<text x=\"%.1f\" y=\"%.1f\">%s</text>",
                   f->L - 5, Y, f->L, Y, f->L + 0.5, Y, f->R, Y, f->L - 8, Y + 4, t);
  }
  srv_buf_printf(b, "</g>\n<text class=\"xlabel\" x=\"%.1f\" y=\"%d\" text-anchor=\"middle\" "
                    "font-size=\"13\">",
                 (f->L + f->R) / 2, (int)(f->B + 36));
  esc(b, p->xlabel);
  srv_buf_printf(b, "</text>\n<text class=\"ylabel\" transform=\"translate(16 %.1f) rotate(-90)\" "
                    "text-anchor=\"middle\" font-size=\"13\">",
                 (f->T + f->B) / 2);
  esc(b, p->ylabel);
  srv_buf_printf(b, "</text>\n<text class=\"title\" x=\"%.1f\" y=\"20\" text-anchor=\"middle\" "
                    "font-size=\"14\" font-weight=\"bold\">",
                 (f->L + f->R) / 2);
  esc(b, p->title);
  srv_buf_printf(b, "</text>\n");

}

/* Colour of layer i: its job's; a model or fit of a one-job plot is drawn
 * near-black so it stands apart from the data. */
static const char *layer_colour(const plot *p, int i, int job_no) {
  bool one_job = true;
  for (int j = 1; j < p->nl; j++) one_job &= strcmp(p->L[j].job, p->L[0].job) == 0;
  return one_job && p->L[i].kind == LAYER_DASHED ? "#222" : palette[job_no % 8];
}

static void svg_layers(srv_buf *b, const plot *p, const frame *f) {
  int job_no = -1;
  const char *last_job = "";
  for (int i = 0; i < p->nl; i++) {
    const layer *l = &p->L[i];
    if (strcmp(l->job, last_job) != 0) job_no++, last_job = l->job;
    const char *col = layer_colour(p, i, job_no);
    srv_buf_printf(b, "<g class=\"series %s\" data-job=\"", l->kind == LAYER_DASHED ? "model" : "data");
    esc(b, l->job);
    srv_buf_printf(b, "\" data-points=\"%d\">", l->n);
    if (l->kind == LAYER_POINTS) {
      for (int k = 0; k < l->n; k++) {
        double X = px(f, l->x[k]), Y = py(f, l->y[k]);
        if (l->err && l->err[k] > 0)
          srv_buf_printf(b, "<line class=\"errorbar\" x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" "
                            "y2=\"%.2f\" stroke=\"%s\" stroke-width=\"1\"/>",
                         X, py(f, l->y[k] - l->err[k]), X, py(f, l->y[k] + l->err[k]), col);
        srv_buf_printf(b, "<circle class=\"point\" cx=\"%.2f\" cy=\"%.2f\" r=\"3.5\" fill=\"%s\">"
                          "<title>%.4g, %.4g</title></circle>",
                       X, Y, col, l->x[k], l->y[k]);
      }
      /* a thin line through the points, in x order as stored */
      srv_buf_printf(b, "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"1\" "
                        "stroke-opacity=\"0.5\" points=\"",
                     col);
      for (int k = 0; k < l->n; k++) srv_buf_printf(b, "%.2f,%.2f ", px(f, l->x[k]), py(f, l->y[k]));
      srv_buf_printf(b, "\"/>");
    } else if (l->n > 0) {
      srv_buf_printf(b, "<path fill=\"none\" stroke=\"%s\" stroke-width=\"%s\"%s d=\"", col,
                     l->kind == LAYER_DASHED ? "2" : "1.5",
                     l->kind == LAYER_DASHED ? " stroke-dasharray=\"6 4\"" : "");
      for (int k = 0; k < l->n; k++)
        srv_buf_printf(b, "%c%.2f %.2f", k ? 'L' : 'M', px(f, l->x[k]), py(f, l->y[k]));
      srv_buf_printf(b, "\"/>");
    }
    srv_buf_printf(b, "</g>\n");
  }
}

/* Each sweep's optimum (a diamond) and core onset (a dashed vertical line),
 * in the colour of its job; labels are staggered so two jobs stay legible. */
static void svg_markers(srv_buf *b, const plot *p, const frame *f) {
  int job_no = -1, k = 0;
  const char *last_job = "";
  for (int i = 0; i < p->nl; i++) {
    const layer *l = &p->L[i];
    if (strcmp(l->job, last_job) != 0) job_no++, last_job = l->job;
    if (!l->has_opt && !l->has_core) continue;
    const char *col = job_no == 0 ? "#c00" : palette[job_no % 8];
    if (l->has_core) {
      double X = px(f, l->core_x);
      srv_buf_printf(b, "<g class=\"marker core-onset\"><line x1=\"%.2f\" y1=\"%.1f\" x2=\"%.2f\" "
                        "y2=\"%.1f\" stroke=\"%s\" stroke-width=\"1.5\" stroke-dasharray=\"4 3\"/>"
                        "<text x=\"%.2f\" y=\"%.1f\" font-size=\"11\" fill=\"%s\">core onset %.3g"
                        "</text></g>\n",
                     X, f->T, X, f->B, job_no == 0 ? "#8a5a00" : col, X + 4, f->T + 14 + 14 * k,
                     job_no == 0 ? "#8a5a00" : col, l->core_x);
    }
    if (l->has_opt) {
      double X = px(f, l->opt_x), Y = py(f, l->opt_y);
      srv_buf_printf(b, "<g class=\"marker optimum\"><path d=\"M%.2f %.2fl7 7l-7 7l-7 -7z\" "
                        "fill=\"none\" stroke=\"%s\" stroke-width=\"2\"/><text x=\"%.2f\" y=\"%.2f\" "
                        "font-size=\"11\" fill=\"%s\">optimum %.3g</text></g>\n",
                     X, Y - 7, col, X + 10, Y - 10 - 13 * k, col, l->opt_x);
    }
    k++;
  }
}

/* The legend goes under the x label, one row per layer, so it never hides
 * a curve. */
static void svg_legend(srv_buf *b, const plot *p, const frame *f, int H) {
  srv_buf_printf(b, "<g class=\"legend\" font-size=\"11\">");
  int job_no = -1;
  const char *last_job = "";
  for (int i = 0; i < p->nl; i++) {
    const layer *l = &p->L[i];
    if (strcmp(l->job, last_job) != 0) job_no++, last_job = l->job;
    double y = H - 8 - LEGEND_ROW * (p->nl - 1 - i);
    srv_buf_printf(b, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" "
                      "stroke-width=\"2\"%s/><text x=\"%.1f\" y=\"%.1f\">",
                   f->L, y - 4, f->L + 24, y - 4, layer_colour(p, i, job_no),
                   l->kind == LAYER_DASHED ? " stroke-dasharray=\"6 4\"" : "", f->L + 30, y);
    char s[100];
    snprintf(s, sizeof s, "%s", l->label);
    esc(b, s);
    srv_buf_printf(b, "</text>");
  }
  srv_buf_printf(b, "</g>\n");
}

static char *render_svg(const plot *p, int W, int H, size_t *len) {
  srv_buf b = {.limit = 64u << 20};
  double legend = LEGEND_ROW * p->nl + 4;
  frame f = {.L = 70, .R = W - 20, .T = 32, .B = H - 46 - legend};
  if (f.B - f.T < 60) f.B = f.T + 60; /* tiny sizes: the legend may be cut */
  ranges(p, &f);
  srv_buf_printf(&b, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
                     "width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\" font-family=\"DejaVu Sans, "
                     "Helvetica, Arial, sans-serif\" role=\"img\">\n<title>",
                 W, H, W, H);
  esc(&b, p->title);
  srv_buf_printf(&b, "</title>\n<rect width=\"100%%\" height=\"100%%\" fill=\"#fff\"/>\n");
  svg_axes(&b, p, &f, W);
  srv_buf_printf(&b, "<svg x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" viewBox=\"%.1f %.1f %.1f %.1f\" "
                     "overflow=\"hidden\">\n",
                 f.L, f.T, f.R - f.L, f.B - f.T, f.L, f.T, f.R - f.L, f.B - f.T);
  svg_layers(&b, p, &f);
  srv_buf_printf(&b, "</svg>\n");
  svg_markers(&b, p, &f);
  svg_legend(&b, p, &f, H);
  srv_buf_printf(&b, "</svg>\n");
  if (b.failed) {
    srv_buf_free(&b);
    return NULL;
  }
  *len = b.len;
  return b.p;
}

/* ---- PNG (librsvg + cairo) ------------------------------------------------- */

static cairo_status_t png_sink(void *user, const unsigned char *data, unsigned int n) {
  return srv_buf_add(user, data, n) ? CAIRO_STATUS_SUCCESS : CAIRO_STATUS_WRITE_ERROR;
}

static char *svg_to_png(const char *svg, size_t len, int W, int H, size_t *out_len) {
  GError *gerr = NULL;
  RsvgHandle *h = rsvg_handle_new_from_data((const guint8 *)svg, len, &gerr);
  if (!h) {
    if (gerr) g_error_free(gerr);
    return NULL;
  }
  cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, W, H);
  cairo_t *cr = cairo_create(surf);
  RsvgRectangle vp = {0, 0, W, H};
  srv_buf b = {.limit = 64u << 20};
  bool ok = rsvg_handle_render_document(h, cr, &vp, &gerr);
  cairo_destroy(cr);
  if (ok) ok = cairo_surface_write_to_png_stream(surf, png_sink, &b) == CAIRO_STATUS_SUCCESS;
  cairo_surface_destroy(surf);
  g_object_unref(h);
  if (gerr) g_error_free(gerr);
  if (!ok || b.failed) {
    srv_buf_free(&b);
    return NULL;
  }
  *out_len = b.len;
  return b.p;
}

/* ---- the route ----------------------------------------------------------------- */

/* Loads a successful job's result; answers 404/409 itself otherwise. */
static cJSON *load_job(srv_req *rq, srv_resp *rs, const char *id, cJSON **series) {
  int64_t seq = 0;
  char state[16];
  cJSON *info = srv_job_status(rq->app->store, id, &seq, state);
  if (!info) {
    srv_resp_problem(rs, 404, "not-found", "Unknown job", "there is no job '%s'", id);
    return NULL;
  }
  cJSON_Delete(info);
  if (strcmp(state, "successful") != 0) {
    srv_resp_problem(rs, 409, "not-finished", "Results not ready",
                     "job %s is %s; its plots exist once it is successful", id, state);
    return NULL;
  }
  cJSON *doc = srv_store_result(rq->app->store, seq, series);
  if (!doc) srv_resp_problem(rs, 404, "no-results", "No results", "job %s has no results", id);
  return doc;
}

static bool size_param(srv_req *rq, srv_resp *rs, const char *key, long lo, long hi, long *v) {
  const char *s = srv_req_query(rq, key);
  if (!s) return true;
  if (!srv_parse_long(s, v) || *v < lo || *v > hi) {
    srv_resp_problem(rs, 400, "bad-parameter", "Invalid query parameter",
                     "%s: expected a whole number of pixels from %ld to %ld", key, lo, hi);
    return false;
  }
  return true;
}

void srv_route_job_plot(srv_req *rq, srv_resp *rs) {
  const char *seg = rq->seg[3];
  const char *dot = strrchr(seg, '.');
  bool png = dot && strcmp(dot, ".png") == 0;
  if (!dot || !(png || strcmp(dot, ".svg") == 0) || dot == seg || dot - seg > 100) {
    srv_resp_problem(rs, 404, "not-found", "Unknown plot",
                     "plots are /jobs/%s/plots/{series}.svg or .png", rq->seg[1]);
    return;
  }
  char name[128];
  snprintf(name, sizeof name, "%.*s", (int)(dot - seg), seg);
  long W = 720, H = 440;
  if (!size_param(rq, rs, "width", 240, 2400, &W) || !size_param(rq, rs, "height", 160, 1600, &H))
    return;
  plot *p = calloc(1, sizeof *p);
  if (!p) {
    srv_resp_problem(rs, 503, "internal", "Out of memory", "the plot could not be drawn");
    return;
  }
  cJSON *series = NULL;
  cJSON *doc = load_job(rq, rs, rq->seg[1], &series);
  bool ok = doc && add_job(p, doc, series, rq->seg[1], name, true);
  if (doc && !ok)
    srv_resp_problem(rs, 404, "not-found", "Unknown plot",
                     "job %s has no series or sweep '%s'; see its results", rq->seg[1], name);
  cJSON_Delete(doc);
  cJSON_Delete(series);
  /* compare=ID,ID: the same plot of other jobs overlaid. */
  const char *cmp = srv_req_query(rq, "compare");
  char ids[MAX_COMPARE * 40];
  snprintf(ids, sizeof ids, "%s", cmp ? cmp : "");
  int nc = 0;
  for (char *save = NULL, *id = strtok_r(ids, ",", &save); ok && id;
       id = strtok_r(NULL, ",", &save)) {
    if (++nc > MAX_COMPARE) {
      srv_resp_problem(rs, 400, "bad-parameter", "Invalid query parameter",
                       "compare: at most %d jobs", MAX_COMPARE);
      ok = false;
      break;
    }
    doc = load_job(rq, rs, id, &series);
    ok = doc != NULL;
    if (ok && !add_job(p, doc, series, id, name, false)) {
      srv_resp_problem(rs, 404, "not-found", "Unknown plot",
                       "compare: job %s has no series or sweep '%s'", id, name);
      ok = false;
    }
    cJSON_Delete(doc);
    cJSON_Delete(series);
  }
  size_t len = 0;
  char *svg = ok ? render_svg(p, (int)W, (int)H, &len) : NULL;
  plot_free(p);
  free(p);
  if (!ok) return;
  if (!svg) {
    srv_resp_problem(rs, 503, "internal", "Out of memory", "the plot could not be drawn");
    return;
  }
  if (!png) {
    srv_resp_bytes(rs, 200, "image/svg+xml", svg, len);
    return;
  }
  size_t plen = 0;
  char *img = svg_to_png(svg, len, (int)W, (int)H, &plen);
  free(svg);
  if (!img) {
    srv_resp_problem(rs, 500, "internal", "Internal error", "the PNG could not be rendered");
    return;
  }
  srv_resp_bytes(rs, 200, "image/png", img, plen);
}
