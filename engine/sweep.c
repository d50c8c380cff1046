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

/* "fill.level" -> "/fill/level"; false on an empty or malformed path. */
static bool dotted_to_pointer(const char *dotted, char *out, size_t n) {
  size_t k = 0;
  if (!dotted || !*dotted || n < 2) return false;
  out[k++] = '/';
  for (const char *p = dotted; *p; p++) {
    if (k + 3 >= n) return false;
    if (*p == '.') {
      if (p[1] == 0 || p[1] == '.' || p == dotted) return false;
      out[k++] = '/';
    } else if (*p == '/' || *p == '~') {
      out[k++] = '~';
      out[k++] = *p == '/' ? '1' : '0';
    } else {
      out[k++] = *p;
    }
  }
  out[k] = 0;
  return true;
}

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
  else if (!dotted_to_pointer(pl->param, pl->pointer, sizeof pl->pointer) ||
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

/* The seed of replicate 0: the scene's own, else 1 (the engines' documented
 * default). */
static double base_seed(const cJSON *scene) {
  const cJSON *s = tm_json_at(scene, "/seed");
  return cJSON_IsNumber(s) ? s->valuedouble : 1;
}

/* The point scene of replicate r: replicate 0 is the scene as given (so a
 * sweep without replicates is unchanged); replicate r >= 1 sets seed + r. */
static cJSON *replicate_scene(const cJSON *scene, double value, int r) {
  cJSON *pt = tm_sweep_point_scene(scene, value);
  if (!pt || r == 0) return pt;
  cJSON *sd = cJSON_CreateNumber(base_seed(scene) + r);
  if (!sd) {
    cJSON_Delete(pt);
    return NULL;
  }
  if (cJSON_GetObjectItemCaseSensitive(pt, "seed"))
    cJSON_ReplaceItemInObjectCaseSensitive(pt, "seed", sd);
  else
    cJSON_AddItemToObject(pt, "seed", sd);
  return pt;
}

cJSON *tm_sweep_point_scene(const cJSON *scene, double value) {
  char ptr[128];
  const char *param = tm_json_str(scene, "/sweep/parameter", NULL, NULL);
  if (!param || !dotted_to_pointer(param, ptr, sizeof ptr)) return NULL;
  cJSON *pt = cJSON_Duplicate(scene, 1);
  if (!pt) return NULL;
  cJSON_DeleteItemFromObjectCaseSensitive(pt, "sweep");
  cJSON *num = cJSON_CreateNumber(value);
  bool ok = num && tm_json_put(pt, ptr, num);
  cJSON_Delete(num);
  if (!ok) {
    cJSON_Delete(pt);
    return NULL;
  }
  return pt;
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
    cJSON *pt = replicate_scene(scene, pl.values[0], pl.replicates - 1);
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

typedef struct {
  tm_result res;
  tm_errors errs;
  tm_status st;
} point_run;

/* The replicate mean of every numeric summary value, and for R >= 2 its
 * standard error as "<key>_stderr" (sample standard deviation / sqrt(R));
 * other values are taken from replicate 0. Accumulated in replicate order, so
 * the result does not depend on the thread count. */
static cJSON *summary_mean(point_run *rr, int R) {
  const cJSON *s0 = rr[0].res.doc ? tm_json_at(rr[0].res.doc, "/summary") : NULL;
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
      const cJSON *s = rr[r].res.doc ? tm_json_at(rr[r].res.doc, "/summary") : NULL;
      const cJSON *v = s ? cJSON_GetObjectItemCaseSensitive(s, it->string) : NULL;
      if (cJSON_IsNumber(v) && isfinite(v->valuedouble)) {
        sum += v->valuedouble;
        m++;
      }
    }
    double mean = m ? sum / m : NAN;
    for (int r = 0; r < R && m; r++) {
      const cJSON *s = rr[r].res.doc ? tm_json_at(rr[r].res.doc, "/summary") : NULL;
      const cJSON *v = s ? cJSON_GetObjectItemCaseSensitive(s, it->string) : NULL;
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

tm_status tm_sweep_run(const tm_engine_ops *eng, const cJSON *scene,
                       const tm_run_opts *opts, tm_result *out, tm_errors *errs) {
  sweep_plan pl;
  tm_status st = plan_read(scene, &pl, errs);
  if (st != TM_OK) {
    free(pl.values);
    return st;
  }
  int n = pl.n, R = pl.replicates, nr = n * R;
  point_run *runs = calloc((size_t)nr, sizeof *runs);
  cJSON **scenes = calloc((size_t)nr, sizeof *scenes);
  if (!runs || !scenes) {
    free(runs);
    free(scenes);
    free(pl.values);
    return TM_ENOMEM;
  }
  /* Run k is point k / R, replicate k % R. */
  for (int k = 0; k < nr; k++) scenes[k] = replicate_scene(scene, pl.values[k / R], k % R);
  tm_run_opts po = {0};
  if (opts) po = *opts;
  po.threads = 1;
  po.progress = NULL; /* the sweep reports progress per finished run */
  po.point = NULL;
  int done = 0;
  int threads = opts && opts->threads > 0 ? opts->threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic) num_threads(threads)
  for (int k = 0; k < nr; k++) {
    point_run *r = &runs[k];
    if (tm_result_init(&r->res) != TM_OK || !scenes[k]) {
      r->st = TM_ENOMEM;
      continue;
    }
    if (opts && opts->cancelled && opts->cancelled(opts->user)) {
      r->st = TM_ECANCELED;
      continue;
    }
    r->st = tm_run_single(eng, scenes[k], &po, &r->res, &r->errs);
#pragma omp critical(tm_sweep_progress)
    {
      done++;
      if (opts && opts->point && r->st == TM_OK) {
        const cJSON *mv = tm_json_at(r->res.doc, "/summary");
        mv = mv ? cJSON_GetObjectItemCaseSensitive(mv, pl.metric) : NULL;
        if (cJSON_IsNumber(mv)) opts->point(opts->user, pl.metric, pl.values[k / R], mv->valuedouble);
      }
      if (opts && opts->progress) opts->progress(opts->user, (double)done / nr);
    }
  }
  /* Collect in point order (independent of which thread ran what). */
  st = TM_OK;
  cJSON *sw = cJSON_AddObjectToObject(out->doc, "sweep");
  cJSON_AddStringToObject(sw, "parameter", pl.param);
  cJSON_AddStringToObject(sw, "metric", pl.metric);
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
  double steps = 0, moved = 0, cells = 0, cpu = 0;
  for (int i = 0; i < n && y && err && core; i++) {
    point_run *rr = &runs[i * R];
    tm_status pst = TM_OK;
    for (int r = 0; r < R; r++) {
      if (rr[r].st != TM_OK && pst == TM_OK) pst = rr[r].st;
      if (rr[r].st != TM_OK && st == TM_OK) {
        st = rr[r].st;
        for (size_t k = 0; k < rr[r].errs.count; k++)
          tm_errors_add(errs, rr[r].errs.items[k].pointer, "at sweep value %s = %g%s: %s",
                        pl.param, pl.values[i], R > 1 ? " (a replicate)" : "",
                        rr[r].errs.items[k].detail);
      }
      const cJSON *c = rr[r].res.doc ? tm_json_at(rr[r].res.doc, "/cost") : NULL;
      const cJSON *t;
      if ((t = tm_json_at(c, "/steps")) && cJSON_IsNumber(t)) steps += t->valuedouble;
      if ((t = tm_json_at(c, "/wedge_cells_moved")) && cJSON_IsNumber(t)) moved += t->valuedouble;
      if ((t = tm_json_at(c, "/cells")) && cJSON_IsNumber(t)) cells = fmax(cells, t->valuedouble);
      if ((t = tm_json_at(c, "/cpu_seconds")) && cJSON_IsNumber(t)) cpu += t->valuedouble;
    }
    cJSON *p = cJSON_CreateObject();
    cJSON_AddNumberToObject(p, "value", pl.values[i]);
    cJSON_AddStringToObject(p, "status", pst == TM_OK ? "successful"
                                         : pst == TM_ECANCELED ? "dismissed" : "failed");
    /* A failed replicate makes the point's mean meaningless: no summary. */
    cJSON *sum = pst == TM_OK ? summary_mean(rr, R) : NULL;
    const cJSON *fill = rr[0].res.doc ? tm_json_at(rr[0].res.doc, "/fill") : NULL;
    if (sum) cJSON_AddItemToObject(p, "summary", sum);
    if (fill) cJSON_AddItemToObject(p, "fill", cJSON_Duplicate(fill, 1));
    const cJSON *mv = sum ? cJSON_GetObjectItemCaseSensitive(sum, pl.metric) : NULL;
    y[i] = cJSON_IsNumber(mv) ? mv->valuedouble : NAN;
    have_metric += cJSON_IsNumber(mv) && isfinite(mv->valuedouble);
    const cJSON *e = rr[0].res.doc ? tm_json_at(rr[0].res.doc, "/error") : NULL;
    const cJSON *ev = e ? cJSON_GetObjectItemCaseSensitive(e, "estimate") : NULL;
    if (R == 1) {
      if (e) cJSON_AddItemToObject(p, "error", cJSON_Duplicate(e, 1));
      err[i] = cJSON_IsNumber(ev) ? ev->valuedouble : 0;
    } else {
      /* The measured scatter of the replicates replaces the per-run model of
       * the error; the runs' own mean estimate is kept next to it. */
      char key[96];
      snprintf(key, sizeof key, "%.80s_stderr", pl.metric);
      const cJSON *se = sum ? cJSON_GetObjectItemCaseSensitive(sum, key) : NULL;
      err[i] = cJSON_IsNumber(se) ? se->valuedouble : 0;
      double run_est = 0;
      for (int r = 0; r < R; r++) {
        const cJSON *er = rr[r].res.doc ? tm_json_at(rr[r].res.doc, "/error/estimate") : NULL;
        run_est += cJSON_IsNumber(er) ? er->valuedouble / R : 0;
      }
      cJSON *eo = cJSON_AddObjectToObject(p, "error");
      cJSON_AddNumberToObject(eo, "estimate", err[i]);
      cJSON_AddNumberToObject(eo, "run_estimate", run_est);
      char m[200];
      snprintf(m, sizeof m, "standard error of the mean of %s over %d replicates (seeds "
               "%.0f..%.0f); run_estimate: the runs' own mean error estimate", pl.metric, R,
               base_seed(scene), base_seed(scene) + R - 1);
      cJSON_AddStringToObject(eo, "method", m);
    }
    cJSON_AddItemToArray(pts, p);
    const cJSON *cv = sum ? cJSON_GetObjectItemCaseSensitive(sum, "core_fraction") : NULL;
    core[i] = cJSON_IsNumber(cv) ? cv->valuedouble : NAN;
    have_core += cJSON_IsNumber(cv);
  }
  /* The result says which outputs were computed: those of its points. */
  for (int k = 0; k < nr; k++) {
    const cJSON *o, *outs = runs[k].res.doc ? tm_json_at(runs[k].res.doc, "/outputs") : NULL;
    cJSON_ArrayForEach(o, outs)
      if (cJSON_IsString(o)) tm_result_mark_output(out, o->valuestring);
  }
  cJSON *cost = tm_json_obj(out->doc, "cost");
  tm_json_set_num(cost, "points", n);
  if (R > 1) tm_json_set_num(cost, "runs", nr);
  tm_json_set_num(cost, "cells", cells);
  tm_json_set_num(cost, "steps", steps);
  if (moved > 0) tm_json_set_num(cost, "wedge_cells_moved", moved);
  tm_json_set_num(cost, "points_cpu_seconds", cpu);
  if (y && err && core && have_metric == n && n > 0) {
    int best = 0;
    double lo = y[0], hi = y[0];
    for (int i = 1; i < n; i++) {
      if (y[i] > y[best]) best = i;
      lo = fmin(lo, y[i]);
      hi = fmax(hi, y[i]);
    }
    cJSON *opt = cJSON_AddObjectToObject(sw, "optimum");
    cJSON_AddNumberToObject(opt, "value", pl.values[best]);
    tm_json_set_num(opt, pl.metric, y[best]);
    /* Between sweep points: the vertex of the parabola through the best
     * point and its two neighbours (kept within them). */
    if (best > 0 && best < n - 1) {
      double x0 = pl.values[best - 1], x1 = pl.values[best], x2 = pl.values[best + 1];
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
        if (kept) cJSON_AddItemToArray(sign > 0 ? mx : mn, cJSON_CreateNumber(pl.values[i]));
        cJSON *t = cJSON_CreateObject();
        cJSON_AddStringToObject(t, "kind", sign > 0 ? "maximum" : "minimum");
        cJSON_AddNumberToObject(t, "value", pl.values[i]);
        tm_json_set_num(t, pl.metric, y[i]);
        cJSON_AddNumberToObject(t, "prominence", prom);
        cJSON_AddNumberToObject(t, "col", pl.values[col]);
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
  /* Core onset for fill sweeps. Preferred: the engine's own geometric value
   * (summary.core_onset, computed by bisection on the shape); otherwise the
   * first point with a core, interpolated assuming the core area grows
   * quadratically past onset (sqrt(core) linear in the fill). */
  bool fill_sweep = strcmp(pl.param, "fill.level") == 0 ||
                    strcmp(pl.param, "fill.mass_fraction") == 0;
  if (fill_sweep && core && have_core == n && n > 0) {
    const char *key = strcmp(pl.param, "fill.level") == 0 ? "level" : "mass_fraction";
    double onset = NAN;
    const char *method = NULL;
    const cJSON *s0 = runs[0].res.doc ? tm_json_at(runs[0].res.doc, "/summary/core_onset") : NULL;
    const cJSON *ov = s0 ? cJSON_GetObjectItemCaseSensitive(s0, key) : NULL;
    if (cJSON_IsNumber(ov)) {
      onset = ov->valuedouble;
      method = "the engine's geometric core onset (bisection on the container shape)";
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
          while (j > 0 && pl.values[ord[j - 1]] > pl.values[i]) {
            ord[j] = ord[j - 1];
            j--;
          }
          ord[j] = i;
        }
        for (int i = 0; i < n; i++) {
          xs[i] = pl.values[ord[i]];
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
  for (int i = 0; i < nr; i++) {
    tm_result_free(&runs[i].res);
    tm_errors_free(&runs[i].errs);
    cJSON_Delete(scenes[i]);
  }
  free(y);
  free(err);
  free(core);
  free(runs);
  free(scenes);
  free(pl.values);
  return st;
}
