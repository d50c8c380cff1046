/* Small helpers over cJSON for reading scenes by JSON pointer with defaults and
 * range checks that record a tm_errors item naming the field. Pure functions;
 * thread-safe on distinct documents. */
#ifndef TUMBLER_JSON_H
#define TUMBLER_JSON_H

#include <cjson/cJSON.h>
#include <stdbool.h>

#include "tumbler/error.h"

/* Resolves an RFC 6901 pointer ("/fill/level", "/species/0/radius") against
 * `doc`. Returns the node or NULL if absent. "" returns doc itself. */
const cJSON *tm_json_at(const cJSON *doc, const char *pointer);

/* True if the pointer resolves to a node. */
bool tm_json_has(const cJSON *doc, const char *pointer);

/* Number at pointer, or `def` when absent. If present but not a number, adds an
 * error ("must be a number") and returns def. */
double tm_json_num(const cJSON *doc, const char *pointer, double def,
                   tm_errors *errs);

/* Number at pointer checked to lie in [lo, hi] (use -INFINITY/INFINITY for an
 * open side; `lo_open`/`hi_open` make that bound exclusive). Absent -> def (not
 * checked). Out of range -> an error naming the accepted range. */
double tm_json_num_range(const cJSON *doc, const char *pointer, double def,
                         double lo, bool lo_open, double hi, bool hi_open,
                         tm_errors *errs);

/* Integer (a number with no fractional part) in [lo, hi]. */
long tm_json_int_range(const cJSON *doc, const char *pointer, long def, long lo,
                       long hi, tm_errors *errs);

/* String at pointer or def; if present and not a string, adds an error. The
 * returned pointer is owned by doc (or is def). */
const char *tm_json_str(const cJSON *doc, const char *pointer, const char *def,
                        tm_errors *errs);

/* String at pointer that must be one of the NULL-terminated `choices`; returns
 * its index, the index of def when absent, or -1 after adding an error that
 * lists the choices. */
int tm_json_enum(const cJSON *doc, const char *pointer, const char *def,
                 const char *const *choices, tm_errors *errs);

/* Boolean at pointer or def. */
bool tm_json_bool(const cJSON *doc, const char *pointer, bool def,
                  tm_errors *errs);

/* Reads the scene's `outputs` list against an engine's NULL-terminated output
 * names: want[i] becomes true for each name given (others are left as they
 * are). Each unknown entry is refused at /outputs/K listing the names; a
 * non-array at /outputs. Returns false when the scene has no `outputs` (the
 * caller applies its defaults), true otherwise. */
bool tm_json_outputs(const cJSON *scene, const char *const *names, bool *want,
                     tm_errors *errs);

/* True if the string array `outputs` of the scene contains `name`. */
bool tm_scene_wants(const cJSON *scene, const char *name);

/* Sets (creating objects on the way) the number at a dotted path such as
 * "summary.efficiency" in doc. Returns the node, NULL on allocation failure. */
cJSON *tm_json_set_num(cJSON *doc, const char *dotted, double v);
/* Returns the object at a dotted path, creating it (and parents) if absent. */
cJSON *tm_json_obj(cJSON *doc, const char *dotted);

/* Sets the node at pointer (objects are created on the way; the last token
 * names an object member) to a copy of `value`. Used by the sweep driver to
 * instantiate one sweep point. Returns false on a bad path. */
bool tm_json_put(cJSON *doc, const char *pointer, const cJSON *value);

#endif
