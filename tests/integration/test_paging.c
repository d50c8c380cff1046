/* Paging of GET /jobs: 60 jobs (submitted in one burst, so many share a
 * creation second) walked with small pages in every sort order; no gaps and no
 * repeats, also while new jobs arrive during the walk; the default page is 50;
 * sort by a metric is ordered across pages; a metric filter matches the
 * results documents. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

enum { N = 60 };

static char ids[N][128];
static double effs[N], rates[N];

static int index_of(const char *id) {
  for (int i = 0; id && i < N; i++)
    if (!strcmp(ids[i], id)) return i;
  return -1;
}

/* Walks a listing from `first` following next links. Fills order[] with
 * indices of our jobs in listing order (-1 for others); returns the number of
 * items, or -1 on an HTTP failure. `between` runs after the first page. */
static int walk(th_daemon *d, const char *first, int *order, int cap, int *pages,
                void (*between)(th_daemon *)) {
  char path[2048];
  snprintf(path, sizeof path, "%s", first);
  int n = 0;
  *pages = 0;
  for (;;) {
    th_resp r;
    th_get(d, path, &r);
    if (!TH_CHECK(r.status == 200, "GET %s -> %ld %.200s", path, r.status, r.body)) {
      th_resp_free(&r);
      return -1;
    }
    cJSON *l = th_json(&r);
    th_resp_free(&r);
    const cJSON *j;
    int on_page = 0;
    cJSON_ArrayForEach(j, cJSON_GetObjectItem(l, "jobs")) {
      if (n < cap) order[n++] = index_of(th_str(j, "jobID"));
      on_page++;
    }
    const cJSON *cnt = cJSON_GetObjectItem(l, "count");
    TH_CHECK(cJSON_IsNumber(cnt) && cnt->valuedouble >= on_page, "GET %s: count %g < %d items",
             path, cJSON_IsNumber(cnt) ? cnt->valuedouble : -1, on_page);
    (*pages)++;
    if (*pages == 1 && between) between(d);
    const char *next = th_str(l, "next");
    if (!next || *pages > 100) {
      TH_CHECK(cJSON_IsNull(cJSON_GetObjectItem(l, "next")), "last page: next is null");
      cJSON_Delete(l);
      break;
    }
    TH_CHECK(on_page > 0, "GET %s: empty page with a next link", path);
    const char *rel = strstr(next, "/jobs");
    snprintf(path, sizeof path, "%s", rel ? rel : next);
    cJSON_Delete(l);
  }
  return n;
}

static void check_complete(const int *order, int n, const char *what) {
  int seen[N] = {0}, foreign = 0;
  for (int i = 0; i < n; i++) {
    if (order[i] < 0)
      foreign++;
    else
      seen[order[i]]++;
  }
  int gaps = 0, reps = 0;
  for (int i = 0; i < N; i++) {
    if (!seen[i]) gaps++;
    if (seen[i] > 1) reps++;
  }
  TH_CHECK(gaps == 0 && reps == 0, "%s: %d jobs missing, %d repeated", what, gaps, reps);
  (void)foreign;
}

static void submit_more(th_daemon *d) {
  for (int i = 0; i < 5; i++) {
    char id[128];
    char label[32];
    snprintf(label, sizeof label, "page-late-%d", i);
    th_submit(d, th_scene_small(label, 500 + i), id, sizeof id);
  }
}

static char *created_of(th_daemon *d, int k, char *out, size_t cap) {
  cJSON *j = th_job(d, ids[k]);
  snprintf(out, cap, "%s", th_str(j, "created") ? th_str(j, "created") : "");
  cJSON_Delete(j);
  return out;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--max-queue");
  th_daemon_arg(&d, "1000");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;

  /* 60 jobs with fill levels 0.10 .. 0.69 in one burst. */
  static char bodies[N][2048];
  const char *bp[N];
  for (int i = 0; i < N; i++) {
    snprintf(bodies[i], sizeof bodies[i],
             "{\"engine\":\"geometric\",\"label\":\"page-%02d\","
             "\"container\":{\"shape\":\"circle\",\"radius\":0.1},\"fill\":{\"level\":%.2f},"
             "\"material\":{\"dynamic_angle\":60,\"static_angle\":52},"
             "\"rotation\":{\"direction\":\"cw\",\"revolutions\":3},\"resolution\":{\"cells\":48},"
             "\"initial\":{\"layout\":\"side_by_side\"},\"outputs\":[\"efficiency\"],\"seed\":%d}",
             i, 0.10 + 0.01 * i, i + 1);
    bp[i] = bodies[i];
  }
  static th_resp rs[N];
  th_post_parallel(&d, "/jobs", N, bp, NULL, rs);
  int created = 0;
  for (int i = 0; i < N; i++) {
    if (rs[i].status == 201) {
      cJSON *j = th_json(&rs[i]);
      snprintf(ids[i], sizeof ids[i], "%s", th_str(j, "jobID") ? th_str(j, "jobID") : "");
      cJSON_Delete(j);
      created++;
    }
    th_resp_free(&rs[i]);
  }
  if (!TH_CHECK(created == N, "%d of %d submissions got 201", created, N)) goto stop;

  int order[N + 40], pages = 0, n;
  /* Default page size 50. */
  {
    th_resp r;
    th_get(&d, "/jobs", &r);
    cJSON *l = th_json(&r);
    TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")) == 50,
             "GET /jobs: default page has %d jobs, want 50",
             cJSON_GetArraySize(cJSON_GetObjectItem(l, "jobs")));
    TH_CHECK(th_str(l, "next") != NULL, "GET /jobs with 60 jobs has a next link");
    cJSON_Delete(l);
    th_resp_free(&r);
  }

  /* Ascending and descending creation order, pages of 7. */
  n = walk(&d, "/jobs?sort=created&limit=7", order, N + 40, &pages, NULL);
  TH_CHECK(n == N && pages == 9, "sort=created&limit=7: %d items in %d pages, want 60 in 9", n,
           pages);
  check_complete(order, n, "sort=created&limit=7");
  {
    char prev[64] = "", cur[64];
    int bad = 0;
    for (int i = 0; i < n; i++) {
      if (order[i] < 0) continue;
      created_of(&d, order[i], cur, sizeof cur);
      if (strcmp(cur, prev) < 0) bad++;
      snprintf(prev, sizeof prev, "%s", cur);
    }
    TH_CHECK(bad == 0, "sort=created: %d items out of order", bad);
  }
  n = walk(&d, "/jobs?sort=-created&limit=7", order, N + 40, &pages, NULL);
  check_complete(order, n, "sort=-created&limit=7");
  {
    char prev[64] = "~", cur[64];
    int bad = 0;
    for (int i = 0; i < n; i++) {
      if (order[i] < 0) continue;
      created_of(&d, order[i], cur, sizeof cur);
      if (strcmp(cur, prev) > 0) bad++;
      snprintf(prev, sizeof prev, "%s", cur);
    }
    TH_CHECK(bad == 0, "sort=-created: %d items out of order", bad);
  }

  /* New jobs arrive after the first page: the original 60 still come exactly
   * once in both directions. */
  n = walk(&d, "/jobs?sort=-created&limit=5", order, N + 40, &pages, submit_more);
  check_complete(order, n, "sort=-created&limit=5 with 5 inserts during the walk");
  n = walk(&d, "/jobs?sort=created&limit=5", order, N + 40, &pages, submit_more);
  check_complete(order, n, "sort=created&limit=5 with 5 inserts during the walk");
  TH_CHECK(n == N + 10, "sort=created: the walk ends with the 10 late jobs (%d items)", n);

  /* Filter + paging: label of one job; fill range. */
  n = walk(&d, "/jobs?fill_min=0.2&fill_max=0.29&limit=3", order, N + 40, &pages, NULL);
  {
    int ok = n == 10;
    for (int i = 0; i < n; i++) ok = ok && order[i] >= 10 && order[i] <= 19;
    TH_CHECK(ok, "fill_min=0.2&fill_max=0.29: %d items (want the 10 jobs 0.20..0.29)", n);
  }

  /* Wait for all 60 to finish, then sort by a metric across pages. */
  int done = 0;
  double t0 = th_now();
  while (th_now() - t0 < 90) {
    done = 0;
    for (int i = 0; i < N; i++) {
      cJSON *j = th_job(&d, ids[i]);
      const char *s = th_str(j, "status");
      if (s && (!strcmp(s, "successful") || !strcmp(s, "failed"))) done++;
      cJSON_Delete(j);
    }
    if (done == N) break;
    th_sleep_ms(250);
  }
  if (!TH_CHECK(done == N, "%d of %d jobs finished within 90 s", done, N)) goto stop;
  for (int i = 0; i < N; i++) {
    char path[256];
    th_resp r;
    snprintf(path, sizeof path, "/jobs/%.127s/results", ids[i]);
    th_get(&d, path, &r);
    cJSON *res = th_json(&r);
    effs[i] = th_num(cJSON_GetObjectItem(res, "summary"), "efficiency", -1);
    rates[i] = th_num(cJSON_GetObjectItem(res, "summary"), "rate_per_rev", -1);
    cJSON_Delete(res);
    th_resp_free(&r);
  }
  n = walk(&d, "/jobs?sort=-efficiency&limit=8", order, N + 40, &pages, NULL);
  check_complete(order, n, "sort=-efficiency&limit=8");
  {
    double prev = 2;
    int bad = 0;
    for (int i = 0; i < n; i++) {
      if (order[i] < 0) continue;
      if (effs[order[i]] > prev) bad++;
      prev = effs[order[i]];
    }
    TH_CHECK(bad == 0, "sort=-efficiency: %d of our jobs out of order across pages", bad);
  }
  /* Any metric sorts: rate_per_rev ascending, pages of 11. */
  n = walk(&d, "/jobs?sort=rate_per_rev&limit=11", order, N + 40, &pages, NULL);
  check_complete(order, n, "sort=rate_per_rev&limit=11");
  {
    double prev = -1e300;
    int bad = 0;
    for (int i = 0; i < n; i++) {
      if (order[i] < 0) continue;
      if (rates[order[i]] < prev) bad++;
      prev = rates[order[i]];
    }
    TH_CHECK(bad == 0, "sort=rate_per_rev: %d of our jobs out of order across pages", bad);
  }
  /* efficiency_min = the median: exactly the jobs at or above it. */
  {
    double sorted[N];
    memcpy(sorted, effs, sizeof sorted);
    for (int i = 1; i < N; i++)
      for (int k = i; k > 0 && sorted[k - 1] > sorted[k]; k--) {
        double t = sorted[k];
        sorted[k] = sorted[k - 1];
        sorted[k - 1] = t;
      }
    double thr = sorted[N / 2];
    int want = 0;
    for (int i = 0; i < N; i++) want += effs[i] >= thr;
    char q[200];
    snprintf(q, sizeof q, "/jobs?efficiency_min=%.17g&limit=9", thr);
    n = walk(&d, q, order, N + 40, &pages, NULL);
    int ours = 0, wrong = 0;
    for (int i = 0; i < n; i++) {
      if (order[i] < 0) continue;
      ours++;
      if (effs[order[i]] < thr) wrong++;
    }
    TH_CHECK(ours == want && wrong == 0, "efficiency_min=%g: %d of our jobs (want %d), %d below",
             thr, ours, want, wrong);
    th_note("efficiency range %.4f .. %.4f; median %.4f", sorted[0], sorted[N - 1], thr);
  }

stop:;
  int code = th_daemon_stop(&d);
  TH_CHECK(code == 0, "SIGTERM: exit 0 (got %d)", code);
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_paging");
}
