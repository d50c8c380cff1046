/* Reading scene fields through a parameter table (param.h). */
#include "param.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tumbler/json.h"

/* p->pointer with its "*" segment replaced by `item` (item < 0: as written). */
static const char *item_pointer(const tm_param *p, int item, char *buf, size_t size) {
  const char *star = item >= 0 ? strstr(p->pointer, "/*") : NULL;
  if (!star) return p->pointer;
  snprintf(buf, size, "%.*s/%d%s", (int)(star - p->pointer), p->pointer, item, star + 2);
  return buf;
}

double tm_param_num_at(const cJSON *scene, const tm_param *p, int item, double derived,
                       double hi, tm_errors *errs) {
  char buf[160];
  const char *ptr = item_pointer(p, item, buf, sizeof buf);
  double def = isnan(p->def) ? derived : p->def;
  if (isnan(def)) def = 0; /* a row without a default read without one: "absent" */
  bool hi_open = p->hi_open;
  if (hi < p->hi) hi_open = false;
  else hi = p->hi;
  if (p->type == TM_PARAM_INT)
    return (double)tm_json_int_range(scene, ptr, (long)def, (long)p->lo, (long)hi, errs);
  return tm_json_num_range(scene, ptr, def, p->lo, p->lo_open, hi, hi_open, errs);
}

double tm_param_num(const cJSON *scene, const tm_param *p, double derived, tm_errors *errs) {
  return tm_param_num_at(scene, p, -1, derived, INFINITY, errs);
}

int tm_param_enum_at(const cJSON *scene, const tm_param *p, int item,
                     const char *derived_choice, tm_errors *errs) {
  char buf[160];
  return tm_json_enum(scene, item_pointer(p, item, buf, sizeof buf),
                      p->def_choice ? p->def_choice : derived_choice, p->choices, errs);
}

int tm_param_enum(const cJSON *scene, const tm_param *p, tm_errors *errs) {
  return tm_param_enum_at(scene, p, -1, NULL, errs);
}

/* One line per engine with a table. */
extern const tm_param_set d3_param_set, geo_param_set, dem_param_set, hy_param_set;
static const tm_param_set *const sets[] = {&d3_param_set, &geo_param_set, &dem_param_set,
                                           &hy_param_set, NULL};

const tm_param_set *tm_param_set_of(const char *engine) {
  for (int i = 0; engine && sets[i]; i++)
    if (strcmp(sets[i]->engine, engine) == 0) return sets[i];
  return NULL;
}

const tm_param *tm_param_table(const char *engine, int *count) {
  const tm_param_set *s = tm_param_set_of(engine);
  *count = s ? s->count : 0;
  return s ? s->rows : NULL;
}
