/* 200 parallel submissions (all in flight at once through curl_multi): every
 * one gets a 201 with its own id, the list shows each exactly once with its own
 * label, and after kill -9 and a restart all 200 are still there (a 201 is
 * sent only after the job is committed to SQLite). */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

enum { N = 200 };

static char ids[N][128];

/* Lists every job (following `next`), and checks that each submitted id
 * appears exactly once, with its label; returns how many of ours it saw. */
static int list_all(th_daemon *d, const char *what) {
  int seen[N] = {0}, total = 0, pages = 0, foreign = 0;
  char path[2048] = "/jobs?limit=64";
  for (;;) {
    th_resp r;
    th_get(d, path, &r);
    if (!TH_CHECK(r.status == 200, "%s: GET %s -> %ld", what, path, r.status)) {
      th_resp_free(&r);
      break;
    }
    cJSON *l = th_json(&r);
    th_resp_free(&r);
    const cJSON *j;
    cJSON_ArrayForEach(j, cJSON_GetObjectItem(l, "jobs")) {
      const char *id = th_str(j, "jobID");
      const char *label = th_str(j, "label");
      int k = -1;
      for (int i = 0; id && i < N; i++)
        if (!strcmp(ids[i], id)) k = i;
      if (k < 0) {
        foreign++;
        continue;
      }
      seen[k]++;
      total++;
      char want[32];
      snprintf(want, sizeof want, "conc-%03d", k);
      TH_CHECK(label && !strcmp(label, want), "%s: job %s has label %s, want %s", what, id,
               label ? label : "(null)", want);
    }
    const char *next = th_str(l, "next");
    pages++;
    if (next && strlen(next) < sizeof path && pages < 50) {
      /* next may be absolute or relative. */
      const char *rel = strstr(next, "/jobs");
      snprintf(path, sizeof path, "%s", rel ? rel : next);
      cJSON_Delete(l);
    } else {
      cJSON_Delete(l);
      break;
    }
  }
  int lost = 0, dup = 0;
  for (int i = 0; i < N; i++) {
    if (seen[i] == 0) lost++;
    if (seen[i] > 1) dup++;
  }
  TH_CHECK(lost == 0, "%s: %d of %d jobs missing from the list", what, lost, N);
  TH_CHECK(dup == 0, "%s: %d jobs listed more than once", what, dup);
  TH_CHECK(foreign == 0, "%s: %d unknown jobs listed", what, foreign);
  th_note("%s: %d pages, %d jobs listed, %d lost, %d duplicated", what, pages, total, lost, dup);
  return total;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--max-queue");
  th_daemon_arg(&d, "1000");
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "2");
  th_daemon_arg(&d, "--grace");
  th_daemon_arg(&d, "5");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;

  static char bodies[N][2048];
  const char *bp[N];
  for (int i = 0; i < N; i++) {
    char label[32];
    snprintf(label, sizeof label, "conc-%03d", i);
    snprintf(bodies[i], sizeof bodies[i], "%s", th_scene_small(label, i + 1));
    bp[i] = bodies[i];
  }
  static th_resp rs[N];
  double wall = th_post_parallel(&d, "/jobs", N, bp, NULL, rs);
  int created = 0, other = 0;
  double worst = 0;
  for (int i = 0; i < N; i++) {
    if (rs[i].status == 201) {
      created++;
      cJSON *j = th_json(&rs[i]);
      const char *id = th_str(j, "jobID");
      snprintf(ids[i], sizeof ids[i], "%s", id ? id : "");
      char loc[256], want[200];
      th_header(&rs[i], "Location", loc, sizeof loc);
      snprintf(want, sizeof want, "/jobs/%.127s", ids[i]);
      TH_CHECK(id && strstr(loc, want), "request %d: Location '%s' does not name %s", i, loc, want);
      cJSON_Delete(j);
    } else if (other++ < 5) {
      TH_CHECK(0, "request %d: status %ld (%s) %.200s", i, rs[i].status, rs[i].error,
               rs[i].body);
    }
    if (rs[i].seconds > worst) worst = rs[i].seconds;
    th_resp_free(&rs[i]);
  }
  th_note("%d parallel POSTs: %d x 201 in %.2f s (slowest %.3f s)", N, created, wall, worst);
  TH_CHECK(created == N, "%d of %d parallel submissions got 201", created, N);
  int dupid = 0;
  for (int i = 0; i < N; i++)
    for (int k = i + 1; k < N; k++)
      if (ids[i][0] && !strcmp(ids[i], ids[k])) dupid++;
  TH_CHECK(dupid == 0, "%d pairs of submissions got the same id", dupid);
  if (created != N) goto stop;

  list_all(&d, "live daemon");
  {
    th_resp r;
    th_get(&d, "/health", &r);
    cJSON *h = th_json(&r);
    th_note("health after the burst: %.200s", r.body);
    TH_CHECK(th_num(h, "queue_depth", -1) >= 0, "health answers during the backlog");
    cJSON_Delete(h);
    th_resp_free(&r);
  }

  /* Power cut: every acknowledged job must survive. */
  TH_CHECK(th_daemon_signal(&d, SIGKILL, 5) == 128 + SIGKILL, "kill -9");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon restarts on the same db")) goto out;
  list_all(&d, "after kill -9 and restart");
  for (int i = 0; i < N; i += 37) {
    cJSON *j = th_job(&d, ids[i]);
    th_check_status_info(j, "job after restart");
    cJSON_Delete(j);
  }

stop:;
  /* Jobs are still queued: SIGTERM must not wait for the backlog (drain means
   * finishing or re-queuing what runs, within --grace). */
  double t0 = th_now();
  int code = th_daemon_stop(&d);
  TH_CHECK(code == 0, "SIGTERM with a backlog: exit 0 (got %d) after %.2f s", code,
           th_now() - t0);
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_concurrency");
}
