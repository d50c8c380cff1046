/* Study bodies that refer to stored jobs: a boundary_layer_fit may give
 * "jobs": [id, ...] (finished runs with a core) instead of "data"; before
 * the body is checked and stored it is rewritten to carry the data itself
 * (each job's fill level and core fraction, and the ids under
 * "source_jobs"), so the study and its replay after a restart depend on the
 * body alone. Collecting stored numbers, no numerics. Thread-safe. */
#ifndef SRV_STUDY_JOBS_H
#define SRV_STUDY_JOBS_H

#include <cjson/cJSON.h>
#include <stddef.h>

#include "store.h"

/* On a body that needs it, *out gets the rewritten body text (malloc'd);
 * otherwise *out stays NULL. Returns 0, or -1 with *problem set (422 naming
 * /jobs/K, or 400 for malformed JSON left to the caller's parser: then 0
 * and *out NULL). */
int srv_study_resolve(srv_store *store, const char *body, size_t len, char **out,
                      cJSON **problem);

#endif
