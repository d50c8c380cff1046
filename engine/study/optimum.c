/* The optimum study: the value of one numeric scene parameter (fill.level by
 * default) that maximises (or minimises) a summary metric (efficiency by
 * default). Each evaluation runs R seed replicates (seeds seed .. seed+R-1,
 * the same at every value: common random numbers, so the noise of the seeds
 * largely cancels between values) and uses their mean. Two phases, each a
 * batch of children:
 *   1. a coarse grid of G values over the range: its best value brackets the
 *      global optimum (the metric can have several maxima, Table 1);
 *   2. golden-section search inside [x_best-1, x_best+1], one new value per
 *      iteration, until the bracket is at most 2 * tolerance wide.
 * Golden section rather than GSL's Brent minimiser: Brent's parabolic steps
 * chase the seed noise of a replicate mean, and gsl_min_fminimizer calls the
 * function itself, which a study whose evaluations are jobs cannot offer.
 * The interval is the final bracket widened to every evaluated value whose
 * mean is within 2 standard errors (of the difference) of the best. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "study_impl.h"

#define GOLD 0.6180339887498949 /* (sqrt 5 - 1) / 2 */
#define OPT_MAX_EVALS 200
#define BL_MAX_DATA 64

typedef struct {
  double x, mean, se;
  int first; /* its children: first .. first + R - 1 */
} eval_pt;

typedef struct {
  char pointer[128];
  const char *param, *metric;
  bool maximize;
  double lo, hi, tol;
  int grid, R, max_evals;
  int phase; /* 0 grid to issue, 1 grid issued, 2 golden running, 3 done */
  double a, c, x1, x2;
  double a0, c0; /* the bracket the golden search started from */
  int e1, e2; /* evaluation indices of x1, x2 */
  eval_pt ev[OPT_MAX_EVALS];
  int n_ev;
  /* boundary_layer_fit (the same search over the layer depth, see below) */
  bool bl;
  int n_data;
  double fills[BL_MAX_DATA], cores[BL_MAX_DATA];
  double diam;  /* particle diameter, metres */
  int per_eval; /* children per evaluation: R, or n_data */
} opt_data;

/* Reads the options; with errs NULL only fills d. */
static tm_status opt_read(const cJSON *body, opt_data *d, tm_errors *errs) {
  tm_errors local = {0};
  tm_errors *e = errs ? errs : &local;
  size_t before = e->count;
  memset(d, 0, sizeof *d);
  static const char *const ok[] = {"study",      "label",     "scene",
                                   "parameter",  "metric",    "goal",
                                   "range",      "grid",      "replicates",
                                   "tolerance",  "max_evaluations", NULL};
  study_known_fields(body, ok, "an optimum study", e);
  d->param = tm_json_str(body, "/parameter", "fill.level", e);
  if (d->param && (!study_dotted_to_pointer(d->param, d->pointer, sizeof d->pointer) ||
                   strcmp(d->param, "engine") == 0 || strncmp(d->param, "seed", 4) == 0))
    tm_errors_add(e, "/parameter", "must be the dotted path of a numeric scene field such "
                  "as \"fill.level\" (not engine or seed)");
  d->metric = tm_json_str(body, "/metric", "efficiency", e);
  if (d->metric && (!*d->metric || strlen(d->metric) > 60))
    tm_errors_add(e, "/metric", "must be the name of a summary value, e.g. \"efficiency\"");
  static const char *const goals[] = {"max", "min", NULL};
  d->maximize = tm_json_enum(body, "/goal", "max", goals, e) != 1;
  bool is_fill = d->param && strcmp(d->param, "fill.level") == 0;
  const cJSON *r = cJSON_GetObjectItemCaseSensitive(body, "range");
  if (r) {
    if (!cJSON_IsArray(r) || cJSON_GetArraySize(r) != 2 ||
        !cJSON_IsNumber(cJSON_GetArrayItem(r, 0)) || !cJSON_IsNumber(cJSON_GetArrayItem(r, 1)) ||
        !(cJSON_GetArrayItem(r, 0)->valuedouble < cJSON_GetArrayItem(r, 1)->valuedouble))
      tm_errors_add(e, "/range", "must be [low, high] with low < high");
    else {
      d->lo = cJSON_GetArrayItem(r, 0)->valuedouble;
      d->hi = cJSON_GetArrayItem(r, 1)->valuedouble;
    }
  } else if (is_fill) {
    d->lo = 0.05; /* Table 1's range */
    d->hi = 0.95;
  } else {
    tm_errors_add(e, "/range", "is required for a parameter other than fill.level: "
                  "[low, high]");
  }
  d->grid = (int)tm_json_int_range(body, "/grid", 9, 3, 101, e);
  d->R = (int)tm_json_int_range(body, "/replicates", 4, 1, 64, e);
  d->tol = tm_json_num_range(body, "/tolerance", 0.01, 0, true, INFINITY, false, e);
  d->max_evals = (int)tm_json_int_range(body, "/max_evaluations", 40, 3, OPT_MAX_EVALS, e);
  if (e->count == before && d->grid + 2 > d->max_evals)
    tm_errors_add(e, "/max_evaluations", "must be at least grid + 2 (%d)", d->grid + 2);
  d->per_eval = d->R;
  tm_status st = e->count > before ? TM_EINVAL : TM_OK;
  tm_errors_free(&local);
  return st;
}

/* Evaluations the search will need: the grid, the two golden points, and
 * the iterations from the grid's bracket down to 2 * tolerance. */
static int planned_evals(const opt_data *d) {
  double w = 2 * (d->hi - d->lo) / (d->grid - 1);
  int k = w > 2 * d->tol ? (int)ceil(log(2 * d->tol / w) / log(GOLD)) : 0;
  int n = d->grid + (k > 0 ? 1 + k : 0);
  return n < d->max_evals ? n : d->max_evals;
}

static tm_status opt_check(const cJSON *body, int *max_children, cJSON **proto,
                           tm_errors *errs) {
  opt_data *d = malloc(sizeof *d);
  if (!d) return TM_ENOMEM;
  tm_status st = opt_read(body, d, errs);
  *max_children = 0;
  *proto = NULL;
  if (st == TM_OK) {
    const cJSON *scene = cJSON_GetObjectItemCaseSensitive(body, "scene");
    *max_children = planned_evals(d) * d->per_eval;
    /* Both ends of the range must make valid scenes (the prototype, checked
     * by the core, is the low end with the largest seed). */
    cJSON *hi = study_scene_at(scene, d->pointer, d->hi, 0);
    tm_errors he = {0};
    if (!hi)
      tm_errors_add(errs, "/parameter", "\"%.80s\" cannot be set in this scene", d->param);
    else if (tm_scene_check(hi, NULL, NULL, &he) != TM_OK)
      for (size_t i = 0; i < he.count; i++) {
        /* the swept field's problem is the range's; any other the scene's */
        char p[300];
        bool swept = strcmp(he.items[i].pointer, d->pointer) == 0;
        snprintf(p, sizeof p, swept ? "/range/1" : "/scene%s", he.items[i].pointer);
        if (swept)
          tm_errors_add(errs, p, "at %s = %g: %s", d->param, d->hi, he.items[i].detail);
        else
          tm_errors_add(errs, p, "%s", he.items[i].detail);
      }
    tm_errors_free(&he);
    cJSON_Delete(hi);
    *proto = study_scene_at(scene, d->pointer, d->lo, d->R - 1);
    if (!*proto && errs->count == 0)
      tm_errors_add(errs, "/parameter", "\"%.80s\" cannot be set in this scene", d->param);
    st = errs->count ? TM_EINVAL : TM_OK;
  }
  free(d);
  return st;
}

static tm_status opt_create(tm_study *s, void **data, tm_errors *errs) {
  opt_data *d = calloc(1, sizeof *d);
  if (!d) return TM_ENOMEM;
  *data = d;
  return opt_read(study_body(s), d, errs);
}

/* Issues one evaluation at x (R children); returns its index or -1. */
static int eval_add(tm_study *s, opt_data *d, double x) {
  if (d->n_ev >= OPT_MAX_EVALS) return -1;
  eval_pt *e = &d->ev[d->n_ev];
  e->x = x;
  e->first = tm_study_issued(s);
  e->mean = e->se = NAN;
  if (d->bl) {
    /* one run per data point: its fill, the trial depth */
    for (int i = 0; i < d->n_data; i++) {
      cJSON *a = study_scene_at(study_base(s), "/fill/level", d->fills[i], 0);
      cJSON *b = a ? study_scene_at(a, "/boundary_layer/depth", x, 0) : NULL;
      cJSON *c = b ? study_scene_at(b, "/boundary_layer/particle_diameter", d->diam, 0) : NULL;
      cJSON_Delete(a);
      cJSON_Delete(b);
      if (c) {
        cJSON_DeleteItemFromObjectCaseSensitive(c, "outputs");
        cJSON *o = cJSON_AddArrayToObject(c, "outputs");
        cJSON_AddItemToArray(o, cJSON_CreateString("core"));
      }
      if (study_add(s, c) != TM_OK) return -1;
    }
    return d->n_ev++;
  }
  for (int r = 0; r < d->R; r++)
    if (study_add(s, study_scene_at(study_base(s), d->pointer, x, r)) != TM_OK) return -1;
  return d->n_ev++;
}

/* Mean and standard error of the metric over an evaluation's replicates. */
static void eval_measure(const tm_study *s, const opt_data *d, eval_pt *e) {
  if (d->bl) { /* minus the sum of squared core-fraction misfits */
    double sse = 0;
    for (int i = 0; i < d->n_data; i++) {
      const cJSON *doc = study_doc(s, e->first + i);
      double c = doc ? tm_json_num(doc, "/summary/core_fraction", NAN, NULL) : NAN;
      sse += (c - d->cores[i]) * (c - d->cores[i]);
    }
    e->mean = isfinite(sse) ? -sse : NAN;
    e->se = 0;
    return;
  }
  double sum = 0, sq = 0;
  int m = 0;
  double v[64];
  for (int r = 0; r < d->R; r++) {
    const cJSON *doc = study_doc(s, e->first + r);
    const cJSON *sm = doc ? cJSON_GetObjectItemCaseSensitive(doc, "summary") : NULL;
    const cJSON *y = sm ? cJSON_GetObjectItemCaseSensitive(sm, d->metric) : NULL;
    if (cJSON_IsNumber(y) && isfinite(y->valuedouble)) {
      v[m++] = y->valuedouble;
      sum += y->valuedouble;
    }
  }
  e->mean = m ? sum / m : NAN;
  for (int i = 0; i < m; i++) sq += (v[i] - e->mean) * (v[i] - e->mean);
  e->se = m >= 2 ? sqrt(sq / (m - 1) / m) : 0;
}

/* a better than b in the goal's sense; NaN is never better. */
static bool better(const opt_data *d, double a, double b) {
  if (isnan(a)) return false;
  if (isnan(b)) return true;
  return d->maximize ? a > b : a < b;
}

static tm_status opt_next(tm_study *s, void *data) {
  opt_data *d = data;
  for (int i = 0; i < d->n_ev; i++)
    if (isnan(d->ev[i].mean)) eval_measure(s, d, &d->ev[i]);
  if (d->phase == 0) {
    for (int i = 0; i < d->grid; i++) {
      double x = study_snap(d->lo + (d->hi - d->lo) * i / (d->grid - 1));
      if (eval_add(s, d, x) < 0) return TM_ENOMEM;
    }
    d->phase = 1;
    return TM_OK;
  }
  if (d->phase == 1) {
    int b = 0;
    for (int i = 1; i < d->grid; i++)
      if (better(d, d->ev[i].mean, d->ev[b].mean)) b = i;
    d->a = d->ev[b > 0 ? b - 1 : 0].x;
    d->c = d->ev[b < d->grid - 1 ? b + 1 : d->grid - 1].x;
    d->a0 = d->a;
    d->c0 = d->c;
    if (d->c - d->a <= 2 * d->tol || d->n_ev + 2 > d->max_evals) {
      d->phase = 3;
      return TM_OK;
    }
    d->x1 = d->c - GOLD * (d->c - d->a);
    d->x2 = d->a + GOLD * (d->c - d->a);
    d->e1 = eval_add(s, d, d->x1);
    d->e2 = eval_add(s, d, d->x2);
    if (d->e1 < 0 || d->e2 < 0) return TM_ENOMEM;
    d->phase = 2;
    return TM_OK;
  }
  if (d->phase == 2) {
    /* Keep the side of the better interior point. */
    if (better(d, d->ev[d->e1].mean, d->ev[d->e2].mean)) {
      d->c = d->x2;
      d->x2 = d->x1;
      d->e2 = d->e1;
      if (d->c - d->a <= 2 * d->tol || d->n_ev >= d->max_evals) {
        d->phase = 3;
        return TM_OK;
      }
      d->x1 = d->c - GOLD * (d->c - d->a);
      d->e1 = eval_add(s, d, d->x1);
      if (d->e1 < 0) return TM_ENOMEM;
    } else {
      d->a = d->x1;
      d->x1 = d->x2;
      d->e1 = d->e2;
      if (d->c - d->a <= 2 * d->tol || d->n_ev >= d->max_evals) {
        d->phase = 3;
        return TM_OK;
      }
      d->x2 = d->a + GOLD * (d->c - d->a);
      d->e2 = eval_add(s, d, d->x2);
      if (d->e2 < 0) return TM_ENOMEM;
    }
  }
  return TM_OK;
}

static int opt_expected(const tm_study *s, const void *data) {
  (void)s;
  const opt_data *d = data;
  return planned_evals(d) * d->per_eval;
}

/* Least-squares parabola through the evaluations within 4 tolerances of
 * the best one (and inside the golden search's starting bracket): its
 * vertex, when the parabola opens the goal's way and lies inside that
 * window, estimates the optimum better than the best single (noisy)
 * evaluation; the window is narrow because a metric's peak is not a
 * parabola far from its top (Table 1's curves are skewed). Returns false
 * when it does not apply (fewer than 4 points). */
static bool parabola_vertex(const opt_data *d, double xb, double *xv, double *yv, int *used,
                            double *curv) {
  double S[5] = {0}, T[3] = {0};
  int m = 0;
  double lo = fmax(d->a0, xb - 4 * d->tol), hi = fmin(d->c0, xb + 4 * d->tol);
  double mid = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  if (!(h > 0)) return false;
  for (int i = 0; i < d->n_ev; i++) {
    double x = d->ev[i].x;
    if (x < lo - 1e-12 || x > hi + 1e-12 || isnan(d->ev[i].mean)) continue;
    double u = (x - mid) / h, y = d->ev[i].mean, p = 1; /* scaled: well conditioned */
    for (int k = 0; k < 5; k++) {
      S[k] += p;
      if (k < 3) T[k] += p * y;
      p *= u;
    }
    m++;
  }
  *used = m;
  if (m < 4) return false;
  /* normal equations [S0 S1 S2; S1 S2 S3; S2 S3 S4] (c0 c1 c2) = T, Cramer */
  double A[3][3] = {{S[0], S[1], S[2]}, {S[1], S[2], S[3]}, {S[2], S[3], S[4]}};
  double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
               A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
               A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
  if (fabs(det) < 1e-300) return false;
  double cf[3];
  for (int col = 0; col < 3; col++) {
    double B[3][3];
    memcpy(B, A, sizeof B);
    for (int r = 0; r < 3; r++) B[r][col] = T[r];
    cf[col] = (B[0][0] * (B[1][1] * B[2][2] - B[1][2] * B[2][1]) -
               B[0][1] * (B[1][0] * B[2][2] - B[1][2] * B[2][0]) +
               B[0][2] * (B[1][0] * B[2][1] - B[1][1] * B[2][0])) / det;
  }
  if (d->maximize ? cf[2] >= 0 : cf[2] <= 0) return false;
  double u = -cf[1] / (2 * cf[2]);
  if (u < -1 || u > 1) return false;
  *xv = mid + h * u;
  *yv = cf[0] + cf[1] * u + cf[2] * u * u;
  if (curv) *curv = cf[2] / (h * h); /* d2y/dx2 / 2 */
  return true;
}

static int cmp_x(const void *a, const void *b) {
  double x = ((const eval_pt *)a)->x, y = ((const eval_pt *)b)->x;
  return (x > y) - (x < y);
}

static tm_status opt_finish(tm_study *s, void *data, tm_result *out, tm_errors *errs) {
  opt_data *d = data;
  for (int k = 0; k < tm_study_issued(s); k++) {
    if (study_status(s, k) == TM_OK) continue;
    int i = 0; /* the evaluation this run belongs to */
    while (i + 1 < d->n_ev && k >= d->ev[i + 1].first) i++;
    tm_errors_add(errs, "", "optimum study: run %d (%s = %g, replicate %d) failed: %s", k,
                  d->param, d->ev[i].x, k - d->ev[i].first,
                  study_message(s, k) ? study_message(s, k) : "");
    study_total_cost(s, out);
    return study_status(s, k);
  }
  for (int i = 0; i < d->n_ev; i++)
    if (isnan(d->ev[i].mean)) eval_measure(s, d, &d->ev[i]);
  int b = 0;
  for (int i = 1; i < d->n_ev; i++)
    if (better(d, d->ev[i].mean, d->ev[b].mean)) b = i;
  eval_pt best = d->ev[b];
  if (isnan(best.mean)) {
    study_total_cost(s, out);
    return tm_errors_add(errs, "/metric", "no run reported a number for summary.%s",
                         d->metric);
  }
  /* Interval: the final bracket, widened to every value statistically tied
   * with the best (within 2 standard errors of the difference). */
  double lo = d->phase == 3 && d->c > d->a ? fmin(d->a, best.x) : best.x;
  double hi = d->phase == 3 && d->c > d->a ? fmax(d->c, best.x) : best.x;
  for (int i = 0; i < d->n_ev; i++) {
    double diff = fabs(d->ev[i].mean - best.mean);
    double noise = 2 * sqrt(best.se * best.se + d->ev[i].se * d->ev[i].se);
    if (d->R > 1 && diff <= noise) {
      lo = fmin(lo, d->ev[i].x);
      hi = fmax(hi, d->ev[i].x);
    }
  }
  cJSON *study = cJSON_AddObjectToObject(out->doc, "study");
  cJSON_AddStringToObject(study, "kind", "optimum");
  cJSON_AddStringToObject(study, "parameter", d->param);
  cJSON_AddStringToObject(study, "metric", d->metric);
  cJSON_AddStringToObject(study, "goal", d->maximize ? "max" : "min");
  cJSON *opt = cJSON_AddObjectToObject(study, "optimum");
  double xv = best.x, yv = best.mean;
  int used = 0;
  bool fitted = d->phase == 3 && parabola_vertex(d, best.x, &xv, &yv, &used, NULL);
  cJSON_AddNumberToObject(opt, "value", fitted ? xv : best.x);
  cJSON_AddNumberToObject(opt, "metric", fitted ? yv : best.mean);
  cJSON_AddNumberToObject(opt, "stderr", best.se);
  cJSON_AddStringToObject(opt, "estimate", fitted ? "parabola" : "best_evaluation");
  cJSON *be = cJSON_AddObjectToObject(opt, "best_evaluation");
  cJSON_AddNumberToObject(be, "value", best.x);
  cJSON_AddNumberToObject(be, "metric", best.mean);
  if (fitted) {
    lo = fmin(lo, xv);
    hi = fmax(hi, xv);
  }
  cJSON *iv = cJSON_AddArrayToObject(opt, "interval");
  cJSON_AddItemToArray(iv, cJSON_CreateNumber(lo));
  cJSON_AddItemToArray(iv, cJSON_CreateNumber(hi));
  cJSON_AddNumberToObject(opt, "runs", tm_study_issued(s));
  cJSON_AddNumberToObject(opt, "evaluations", d->n_ev);
  cJSON_AddNumberToObject(opt, "replicates", d->R);
  cJSON *br = cJSON_AddArrayToObject(opt, "bracket");
  cJSON_AddItemToArray(br, cJSON_CreateNumber(d->a));
  cJSON_AddItemToArray(br, cJSON_CreateNumber(d->c));
  char m[700];
  snprintf(m, sizeof m, "coarse grid of %d values over [%g, %g], then golden-section search "
           "in the best value's neighbourhood down to a bracket of 2 x %g; each value the "
           "mean of %d seed replicates (seeds %.0f..%.0f, common to every value); value and "
           "metric: the vertex of the least-squares parabola through the evaluations within "
           "4 x tolerance of the best when it opens the goal's way inside that window, else the "
           "best evaluation; interval: the final bracket widened to every value within 2 standard "
           "errors of the best",
           d->grid, d->lo, d->hi, d->tol, d->R, study_base_seed(study_base(s)),
           study_base_seed(study_base(s)) + d->R - 1);
  cJSON_AddStringToObject(opt, "method", m);
  eval_pt *sorted = malloc((size_t)d->n_ev * sizeof *sorted);
  cJSON *evs = cJSON_AddArrayToObject(study, "evaluations");
  if (sorted) {
    memcpy(sorted, d->ev, (size_t)d->n_ev * sizeof *sorted);
    qsort(sorted, (size_t)d->n_ev, sizeof *sorted, cmp_x);
    for (int i = 0; i < d->n_ev; i++) {
      cJSON *e = cJSON_CreateObject();
      cJSON_AddNumberToObject(e, "value", sorted[i].x);
      cJSON_AddNumberToObject(e, "metric", sorted[i].mean);
      cJSON_AddNumberToObject(e, "stderr", sorted[i].se);
      cJSON_AddNumberToObject(e, "first_child", sorted[i].first);
      cJSON_AddItemToArray(evs, e);
    }
    free(sorted);
  }
  cJSON *summary = tm_json_obj(out->doc, "summary");
  tm_json_set_num(summary, "optimum_value", fitted ? xv : best.x);
  char key[96];
  snprintf(key, sizeof key, "optimum_%.80s", d->metric);
  tm_json_set_num(summary, key, fitted ? yv : best.mean);
  tm_json_set_num(out->doc, "error.estimate", (hi - lo) / 2);
  cJSON *err = tm_json_obj(out->doc, "error");
  cJSON_DeleteItemFromObjectCaseSensitive(err, "method");
  cJSON_AddStringToObject(err, "method", "half the width of study.optimum.interval (the "
                          "optimum's location)");
  study_total_cost(s, out);
  return TM_OK;
}

static void opt_destroy(void *data) { free(data); }

/* ---- boundary_layer_fit --------------------------------------------------
 * The depth of the boundary layer (in particle diameters) that makes the
 * geometric engine's core area fraction match measured ones at the given
 * fill levels (paper Figure 14: the core shrinks as the layer deepens).
 * The same grid + golden-section search as the optimum, over the depth,
 * maximising minus the sum of squared misfits; each evaluation runs the
 * geometric model once per data point. The interval is the least-squares
 * one of a one-parameter fit: depth +- sqrt(s^2 / a), s^2 = SSE_min/(n-1),
 * a the curvature of SSE(depth) at its minimum, and at least the search's
 * tolerance. */

static tm_status bl_read(const cJSON *body, opt_data *d, tm_errors *errs) {
  tm_errors local = {0};
  tm_errors *e = errs ? errs : &local;
  size_t before = e->count;
  memset(d, 0, sizeof *d);
  d->bl = true;
  d->maximize = true;
  d->param = "boundary_layer.depth";
  d->metric = "core_fraction";
  snprintf(d->pointer, sizeof d->pointer, "/boundary_layer/depth");
  static const char *const ok[] = {"study", "label", "scene", "data", "source_jobs",
                                   "particle_diameter", "range", "grid", "tolerance",
                                   "max_evaluations", NULL};
  study_known_fields(body, ok, "a boundary_layer_fit", e);
  const cJSON *scene = cJSON_GetObjectItemCaseSensitive(body, "scene");
  const cJSON *en = tm_json_at(scene, "/engine");
  if (!cJSON_IsString(en) || strcmp(en->valuestring, "geometric") != 0)
    tm_errors_add(e, "/scene/engine", "must be \"geometric\": the core area model with a "
                  "boundary layer is the geometric engine's");
  d->diam = tm_json_num_range(body, "/particle_diameter",
                              tm_json_num(scene, "/boundary_layer/particle_diameter", NAN, NULL),
                              0, true, INFINITY, false, e);
  if (!(d->diam > 0))
    tm_errors_add(e, "/particle_diameter", "is required (metres), here or as "
                  "scene.boundary_layer.particle_diameter");
  const cJSON *data = cJSON_GetObjectItemCaseSensitive(body, "data");
  int n = cJSON_IsArray(data) ? cJSON_GetArraySize(data) : -1;
  if (n < 2 || n > BL_MAX_DATA) {
    tm_errors_add(e, "/data", "must be an array of 2 to %d {\"fill\": level, "
                  "\"core_fraction\": measured core area fraction}", BL_MAX_DATA);
  } else {
    for (int i = 0; i < n; i++) {
      char p[64];
      snprintf(p, sizeof p, "/data/%d/fill", i);
      d->fills[i] = tm_json_num_range(body, p, NAN, 0, true, 1, false, e);
      if (isnan(d->fills[i])) tm_errors_add(e, p, "is required: a fill level in (0, 1]");
      snprintf(p, sizeof p, "/data/%d/core_fraction", i);
      d->cores[i] = tm_json_num_range(body, p, NAN, 0, false, 1, false, e);
      if (isnan(d->cores[i])) tm_errors_add(e, p, "is required: a number in [0, 1]");
    }
    d->n_data = n;
  }
  d->lo = 0;
  d->hi = 20;
  const cJSON *r = cJSON_GetObjectItemCaseSensitive(body, "range");
  if (r) {
    if (!cJSON_IsArray(r) || cJSON_GetArraySize(r) != 2 ||
        !cJSON_IsNumber(cJSON_GetArrayItem(r, 0)) || !cJSON_IsNumber(cJSON_GetArrayItem(r, 1)) ||
        cJSON_GetArrayItem(r, 0)->valuedouble < 0 ||
        !(cJSON_GetArrayItem(r, 0)->valuedouble < cJSON_GetArrayItem(r, 1)->valuedouble))
      tm_errors_add(e, "/range", "must be [low, high] in particle diameters, 0 <= low < high");
    else {
      d->lo = cJSON_GetArrayItem(r, 0)->valuedouble;
      d->hi = cJSON_GetArrayItem(r, 1)->valuedouble;
    }
  }
  d->grid = (int)tm_json_int_range(body, "/grid", 11, 3, 101, e);
  d->R = 1;
  d->tol = tm_json_num_range(body, "/tolerance", 0.05, 0, true, INFINITY, false, e);
  d->max_evals = (int)tm_json_int_range(body, "/max_evaluations", 40, 3, OPT_MAX_EVALS, e);
  if (e->count == before && d->grid + 2 > d->max_evals)
    tm_errors_add(e, "/max_evaluations", "must be at least grid + 2 (%d)", d->grid + 2);
  d->per_eval = d->n_data > 0 ? d->n_data : 1;
  tm_status st = e->count > before ? TM_EINVAL : TM_OK;
  tm_errors_free(&local);
  return st;
}

static tm_status bl_check(const cJSON *body, int *max_children, cJSON **proto,
                          tm_errors *errs) {
  opt_data *d = malloc(sizeof *d);
  if (!d) return TM_ENOMEM;
  tm_status st = bl_read(body, d, errs);
  *max_children = st == TM_OK ? planned_evals(d) * d->per_eval : 0;
  *proto = NULL;
  if (st == TM_OK) { /* the deepest layer at the highest fill */
    double fmax_ = 0;
    for (int i = 0; i < d->n_data; i++) fmax_ = fmax(fmax_, d->fills[i]);
    const cJSON *scene = cJSON_GetObjectItemCaseSensitive(body, "scene");
    cJSON *a = study_scene_at(scene, "/fill/level", fmax_, 0);
    cJSON *b = a ? study_scene_at(a, "/boundary_layer/depth", d->hi, 0) : NULL;
    *proto = b ? study_scene_at(b, "/boundary_layer/particle_diameter", d->diam, 0) : NULL;
    cJSON_Delete(a);
    cJSON_Delete(b);
    if (!*proto) st = TM_ENOMEM;
  }
  free(d);
  return st;
}

static tm_status bl_create(tm_study *s, void **data, tm_errors *errs) {
  opt_data *d = calloc(1, sizeof *d);
  if (!d) return TM_ENOMEM;
  *data = d;
  return bl_read(study_body(s), d, errs);
}

static tm_status bl_finish(tm_study *s, void *data, tm_result *out, tm_errors *errs) {
  opt_data *d = data;
  for (int k = 0; k < tm_study_issued(s); k++)
    if (study_status(s, k) != TM_OK) {
      tm_errors_add(errs, "", "boundary_layer_fit: run %d failed: %s", k,
                    study_message(s, k) ? study_message(s, k) : "");
      study_total_cost(s, out);
      return study_status(s, k);
    }
  for (int i = 0; i < d->n_ev; i++)
    if (isnan(d->ev[i].mean)) eval_measure(s, d, &d->ev[i]);
  int b = 0;
  for (int i = 1; i < d->n_ev; i++)
    if (better(d, d->ev[i].mean, d->ev[b].mean)) b = i;
  eval_pt best = d->ev[b];
  if (isnan(best.mean)) {
    study_total_cost(s, out);
    return tm_errors_add(errs, "/scene", "the model runs reported no summary.core_fraction");
  }
  double xv = best.x, yv = best.mean, curv = 0;
  int used = 0;
  bool fitted = d->phase == 3 && parabola_vertex(d, best.x, &xv, &yv, &used, &curv);
  double depth = fitted ? xv : best.x;
  double sse = fmax(0, fitted ? -yv : -best.mean);
  double s2 = d->n_data > 1 ? sse / (d->n_data - 1) : 0;
  double a = -curv; /* SSE ~ SSE_min + a (x - x0)^2 */
  double half = a > 0 ? sqrt(s2 / a) : NAN;
  if (!(half >= d->tol)) half = isnan(half) ? d->c - d->a : d->tol;
  /* A flat minimum (e.g. every measured core empty: any deep enough layer
   * explains it) has no unique depth: the depths whose misfit equals the
   * least one span more than the tolerance. Then the answer is the range of
   * depths that fit, [the smallest evaluated one, the largest], bracketed
   * below by the deepest evaluated depth that misfits. */
  double flo = INFINITY, fhi = -INFINITY, below = -INFINITY;
  for (int i = 0; i < d->n_ev; i++)
    if (-d->ev[i].mean <= -best.mean * (1 + 1e-9) + 1e-12) {
      flo = fmin(flo, d->ev[i].x);
      fhi = fmax(fhi, d->ev[i].x);
    }
  bool flat = fhi - flo > 2 * d->tol;
  if (flat) {
    for (int i = 0; i < d->n_ev; i++)
      if (d->ev[i].x < flo && d->ev[i].x > below) below = d->ev[i].x;
    depth = flo;
    half = NAN;
  }
  cJSON *study = cJSON_AddObjectToObject(out->doc, "study");
  cJSON_AddStringToObject(study, "kind", "boundary_layer_fit");
  cJSON *bl = cJSON_AddObjectToObject(study, "boundary_layer");
  cJSON_AddBoolToObject(bl, "unique", !flat);
  if (flat) {
    cJSON *fr = cJSON_AddArrayToObject(bl, "fitting_range");
    cJSON_AddItemToArray(fr, cJSON_CreateNumber(flo));
    cJSON_AddItemToArray(fr, cJSON_CreateNumber(fhi));
    if (isfinite(below)) cJSON_AddNumberToObject(bl, "misfits_at", below);
    cJSON_AddStringToObject(bl, "note", fhi >= d->hi - d->tol
                            ? "every depth from fitting_range[0] up to the range's end explains "
                              "the data equally well (e.g. all cores empty): a lower bound, "
                              "between misfits_at and fitting_range[0]"
                            : "the misfit is flat over fitting_range: no unique depth");
  }
  cJSON_AddNumberToObject(bl, "diameters", depth);
  cJSON_AddNumberToObject(bl, "metres", depth * d->diam);
  double ilo = flat ? (isfinite(below) ? below : flo) : fmax(0, depth - half);
  double ihi = flat ? fhi : depth + half;
  cJSON *iv = cJSON_AddArrayToObject(bl, "interval");
  cJSON_AddItemToArray(iv, cJSON_CreateNumber(ilo));
  cJSON_AddItemToArray(iv, cJSON_CreateNumber(ihi));
  cJSON *im = cJSON_AddArrayToObject(bl, "interval_metres");
  cJSON_AddItemToArray(im, cJSON_CreateNumber(ilo * d->diam));
  cJSON_AddItemToArray(im, cJSON_CreateNumber(ihi * d->diam));
  cJSON_AddNumberToObject(bl, "particle_diameter", d->diam);
  cJSON_AddNumberToObject(bl, "rms_misfit", sqrt(sse / d->n_data));
  cJSON_AddNumberToObject(bl, "runs", tm_study_issued(s));
  cJSON_AddNumberToObject(bl, "evaluations", d->n_ev);
  char m[600];
  snprintf(m, sizeof m, "least squares of the geometric engine's core_fraction against the "
           "data over the layer depth: grid of %d depths over [%g, %g] diameters, then "
           "golden-section search to %g, the vertex of the parabola through the evaluations "
           "near the best; interval: depth +- sqrt(s^2/a) (s^2 = SSE/(n-1), a the curvature "
           "of SSE), at least the tolerance", d->grid, d->lo, d->hi, d->tol);
  cJSON_AddStringToObject(bl, "method", m);
  /* The model at the best evaluated depth, next to the data. */
  cJSON *pts = cJSON_AddArrayToObject(bl, "points");
  for (int i = 0; i < d->n_data; i++) {
    cJSON *p = cJSON_CreateObject();
    const cJSON *doc = study_doc(s, best.first + i);
    cJSON_AddNumberToObject(p, "fill", d->fills[i]);
    cJSON_AddNumberToObject(p, "core_fraction", d->cores[i]);
    cJSON_AddNumberToObject(p, "model", tm_json_num(doc, "/summary/core_fraction", NAN, NULL));
    cJSON_AddItemToArray(pts, p);
  }
  cJSON_AddNumberToObject(bl, "model_depth", best.x);
  cJSON *summary = tm_json_obj(out->doc, "summary");
  tm_json_set_num(summary, "boundary_layer_diameters", depth);
  tm_json_set_num(summary, "boundary_layer_m", depth * d->diam);
  tm_json_set_num(out->doc, "error.estimate", flat ? 0.5 * (ihi - ilo) : half);
  cJSON *err = tm_json_obj(out->doc, "error");
  cJSON_DeleteItemFromObjectCaseSensitive(err, "method");
  cJSON_AddStringToObject(err, "method", "half width of study.boundary_layer.interval, in "
                          "particle diameters");
  study_total_cost(s, out);
  return TM_OK;
}

const study_kind tm_study_kind_boundary_layer = {
    .name = "boundary_layer_fit",
    .check = bl_check,
    .create = bl_create,
    .next = opt_next,
    .finish = bl_finish,
    .expected = opt_expected,
    .destroy = opt_destroy,
};

const study_kind tm_study_kind_optimum = {
    .name = "optimum",
    .check = opt_check,
    .create = opt_create,
    .next = opt_next,
    .finish = opt_finish,
    .expected = opt_expected,
    .destroy = opt_destroy,
};
