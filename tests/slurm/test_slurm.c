/* The daemon with `--executor slurm` against a real single-node Slurm that
 * cluster.sh started for this test (SLURM_CONF in the environment): jobs,
 * a sweep as one job array, results byte-identical (outside cost and
 * timing) to the local executor, DELETE as scancel, a job cancelled on the
 * cluster failing with Slurm's state in its message, `scontrol requeue` of
 * a running job (attempts 2), the daemon killed with -9 while jobs run and
 * restarted (every job done, none submitted twice), and a daemon that dies
 * between sbatch and recording the id (the restart finds the job by its
 * name instead of submitting it again). argv[1] = the tumbler binary. */
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "../integration/harness.h"

/* ---- Slurm from the test's side --------------------------------------------- */

/* Runs a shell command; its stdout (malloc'd). */
static char *sh(const char *cmd) {
  FILE *p = popen(cmd, "r");
  if (!p) return strdup("");
  size_t cap = 1 << 16, n = 0, k;
  char *buf = malloc(cap);
  while (buf && (k = fread(buf + n, 1, cap - n - 1, p)) > 0) {
    n += k;
    if (n + 1 >= cap) {
      char *b = realloc(buf, cap *= 2);
      if (!b) break;
      buf = b;
    }
  }
  pclose(p);
  if (buf) buf[n] = 0;
  return buf ? buf : strdup("");
}

typedef struct {
  char id[48], state[24], name[128];
  int restarts;
} sq_line;

/* Every tumbler job the cluster knows (array tasks one each), ended ones
 * included (MinJobAge keeps them for the whole test). */
static int squeue(sq_line *out, int cap) {
  char *t = sh("squeue -h -r -t all -O 'JobArrayID:|,State:|,RestartCnt:|,Name:|'");
  int n = 0;
  char *save = NULL;
  for (char *l = strtok_r(t, "\n", &save); l && n < cap; l = strtok_r(NULL, "\n", &save)) {
    char id[48] = "", st[24] = "", name[128] = "";
    int rs = 0;
    if (sscanf(l, "%47[^|]|%23[^|]|%d|%127[^|]", id, st, &rs, name) != 4) continue;
    if (strncmp(name, "tumbler-", 8) != 0) continue;
    snprintf(out[n].id, sizeof out[n].id, "%s", id);
    snprintf(out[n].state, sizeof out[n].state, "%s", st);
    snprintf(out[n].name, sizeof out[n].name, "%s", name);
    out[n].restarts = rs;
    n++;
  }
  free(t);
  return n;
}

#define MAXQ 512
static sq_line q[MAXQ];

/* The Slurm job id of a single (non-array) job of tumbler job `id`: its
 * sbatch name holds the id. How many there are goes to *count. */
static int slurm_job_of(const char *id, char *out, size_t cap, int *count) {
  int n = squeue(q, MAXQ), c = 0;
  out[0] = 0;
  for (int i = 0; i < n; i++)
    if (strstr(q[i].name, id)) {
      if (!c) snprintf(out, cap, "%s", q[i].id);
      c++;
    }
  if (count) *count = c;
  return c;
}

static const sq_line *slurm_line(const char *slurm_id) {
  int n = squeue(q, MAXQ);
  for (int i = 0; i < n; i++)
    if (strcmp(q[i].id, slurm_id) == 0) return &q[i];
  return NULL;
}

/* ---- results --------------------------------------------------------------------- */

static void strip_timing(cJSON *o) {
  for (cJSON *c = o ? o->child : NULL, *next; c; c = next) {
    next = c->next;
    if (c->string && (strstr(c->string, "wall") || strstr(c->string, "cpu_seconds") ||
                      !strcmp(c->string, "href") || !strcmp(c->string, "job") ||
                      !strcmp(c->string, "id")))
      cJSON_Delete(cJSON_DetachItemViaPointer(o, c));
    else
      strip_timing(c);
  }
}

/* GET /jobs/{id}/results as text without "job", "cost" and artifact hrefs:
 * what the store holds for it, outside cost. */
static char *result_text(th_daemon *d, const char *id, cJSON **arts) {
  char path[128];
  snprintf(path, sizeof path, "/jobs/%s/results", id);
  th_resp r;
  th_get(d, path, &r);
  cJSON *doc = r.status == 200 ? th_json(&r) : NULL;
  th_resp_free(&r);
  if (!doc) return strdup("(no result)");
  cJSON_DeleteItemFromObjectCaseSensitive(doc, "job");
  cJSON_DeleteItemFromObjectCaseSensitive(doc, "cost");
  cJSON *a;
  cJSON_ArrayForEach(a, cJSON_GetObjectItemCaseSensitive(doc, "artifacts"))
      cJSON_DeleteItemFromObjectCaseSensitive(a, "href");
  if (arts) *arts = cJSON_Duplicate(cJSON_GetObjectItemCaseSensitive(doc, "artifacts"), 1);
  char *t = cJSON_PrintUnformatted(doc);
  cJSON_Delete(doc);
  return t;
}

/* The analysis of a sweep parent: its sweep block and summary, untimed. */
static char *sweep_text(th_daemon *d, const char *id) {
  char path[128];
  snprintf(path, sizeof path, "/jobs/%s/results", id);
  th_resp r;
  th_get(d, path, &r);
  cJSON *doc = r.status == 200 ? th_json(&r) : NULL;
  th_resp_free(&r);
  if (!doc) return strdup("(no result)");
  cJSON *o = cJSON_CreateObject();
  const char *keys[] = {"sweep", "study", "summary"};
  for (int i = 0; i < 3; i++) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(doc, keys[i]);
    if (v) cJSON_AddItemToObject(o, keys[i], cJSON_Duplicate(v, 1));
  }
  strip_timing(o);
  char *t = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  cJSON_Delete(doc);
  return t;
}

static th_resp artifact(th_daemon *d, const char *id, const char *name) {
  char path[256];
  snprintf(path, sizeof path, "/jobs/%s/artifacts/%s", id, name);
  th_resp r;
  th_get(d, path, &r);
  return r;
}

/* The child ids of a parent, in index order (up to cap). */
static int children(th_daemon *d, const char *parent, char ids[][32], int cap) {
  char path[160];
  snprintf(path, sizeof path, "/jobs?parent=%s&limit=100", parent);
  th_resp r;
  th_get(d, path, &r);
  cJSON *o = th_json(&r);
  th_resp_free(&r);
  int n = 0;
  const cJSON *j;
  cJSON_ArrayForEach(j, cJSON_GetObjectItemCaseSensitive(o, "jobs")) {
    int idx = (int)th_num(j, "child_index", -1);
    if (idx >= 0 && idx < cap && th_str(j, "id")) {
      snprintf(ids[idx], 32, "%s", th_str(j, "id"));
      if (idx + 1 > n) n = idx + 1;
    }
  }
  cJSON_Delete(o);
  return n;
}

static int wait_ok(th_daemon *d, const char *id, double timeout, const char *what) {
  cJSON *j = th_wait_job(d, id, "successful,failed,dismissed", timeout);
  const char *st = th_str(j, "status");
  int ok = TH_CHECK(st && strcmp(st, "successful") == 0, "%s: successful (got %s: %s)", what,
                    st ? st : "nothing", th_str(j, "message") ? th_str(j, "message") : "");
  cJSON_Delete(j);
  return ok;
}

static int attempts_of(th_daemon *d, const char *id) {
  cJSON *j = th_job(d, id);
  int a = (int)th_num(j, "attempts", -1);
  cJSON_Delete(j);
  return a;
}

#define SWEEP                                                                               \
  "{\"engine\":\"geometric\",\"label\":\"slurm-sweep\","                                   \
  "\"container\":{\"shape\":\"circle\",\"radius\":0.1},\"fill\":{\"level\":0.3},"           \
  "\"material\":{\"dynamic_angle\":60,\"static_angle\":52},"                                \
  "\"rotation\":{\"direction\":\"cw\",\"revolutions\":4},\"resolution\":{\"cells\":48},"    \
  "\"initial\":{\"layout\":\"side_by_side\"},\"outputs\":[\"efficiency\"],\"seed\":5,"       \
  "\"sweep\":{\"parameter\":\"fill.level\",\"from\":0.1,\"to\":0.5,\"step\":0.1}}"
#define SWEEP_N 5
/* A study whose later children depend on earlier results (grid, then
 * golden section): its batches go to Slurm as they come. */
#define OPTIMUM                                                                             \
  "{\"study\":\"optimum\",\"label\":\"slurm-optimum\",\"scene\":{\"engine\":\"geometric\","   \
  "\"container\":{\"shape\":\"regular_polygon\",\"sides\":3,\"radius\":0.1},"              \
  "\"material\":{\"dynamic_angle\":60,\"static_angle\":52},\"rotation\":{\"revolutions\":10}," \
  "\"resolution\":{\"cells\":48},\"outputs\":[\"efficiency\"]},"                            \
  "\"grid\":4,\"replicates\":1,\"tolerance\":0.05}"

static char scene_a[2048];

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: test_slurm TUMBLER\n");
    return 2;
  }
  if (!getenv("SLURM_CONF")) {
    fprintf(stderr, "test_slurm: no SLURM_CONF: run it through tests/slurm/cluster.sh\n");
    return 2;
  }
  snprintf(scene_a, sizeof scene_a, "%s", th_scene_small("slurm-a", 11));
  int expected_slurm = 0; /* Slurm jobs (array tasks) the daemon should have made */

  /* ---- the local executor's answers, for comparison ---- */
  th_daemon loc;
  if (th_daemon_init(&loc, argv[1]) != 0 || th_daemon_start(&loc) != 0) return 1;
  char la[32], ls[32];
  TH_CHECK(th_submit(&loc, scene_a, la, sizeof la) == 201, "local: job accepted");
  TH_CHECK(th_submit(&loc, SWEEP, ls, sizeof ls) == 201, "local: sweep accepted");
  char lo[32];
  TH_CHECK(th_submit(&loc, OPTIMUM, lo, sizeof lo) == 201, "local: optimum study accepted");
  wait_ok(&loc, la, 60, "local job");
  wait_ok(&loc, ls, 60, "local sweep");
  cJSON *local_arts = NULL;
  char *local_a = result_text(&loc, la, &local_arts);
  char *local_sweep = sweep_text(&loc, ls);
  wait_ok(&loc, lo, 60, "local optimum");
  char *local_opt = sweep_text(&loc, lo);
  char lo_ch[16][32];
  int n_lo = children(&loc, lo, lo_ch, 16);
  char lch[SWEEP_N][32];
  int nlch = children(&loc, ls, lch, SWEEP_N);
  char *local_child[SWEEP_N] = {0};
  for (int i = 0; i < nlch; i++) local_child[i] = result_text(&loc, lch[i], NULL);
  /* loc stays up (idle) until its artifacts are compared. */

  /* ---- the same through Slurm ---- */
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  /* The executor's keys from a config file, as a site would set them. */
  static char conf[400];
  {
    char text[1200];
    snprintf(text, sizeof text,
             "executor = slurm\nslurm-partition = debug\nslurm-account = plant42\n"
             "slurm-shared-dir = %s/shared\n"
             "slurm-sbatch-args = --nice=0 --kill-on-invalid-dep=yes\n"
             "slurm-poll-interval = 0.2\nslurm-tumbler = %s\nslurm-pack = 2\n",
             d.dir, argv[1]);
    th_write_file(&d, "slurm.conf", text, conf, sizeof conf);
  }
  th_daemon_arg(&d, "--config");
  th_daemon_arg(&d, conf);
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon with --executor slurm starts")) goto out;
  th_note("slurm daemon up");

  char a[32], s[32];
  TH_CHECK(th_submit(&d, scene_a, a, sizeof a) == 201, "slurm: job accepted");
  TH_CHECK(th_submit(&d, SWEEP, s, sizeof s) == 201, "slurm: sweep accepted");
  expected_slurm += 1 + (SWEEP_N + 1) / 2;
  if (wait_ok(&d, a, 60, "slurm job")) {
    cJSON *arts = NULL;
    char *got = result_text(&d, a, &arts);
    TH_CHECK(strcmp(got, local_a) == 0,
             "slurm result == local result outside cost (%zu vs %zu bytes)\n  slurm %.300s\n  local %.300s",
             strlen(got), strlen(local_a), got, local_a);
    int na = cJSON_GetArraySize(arts);
    TH_CHECK(na > 0 && na == cJSON_GetArraySize(local_arts), "slurm: %d artifacts as local", na);
    for (int i = 0; i < na; i++) {
      const char *name = th_str(cJSON_GetArrayItem(arts, i), "name");
      th_resp r1 = artifact(&d, a, name), r2 = artifact(&loc, la, name);
      TH_CHECK(r1.status == 200 && r2.status == 200 && r1.len > 0 && r1.len == r2.len &&
                   memcmp(r1.body, r2.body, r1.len) == 0,
               "artifact %s: slurm bytes == local bytes (%zu, %zu)", name, r1.len, r2.len);
      th_resp_free(&r1);
      th_resp_free(&r2);
    }
    cJSON_Delete(arts);
    free(got);
    TH_CHECK(attempts_of(&d, a) == 1, "slurm job: attempts 1");
    th_daemon_stop(&loc);
    char sid[48];
    int c = 0;
    slurm_job_of(a, sid, sizeof sid, &c);
    TH_CHECK(c == 1 && strchr(sid, '_') == NULL, "the job is one Slurm job (%d, %s)", c, sid);
    /* The config file's keys reached sbatch. */
    char cmd[128];
    snprintf(cmd, sizeof cmd, "scontrol -o show job %s", sid);
    char *info = sh(cmd);
    TH_CHECK(strstr(info, "Partition=debug") && strstr(info, "Account=plant42") &&
                 strstr(info, "Nice=0") && strstr(info, "Requeue=1"),
             "sbatch got partition, account, the extra args and --requeue (%.300s)", info);
    /* --time and --mem from the estimate: a 0.05 s scene gets the floor
     * (1 min + the estimate x 3, rounded up) and 128 MiB + 1.5 x its bytes. */
    const char *ml = strstr(info, "MinMemoryNode=");
    long mem = ml ? atol(ml + 14) : 0;
    TH_CHECK(strstr(info, "TimeLimit=00:02:00") && mem >= 128 && mem < 1024,
             "sbatch --time 2 min and --mem %ld MiB from the estimate", mem);
    free(info);
  }
  if (wait_ok(&d, s, 90, "slurm sweep")) {
    char *got = sweep_text(&d, s);
    TH_CHECK(strcmp(got, local_sweep) == 0, "slurm sweep == local sweep\n  slurm %.300s\n  local %.300s",
             got, local_sweep);
    free(got);
    char ch[SWEEP_N][32];
    int n = children(&d, s, ch, SWEEP_N);
    TH_CHECK(n == SWEEP_N && nlch == SWEEP_N, "sweep: %d children (local %d)", n, nlch);
    for (int i = 0; i < n && i < nlch; i++) {
      char *g = result_text(&d, ch[i], NULL);
      TH_CHECK(strcmp(g, local_child[i]) == 0, "sweep point %d: slurm == local outside cost", i);
      free(g);
    }
    /* One array: the tasks ARRAY_0..ARRAY_4 under one name. */
    int nq = squeue(q, MAXQ), tasks = 0;
    char array_id[48] = "";
    for (int i = 0; i < nq; i++)
      if (n > 0 && strstr(q[i].name, ch[0])) {
        char *u = strchr(q[i].id, '_');
        if (u && !array_id[0]) snprintf(array_id, sizeof array_id, "%.*s", (int)(u - q[i].id), q[i].id);
        if (u && strncmp(q[i].id, array_id, strlen(array_id)) == 0) tasks++;
      }
    /* slurm-pack = 2: two points a task. */
    TH_CHECK(array_id[0] && tasks == (SWEEP_N + 1) / 2,
             "the sweep's points ran as one job array, 2 a task (%s, %d tasks)", array_id, tasks);
  }

  /* A study's children, batch after batch, through Slurm. */
  {
    char o[32];
    int before = squeue(q, MAXQ);
    TH_CHECK(th_submit(&d, OPTIMUM, o, sizeof o) == 201, "slurm: optimum study accepted");
    if (wait_ok(&d, o, 90, "slurm optimum")) {
      char *got = sweep_text(&d, o);
      TH_CHECK(strcmp(got, local_opt) == 0, "slurm optimum == local optimum\n  slurm %.300s\n  local %.300s",
               got, local_opt);
      free(got);
      char ch[16][32];
      int n = children(&d, o, ch, 16);
      TH_CHECK(n == n_lo && n > 4, "optimum: %d children (local %d)", n, n_lo);
      /* The first batch (the grid of 4) is one array of 2 tasks (pack 2),
       * each later point a job of its own. */
      int nq = squeue(q, MAXQ), first_batch = 0;
      for (int i = 0; i < nq; i++)
        if (n > 0 && strstr(q[i].name, ch[0]) && strchr(q[i].id, '_')) first_batch++;
      TH_CHECK(first_batch == 2, "optimum: its grid went as one array of 2 tasks (%d)", first_batch);
      /* Later batches are one or two points: a single job or one task. */
      int made = nq - before;
      TH_CHECK(made >= (n + 1) / 2 && made <= n - 2, "optimum: %d Slurm jobs for %d children", made, n);
      expected_slurm += made;
    }
  }

  /* /health and /metrics: executor, jobs in Slurm by state, import lag. */
  {
    th_resp r;
    th_get(&d, "/health", &r);
    cJSON *h = th_json(&r);
    th_resp_free(&r);
    const cJSON *sl = cJSON_GetObjectItemCaseSensitive(h, "slurm");
    TH_CHECK(th_str(h, "executor") && !strcmp(th_str(h, "executor"), "slurm"), "/health: executor slurm");
    TH_CHECK(cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(sl, "jobs")), "/health: slurm.jobs by state");
    TH_CHECK(th_num(sl, "imported", 0) >= 1 + SWEEP_N, "/health: %g imported", th_num(sl, "imported", 0));
    double lag = th_num(sl, "import_lag_mean_s", -1);
    TH_CHECK(lag >= 0 && lag < 10, "/health: import lag %g s", lag);
    TH_CHECK(th_str(sl, "controller") && !strcmp(th_str(sl, "controller"), "ok"), "/health: controller ok");
    TH_CHECK(th_str(sl, "partition") && !strcmp(th_str(sl, "partition"), "debug"),
             "/health: partition from the config file");
    cJSON_Delete(h);
    th_get(&d, "/metrics", &r);
    TH_CHECK(r.body && strstr(r.body, "tumbler_executor{executor=\"slurm\"} 1") &&
                 strstr(r.body, "tumbler_slurm_jobs{state=\"running\"}") &&
                 strstr(r.body, "tumbler_slurm_import_lag_seconds_count"),
             "/metrics: executor, Slurm jobs by state, import lag");
    th_resp_free(&r);
  }
  th_note("jobs, sweep, health done");

  /* DELETE -> scancel. */
  {
    char id[32], sid[48];
    TH_CHECK(th_submit(&d, th_scene_long("slurm-cancel", 1), id, sizeof id) == 201, "long job accepted");
    expected_slurm++;
    cJSON *j = th_wait_job(&d, id, "running,successful,failed", 30);
    TH_CHECK(th_str(j, "status") && !strcmp(th_str(j, "status"), "running"), "long job runs on Slurm");
    cJSON_Delete(j);
    slurm_job_of(id, sid, sizeof sid, NULL);
    /* Progress comes from the node (tumbler run --progress). */
    double p = 0, t1 = th_now();
    while (p <= 0 && th_now() - t1 < 10) {
      j = th_job(&d, id);
      p = th_num(j, "progress", 0);
      cJSON_Delete(j);
      th_sleep_ms(100);
    }
    TH_CHECK(p > 0 && p < 100, "a running Slurm job reports progress (%g %%)", p);
    char path[96];
    snprintf(path, sizeof path, "/jobs/%s", id);
    th_resp r;
    th_delete(&d, path, &r);
    TH_CHECK(r.status == 200 || r.status == 204 || r.status == 202, "DELETE answered %ld", r.status);
    th_resp_free(&r);
    const sq_line *l = NULL;
    double t0 = th_now();
    while (th_now() - t0 < 10) {
      l = slurm_line(sid);
      if (l && strcmp(l->state, "CANCELLED") == 0) break;
      th_sleep_ms(100);
    }
    TH_CHECK(l && !strcmp(l->state, "CANCELLED"), "DELETE cancelled Slurm job %s (%s) in %.1f s", sid,
             l ? l->state : "gone", th_now() - t0);
    j = th_job(&d, id);
    TH_CHECK(th_str(j, "status") && !strcmp(th_str(j, "status"), "dismissed"), "cancelled job dismissed");
    cJSON_Delete(j);
  }

  /* Cancelled on the cluster, not by us: failed, with Slurm's state. */
  {
    char id[32], sid[48], cmd[128];
    TH_CHECK(th_submit(&d, th_scene_long("slurm-scancel", 2), id, sizeof id) == 201, "long job 2 accepted");
    expected_slurm++;
    cJSON_Delete(th_wait_job(&d, id, "running,successful,failed", 30));
    slurm_job_of(id, sid, sizeof sid, NULL);
    snprintf(cmd, sizeof cmd, "scancel %s", sid);
    free(sh(cmd));
    cJSON *j = th_wait_job(&d, id, "successful,failed,dismissed", 20);
    const char *m = th_str(j, "message");
    TH_CHECK(th_str(j, "status") && !strcmp(th_str(j, "status"), "failed") && m &&
                 strstr(m, "CANCELLED") && strstr(m, sid),
             "a job scancel'ed on the cluster fails with Slurm's state (%s: %s)",
             th_str(j, "status"), m ? m : "no message");
    cJSON_Delete(j);
  }
  th_note("cancel done");

  /* scontrol requeue of a running job: it runs again, attempts 2. */
  {
    char id[32], sid[48], cmd[256];
    TH_CHECK(th_submit(&d, th_scene_long("slurm-requeue", 3), id, sizeof id) == 201, "long job 3 accepted");
    expected_slurm++;
    cJSON_Delete(th_wait_job(&d, id, "running,successful,failed", 30));
    slurm_job_of(id, sid, sizeof sid, NULL);
    /* Requeue once Slurm has it RUNNING and tumbler run has begun (not
     * while the step is still being set up). */
    double tr = th_now();
    while (th_now() - tr < 20) {
      const sq_line *l = slurm_line(sid);
      cJSON *jj = th_job(&d, id);
      double p = th_num(jj, "progress", 0);
      cJSON_Delete(jj);
      if (l && !strcmp(l->state, "RUNNING") && p > 0) break;
      th_sleep_ms(50);
    }
    /* Slurm holds a requeued job back (BeginTime, ~2 min): the operator's
     * StartTime=now lets it run again at once. */
    snprintf(cmd, sizeof cmd, "scontrol requeue %s 2>&1 && echo requeue-ok", sid);
    char *said = sh(cmd);
    TH_CHECK(strstr(said, "requeue-ok") != NULL, "scontrol requeue %s: %s", sid, said);
    free(said);
    bool saw_accepted = false, released = false;
    double t0 = th_now();
    cJSON *j = NULL;
    while (th_now() - t0 < 60) {
      cJSON_Delete(j);
      j = th_job(&d, id);
      const char *st = th_str(j, "status");
      if (st && !strcmp(st, "accepted")) saw_accepted = true;
      if (st && (!strcmp(st, "successful") || !strcmp(st, "failed"))) break;
      const sq_line *l = released ? NULL : slurm_line(sid);
      bool old_gone = false;
      if (l && !strcmp(l->state, "PENDING") && th_now() - t0 > 3) {
        /* Only once the old run is over (KillWait = 2 s, no COMPLETING
         * flag left) does the update hold without undoing the requeue. */
        snprintf(cmd, sizeof cmd, "scontrol -o show job %s", sid);
        char *info = sh(cmd);
        old_gone = strstr(info, "JobState=PENDING") && !strstr(info, "COMPLETING");
        free(info);
      }
      if (old_gone) {
        snprintf(cmd, sizeof cmd, "scontrol update JobId=%s StartTime=now", sid);
        free(sh(cmd));
        released = true;
      }
      th_sleep_ms(50);
    }
    TH_CHECK(th_str(j, "status") && !strcmp(th_str(j, "status"), "successful"),
             "requeued job successful (%s %s)", th_str(j, "status"),
             th_str(j, "message") ? th_str(j, "message") : "");
    TH_CHECK(th_num(j, "attempts", 0) == 2, "requeued job: attempts 2 (got %g)", th_num(j, "attempts", 0));
    TH_CHECK(saw_accepted, "requeued job went back to accepted while Slurm held it");
    cJSON_Delete(j);
    const sq_line *l = slurm_line(sid);
    TH_CHECK(l && l->restarts == 1, "Slurm says restarts 1 (%d)", l ? l->restarts : -1);
  }
  th_note("requeue done");

  /* kill -9 while jobs run, restart: every job done once. */
  {
    char l1[32], l2[32], b[32];
    TH_CHECK(th_submit(&d, th_scene_long("slurm-kill-1", 4), l1, sizeof l1) == 201, "kill: job 1");
    TH_CHECK(th_submit(&d, th_scene_long("slurm-kill-2", 5), l2, sizeof l2) == 201, "kill: job 2");
    TH_CHECK(th_submit(&d, th_scene_small("slurm-kill-3", 6), b, sizeof b) == 201, "kill: job 3");
    expected_slurm += 3;
    cJSON_Delete(th_wait_job(&d, l1, "running,successful,failed", 30));
    th_daemon_signal(&d, SIGKILL, 10);
    th_note("daemon killed with -9");
    th_sleep_ms(300);
    if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon restarts")) goto out;
    wait_ok(&d, l1, 60, "kill: job 1 after the restart");
    wait_ok(&d, l2, 60, "kill: job 2 after the restart");
    wait_ok(&d, b, 60, "kill: job 3 after the restart");
    th_resp r;
    th_get(&d, "/health", &r);
    cJSON *h = th_json(&r);
    th_resp_free(&r);
    TH_CHECK(th_num(cJSON_GetObjectItemCaseSensitive(h, "slurm"), "reattached", 0) >= 1,
             "kill: the restart re-attached to the jobs on the cluster (%g)",
             th_num(cJSON_GetObjectItemCaseSensitive(h, "slurm"), "reattached", 0));
    cJSON_Delete(h);
    const char *ids[3] = {l1, l2, b};
    for (int i = 0; i < 3; i++) {
      char sid[48];
      int c = 0;
      slurm_job_of(ids[i], sid, sizeof sid, &c);
      TH_CHECK(c == 1, "kill: job %d is one Slurm job (%d)", i + 1, c);
      TH_CHECK(attempts_of(&d, ids[i]) == 1, "kill: job %d attempts 1", i + 1);
    }
  }
  th_note("kill -9 done");

  /* Death between sbatch and the record of its id. */
  {
    th_daemon_stop(&d);
    setenv("TUMBLER_TEST_SLURM_DIE_AFTER_SBATCH", "1", 1);
    if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon (dies after sbatch) starts")) goto out;
    char c[32];
    TH_CHECK(th_submit(&d, th_scene_small("slurm-die", 8), c, sizeof c) == 201, "die: accepted");
    expected_slurm++;
    int st = th_daemon_signal(&d, 0, 20);
    TH_CHECK(st == 137, "the daemon died after sbatch (status %d)", st);
    unsetenv("TUMBLER_TEST_SLURM_DIE_AFTER_SBATCH");
    if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon restarts after the death")) goto out;
    wait_ok(&d, c, 60, "die: job after the restart");
    char sid[48];
    int n = 0;
    slurm_job_of(c, sid, sizeof sid, &n);
    TH_CHECK(n == 1, "die: submitted once (%d Slurm jobs)", n);
    th_resp r;
    th_get(&d, "/health", &r);
    cJSON *h = th_json(&r);
    th_resp_free(&r);
    TH_CHECK(th_num(cJSON_GetObjectItemCaseSensitive(h, "slurm"), "found_after_restart", 0) == 1,
             "die: the restart found the job on the cluster by its name");
    cJSON_Delete(h);
  }

  /* Nothing submitted twice, over everything. */
  {
    int n = squeue(q, MAXQ);
    TH_CHECK(n == expected_slurm, "%d Slurm jobs for %d submissions", n, expected_slurm);
  }
  th_daemon_stop(&d);

  /* A submission Slurm refuses (no such partition): the job fails with
   * sbatch's reason, nothing is left on the cluster. */
  {
    th_daemon_arg(&d, "--slurm-partition=nosuchpartition");
    if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon with a bad partition starts")) goto out;
    char id[32];
    TH_CHECK(th_submit(&d, th_scene_small("slurm-refused", 9), id, sizeof id) == 201, "refused: accepted");
    cJSON *j = th_wait_job(&d, id, "successful,failed,dismissed", 30);
    const char *m = th_str(j, "message");
    TH_CHECK(th_str(j, "status") && !strcmp(th_str(j, "status"), "failed") && m &&
                 strstr(m, "sbatch") && strstr(m, "partition"),
             "refused: failed with sbatch's reason (%s: %s)", th_str(j, "status"), m ? m : "");
    cJSON_Delete(j);
    int n = squeue(q, MAXQ);
    TH_CHECK(n == expected_slurm, "refused: no Slurm job for it (%d)", n);
    th_daemon_stop(&d);
  }
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  th_daemon_cleanup(&loc);
  free(local_a);
  free(local_sweep);
  free(local_opt);
  cJSON_Delete(local_arts);
  for (int i = 0; i < SWEEP_N; i++) free(local_child[i]);
  return th_finish("slurm");
}
