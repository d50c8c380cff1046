/* drum3d scene reading: one parse of the scene into a d3_cfg shared by
 * validate, estimate and init, with every default in one place and every
 * cross-field rule a schema cannot express (each error names its field). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "d3_engine.h"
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
  const double inf = INFINITY;
  c->shape = tm_json_enum(sc, "/container/shape", "cylinder", shapes, errs);
  c->radius = tm_json_num_range(sc, "/container/radius", 0.1, 0, true, 100,
                                false, errs);
  bool has_len = tm_json_has(sc, "/container/length");
  c->length = tm_json_num_range(sc, "/container/length", 4 * c->radius, 0, true,
                                1000, false, errs);
  c->end_radius = tm_json_num_range(sc, "/container/end_radius", 0, 0, false,
                                    inf, false, errs);
  c->angle = tm_json_num_range(sc, "/container/angle", 75, 10, false, 170,
                               false, errs) *
             M_PI / 180;
  if (c->shape == D3_PRISM && !tm_json_has(sc, "/container/sides"))
    tm_errors_add(errs, "/container/sides",
                  "is required for a regular_polygon: the sides of its "
                  "section, an integer from 3 to 12");
  else if (c->shape == D3_PRISM)
    c->sides = (int)tm_json_int_range(sc, "/container/sides", 4, 3, 12, errs);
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
  c->level =
      tm_json_num_range(sc, "/fill/level", 0.25, 0, true, 1, false, errs);
  c->mass_fraction = tm_json_num_range(sc, "/fill/mass_fraction", 0.25, 0, true,
                                       1, false, errs);

  c->direction = tm_json_enum(sc, "/rotation/direction", "cw", dirs, errs);
  c->revolutions = tm_json_num_range(sc, "/rotation/revolutions", 10, 0, true,
                                     1e6, false, errs);
  c->has_rpm = tm_json_has(sc, "/rotation/rpm");
  c->rpm = tm_json_num_range(sc, "/rotation/rpm", 0, 0, true, 1e4, false, errs);
  c->wobble_ratio = tm_json_num_range(sc, "/rotation/wobble/ratio", 0, 0, false,
                                      64, false, errs);
  c->wobble_swing = tm_json_enum(sc, "/rotation/wobble/sequence", "swing",
                                 sequences, errs) == 1;
  c->theta_d = tm_json_num_range(sc, "/material/dynamic_angle", 60, 0, true, 90,
                                 true, errs);
  c->theta_s = tm_json_num_range(sc, "/material/static_angle", 52, 0, false, 90,
                                 true, errs);
  if (!(c->theta_s < c->theta_d))
    tm_errors_add(errs, "/material/static_angle",
                  "is %g deg; must be smaller than material.dynamic_angle "
                  "(%g deg)",
                  c->theta_s, c->theta_d);
  double delta_deg = c->theta_d - c->theta_s;
  c->wobble_amplitude = tm_json_num_range(sc, "/rotation/wobble/amplitude",
                                          delta_deg > 0 ? delta_deg : 8, 0,
                                          true, 60, false, errs) *
                        M_PI / 180;
  if (tm_json_has(sc, "/rotation/wobble") && c->shape == D3_VEE)
    tm_errors_add(errs, "/rotation/wobble",
                  "wobbling is modelled for axisymmetric containers only "
                  "(cylinder, double_cone, sphere)");
  c->delta_spread = tm_json_num_range(sc, "/material/delta_spread", 0, 0, false,
                                      30, false, errs);
  bool hs = tm_json_has(sc, "/material/axial_step"),
       hd = tm_json_has(sc, "/material/axial_diffusivity");
  if (hs && hd)
    tm_errors_add(errs, "/material/axial_diffusivity",
                  "give either material.axial_step or "
                  "material.axial_diffusivity, not both");
  c->axial_step = tm_json_num_range(sc, "/material/axial_step", 0.1 * c->radius,
                                    0, false, inf, false, errs);
  c->has_diffusivity = hd;
  c->axial_diffusivity = tm_json_num_range(sc, "/material/axial_diffusivity", 0,
                                           0, false, inf, false, errs);
  if (hd && !c->has_rpm)
    tm_errors_add(errs, "/material/axial_diffusivity",
                  "needs rotation.rpm (a diffusivity in m^2/s needs a time "
                  "axis); or give material.axial_step in metres");

  c->layout =
      tm_json_enum(sc, "/initial/layout", "axial_halves", layouts, errs);
  c->particles = tm_json_int_range(sc, "/resolution/particles", 200000, 100,
                                   200000000L, errs);
  c->slices =
      (int)tm_json_int_range(sc, "/resolution/slices", 64, 1, 4096, errs);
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
  c->prof_bins =
      (int)tm_json_int_range(sc, "/profiles/bins", c->slices, 1, 4096, errs);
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
  c->pixels =
      (int)tm_json_int_range(sc, "/snapshots/pixels", 256, 16, 4096, errs);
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
