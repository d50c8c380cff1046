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
  const char *pointer; /* JSON pointer in the scene: "/container/radius"; a
                          segment "*" stands for every item of an array (a
                          species' density: "/species/" "*" "/density") */
  tm_param_type type;
  double def;    /* NUM/INT default; NAN: none in the schema (derived from
                    other fields by the reader, or absent = off) */
  double lo, hi; /* bounds (INT: inclusive; +-INFINITY: none) */
  bool lo_open, hi_open;
  const char *const *choices; /* ENUM: NULL-terminated names */
  const char *def_choice;     /* ENUM default */
  const char *unit;           /* SI unit or "deg", "" for none */
  /* A row whose field the reader reads only in some scenes (a bent_star's
   * arms, the paper damping's kd): those fields as JSON, merged into the
   * table's minimal scene when the row's bounds are exercised; NULL: always
   * read. The schema check is the same either way (the field's schema is
   * looked up by its pointer through properties, items and $ref). */
  const char *when;
} tm_param;

/* Rows, for an engine's table: a number (bounds open or closed, SI unit), an
 * integer in [lo, hi], a choice among NULL-terminated names. */
#define TM_PARAM_NUM_ROW(ptr, def, lo, lo_open, hi, hi_open, unit)            \
  {ptr, TM_PARAM_NUM, def, lo, hi, lo_open, hi_open, NULL, NULL, unit, NULL}
#define TM_PARAM_INT_ROW(ptr, def, lo, hi) {ptr, TM_PARAM_INT, def, lo, hi, 0, 0, NULL, NULL, "", NULL}
#define TM_PARAM_ENUM_ROW(ptr, names, def) {ptr, TM_PARAM_ENUM, NAN, 0, 0, 0, 0, names, def, "", NULL}
/* The same, read only when the fields in `when` (JSON text) are set. */
#define TM_PARAM_NUM_ROW_IF(ptr, def, lo, lo_open, hi, hi_open, unit, when)   \
  {ptr, TM_PARAM_NUM, def, lo, hi, lo_open, hi_open, NULL, NULL, unit, when}
#define TM_PARAM_INT_ROW_IF(ptr, def, lo, hi, when)                            \
  {ptr, TM_PARAM_INT, def, lo, hi, 0, 0, NULL, NULL, "", when}
#define TM_PARAM_ENUM_ROW_IF(ptr, names, def, when)                            \
  {ptr, TM_PARAM_ENUM, NAN, 0, 0, 0, 0, names, def, "", when}

/* The number at p->pointer, p->def when absent (or `derived` when p->def is
 * NAN); out of bounds or the wrong type adds an error naming the bounds. */
double tm_param_num(const cJSON *scene, const tm_param *p, double derived, tm_errors *errs);
/* The index of the choice at p->pointer (p->def_choice when absent). */
int tm_param_enum(const cJSON *scene, const tm_param *p, tm_errors *errs);

/* The same for a row of array items (a "*" segment): the field of item
 * `item`, errors named by that item's pointer ("/species/2/radius"); item
 * < 0 reads the pointer as written.
 * `hi` caps the row's upper bound with one derived from other fields (closed;
 * INFINITY: the row's own); `derived_choice` stands in for a row without a
 * default choice (a field the schema requires). */
double tm_param_num_at(const cJSON *scene, const tm_param *p, int item, double derived,
                       double hi, tm_errors *errs);
int tm_param_enum_at(const cJSON *scene, const tm_param *p, int item,
                     const char *derived_choice, tm_errors *errs);

/* An engine's table: its own rows, the engine whose rows it reads as well
 * (hybrid reads a whole dem scene: "dem"; NULL: none), and the least scene
 * (JSON text, NULL: "{}") for which the reader reads every unconditional
 * row, to which tests/conformance/test_params.c adds one field at a time. */
typedef struct {
  const char *engine;
  const tm_param *rows;
  int count;
  const char *base;
  const char *minimal;
} tm_param_set;

/* The set of an engine that has a table, NULL otherwise. */
const tm_param_set *tm_param_set_of(const char *engine);
/* Its own rows (NULL without a table) and their count. */
const tm_param *tm_param_table(const char *engine, int *count);

#endif
