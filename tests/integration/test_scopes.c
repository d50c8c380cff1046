/* Token scopes (issue 11, hardening): a token file line is "TOKEN [SCOPE]"
 * with the scope read (GET/HEAD), submit (read + POST /jobs) or all (the
 * default, also DELETE). A token used beyond its scope gets 403 problem+json
 * and changes nothing; an unknown token still gets 401; an unknown scope in
 * the file stops the daemon at start. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static long call(th_daemon *d, const char *tok, const char *method, const char *path,
                 const char *body, th_resp *r) {
  char auth[200];
  snprintf(auth, sizeof auth, "Authorization: Bearer %s", tok);
  const char *h[] = {auth, NULL};
  return th_request(d, method, path, body, body ? strlen(body) : 0, NULL, h, r);
}

static void expect(th_daemon *d, const char *tok, const char *method, const char *path,
                   const char *body, long want) {
  th_resp r;
  long st = call(d, tok, method, path, body, &r);
  char what[300];
  snprintf(what, sizeof what, "%s %s with the %s token", method, path, tok);
  if (want == 403 || want == 401)
    cJSON_Delete(th_check_problem(&r, want, 0, what));
  else
    TH_CHECK(st == want, "%s: %ld, want %ld", what, st, want);
  th_resp_free(&r);
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  char tokfile[400];
  th_write_file(&d, "tokens",
                "# scopes\nreader-tok read\nsubmit-tok   submit\nadmin-tok all\nplain-tok\n",
                tokfile, sizeof tokfile);
  th_daemon_arg(&d, "--token-file");
  th_daemon_arg(&d, tokfile);
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon with scoped tokens starts")) goto out;
  snprintf(d.token, sizeof d.token, "admin-tok"); /* for the harness's own polls */

  const char *scene = th_scene_small("scopes", 1);
  char id[64] = "", path[128];
  th_resp r;
  if (call(&d, "admin-tok", "POST", "/jobs", scene, &r) == 201) {
    cJSON *j = th_json(&r);
    snprintf(id, sizeof id, "%s", th_str(j, "id") ? th_str(j, "id") : "");
    cJSON_Delete(j);
  }
  th_resp_free(&r);
  TH_CHECK(id[0], "the all-scope token submits");
  snprintf(path, sizeof path, "/jobs/%s", id);

  /* read: every GET, nothing else. */
  expect(&d, "reader-tok", "GET", "/jobs", NULL, 200);
  expect(&d, "reader-tok", "GET", path, NULL, 200);
  expect(&d, "reader-tok", "GET", "/metrics", NULL, 200);
  expect(&d, "reader-tok", "HEAD", "/jobs", NULL, 200);
  expect(&d, "reader-tok", "POST", "/jobs", scene, 403);
  expect(&d, "reader-tok", "DELETE", path, NULL, 403);
  /* submit: GET and POST, no DELETE. */
  expect(&d, "submit-tok", "GET", "/jobs", NULL, 200);
  expect(&d, "submit-tok", "POST", "/jobs", th_scene_small("scopes-submit", 2), 201);
  expect(&d, "submit-tok", "DELETE", path, NULL, 403);
  /* 403 changed nothing: the job is still there and not dismissed. */
  cJSON *j = th_wait_job(&d, id, "successful,failed,dismissed", 30);
  TH_CHECK(j && !strcmp(th_str(j, "status"), "successful"), "the job survived the refused "
           "DELETEs (status %s)", th_str(j, "status"));
  cJSON_Delete(j);
  /* all (explicit or by default): everything. */
  expect(&d, "plain-tok", "DELETE", path, NULL, 200);
  expect(&d, "admin-tok", "GET", path, NULL, 200);
  /* Unknown tokens are still 401; a method outside the scope is 403 before
   * 405, so a read token learns nothing about what else a path takes. */
  expect(&d, "nobody", "GET", "/jobs", NULL, 401);
  expect(&d, "reader-tok", "PUT", "/jobs", "{}", 403);
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop");

  /* An unknown scope is a configuration error. */
  th_write_file(&d, "tokens", "tok writer\n", tokfile, sizeof tokfile);
  TH_CHECK(th_daemon_start(&d) != 0, "an unknown scope in the token file stops the start");
out:
  th_daemon_cleanup(&d);
  return th_finish("integration_scopes");
}
