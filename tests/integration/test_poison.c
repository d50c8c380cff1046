/* Poison jobs (issue 11, hardening): a job whose process dies while it runs
 * (here: kill -9 of the daemon, as a crashing engine would do) is run again
 * at the next start, but at most --max-attempts times in all; after the last
 * attempt dies it is failed with the reason instead of being started again,
 * and the daemon goes on with the other jobs. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static int serve_has(const char *bin, const char *opt) {
  const char *args[] = {"serve", "--help", NULL};
  char *out = NULL;
  th_run_cli(bin, args, NULL, &out, NULL);
  int has = out && strstr(out, opt) != NULL;
  free(out);
  return has;
}

static int running(th_daemon *d, const char *id, double timeout) {
  double t0 = th_now();
  while (th_now() - t0 < timeout) {
    cJSON *j = th_job(d, id);
    int r = th_str(j, "status") && !strcmp(th_str(j, "status"), "running") &&
            th_num(j, "progress", 0) >= 1;
    cJSON_Delete(j);
    if (r) return 1;
    th_sleep_ms(50);
  }
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  /* Without the option the daemon still runs the check (and fails on it). */
  if (serve_has(d.bin, "max-attempts")) {
    th_daemon_arg(&d, "--max-attempts");
    th_daemon_arg(&d, "3");
  }
  char id[64], other[64];
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  TH_CHECK(th_submit(&d, th_scene_long("poison", 9), id, sizeof id) == 201, "job accepted");
  for (int k = 1; k <= 3; k++) {
    if (!TH_CHECK(running(&d, id, 30), "attempt %d runs", k)) goto out;
    if (k == 3)
      TH_CHECK(th_submit(&d, th_scene_small("healthy", 1), other, sizeof other) == 201,
               "a healthy job queued behind it");
    TH_CHECK(th_daemon_signal(&d, SIGKILL, 5) == 128 + SIGKILL, "kill -9 during attempt %d", k);
    if (!TH_CHECK(th_daemon_start(&d) == 0, "restart %d", k)) goto out;
  }
  cJSON *j = th_job(&d, id);
  const char *st = th_str(j, "status"), *msg = th_str(j, "message");
  th_note("after 3 dead attempts: %s, attempts %g, message: %s", st, th_num(j, "attempts", 0),
          msg ? msg : "(none)");
  TH_CHECK(st && !strcmp(st, "failed"), "the job is failed after 3 dead attempts (got %s)", st ? st : "?");
  TH_CHECK(msg && strstr(msg, "poison") && strstr(msg, "3"), "its message says why");
  TH_CHECK(th_num(j, "attempts", 0) == 3, "attempts 3 (got %g)", th_num(j, "attempts", 0));
  cJSON_Delete(j);
  j = th_wait_job(&d, other, "successful,failed", 30);
  TH_CHECK(j && !strcmp(th_str(j, "status"), "successful"), "the healthy job runs (got %s)",
           th_str(j, "status"));
  cJSON_Delete(j);
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop");
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_poison");
}
