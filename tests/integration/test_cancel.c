/* Cancel: DELETE of an accepted job dismisses it at once; DELETE of a running
 * job dismisses it within 1 s (the engine is stopped between steps) and frees
 * the worker for the next job; a dismissed job stays dismissed and has no
 * results. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static int is(const cJSON *j, const char *state) {
  const char *s = th_str(j, "status");
  return s && !strcmp(s, state);
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  th_resp r;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;

  char run_id[128], wait_id[128], path[256];
  if (!TH_CHECK(th_submit(&d, th_scene_long("cancel-running", 1), run_id, sizeof run_id) == 201,
                "long job accepted"))
    goto stop;
  if (!TH_CHECK(th_submit(&d, th_scene_long("cancel-waiting", 2), wait_id, sizeof wait_id) == 201,
                "second long job accepted"))
    goto stop;

  /* The first job runs; make sure it has made progress, so the cancel hits
   * the engine mid-run rather than at its start. */
  cJSON *j = th_wait_job(&d, run_id, "running,successful,failed", 20);
  TH_CHECK(is(j, "running"), "first job running (got %s)", th_str(j, "status"));
  cJSON_Delete(j);
  double t0 = th_now();
  while (th_now() - t0 < 10) {
    j = th_job(&d, run_id);
    double pr = th_num(j, "progress", 0);
    int running = is(j, "running");
    cJSON_Delete(j);
    if (!running || pr > 0) break;
    th_sleep_ms(50);
  }

  /* Accepted -> dismissed, immediately. */
  snprintf(path, sizeof path, "/jobs/%s", wait_id);
  j = th_job(&d, wait_id);
  TH_CHECK(is(j, "accepted"), "second job waits in accepted (got %s)", th_str(j, "status"));
  cJSON_Delete(j);
  th_delete(&d, path, &r);
  TH_CHECK(r.status == 200, "DELETE accepted job: status %ld, want 200", r.status);
  j = th_json(&r);
  th_check_status_info(j, "DELETE accepted job body");
  TH_CHECK(is(j, "dismissed"), "DELETE accepted job: body status %s, want dismissed",
           th_str(j, "status"));
  cJSON_Delete(j);
  th_resp_free(&r);
  j = th_job(&d, wait_id);
  TH_CHECK(is(j, "dismissed"), "accepted job is dismissed after DELETE (got %s)",
           th_str(j, "status"));
  cJSON_Delete(j);

  /* Running -> dismissed within 1 s. */
  snprintf(path, sizeof path, "/jobs/%s", run_id);
  j = th_job(&d, run_id);
  int still_running = is(j, "running");
  TH_CHECK(still_running, "long job still running when cancelled (got %s; make it longer)",
           th_str(j, "status"));
  cJSON_Delete(j);
  double tc = th_now();
  th_delete(&d, path, &r);
  TH_CHECK(r.status == 200 || r.status == 202, "DELETE running job: status %ld, want 200",
           r.status);
  th_resp_free(&r);
  j = th_wait_job(&d, run_id, "dismissed,successful,failed", 5);
  double dt = th_now() - tc;
  TH_CHECK(is(j, "dismissed"), "running job dismissed (got %s)", th_str(j, "status"));
  TH_CHECK(dt <= 1.0, "running job dismissed after %.3f s, want <= 1 s", dt);
  th_note("running job dismissed %.3f s after DELETE", dt);
  TH_CHECK(th_str(j, "finished") != NULL, "dismissed job has a finished time");
  cJSON_Delete(j);

  /* The worker is free again: health shows it idle, a small job completes. */
  double busy = th_wait_idle(&d, 2);
  TH_CHECK(busy == 0, "busy_workers back to 0 after the cancel (got %g)", busy);
  char small_id[128];
  if (TH_CHECK(th_submit(&d, th_scene_small("cancel-after", 3), small_id, sizeof small_id) == 201,
               "small job after cancel accepted")) {
    /* With one worker, the small job can only run if the cancelled engine
     * really stopped (the long job had seconds of work left). */
    double ts = th_now();
    j = th_wait_job(&d, small_id, "successful,failed,dismissed", 30);
    TH_CHECK(is(j, "successful"), "small job after cancel succeeds (got %s)", th_str(j, "status"));
    TH_CHECK(th_now() - ts < 3.0, "small job after cancel took %.2f s: the worker was not freed",
             th_now() - ts);
    cJSON_Delete(j);
  }

  /* A dismissed job stays dismissed: a second DELETE does not revive it,
   * its results are not there. */
  th_delete(&d, path, &r);
  TH_CHECK(r.status == 200 || r.status == 404 || r.status == 410,
           "second DELETE of a dismissed job: status %ld", r.status);
  th_resp_free(&r);
  th_sleep_ms(200);
  j = th_job(&d, run_id);
  TH_CHECK(j == NULL || is(j, "dismissed"), "dismissed job not revived (got %s)",
           th_str(j, "status"));
  cJSON_Delete(j);
  snprintf(path, sizeof path, "/jobs/%s/results", run_id);
  th_get(&d, path, &r);
  cJSON_Delete(th_check_problem(&r, 404, 409, "GET results of a dismissed job"));
  th_resp_free(&r);
  th_get(&d, "/jobs?state=dismissed", &r);
  {
    cJSON *l = th_json(&r);
    TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")) == 2,
             "GET /jobs?state=dismissed lists the 2 cancelled jobs (got %d)",
             cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")));
    cJSON_Delete(l);
  }
  th_resp_free(&r);

  th_get(&d, "/metrics", &r);
  TH_CHECK(r.body && strstr(r.body, "tumbler_jobs{state=\"dismissed\"} 2"),
           "metrics count the 2 dismissed jobs");
  TH_CHECK(r.body && strstr(r.body, "tumbler_jobs{state=\"running\"} 0"),
           "metrics show no running job");
  th_resp_free(&r);

stop:;
  int code = th_daemon_stop(&d);
  TH_CHECK(code == 0, "SIGTERM: exit 0 (got %d)", code);
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_cancel");
}
