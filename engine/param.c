/* Reading scene fields through a parameter table (param.h). */
#include "param.h"

#include <math.h>
#include <string.h>

#include "tumbler/json.h"

double tm_param_num(const cJSON *scene, const tm_param *p, double derived, tm_errors *errs) {
  double def = isnan(p->def) ? derived : p->def;
  if (isnan(def)) def = 0; /* a row without a default read without one: "absent" */
  if (p->type == TM_PARAM_INT)
    return (double)tm_json_int_range(scene, p->pointer, (long)def, (long)p->lo, (long)p->hi, errs);
  return tm_json_num_range(scene, p->pointer, def, p->lo, p->lo_open, p->hi, p->hi_open, errs);
}

int tm_param_enum(const cJSON *scene, const tm_param *p, tm_errors *errs) {
  return tm_json_enum(scene, p->pointer, p->def_choice, p->choices, errs);
}

/* One line per engine with a table. */
extern const tm_param d3_params[];
extern const int d3_param_count;
extern const tm_param geo_params[];
extern const int geo_param_count;

const tm_param *tm_param_table(const char *engine, int *count) {
  if (engine && strcmp(engine, "drum3d") == 0) {
    *count = d3_param_count;
    return d3_params;
  }
  if (engine && strcmp(engine, "geometric") == 0) {
    *count = geo_param_count;
    return geo_params;
  }
  *count = 0;
  return NULL;
}
