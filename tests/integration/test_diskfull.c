/* Disk full (issue 11, defect 1 and its "Must show"): the database lives on a
 * small tmpfs mounted by this test (root only; otherwise the test is skipped
 * through ctest's SKIP_RETURN_CODE with the reason). A filler file takes the
 * last free byte while a job runs. Then:
 * - POST /jobs gets 503 problem+json with Retry-After, /health says why;
 * - the job whose result cannot be written stays `running` (true: its worker
 *   holds the result) instead of being forgotten;
 * - once the filler is removed, the job ends successful by itself, new jobs
 *   are taken and run, /health is ok, nothing is left running or accepted,
 *   and integrity_check of the file is ok. */
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include "harness.h"

static long health(th_daemon *d, char *storage, size_t cap) {
  th_resp r;
  long st = th_get(d, "/health", &r);
  cJSON *j = th_json(&r);
  snprintf(storage, cap, "%s", th_str(j, "storage") ? th_str(j, "storage") : "(none)");
  cJSON_Delete(j);
  th_resp_free(&r);
  return st;
}

static long fill(const char *path) {
  int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
  if (fd < 0) return -1;
  static char block[65536];
  long total = 0;
  for (;;) {
    ssize_t w = write(fd, block, sizeof block);
    if (w <= 0) break;
    total += w;
  }
  /* Smaller pieces for the last partial block. */
  for (;;) {
    ssize_t w = write(fd, block, 512);
    if (w <= 0) break;
    total += w;
  }
  close(fd);
  return total;
}

static const char *job_state(th_daemon *d, const char *id, char *buf, size_t cap) {
  cJSON *j = th_job(d, id);
  snprintf(buf, cap, "%s", th_str(j, "status") ? th_str(j, "status") : "?");
  cJSON_Delete(j);
  return buf;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  char mnt[300], filler[400], storage[512], state[32];
  snprintf(mnt, sizeof mnt, "%s/mnt", d.dir);
  mkdir(mnt, 0700);
  if (mount("tmpfs", mnt, "tmpfs", MS_NOSUID | MS_NODEV, "size=8m,mode=0700") != 0) {
    printf("SKIP: cannot mount a tmpfs for the disk-full test (%s; needs root or "
           "CAP_SYS_ADMIN)\n",
           strerror(errno));
    th_daemon_cleanup(&d);
    return 77;
  }
  snprintf(d.db, sizeof d.db, "%s/tumbler.db", mnt);
  snprintf(filler, sizeof filler, "%s/filler", mnt);
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  char id[64], id2[64], late[64];
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts on the tmpfs")) goto out;
  TH_CHECK(th_submit(&d, th_scene_small("before", 1), id, sizeof id) == 201, "job before");
  cJSON_Delete(th_wait_job(&d, id, "successful,failed", 30));

  /* A job of ~2 s, then the disk fills while it runs. */
  const char *revs = getenv("TUMBLER_TEST_LONG_REVS");
  char scene[1024];
  snprintf(scene, sizeof scene,
           "{\"engine\":\"geometric\",\"label\":\"disk-full\","
           "\"container\":{\"shape\":\"circle\",\"radius\":0.1},\"fill\":{\"level\":0.3},"
           "\"rotation\":{\"revolutions\":%g},\"resolution\":{\"cells\":256},"
           "\"outputs\":[\"efficiency\",\"snapshots\"],\"seed\":3}",
           (revs ? atof(revs) : 4000) / 3);
  TH_CHECK(th_submit(&d, scene, id2, sizeof id2) == 201, "long job accepted");
  cJSON_Delete(th_wait_job(&d, id2, "running", 10));
  long filled = fill(filler);
  th_note("filler: %ld bytes; the tmpfs is full", filled);

  /* POST while full: 503 problem+json with Retry-After. */
  th_resp r;
  th_post_json(&d, "/jobs", th_scene_small("while-full", 2), &r);
  cJSON_Delete(th_check_problem(&r, 503, 0, "POST on a full disk"));
  char ra[32] = "";
  TH_CHECK(th_header(&r, "Retry-After", ra, sizeof ra), "503 has Retry-After");
  th_resp_free(&r);
  long hs = health(&d, storage, sizeof storage);
  th_note("/health while full: %ld, storage: %s", hs, storage);
  TH_CHECK(hs == 503, "/health says the storage is failing (got %ld)", hs);

  /* The job's run ends while the disk is full: it must not be lost. */
  double t0 = th_now();
  while (th_now() - t0 < 30) {
    FILE *f = fopen(d.log, "r");
    char line[1024];
    int refused = 0;
    while (f && fgets(line, sizeof line, f))
      if (strstr(line, "refused its outcome")) refused = 1;
    if (f) fclose(f);
    if (refused || strcmp(job_state(&d, id2, state, sizeof state), "running") != 0) break;
    th_sleep_ms(200);
  }
  th_note("job %s after its run on a full disk: %s", id2, job_state(&d, id2, state, sizeof state));
  TH_CHECK(!strcmp(state, "running"), "it is still running (its result is held), got %s", state);

  /* Space comes back: everything resumes by itself. */
  unlink(filler);
  th_note("filler removed");
  cJSON *j = th_wait_job(&d, id2, "successful,failed,dismissed", 20);
  TH_CHECK(j && !strcmp(th_str(j, "status"), "successful"),
           "the held job ends successful once space is back (got %s)", th_str(j, "status"));
  cJSON_Delete(j);
  TH_CHECK(th_submit(&d, th_scene_small("after", 4), late, sizeof late) == 201,
           "POST after the space came back: 201");
  j = th_wait_job(&d, late, "successful,failed", 30);
  TH_CHECK(j && !strcmp(th_str(j, "status"), "successful"), "the new job runs (got %s)",
           th_str(j, "status"));
  cJSON_Delete(j);
  hs = health(&d, storage, sizeof storage);
  TH_CHECK(hs == 200, "/health ok again (got %ld: %s)", hs, storage);
  th_get(&d, "/jobs?status=running,accepted", &r);
  j = th_json(&r);
  TH_CHECK(th_num(j, "count", -1) == 0, "no job left running or accepted (%g)",
           th_num(j, "count", -1));
  cJSON_Delete(j);
  th_resp_free(&r);
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop");
  {
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    const char *ic = NULL;
    if (sqlite3_open_v2(d.db, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK &&
        sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      ic = (const char *)sqlite3_column_text(st, 0);
    TH_CHECK(ic && !strcmp(ic, "ok"), "integrity_check: %s", ic ? ic : "(none)");
    sqlite3_finalize(st);
    sqlite3_close(db);
  }
out:
  if (th_failures) th_daemon_dump_log(&d);
  if (d.pid > 0) th_daemon_signal(&d, SIGKILL, 5);
  umount2(mnt, MNT_DETACH);
  th_daemon_cleanup(&d);
  return th_finish("integration_diskfull");
}
