/* bench_isolation BIN [JOBS]: the same stream of small jobs through a daemon
 * with --isolation thread and with --isolation process, alternately, three
 * rounds each; prints the wall time from the first POST until the last job
 * ended, per job, and the ratio process / thread. Two kinds of job: tiny
 * (64 cells, 5 revolutions, PNG snapshots: the fork and the pipe dominate)
 * and medium (256 cells, 200 revolutions: the numerics dominate). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static double stream(const char *bin, const char *mode, const char *scene, int n) {
  th_daemon d;
  if (th_daemon_init(&d, bin) != 0) return -1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "2");
  th_daemon_arg(&d, "--isolation");
  th_daemon_arg(&d, mode);
  th_daemon_arg(&d, "--synchronous");
  th_daemon_arg(&d, "normal");
  if (th_daemon_start(&d) != 0) return -1;
  char(*ids)[64] = calloc((size_t)n, sizeof *ids);
  double t0 = th_now();
  for (int i = 0; i < n; i++) th_submit(&d, scene, ids[i], 64);
  for (int i = 0; i < n; i++) cJSON_Delete(th_wait_job(&d, ids[i], "successful,failed", 300));
  double t = th_now() - t0;
  th_daemon_stop(&d);
  th_daemon_cleanup(&d);
  free(ids);
  return t;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  int n = argc > 2 ? atoi(argv[2]) : 200;
  static char tiny[1024], medium[1024];
  snprintf(tiny, sizeof tiny, "%s", th_scene_small("bench", 1));
  snprintf(medium, sizeof medium,
           "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\",\"radius\":0.1},"
           "\"fill\":{\"level\":0.3},\"rotation\":{\"revolutions\":200},"
           "\"resolution\":{\"cells\":256},\"outputs\":[\"efficiency\"],\"seed\":1}");
  const char *names[2] = {"tiny", "medium"}, *sc[2] = {tiny, medium};
  int counts[2] = {n, n / 10 > 0 ? n / 10 : 1};
  for (int k = 0; k < 2; k++) {
    double best[2] = {1e30, 1e30};
    for (int round = 0; round < 3; round++)
      for (int m = 0; m < 2; m++) {
        double t = stream(argv[1], m ? "process" : "thread", sc[k], counts[k]);
        if (t > 0 && t < best[m]) best[m] = t;
      }
    printf("%-6s %4d jobs: thread %.3f s (%.2f ms/job), process %.3f s (%.2f ms/job), "
           "process/thread %.3f\n",
           names[k], counts[k], best[0], 1e3 * best[0] / counts[k], best[1],
           1e3 * best[1] / counts[k], best[1] / best[0]);
  }
  return 0;
}
