/* The precession study's fit (engine/study/precession.c) against the closed
 * form of a least-squares line: a synthetic engine emits interface_angle
 * series y = a + b x + e_k (b from the fill and the material's friction,
 * e_k a fixed non-random wobble) and the study's theta_p and its standard
 * error must equal slope = Sxy / Sxx and se = sqrt(SSE / (n - 2) / Sxx) over
 * the points with x >= fit_from, computed here by hand (not by GSL), to
 * 1e-9; every material x fill run is there, in order, and the summary names
 * the largest. Also: a run without angles (no core) reports a null theta_p
 * with a reason, not a failure. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/json.h"
#include "tumbler/study.h"

#include "../../check.h"

#define NPT 41 /* x = 0, 0.1, ..., 4 revolutions */

static double slope_of(double fill, double fric) { return fill >= 0.95 ? 0 : 10 * fric * (1 - fill); }
static double wobble(int k) { return 0.3 * sin(7.1 * k) + 0.1 * cos(2.3 * k * k); }

static tm_status sy_validate(const cJSON *s, tm_errors *e) {
  (void)s;
  (void)e;
  return TM_OK;
}
static tm_status sy_estimate(const cJSON *s, tm_estimate *est) {
  (void)s;
  memset(est, 0, sizeof *est);
  est->steps = est->elements = 1;
  return TM_OK;
}
static tm_status sy_init(const cJSON *s, void **st, tm_errors *e) {
  (void)e;
  double *v = malloc(2 * sizeof *v);
  *st = v;
  if (!v) return TM_ENOMEM;
  v[0] = tm_json_num(s, "/fill/level", NAN, NULL);
  v[1] = tm_json_num(s, "/species/0/friction", NAN, NULL);
  return TM_OK;
}
static tm_status sy_step(void *st, double *p, bool *done, tm_errors *e) {
  (void)st;
  (void)e;
  *p = 1;
  *done = true;
  return TM_OK;
}
static tm_status sy_finish(void *st, tm_result *r, tm_errors *e) {
  (void)e;
  double *v = st;
  if (v[0] < 0.55) return TM_OK; /* no core: no angles */
  cJSON *pts = tm_result_series(r, "interface_angle", "revolutions", "degrees");
  for (int k = 0; k < NPT; k++) tm_series_add(pts, 0.1 * k, 2 + slope_of(v[0], v[1]) * 0.1 * k + wobble(k));
  tm_json_set_num(r->doc, "summary.core_bed_fraction", 0.1);
  return TM_OK;
}
static void sy_destroy(void *st) { free(st); }
static const tm_engine_ops synth = {.name = "synthetic", .title = "synthetic angles",
                                    .validate = sy_validate, .estimate = sy_estimate,
                                    .init = sy_init, .step = sy_step, .finish = sy_finish,
                                    .destroy = sy_destroy};

/* The least-squares line by hand over x >= from. */
static void by_hand(double fill, double fric, double from, double *b, double *se, int *n) {
  double sx = 0, sy = 0;
  int m = 0;
  for (int k = 0; k < NPT; k++) {
    double x = 0.1 * k;
    if (x < from - 1e-9) continue;
    sx += x, sy += 2 + slope_of(fill, fric) * x + wobble(k), m++;
  }
  double mx = sx / m, my = sy / m, sxx = 0, sxy = 0;
  for (int k = 0; k < NPT; k++) {
    double x = 0.1 * k, y = 2 + slope_of(fill, fric) * x + wobble(k);
    if (x < from - 1e-9) continue;
    sxx += (x - mx) * (x - mx), sxy += (x - mx) * (y - my);
  }
  *b = sxy / sxx;
  double a = my - *b * mx, sse = 0;
  for (int k = 0; k < NPT; k++) {
    double x = 0.1 * k, y = 2 + slope_of(fill, fric) * x + wobble(k);
    if (x < from - 1e-9) continue;
    sse += (y - a - *b * x) * (y - a - *b * x);
  }
  *se = sqrt(sse / (m - 2) / sxx);
  *n = m;
}

int main(void) {
  const char *body_text =
      "{\"study\": \"precession\", \"scene\": {\"engine\": \"dem\", \"species\": [{\"radius\": "
      "0.001, \"friction\": 0.5, \"count\": 10}], \"rotation\": {\"revolutions\": 4}}, "
      "\"fills\": [0.5, 0.6, 0.75, 0.95], \"materials\": [{\"name\": \"low\", \"set\": "
      "{\"/species/0/friction\": 0.1}}, {\"name\": \"high\", \"set\": {\"/species/0/friction\": "
      "0.9}}], \"fit_from\": 1}";
  cJSON *body = cJSON_Parse(body_text);
  tm_result r;
  tm_errors e = {0};
  tm_result_init(&r);
  tm_run_opts o = {.threads = 1};
  tm_status rs = tm_study_run(&synth, body, &o, &r, &e);
  CHECK(rs == TM_OK, "synthetic precession study runs (%s)", tm_status_message(rs));
  for (size_t i = 0; i < e.count; i++) printf("  %s %s\n", e.items[i].pointer, e.items[i].detail);
  const cJSON *runs = tm_json_at(r.doc, "/study/precession/runs");
  CHECK(cJSON_GetArraySize(runs) == 8, "2 materials x 4 fills = 8 runs (%d)",
        cJSON_GetArraySize(runs));
  const double fills[] = {0.5, 0.6, 0.75, 0.95}, frics[] = {0.1, 0.9};
  double best = 0;
  for (int m = 0; m < 2; m++)
    for (int i = 0; i < 4; i++) {
      const cJSON *run = cJSON_GetArrayItem(runs, m * 4 + i);
      CHECK_STR(tm_json_str(run, "/material", "", NULL), m ? "high" : "low");
      CHECK_NEAR(tm_json_num(run, "/fill", NAN, NULL), fills[i], 0);
      const cJSON *tp = tm_json_at(run, "/theta_p_deg_per_rev");
      if (fills[i] < 0.55) {
        CHECK(cJSON_IsNull(tp), "no angles at fill 0.5: theta_p null");
        CHECK(tm_json_at(run, "/why") != NULL, "and a reason");
        continue;
      }
      double b, se;
      int n;
      by_hand(fills[i], frics[m], 1, &b, &se, &n);
      CHECK(cJSON_IsNumber(tp), "theta_p given");
      CHECK_NEAR(tm_json_num(run, "/theta_p_deg_per_rev", NAN, NULL), b, 1e-9);
      CHECK_NEAR(tm_json_num(run, "/stderr", NAN, NULL), se, 1e-9);
      CHECK_NEAR(tm_json_num(run, "/points", NAN, NULL), n, 0);
      CHECK(n == 31, "points from fit_from = 1 on: 31 (%d)", n);
      CHECK(cJSON_GetArraySize(tm_json_at(run, "/angles")) == NPT, "the angles kept");
      /* the wobble is small against the slope: the true slope within 4 se */
      CHECK(fabs(b - slope_of(fills[i], frics[m])) < 4 * se + 1e-12,
            "fit %g near the true slope %g (se %g)", b, slope_of(fills[i], frics[m]), se);
      if (fabs(b) > fabs(best)) best = b;
    }
  CHECK_NEAR(tm_json_num(r.doc, "/summary/theta_p_max_deg_per_rev", NAN, NULL), best, 1e-12);
  CHECK_NEAR(tm_json_num(r.doc, "/summary/theta_p_max_fill", NAN, NULL), 0.6, 0);
  int svg = 0;
  for (size_t k = 0; k < r.n_artifacts; k++) svg |= !strcmp(r.artifacts[k].name, "precession.svg");
  CHECK(svg, "precession.svg artifact");
  /* the fit helper: fewer than 3 points -> NAN */
  double xs[] = {0, 1, 2}, ys[] = {0, 1, 2}, b, se, a;
  CHECK(tm_study_precession_fit(xs, ys, 3, 1, &b, &se, &a) == 2 && isnan(b), "2 points: no fit");
  CHECK(tm_study_precession_fit(xs, ys, 3, 0, &b, &se, &a) == 3 && fabs(b - 1) < 1e-12 &&
            fabs(se) < 1e-12, "an exact line: slope 1, se 0");
  tm_result_free(&r);
  tm_errors_free(&e);
  cJSON_Delete(body);
  /* bad bodies name their field */
#define SP "\"species\": [{\"radius\": 0.001, \"mass_fraction\": 1}], \"container\": {\"shape\": \"slab\", \"radius\": 0.02}"
  const char *bad[][2] = {
      {"{\"study\": \"precession\", \"scene\": {\"engine\": \"geometric\", \"fill\": {\"level\": 0.6}}}",
       "/scene/engine"},
      {"{\"study\": \"precession\", \"scene\": {\"engine\": \"dem\", " SP ", \"rotation\": {\"revolutions\": 2}}, "
       "\"fills\": [0.7], \"fit_from\": 3}",
       "/fit_from"},
      {"{\"study\": \"precession\", \"scene\": {\"engine\": \"dem\", " SP "}, \"fills\": [0.7], "
       "\"materials\": [{\"set\": {\"species\": 1}}]}",
       "/materials/0/set/species"},
  };
  for (int i = 0; i < 3; i++) {
    cJSON *b2 = cJSON_Parse(bad[i][0]);
    tm_errors e2 = {0};
    CHECK(tm_study_check(b2, NULL, NULL, &e2) != TM_OK, "bad body %d refused", i);
    int hit = 0;
    for (size_t k = 0; k < e2.count; k++) hit |= !strcmp(e2.items[k].pointer, bad[i][1]);
    CHECK(hit, "bad body %d names %s", i, bad[i][1]);
    if (!hit)
      for (size_t k = 0; k < e2.count; k++) printf("  %s %s\n", e2.items[k].pointer, e2.items[k].detail);
    tm_errors_free(&e2);
    cJSON_Delete(b2);
  }
  return check_report("validation_studies_precession");
}
