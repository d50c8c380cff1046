/* Generic validation of a scene against schema/scene.schema.json, which is
 * embedded in libtumbler at build time (the file is the single source of truth
 * for field names, types, ranges and defaults). A subset of JSON Schema 2020-12
 * is interpreted: type, enum, const, minimum/maximum (and exclusive forms),
 * minLength/maxLength, minItems/maxItems, required, properties,
 * additionalProperties, items, oneOf/anyOf, $ref to #/$defs. */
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

#endif
