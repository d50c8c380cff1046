/* Prometheus counters. The job histogram's buckets span a quick geometric run
 * (0.1 s) to the default cost limit (one hour). */
#include "metrics.h"

#include <stdatomic.h>

static atomic_ulong requests[600];
static const double buckets[] = {0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300, 900, 3600};
#define N_BUCKETS (sizeof buckets / sizeof buckets[0])
static atomic_ulong bucket_counts[N_BUCKETS];
static atomic_ulong job_count;
static _Atomic double job_sum;

void srv_metrics_request(int status) {
  if (status >= 100 && status < 600) atomic_fetch_add(&requests[status], 1);
}

void srv_metrics_job_duration(double seconds) {
  for (size_t i = 0; i < N_BUCKETS; i++)
    if (seconds <= buckets[i]) atomic_fetch_add(&bucket_counts[i], 1);
  atomic_fetch_add(&job_count, 1);
  double old = atomic_load(&job_sum);
  while (!atomic_compare_exchange_weak(&job_sum, &old, old + seconds)) {
  }
}

/* Group commits of the store's writer: how many, how many operations they
 * carried, and how long each took (BEGIN to COMMIT, fsync included). */
static const double commit_buckets[] = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1};
#define N_COMMIT_BUCKETS (sizeof commit_buckets / sizeof commit_buckets[0])
static atomic_ulong commit_bucket_counts[N_COMMIT_BUCKETS];
static atomic_ulong commit_count, commit_ops;
static _Atomic double commit_sum;

void srv_metrics_commit(unsigned long ops, double seconds) {
  for (size_t i = 0; i < N_COMMIT_BUCKETS; i++)
    if (seconds <= commit_buckets[i]) atomic_fetch_add(&commit_bucket_counts[i], 1);
  atomic_fetch_add(&commit_count, 1);
  atomic_fetch_add(&commit_ops, ops);
  double old = atomic_load(&commit_sum);
  while (!atomic_compare_exchange_weak(&commit_sum, &old, old + seconds)) {
  }
}

void srv_metrics_render(srv_buf *b) {
  srv_buf_printf(b, "# HELP tumbler_store_commit_seconds Wall time of the writer's group commits.\n"
                    "# TYPE tumbler_store_commit_seconds histogram\n");
  for (size_t i = 0; i < N_COMMIT_BUCKETS; i++)
    srv_buf_printf(b, "tumbler_store_commit_seconds_bucket{le=\"%g\"} %lu\n",
                   commit_buckets[i], atomic_load(&commit_bucket_counts[i]));
  unsigned long nc = atomic_load(&commit_count);
  srv_buf_printf(b, "tumbler_store_commit_seconds_bucket{le=\"+Inf\"} %lu\n", nc);
  srv_buf_printf(b, "tumbler_store_commit_seconds_sum %.6f\n", atomic_load(&commit_sum));
  srv_buf_printf(b, "tumbler_store_commit_seconds_count %lu\n", nc);
  srv_buf_printf(b, "# HELP tumbler_store_commit_ops_total Writes carried by the group commits.\n"
                    "# TYPE tumbler_store_commit_ops_total counter\n"
                    "tumbler_store_commit_ops_total %lu\n",
                 atomic_load(&commit_ops));
  srv_buf_printf(b, "# HELP tumbler_job_duration_seconds Wall time of finished job runs.\n"
                    "# TYPE tumbler_job_duration_seconds histogram\n");
  for (size_t i = 0; i < N_BUCKETS; i++)
    srv_buf_printf(b, "tumbler_job_duration_seconds_bucket{le=\"%g\"} %lu\n", buckets[i],
                   atomic_load(&bucket_counts[i]));
  unsigned long n = atomic_load(&job_count);
  srv_buf_printf(b, "tumbler_job_duration_seconds_bucket{le=\"+Inf\"} %lu\n", n);
  srv_buf_printf(b, "tumbler_job_duration_seconds_sum %.6f\n", atomic_load(&job_sum));
  srv_buf_printf(b, "tumbler_job_duration_seconds_count %lu\n", n);
  srv_buf_printf(b, "# HELP tumbler_http_requests_total HTTP requests answered, by status code.\n"
                    "# TYPE tumbler_http_requests_total counter\n");
  for (int c = 100; c < 600; c++) {
    unsigned long v = atomic_load(&requests[c]);
    if (v) srv_buf_printf(b, "tumbler_http_requests_total{code=\"%d\"} %lu\n", c, v);
  }
}
