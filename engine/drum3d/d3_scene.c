/* drum3d scene reading: one parse of the scene into a d3_cfg shared by
 * validate, estimate and init, with every default in one place and every
 * cross-field rule a schema cannot express (each error names its field). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "d3_engine.h"
#include "param.h"
#include "tumbler/json.h"

static const char *const shapes[] = {"cylinder", "double_cone", "v_blender",
                                     "sphere", "regular_polygon", NULL};
static const char *const dirs[] = {"cw", "ccw", NULL};
static const char *const sequences[] = {"alternate", "swing", NULL};
static const char *const layouts[] = {"axial_halves", "side_by_side",
                                      "top_bottom", NULL};
const char *const d3_output_names[D3_OUT_COUNT + 1] = {
    "centroid",          "axial_variance", "profiles", "interface",
    "axial_diffusivity", "snapshots",      NULL};

/* Every scalar field the engine reads, written once (engine/param.h); the
 * reader below reads through these rows and tests/conformance/test_params.c
 * checks each against schema/engines/drum3d.schema.json. A NAN default is
 * derived by the reader (length 4 radius, amplitude the avalanche step,
 * axial step 0.1 radius, bins the slices) or means "absent". */
enum {
  P_SHAPE, P_RADIUS, P_LENGTH, P_END_RADIUS, P_ANGLE, P_SIDES, P_LEVEL, P_MASS,
  P_DIRECTION, P_REVS, P_RPM, P_WOB_RATIO, P_WOB_SEQ, P_WOB_AMP, P_THETA_D,
  P_THETA_S, P_SPREAD, P_STEP, P_DIFF, P_LAYOUT, P_PARTICLES, P_SLICES,
  P_BINS, P_PIXELS, P_COUNT
};
#define NUM TM_PARAM_NUM_ROW
#define INT TM_PARAM_INT_ROW
#define ENUM TM_PARAM_ENUM_ROW
const tm_param d3_params[P_COUNT] = {
    [P_SHAPE] = ENUM("/container/shape", shapes, "cylinder"),
    [P_RADIUS] = NUM("/container/radius", 0.1, 0, true, 100, false, "m"),
    [P_LENGTH] = NUM("/container/length", NAN, 0, true, 1000, false, "m"),
    [P_END_RADIUS] = NUM("/container/end_radius", 0, 0, false, INFINITY, false, "m"),
    [P_ANGLE] = NUM("/container/angle", 75, 10, false, 170, false, "deg"),
    [P_SIDES] = TM_PARAM_INT_ROW_IF("/container/sides", NAN, 3, 12, /* read for a prism only */
                                    "{\"container\": {\"shape\": \"regular_polygon\"}}"),
    [P_LEVEL] = NUM("/fill/level", 0.25, 0, true, 1, false, ""),
    [P_MASS] = NUM("/fill/mass_fraction", NAN, 0, true, 1, false, ""),
    [P_DIRECTION] = ENUM("/rotation/direction", dirs, "cw"),
    [P_REVS] = NUM("/rotation/revolutions", 10, 0, true, 1e6, false, ""),
    [P_RPM] = NUM("/rotation/rpm", NAN, 0, true, 1e4, false, "1/min"),
    [P_WOB_RATIO] = NUM("/rotation/wobble/ratio", 0, 0, false, 64, false, ""),
    [P_WOB_SEQ] = ENUM("/rotation/wobble/sequence", sequences, "swing"),
    [P_WOB_AMP] = NUM("/rotation/wobble/amplitude", NAN, 0, true, 60, false, "deg"),
    [P_THETA_D] = NUM("/material/dynamic_angle", 60, 0, true, 90, true, "deg"),
    [P_THETA_S] = NUM("/material/static_angle", 52, 0, false, 90, true, "deg"),
    [P_SPREAD] = NUM("/material/delta_spread", 0, 0, false, 30, false, "deg"),
    [P_STEP] = NUM("/material/axial_step", NAN, 0, false, INFINITY, false, "m"),
    [P_DIFF] = NUM("/material/axial_diffusivity", NAN, 0, false, INFINITY, false, "m^2/s"),
    [P_LAYOUT] = ENUM("/initial/layout", layouts, "axial_halves"),
    [P_PARTICLES] = INT("/resolution/particles", 200000, 100, 200000000),
    [P_SLICES] = INT("/resolution/slices", 64, 1, 4096),
    [P_BINS] = INT("/profiles/bins", NAN, 1, 4096),
    [P_PIXELS] = INT("/snapshots/pixels", 256, 16, 4096),
};
const int d3_param_count = P_COUNT;
const tm_param_set d3_param_set = {"drum3d", d3_params, P_COUNT, NULL, NULL};
#undef NUM
#undef INT
#undef ENUM

static double num(const cJSON *sc, int id, double derived, tm_errors *errs) {
  return tm_param_num(sc, &d3_params[id], derived, errs);
}
static int choice(const cJSON *sc, int id, tm_errors *errs) {
  return tm_param_enum(sc, &d3_params[id], errs);
}

/* Reads a list of times in revolutions at `ptr` into a malloc'd array. */
static int read_times(const cJSON *scene, const char *ptr, double revs,
                      double **out, tm_errors *errs) {
  const cJSON *a = tm_json_at(scene, ptr);
  *out = NULL;
  if (!a)
    return -1; /* absent: caller applies its default */
  if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) < 1 ||
      cJSON_GetArraySize(a) > D3_MAX_TIMES) {
    tm_errors_add(errs, ptr,
                  "must be an array of 1 to %d times in revolutions within "
                  "[0, rotation.revolutions]",
                  D3_MAX_TIMES);
    return 0;
  }
  int n = cJSON_GetArraySize(a), k = 0;
  double *t = malloc((size_t)n * sizeof *t);
  if (!t)
    return 0;
  const cJSON *it;
  cJSON_ArrayForEach(it, a) {
    char p[160];
    snprintf(p, sizeof p, "%s/%d", ptr, k);
    if (!cJSON_IsNumber(it) || !(it->valuedouble >= 0) ||
        it->valuedouble > revs * (1 + 1e-12)) {
      tm_errors_add(errs, p, "must be a time in revolutions within [0, %g]",
                    revs);
      t[k++] = 0;
      continue;
    }
    t[k++] = it->valuedouble;
  }
  /* Sorted ascending so that the run records them in one sweep. */
  for (int i = 1; i < n; i++)
    for (int j = i; j > 0 && t[j - 1] > t[j]; j--) {
      double x = t[j];
      t[j] = t[j - 1];
      t[j - 1] = x;
    }
  *out = t;
  return n;
}

void d3_cfg_free(d3_cfg *c) {
  if (!c)
    return;
  free(c->prof_t);
  free(c->snap_t);
  c->prof_t = c->snap_t = NULL;
}

tm_status d3_cfg_read(const cJSON *sc, d3_cfg *c, tm_errors *errs) {
  size_t before = errs->count;
  memset(c, 0, sizeof *c);
  if (!cJSON_IsObject(sc))
    return tm_errors_add(errs, "", "a scene must be a JSON object");
  c->shape = choice(sc, P_SHAPE, errs);
  c->radius = num(sc, P_RADIUS, NAN, errs);
  bool has_len = tm_json_has(sc, "/container/length");
  c->length = num(sc, P_LENGTH, 4 * c->radius, errs);
  c->end_radius = num(sc, P_END_RADIUS, NAN, errs);
  c->angle = num(sc, P_ANGLE, NAN, errs) * M_PI / 180;
  if (c->shape == D3_PRISM && !tm_json_has(sc, "/container/sides"))
    tm_errors_add(errs, "/container/sides",
                  "is required for a regular_polygon: the sides of its "
                  "section, an integer from 3 to 12");
  else if (c->shape == D3_PRISM)
    c->sides = (int)num(sc, P_SIDES, 4, errs);
  else if (tm_json_has(sc, "/container/sides"))
    tm_errors_add(errs, "/container/sides", "applies to a regular_polygon only; omit it for this shape");
  if (c->shape == D3_SPHERE && has_len)
    tm_errors_add(errs, "/container/length",
                  "a sphere's length is its diameter; omit this field");
  if (c->shape != D3_CONE && tm_json_has(sc, "/container/end_radius"))
    tm_errors_add(errs, "/container/end_radius",
                  "applies to a double_cone only; omit it for this shape");
  if (c->shape != D3_VEE && tm_json_has(sc, "/container/angle"))
    tm_errors_add(errs, "/container/angle",
                  "applies to a v_blender only; omit it for this shape");
  if (c->shape == D3_CONE && !(c->end_radius < c->radius))
    tm_errors_add(errs, "/container/end_radius",
                  "is %g m; must be smaller than container.radius (%g m)",
                  c->end_radius, c->radius);
  if (c->shape == D3_SPHERE)
    c->length = 2 * c->radius;
  /* The axial extent: the V-blender's slices run across the arms' thickness. */
  c->L = c->shape == D3_VEE ? 2 * c->radius : c->length;

  bool hl = tm_json_has(sc, "/fill/level"),
       hm = tm_json_has(sc, "/fill/mass_fraction");
  if (hl && hm)
    tm_errors_add(errs, "/fill/mass_fraction",
                  "give either fill.level or fill.mass_fraction, not both");
  c->by_level = !hm;
  c->level = num(sc, P_LEVEL, NAN, errs);
  c->mass_fraction = num(sc, P_MASS, 0.25, errs);

  c->direction = choice(sc, P_DIRECTION, errs);
  c->revolutions = num(sc, P_REVS, NAN, errs);
  c->has_rpm = tm_json_has(sc, "/rotation/rpm");
  c->rpm = num(sc, P_RPM, 0, errs);
  c->wobble_ratio = num(sc, P_WOB_RATIO, NAN, errs);
  c->wobble_swing = choice(sc, P_WOB_SEQ, errs) == 1;
  c->theta_d = num(sc, P_THETA_D, NAN, errs);
  c->theta_s = num(sc, P_THETA_S, NAN, errs);
  if (!(c->theta_s < c->theta_d))
    tm_errors_add(errs, "/material/static_angle",
                  "is %g deg; must be smaller than material.dynamic_angle "
                  "(%g deg)",
                  c->theta_s, c->theta_d);
  double delta_deg = c->theta_d - c->theta_s;
  c->wobble_amplitude = num(sc, P_WOB_AMP, delta_deg > 0 ? delta_deg : 8, errs) * M_PI / 180;
  c->delta_spread = num(sc, P_SPREAD, NAN, errs);
  bool hs = tm_json_has(sc, "/material/axial_step"),
       hd = tm_json_has(sc, "/material/axial_diffusivity");
  if (hs && hd)
    tm_errors_add(errs, "/material/axial_diffusivity",
                  "give either material.axial_step or "
                  "material.axial_diffusivity, not both");
  c->axial_step = num(sc, P_STEP, 0.1 * c->radius, errs);
  c->has_diffusivity = hd;
  c->axial_diffusivity = num(sc, P_DIFF, 0, errs);
  if (hd && !c->has_rpm)
    tm_errors_add(errs, "/material/axial_diffusivity",
                  "needs rotation.rpm (a diffusivity in m^2/s needs a time "
                  "axis); or give material.axial_step in metres");

  c->layout = choice(sc, P_LAYOUT, errs);
  c->particles = (long)num(sc, P_PARTICLES, NAN, errs);
  c->slices = (int)num(sc, P_SLICES, NAN, errs);
  const cJSON *seed = tm_json_at(sc, "/seed");
  c->seed = cJSON_IsNumber(seed) && seed->valuedouble >= 0
                ? (unsigned long)seed->valuedouble
                : 1;

  /* outputs (centroid and the fitted diffusivity when none are named) */
  if (!tm_json_outputs(sc, d3_output_names, c->want, errs))
    c->want[D3_OUT_CENTROID] = c->want[D3_OUT_DIFFUSIVITY] = true;
  if (c->want[D3_OUT_DIFFUSIVITY] && c->layout != D3_AXIAL_HALVES)
    tm_errors_add(errs, "/outputs",
                  "\"axial_diffusivity\" is fitted to the centroid of an "
                  "axial_halves layout; set initial.layout to \"axial_halves\" "
                  "or drop the output");
  if (c->want[D3_OUT_DIFFUSIVITY] && !(c->axial_step > 0) && !hd &&
      !(c->wobble_ratio > 0))
    tm_errors_add(errs, "/material/axial_step",
                  "is 0 and nothing wobbles: there is no axial transport to "
                  "fit; give a positive step or drop \"axial_diffusivity\"");

  int n =
      read_times(sc, "/profiles/revolutions", c->revolutions, &c->prof_t, errs);
  if (n < 0) {
    c->prof_t = malloc(2 * sizeof *c->prof_t);
    if (c->prof_t) {
      c->prof_t[0] = 0;
      c->prof_t[1] = c->revolutions;
      n = 2;
    } else {
      n = 0;
    }
  }
  c->nprof = n;
  c->prof_bins = (int)num(sc, P_BINS, c->slices, errs);
  if (tm_json_has(sc, "/profiles") && !c->want[D3_OUT_PROFILES])
    tm_errors_add(errs, "/profiles",
                  "is given but \"profiles\" is not in outputs; add it or "
                  "drop this block");
  n = read_times(sc, "/snapshots/revolutions", c->revolutions, &c->snap_t,
                 errs);
  if (n < 0) {
    c->snap_t = malloc(2 * sizeof *c->snap_t);
    if (c->snap_t) {
      c->snap_t[0] = 0;
      c->snap_t[1] = c->revolutions;
      n = 2;
    } else {
      n = 0;
    }
  }
  c->nsnap = n;
  c->pixels = (int)num(sc, P_PIXELS, NAN, errs);
  if (tm_json_has(sc, "/snapshots") && !c->want[D3_OUT_SNAPSHOTS])
    tm_errors_add(errs, "/snapshots",
                  "is given but \"snapshots\" is not in outputs; add it or "
                  "drop this block");

  /* A run needs axial state unless it is a plain 2-D drum: a cylinder or a
   * prism with no axial step, no wobble, a radial layout and no axial outputs. */
  c->axial = !((c->shape == D3_CYL || c->shape == D3_PRISM) && !(c->axial_step > 0) && !hd &&
               !(c->wobble_ratio > 0) && c->layout != D3_AXIAL_HALVES &&
               !c->want[D3_OUT_CENTROID] && !c->want[D3_OUT_VARIANCE] &&
               !c->want[D3_OUT_PROFILES] && !c->want[D3_OUT_DIFFUSIVITY]);
  if (errs->count > before) {
    d3_cfg_free(c);
    return TM_EINVAL;
  }
  return TM_OK;
}
