/* Crash recovery: kill -9 while a job runs, restart on the same SQLite file;
 * the job runs again (attempts 2) and ends with the same result as an
 * uninterrupted run of the same scene (engines are deterministic). Then a
 * SIGTERM while a job runs: exit 0 within the grace period, and the job is not
 * lost (it is finished or back in the queue after the restart). */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static int is(const cJSON *j, const char *state) {
  const char *s = th_str(j, "status");
  return s && !strcmp(s, state);
}

static cJSON *results(th_daemon *d, const char *id) {
  char path[256];
  th_resp r;
  snprintf(path, sizeof path, "/jobs/%s/results", id);
  cJSON *j = NULL;
  if (th_get(d, path, &r) == 200) j = th_json(&r);
  th_resp_free(&r);
  return j;
}

static int wait_progress(th_daemon *d, const char *id, double min_progress, double timeout) {
  double t0 = th_now();
  while (th_now() - t0 < timeout) {
    cJSON *j = th_job(d, id);
    int running = is(j, "running"), waiting = is(j, "accepted");
    double pr = th_num(j, "progress", 0);
    cJSON_Delete(j);
    if (running && pr >= min_progress) return 1;
    if (!running && !waiting && th_now() - t0 > 2) return 0;
    th_sleep_ms(50);
  }
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "2");
  th_daemon_arg(&d, "--threads-per-job");
  th_daemon_arg(&d, "1");
  th_daemon_arg(&d, "--grace");
  th_daemon_arg(&d, "2");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;

  char scene[2048], id[128], ref[128];
  snprintf(scene, sizeof scene, "%s", th_scene_long("crash", 5));
  if (!TH_CHECK(th_submit(&d, scene, id, sizeof id) == 201, "long job accepted")) goto stop;
  int mid = wait_progress(&d, id, 5, 30);
  TH_CHECK(mid, "long job reaches 5 %% progress while running");
  {
    cJSON *j = th_job(&d, id);
    th_note("kill -9 at progress %g (%s)", th_num(j, "progress", -1), th_str(j, "status"));
    TH_CHECK(is(j, "running"), "job still running at the kill (got %s; make it longer)",
             th_str(j, "status"));
    cJSON_Delete(j);
  }
  TH_CHECK(th_daemon_signal(&d, SIGKILL, 5) == 128 + SIGKILL, "kill -9");

  if (!TH_CHECK(th_daemon_start(&d) == 0, "restart on the same db")) goto out;
  {
    cJSON *j = th_job(&d, id);
    th_check_status_info(j, "job after restart");
    TH_CHECK(is(j, "accepted") || is(j, "running"),
             "job left running by the dead process is queued again (got %s)", th_str(j, "status"));
    cJSON_Delete(j);
  }
  /* The reference: the same scene, uninterrupted, beside it. */
  TH_CHECK(th_submit(&d, scene, ref, sizeof ref) == 201, "reference job accepted");
  cJSON *a = th_wait_job(&d, id, "successful,failed,dismissed", 70);
  cJSON *b = th_wait_job(&d, ref, "successful,failed,dismissed", 40);
  TH_CHECK(is(a, "successful"), "re-run job successful (got %s: %s)", th_str(a, "status"),
           th_str(a, "message") ? th_str(a, "message") : "");
  TH_CHECK(th_num(a, "attempts", 0) == 2, "re-run job has attempts 2 (got %g)",
           th_num(a, "attempts", 0));
  TH_CHECK(is(b, "successful"), "reference job successful (got %s)", th_str(b, "status"));
  TH_CHECK(th_num(b, "attempts", 0) == 1, "reference job has attempts 1");
  cJSON_Delete(a);
  cJSON_Delete(b);
  {
    cJSON *ra = results(&d, id), *rb = results(&d, ref);
    const char *keys[] = {"summary", "series", "fill", NULL};
    for (const char *const *k = keys; *k; k++) {
      const cJSON *x = cJSON_GetObjectItem(ra, *k), *y = cJSON_GetObjectItem(rb, *k);
      TH_CHECK(x && y && cJSON_Compare(x, y, 1), "'%s' of the re-run equals the reference",
               *k);
    }
    TH_CHECK(th_str(ra, "job") && !strcmp(th_str(ra, "job"), id), "results.job of the re-run");
    th_note("re-run efficiency %.17g, reference %.17g",
            th_num(cJSON_GetObjectItem(ra, "summary"), "efficiency", -1),
            th_num(cJSON_GetObjectItem(rb, "summary"), "efficiency", -1));
    cJSON_Delete(ra);
    cJSON_Delete(rb);
  }

  /* SIGTERM while a job runs: exit 0 within the 2 s grace (plus slack). */
  {
    char id2[128];
    if (TH_CHECK(th_submit(&d, th_scene_long("crash-term", 6), id2, sizeof id2) == 201,
                 "job for the SIGTERM check accepted")) {
      wait_progress(&d, id2, 1, 20);
      double t0 = th_now();
      int code = th_daemon_signal(&d, SIGTERM, 12);
      double dt = th_now() - t0;
      TH_CHECK(code == 0, "SIGTERM with a running job: exit %d, want 0", code);
      TH_CHECK(dt < 2 + 3, "SIGTERM took %.2f s with --grace 2", dt);
      th_note("SIGTERM with a running job: exit %d after %.2f s", code, dt);
      if (TH_CHECK(th_daemon_start(&d) == 0, "restart after SIGTERM")) {
        cJSON *j = th_job(&d, id2);
        TH_CHECK(is(j, "accepted") || is(j, "running") || is(j, "successful"),
                 "job interrupted by SIGTERM is not lost (got %s)", th_str(j, "status"));
        cJSON_Delete(j);
        char path[256];
        th_resp r;
        snprintf(path, sizeof path, "/jobs/%s", id2);
        th_delete(&d, path, &r);
        th_resp_free(&r);
      }
    }
  }

stop:;
  int code = th_daemon_stop(&d);
  TH_CHECK(code == 0, "SIGTERM: exit 0 (got %d)", code);
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_crash");
}
