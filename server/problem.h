/* RFC 9457 problem documents (application/problem+json) and the one table
 * that maps library status codes to HTTP statuses. Used by the HTTP layer and
 * by `tumbler run`, so both report an invalid scene with the same document. */
#ifndef SRV_PROBLEM_H
#define SRV_PROBLEM_H

#include <cjson/cJSON.h>

#include "tumbler/error.h"

#define SRV_PROBLEM_BASE "https://tumbler.example/problems/"

/* {"type": BASE slug, "title", "status", "detail"}; NULL on allocation failure. */
cJSON *srv_problem_new(int status, const char *slug, const char *title,
                       const char *detail);
/* Adds "errors": [{pointer, detail}, ...] (and a note when some were dropped). */
void srv_problem_add_errors(cJSON *problem, const tm_errors *errs);
/* The problem for a failed tm_scene_check (422, titled by the status). */
cJSON *srv_problem_from_check(tm_status st, const tm_errors *errs);
/* HTTP status for a library status (the one mapping table). */
int srv_http_status_of(tm_status st);

#endif
