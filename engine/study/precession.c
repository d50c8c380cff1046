/* The precession study (paper Figures 15-16): for each material and fill
 * level one run of a dem or hybrid scene measuring the interface angle
 * inside the core (the interface_angle output of tumbler/dem_observe.h:
 * the rotation of the split between the bed's left and right halves at the
 * first sample, within the core, relative to the container, in the sense of
 * rotation), and per run theta_p, the precession in degrees per revolution:
 * the slope of a least-squares line through the angles from fit_from
 * revolutions on (gsl_fit_linear; its standard error sqrt(cov11) from the
 * scatter about the line, n - 2 degrees of freedom). One batch. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_fit.h>

#include "study_impl.h"

#define PR_MAX_FILLS 8
#define PR_MAX_MATS 4
#define PR_MAX_POINTS 10000

typedef struct {
  int nf, nm;
  double fills[PR_MAX_FILLS];
  char names[PR_MAX_MATS][64];
  const cJSON *sets[PR_MAX_MATS]; /* the body's (the study's own copy) */
  double fit_from;
} pr_data;

static tm_status pr_read(const cJSON *body, pr_data *d, tm_errors *errs) {
  tm_errors local = {0};
  tm_errors *e = errs ? errs : &local;
  size_t before = e->count;
  memset(d, 0, sizeof *d);
  static const char *const ok[] = {"study", "label", "scene", "fills", "materials", "fit_from",
                                   NULL};
  const cJSON *m;
  cJSON_ArrayForEach(m, body) {
    bool known = false;
    for (int i = 0; ok[i]; i++) known |= m->string && strcmp(m->string, ok[i]) == 0;
    if (!known) {
      char p[128];
      snprintf(p, sizeof p, "/%.100s", m->string ? m->string : "");
      tm_errors_add(e, p, "unknown field; a precession study accepts study, label, scene, "
                    "fills, materials, fit_from");
    }
  }
  const char *engine = tm_json_str(body, "/scene/engine", "", NULL);
  if (strcmp(engine, "dem") != 0 && strcmp(engine, "hybrid") != 0)
    tm_errors_add(e, "/scene/engine", "must be \"dem\" or \"hybrid\": the interface angle "
                  "inside the core is measured on particles");
  const cJSON *f = cJSON_GetObjectItemCaseSensitive(body, "fills");
  if (f) {
    int n = cJSON_IsArray(f) ? cJSON_GetArraySize(f) : -1;
    if (n < 1 || n > PR_MAX_FILLS)
      tm_errors_add(e, "/fills", "must be 1 to %d fill levels in (0, 1]", PR_MAX_FILLS);
    for (int i = 0; i < n && i < PR_MAX_FILLS; i++) {
      char p[32];
      snprintf(p, sizeof p, "/fills/%d", i);
      d->fills[i] = tm_json_num_range(body, p, NAN, 0, true, 1, false, e);
    }
    d->nf = n > 0 && n <= PR_MAX_FILLS ? n : 0;
  } else {
    double lv = tm_json_num(body, "/scene/fill/level", NAN, NULL);
    if (!(lv > 0 && lv <= 1))
      tm_errors_add(e, "/fills", "is required unless the scene gives fill.level");
    d->fills[0] = lv;
    d->nf = 1;
  }
  const cJSON *ms = cJSON_GetObjectItemCaseSensitive(body, "materials");
  if (ms) {
    int n = cJSON_IsArray(ms) ? cJSON_GetArraySize(ms) : -1;
    if (n < 1 || n > PR_MAX_MATS)
      tm_errors_add(e, "/materials", "must be 1 to %d {\"name\": ..., \"set\": {pointer: value}}",
                    PR_MAX_MATS);
    for (int i = 0; i < n && i < PR_MAX_MATS; i++) {
      char p[64];
      const cJSON *mi = cJSON_GetArrayItem(ms, i);
      snprintf(p, sizeof p, "/materials/%d/name", i);
      snprintf(d->names[i], sizeof d->names[i], "%s", tm_json_str(body, p, "", e));
      if (!d->names[i][0]) snprintf(d->names[i], sizeof d->names[i], "material %d", i);
      const cJSON *set = cJSON_GetObjectItemCaseSensitive(mi, "set");
      snprintf(p, sizeof p, "/materials/%d/set", i);
      if (!cJSON_IsObject(set)) {
        tm_errors_add(e, p, "must be an object of JSON pointers into the scene and their values");
        continue;
      }
      const cJSON *kv;
      cJSON_ArrayForEach(kv, set)
        if (!kv->string || kv->string[0] != '/') {
          char q[200];
          snprintf(q, sizeof q, "%s/%.100s", p, kv->string ? kv->string : "");
          tm_errors_add(e, q, "must be a JSON pointer into the scene (\"/species/0/friction\")");
        }
      d->sets[i] = set;
    }
    d->nm = n > 0 && n <= PR_MAX_MATS ? n : 0;
  } else {
    d->nm = 1;
    snprintf(d->names[0], sizeof d->names[0], "scene");
  }
  double revs = tm_json_num(body, "/scene/rotation/revolutions", 1, NULL);
  d->fit_from = tm_json_num_range(body, "/fit_from", 1, 0, false, INFINITY, false, e);
  if (e->count == before && !(d->fit_from < revs))
    tm_errors_add(e, "/fit_from", "is %g revolutions; must be below the scene's "
                  "rotation.revolutions (%g)", d->fit_from, revs);
  tm_status st = e->count > before ? TM_EINVAL : TM_OK;
  tm_errors_free(&local);
  return st;
}

/* Sets the node at a JSON pointer to a copy of value: objects are created
 * on the way, array elements must exist ("/species/0/friction"); ~0 and ~1
 * are unescaped. False on a path that does not fit the scene. */
static bool put_at(cJSON *doc, const char *pointer, const cJSON *value) {
  if (!pointer || *pointer != '/') return false;
  cJSON *cur = doc;
  const char *p = pointer;
  for (;;) {
    char tok[128];
    size_t n = 0;
    for (p++; *p && *p != '/'; p++) {
      char c = *p;
      if (c == '~' && (p[1] == '0' || p[1] == '1')) c = *++p == '0' ? '~' : '/';
      if (n + 1 >= sizeof tok) return false;
      tok[n++] = c;
    }
    tok[n] = 0;
    bool last = *p == 0;
    if (cJSON_IsArray(cur)) {
      char *end;
      long i = strtol(tok, &end, 10);
      if (!n || *end || i < 0 || i >= cJSON_GetArraySize(cur)) return false;
      if (last) {
        cJSON *c = cJSON_Duplicate(value, 1);
        return c && cJSON_ReplaceItemInArray(cur, (int)i, c);
      }
      cur = cJSON_GetArrayItem(cur, (int)i);
    } else if (cJSON_IsObject(cur)) {
      if (last) {
        cJSON *c = cJSON_Duplicate(value, 1);
        if (!c) return false;
        if (cJSON_GetObjectItemCaseSensitive(cur, tok))
          return cJSON_ReplaceItemInObjectCaseSensitive(cur, tok, c);
        return cJSON_AddItemToObject(cur, tok, c);
      }
      cJSON *next = cJSON_GetObjectItemCaseSensitive(cur, tok);
      cur = next ? next : cJSON_AddObjectToObject(cur, tok);
    } else {
      return false;
    }
    if (!cur) return false;
  }
}

/* Child scene of material m at fill f. */
static cJSON *pr_scene(const cJSON *base, const pr_data *d, int m, double f) {
  cJSON *sc = cJSON_Duplicate(base, 1);
  if (!sc) return NULL;
  cJSON *fill = cJSON_GetObjectItemCaseSensitive(sc, "fill");
  if (cJSON_IsObject(fill)) cJSON_DeleteItemFromObjectCaseSensitive(fill, "mass_fraction");
  cJSON *num = cJSON_CreateNumber(f);
  bool ok = num && tm_json_put(sc, "/fill/level", num);
  cJSON_Delete(num);
  /* the outputs the analysis reads, with what the scene asked for */
  cJSON *outs = cJSON_GetObjectItemCaseSensitive(sc, "outputs");
  if (!cJSON_IsArray(outs)) {
    cJSON_DeleteItemFromObjectCaseSensitive(sc, "outputs");
    outs = cJSON_AddArrayToObject(sc, "outputs");
  }
  const char *need[] = {"core", "interface_angle"};
  for (int k = 0; ok && outs && k < 2; k++) {
    bool has = false;
    const cJSON *o;
    cJSON_ArrayForEach(o, outs) has |= cJSON_IsString(o) && strcmp(o->valuestring, need[k]) == 0;
    if (!has) cJSON_AddItemToArray(outs, cJSON_CreateString(need[k]));
  }
  const cJSON *kv;
  if (d->sets[m]) cJSON_ArrayForEach(kv, d->sets[m]) ok = ok && put_at(sc, kv->string, kv);
  if (!ok || !outs) {
    cJSON_Delete(sc);
    return NULL;
  }
  return sc;
}

static tm_status pr_check(const cJSON *body, int *max_children, cJSON **proto,
                          tm_errors *errs) {
  pr_data *d = malloc(sizeof *d);
  if (!d) return TM_ENOMEM;
  tm_status st = pr_read(body, d, errs);
  *max_children = st == TM_OK ? d->nf * d->nm : 0;
  *proto = NULL;
  /* every child is checked (a material's pointer may not fit the scene) */
  for (int m = 0; st == TM_OK && m < d->nm; m++) {
    for (int i = 0; i < d->nf; i++) {
      cJSON *sc = pr_scene(cJSON_GetObjectItemCaseSensitive(body, "scene"), d, m, d->fills[i]);
      if (!sc) {
        char p[64];
        snprintf(p, sizeof p, "/materials/%d/set", m);
        st = tm_errors_add(errs, p, "a pointer cannot be set in the scene");
        break;
      }
      if (!*proto) {
        *proto = sc;
      } else {
        tm_errors se = {0};
        tm_status cs = tm_scene_check(sc, NULL, NULL, &se);
        for (size_t k = 0; k < se.count; k++) {
          char p[300];
          snprintf(p, sizeof p, "/materials/%d/set%s", m, se.items[k].pointer);
          tm_errors_add(errs, p, "%s", se.items[k].detail);
        }
        tm_errors_free(&se);
        cJSON_Delete(sc);
        if (cs != TM_OK) st = cs == TM_ENOMEM ? cs : TM_EINVAL;
      }
    }
  }
  free(d);
  return st;
}

static tm_status pr_create(tm_study *s, void **data, tm_errors *errs) {
  pr_data *d = malloc(sizeof *d);
  if (!d) return TM_ENOMEM;
  tm_status st = pr_read(study_body(s), d, errs);
  if (st != TM_OK) {
    free(d);
    return st;
  }
  *data = d;
  return TM_OK;
}

static tm_status pr_next(tm_study *s, void *data) {
  pr_data *d = data;
  if (tm_study_issued(s) > 0) return TM_OK;
  for (int m = 0; m < d->nm; m++)
    for (int i = 0; i < d->nf; i++) {
      tm_status st = study_add(s, pr_scene(study_base(s), d, m, d->fills[i]));
      if (st != TM_OK) return st;
    }
  return TM_OK;
}

static int pr_expected(const tm_study *s, const void *data) {
  (void)s;
  const pr_data *d = data;
  return d->nf * d->nm;
}

int tm_study_precession_fit(const double *x, const double *y, int n, double from, double *slope,
                      double *se, double *intercept) {
  double *xs = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1)),
         *ys = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
  int m = 0;
  for (int i = 0; xs && ys && i < n; i++)
    if (x[i] >= from - 1e-9 && isfinite(y[i])) xs[m] = x[i], ys[m] = y[i], m++;
  *slope = *se = *intercept = NAN;
  if (m >= 3) {
    double c0, c1, cov00, cov01, cov11, sumsq;
    if (gsl_fit_linear(xs, 1, ys, 1, (size_t)m, &c0, &c1, &cov00, &cov01, &cov11, &sumsq) == 0) {
      *slope = c1;
      *intercept = c0;
      *se = sqrt(cov11);
    }
  }
  free(xs);
  free(ys);
  return m;
}

/* ---- the figure (SVG): angle against revolutions, theta_p against fill -- */

typedef struct {
  char *p;
  size_t n, cap;
} sbuf;

static void sb(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb(sbuf *b, const char *fmt, ...) {
  if (b->cap == (size_t)-1) return; /* failed before */
  for (;;) {
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(b->p ? b->p + b->n : NULL, b->p ? b->cap - b->n : 0, fmt, ap);
    va_end(ap);
    if (k < 0) return;
    if (b->p && (size_t)k < b->cap - b->n) {
      b->n += (size_t)k;
      return;
    }
    size_t cap = 2 * b->cap + (size_t)k + 4096;
    char *q = realloc(b->p, cap);
    if (!q) {
      free(b->p);
      b->p = NULL;
      b->cap = (size_t)-1;
      return;
    }
    b->p = q;
    b->cap = cap;
  }
}

static const char *const k_colours[] = {"#1f5fbf", "#c0392b", "#27ae60", "#8e44ad",
                                        "#d35400", "#16a085", "#7f8c8d", "#2c3e50"};

typedef struct {
  const cJSON *pts; /* [[x, y], ...] */
  int m;            /* material */
  double fill, slope, se, intercept;
} pr_run;

static void panel_frame(sbuf *b, double x0, double y0, double w, double h, double xa, double xb,
                        double ya, double yb, const char *xl, const char *yl, const char *title) {
  sb(b, "<rect x='%g' y='%g' width='%g' height='%g' fill='none' stroke='black'/>\n", x0, y0, w, h);
  sb(b, "<text x='%g' y='%g' text-anchor='middle' font-size='13'>%s</text>\n", x0 + w / 2,
     y0 - 8, title);
  sb(b, "<text x='%g' y='%g' text-anchor='middle' font-size='12'>%s</text>\n", x0 + w / 2,
     y0 + h + 34, xl);
  sb(b, "<text x='%g' y='%g' text-anchor='middle' font-size='12' transform='rotate(-90 %g %g)'>"
     "%s</text>\n", x0 - 42, y0 + h / 2, x0 - 42, y0 + h / 2, yl);
  for (int k = 0; k <= 4; k++) {
    double xv = xa + (xb - xa) * k / 4, yv = ya + (yb - ya) * k / 4;
    double px = x0 + w * k / 4, py = y0 + h - h * k / 4;
    sb(b, "<line x1='%g' y1='%g' x2='%g' y2='%g' stroke='black'/>"
       "<text x='%g' y='%g' text-anchor='middle' font-size='10'>%.3g</text>\n",
       px, y0 + h, px, y0 + h + 5, px, y0 + h + 17, xv);
    sb(b, "<line x1='%g' y1='%g' x2='%g' y2='%g' stroke='black'/>"
       "<text x='%g' y='%g' text-anchor='end' font-size='10'>%.3g</text>\n",
       x0 - 5, py, x0, py, x0 - 7, py + 3, yv);
  }
}

static char *pr_svg(const pr_data *d, const pr_run *r, int nr, const char *title) {
  sbuf b = {0};
  const double W = 980, H = 430, PX = 70, PY = 50, PW = 380, PH = 300;
  double xmax = 0, ymin = 0, ymax = 0, tmin = 0, tmax = 0, flo = 1, fhi = 0;
  for (int i = 0; i < nr; i++) {
    const cJSON *p;
    cJSON_ArrayForEach(p, r[i].pts) {
      double x = cJSON_GetArrayItem(p, 0)->valuedouble, y = cJSON_GetArrayItem(p, 1)->valuedouble;
      xmax = fmax(xmax, x), ymin = fmin(ymin, y), ymax = fmax(ymax, y);
    }
    if (isfinite(r[i].slope)) {
      tmin = fmin(tmin, r[i].slope - r[i].se);
      tmax = fmax(tmax, r[i].slope + r[i].se);
    }
    flo = fmin(flo, r[i].fill), fhi = fmax(fhi, r[i].fill);
  }
  if (!(xmax > 0)) xmax = 1;
  if (!(ymax > ymin)) ymax = ymin + 1;
  if (!(tmax > tmin)) tmax = tmin + 1;
  double fa = fhi > flo ? flo - 0.05 : flo - 0.1, fb = fhi > flo ? fhi + 0.05 : fhi + 0.1;
  sb(&b, "<svg xmlns='http://www.w3.org/2000/svg' width='%g' height='%g' "
     "font-family='DejaVu Sans, sans-serif'>\n<rect width='100%%' height='100%%' fill='white'/>\n",
     W, H);
  sb(&b, "<text x='%g' y='20' text-anchor='middle' font-size='14'>%s</text>\n", W / 2, title);
  panel_frame(&b, PX, PY, PW, PH, 0, xmax, ymin, ymax, "revolutions",
              "interface angle in the core (deg)", "precession angle against revolutions");
  for (int i = 0; i < nr; i++) {
    const char *col = k_colours[(r[i].m * 3 + i) % 8];
    sb(&b, "<polyline fill='none' stroke='%s' stroke-width='1.5' points='", col);
    const cJSON *p;
    cJSON_ArrayForEach(p, r[i].pts) {
      double x = cJSON_GetArrayItem(p, 0)->valuedouble, y = cJSON_GetArrayItem(p, 1)->valuedouble;
      sb(&b, "%.2f,%.2f ", PX + x / xmax * PW, PY + PH - (y - ymin) / (ymax - ymin) * PH);
    }
    sb(&b, "'/>\n");
    if (isfinite(r[i].slope)) {
      double xa = d->fit_from, xb = xmax;
      double ya = r[i].intercept + r[i].slope * xa, yb = r[i].intercept + r[i].slope * xb;
      sb(&b, "<line x1='%.2f' y1='%.2f' x2='%.2f' y2='%.2f' stroke='%s' stroke-dasharray='5,3'/>\n",
         PX + xa / xmax * PW, PY + PH - (ya - ymin) / (ymax - ymin) * PH, PX + xb / xmax * PW,
         PY + PH - (yb - ymin) / (ymax - ymin) * PH, col);
    }
    sb(&b, "<text x='%g' y='%g' font-size='10' fill='%s'>%s, f = %.3g: %.3g +- %.2g deg/rev</text>\n",
       PX + 8, PY + 14 + 12 * i, col, d->names[r[i].m], r[i].fill, r[i].slope, r[i].se);
  }
  double QX = PX + PW + 110;
  panel_frame(&b, QX, PY, PW, PH, fa, fb, tmin, tmax, "fill level",
              "theta_p (deg per revolution)", "theta_p against fill (+- 1 standard error)");
  if (tmin < 0 && tmax > 0) {
    double py = PY + PH - (0 - tmin) / (tmax - tmin) * PH;
    sb(&b, "<line x1='%g' y1='%g' x2='%g' y2='%g' stroke='gray' stroke-dasharray='2,3'/>\n", QX, py,
       QX + PW, py);
  }
  for (int m = 0; m < d->nm; m++) {
    const char *col = k_colours[(m * 3) % 8];
    sb(&b, "<polyline fill='none' stroke='%s' points='", col);
    for (int i = 0; i < nr; i++)
      if (r[i].m == m && isfinite(r[i].slope))
        sb(&b, "%.2f,%.2f ", QX + (r[i].fill - fa) / (fb - fa) * PW,
           PY + PH - (r[i].slope - tmin) / (tmax - tmin) * PH);
    sb(&b, "'/>\n");
    for (int i = 0; i < nr; i++) {
      if (r[i].m != m || !isfinite(r[i].slope)) continue;
      double px = QX + (r[i].fill - fa) / (fb - fa) * PW;
      double py = PY + PH - (r[i].slope - tmin) / (tmax - tmin) * PH;
      double e = r[i].se / (tmax - tmin) * PH;
      sb(&b, "<circle cx='%.2f' cy='%.2f' r='3.5' fill='%s'/><line x1='%.2f' y1='%.2f' "
         "x2='%.2f' y2='%.2f' stroke='%s'/>\n", px, py, col, px, py - e, px, py + e, col);
    }
    sb(&b, "<text x='%g' y='%g' font-size='11' fill='%s'>%s</text>\n", QX + 8, PY + 14 + 13 * m,
       col, d->names[m]);
  }
  sb(&b, "</svg>\n");
  return b.p;
}

static tm_status pr_finish(tm_study *s, void *data, tm_result *out, tm_errors *errs) {
  pr_data *d = data;
  int nr = d->nf * d->nm;
  pr_run *r = calloc((size_t)nr, sizeof *r);
  double *x = malloc(sizeof(double) * PR_MAX_POINTS), *y = malloc(sizeof(double) * PR_MAX_POINTS);
  if (!r || !x || !y) {
    free(r), free(x), free(y);
    return TM_ENOMEM;
  }
  cJSON *study = cJSON_AddObjectToObject(out->doc, "study");
  cJSON_AddStringToObject(study, "kind", "precession");
  cJSON *pr = cJSON_AddObjectToObject(study, "precession");
  cJSON_AddNumberToObject(pr, "fit_from", d->fit_from);
  cJSON_AddStringToObject(pr, "method",
                          "theta_p: slope (deg per revolution) of the least-squares line "
                          "(gsl_fit_linear) through each run's interface_angle series from "
                          "fit_from revolutions on; stderr = sqrt(cov11), from the scatter "
                          "about the line (n - 2 degrees of freedom). The angle is the "
                          "rotation, relative to the container and in the sense of rotation, "
                          "of the split inside the core between the bed's two halves at the "
                          "first sample (tumbler/dem_observe.h)");
  cJSON *runs = cJSON_AddArrayToObject(pr, "runs");
  tm_status st = TM_OK;
  double best = NAN, best_fill = NAN;
  for (int m = 0; m < d->nm && st == TM_OK; m++)
    for (int i = 0; i < d->nf; i++) {
      int k = m * d->nf + i;
      if (study_status(s, k) != TM_OK) {
        st = study_status(s, k);
        tm_errors_add(errs, "", "precession: the run of %s at fill %g failed: %s", d->names[m],
                      d->fills[i], study_message(s, k) ? study_message(s, k) : "");
        break;
      }
      const cJSON *doc = study_doc(s, k);
      const cJSON *pts = tm_json_at(doc, "/series/interface_angle/points");
      int n = 0;
      const cJSON *p;
      cJSON_ArrayForEach(p, pts) {
        if (n >= PR_MAX_POINTS || cJSON_GetArraySize(p) != 2) continue;
        x[n] = cJSON_GetArrayItem(p, 0)->valuedouble;
        y[n] = cJSON_GetArrayItem(p, 1)->valuedouble;
        n++;
      }
      r[k].pts = pts, r[k].m = m, r[k].fill = d->fills[i];
      int used = tm_study_precession_fit(x, y, n, d->fit_from, &r[k].slope, &r[k].se, &r[k].intercept);
      cJSON *o = cJSON_CreateObject();
      cJSON_AddStringToObject(o, "material", d->names[m]);
      cJSON_AddNumberToObject(o, "fill", d->fills[i]);
      tm_json_set_num(o, "fill_reached", tm_json_num(doc, "/fill/level", NAN, NULL));
      if (isfinite(r[k].slope)) {
        cJSON_AddNumberToObject(o, "theta_p_deg_per_rev", r[k].slope);
        cJSON_AddNumberToObject(o, "stderr", r[k].se);
        cJSON_AddNumberToObject(o, "intercept_deg", r[k].intercept);
        if (!(fabs(best) >= fabs(r[k].slope))) best = r[k].slope, best_fill = d->fills[i];
      } else {
        cJSON_AddNullToObject(o, "theta_p_deg_per_rev");
        cJSON_AddStringToObject(o, "why", n == 0 ? "no interface angle was measured (the core "
                                "held fewer than 5 particles of a side: below half full the core "
                                "is empty)" : "fewer than 3 points from fit_from on");
      }
      cJSON_AddNumberToObject(o, "points", used);
      tm_json_set_num(o, "core_bed_fraction", tm_json_num(doc, "/summary/core_bed_fraction", NAN, NULL));
      tm_json_set_num(o, "core_fraction", tm_json_num(doc, "/summary/core_fraction", NAN, NULL));
      cJSON_AddItemToObject(o, "angles", pts ? cJSON_Duplicate(pts, 1) : cJSON_CreateArray());
      cJSON_AddItemToArray(runs, o);
    }
  if (st == TM_OK) {
    cJSON *sm = tm_json_obj(out->doc, "summary");
    if (isfinite(best)) {
      tm_json_set_num(sm, "theta_p_max_deg_per_rev", best);
      tm_json_set_num(sm, "theta_p_max_fill", best_fill);
    }
    char title[200];
    snprintf(title, sizeof title, "core precession: %s engine, %d material(s) x %d fill(s)",
             tm_json_str(study_base(s), "/engine", "", NULL), d->nm, d->nf);
    char *svg = pr_svg(d, r, nr, title);
    if (svg)
      tm_result_add_artifact(out, "precession.svg", "image/svg+xml", (unsigned char *)svg,
                             strlen(svg));
  }
  study_total_cost(s, out);
  free(r), free(x), free(y);
  return st;
}

static void pr_destroy(void *data) { free(data); }

const study_kind tm_study_kind_precession = {
    .name = "precession",
    .check = pr_check,
    .create = pr_create,
    .next = pr_next,
    .finish = pr_finish,
    .expected = pr_expected,
    .destroy = pr_destroy,
    .keep_series = "interface_angle",
};
