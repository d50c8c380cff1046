/* The work-precision study: one scene run at a ladder of resolutions (the
 * engine's own knob), each rung's metric, its error and its wall time, and
 * the cheapest rung meeting a target error with its predicted cost.
 *
 * Error. With an order p (the engine's default when known, the body's
 * "order", or "observed": estimated from the three finest rungs when their
 * differences shrink consistently) the reference is the Richardson
 * extrapolation of the two finest rungs, m_ext = m_n + (m_n - m_n-1) /
 * (r^p - 1) with r the ratio of their step sizes h = 1/resolution (or the
 * value itself for a step-like knob such as dt); each rung's error is
 * |m_i - m_ext|. Without an order it is |m_i - m_n| (the finest as
 * reference), the finest's own error then bounded by its distance to the
 * next coarser rung. The result says which.
 *
 * Defaults per engine (the knob, its ladder, the order): geometric
 * resolution.cells 64..512 (order observed: the grid's error in the
 * efficiency has no derived order); drum3d resolution.particles 12 500 ..
 * 200 000 (order 0.5 in 1/N: a sampling error; the estimate is then the
 * sampling scatter's, not a bias); dem dem.contact_steps 8..64 (order 2:
 * velocity Verlet is second order in the step). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "study_impl.h"
#include "tumbler/image.h"

#define WP_MAX 16

typedef struct {
  char pointer[128];
  const char *param, *metric;
  double values[WP_MAX];
  int n;
  double order; /* NAN: none; < 0: observed */
  bool step_like; /* the knob is a step (h = value), else a count (h = 1/value) */
  double target;
  char order_src[64];
} wp_data;

static const struct {
  const char *engine, *param;
  double values[5];
  int n;
  double order; /* -1 observed, NAN none */
  const char *why;
} k_defaults[] = {
    {"geometric", "resolution.cells", {64, 128, 256, 512}, 4, -1,
     "observed (no derived order for the grid's error in the metric)"},
    {"drum3d", "resolution.particles", {12500, 50000, 200000}, 3, 0.5,
     "0.5 in 1/particles: a sampling error (N^-1/2)"},
    {"dem", "dem.contact_steps", {8, 16, 32, 64}, 4, 2,
     "2 in the step (velocity Verlet)"},
};

static tm_status wp_read(const cJSON *body, wp_data *d, tm_errors *errs) {
  tm_errors local = {0};
  tm_errors *e = errs ? errs : &local;
  size_t before = e->count;
  memset(d, 0, sizeof *d);
  static const char *const ok[] = {"study", "label", "scene", "parameter", "values", "metric",
                                   "order", "target_error", NULL};
  study_known_fields(body, ok, "a work_precision study", e);
  const char *engine = tm_json_str(body, "/scene/engine", "", NULL);
  int def = -1;
  for (size_t i = 0; i < sizeof k_defaults / sizeof k_defaults[0]; i++)
    if (strcmp(engine, k_defaults[i].engine) == 0) def = (int)i;
  d->param = tm_json_str(body, "/parameter", def >= 0 ? k_defaults[def].param : NULL, e);
  if (!d->param)
    tm_errors_add(e, "/parameter", "is required for engine \"%.40s\" (no default ladder): the "
                  "dotted path of its resolution knob", engine);
  else if (!study_dotted_to_pointer(d->param, d->pointer, sizeof d->pointer))
    tm_errors_add(e, "/parameter", "must be a dotted path such as \"resolution.cells\"");
  bool is_default = def >= 0 && d->param && strcmp(d->param, k_defaults[def].param) == 0;
  d->metric = tm_json_str(body, "/metric", "efficiency", e);
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(body, "values");
  if (v) {
    int n = cJSON_IsArray(v) ? cJSON_GetArraySize(v) : -1;
    if (n < 2 || n > WP_MAX) {
      tm_errors_add(e, "/values", "must be 2 to %d positive numbers, coarse to fine", WP_MAX);
    } else {
      for (int i = 0; i < n; i++) {
        const cJSON *x = cJSON_GetArrayItem(v, i);
        if (!cJSON_IsNumber(x) || !(x->valuedouble > 0)) {
          char p[32];
          snprintf(p, sizeof p, "/values/%d", i);
          tm_errors_add(e, p, "must be a positive number");
        } else {
          d->values[i] = x->valuedouble;
        }
      }
      d->n = n;
    }
  } else if (is_default) {
    d->n = k_defaults[def].n;
    memcpy(d->values, k_defaults[def].values, sizeof k_defaults[def].values);
  } else if (d->param) {
    tm_errors_add(e, "/values", "is required for this parameter: the ladder, coarse to fine");
  }
  /* A step (dt) shrinks with resolution, a count (cells) grows. */
  d->step_like = d->param && strstr(d->param, "dt") != NULL;
  const cJSON *o = cJSON_GetObjectItemCaseSensitive(body, "order");
  if (o) {
    if (cJSON_IsString(o) && strcmp(o->valuestring, "observed") == 0) {
      d->order = -1;
      snprintf(d->order_src, sizeof d->order_src, "observed (requested)");
    } else if (cJSON_IsString(o) && strcmp(o->valuestring, "none") == 0) {
      d->order = NAN;
      snprintf(d->order_src, sizeof d->order_src, "none (requested)");
    } else if (cJSON_IsNumber(o) && o->valuedouble > 0 && o->valuedouble <= 8) {
      d->order = o->valuedouble;
      snprintf(d->order_src, sizeof d->order_src, "%g (given in the request)", d->order);
    } else {
      tm_errors_add(e, "/order", "must be a number in (0, 8], \"observed\" or \"none\"");
    }
  } else if (is_default) {
    d->order = k_defaults[def].order;
    snprintf(d->order_src, sizeof d->order_src, "%.63s", k_defaults[def].why);
  } else {
    d->order = -1;
    snprintf(d->order_src, sizeof d->order_src, "observed (no known order for this knob)");
  }
  d->target = tm_json_num_range(body, "/target_error", 0.01, 0, true, INFINITY, false, e);
  tm_status st = e->count > before ? TM_EINVAL : TM_OK;
  tm_errors_free(&local);
  return st;
}

static tm_status wp_check(const cJSON *body, int *max_children, cJSON **proto,
                          tm_errors *errs) {
  wp_data d;
  tm_status st = wp_read(body, &d, errs);
  *max_children = d.n;
  *proto = NULL;
  if (st != TM_OK) return st;
  /* The finest rung is the dearest: it is the prototype; the coarsest must
   * be valid too. */
  const cJSON *scene = cJSON_GetObjectItemCaseSensitive(body, "scene");
  int fine = 0, coarse = 0;
  for (int i = 1; i < d.n; i++) {
    if (d.step_like ? d.values[i] < d.values[fine] : d.values[i] > d.values[fine]) fine = i;
    if (d.step_like ? d.values[i] > d.values[coarse] : d.values[i] < d.values[coarse]) coarse = i;
  }
  cJSON *c = study_scene_at(scene, d.pointer, d.values[coarse], 0);
  tm_errors ce = {0};
  if (!c || tm_scene_check(c, NULL, NULL, &ce) != TM_OK)
    for (size_t i = 0; i < ce.count; i++)
      tm_errors_add(errs, "/values", "at %s = %g: %s %s", d.param, d.values[coarse],
                    ce.items[i].pointer, ce.items[i].detail);
  tm_errors_free(&ce);
  cJSON_Delete(c);
  *proto = study_scene_at(scene, d.pointer, d.values[fine], 0);
  if (!*proto) return tm_errors_add(errs, "/parameter", "cannot be set in this scene");
  return errs->count ? TM_EINVAL : TM_OK;
}

static tm_status wp_create(tm_study *s, void **data, tm_errors *errs) {
  wp_data *d = calloc(1, sizeof *d);
  if (!d) return TM_ENOMEM;
  *data = d;
  return wp_read(study_body(s), d, errs);
}

static tm_status wp_next(tm_study *s, void *data) {
  wp_data *d = data;
  if (tm_study_issued(s) > 0) return TM_OK;
  for (int i = 0; i < d->n; i++) {
    tm_status st = study_add(s, study_scene_at(study_base(s), d->pointer, d->values[i], 0));
    if (st != TM_OK) return st;
  }
  return TM_OK;
}

static int wp_expected(const tm_study *s, const void *data) {
  (void)s;
  return ((const wp_data *)data)->n;
}

/* ---- the plot: error against wall time, log-log, SVG and PNG ------------ */

typedef struct {
  double x0, x1, y0, y1; /* log10 ranges */
} axes;

static axes plot_axes(const double *t, const double *err, int n) {
  axes a = {INFINITY, -INFINITY, INFINITY, -INFINITY};
  for (int i = 0; i < n; i++) {
    if (!(t[i] > 0) || !(err[i] > 0)) continue;
    a.x0 = fmin(a.x0, log10(t[i]));
    a.x1 = fmax(a.x1, log10(t[i]));
    a.y0 = fmin(a.y0, log10(err[i]));
    a.y1 = fmax(a.y1, log10(err[i]));
  }
  if (!(a.x1 > a.x0)) a.x0 -= 0.5, a.x1 += 0.5;
  if (!(a.y1 > a.y0)) a.y0 -= 0.5, a.y1 += 0.5;
  if (!isfinite(a.x0)) a = (axes){-3, 0, -4, 0};
  a.x0 = floor(a.x0), a.x1 = ceil(a.x1), a.y0 = floor(a.y0), a.y1 = ceil(a.y1);
  return a;
}

#define PW 480
#define PH 320
#define PM 50

static void to_px(const axes *a, double t, double e, double *px, double *py) {
  *px = PM + (log10(t) - a->x0) / (a->x1 - a->x0) * (PW - 2 * PM);
  *py = PH - PM - (log10(e) - a->y0) / (a->y1 - a->y0) * (PH - 2 * PM);
}

static char *plot_svg(const double *t, const double *err, const double *val, int n,
                      const char *metric, const char *param, double target) {
  axes a = plot_axes(t, err, n);
  size_t cap = 16384, k = 0;
  char *b = malloc(cap);
  if (!b) return NULL;
#define OUT(...) k += (size_t)snprintf(b + k, k < cap ? cap - k : 0, __VA_ARGS__)
  OUT("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
      "font-family=\"sans-serif\" font-size=\"11\">\n", PW, PH);
  OUT("<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n");
  OUT("<rect x=\"%d\" y=\"%d\" width=\"%d\" height=\"%d\" fill=\"none\" stroke=\"black\"/>\n",
      PM, PM, PW - 2 * PM, PH - 2 * PM);
  for (double x = a.x0; x <= a.x1 + 1e-9; x++)
    OUT("<text x=\"%.1f\" y=\"%d\" text-anchor=\"middle\">1e%.0f</text>\n",
        PM + (x - a.x0) / (a.x1 - a.x0) * (PW - 2 * PM), PH - PM + 15, x);
  for (double y = a.y0; y <= a.y1 + 1e-9; y++)
    OUT("<text x=\"%d\" y=\"%.1f\" text-anchor=\"end\">1e%.0f</text>\n", PM - 4,
        PH - PM - (y - a.y0) / (a.y1 - a.y0) * (PH - 2 * PM) + 4, y);
  OUT("<text x=\"%d\" y=\"%d\" text-anchor=\"middle\">wall seconds</text>\n", PW / 2, PH - 12);
  OUT("<text x=\"14\" y=\"%d\" transform=\"rotate(-90 14 %d)\" text-anchor=\"middle\">error "
      "of %.40s</text>\n", PH / 2, PH / 2, metric);
  OUT("<text x=\"%d\" y=\"30\" text-anchor=\"middle\">work-precision: %.40s</text>\n", PW / 2,
      param);
  if (target > 0 && log10(target) >= a.y0 && log10(target) <= a.y1) {
    double ty = PH - PM - (log10(target) - a.y0) / (a.y1 - a.y0) * (PH - 2 * PM);
    OUT("<line x1=\"%d\" y1=\"%.1f\" x2=\"%d\" y2=\"%.1f\" stroke=\"grey\" "
        "stroke-dasharray=\"4 3\"/>\n", PM, ty, PW - PM, ty);
  }
  OUT("<polyline fill=\"none\" stroke=\"#1f5fbf\" points=\"");
  for (int i = 0; i < n; i++) {
    if (!(t[i] > 0) || !(err[i] > 0)) continue;
    double px, py;
    to_px(&a, t[i], err[i], &px, &py);
    OUT("%.1f,%.1f ", px, py);
  }
  OUT("\"/>\n");
  for (int i = 0; i < n; i++) {
    if (!(t[i] > 0) || !(err[i] > 0)) continue;
    double px, py;
    to_px(&a, t[i], err[i], &px, &py);
    OUT("<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3.5\" fill=\"#1f5fbf\"/><text x=\"%.1f\" "
        "y=\"%.1f\">%g</text>\n", px, py, px + 5, py - 5, val[i]);
  }
  OUT("</svg>\n");
#undef OUT
  if (k >= cap) {
    free(b);
    return NULL;
  }
  return b;
}

static void px_set(uint8_t *img, int x, int y, uint8_t r, uint8_t g, uint8_t bl) {
  if (x < 0 || y < 0 || x >= PW || y >= PH) return;
  uint8_t *p = img + 3 * ((size_t)y * PW + (size_t)x);
  p[0] = r, p[1] = g, p[2] = bl;
}

static void px_line(uint8_t *img, double x0, double y0, double x1, double y1, uint8_t r,
                    uint8_t g, uint8_t b) {
  int n = (int)fmax(fabs(x1 - x0), fabs(y1 - y0)) + 1;
  for (int i = 0; i <= n; i++)
    px_set(img, (int)lround(x0 + (x1 - x0) * i / n), (int)lround(y0 + (y1 - y0) * i / n), r, g,
           b);
}

/* The same plot without text (axes box, decade ticks, the target line
 * dashed, the rungs): PNG for viewers that take no SVG. */
static tm_status plot_png(const double *t, const double *err, int n, double target,
                          unsigned char **out, size_t *size) {
  uint8_t *img = malloc((size_t)PW * PH * 3);
  if (!img) return TM_ENOMEM;
  memset(img, 255, (size_t)PW * PH * 3);
  axes a = plot_axes(t, err, n);
  px_line(img, PM, PM, PW - PM, PM, 0, 0, 0);
  px_line(img, PM, PH - PM, PW - PM, PH - PM, 0, 0, 0);
  px_line(img, PM, PM, PM, PH - PM, 0, 0, 0);
  px_line(img, PW - PM, PM, PW - PM, PH - PM, 0, 0, 0);
  for (double x = a.x0; x <= a.x1 + 1e-9; x++) {
    double px = PM + (x - a.x0) / (a.x1 - a.x0) * (PW - 2 * PM);
    px_line(img, px, PH - PM, px, PH - PM + 6, 0, 0, 0);
  }
  for (double y = a.y0; y <= a.y1 + 1e-9; y++) {
    double py = PH - PM - (y - a.y0) / (a.y1 - a.y0) * (PH - 2 * PM);
    px_line(img, PM - 6, py, PM, py, 0, 0, 0);
  }
  if (target > 0 && log10(target) >= a.y0 && log10(target) <= a.y1) {
    double ty = PH - PM - (log10(target) - a.y0) / (a.y1 - a.y0) * (PH - 2 * PM);
    for (int x = PM; x < PW - PM; x += 8) px_line(img, x, ty, x + 4, ty, 128, 128, 128);
  }
  double lx = NAN, ly = NAN;
  for (int i = 0; i < n; i++) {
    if (!(t[i] > 0) || !(err[i] > 0)) continue;
    double px, py;
    to_px(&a, t[i], err[i], &px, &py);
    if (isfinite(lx)) px_line(img, lx, ly, px, py, 31, 95, 191);
    for (int dy = -3; dy <= 3; dy++)
      for (int dx = -3; dx <= 3; dx++)
        if (dx * dx + dy * dy <= 10) px_set(img, (int)px + dx, (int)py + dy, 31, 95, 191);
    lx = px, ly = py;
  }
  tm_status st = tm_png_encode_rgb(img, PW, PH, out, size);
  free(img);
  return st;
}

static tm_status wp_finish(tm_study *s, void *data, tm_result *out, tm_errors *errs) {
  wp_data *d = data;
  int n = d->n;
  double y[WP_MAX], h[WP_MAX], wall[WP_MAX], err[WP_MAX];
  for (int i = 0; i < n; i++) {
    if (study_status(s, i) != TM_OK) {
      study_total_cost(s, out);
      tm_errors_add(errs, "", "work_precision: the run at %s = %g failed: %s", d->param,
                    d->values[i], study_message(s, i) ? study_message(s, i) : "");
      return study_status(s, i);
    }
    const cJSON *doc = study_doc(s, i);
    char ptr[96];
    snprintf(ptr, sizeof ptr, "/summary/%.80s", d->metric);
    y[i] = tm_json_num(doc, ptr, NAN, NULL);
    wall[i] = tm_json_num(doc, "/cost/wall_seconds", NAN, NULL);
    h[i] = d->step_like ? d->values[i] : 1 / d->values[i];
    if (isnan(y[i])) {
      study_total_cost(s, out);
      return tm_errors_add(errs, "/metric", "the run at %s = %g reported no summary.%s",
                           d->param, d->values[i], d->metric);
    }
  }
  /* Finest = smallest h; the two next ones for the order. */
  int ord[WP_MAX];
  for (int i = 0; i < n; i++) ord[i] = i;
  for (int i = 1; i < n; i++)
    for (int j = i; j > 0 && h[ord[j]] > h[ord[j - 1]]; j--) {
      int t = ord[j];
      ord[j] = ord[j - 1];
      ord[j - 1] = t;
    }
  /* ord: coarse (large h) to fine (small h) */
  int f = ord[n - 1], g = ord[n - 2];
  double p = d->order;
  char how[200];
  if (p < 0 && n >= 3) { /* observed */
    int c = ord[n - 3];
    double d1 = y[c] - y[g], d2 = y[g] - y[f];
    double r = h[c] / h[g], r2 = h[g] / h[f];
    p = NAN;
    if (d1 != 0 && d2 != 0 && (d1 > 0) == (d2 > 0) && fabs(d2) < fabs(d1) &&
        fabs(r - r2) < 1e-6 * r)
      p = log(fabs(d1) / fabs(d2)) / log(r);
    if (!(p >= 0.25 && p <= 4)) p = NAN;
  } else if (p < 0) {
    p = NAN;
  }
  double ref;
  if (isfinite(p)) {
    double r = h[g] / h[f];
    ref = y[f] + (y[f] - y[g]) / (pow(r, p) - 1);
    snprintf(how, sizeof how, "Richardson extrapolation of the two finest rungs with order "
             "%.3g (%s)", p, d->order_src);
  } else {
    ref = y[f];
    snprintf(how, sizeof how, "against the finest rung (order %s; no consistent convergence "
             "to extrapolate); the finest's error is its distance to the next coarser",
             d->order_src);
  }
  for (int i = 0; i < n; i++) err[i] = fabs(y[i] - ref);
  if (!isfinite(p)) err[f] = fabs(y[f] - y[g]);
  cJSON *study = cJSON_AddObjectToObject(out->doc, "study");
  cJSON_AddStringToObject(study, "kind", "work_precision");
  cJSON_AddStringToObject(study, "parameter", d->param);
  cJSON_AddStringToObject(study, "metric", d->metric);
  cJSON *er = cJSON_AddObjectToObject(study, "error_model");
  cJSON_AddStringToObject(er, "method", how);
  if (isfinite(p)) cJSON_AddNumberToObject(er, "order", p);
  else cJSON_AddNullToObject(er, "order");
  cJSON_AddNumberToObject(er, "reference", ref);
  cJSON *tab = cJSON_AddArrayToObject(study, "table");
  for (int k = 0; k < n; k++) {
    int i = ord[k];
    cJSON *row = cJSON_CreateObject();
    cJSON_AddNumberToObject(row, "resolution", d->values[i]);
    cJSON_AddNumberToObject(row, "metric", y[i]);
    cJSON_AddNumberToObject(row, "error", err[i]);
    cJSON_AddNumberToObject(row, "wall_seconds", wall[i]);
    cJSON_AddItemToArray(tab, row);
  }
  /* Cost model: wall ~ A resolution^q by least squares on the logs. */
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int m = 0;
  for (int i = 0; i < n; i++)
    if (wall[i] > 0) {
      double lx = log(1 / h[i]), ly = log(wall[i]);
      sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly, m++;
    }
  double q = m >= 2 && m * sxx - sx * sx != 0 ? (m * sxy - sx * sy) / (m * sxx - sx * sx) : 1;
  double lnA = m ? (sy - q * sx) / m : 0;
  cJSON *rec = cJSON_AddObjectToObject(study, "recommended");
  cJSON_AddNumberToObject(rec, "target_error", d->target);
  /* The coarsest rung from which on every finer one meets the target too (a
   * coarse rung that lands near the reference by chance is not enough). */
  int pick = -1;
  for (int k = n - 1; k >= 0 && err[ord[k]] <= d->target; k--) pick = ord[k];
  if (pick >= 0) {
    cJSON_AddNumberToObject(rec, "resolution", d->values[pick]);
    cJSON_AddNumberToObject(rec, "error", err[pick]);
    cJSON_AddNumberToObject(rec, "predicted_wall_seconds", wall[pick]);
    cJSON_AddBoolToObject(rec, "extrapolated", false);
    cJSON_AddStringToObject(rec, "method", "the coarsest rung of the ladder from which on "
                            "every rung meets the target; its cost is the one measured");
  } else if (isfinite(p) && err[f] > 0) {
    /* err ~ C h^p through the finest rung */
    double hn = h[f] * pow(d->target / err[f], 1 / p);
    double v = d->step_like ? hn : 1 / hn;
    if (!d->step_like) v = ceil(v);
    cJSON_AddNumberToObject(rec, "resolution", v);
    cJSON_AddNumberToObject(rec, "error", d->target);
    /* Cost: the engine's own estimate at that resolution, scaled by what
     * the finest rung measured against its estimate; else the power law
     * fitted to the ladder's wall times. */
    double pred = exp(lnA + q * log(1 / hn));
    bool by_estimate = false;
    cJSON *sv = study_scene_at(study_base(s), d->pointer, v, 0);
    cJSON *sf = study_scene_at(study_base(s), d->pointer, d->values[f], 0);
    tm_estimate ev = {0}, ef = {0};
    tm_errors ee = {0};
    if (sv && sf && tm_scene_check(sv, NULL, &ev, &ee) == TM_OK &&
        tm_scene_check(sf, NULL, &ef, &ee) == TM_OK && ev.seconds > 0 && ef.seconds > 0 &&
        wall[f] > 0) {
      pred = wall[f] * ev.seconds / ef.seconds;
      by_estimate = true;
    }
    tm_errors_free(&ee);
    cJSON_Delete(sv);
    cJSON_Delete(sf);
    cJSON_AddNumberToObject(rec, "predicted_wall_seconds", pred);
    cJSON_AddBoolToObject(rec, "extrapolated", true);
    char mm[300];
    snprintf(mm, sizeof mm, "beyond the ladder: error ~ h^%.3g through the finest rung; cost %s",
             p, by_estimate ? "the engine's estimate there, scaled by the finest rung's measured "
                              "over estimated wall time"
                            : "from wall time ~ resolution^q fitted to the ladder's runs");
    cJSON_AddStringToObject(rec, "method", mm);
  } else {
    cJSON_AddNullToObject(rec, "resolution");
    cJSON_AddStringToObject(rec, "method", "no rung meets the target and without an order "
                            "the error cannot be extrapolated; extend the ladder");
  }
  cJSON_AddNumberToObject(rec, "cost_exponent", q);
  cJSON *summary = tm_json_obj(out->doc, "summary");
  tm_json_set_num(summary, "reference", ref);
  if (pick >= 0) tm_json_set_num(summary, "recommended_resolution", d->values[pick]);
  tm_json_set_num(out->doc, "error.estimate", err[f]);
  cJSON *eo = tm_json_obj(out->doc, "error");
  cJSON_DeleteItemFromObjectCaseSensitive(eo, "method");
  cJSON_AddStringToObject(eo, "method", "the finest rung's error (study.error_model)");
  /* The plot, in the rung order. */
  double ts[WP_MAX], es[WP_MAX], vs[WP_MAX];
  for (int k = 0; k < n; k++) ts[k] = wall[ord[k]], es[k] = err[ord[k]], vs[k] = d->values[ord[k]];
  char *svg = plot_svg(ts, es, vs, n, d->metric, d->param, d->target);
  if (svg)
    tm_result_add_artifact(out, "work-precision.svg", "image/svg+xml", (unsigned char *)svg,
                           strlen(svg));
  unsigned char *png = NULL;
  size_t psz = 0;
  if (plot_png(ts, es, n, d->target, &png, &psz) == TM_OK)
    tm_result_add_artifact(out, "work-precision.png", "image/png", png, psz);
  study_total_cost(s, out);
  return TM_OK;
}

static void wp_destroy(void *data) { free(data); }

const study_kind tm_study_kind_work_precision = {
    .name = "work_precision",
    .check = wp_check,
    .create = wp_create,
    .next = wp_next,
    .finish = wp_finish,
    .expected = wp_expected,
    .destroy = wp_destroy,
};
