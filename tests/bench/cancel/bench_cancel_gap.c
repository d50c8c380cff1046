/* The largest gap between cancellation checks (issue #12 item 3): drives an
 * engine op by op on a scene file, as the run driver does, and prints the
 * time of init, of the longest step, of destroy, and the step count. The
 * driver checks for cancellation before every step, so the longest of these
 * is the longest a DELETE can wait. Usage: bench_cancel_gap SCENE.json
 * [max_seconds] (stops stepping after max_seconds, default 20). */
#include <gsl/gsl_errno.h>
#include <stdio.h>
#include <stdlib.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  gsl_set_error_handler_off();
  FILE *f = fopen(argv[1], "rb");
  if (!f) return 2;
  static char buf[1 << 20];
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  fclose(f);
  size_t off = 0;
  cJSON *sc = tm_scene_parse(buf, n, &off);
  double budget = argc > 2 ? atof(argv[2]) : 20;
  tm_errors e = { 0 };
  tm_limits lim = tm_limits_default();
  if (!sc || tm_scene_check(sc, &lim, NULL, &e) != TM_OK) {
    for (size_t i = 0; i < e.count; i++)
      fprintf(stderr, "%s: %s\n", e.items[i].pointer, e.items[i].detail);
    return 1;
  }
  const tm_engine_ops *eng = tm_engine_find(tm_json_str(sc, "/engine", "", NULL));
  double t0 = tm_clock_wall(), c0 = tm_clock_cpu();
  void *state = NULL;
  tm_status st = eng->init(sc, &state, &e);
  double t_init = tm_clock_wall() - t0, c_init = tm_clock_cpu() - c0;
  double worst = 0, worst_cpu = 0, p = 0;
  long steps = 0, worst_at = 0;
  double start = tm_clock_wall();
  while (st == TM_OK && tm_clock_wall() - start < budget) {
    double a = tm_clock_wall(), ac = tm_clock_cpu();
    bool done = false;
    st = eng->step(state, &p, &done, &e);
    double dt = tm_clock_wall() - a, dc = tm_clock_cpu() - ac;
    steps++;
    if (dt > worst) worst = dt, worst_cpu = dc, worst_at = steps;
    if (st != TM_OK || done) break;
  }
  double d0 = tm_clock_wall();
  eng->destroy(state);
  double t_destroy = tm_clock_wall() - d0;
  printf("%s: init %.3f s (cpu %.3f), longest step %.3f s (cpu %.3f, step %ld of %ld, progress "
         "%.4f), destroy %.3f s\n",
         argv[1], t_init, c_init, worst, worst_cpu, worst_at, steps, p, t_destroy);
  cJSON_Delete(sc);
  tm_errors_free(&e);
  return 0;
}
