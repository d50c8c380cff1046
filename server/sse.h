/* Server-Sent Events for job watchers (GET /jobs/{id}/events). Workers and
 * routes publish job events (status, progress, new series points) into one
 * process-wide hub; each watcher has a bounded buffer that a publish appends
 * to without ever waiting on the network. A watcher whose buffer would
 * overflow (a stalled or very slow reader) is closed, never waited for; it
 * reconnects and starts again from the job's current status. Idle streams
 * carry a comment line every few seconds so dead peers are found. Thread-safe. */
#ifndef SRV_SSE_H
#define SRV_SSE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "http.h"

/* Per-watcher buffer cap (bytes of event text not yet sent). */
#define SRV_SSE_BUFFER (64 * 1024)

/* Publishes to every watcher of job seq. The state change of a job
 * ("running", "successful", "failed", "dismissed") with its progress; a
 * terminal state ends the watchers' streams after the event. */
void srv_sse_status(int64_t seq, const char *state, double progress);
/* Progress 0..100 of a running job. */
void srv_sse_progress(int64_t seq, double percent);
/* A new point of a series (for a sweep: the metric at one parameter value). */
void srv_sse_point(int64_t seq, const char *series, double x, double y);

/* GET /jobs/{id}/events: the job's current status as the first event, then
 * its events until a terminal state (answered at once for a finished job). */
void srv_route_job_events(srv_req *rq, srv_resp *rs);

/* Watchers connected now (for tests and /metrics). */
int srv_sse_watchers(void);
/* Ends every stream and waits (at most a second) for their connections to
 * let go; called before the HTTP daemon stops. */
void srv_sse_shutdown(void);

#endif
