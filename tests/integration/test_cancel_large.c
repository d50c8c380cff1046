/* Cancellation within a second at any size (issue #12 item 3): a large job
 * of each engine whose step is bounded by work (geometric: one avalanche;
 * drum3d: at most D3_STEP_MOVES particle moves) runs in the real daemon, is
 * cancelled by DELETE once it reports progress (its init is done), and must
 * be dismissed, and its worker free, within 1 s; a geometric job at the
 * largest grid is cancelled during its set-up. dem: at most
 * 2e6 particle-steps per step (engine/dem). The hybrid's large case is in
 * test_hybrid.c. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static const struct {
  const char *engine, *scene;
  int in_setup; /* cancelled while it sets up (progress still 0), not mid-run */
} LARGE[] = {
  /* 1.3e7 cells, hours of avalanches (the estimate limit allows it). */
  { "geometric", "{\"engine\":\"geometric\",\"label\":\"cancel-large geometric\","
                 "\"container\":{\"shape\":\"circle\",\"radius\":0.1},\"fill\":{\"level\":0.5},"
                 "\"rotation\":{\"revolutions\":2000},\"resolution\":{\"cells\":4096},"
                 "\"outputs\":[\"interface\"],\"seed\":1}", 0 },
  /* 1.96e8 cells (max-elements 2e8): the set-up alone (grid, fill, layout)
   * was 4.2 s of CPU in one unit; now units of GEO_SETUP_CELLS cells. */
  { "geometric", "{\"engine\":\"geometric\",\"label\":\"cancel-large geometric set-up\","
                 "\"container\":{\"shape\":\"circle\",\"radius\":0.1},\"fill\":{\"level\":0.5},"
                 "\"rotation\":{\"revolutions\":500},\"resolution\":{\"cells\":14000},"
                 "\"outputs\":[\"interface\"],\"seed\":1}", 1 },
  /* 5e6 particles: a batch of 64 avalanches was 3e8 particle moves, about
   * 3 s of one core, in one step before the bound. */
  { "drum3d", "{\"engine\":\"drum3d\",\"label\":\"cancel-large drum3d\","
              "\"container\":{\"shape\":\"cylinder\",\"radius\":0.05,\"length\":0.2},"
              "\"fill\":{\"level\":0.4},\"rotation\":{\"revolutions\":40},"
              "\"resolution\":{\"particles\":5000000,\"slices\":16},\"outputs\":[\"centroid\"],"
              "\"seed\":1}", 0 },
  /* 2e5 particles: a dem step is at most DEM_UNIT_PARTICLE_STEPS (2e6),
   * about 10 of its time steps here, not thousands. */
  { "dem", "{\"engine\":\"dem\",\"label\":\"cancel-large dem\","
           "\"species\":[{\"name\":\"glass\",\"radius\":0.001,\"density\":2500,"
           "\"youngs_modulus\":1e7,\"count\":200000}],"
           "\"container\":{\"shape\":\"cylinder\",\"radius\":0.1,\"length\":0.1,"
           "\"end_walls\":\"fixed\"},\"fill\":{\"method\":\"lattice\"},"
           "\"rotation\":{\"rpm\":10,\"revolutions\":0.02},\"dem\":{\"settle\":{\"max_time\":0.1}},"
           "\"outputs\":[\"kinetic_energy\"],\"seed\":1}", 0 },
};

static int is(const cJSON *j, const char *state) {
  const char *s = th_str(j, "status");
  return s && !strcmp(s, state);
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  /* in-process jobs: the engine's own checks between steps are what stop
   * it (a worker process would simply be killed) */
  th_daemon_arg(&d, "--isolation");
  th_daemon_arg(&d, "thread");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  for (size_t k = 0; k < sizeof LARGE / sizeof LARGE[0]; k++) {
    const char *eng = LARGE[k].engine;
    char id[128], path[256];
    if (!TH_CHECK(th_submit(&d, LARGE[k].scene, id, sizeof id) == 201, "%s: large job accepted",
                  eng))
      continue;
    /* Wait until it has made progress: the init (allocation, filling) is
     * behind it and the step loop, where cancellation is checked, runs. */
    double t0 = th_now(), pr = 0;
    int running = 0;
    while (th_now() - t0 < 60) {
      cJSON *j = th_job(&d, id);
      pr = th_num(j, "progress", 0);
      running = is(j, "running");
      cJSON_Delete(j);
      if (!running && th_now() - t0 > 5) break;
      if (running && (pr > 0 || LARGE[k].in_setup)) break;
      th_sleep_ms(50);
    }
    if (!TH_CHECK(running && (pr > 0 || LARGE[k].in_setup),
                  "%s: large job running with progress (progress %g)", eng, pr))
      continue;
    th_sleep_ms(300); /* mid-step (or mid-set-up), not at its start */
    snprintf(path, sizeof path, "/jobs/%s", id);
    th_resp r;
    double tc = th_now();
    th_delete(&d, path, &r);
    TH_CHECK(r.status == 200 || r.status == 202, "%s: DELETE running job: status %ld", eng,
             r.status);
    th_resp_free(&r);
    cJSON *j = th_wait_job(&d, id, "dismissed,successful,failed", 10);
    double dt = th_now() - tc;
    TH_CHECK(is(j, "dismissed"), "%s: large job dismissed (got %s)", eng, th_str(j, "status"));
    TH_CHECK(dt <= 1.0, "%s: large job dismissed %.3f s after DELETE, want <= 1 s", eng, dt);
    cJSON_Delete(j);
    /* The status flips at once; what takes the engine's step is the worker
     * coming free, which is what a second job waits for. */
    double busy = th_wait_idle(&d, 10);
    double df = th_now() - tc;
    TH_CHECK(busy == 0 && df <= 1.0, "%s: worker free %.3f s after DELETE, want <= 1 s", eng, df);
    th_note("%s: dismissed %.3f s, worker free %.3f s after DELETE (progress was %.1f %%)", eng, dt,
            df, pr);
  }
  int code = th_daemon_stop(&d);
  TH_CHECK(code == 0, "SIGTERM: exit 0 (got %d)", code);
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_cancel_large");
}
