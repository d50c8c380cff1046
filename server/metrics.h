/* Process-wide counters for GET /metrics: HTTP requests by status code and a
 * histogram of job run times, group commits of the store. Lock-free counters; thread-safe. */
#ifndef SRV_METRICS_H
#define SRV_METRICS_H

#include "util.h"

void srv_metrics_request(int status);
void srv_metrics_job_duration(double seconds);
/* One group commit of the store's writer: ops writes in seconds. */
void srv_metrics_commit(unsigned long ops, double seconds);
/* Appends the counters in Prometheus text format (version 0.0.4). */
void srv_metrics_render(srv_buf *b);

#endif
