/* Shared by tests/bench/studies/bench_optimum.c and the ctest check
 * tests/validation/studies/test_optimum.c: run a scene in process, and the
 * dense sweep's smoothed optimum (the reference the optimum study is
 * compared with). */
#ifndef TM_OPTIMUM_REF_H
#define TM_OPTIMUM_REF_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

/* The dense sweep's optimum smoothed: the vertex of the least-squares
 * parabola through its points within +-0.04 of its best point (9 points),
 * the same estimator the study applies to its own evaluations; the best
 * point itself when the parabola does not open downwards there. */
static inline double sweep_smoothed(const cJSON *sw, double best) {
  double S[5] = {0}, T[3] = {0};
  const cJSON *p;
  cJSON_ArrayForEach(p, tm_json_at(sw, "/sweep/points")) {
    double x = tm_json_num(p, "/value", NAN, NULL);
    double y = tm_json_num(p, "/summary/efficiency", NAN, NULL);
    if (!(fabs(x - best) <= 0.04 + 1e-9) || isnan(y)) continue;
    double u = (x - best) / 0.04, q = 1;
    for (int k = 0; k < 5; k++) {
      S[k] += q;
      if (k < 3) T[k] += q * y;
      q *= u;
    }
  }
  double A[3][3] = {{S[0], S[1], S[2]}, {S[1], S[2], S[3]}, {S[2], S[3], S[4]}}, c[3];
#define DET(M) (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - \
                M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) + \
                M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))
  double det = DET(A);
  if (fabs(det) < 1e-300) return best;
  for (int col = 0; col < 3; col++) {
    double B[3][3];
    memcpy(B, A, sizeof B);
    for (int r = 0; r < 3; r++) B[r][col] = T[r];
    c[col] = DET(B) / det;
  }
  if (c[2] >= 0) return best;
  double u = -c[1] / (2 * c[2]);
  return u < -1 || u > 1 ? best : best + 0.04 * u;
}

static inline cJSON *run(const char *text, double *wall) {
  cJSON *scene = cJSON_Parse(text);
  tm_result r;
  tm_errors e = {0};
  tm_result_init(&r);
  tm_run_opts o = {.threads = 0};
  double t0 = tm_clock_wall();
  tm_status st = tm_scene_check(scene, NULL, NULL, &e) == TM_OK ? tm_run(scene, &o, &r, &e)
                                                               : TM_EINVAL;
  *wall = tm_clock_wall() - t0;
  if (st != TM_OK)
    for (size_t i = 0; i < e.count; i++)
      fprintf(stderr, "  %s: %s\n", e.items[i].pointer, e.items[i].detail);
  cJSON *doc = st == TM_OK ? r.doc : NULL;
  if (doc) r.doc = NULL;
  tm_result_free(&r);
  tm_errors_free(&e);
  cJSON_Delete(scene);
  return doc;
}


/* The body of a Table 1 scene (geometric, delta 8 deg, 10 revolutions,
 * efficiency only) for a container, without the closing brace. */
static inline void table1_scene(char *out, size_t cap, const char *container, int cells) {
  snprintf(out, cap,
           "{\"engine\": \"geometric\", \"container\": %s, \"rotation\": {\"revolutions\": "
           "10}, \"material\": {\"dynamic_angle\": 60, \"static_angle\": 52}, "
           "\"resolution\": {\"cells\": %d}, \"outputs\": [\"efficiency\"], \"seed\": 1",
           container, cells);
}

#endif
