/* Storage faults and backups (issue 11, defect 4 and the backup hardening):
 * - a database whose index pages are damaged (integrity_check reports it) is
 *   refused at start with a clear message, instead of serving 200s;
 * - started anyway (start-up check off), SQLITE_CORRUPT met while answering
 *   gives a 5xx problem+json (never a 404 that hides lost data) and /health
 *   turns 503 unhealthy;
 * - `tumbler backup` while the daemon runs and takes new jobs gives a copy
 *   that passes integrity_check; restored in place of the database, the daemon
 *   serves exactly the jobs of the copy, with the same results, and the jobs
 *   still queued or running in the copy run again to the same results. */
#include <signal.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "harness.h"

static int serve_has(const char *bin, const char *opt) {
  const char *args[] = {"serve", "--help", NULL};
  char *out = NULL;
  th_run_cli(bin, args, NULL, &out, NULL);
  int has = out && strstr(out, opt) != NULL;
  free(out);
  return has;
}

static char *integrity(const char *path) {
  sqlite3 *db = NULL;
  char *out = NULL;
  if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK) {
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      out = strdup((const char *)sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return out ? out : strdup("cannot open");
}

/* Writes zeros over the b-tree page header of every automatic (UNIQUE) index
 * of `jobs` (id and idem_key): the table rows stay, their index is damaged. */
static int damage_indexes(const char *path) {
  sqlite3 *db = NULL;
  int roots[8], n = 0, pgsz = 4096;
  if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) != SQLITE_OK) return -1;
  sqlite3_stmt *st = NULL;
  sqlite3_prepare_v2(db, "SELECT rootpage FROM sqlite_schema WHERE type = 'index' AND"
                         " tbl_name = 'jobs' AND sql IS NULL", -1, &st, NULL);
  while (st && sqlite3_step(st) == SQLITE_ROW && n < 8) roots[n++] = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  sqlite3_prepare_v2(db, "PRAGMA page_size", -1, &st, NULL);
  if (st && sqlite3_step(st) == SQLITE_ROW) pgsz = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  FILE *f = fopen(path, "r+b");
  if (!f || !n) {
    if (f) fclose(f);
    return -1;
  }
  char junk[12];
  memset(junk, 0x77, sizeof junk); /* not a page type, absurd cell counts */
  for (int i = 0; i < n; i++) {
    fseek(f, (long)(roots[i] - 1) * pgsz, SEEK_SET);
    fwrite(junk, 1, sizeof junk, f);
  }
  fclose(f);
  return n;
}

static cJSON *get_json(th_daemon *d, const char *path, long *status) {
  th_resp r;
  *status = th_get(d, path, &r);
  cJSON *j = th_json(&r);
  th_resp_free(&r);
  return j;
}

static void corrupt(const char *bin) {
  th_daemon d;
  if (th_daemon_init(&d, bin) != 0) return;
  char ids[5][64];
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  for (int i = 0; i < 5; i++) th_submit(&d, th_scene_small("corrupt", 10 + i), ids[i], 64);
  for (int i = 0; i < 5; i++) cJSON_Delete(th_wait_job(&d, ids[i], "successful,failed", 30));
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop");
  int n = damage_indexes(d.db);
  char *ic = integrity(d.db);
  th_note("damaged %d index root pages; integrity_check: %.100s", n, ic);
  TH_CHECK(n > 0 && strcmp(ic, "ok") != 0, "the damage is real (integrity_check not ok)");
  free(ic);

  /* At start: refused, with a message naming the problem. */
  int rc = th_daemon_start(&d);
  TH_CHECK(rc != 0, "a corrupt database is refused at start");
  if (rc == 0) {
    long st;
    cJSON_Delete(get_json(&d, "/health", &st));
    th_note("the daemon started on a corrupt file; /health %ld", st);
    th_daemon_signal(&d, SIGKILL, 5);
  } else {
    FILE *f = fopen(d.log, "r");
    char line[2048] = "";
    int said = 0;
    while (f && fgets(line, sizeof line, f))
      if (strstr(line, "corrupt")) said = 1;
    if (f) fclose(f);
    TH_CHECK(said, "its stderr says the database is corrupt");
  }

  /* Started anyway: corruption met at run time is a 5xx and an unhealthy
   * /health, never a 404. */
  if (serve_has(bin, "integrity-timeout")) {
    th_daemon_arg(&d, "--integrity-timeout");
    th_daemon_arg(&d, "0");
  }
  if (!TH_CHECK(th_daemon_start(&d) == 0, "starts with the check off")) goto out;
  char path[2048];
  snprintf(path, sizeof path, "/jobs/%s", ids[2]);
  long st;
  cJSON *j = get_json(&d, path, &st);
  th_note("GET %s on the damaged index: %ld %s", path, st, th_str(j, "type"));
  TH_CHECK(st >= 500 && st <= 599, "GET of a job through a damaged index: 5xx, got %ld", st);
  cJSON_Delete(j);
  th_resp hr;
  th_get(&d, "/health", &hr);
  j = th_check_problem(&hr, 503, 0, "/health on a corrupt database");
  TH_CHECK(th_str(j, "type") && strstr(th_str(j, "type"), "storage-unhealthy"),
           "/health is 503 storage-unhealthy (got %ld %s)", hr.status, th_str(j, "type"));
  th_note("/health: %s", th_str(j, "storage"));
  cJSON_Delete(j);
  th_resp_free(&hr);
  th_daemon_signal(&d, SIGKILL, 5);
out:
  th_daemon_cleanup(&d);
}

static cJSON *results(th_daemon *d, const char *id) {
  char path[2048];
  long st;
  snprintf(path, sizeof path, "/jobs/%s/results", id);
  return get_json(d, path, &st);
}

#define NB 24

static void backup(const char *bin) {
  th_daemon d;
  if (th_daemon_init(&d, bin) != 0) return;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  char ids[NB][64];
  for (int i = 0; i < NB; i++) th_submit(&d, th_scene_small("backup", 100 + i), ids[i], 64);
  /* The backup while jobs run and new ones come in. */
  char out_path[400];
  snprintf(out_path, sizeof out_path, "%s/backup.db", d.dir);
  const char *args[] = {"backup", "--db", d.db, out_path, NULL};
  char *err = NULL;
  double t0 = th_now();
  int rc = th_run_cli(bin, args, NULL, NULL, &err);
  th_note("tumbler backup: exit %d in %.3f s: %s", rc, th_now() - t0, err ? err : "");
  free(err);
  TH_CHECK(rc == 0, "tumbler backup while the daemon runs: exit %d", rc);
  char extra[64];
  th_submit(&d, th_scene_small("after-backup", 999), extra, sizeof extra);
  for (int i = 0; i < NB; i++) cJSON_Delete(th_wait_job(&d, ids[i], "successful,failed", 60));
  cJSON_Delete(th_wait_job(&d, extra, "successful,failed", 60));
  cJSON *live[NB];
  for (int i = 0; i < NB; i++) live[i] = results(&d, ids[i]);
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop");
  if (rc != 0) {
    for (int i = 0; i < NB; i++) cJSON_Delete(live[i]);
    goto out;
  }
  char *ic = integrity(out_path);
  TH_CHECK(strcmp(ic, "ok") == 0, "the copy passes integrity_check (%s)", ic);
  free(ic);

  /* Restore as README says: the copy in place of the file, no -wal/-shm. */
  char p[400];
  rename(out_path, d.db);
  snprintf(p, sizeof p, "%s-wal", d.db);
  unlink(p);
  snprintf(p, sizeof p, "%s-shm", d.db);
  unlink(p);
  if (!TH_CHECK(th_daemon_start(&d) == 0, "starts on the restored copy")) {
    for (int i = 0; i < NB; i++) cJSON_Delete(live[i]);
    goto out;
  }
  int same = 0, rerun = 0;
  for (int i = 0; i < NB; i++) {
    cJSON *j = th_wait_job(&d, ids[i], "successful,failed", 60);
    TH_CHECK(j && th_str(j, "status") && !strcmp(th_str(j, "status"), "successful"),
             "job %d of the copy ends successful (got %s)", i, th_str(j, "status"));
    if (th_num(j, "attempts", 0) > 1) rerun++;
    cJSON_Delete(j);
    cJSON *r = results(&d, ids[i]);
    const char *keys[] = {"summary", "series", "fill", NULL};
    int eq = 1;
    for (const char *const *k = keys; *k; k++)
      eq &= cJSON_Compare(cJSON_GetObjectItem(r, *k), cJSON_GetObjectItem(live[i], *k), 1);
    TH_CHECK(eq, "job %d: the restored result equals the live one", i);
    same += eq;
    cJSON_Delete(r);
    cJSON_Delete(live[i]);
  }
  long st;
  char path[2048];
  snprintf(path, sizeof path, "/jobs/%s", extra);
  cJSON_Delete(get_json(&d, path, &st));
  TH_CHECK(st == 404, "the job submitted after the backup is not in the copy (%ld)", st);
  th_note("restored: %d/%d results equal, %d re-run from the copy's queue", same, NB, rerun);
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop after the restore");
out:
  th_daemon_cleanup(&d);
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  corrupt(argv[1]);
  backup(argv[1]);
  return th_finish("integration_storage");
}
