/* Authentication on and off, and CORS. With --token-file every route but
 * GET /health needs "Authorization: Bearer TOKEN", else 401 + WWW-Authenticate
 * (problem+json); without it no token is needed. With --cors-origin O,
 * responses to Origin O carry Access-Control-Allow-Origin and preflights
 * answer 204 (a browser sends no credentials in a preflight, so OPTIONS needs
 * no token). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "harness.h"

#define TOKEN "s3cret-T0ken-for-tests"
#define ORIGIN "https://plant-tools.example"

static void expect_401(th_daemon *d, const char *method, const char *path, const char *auth,
                       const char *body) {
  const char *hdr[] = {auth, NULL};
  th_resp r;
  char what[300];
  snprintf(what, sizeof what, "%s %s with %s", method, path, auth ? auth : "no token");
  th_request(d, method, path, body, body ? strlen(body) : 0, NULL, auth ? hdr : NULL, &r);
  cJSON_Delete(th_check_problem(&r, 401, 0, what));
  char wa[200];
  TH_CHECK(th_header(&r, "WWW-Authenticate", wa, sizeof wa) && strncasecmp(wa, "Bearer", 6) == 0,
           "%s: WWW-Authenticate '%s', want Bearer ...", what, wa);
  th_resp_free(&r);
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  th_resp r;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  char tokfile[400];
  /* A trailing newline, as `echo TOKEN > file` leaves it, is not part of the
   * token. */
  th_write_file(&d, "token", TOKEN "\n", tokfile, sizeof tokfile);
  th_daemon_arg(&d, "--token-file");
  th_daemon_arg(&d, tokfile);
  th_daemon_arg(&d, "--cors-origin");
  th_daemon_arg(&d, ORIGIN);
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon with --token-file starts")) goto out;

  /* Health is open. */
  TH_CHECK(th_get(&d, "/health", &r) == 200, "GET /health without token: %ld, want 200",
           r.status);
  th_resp_free(&r);

  /* Everything else needs the token. */
  const char *paths[] = {"/", "/engines", "/engines/geometric", "/jobs", "/jobs/some-id",
                         "/metrics", NULL};
  for (const char *const *p = paths; *p; p++) {
    expect_401(&d, "GET", *p, NULL, NULL);
    expect_401(&d, "GET", *p, "Authorization: Bearer wrong-token", NULL);
  }
  expect_401(&d, "GET", "/jobs", "Authorization: Bearer " TOKEN "x", NULL);
  expect_401(&d, "GET", "/jobs", "Authorization: Basic dXNlcjpwYXNz", NULL);
  expect_401(&d, "POST", "/jobs", NULL, th_scene_small("auth-no", 1));
  expect_401(&d, "DELETE", "/jobs/some-id", NULL, NULL);

  /* With the token. */
  snprintf(d.token, sizeof d.token, "%s", TOKEN);
  TH_CHECK(th_get(&d, "/jobs", &r) == 200, "GET /jobs with token: %ld", r.status);
  th_resp_free(&r);
  TH_CHECK(th_get(&d, "/metrics", &r) == 200, "GET /metrics with token: %ld", r.status);
  th_resp_free(&r);
  char id[128];
  TH_CHECK(th_submit(&d, th_scene_small("auth-yes", 2), id, sizeof id) == 201,
           "POST /jobs with token: 201");
  {
    /* The scheme name is case-insensitive (RFC 9110 11.1). */
    const char *hdr[] = {"Authorization: bearer " TOKEN, NULL};
    th_request(&d, "GET", "/jobs", NULL, 0, NULL, hdr, &r);
    TH_CHECK(r.status == 200, "'bearer' in lower case accepted (got %ld)", r.status);
    th_resp_free(&r);
  }
  d.token[0] = 0;

  /* CORS: the allowed origin gets the header, on 2xx and on errors. */
  {
    const char *hdr[] = {"Origin: " ORIGIN, NULL};
    char acao[256];
    th_request(&d, "GET", "/health", NULL, 0, NULL, hdr, &r);
    TH_CHECK(th_header(&r, "Access-Control-Allow-Origin", acao, sizeof acao) &&
                 !strcmp(acao, ORIGIN),
             "GET /health from the allowed origin: ACAO '%s'", acao);
    th_resp_free(&r);
    th_request(&d, "GET", "/jobs", NULL, 0, NULL, hdr, &r);
    TH_CHECK(r.status == 401, "cross-origin GET /jobs without token still 401");
    TH_CHECK(th_header(&r, "Access-Control-Allow-Origin", acao, sizeof acao) &&
                 !strcmp(acao, ORIGIN),
             "the 401 carries ACAO so the web page can read the problem ('%s')", acao);
    th_resp_free(&r);
    const char *other[] = {"Origin: https://evil.example", NULL};
    th_request(&d, "GET", "/health", NULL, 0, NULL, other, &r);
    TH_CHECK(!th_header(&r, "Access-Control-Allow-Origin", acao, sizeof acao) ||
                 (strcmp(acao, "https://evil.example") && strcmp(acao, "*")),
             "another origin is not allowed (ACAO '%s')", acao);
    th_resp_free(&r);
    const char *pre[] = {"Origin: " ORIGIN, "Access-Control-Request-Method: POST",
                         "Access-Control-Request-Headers: authorization, content-type", NULL};
    th_request(&d, "OPTIONS", "/jobs", NULL, 0, NULL, pre, &r);
    TH_CHECK(r.status == 204, "preflight OPTIONS /jobs: %ld, want 204", r.status);
    TH_CHECK(th_header(&r, "Access-Control-Allow-Origin", acao, sizeof acao) &&
                 !strcmp(acao, ORIGIN),
             "preflight ACAO '%s'", acao);
    char m[256], h[256];
    th_header(&r, "Access-Control-Allow-Methods", m, sizeof m);
    th_header(&r, "Access-Control-Allow-Headers", h, sizeof h);
    TH_CHECK(strstr(m, "POST") != NULL, "preflight allows POST ('%s')", m);
    TH_CHECK(strcasestr(h, "authorization") && strcasestr(h, "content-type"),
             "preflight allows the Authorization and Content-Type headers ('%s')", h);
    th_resp_free(&r);
  }
  {
    int code = th_daemon_stop(&d);
    TH_CHECK(code == 0, "SIGTERM: exit 0 (got %d)", code);
  }

  /* Auth off: the same requests need no token; no CORS header without
   * --cors-origin. */
  {
    th_daemon d2;
    if (th_daemon_init(&d2, argv[1]) == 0 && TH_CHECK(th_daemon_start(&d2) == 0, "daemon without auth starts")) {
      const char *open_paths[] = {"/", "/engines", "/jobs", "/metrics", "/health", NULL};
      for (const char *const *p = open_paths; *p; p++) {
        th_get(&d2, *p, &r);
        TH_CHECK(r.status == 200, "auth off: GET %s -> %ld, want 200", *p, r.status);
        th_resp_free(&r);
      }
      char id2[128];
      TH_CHECK(th_submit(&d2, th_scene_small("auth-off", 3), id2, sizeof id2) == 201,
               "auth off: POST /jobs -> 201");
      const char *hdr[] = {"Origin: " ORIGIN, NULL};
      th_request(&d2, "GET", "/health", NULL, 0, NULL, hdr, &r);
      TH_CHECK(!th_header(&r, "Access-Control-Allow-Origin", NULL, 0),
               "no --cors-origin: no ACAO header");
      th_resp_free(&r);
      th_daemon_stop(&d2);
    }
    th_daemon_cleanup(&d2);
  }
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_auth");
}
