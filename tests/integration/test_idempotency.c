/* Idempotency-Key on POST /jobs: a retry with the same key and body returns
 * the same job and creates no duplicate (also when 10 retries race, and after
 * a kill -9 and restart); the same key with a different body is refused; a
 * different key or no key makes a new job. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static long post_key(th_daemon *d, const char *key, const char *body, char *id, size_t cap,
                     th_resp *keep) {
  char h[200];
  snprintf(h, sizeof h, "Idempotency-Key: %s", key);
  const char *hdr[] = {h, NULL};
  th_resp r;
  th_request(d, "POST", "/jobs", body, strlen(body), NULL, key ? hdr : NULL, &r);
  id[0] = 0;
  if (r.status == 200 || r.status == 201) {
    cJSON *j = th_json(&r);
    snprintf(id, cap, "%s", th_str(j, "jobID") ? th_str(j, "jobID") : "");
    cJSON_Delete(j);
  }
  long st = r.status;
  if (keep)
    *keep = r;
  else
    th_resp_free(&r);
  return st;
}

static int count_label(th_daemon *d, const char *label) {
  char path[200];
  snprintf(path, sizeof path, "/jobs?label=%s&limit=1000", label);
  th_resp r;
  th_get(d, path, &r);
  cJSON *l = th_json(&r);
  int n = r.status == 200 ? cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")) : -1;
  cJSON_Delete(l);
  th_resp_free(&r);
  return n;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  th_resp r;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;

  char body_a[2048], body_b[2048];
  snprintf(body_a, sizeof body_a, "%s", th_scene_small("idem-a", 11));
  snprintf(body_b, sizeof body_b, "%s", th_scene_small("idem-a", 12));
  char id1[128], id[128], id3[128], id4[128];
  long st = post_key(&d, "key-one-0001", body_a, id1, sizeof id1, NULL);
  if (!TH_CHECK(st == 201 && id1[0], "first POST with a key: 201 (got %ld)", st)) goto stop;

  /* Retry: same key, same body -> the same job. */
  st = post_key(&d, "key-one-0001", body_a, id, sizeof id, &r);
  TH_CHECK(st == 200 || st == 201, "retry: status %ld, want 200 or 201", st);
  TH_CHECK(!strcmp(id, id1), "retry returns the same job (%s vs %s)", id, id1);
  {
    char loc[256], want[200];
    th_header(&r, "Location", loc, sizeof loc);
    snprintf(want, sizeof want, "/jobs/%s", id1);
    TH_CHECK(strstr(loc, want) != NULL, "retry Location '%s' names the first job", loc);
  }
  th_resp_free(&r);

  /* Same key, different body -> refused, the first job untouched. */
  st = post_key(&d, "key-one-0001", body_b, id, sizeof id, &r);
  cJSON_Delete(th_check_problem(&r, 409, 422, "same key, different body"));
  th_resp_free(&r);

  /* Different key or no key: a new job even for the same body. */
  st = post_key(&d, "key-three-0003", body_a, id3, sizeof id3, NULL);
  TH_CHECK(st == 201 && strcmp(id3, id1) != 0, "other key: new job (%ld, %s)", st, id3);
  st = post_key(&d, NULL, body_a, id4, sizeof id4, NULL);
  TH_CHECK(st == 201 && strcmp(id4, id1) != 0 && strcmp(id4, id3) != 0,
           "no key: new job (%ld, %s)", st, id4);
  TH_CHECK(count_label(&d, "idem-a") == 3, "label idem-a lists 3 jobs (got %d)",
           count_label(&d, "idem-a"));

  /* 10 racing retries with one fresh key: one job. */
  {
    enum { K = 10 };
    char body_p[2048];
    snprintf(body_p, sizeof body_p, "%s", th_scene_small("idem-par", 21));
    const char *bp[K];
    th_resp rs[K];
    for (int i = 0; i < K; i++) bp[i] = body_p;
    th_post_parallel(&d, "/jobs", K, bp, "Idempotency-Key: racing-key-42", rs);
    char first[128] = "";
    int ok = 0, same = 0, created = 0;
    for (int i = 0; i < K; i++) {
      if (rs[i].status == 200 || rs[i].status == 201) {
        ok++;
        if (rs[i].status == 201) created++;
        cJSON *j = th_json(&rs[i]);
        const char *jid = th_str(j, "jobID");
        if (jid && !first[0]) snprintf(first, sizeof first, "%s", jid);
        if (jid && !strcmp(jid, first)) same++;
        cJSON_Delete(j);
      } else {
        TH_CHECK(0, "racing retry %d: status %ld %.200s", i, rs[i].status, rs[i].body);
      }
      th_resp_free(&rs[i]);
    }
    TH_CHECK(ok == K && same == K, "racing retries: %d ok, %d name the same job, want %d", ok,
             same, K);
    th_note("racing retries: %d answered, %d with 201, all %s", ok, created,
            same == K ? "the same job" : "NOT the same job");
    TH_CHECK(count_label(&d, "idem-par") == 1, "racing retries made %d jobs, want 1",
             count_label(&d, "idem-par"));
  }

  /* The key outlives the process. */
  th_daemon_signal(&d, SIGKILL, 5);
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon restarts")) goto out;
  st = post_key(&d, "key-one-0001", body_a, id, sizeof id, NULL);
  TH_CHECK((st == 200 || st == 201) && !strcmp(id, id1),
           "retry after restart: same job (%ld, %s vs %s)", st, id, id1);
  TH_CHECK(count_label(&d, "idem-a") == 3, "after restart, label idem-a still lists 3 jobs");

stop:;
  int code = th_daemon_stop(&d);
  TH_CHECK(code == 0, "SIGTERM: exit 0 (got %d)", code);
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_idempotency");
}
