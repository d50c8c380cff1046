/* The generic sweep driver: one scene, one numeric parameter (a dotted path),
 * many values, over any engine. Points are independent runs, executed in
 * parallel with OpenMP (schedule(dynamic)); each point runs single-threaded
 * and writes only its own result slot, so the sweep result is byte-identical
 * at any thread count. With sweep.replicates R each point runs R times (seeds
 * seed .. seed+R-1) and its summary is the replicate mean with standard errors.
 * The driver then reports every point's summary, the
 * optimum, the local maxima and minima of the metric (with a prominence rule
 * against noise), and for fill sweeps the core-onset fill. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/json.h"
#include "tumbler/schema.h"
#include "tumbler/sweep.h"
#include "study/study_impl.h"

/* A local extremum counts only if its topographic prominence is at least this
 * share of the metric's range over the sweep (and above the points' own error
 * estimates): one noisy point does not make a maximum. */
#define SWEEP_PROMINENCE 0.05

/* With replicates (sweep.replicates >= 2) the noise is measured, not
 * modelled: an extremum is real when its prominence is at least
 * SWEEP_REP_SIGMAS standard errors of the difference between its replicate
 * mean and the mean at its key col (one-sided false-alarm rate ~0.1 % per
 * candidate). It must still matter: the same 5 % share of the range as
 * without replicates. Measured (tests/bench/README.md "Pentagon maxima"):
 * the maxima Table 1 counts are 20-89 % of their curve's range, the real but
 * minor turning points of the model 0.2-5.3 % (the pentagon's f = 0.8 bump
 * 0.2-0.3 %), so statistics alone would count those too. */
#define SWEEP_REP_SIGMAS 3.0
#define SWEEP_REP_FLOOR SWEEP_PROMINENCE
/* From this many replicates on, the standard error is itself well enough
 * measured (>= 3 degrees of freedom) that significance alone decides and the
 * floor is dropped. The earlier finding that "statistics alone would count"
 * extra maxima came from spurious peaks at f = 0.50 of the centrally
 * symmetric shapes — a fit artefact (the first avalanche's jump fitted as an
 * instant growth), fixed in the geometric engine; with it gone, 3 standard
 * errors over 16 seeds at fill steps of 0.01 give Table 1's counts for all
 * five shapes (tests/bench/README.md). */
#define SWEEP_REP_SIGNIFICANCE_ONLY 4

bool tm_sweep_present(const cJSON *scene) { return tm_json_has(scene, "/sweep"); }

typedef struct {
  char pointer[128];
  const char *param;
  const char *metric;
  double *values;
  int n;
  int replicates; /* runs per point, seeds seed, seed+1, ... */
} sweep_plan;

/* Reads the sweep block; adds errors naming its fields. */
static tm_status plan_read(const cJSON *scene, sweep_plan *pl, tm_errors *errs) {
  size_t before = errs->count;
  memset(pl, 0, sizeof *pl);
  const cJSON *sw = tm_json_at(scene, "/sweep");
  if (!cJSON_IsObject(sw))
    return tm_errors_add(errs, "/sweep",
                         "must be an object {\"parameter\": \"fill.level\", "
                         "\"values\": [...]} or {\"parameter\", \"from\", \"to\", \"step\"}");
  const cJSON *m;
  cJSON_ArrayForEach(m, sw) {
    static const char *const ok[] = {"parameter", "values", "from", "to", "step", "metric",
                                     "replicates", NULL};
    bool known = false;
    for (int i = 0; ok[i]; i++)
      if (m->string && strcmp(m->string, ok[i]) == 0) known = true;
    if (!known) {
      char p[128];
      snprintf(p, sizeof p, "/sweep/%.60s", m->string ? m->string : "");
      tm_errors_add(errs, p, "unknown field; sweep accepts parameter, values, from, "
                    "to, step, metric, replicates");
    }
  }
  pl->param = tm_json_str(scene, "/sweep/parameter", NULL, errs);
  if (!pl->param)
    tm_errors_add(errs, "/sweep/parameter",
                  "is required: the dotted path of a numeric scene field, e.g. \"fill.level\"");
  else if (!study_dotted_to_pointer(pl->param, pl->pointer, sizeof pl->pointer) ||
           strcmp(pl->param, "sweep") == 0 || strncmp(pl->param, "sweep.", 6) == 0 ||
           strcmp(pl->param, "engine") == 0)
    tm_errors_add(errs, "/sweep/parameter",
                  "\"%.80s\" is not a usable path; give the dotted path of a numeric "
                  "scene field such as \"fill.level\" or \"material.dynamic_angle\"",
                  pl->param);
  pl->metric = tm_json_str(scene, "/sweep/metric", "efficiency", errs);
  if (pl->metric && (!*pl->metric || strlen(pl->metric) > 60))
    tm_errors_add(errs, "/sweep/metric", "must be the name of a summary value, e.g. \"efficiency\"");
  pl->replicates = 1;
  const cJSON *rep = tm_json_at(scene, "/sweep/replicates");
  if (rep) {
    if (!cJSON_IsNumber(rep) || rep->valuedouble != floor(rep->valuedouble) ||
        rep->valuedouble < 1 || rep->valuedouble > TM_SWEEP_MAX_REPLICATES)
      tm_errors_add(errs, "/sweep/replicates",
                    "must be an integer from 1 to %d (runs per point, with seeds "
                    "seed, seed+1, ...)", TM_SWEEP_MAX_REPLICATES);
    else
      pl->replicates = (int)rep->valuedouble;
  }
  const cJSON *vals = tm_json_at(scene, "/sweep/values");
  bool range = tm_json_has(scene, "/sweep/from") || tm_json_has(scene, "/sweep/to") ||
               tm_json_has(scene, "/sweep/step");
  if (vals && range) {
    tm_errors_add(errs, "/sweep", "give either values or from/to/step, not both");
  } else if (vals) {
    int n = cJSON_IsArray(vals) ? cJSON_GetArraySize(vals) : -1;
    if (n < 1 || n > TM_SWEEP_MAX_POINTS) {
      tm_errors_add(errs, "/sweep/values", "must be an array of 1 to %d numbers",
                    TM_SWEEP_MAX_POINTS);
    } else {
      pl->values = malloc((size_t)n * sizeof *pl->values);
      if (!pl->values) return TM_ENOMEM;
      int i = 0;
      const cJSON *v;
      cJSON_ArrayForEach(v, vals) {
        if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble)) {
          char p[64];
          snprintf(p, sizeof p, "/sweep/values/%d", i);
          tm_errors_add(errs, p, "must be a finite number");
        }
        pl->values[i++] = cJSON_IsNumber(v) ? v->valuedouble : 0;
      }
      pl->n = n;
    }
  } else if (range) {
    const char *need[] = {"/sweep/from", "/sweep/to", "/sweep/step"};
    bool all = true;
    for (int i = 0; i < 3; i++)
      if (!tm_json_has(scene, need[i])) {
        tm_errors_add(errs, need[i], "is required with from/to/step (a number)");
        all = false;
      }
    if (all) {
      double a = tm_json_num_range(scene, "/sweep/from", NAN, -INFINITY, false,
                                   INFINITY, false, errs);
      double b = tm_json_num_range(scene, "/sweep/to", NAN, -INFINITY, false, INFINITY,
                                   false, errs);
      double s = tm_json_num_range(scene, "/sweep/step", NAN, 0, true, INFINITY, false,
                                   errs);
      if (isfinite(a) && isfinite(b) && isfinite(s)) {
        double cnt = floor(fabs(b - a) / s + 1e-9) + 1;
        if (cnt > TM_SWEEP_MAX_POINTS) {
          tm_errors_add(errs, "/sweep/step",
                        "gives %.0f points; a sweep has at most %d (raise the step)",
                        cnt, TM_SWEEP_MAX_POINTS);
        } else {
          pl->n = (int)cnt;
          pl->values = malloc((size_t)pl->n * sizeof *pl->values);
          if (!pl->values) return TM_ENOMEM;
          double dir = b >= a ? 1 : -1;
          /* a + i*step, not accumulated: no drift; snapped to 12 digits so
           * 0.05 + 2*0.05 prints as 0.15. */
          for (int i = 0; i < pl->n; i++) {
            double v = a + dir * i * s;
            double sc = pow(10, 12 - ceil(log10(fabs(v) + 1e-300)));
            if (v != 0 && isfinite(sc)) v = round(v * sc) / sc;
            pl->values[i] = v;
          }
        }
      }
    }
  } else {
    tm_errors_add(errs, "/sweep", "needs values: [..] or from, to and step");
  }
  if (pl->n > 0 && (double)pl->n * pl->replicates > TM_SWEEP_MAX_RUNS)
    tm_errors_add(errs, "/sweep/replicates",
                  "%d points x %d replicates is %d runs; a sweep has at most %d "
                  "(fewer points or replicates)", pl->n, pl->replicates,
                  pl->n * pl->replicates, TM_SWEEP_MAX_RUNS);
  return errs->count > before ? TM_EINVAL : TM_OK;
}

static double base_seed(const cJSON *scene) { return study_base_seed(scene); }

/* The point scene of replicate r: replicate 0 is the scene as given (so a
 * sweep without replicates is unchanged); replicate r >= 1 sets seed + r. */
static cJSON *replicate_scene(const cJSON *scene, const char *pointer, double value, int r) {
  return study_scene_at(scene, pointer, value, r);
}

cJSON *tm_sweep_point_scene(const cJSON *scene, double value) {
  char ptr[128];
  const char *param = tm_json_str(scene, "/sweep/parameter", NULL, NULL);
  if (!param || !study_dotted_to_pointer(param, ptr, sizeof ptr)) return NULL;
  return study_scene_at(scene, ptr, value, 0);
}

tm_status tm_sweep_check(const tm_engine_ops *eng, const cJSON *scene,
                         tm_estimate *est, tm_errors *errs) {
  sweep_plan pl;
  tm_status st = plan_read(scene, &pl, errs);
  if (st != TM_OK) {
    free(pl.values);
    return st;
  }
  memset(est, 0, sizeof *est);
  size_t before = errs->count;
  for (int i = 0; i < pl.n && errs->count - before < 20; i++) {
    cJSON *pt = tm_sweep_point_scene(scene, pl.values[i]);
    if (!pt) {
      tm_errors_add(errs, "/sweep/parameter",
                    "\"%.80s\" cannot be set in this scene (a part of the path is "
                    "not an object)", pl.param);
      break;
    }
    tm_errors perr = {0};
    /* the point scene must satisfy the schema too: the swept field may be
     * one that is not a number (a label, an enum) */
    tm_schema_validate(pt, &perr);
    if (perr.count > 0 || eng->validate(pt, &perr) != TM_OK || perr.count > 0) {
      /* Each problem of a point is reported at the swept parameter's pointer
       * (sweep.h), with the value, and the field at fault when it is another
       * one (a cross-field rule). */
      for (size_t k = 0; k < perr.count; k++) {
        if (strcmp(perr.items[k].pointer, pl.pointer) == 0)
          tm_errors_add(errs, pl.pointer, "at sweep value %s = %g: %s", pl.param,
                        pl.values[i], perr.items[k].detail);
        else
          tm_errors_add(errs, pl.pointer, "at sweep value %s = %g: %s %s", pl.param,
                        pl.values[i], perr.items[k].pointer[0] ? perr.items[k].pointer : "the scene",
                        perr.items[k].detail);
      }
    } else {
      tm_estimate e = {0};
      if (eng->estimate(pt, &e) == TM_OK) {
        est->elements = fmax(est->elements, e.elements);
        est->steps += e.steps;
        est->bytes = fmax(est->bytes, e.bytes);
        est->seconds += e.seconds;
        if (!est->driver[0]) {
          memcpy(est->driver, e.driver, sizeof est->driver);
          memcpy(est->driver_size, e.driver_size, sizeof est->driver_size);
          memcpy(est->driver_steps, e.driver_steps, sizeof est->driver_steps);
        }
      }
    }
    tm_errors_free(&perr);
    cJSON_Delete(pt);
  }
  /* Replicates: the same point scenes with seeds seed+1 .. seed+R-1; only the
   * seed changes, so checking the largest seed on one point suffices. */
  if (pl.replicates > 1 && pl.n > 0 && errs->count == before) {
    cJSON *pt = replicate_scene(scene, pl.pointer, pl.values[0], pl.replicates - 1);
    tm_errors perr = {0};
    if (pt && (eng->validate(pt, &perr) != TM_OK || perr.count > 0))
      for (size_t k = 0; k < perr.count; k++)
        tm_errors_add(errs, "/sweep/replicates", "replicate %d runs with seed %.0f: %s %s",
                      pl.replicates - 1, base_seed(scene) + pl.replicates - 1,
                      perr.items[k].pointer[0] ? perr.items[k].pointer : "the scene",
                      perr.items[k].detail);
    tm_errors_free(&perr);
    cJSON_Delete(pt);
    est->steps *= pl.replicates;
    est->seconds *= pl.replicates;
  }
  /* Runs go concurrently: peak memory is one run's times the threads. */
  int th = omp_get_max_threads();
  int runs = pl.n * pl.replicates;
  est->bytes *= th < runs ? th : runs;
  free(pl.values);
  return errs->count > before ? TM_EINVAL : TM_OK;
}

/* Prominence of extremum i in y (sign +1 for maxima, -1 for minima); *col
 * gets the index of its key col (the higher of the two lowest points on the
 * way to higher ground, or the sweep's end). */
static double prominence(const double *y, int n, int i, int sign, int *col) {
  double p = sign * y[i];
  double lmin = p, rmin = p;
  int li = i, ri = i;
  for (int j = i - 1; j >= 0; j--) {
    double v = sign * y[j];
    if (v > p) break;
    if (v < lmin) lmin = v, li = j;
  }
  for (int j = i + 1; j < n; j++) {
    double v = sign * y[j];
    if (v > p) break;
    if (v < rmin) rmin = v, ri = j;
  }
  *col = lmin >= rmin ? li : ri;
  return p - fmax(lmin, rmin);
}

/* ---- the sweep as a study kind (engine/study/study_impl.h) -------------------
 * Child k is point k / R, replicate k % R; all children go in one batch. */

typedef struct {
  sweep_plan pl;
} sweep_data;

/* The summary of child k, NULL when it is not back or failed. */
static const cJSON *child_summary(const tm_study *s, int k) {
  const cJSON *d = study_doc(s, k);
  return d ? cJSON_GetObjectItemCaseSensitive(d, "summary") : NULL;
}

/* The replicate mean of every numeric summary value, and for R >= 2 its
 * standard error as "<key>_stderr" (sample standard deviation / sqrt(R));
 * other values are taken from replicate 0. Accumulated in replicate order, so
 * the result does not depend on the thread count. */
static cJSON *summary_mean(const tm_study *s, int k0, int R) {
  const cJSON *s0 = child_summary(s, k0);
  if (!s0) return NULL;
  cJSON *out = cJSON_CreateObject();
  if (!out) return NULL;
  const cJSON *it;
  cJSON_ArrayForEach(it, s0) {
    if (!it->string) continue;
    if (!cJSON_IsNumber(it) || R < 2) {
      cJSON_AddItemToObject(out, it->string, cJSON_Duplicate(it, 1));
      continue;
    }
    double sum = 0, sq = 0;
    int m = 0;
    for (int r = 0; r < R; r++) {
      const cJSON *sr = child_summary(s, k0 + r);
      const cJSON *v = sr ? cJSON_GetObjectItemCaseSensitive(sr, it->string) : NULL;
      if (cJSON_IsNumber(v) && isfinite(v->valuedouble)) {
        sum += v->valuedouble;
        m++;
      }
    }
    double mean = m ? sum / m : NAN;
    for (int r = 0; r < R && m; r++) {
      const cJSON *sr = child_summary(s, k0 + r);
      const cJSON *v = sr ? cJSON_GetObjectItemCaseSensitive(sr, it->string) : NULL;
      if (cJSON_IsNumber(v) && isfinite(v->valuedouble))
        sq += (v->valuedouble - mean) * (v->valuedouble - mean);
    }
    tm_json_set_num(out, it->string, mean);
    char key[96];
    snprintf(key, sizeof key, "%.80s_stderr", it->string);
    if (!cJSON_GetObjectItemCaseSensitive(s0, key))
      tm_json_set_num(out, key, m >= 2 ? sqrt(sq / (m - 1) / m) : 0);
  }
  return out;
}

static tm_status sweep_kind_check(const cJSON *body, int *max_children, cJSON **proto,
                                  tm_errors *errs) {
  sweep_plan pl;
  tm_status st = plan_read(body, &pl, errs);
  *max_children = pl.n * pl.replicates;
  *proto = NULL;
  free(pl.values);
  return st;
}

static tm_status sweep_kind_create(tm_study *s, void **data, tm_errors *errs) {
  sweep_data *d = calloc(1, sizeof *d);
  if (!d) return TM_ENOMEM;
  *data = d;
  return plan_read(study_body(s), &d->pl, errs);
}

static tm_status sweep_kind_next(tm_study *s, void *data) {
  sweep_data *d = data;
  if (tm_study_issued(s) > 0) return TM_OK; /* one batch */
  int R = d->pl.replicates;
  for (int k = 0; k < d->pl.n * R; k++) {
    tm_status st = study_add(s, replicate_scene(study_body(s), d->pl.pointer,
                                                d->pl.values[k / R], k % R));
    if (st != TM_OK) return st;
  }
  return TM_OK;
}

static int sweep_kind_expected(const tm_study *s, const void *data) {
  (void)s;
  const sweep_data *d = data;
  return d->pl.n * d->pl.replicates;
}

static void sweep_kind_destroy(void *data) {
  sweep_data *d = data;
  if (d) free(d->pl.values);
  free(d);
}

static const char *status_name(tm_status st) {
  return st == TM_OK ? "successful" : st == TM_ECANCELED ? "dismissed" : "failed";
}

/* Core onset for fill sweeps. Preferred: the engine's own value for the swept
 * field (summary.core_onset.<last path component>, e.g. core_onset.level);
 * otherwise the lowest point with a core, interpolated assuming the core area
 * grows quadratically past onset (sqrt(core) linear in the fill). */
static void sweep_core_onset(const tm_study *s, const sweep_plan *pl, const double *core,
                             cJSON *sw) {
  int n = pl->n;
  const char *key = strrchr(pl->param, '.');
  key = key ? key + 1 : pl->param;
  double onset = NAN;
  const char *method = NULL;
  const cJSON *s0 = child_summary(s, 0);
  const cJSON *ov = s0 ? tm_json_at(s0, "/core_onset") : NULL;
  ov = cJSON_IsObject(ov) ? cJSON_GetObjectItemCaseSensitive(ov, key) : NULL;
  if (cJSON_IsNumber(ov)) {
    onset = ov->valuedouble;
    method = "the engine's own core onset for the swept field (summary.core_onset)";
  } else {
    /* Walk the points in increasing fill: a from/to/step sweep may run
     * downwards and a values list may come in any order, and "the first
     * point with a core" means the lowest fill with one. */
    int *ord = malloc((size_t)n * sizeof *ord);
    double *xs = malloc((size_t)n * sizeof *xs), *cs = malloc((size_t)n * sizeof *cs);
    int f = -1;
    if (ord && xs && cs) {
      for (int i = 0; i < n; i++) { /* stable insertion sort, n <= 1000 */
        int j = i;
        while (j > 0 && pl->values[ord[j - 1]] > pl->values[i]) {
          ord[j] = ord[j - 1];
          j--;
        }
        ord[j] = i;
      }
      for (int i = 0; i < n; i++) {
        xs[i] = pl->values[ord[i]];
        cs[i] = core[ord[i]];
      }
      for (int i = 0; i < n; i++)
        if (cs[i] > 0) {
          f = i;
          break;
        }
    }
    if (f > 0) {
      double x0 = xs[f - 1], x1 = xs[f];
      onset = 0.5 * (x0 + x1);
      if (f + 1 < n && cs[f + 1] > cs[f]) {
        double a = sqrt(cs[f]), b = sqrt(cs[f + 1]);
        double r = x1 - a * (xs[f + 1] - x1) / (b - a);
        onset = fmin(fmax(r, fmin(x0, x1)), fmax(x0, x1));
      }
      method = "interpolated between sweep points (sqrt of the core fraction "
               "linear in the fill)";
    } else if (f == 0) {
      onset = xs[0];
      method = "the lowest sweep point already has a core (onset at or below it)";
    }
    free(ord);
    free(xs);
    free(cs);
  }
  if (method) {
    cJSON_AddNumberToObject(sw, "core_onset", onset);
    cJSON_AddStringToObject(sw, "core_onset_method", method);
  }
}

static void sweep_extrema(const sweep_plan *pl, const double *y, const double *err, int R,
                          cJSON *sw) {
  int n = pl->n;
  int best = 0;
  double lo = y[0], hi = y[0];
  for (int i = 1; i < n; i++) {
    if (y[i] > y[best]) best = i;
    lo = fmin(lo, y[i]);
    hi = fmax(hi, y[i]);
  }
  cJSON *opt = cJSON_AddObjectToObject(sw, "optimum");
  cJSON_AddNumberToObject(opt, "value", pl->values[best]);
  tm_json_set_num(opt, pl->metric, y[best]);
  /* Between sweep points: the vertex of the parabola through the best
   * point and its two neighbours (kept within them). */
  if (best > 0 && best < n - 1) {
    double x0 = pl->values[best - 1], x1 = pl->values[best], x2 = pl->values[best + 1];
    double y0 = y[best - 1], y1 = y[best], y2 = y[best + 1];
    double den = (x0 - x1) * (x0 - x2) * (x1 - x2);
    double A = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den;
    double B = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den;
    if (A < 0 && den != 0) {
      double xv = -B / (2 * A);
      double lo_x = fmin(x0, x2), hi_x = fmax(x0, x2);
      tm_json_set_num(opt, "interpolated", fmin(fmax(xv, lo_x), hi_x));
    }
  }
  /* Interior local extrema only (a sweep's end is not a turning point),
   * kept when prominent. One run per point: >= 5 % of the range and >= 2x
   * the point's error estimate. Replicates: >= SWEEP_REP_SIGMAS standard
   * errors of (extremum - key col), both replicate means, and (below
   * SWEEP_REP_SIGNIFICANCE_ONLY replicates) >= the floor share of the
   * range. Every turning point is listed with its numbers. */
  cJSON *mx = cJSON_AddArrayToObject(sw, "maxima");
  cJSON *mn = cJSON_AddArrayToObject(sw, "minima");
  cJSON *tp = cJSON_AddArrayToObject(sw, "turning_points");
  for (int sign = 1; sign >= -1; sign -= 2)
    for (int i = 1; i < n - 1; i++) {
      bool ext = sign > 0 ? (y[i] > y[i - 1] && y[i] >= y[i + 1])
                          : (y[i] < y[i - 1] && y[i] <= y[i + 1]);
      if (!ext) continue;
      int col = i;
      double prom = prominence(y, n, i, sign, &col);
      double noise, thr;
      if (R > 1) {
        noise = sqrt(err[i] * err[i] + err[col] * err[col]);
        thr = SWEEP_REP_SIGMAS * noise;
        if (R < SWEEP_REP_SIGNIFICANCE_ONLY) thr = fmax(thr, SWEEP_REP_FLOOR * (hi - lo));
      } else {
        noise = err[i];
        thr = fmax(SWEEP_PROMINENCE * (hi - lo), 2 * err[i]);
      }
      bool kept = prom >= thr && hi > lo;
      if (kept) cJSON_AddItemToArray(sign > 0 ? mx : mn, cJSON_CreateNumber(pl->values[i]));
      cJSON *t = cJSON_CreateObject();
      cJSON_AddStringToObject(t, "kind", sign > 0 ? "maximum" : "minimum");
      cJSON_AddNumberToObject(t, "value", pl->values[i]);
      tm_json_set_num(t, pl->metric, y[i]);
      cJSON_AddNumberToObject(t, "prominence", prom);
      cJSON_AddNumberToObject(t, "col", pl->values[col]);
      cJSON_AddNumberToObject(t, "noise", noise);
      if (noise > 0) cJSON_AddNumberToObject(t, "sigmas", prom / noise);
      cJSON_AddNumberToObject(t, "share_of_range", hi > lo ? prom / (hi - lo) : 0);
      cJSON_AddBoolToObject(t, "kept", kept);
      cJSON_AddItemToArray(tp, t);
    }
  char rule[320];
  if (R >= SWEEP_REP_SIGNIFICANCE_ONLY)
    snprintf(rule, sizeof rule,
             "interior local extrema with prominence >= %g standard errors of the "
             "difference between the extremum and its key col (replicate means over "
             "%d seeds)", SWEEP_REP_SIGMAS, R);
  else if (R > 1)
    snprintf(rule, sizeof rule,
             "interior local extrema with prominence >= %g standard errors of the "
             "difference between the extremum and its key col (replicate means over "
             "%d seeds) and >= %g of the metric's range", SWEEP_REP_SIGMAS, R,
             SWEEP_REP_FLOOR);
  else
    snprintf(rule, sizeof rule,
             "interior local extrema with prominence >= %g of the metric's range "
             "and >= 2 error estimates", SWEEP_PROMINENCE);
  cJSON_AddStringToObject(sw, "extrema_rule", rule);
}

static tm_status sweep_kind_finish(tm_study *s, void *data, tm_result *out, tm_errors *errs) {
  sweep_data *d = data;
  const sweep_plan *pl = &d->pl;
  const cJSON *scene = study_body(s);
  int n = pl->n, R = pl->replicates;
  tm_status st = TM_OK;
  cJSON *sw = cJSON_AddObjectToObject(out->doc, "sweep");
  cJSON_AddStringToObject(sw, "parameter", pl->param);
  cJSON_AddStringToObject(sw, "metric", pl->metric);
  if (R > 1) {
    cJSON_AddNumberToObject(sw, "replicates", R);
    cJSON *sd = cJSON_AddArrayToObject(sw, "seeds");
    cJSON_AddItemToArray(sd, cJSON_CreateNumber(base_seed(scene)));
    cJSON_AddItemToArray(sd, cJSON_CreateNumber(base_seed(scene) + R - 1));
  }
  cJSON *pts = cJSON_AddArrayToObject(sw, "points");
  double *y = calloc((size_t)n, sizeof *y), *err = calloc((size_t)n, sizeof *err);
  double *core = calloc((size_t)n, sizeof *core);
  if (!y || !err || !core) st = TM_ENOMEM;
  int have_metric = 0, have_core = 0;
  for (int i = 0; i < n && y && err && core; i++) {
    int k0 = i * R;
    tm_status pst = TM_OK;
    for (int r = 0; r < R; r++) {
      tm_status cst = study_status(s, k0 + r);
      if (cst != TM_OK && pst == TM_OK) pst = cst;
      if (cst != TM_OK && st == TM_OK) {
        st = cst;
        tm_errors_add(errs, "", "at sweep value %s = %g%s: %s", pl->param, pl->values[i],
                      R > 1 ? " (a replicate)" : "",
                      study_message(s, k0 + r) ? study_message(s, k0 + r) : "failed");
      }
    }
    const cJSON *d0 = study_doc(s, k0);
    cJSON *p = cJSON_CreateObject();
    cJSON_AddNumberToObject(p, "value", pl->values[i]);
    cJSON_AddStringToObject(p, "status", status_name(pst));
    /* A failed replicate makes the point's mean meaningless: no summary. */
    cJSON *sum = pst == TM_OK ? summary_mean(s, k0, R) : NULL;
    const cJSON *fill = d0 ? cJSON_GetObjectItemCaseSensitive(d0, "fill") : NULL;
    if (sum) cJSON_AddItemToObject(p, "summary", sum);
    if (fill) cJSON_AddItemToObject(p, "fill", cJSON_Duplicate(fill, 1));
    const cJSON *mv = sum ? cJSON_GetObjectItemCaseSensitive(sum, pl->metric) : NULL;
    y[i] = cJSON_IsNumber(mv) ? mv->valuedouble : NAN;
    have_metric += cJSON_IsNumber(mv) && isfinite(mv->valuedouble);
    const cJSON *e = d0 ? cJSON_GetObjectItemCaseSensitive(d0, "error") : NULL;
    const cJSON *ev = e ? cJSON_GetObjectItemCaseSensitive(e, "estimate") : NULL;
    if (R == 1) {
      if (e) cJSON_AddItemToObject(p, "error", cJSON_Duplicate(e, 1));
      err[i] = cJSON_IsNumber(ev) ? ev->valuedouble : 0;
    } else {
      /* The measured scatter of the replicates replaces the per-run model of
       * the error; the runs' own mean estimate is kept next to it. */
      char key[96];
      snprintf(key, sizeof key, "%.80s_stderr", pl->metric);
      const cJSON *se = sum ? cJSON_GetObjectItemCaseSensitive(sum, key) : NULL;
      err[i] = cJSON_IsNumber(se) ? se->valuedouble : 0;
      double run_est = 0;
      for (int r = 0; r < R; r++) {
        const cJSON *dr = study_doc(s, k0 + r);
        const cJSON *er = dr ? tm_json_at(dr, "/error/estimate") : NULL;
        run_est += cJSON_IsNumber(er) ? er->valuedouble / R : 0;
      }
      cJSON *eo = cJSON_AddObjectToObject(p, "error");
      cJSON_AddNumberToObject(eo, "estimate", err[i]);
      cJSON_AddNumberToObject(eo, "run_estimate", run_est);
      char m[200];
      snprintf(m, sizeof m, "standard error of the mean of %s over %d replicates (seeds "
               "%.0f..%.0f); run_estimate: the runs' own mean error estimate", pl->metric, R,
               base_seed(scene), base_seed(scene) + R - 1);
      cJSON_AddStringToObject(eo, "method", m);
    }
    cJSON_AddItemToArray(pts, p);
    const cJSON *cv = sum ? cJSON_GetObjectItemCaseSensitive(sum, "core_fraction") : NULL;
    core[i] = cJSON_IsNumber(cv) ? cv->valuedouble : NAN;
    have_core += cJSON_IsNumber(cv);
  }
  study_total_cost(s, out);
  cJSON *cost = tm_json_obj(out->doc, "cost");
  tm_json_set_num(cost, "points", n);
  if (R > 1) tm_json_set_num(cost, "runs", n * R);
  if (y && err && core && have_metric == n && n > 0) sweep_extrema(pl, y, err, R, sw);
  bool fill_sweep = strncmp(pl->param, "fill.", 5) == 0;
  if (fill_sweep && core && have_core == n && n > 0) sweep_core_onset(s, pl, core, sw);
  /* The sweep's own row in the store: its optimum and core onset, as flat
   * numbers the listing can filter and sort on. */
  cJSON *summary = tm_json_obj(out->doc, "summary");
  const cJSON *ov = tm_json_at(sw, "/optimum/value");
  const cJSON *om = cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(sw, "optimum"), pl->metric);
  const cJSON *co = cJSON_GetObjectItemCaseSensitive(sw, "core_onset");
  if (cJSON_IsNumber(ov)) tm_json_set_num(summary, "optimum_value", ov->valuedouble);
  if (cJSON_IsNumber(om)) {
    char key[96];
    snprintf(key, sizeof key, "optimum_%.80s", pl->metric);
    tm_json_set_num(summary, key, om->valuedouble);
  }
  if (cJSON_IsNumber(co)) tm_json_set_num(summary, "core_onset", co->valuedouble);
  free(y);
  free(err);
  free(core);
  return st;
}

const study_kind tm_study_kind_sweep = {
    .name = "sweep",
    .check = sweep_kind_check,
    .create = sweep_kind_create,
    .next = sweep_kind_next,
    .finish = sweep_kind_finish,
    .expected = sweep_kind_expected,
    .destroy = sweep_kind_destroy,
};

tm_status tm_sweep_run(const tm_engine_ops *eng, const cJSON *scene,
                       const tm_run_opts *opts, tm_result *out, tm_errors *errs) {
  return tm_study_run(eng, scene, opts, out, errs);
}
