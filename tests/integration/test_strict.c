/* Strict input and honest documentation (issue 11, defects 2, 3, 5, 6, 7):
 * - conflicting Content-Length headers, and Content-Length beside
 *   Transfer-Encoding, get 400 and create no job (RFC 9112 section 6.3);
 * - invalid UTF-8 in a body (overlong C0 AF, CESU-8 surrogate ED B3 BF) gets
 *   400 with its byte offset and the field's pointer, and the listing stays
 *   valid UTF-8; an echoed path with invalid bytes stays valid UTF-8 too;
 * - a slow-loris client (a byte every 0.4 s) is dropped by the whole-request
 *   deadline although it is never idle;
 * - a dem scene's summary is the same at one and two threads (nothing that
 *   depends on threads in `summary`);
 * - README names the status the daemon gives for a reused Idempotency-Key;
 *   `tumbler run` of a dem scene whose particles do not fit exits 2 with 422,
 *   and POST /jobs of a dem or hybrid bed that does not fit gets 422 naming
 *   the field (no job), while the Figure 18 bed at f = 0.75 gets 201. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static char *slurp_file(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *b = malloc((size_t)n + 1);
  if (b && fread(b, 1, (size_t)n, f) != (size_t)n) n = 0;
  if (b) b[n] = 0;
  fclose(f);
  return b;
}

/* True if `tumbler serve --help` lists the option (a build without it still
 * runs every check, so that the check fails on behaviour, not on usage). */
static int serve_has(const char *bin, const char *opt) {
  const char *args[] = {"serve", "--help", NULL};
  char *out = NULL;
  th_run_cli(bin, args, NULL, &out, NULL);
  int has = out && strstr(out, opt) != NULL;
  free(out);
  return has;
}

static int job_count(th_daemon *d) {
  th_resp r;
  th_get(d, "/jobs?limit=1000", &r);
  cJSON *j = th_json(&r);
  int n = (int)th_num(j, "count", -1);
  cJSON_Delete(j);
  th_resp_free(&r);
  return n;
}

static void framing(th_daemon *d) {
  const char *body = "{\"engine\":\"geometric\"}";
  char req[1024], out[4096];
  int before = job_count(d);
  /* Two lengths: a proxy that took the second would see another request. */
  snprintf(req, sizeof req,
           "POST /jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
           "Content-Length: %zu\r\nContent-Length: %zu\r\n\r\n%s",
           strlen(body), strlen(body) + 30, body);
  int st = th_raw(d, req, strlen(req), 0, 0, 5, out, sizeof out, NULL);
  TH_CHECK(st == 400, "conflicting Content-Length: want 400, got %d (%.60s)", st, out);
  snprintf(req, sizeof req,
           "POST /jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
           "Content-Length: %zu\r\nTransfer-Encoding: chunked\r\n\r\n%zx\r\n%s\r\n0\r\n\r\n",
           strlen(body) + 7, strlen(body), body);
  st = th_raw(d, req, strlen(req), 0, 0, 5, out, sizeof out, NULL);
  TH_CHECK(st == 400, "Content-Length with Transfer-Encoding: want 400, got %d (%.60s)", st,
           out);
  TH_CHECK(strstr(out, "problem+json") != NULL, "the 400 is problem+json");
  /* The same length twice is one length (RFC 9112 allows coalescing). */
  const char *ok = th_scene_small("framing-ok", 1);
  snprintf(req, sizeof req,
           "POST /jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
           "Connection: close\r\nContent-Length: %zu\r\n\r\n%s",
           strlen(ok), ok);
  st = th_raw(d, req, strlen(req), 0, 0, 10, out, sizeof out, NULL);
  TH_CHECK(st == 201, "one Content-Length: want 201, got %d", st);
  TH_CHECK(job_count(d) == before + 1, "exactly one job from the three requests (%d -> %d)",
           before, job_count(d));
}

static void utf8(th_daemon *d) {
  static const struct {
    const char *name, *bytes;
  } bad[] = {{"overlong C0 AF", "\xc0\xaf"}, {"CESU-8 surrogate ED B3 BF", "\xed\xb3\xbf"},
             {"lone continuation 80", "\x80"}, {"past U+10FFFF F4 90 80 80", "\xf4\x90\x80\x80"}};
  int before = job_count(d);
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    char label[64];
    snprintf(label, sizeof label, "bad %s", bad[i].bytes);
    const char *scene = th_scene_small(label, 2);
    const char *at = strstr(scene, bad[i].bytes);
    size_t want = (size_t)(at - scene);
    th_resp r;
    th_post_json(d, "/jobs", scene, &r);
    TH_CHECK(th_utf8_valid(r.body, r.len), "%s: the answer is valid UTF-8", bad[i].name);
    cJSON *p = th_check_problem(&r, 400, 0, bad[i].name);
    TH_CHECK(th_num(p, "offset", -1) == (double)want, "%s: offset %g, want %zu", bad[i].name,
             th_num(p, "offset", -1), want);
    TH_CHECK(th_str(p, "pointer") && !strcmp(th_str(p, "pointer"), "/label"),
             "%s: pointer %s, want /label", bad[i].name, th_str(p, "pointer"));
    cJSON_Delete(p);
    th_resp_free(&r);
  }
  /* Valid multi-byte text is fine. */
  char id[64];
  TH_CHECK(th_submit(d, th_scene_small("M\xc3\xa9lange \xe2\x86\xbb \xf0\x9f\x8c\x80", 3), id,
                     sizeof id) == 201,
           "valid UTF-8 label accepted");
  TH_CHECK(job_count(d) == before + 1, "no job from the invalid bodies");
  th_resp r;
  th_get(d, "/jobs?limit=1000", &r);
  TH_CHECK(r.status == 200 && th_utf8_valid(r.body, r.len), "GET /jobs is valid UTF-8");
  th_resp_free(&r);
  /* A query parameter name with invalid bytes is echoed in the 400 (found
   * by tests/fuzz/fuzz_http): still UTF-8. */
  th_get(d, "/jobs?limit=5&%D0ort=-efficiency", &r);
  TH_CHECK(r.status == 400 && th_utf8_valid(r.body, r.len),
           "400 for a parameter name with invalid bytes is valid UTF-8 (status %ld)", r.status);
  th_resp_free(&r);
  /* A path with invalid bytes is echoed in the 404 detail: still UTF-8. */
  th_get(d, "/jobs/%C0%AF%ED%B3%BF", &r);
  TH_CHECK(r.status == 404 && th_utf8_valid(r.body, r.len),
           "404 for a path with invalid bytes is valid UTF-8 (status %ld)", r.status);
  th_resp_free(&r);
}

static void slow_loris(th_daemon *d, double deadline) {
  /* 80 bytes at 0.4 s each: 32 s to send, never idle for more than 0.4 s. */
  char req[128];
  snprintf(req, sizeof req, "GET /health HTTP/1.1\r\nHost: x\r\nX-Pad: %0*d\r\n\r\n", 44, 7);
  double closed = -1;
  int st = th_raw(d, req, strlen(req), 1, 400, deadline + 6, NULL, 0, &closed);
  th_note("slow loris: status %d, dropped after %.2f s (deadline %g s)", st, closed, deadline);
  TH_CHECK(st != -1 && closed > 0, "slow loris dropped (still open after %g s)", deadline + 6);
  TH_CHECK(closed < 0 || closed >= deadline - 0.3,
           "slow loris dropped at %.2f s, not before the %g s deadline", closed, deadline);
  TH_CHECK(closed < deadline + 2, "slow loris dropped within 2 s of the deadline (%.2f s)",
           closed);
  /* A prompt client on another connection is served meanwhile and after. */
  th_resp r;
  TH_CHECK(th_get(d, "/health", &r) == 200, "/health after the slow loris");
  cJSON *h = th_json(&r);
  TH_CHECK(th_num(h, "slow_requests_dropped", 0) >= 1, "/health counts the dropped request");
  cJSON_Delete(h);
  th_resp_free(&r);
}

static void idempotency_doc(th_daemon *d, const char *src) {
  const char *h1[] = {"Idempotency-Key: strict-doc", NULL};
  th_resp r;
  const char *a = th_scene_small("idem-a", 4), *b = NULL;
  th_request(d, "POST", "/jobs", a, strlen(a), NULL, h1, &r);
  th_resp_free(&r);
  b = th_scene_small("idem-b", 5);
  th_request(d, "POST", "/jobs", b, strlen(b), NULL, h1, &r);
  long got = r.status;
  th_resp_free(&r);
  char path[1200];
  snprintf(path, sizeof path, "%s/README.md", src);
  char *readme = slurp_file(path);
  if (!TH_CHECK(readme != NULL, "README.md readable at %s", path)) return;
  /* The status list: the code named last before "Idempotency-Key` reused". */
  const char *para = strstr(readme, "Statuses:");
  const char *use = para ? strstr(para, "Idempotency-Key` reused") : NULL;
  long doc = -1;
  for (const char *p = para; p && use && p < use; p++)
    if (p[0] >= '1' && p[0] <= '5' && p[1] >= '0' && p[1] <= '9' && p[2] >= '0' &&
        p[2] <= '9' && p[3] == ' ' && (p == para || p[-1] == ' ' || p[-1] == '\n'))
      doc = strtol(p, NULL, 10);
  th_note("reused Idempotency-Key: daemon %ld, README %ld", got, doc);
  TH_CHECK(got == doc, "README gives %ld for a reused Idempotency-Key, the daemon %ld", doc,
           got);
  free(readme);
}

static void thread_independent_summary(const char *bin, th_daemon *d) {
  const char *scene =
      "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"mass_fraction\":1}],"
      "\"container\":{\"radius\":0.012,\"length\":0.006},\"fill\":{\"level\":0.3},"
      "\"rotation\":{\"rpm\":30,\"revolutions\":0.05},"
      "\"dem\":{\"settle\":{\"max_time\":0.3}},\"outputs\":[\"kinetic_energy\"]}";
  char path[512];
  th_write_file(d, "dem-small.json", scene, path, sizeof path);
  char *o1 = NULL, *o2 = NULL;
  const char *a1[] = {"run", "--threads", "1", path, NULL};
  const char *a2[] = {"run", "--threads", "2", path, NULL};
  int r1 = th_run_cli(bin, a1, NULL, &o1, NULL), r2 = th_run_cli(bin, a2, NULL, &o2, NULL);
  TH_CHECK(r1 == 0 && r2 == 0, "dem runs at 1 and 2 threads (exit %d, %d)", r1, r2);
  cJSON *j1 = cJSON_Parse(o1 ? o1 : ""), *j2 = cJSON_Parse(o2 ? o2 : "");
  cJSON *s1 = cJSON_GetObjectItem(j1, "summary"), *s2 = cJSON_GetObjectItem(j2, "summary");
  TH_CHECK(s1 && s2 && cJSON_Compare(s1, s2, 1), "dem summary identical at 1 and 2 threads");
  for (cJSON *k = s1 ? s1->child : NULL; k; k = k->next) {
    cJSON *o = cJSON_GetObjectItem(s2, k->string);
    if (!o || !cJSON_Compare(k, o, 1))
      th_note("  summary.%s differs: %g vs %g", k->string, k->valuedouble,
              o ? o->valuedouble : -1);
  }
  TH_CHECK(th_num(cJSON_GetObjectItem(j1, "cost"), "memory_bytes_per_particle", -1) > 0,
           "cost.memory_bytes_per_particle reported");
  cJSON_Delete(j1);
  cJSON_Delete(j2);
  free(o1);
  free(o2);
}

static void dem_not_fitting(const char *bin, th_daemon *d) {
  /* Passes the checks, but the placement lattice holds only 172 of the 200. */
  const char *scene =
      "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":200}],"
      "\"container\":{\"radius\":0.012,\"length\":0.006},"
      "\"rotation\":{\"rpm\":30,\"revolutions\":0.05},\"outputs\":[\"kinetic_energy\"]}";
  char path[512];
  th_write_file(d, "dem-nofit.json", scene, path, sizeof path);
  char *err = NULL;
  const char *args[] = {"run", path, NULL};
  int rc = th_run_cli(bin, args, NULL, NULL, &err);
  cJSON *p = cJSON_Parse(err ? err : "");
  TH_CHECK(rc == 2, "tumbler run of a dem scene that does not fit: exit %d, want 2", rc);
  TH_CHECK(th_num(p, "status", 0) == 422, "its problem says 422 (got %g)", th_num(p, "status", 0));
  const cJSON *e0 = cJSON_GetArrayItem(cJSON_GetObjectItem(p, "errors"), 0);
  TH_CHECK(th_str(e0, "pointer") && !strcmp(th_str(e0, "pointer"), "/species"),
           "the problem names /species (got %s)", th_str(e0, "pointer"));
  cJSON_Delete(p);
  free(err);
}

/* A bed the fill cannot place is refused at submission (422 naming the field
 * that sets the count), not given 201 and failed when its run starts: a
 * dem and a hybrid 3:1 bed at fill 0.9 in a 1.2 cm slab, and the count scene
 * above. The Figure 18 bed at 0.75 (R 4 cm) is taken. No job is created. */
static void dem_not_fitting_daemon(th_daemon *d) {
  static const char *const beds[][2] = {
      {"{\"engine\":\"dem\",\"species\":[{\"radius\":0.0005,\"density\":7500,"
       "\"mass_fraction\":0.5},{\"radius\":0.0015,\"density\":2500,\"mass_fraction\":0.5}],"
       "\"container\":{\"shape\":\"slab\",\"radius\":0.012,\"length\":0.009},"
       "\"fill\":{\"level\":0.9},\"rotation\":{\"rpm\":1,\"revolutions\":0.01}}",
       "/fill/level"},
      {"{\"engine\":\"hybrid\",\"species\":[{\"radius\":0.0005,\"density\":7500,"
       "\"mass_fraction\":0.5},{\"radius\":0.0015,\"density\":2500,\"mass_fraction\":0.5}],"
       "\"container\":{\"shape\":\"slab\",\"radius\":0.012,\"length\":0.009},"
       "\"fill\":{\"mass_fraction\":0.85},\"rotation\":{\"rpm\":1,\"revolutions\":0.01},"
       "\"material\":{\"dynamic_angle\":30,\"static_angle\":25}}",
       "/fill/mass_fraction"},
      {"{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":200}],"
       "\"container\":{\"radius\":0.012,\"length\":0.006},"
       "\"rotation\":{\"rpm\":30,\"revolutions\":0.05},\"outputs\":[\"kinetic_energy\"]}",
       "/species"},
  };
  int before = job_count(d);
  for (size_t i = 0; i < sizeof beds / sizeof beds[0]; i++) {
    th_resp r;
    th_post_json(d, "/jobs", beds[i][0], &r);
    cJSON *p = th_check_problem(&r, 422, 0, "POST of a bed that does not fit");
    const cJSON *e0 = cJSON_GetArrayItem(cJSON_GetObjectItem(p, "errors"), 0);
    const char *ptr = th_str(e0, "pointer");
    TH_CHECK(ptr && !strcmp(ptr, beds[i][1]), "bed %zu: 422 names %s (got %s: %s)", i,
             beds[i][1], ptr ? ptr : "-", th_str(e0, "detail") ? th_str(e0, "detail") : "-");
    cJSON_Delete(p);
    th_resp_free(&r);
  }
  TH_CHECK(job_count(d) == before, "no job created for a bed that does not fit (%d -> %d)",
           before, job_count(d));
  /* the paper's Figure 18 bed at f = 0.75 fits: 201 (then cancelled) */
  const char *fig18 =
      "{\"engine\":\"dem\",\"species\":[{\"radius\":0.0005,\"density\":7500,"
      "\"mass_fraction\":0.5},{\"radius\":0.0015,\"density\":2500,\"mass_fraction\":0.5}],"
      "\"container\":{\"shape\":\"slab\",\"radius\":0.04,\"length\":0.009},"
      "\"fill\":{\"level\":0.75},\"rotation\":{\"rpm\":1,\"revolutions\":0.01}}";
  char id[64] = "";
  long st = th_submit(d, fig18, id, sizeof id);
  TH_CHECK(st == 201, "the Figure 18 bed at f = 0.75 is accepted (got %ld)", st);
  if (st == 201) {
    char path[128];
    snprintf(path, sizeof path, "/jobs/%s", id);
    th_resp r;
    th_delete(d, path, &r);
    th_resp_free(&r);
  }
}

/* `tumbler run --max-seconds S` sets the estimate's limit as the daemon's
 * max-seconds does: a tiny one refuses a small scene with 422 naming the
 * limit it was given, a huge one runs it, a negative one is a usage error. */
static void run_max_seconds(const char *bin, th_daemon *d) {
  const char *scene =
      "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\",\"radius\":0.1},"
      "\"fill\":{\"level\":0.5},\"rotation\":{\"revolutions\":1},"
      "\"material\":{\"dynamic_angle\":35,\"static_angle\":30},\"resolution\":{\"cells\":40}}";
  char path[512];
  th_write_file(d, "max-seconds.json", scene, path, sizeof path);
  char *err = NULL, *out = NULL;
  const char *tiny[] = {"run", "--max-seconds", "1e-9", path, NULL};
  int rc = th_run_cli(bin, tiny, NULL, NULL, &err);
  cJSON *p = cJSON_Parse(err ? err : "");
  TH_CHECK(rc == 2 && th_num(p, "status", 0) == 422,
           "--max-seconds 1e-9: refused with 422 (exit %d)", rc);
  TH_CHECK(th_str(p, "detail") && strstr(th_str(p, "detail"), "max_seconds = 1e-09"),
           "the refusal names the limit given (%s)", th_str(p, "detail"));
  cJSON_Delete(p);
  free(err);
  err = NULL;
  const char *huge[] = {"run", "--max-seconds", "1e9", path, NULL};
  rc = th_run_cli(bin, huge, NULL, &out, NULL);
  cJSON *r = cJSON_Parse(out ? out : "");
  TH_CHECK(rc == 0 && cJSON_GetObjectItem(r, "summary"), "--max-seconds 1e9: runs (exit %d)", rc);
  cJSON_Delete(r);
  free(out);
  const char *neg[] = {"run", "--max-seconds", "-1", path, NULL};
  rc = th_run_cli(bin, neg, NULL, NULL, &err);
  TH_CHECK(rc == 2 && err && strstr(err, "--max-seconds"), "--max-seconds -1: usage error (exit %d)", rc);
  free(err);
}

int main(int argc, char **argv) {
  if (argc < 3) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  double deadline = 2;
  /* Without the option the check still runs (and fails on behaviour). */
  if (serve_has(d.bin, "request-timeout")) {
    th_daemon_arg(&d, "--request-timeout");
    th_daemon_arg(&d, "2");
  }
  th_daemon_arg(&d, "--connection-timeout");
  th_daemon_arg(&d, "3");
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  framing(&d);
  utf8(&d);
  slow_loris(&d, deadline);
  idempotency_doc(&d, argv[2]);
  thread_independent_summary(d.bin, &d);
  dem_not_fitting(d.bin, &d);
  dem_not_fitting_daemon(&d);
  run_max_seconds(d.bin, &d);
  TH_CHECK(th_daemon_stop(&d) == 0, "SIGTERM: exit 0");
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_strict");
}
