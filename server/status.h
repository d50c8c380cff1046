/* The status-info representation of a job (DESIGN.md "Status info"): the
 * contract JSON with its links, built by the routes from the store's rows. */
#ifndef SRV_STATUS_H
#define SRV_STATUS_H

#include <cjson/cJSON.h>
#include <stdbool.h>
#include <stdint.h>

#include "store.h"

/* Status info from its fields; times in Unix ms, -1 for null; label/message
 * may be NULL. Links: self, results. NULL when out of memory. */
cJSON *srv_status_info(const char *id, const char *engine, const char *label,
                       const char *state, double progress, int64_t created_ms,
                       int64_t started_ms, int64_t finished_ms, int attempts,
                       const char *message);
/* Status info of a stored row, with "parent" (and "child_index"), "kind" and
 * a "children" link for a study parent; with_summary adds the row's summary
 * (list pages). NULL when out of memory. */
cJSON *srv_status_json(const srv_job_row *r, bool with_summary);
/* Reads job `id` and represents it (srv_store_job + srv_status_json); seq
 * and state (16 bytes) may be NULL. NULL if unknown or on error. */
cJSON *srv_job_status(srv_store *s, const char *id, int64_t *seq, char state[16]);

#endif
