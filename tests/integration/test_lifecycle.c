/* Whole life cycle against the real daemon: discovery routes, submit, poll to
 * success, results, series as JSON and CSV, an artifact, list/filter, health,
 * metrics, and a clean SIGTERM exit. Also checks that the CLI (`tumbler run`)
 * gives the same summary as the daemon for the same scene (one code path). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>

#include "harness.h"

static cJSON *get_json(th_daemon *d, const char *path, long want, th_resp *keep) {
  th_resp r;
  th_get(d, path, &r);
  TH_CHECK(r.status == want, "GET %s: status %ld, want %ld; body %.200s", path, r.status,
           want, r.body);
  cJSON *j = th_json(&r);
  if (want == 200) {
    char ct[128];
    th_header(&r, "Content-Type", ct, sizeof ct);
    TH_CHECK(strncasecmp(ct, "application/json", 16) == 0,
             "GET %s: Content-Type '%s', want application/json", path, ct);
    TH_CHECK(j != NULL, "GET %s: body is not JSON: %.200s", path, r.body);
  }
  if (keep)
    *keep = r;
  else
    th_resp_free(&r);
  return j;
}

/* Runs `tumbler run FILE` and returns its stdout parsed (NULL on failure). */
static cJSON *cli_run(const char *bin, const char *file, int *exit_code, char *err,
                      size_t errcap) {
  char cmd[2048];
  snprintf(cmd, sizeof cmd, "'%s' run '%s' 2>'%s.err'", bin, file, file);
  FILE *p = popen(cmd, "r");
  if (!p) return NULL;
  size_t cap = 1 << 16, n = 0, k;
  char *buf = malloc(cap);
  while (buf && (k = fread(buf + n, 1, cap - n - 1, p)) > 0) {
    n += k;
    if (cap - n < 2) {
      char *nb = realloc(buf, cap * 2);
      if (!nb) break;
      buf = nb;
      cap *= 2;
    }
  }
  int st = pclose(p);
  *exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  if (buf) buf[n] = 0;
  cJSON *j = buf ? cJSON_Parse(buf) : NULL;
  free(buf);
  snprintf(cmd, sizeof cmd, "%s.err", file);
  FILE *e = fopen(cmd, "r");
  if (e && err && errcap) {
    size_t m = fread(err, 1, errcap - 1, e);
    err[m] = 0;
  } else if (err && errcap) {
    err[0] = 0;
  }
  if (e) fclose(e);
  return j;
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s TUMBLER_BIN\n", argv[0]);
    return 2;
  }
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "2");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;

  /* Discovery. */
  cJSON *root = get_json(&d, "/", 200, NULL);
  TH_CHECK(cJSON_IsArray(cJSON_GetObjectItem(root, "links")), "GET / has a links array");
  cJSON_Delete(root);
  cJSON *engines = get_json(&d, "/engines", 200, NULL);
  {
    const cJSON *list = cJSON_IsArray(engines) ? engines : cJSON_GetObjectItem(engines, "engines");
    int found = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, list) {
      const char *n = cJSON_IsString(e) ? e->valuestring : th_str(e, "name");
      if (n && strcmp(n, "geometric") == 0) found = 1;
    }
    TH_CHECK(found, "GET /engines lists geometric");
  }
  cJSON_Delete(engines);
  cJSON *geo = get_json(&d, "/engines/geometric", 200, NULL);
  TH_CHECK(th_str(geo, "name") && strcmp(th_str(geo, "name"), "geometric") == 0,
           "GET /engines/geometric has name geometric");
  cJSON_Delete(geo);
  th_resp r;
  th_get(&d, "/engines/no-such-engine", &r);
  cJSON_Delete(th_check_problem(&r, 404, 0, "GET /engines/no-such-engine"));
  th_resp_free(&r);

  cJSON *health = get_json(&d, "/health", 200, NULL);
  TH_CHECK(th_str(health, "status") && strcmp(th_str(health, "status"), "ok") == 0,
           "health status ok");
  TH_CHECK(th_num(health, "workers", -1) == 2, "health workers == 2 (got %g)",
           th_num(health, "workers", -1));
  TH_CHECK(th_num(health, "queue_depth", -1) >= 0 && th_num(health, "busy_workers", -1) >= 0,
           "health has queue_depth and busy_workers");
  cJSON_Delete(health);

  /* Submit. */
  const char *scene = th_scene_small("lifecycle", 7);
  th_post_json(&d, "/jobs", scene, &r);
  if (!TH_CHECK(r.status == 201, "POST /jobs: status %ld, want 201; body %.400s", r.status,
                r.body)) {
    th_resp_free(&r);
    goto stop;
  }
  char loc[256], id[128];
  th_header(&r, "Location", loc, sizeof loc);
  cJSON *info = th_json(&r);
  th_check_status_info(info, "POST /jobs body");
  snprintf(id, sizeof id, "%s", th_str(info, "jobID") ? th_str(info, "jobID") : "");
  {
    char want[256];
    snprintf(want, sizeof want, "/jobs/%s", id);
    size_t wl = strlen(want), ll = strlen(loc);
    /* Absolute or relative Location, ending in /jobs/{id}. */
    TH_CHECK(ll >= wl && strcmp(loc + ll - wl, want) == 0, "Location '%s' ends with %s", loc,
             want);
  }
  const char *st0 = th_str(info, "status");
  TH_CHECK(st0 && (!strcmp(st0, "accepted") || !strcmp(st0, "running") ||
                   !strcmp(st0, "successful")),
           "new job status '%s'", st0 ? st0 : "");
  TH_CHECK(th_str(info, "label") && !strcmp(th_str(info, "label"), "lifecycle"),
           "label echoed");
  TH_CHECK(th_str(info, "engine") && !strcmp(th_str(info, "engine"), "geometric"),
           "engine echoed");
  cJSON_Delete(info);
  th_resp_free(&r);

  /* Poll. */
  cJSON *done = th_wait_job(&d, id, "successful,failed,dismissed", 60);
  th_check_status_info(done, "finished job");
  const char *fs = th_str(done, "status");
  if (!TH_CHECK(fs && !strcmp(fs, "successful"), "job ends successful (got %s, message %s)",
                fs ? fs : "(none)", th_str(done, "message") ? th_str(done, "message") : "")) {
    cJSON_Delete(done);
    goto stop;
  }
  TH_CHECK(th_num(done, "attempts", 0) == 1, "attempts == 1 (got %g)",
           th_num(done, "attempts", 0));
  TH_CHECK(strcmp(th_str(done, "created"), th_str(done, "started")) <= 0 &&
               strcmp(th_str(done, "started"), th_str(done, "finished")) <= 0,
           "created <= started <= finished (same zone)");
  cJSON_Delete(done);

  /* Results. */
  char path[512];
  snprintf(path, sizeof path, "/jobs/%s/results", id);
  cJSON *res = get_json(&d, path, 200, NULL);
  TH_CHECK(th_str(res, "job") && !strcmp(th_str(res, "job"), id), "results.job == id");
  TH_CHECK(th_str(res, "engine") && !strcmp(th_str(res, "engine"), "geometric"),
           "results.engine");
  TH_CHECK(th_str(res, "status") && !strcmp(th_str(res, "status"), "successful"),
           "results.status successful");
  const cJSON *summary = cJSON_GetObjectItem(res, "summary");
  double eff = th_num(summary, "efficiency", -1);
  TH_CHECK(eff >= 0 && eff <= 1, "summary.efficiency in [0,1] (got %g)", eff);
  const cJSON *fill = cJSON_GetObjectItem(res, "fill");
  TH_CHECK(th_num(fill, "level", -1) == 0.3, "fill.level == 0.3 echoed");
  TH_CHECK(th_num(fill, "mass_fraction", -1) > 0 && th_num(fill, "mass_fraction", 2) < 1,
           "fill.mass_fraction reported");
  const cJSON *series = cJSON_GetObjectItem(cJSON_GetObjectItem(res, "series"), "interface");
  const cJSON *pts = cJSON_GetObjectItem(series, "points");
  int npts = cJSON_GetArraySize(pts);
  TH_CHECK(npts >= 2, "series.interface has points (%d)", npts);
  TH_CHECK(cJSON_IsObject(cJSON_GetObjectItem(res, "cost")), "results.cost present");

  /* Series JSON. */
  snprintf(path, sizeof path, "/jobs/%s/series/interface", id);
  cJSON *sj = get_json(&d, path, 200, NULL);
  TH_CHECK(th_str(sj, "name") && !strcmp(th_str(sj, "name"), "interface"), "series name");
  TH_CHECK(th_str(sj, "x") != NULL && th_str(sj, "y") != NULL, "series x/y labels");
  TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(sj, "points")) == npts,
           "series endpoint has the same %d points as results", npts);
  {
    /* Same numbers as in the results document. */
    const cJSON *a = cJSON_GetObjectItem(sj, "points");
    int same = cJSON_Compare(a, pts, 1);
    TH_CHECK(same, "series points equal results.series.interface.points");
  }
  cJSON_Delete(sj);

  /* Series CSV, both ways of asking. */
  for (int way = 0; way < 2; way++) {
    const char *hdr[] = {"Accept: text/csv", NULL};
    if (way == 0) {
      th_request(&d, "GET", path, NULL, 0, NULL, hdr, &r);
    } else {
      char p2[560];
      snprintf(p2, sizeof p2, "%s?format=csv", path);
      th_get(&d, p2, &r);
    }
    char ct[128];
    th_header(&r, "Content-Type", ct, sizeof ct);
    TH_CHECK(r.status == 200, "CSV (%s): status %ld", way ? "?format=csv" : "Accept", r.status);
    TH_CHECK(strncasecmp(ct, "text/csv", 8) == 0, "CSV Content-Type '%s'", ct);
    TH_CHECK(r.body && strncmp(r.body, "revolutions,interface\n", 22) == 0,
             "CSV header line is the x label and the series name, "
             "revolutions,interface (got %.30s)", r.body ? r.body : "");
    int lines = 0;
    for (const char *p = r.body; p && *p; p++)
      if (*p == '\n') lines++;
    if (r.len && r.body[r.len - 1] != '\n') lines++;
    TH_CHECK(lines == npts + 1, "CSV has %d data rows, want %d", lines - 1, npts);
    /* First data row equals the first point. */
    const char *row = r.body ? strchr(r.body, '\n') : NULL;
    if (row && npts > 0) {
      double x = 0, y = 0;
      int got = sscanf(row + 1, "%lf,%lf", &x, &y);
      const cJSON *p0 = cJSON_GetArrayItem(pts, 0);
      double x0 = cJSON_GetArrayItem(p0, 0)->valuedouble, y0 = cJSON_GetArrayItem(p0, 1)->valuedouble;
      TH_CHECK(got == 2 && x == x0 && y == y0, "CSV first row %g,%g equals JSON point %g,%g", x,
               y, x0, y0);
    }
    th_resp_free(&r);
  }
  snprintf(path, sizeof path, "/jobs/%s/series/no-such-series", id);
  th_get(&d, path, &r);
  cJSON_Delete(th_check_problem(&r, 404, 0, "GET unknown series"));
  th_resp_free(&r);

  /* An artifact (snapshot PNG). */
  const cJSON *arts = cJSON_GetObjectItem(res, "artifacts");
  TH_CHECK(cJSON_GetArraySize(arts) >= 1, "results list at least one artifact (snapshots asked)");
  const cJSON *a0 = cJSON_GetArrayItem(arts, 0);
  if (a0) {
    const char *name = th_str(a0, "name");
    const char *href = th_str(a0, "href");
    TH_CHECK(th_str(a0, "type") && !strcmp(th_str(a0, "type"), "image/png"),
             "artifact type image/png");
    snprintf(path, sizeof path, "/jobs/%s/artifacts/%s", id, name ? name : "");
    TH_CHECK(href && strstr(href, path) != NULL, "artifact href '%s' contains %s",
             href ? href : "", path);
    th_get(&d, path, &r);
    char ct[128];
    th_header(&r, "Content-Type", ct, sizeof ct);
    TH_CHECK(r.status == 200 && !strcmp(ct, "image/png"), "GET %s -> %ld %s", path, r.status,
             ct);
    TH_CHECK(r.len > 8 && memcmp(r.body, "\x89PNG\r\n\x1a\n", 8) == 0,
             "artifact is a PNG (%zu bytes)", r.len);
    th_resp_free(&r);
  }
  snprintf(path, sizeof path, "/jobs/%s/artifacts/no-such.png", id);
  th_get(&d, path, &r);
  cJSON_Delete(th_check_problem(&r, 404, 0, "GET unknown artifact"));
  th_resp_free(&r);

  /* List and filter. */
  {
    cJSON *l = get_json(&d, "/jobs?state=successful&engine=geometric&label=lifecycle", 200, NULL);
    const cJSON *jobs = cJSON_GetObjectItem(l, "jobs");
    int found = 0;
    const cJSON *j;
    cJSON_ArrayForEach(j, jobs) if (th_str(j, "jobID") && !strcmp(th_str(j, "jobID"), id)) found = 1;
    TH_CHECK(found, "GET /jobs?state=successful&engine=geometric&label=lifecycle lists the job");
    TH_CHECK(cJSON_IsNumber(cJSON_GetObjectItem(l, "count")), "list has a numeric count");
    const cJSON *next = cJSON_GetObjectItem(l, "next");
    TH_CHECK(cJSON_IsNull(next) || cJSON_IsString(next), "list next is a string or null");
    cJSON_Delete(l);
    l = get_json(&d, "/jobs?state=failed", 200, NULL);
    TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")) == 0, "no failed jobs listed");
    cJSON_Delete(l);
    l = get_json(&d, "/jobs?shape=circle&fill_min=0.25&fill_max=0.35&efficiency_min=0", 200,
                 NULL);
    found = 0;
    cJSON_ArrayForEach(j, cJSON_GetObjectItem(l, "jobs")) if (th_str(j, "jobID") &&
                                                             !strcmp(th_str(j, "jobID"), id)) found = 1;
    TH_CHECK(found, "shape=circle&fill_min/max&efficiency_min lists the job");
    cJSON_Delete(l);
    l = get_json(&d, "/jobs?shape=triangle", 200, NULL);
    TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")) == 0,
             "shape=triangle does not list a circle job");
    cJSON_Delete(l);
    /* Shape filters by name and by number of sides: a triangle job. */
    {
      char tri[128];
      const char *ts =
          "{\"engine\":\"geometric\",\"label\":\"lifecycle-triangle\","
          "\"container\":{\"shape\":\"regular_polygon\",\"sides\":3,\"radius\":0.1},"
          "\"fill\":{\"level\":0.15},\"rotation\":{\"direction\":\"cw\",\"revolutions\":2},"
          "\"resolution\":{\"cells\":32},\"outputs\":[\"efficiency\"],\"seed\":3}";
      if (TH_CHECK(th_submit(&d, ts, tri, sizeof tri) == 201, "triangle job accepted")) {
        const char *q[] = {"/jobs?shape=triangle", "/jobs?shape=regular_polygon", "/jobs?shape=square",
                           "/jobs?shape=circle"};
        const int want[] = {1, 1, 0, 0};
        for (int k = 0; k < 4; k++) {
          l = get_json(&d, q[k], 200, NULL);
          int has = 0;
          cJSON_ArrayForEach(j, cJSON_GetObjectItem(l, "jobs")) if (th_str(j, "jobID") &&
                                                                   !strcmp(th_str(j, "jobID"), tri)) has = 1;
          TH_CHECK(has == want[k], "GET %s %s the triangle job", q[k], want[k] ? "lists" : "does not list");
          cJSON_Delete(l);
        }
        cJSON_Delete(th_wait_job(&d, tri, "successful,failed,dismissed", 30));
      }
    }
    l = get_json(&d, "/jobs?fill_min=0.5", 200, NULL);
    TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")) == 0,
             "fill_min=0.5 excludes the 0.3 job");
    cJSON_Delete(l);
    char q[128];
    snprintf(q, sizeof q, "/jobs?efficiency_min=%.17g", eff + 1e-9);
    l = get_json(&d, q, 200, NULL);
    found = 0;
    cJSON_ArrayForEach(j, cJSON_GetObjectItem(l, "jobs")) if (th_str(j, "jobID") &&
                                                             !strcmp(th_str(j, "jobID"), id)) found = 1;
    TH_CHECK(!found, "efficiency_min just above its efficiency excludes the job");
    cJSON_Delete(l);
    l = get_json(&d, "/jobs?created_after=2000-01-01T00:00:00Z&created_before=2999-01-01T00:00:00Z",
                 200, NULL);
    TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")) == 2,
             "created_after/created_before window lists the two jobs");
    cJSON_Delete(l);
    l = get_json(&d, "/jobs?created_after=2999-01-01T00:00:00Z", 200, NULL);
    TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")) == 0,
             "created_after in the future lists nothing");
    cJSON_Delete(l);
  }

  /* Metrics. */
  th_get(&d, "/metrics", &r);
  {
    char ct[128];
    th_header(&r, "Content-Type", ct, sizeof ct);
    TH_CHECK(r.status == 200 && strncmp(ct, "text/plain", 10) == 0, "GET /metrics -> %ld %s",
             r.status, ct);
    TH_CHECK(r.body && strstr(r.body, "tumbler_jobs{state=\"successful\"} 2"),
             "metrics: tumbler_jobs{state=\"successful\"} 2");
    TH_CHECK(r.body && strstr(r.body, "tumbler_job_duration_seconds_bucket") &&
                 strstr(r.body, "tumbler_job_duration_seconds_count 2"),
             "metrics: tumbler_job_duration_seconds histogram with count 2");
    TH_CHECK(r.body && strstr(r.body, "tumbler_http_requests_total{") &&
                 strstr(r.body, "code=\"201\""),
             "metrics: tumbler_http_requests_total with code=\"201\"");
  }
  th_resp_free(&r);

  /* The CLI gives the same summary for the same scene. */
  {
    char file[400], err[2048];
    int code = -1;
    th_write_file(&d, "scene.json", scene, file, sizeof file);
    cJSON *cli = cli_run(d.bin, file, &code, err, sizeof err);
    TH_CHECK(code == 0, "tumbler run exits 0 (got %d; stderr %.300s)", code, err);
    TH_CHECK(cli && cJSON_Compare(cJSON_GetObjectItem(cli, "summary"), summary, 1),
             "tumbler run gives the same summary as the daemon");
    TH_CHECK(cli && cJSON_Compare(cJSON_GetObjectItem(cJSON_GetObjectItem(cli, "series"), "interface"),
                                  series, 1),
             "tumbler run gives the same interface series as the daemon");
    cJSON_Delete(cli);
    /* Scene on stdin, artifacts written to a directory: the same PNG names
     * as the daemon's result lists, each a PNG. */
    {
      char cmd[2048], adir[400];
      snprintf(adir, sizeof adir, "%s/artifacts", d.dir);
      snprintf(cmd, sizeof cmd, "'%s' run --artifacts '%s' - < '%s' > '%s/stdin.out' 2>/dev/null",
               d.bin, adir, file, d.dir);
      int st = system(cmd);
      TH_CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0, "tumbler run --artifacts DIR - < scene: exit 0");
      const cJSON *a;
      int n = 0, good = 0;
      cJSON_ArrayForEach(a, cJSON_GetObjectItem(res, "artifacts")) {
        char apath[600];
        unsigned char magic[8] = {0};
        snprintf(apath, sizeof apath, "%s/%s", adir, th_str(a, "name") ? th_str(a, "name") : "?");
        FILE *f = fopen(apath, "rb");
        n++;
        if (f && fread(magic, 1, 8, f) == 8 && !memcmp(magic, "\x89PNG\r\n\x1a\n", 8)) good++;
        if (f) fclose(f);
      }
      TH_CHECK(n > 0 && good == n, "--artifacts wrote %d of the %d PNGs the daemon lists", good, n);
    }
    th_write_file(&d, "bad.json", "{\"engine\":\"geometric\",\"fill\":{\"level\":7}}", file,
                  sizeof file);
    cli = cli_run(d.bin, file, &code, err, sizeof err);
    TH_CHECK(code == 2, "tumbler run on an invalid scene exits 2 (got %d)", code);
    cJSON *prob = cJSON_Parse(err);
    TH_CHECK(prob && th_str(prob, "title") && th_num(prob, "status", 0) == 422 &&
                 cJSON_GetArraySize(cJSON_GetObjectItem(prob, "errors")) >= 1,
             "invalid scene: problem+json with errors on stderr (got %.200s)", err);
    int named = 0;
    const cJSON *e0;
    cJSON_ArrayForEach(e0, cJSON_GetObjectItem(prob, "errors")) {
      if (th_str(e0, "pointer") && !strcmp(th_str(e0, "pointer"), "/fill/level")) named = 1;
    }
    TH_CHECK(named, "CLI problem names /fill/level");
    cJSON_Delete(prob);
    cJSON_Delete(cli);
  }
  cJSON_Delete(res);

stop:;
  int code = th_daemon_stop(&d);
  TH_CHECK(code == 0, "SIGTERM: daemon exits 0 (got %d)", code);
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_lifecycle");
}
