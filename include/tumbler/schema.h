/* Generic validation of a scene against schema/scene.schema.json, which is
 * embedded in libtumbler at build time (the file is the single source of truth
 * for field names, types, ranges and defaults). A subset of JSON Schema 2020-12
 * is interpreted: type, enum, const, minimum/maximum (and exclusive forms),
 * minLength/maxLength, minItems/maxItems, uniqueItems, required, properties,
 * additionalProperties (bool or schema), items, prefixItems, oneOf/anyOf/allOf,
 * not, if/then/else, $ref (local "#/$defs/x", relative file refs such as
 * "engines/geometric.schema.json" or "../scene.schema.json#/$defs/x", and
 * absolute $id refs under https://tumbler.example/schema/), $defs; the
 * annotations title/description/default/examples/$comment are ignored. */
#ifndef TUMBLER_SCHEMA_H
#define TUMBLER_SCHEMA_H

#include <cjson/cJSON.h>

#include "tumbler/error.h"

/* Validates `scene`; adds one error per violation (pointer + what would be
 * accepted). Returns TM_OK or TM_EINVAL. Thread-safe (the parsed schema is
 * built once, guarded by pthread_once). */
tm_status tm_schema_validate(const cJSON *scene, tm_errors *errs);

/* The embedded scene schema text (NUL-terminated, static). */
const char *tm_schema_scene_text(void);

/* ---- additions (schema module) ------------------------------------------ */

/* The $id base of every embedded schema: a file at schema/P has the URI
 * TM_SCHEMA_BASE "P" unless its $id says otherwise. */
#define TM_SCHEMA_BASE "https://tumbler.example/schema/"

/* Validates `doc` against the embedded schema named by `ref`: a path relative
 * to schema/ ("result.schema.json", "engines/dem.schema.json"), optionally
 * with a fragment ("scene.schema.json#/$defs/fill"), or an absolute URI under
 * TM_SCHEMA_BASE. An unknown ref adds an error at "" and returns TM_EINVAL.
 * Returns TM_OK or TM_EINVAL. Thread-safe. */
tm_status tm_schema_validate_ref(const char *ref, const cJSON *doc,
                                 tm_errors *errs);

/* Validates `doc` against a caller-supplied schema (same subset). Its
 * relative $refs resolve against its $id, or against TM_SCHEMA_BASE when it
 * has none, so it may use the embedded files. `schema` is only read. Returns
 * TM_OK or TM_EINVAL. Thread-safe for distinct error lists. */
tm_status tm_schema_validate_with(const cJSON *schema, const cJSON *doc,
                                  tm_errors *errs);

/* Text of the embedded file at `path` (relative to schema/), or NULL. */
const char *tm_schema_text(const char *path);

#endif
