/* A declarative parameter table (issue #12 item 1): one row per scalar field
 * an engine reads, with its type, default, bounds and choices written once.
 * The engine's scene reader reads through the rows, and tests/conformance/
 * test_params.c checks every row against the engine's schema file, so the
 * reader and schema/engines/NAME.schema.json cannot drift apart. Private to
 * libtumbler. */
#ifndef TUMBLER_PARAM_H
#define TUMBLER_PARAM_H

#include <cjson/cJSON.h>
#include <stdbool.h>

#include "tumbler/error.h"

typedef enum { TM_PARAM_NUM, TM_PARAM_INT, TM_PARAM_ENUM } tm_param_type;

typedef struct {
  const char *pointer; /* JSON pointer in the scene: "/container/radius" */
  tm_param_type type;
  double def;    /* NUM/INT default; NAN: none in the schema (derived from
                    other fields by the reader, or absent = off) */
  double lo, hi; /* bounds (INT: inclusive; +-INFINITY: none) */
  bool lo_open, hi_open;
  const char *const *choices; /* ENUM: NULL-terminated names */
  const char *def_choice;     /* ENUM default */
  const char *unit;           /* SI unit or "deg", "" for none */
} tm_param;

/* Rows, for an engine's table: a number (bounds open or closed, SI unit), an
 * integer in [lo, hi], a choice among NULL-terminated names. */
#define TM_PARAM_NUM_ROW(ptr, def, lo, lo_open, hi, hi_open, unit)            \
  {ptr, TM_PARAM_NUM, def, lo, hi, lo_open, hi_open, NULL, NULL, unit}
#define TM_PARAM_INT_ROW(ptr, def, lo, hi) {ptr, TM_PARAM_INT, def, lo, hi, 0, 0, NULL, NULL, ""}
#define TM_PARAM_ENUM_ROW(ptr, names, def) {ptr, TM_PARAM_ENUM, NAN, 0, 0, 0, 0, names, def, ""}

/* The number at p->pointer, p->def when absent (or `derived` when p->def is
 * NAN); out of bounds or the wrong type adds an error naming the bounds. */
double tm_param_num(const cJSON *scene, const tm_param *p, double derived, tm_errors *errs);
/* The index of the choice at p->pointer (p->def_choice when absent). */
int tm_param_enum(const cJSON *scene, const tm_param *p, tm_errors *errs);

/* The table of an engine that has one (NULL otherwise) and its row count;
 * tests/conformance/test_params.c walks it. */
const tm_param *tm_param_table(const char *engine, int *count);

#endif
