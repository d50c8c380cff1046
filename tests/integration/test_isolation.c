/* A job's numerics cannot take the HTTP side down (issue 11, hardening):
 * each job runs in a worker process of its own (`--isolation process`, the
 * default). The test crashes that process from outside with SIGSEGV, as a
 * fault in an engine would: the daemon keeps answering at once, the job is
 * run again (attempts 2), and after --max-attempts deaths it is failed with
 * the reason; a job after it runs normally and equals a clean run. */
#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

/* The pid of the daemon's child named tm-job, 0 if none. */
static int job_process(pid_t daemon) {
  DIR *dir = opendir("/proc");
  struct dirent *e;
  int found = 0;
  while (dir && (e = readdir(dir)) && !found) {
    int pid = atoi(e->d_name);
    if (pid <= 0) continue;
    char path[64], buf[512];
    snprintf(path, sizeof path, "/proc/%d/stat", pid);
    FILE *f = fopen(path, "r");
    if (!f) continue;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    char *lp = strchr(buf, '('), *rp = strrchr(buf, ')');
    if (!lp || !rp) continue;
    int ppid = 0;
    char state;
    if (sscanf(rp + 2, "%c %d", &state, &ppid) != 2) continue;
    if (ppid == daemon && rp - lp - 1 == 6 && strncmp(lp + 1, "tm-job", 6) == 0) found = pid;
  }
  if (dir) closedir(dir);
  return found;
}

static int wait_running(th_daemon *d, const char *id, int attempt, double timeout) {
  double t0 = th_now();
  while (th_now() - t0 < timeout) {
    cJSON *j = th_job(d, id);
    int ok = th_str(j, "status") && !strcmp(th_str(j, "status"), "running") &&
             th_num(j, "attempts", 0) == attempt && th_num(j, "progress", 0) >= 1;
    cJSON_Delete(j);
    if (ok) return 1;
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
  th_daemon_arg(&d, "--max-attempts");
  th_daemon_arg(&d, "2");
  char id[64], after[64];
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  TH_CHECK(th_submit(&d, th_scene_long("segv", 7), id, sizeof id) == 201, "job accepted");
  for (int attempt = 1; attempt <= 2; attempt++) {
    if (!TH_CHECK(wait_running(&d, id, attempt, 30), "attempt %d runs", attempt)) goto stop;
    int child = job_process(d.pid);
    if (!TH_CHECK(child > 0, "the job runs in a worker process (none found)")) goto stop;
    kill(child, SIGSEGV);
    th_note("attempt %d: SIGSEGV to worker process %d", attempt, child);
    /* The HTTP side did not notice: it answers at once, and the daemon lives. */
    th_resp r;
    double t0 = th_now();
    long st = th_get(&d, "/health", &r);
    th_resp_free(&r);
    TH_CHECK(st == 200 && th_now() - t0 < 1, "/health answers %ld in %.3f s after the crash",
             st, th_now() - t0);
    th_sleep_ms(300);
    TH_CHECK(th_get(&d, "/jobs", &r) == 200, "the daemon still serves");
    th_resp_free(&r);
  }
  cJSON *j = th_wait_job(&d, id, "failed,successful", 10);
  const char *msg = th_str(j, "message");
  th_note("after two crashes: %s: %s", th_str(j, "status"), msg ? msg : "");
  TH_CHECK(j && !strcmp(th_str(j, "status"), "failed"), "the crashing job is failed");
  TH_CHECK(msg && strstr(msg, "signal 11"), "its message names the signal");
  TH_CHECK(th_num(j, "attempts", 0) == 2, "attempts 2 (got %g)", th_num(j, "attempts", 0));
  cJSON_Delete(j);
  TH_CHECK(th_submit(&d, th_scene_small("after", 3), after, sizeof after) == 201,
           "a job after the crashes is accepted");
  j = th_wait_job(&d, after, "failed,successful", 30);
  TH_CHECK(j && !strcmp(th_str(j, "status"), "successful"), "and runs (got %s)",
           th_str(j, "status"));
  cJSON_Delete(j);
  {
    /* Same numbers as a run without the daemon. */
    char path[512], rp[128];
    th_write_file(&d, "after.json", th_scene_small("after", 3), path, sizeof path);
    const char *args[] = {"run", path, NULL};
    char *out = NULL;
    th_run_cli(d.bin, args, NULL, &out, NULL);
    cJSON *ref = cJSON_Parse(out ? out : "");
    free(out);
    th_resp r;
    snprintf(rp, sizeof rp, "/jobs/%s/results", after);
    th_get(&d, rp, &r);
    cJSON *got = th_json(&r);
    th_resp_free(&r);
    const char *keys[] = {"summary", "series", "fill", NULL};
    for (const char *const *k = keys; *k; k++)
      TH_CHECK(cJSON_Compare(cJSON_GetObjectItem(ref, *k), cJSON_GetObjectItem(got, *k), 1),
               "'%s' from the worker process equals tumbler run", *k);
    cJSON *ra = cJSON_GetObjectItem(ref, "artifacts"), *ga = cJSON_GetObjectItem(got, "artifacts");
    TH_CHECK(cJSON_GetArraySize(ra) == cJSON_GetArraySize(ga) && cJSON_GetArraySize(ga) > 0,
             "the artifacts came back over the pipe (%d, want %d)", cJSON_GetArraySize(ga),
             cJSON_GetArraySize(ra));
    cJSON_Delete(ref);
    cJSON_Delete(got);
  }
stop:
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop");
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_isolation");
}
