/* The one code path from scene text to result document, shared by
 * `tumbler run` and the daemon's workers: parse (400 with the byte offset),
 * check (422 listing every field), run through tm_run, then publish the
 * result document (job id, artifact links, series inline). */
#ifndef SRV_PIPELINE_H
#define SRV_PIPELINE_H

#include <cjson/cJSON.h>
#include <stddef.h>

#include "store.h"
#include "tumbler/engine.h"

/* Parses and checks a scene. On success returns it (caller deletes) and fills
 * *est if non-NULL; on failure returns NULL and sets *problem (status 400 for
 * malformed JSON, 422 for an invalid scene or an exceeded limit). */
cJSON *srv_scene_load(const char *text, size_t len, const tm_limits *limits,
                      tm_estimate *est, cJSON **problem);

/* Runs a checked scene: tm_run with opts. res must be tm_result_init'ed. */
tm_status srv_scene_run(const cJSON *scene, const tm_run_opts *opts,
                        tm_result *res, tm_errors *errs);

/* Detaches res->doc.series (an object, possibly empty; caller deletes). */
cJSON *srv_result_take_series(cJSON *doc);

/* Turns a stored/produced document (without series) into the public result:
 * sets "job" (null for the CLI), artifact hrefs, and appends `series`
 * (ownership taken; NULL for none). */
void srv_result_publish(cJSON *doc, const char *job_id, cJSON *series);

/* A finished result as the store's rows: `out` points into the texts and
 * series held here (and at res's artifacts), so keep res and this until
 * srv_store_finish returns. With index_fill, out.fill_level is the result's
 * fill.level (NAN when absent), else NAN. */
typedef struct {
  srv_job_output out;
  cJSON *series;        /* detached doc.series */
  srv_series_row *rows;
  char *summary, *doc;
} srv_result_rows;
/* Takes res->doc's series out and prints the rest. False when out of memory
 * (free it all the same). */
bool srv_result_rows_make(srv_result_rows *r, tm_result *res, bool index_fill);
/* Frees what make held; accepts a zeroed or failed one. */
void srv_result_rows_free(srv_result_rows *r);

/* One line of text from an error list ("pointer: detail; ..."), malloc'd. */
char *srv_errors_text(tm_status st, const tm_errors *errs);

/* Container shape facts for the jobs table: container.shape and, for a
 * regular polygon, its name by sides (triangle, square, ...). */
void srv_scene_shape(const cJSON *scene, const char **shape, const char **name);

#endif
