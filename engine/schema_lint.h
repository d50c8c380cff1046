/* Checks of the embedded schemas themselves, for the test suite
 * (tests/unit/test_schema.c); not part of libtumbler's API. */
#ifndef TUMBLER_SCHEMA_LINT_H
#define TUMBLER_SCHEMA_LINT_H

#include <cjson/cJSON.h>

#include "tumbler/error.h"

/* Checks the embedded schemas themselves: every file parses, uses only the
 * keywords tumbler/schema.h lists with values of the right type, every $ref resolves,
 * every property has a "description", every "default" and "examples" value
 * is accepted by its own schema, and every "required" field of a closed
 * object is among its properties. One error per problem, its pointer
 * written "path#/json/pointer". Returns TM_OK or TM_EINVAL. Thread-safe. */
tm_status tm_schema_lint(tm_errors *errs);
/* The same checks on one caller-supplied schema (pointers "(inline)#/..."). */
tm_status tm_schema_lint_with(const cJSON *schema, tm_errors *errs);

#endif
