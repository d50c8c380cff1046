/* Every error status of the contract, each with its application/problem+json
 * body: 400 malformed JSON (with the byte offset) and bad list parameters,
 * 415, 413, 422 (every invalid field as {pointer, detail}; a cost limit named),
 * 429/503 + Retry-After on a full queue, 404 unknown jobs and routes, 405 +
 * Allow, 409 results of an unfinished job. (401 lives in test_auth.c.) */
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "harness.h"

static const char *VALID_TAIL =
    "\"material\":{\"dynamic_angle\":60,\"static_angle\":52},"
    "\"initial\":{\"layout\":\"side_by_side\"},\"outputs\":[\"interface\",\"efficiency\"],"
    "\"seed\":1}";

static long post_raw(th_daemon *d, const char *body, const char *ct, th_resp *r) {
  const char *hdr[2] = {NULL, NULL};
  char line[200];
  if (ct) {
    snprintf(line, sizeof line, "Content-Type: %s", ct);
    hdr[0] = line;
  }
  return th_request(d, "POST", "/jobs", body, strlen(body), NULL, ct ? hdr : NULL, r);
}

/* True if the problem reports a byte offset within [lo, hi]: an integer
 * member "offset" or a number in `detail`. */
static int names_offset(const cJSON *p, long lo, long hi) {
  const cJSON *o = cJSON_GetObjectItem(p, "offset");
  if (cJSON_IsNumber(o)) return o->valuedouble >= lo && o->valuedouble <= hi;
  const char *det = th_str(p, "detail");
  for (const char *s = det; s && *s; s++) {
    if (isdigit((unsigned char)*s) && (s == det || !isdigit((unsigned char)s[-1]))) {
      long v = strtol(s, NULL, 10);
      if (v >= lo && v <= hi) return 1;
    }
  }
  return 0;
}

static int has_pointer(const cJSON *p, const char *ptr) {
  const cJSON *e;
  cJSON_ArrayForEach(e, cJSON_GetObjectItem(p, "errors")) {
    if (th_str(e, "pointer") && !strcmp(th_str(e, "pointer"), ptr)) return 1;
  }
  return 0;
}

static int mentions(const cJSON *p, const char *word) {
  char *s = cJSON_PrintUnformatted(p);
  int ok = 0;
  if (s) {
    for (char *c = s; *c; c++) *c = (char)tolower((unsigned char)*c);
    char w[128];
    snprintf(w, sizeof w, "%s", word);
    for (char *c = w; *c; c++) *c = (char)tolower((unsigned char)*c);
    ok = strstr(s, w) != NULL;
  }
  free(s);
  return ok;
}

static void check_405(th_daemon *d, const char *method, const char *path,
                      const char *const *must_allow) {
  th_resp r;
  char what[200];
  snprintf(what, sizeof what, "%s %s", method, path);
  th_request(d, method, path, NULL, 0, NULL, NULL, &r);
  cJSON_Delete(th_check_problem(&r, 405, 0, what));
  char allow[256];
  TH_CHECK(th_header(&r, "Allow", allow, sizeof allow), "%s: 405 without Allow header", what);
  for (const char *const *m = must_allow; *m; m++)
    TH_CHECK(strstr(allow, *m) != NULL, "%s: Allow '%s' lacks %s", what, allow, *m);
  TH_CHECK(strstr(allow, method) == NULL, "%s: Allow '%s' lists the refused method", what, allow);
  th_resp_free(&r);
}

static void check_bad_param(th_daemon *d, const char *query, const char *param) {
  th_resp r;
  char path[300], what[340];
  snprintf(path, sizeof path, "/jobs?%s", query);
  snprintf(what, sizeof what, "GET %s", path);
  th_get(d, path, &r);
  cJSON *p = th_check_problem(&r, 400, 0, what);
  TH_CHECK(p && mentions(p, param), "%s: problem does not name '%s': %.200s", what, param,
           r.body);
  cJSON_Delete(p);
  th_resp_free(&r);
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  th_resp r;
  cJSON *p;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  th_daemon_arg(&d, "--max-queue");
  th_daemon_arg(&d, "2");
  th_daemon_arg(&d, "--max-body");
  th_daemon_arg(&d, "65536");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;

  /* 400: malformed JSON, with the byte offset of the fault. The '}' at
   * offset 29 is where a value was expected. */
  const char *bad = "{\"engine\":\"geometric\",\"seed\":}";
  post_raw(&d, bad, "application/json", &r);
  p = th_check_problem(&r, 400, 0, "POST malformed JSON");
  TH_CHECK(p && names_offset(p, 27, 31), "malformed JSON: problem gives no byte offset near 29: %.300s",
           r.body);
  cJSON_Delete(p);
  th_resp_free(&r);
  /* A NUL escape in a label would be cut short: 400 at its offset (32). */
  post_raw(&d, "{\"engine\":\"geometric\",\"label\":\"a\\u0000b\"}", "application/json", &r);
  p = th_check_problem(&r, 400, 0, "POST a label holding \\u0000");
  TH_CHECK(p && names_offset(p, 32, 32) && strstr(th_str(p, "detail") ? th_str(p, "detail") : "", "u0000"),
           "\\u0000: problem names the escape and its offset 32: %.300s", r.body);
  cJSON_Delete(p);
  th_resp_free(&r);
  post_raw(&d, "", "application/json", &r);
  cJSON_Delete(th_check_problem(&r, 400, 0, "POST empty body"));
  th_resp_free(&r);
  post_raw(&d, "{\"engine\":\"geometric\"} trailing", "application/json", &r);
  cJSON_Delete(th_check_problem(&r, 400, 0, "POST JSON followed by garbage"));
  th_resp_free(&r);
  post_raw(&d, "[1,2,3]", "application/json", &r);
  cJSON_Delete(th_check_problem(&r, 422, 400, "POST a JSON array as scene"));
  th_resp_free(&r);

  /* 415: wrong or missing content type; parameters on the right type are fine. */
  const char *small = th_scene_small("errors-ct", 1);
  char scene[2048];
  snprintf(scene, sizeof scene, "%s", small);
  post_raw(&d, scene, "text/plain", &r);
  cJSON_Delete(th_check_problem(&r, 415, 0, "POST text/plain"));
  th_resp_free(&r);
  post_raw(&d, scene, "application/x-www-form-urlencoded", &r);
  cJSON_Delete(th_check_problem(&r, 415, 0, "POST form-urlencoded"));
  th_resp_free(&r);
  post_raw(&d, scene, "application/json; charset=utf-8", &r);
  TH_CHECK(r.status == 201, "POST application/json; charset=utf-8 accepted (got %ld: %.200s)",
           r.status, r.body);
  th_resp_free(&r);

  /* 413: a body over --max-body (64 KiB) in valid JSON. */
  {
    size_t n = 100000;
    char *big = malloc(n + 64);
    int k = snprintf(big, n + 64, "{\"engine\":\"geometric\",\"label\":\"");
    memset(big + k, 'x', n);
    strcpy(big + k + n, "\"}");
    th_request(&d, "POST", "/jobs", big, strlen(big), NULL, NULL, &r);
    cJSON_Delete(th_check_problem(&r, 413, 0, "POST 100 kB body over --max-body 65536"));
    th_resp_free(&r);
    free(big);
    /* The daemon still answers afterwards. */
    TH_CHECK(th_get(&d, "/health", &r) == 200, "health after 413");
    th_resp_free(&r);
  }

  /* 422: every invalid field, each as {pointer, detail}. */
  {
    char s[2048];
    snprintf(s, sizeof s,
             "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\",\"radius\":-1},"
             "\"fill\":{\"level\":1.5},\"rotation\":{\"direction\":\"sideways\",\"revolutions\":5},"
             "\"resolution\":{\"cells\":\"many\"},%s",
             VALID_TAIL);
    post_raw(&d, s, "application/json", &r);
    p = th_check_problem(&r, 422, 0, "POST scene with four invalid fields");
    const char *ptrs[] = {"/container/radius", "/fill/level", "/rotation/direction",
                          "/resolution/cells"};
    for (int i = 0; i < 4; i++)
      TH_CHECK(p && has_pointer(p, ptrs[i]), "422 does not list pointer %s: %.400s", ptrs[i],
               r.body);
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(p, "errors")) {
      TH_CHECK(th_str(e, "pointer") && th_str(e, "detail") && *th_str(e, "detail"),
               "422 error item without pointer/detail strings");
    }
    cJSON_Delete(p);
    th_resp_free(&r);
  }
  post_raw(&d, "{\"engine\":\"no-such-engine\"}", "application/json", &r);
  p = th_check_problem(&r, 422, 0, "POST unknown engine");
  TH_CHECK(p && has_pointer(p, "/engine"), "unknown engine: no pointer /engine: %.300s", r.body);
  cJSON_Delete(p);
  th_resp_free(&r);

  /* 404: unknown job, its sub-resources, unknown route. */
  const char *missing[] = {"/jobs/does-not-exist", "/jobs/does-not-exist/results",
                           "/jobs/does-not-exist/series/interface", "/no/such/route",
                           "/jobsX", NULL};
  for (const char *const *m = missing; *m; m++) {
    char what[200];
    snprintf(what, sizeof what, "GET %s", *m);
    th_get(&d, *m, &r);
    cJSON_Delete(th_check_problem(&r, 404, 0, what));
    th_resp_free(&r);
  }
  th_delete(&d, "/jobs/does-not-exist", &r);
  cJSON_Delete(th_check_problem(&r, 404, 0, "DELETE /jobs/does-not-exist"));
  th_resp_free(&r);

  /* 405 + Allow. */
  {
    const char *get_post[] = {"GET", "POST", NULL};
    const char *get[] = {"GET", NULL};
    const char *get_delete[] = {"GET", "DELETE", NULL};
    check_405(&d, "PUT", "/jobs", get_post);
    check_405(&d, "DELETE", "/health", get);
    check_405(&d, "POST", "/engines", get);
    check_405(&d, "PATCH", "/", get);
    char id[128], path[256];
    if (th_submit(&d, th_scene_small("errors-405", 2), id, sizeof id) == 201) {
      snprintf(path, sizeof path, "/jobs/%s", id);
      check_405(&d, "POST", path, get_delete);
      check_405(&d, "PUT", path, get_delete);
    } else {
      TH_CHECK(0, "could not submit a job for the 405-on-a-job check");
    }
  }

  /* 400: bad list parameters, each named in the problem. An unknown
   * parameter counts as bad: a typo must not silently list everything. */
  check_bad_param(&d, "limit=abc", "limit");
  check_bad_param(&d, "limit=-1", "limit");
  check_bad_param(&d, "sort=bogus", "sort");
  check_bad_param(&d, "state=weird", "state");
  check_bad_param(&d, "fill_min=abc", "fill_min");
  check_bad_param(&d, "created_after=yesterday", "created_after");
  check_bad_param(&d, "cursor=%25%25garbage", "cursor");
  check_bad_param(&d, "efficiency_min=high", "efficiency_min");
  check_bad_param(&d, "frobnicate=1", "frobnicate");
  th_get(&d, "/jobs?limit=1000", &r);
  TH_CHECK(r.status == 200, "limit=1000 (the maximum) is accepted (got %ld)", r.status);
  th_resp_free(&r);

  /* Full queue: one long job occupies the only worker, the queue takes 2,
   * the next submission is refused with 503/429 + Retry-After; a job still
   * waiting has no results yet (409/404). */
  {
    char ids[8][128];
    int n_ok = 0, refused = 0;
    /* Let the earlier small jobs finish so the queue is empty. */
    double t0 = th_now();
    while (th_now() - t0 < 30) {
      th_get(&d, "/health", &r);
      cJSON *h = th_json(&r);
      double q = th_num(h, "queue_depth", -1), b = th_num(h, "busy_workers", -1);
      cJSON_Delete(h);
      th_resp_free(&r);
      if (q == 0 && b == 0) break;
      th_sleep_ms(100);
    }
    long st = th_submit(&d, th_scene_long("errors-long", 1), ids[0], sizeof ids[0]);
    if (TH_CHECK(st == 201, "long job accepted (got %ld)", st)) {
      n_ok = 1;
      cJSON *j = th_wait_job(&d, ids[0], "running,successful,failed", 20);
      TH_CHECK(th_str(j, "status") && !strcmp(th_str(j, "status"), "running"),
               "long job is running");
      cJSON_Delete(j);
      for (int i = 1; i < 6 && !refused; i++) {
        th_post_json(&d, "/jobs", th_scene_long("errors-queue", 100 + i), &r);
        if (r.status == 201) {
          cJSON *jj = th_json(&r);
          snprintf(ids[n_ok++], sizeof ids[0], "%s", th_str(jj, "jobID") ? th_str(jj, "jobID") : "");
          cJSON_Delete(jj);
        } else {
          refused = 1;
          cJSON_Delete(th_check_problem(&r, 503, 429, "POST on a full queue"));
          char ra[64];
          TH_CHECK(th_header(&r, "Retry-After", ra, sizeof ra) && atoi(ra) > 0,
                   "full queue: Retry-After '%s' is not a positive number of seconds", ra);
        }
        th_resp_free(&r);
      }
      TH_CHECK(refused, "queue of 2 never refused a submission");
      TH_CHECK(n_ok == 3, "accepted %d jobs before refusal, want 3 (1 running + 2 queued)", n_ok);
      if (n_ok > 1) {
        char path[256];
        snprintf(path, sizeof path, "/jobs/%s/results", ids[1]);
        th_get(&d, path, &r);
        cJSON_Delete(th_check_problem(&r, 409, 404, "GET results of an accepted job"));
        th_resp_free(&r);
        snprintf(path, sizeof path, "/jobs/%s/results", ids[0]);
        th_get(&d, path, &r);
        cJSON_Delete(th_check_problem(&r, 409, 404, "GET results of a running job"));
        th_resp_free(&r);
        snprintf(path, sizeof path, "/jobs/%s/series/interface", ids[0]);
        th_get(&d, path, &r);
        cJSON_Delete(th_check_problem(&r, 409, 404, "GET a series of a running job"));
        th_resp_free(&r);
      }
      for (int i = 0; i < n_ok; i++) {
        char path[256];
        snprintf(path, sizeof path, "/jobs/%s", ids[i]);
        th_delete(&d, path, &r);
        th_resp_free(&r);
      }
    }
  }
  th_daemon_stop(&d);

  /* 422 naming the cost limit: a second daemon with --max-elements 1000
   * refuses a 256-cell grid. */
  {
    th_daemon d2;
    if (th_daemon_init(&d2, argv[1]) == 0) {
      th_daemon_arg(&d2, "--max-elements");
      th_daemon_arg(&d2, "1000");
      th_daemon_arg(&d2, "--max-seconds");
      th_daemon_arg(&d2, "1");
      if (TH_CHECK(th_daemon_start(&d2) == 0, "daemon with --max-elements starts")) {
        char s[2048];
        snprintf(s, sizeof s,
                 "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\",\"radius\":0.1},"
                 "\"fill\":{\"level\":0.3},\"rotation\":{\"direction\":\"cw\",\"revolutions\":5},"
                 "\"resolution\":{\"cells\":256},%s",
                 VALID_TAIL);
        post_raw(&d2, s, "application/json", &r);
        p = th_check_problem(&r, 422, 0, "POST over --max-elements");
        TH_CHECK(p && mentions(p, "element"), "cost refusal does not name the elements limit: %.300s",
                 r.body);
        TH_CHECK(p && has_pointer(p, "/resolution/cells"),
                 "cost refusal does not point at /resolution/cells: %.300s", r.body);
        cJSON_Delete(p);
        th_resp_free(&r);
        /* A small grid (31 cells, under the elements limit) but 100 000
         * revolutions: over --max-seconds 1. */
        snprintf(s, sizeof s,
                 "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\",\"radius\":0.1},"
                 "\"fill\":{\"level\":0.3},\"rotation\":{\"direction\":\"cw\",\"revolutions\":100000},"
                 "\"resolution\":{\"cells\":31},%s",
                 VALID_TAIL);
        post_raw(&d2, s, "application/json", &r);
        p = th_check_problem(&r, 422, 0, "POST over --max-seconds");
        TH_CHECK(p && mentions(p, "second"), "time refusal does not name the seconds limit: %.300s",
                 r.body);
        TH_CHECK(p && has_pointer(p, "/rotation/revolutions"),
                 "time refusal does not point at /rotation/revolutions: %.300s", r.body);
        cJSON_Delete(p);
        th_resp_free(&r);
        /* Within both limits: accepted. */
        snprintf(s, sizeof s,
                 "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\",\"radius\":0.1},"
                 "\"fill\":{\"level\":0.3},\"rotation\":{\"direction\":\"cw\",\"revolutions\":2},"
                 "\"resolution\":{\"cells\":16},%s",
                 VALID_TAIL);
        post_raw(&d2, s, "application/json", &r);
        TH_CHECK(r.status == 201, "a scene within the limits is accepted (got %ld: %.200s)", r.status,
                 r.body);
        th_resp_free(&r);
        th_daemon_stop(&d2);
      }
      th_daemon_cleanup(&d2);
    }
  }
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_errors");
}
