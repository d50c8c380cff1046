/* The dem engine: scene -> configuration (defaults, cross-field checks, the
 * automatic and the refused time step), filling and settling, then the drum
 * turns in batches of steps between observation points; outputs only when the
 * scene lists them. Kernels are in contact.c, neighbor.c and step.c. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../ckpt_buf.h"
#include "dem_internal.h"
#include "param.h"
#include "tumbler/dem_observe.h"
#include "tumbler/json.h"

/* ---- configuration -------------------------------------------------------- */

static const char *const SHAPES[] = {"cylinder", "regular_polygon", "slab", "polygon",
                                     "bent_star", NULL};
/* "bent_star" is read as an outline (TM_DEM_OUTLINE) from the shared generator */
#define DEM_SHAPE_STAR 4
static const char *const DIRS[] = {"cw", "ccw", NULL};
static const char *const METHODS[] = {"pour", "lattice", NULL};
static const char *const DAMPINGS[] = {"calibrated", "paper", NULL};
static const char *const RDISTS[] = {"uniform", "normal", NULL};
static const char *const ENDS[] = {"rotating", "fixed", NULL};
static const char *const BDIRS[] = {"out", "in", NULL};
static const char *const OUTPUTS[] = {"lacey",          "segregation", "repose_angle",
                                      "kinetic_energy", "snapshots",   "vtk",
                                      "core",           "interface_angle", NULL};

/* Every scalar field the reader reads, written once (engine/param.h): the
 * reader below reads through these rows and tests/conformance/test_params.c
 * checks each against schema/engines/dem.schema.json (the hybrid engine reads
 * the same rows). A NAN default is derived by the reader (length, skin,
 * impact_speed, inner_radius, wall_friction) or is a placeholder for a field
 * given in one of two forms (radius or radius_distribution, count or
 * mass_fraction, fill level or mass_fraction). Not rows: /dem/dt ("auto" or
 * seconds), the lists (vertices, baffle angles, snapshot times, outputs),
 * names, and /seed (the driver's). */
enum {
  P_SHAPE, P_RADIUS, P_SIDES, P_LENGTH, P_ENDS, P_INNER, P_ARMS, P_BEND, P_B_COUNT,
  P_B_DEPTH, P_B_WIDTH, P_B_DIR, P_LEVEL, P_FILL_MASS, P_METHOD, P_DIRECTION, P_RPM,
  P_REVS, P_GRAVITY, P_DT_FRACTION, P_CONTACT_STEPS, P_SKIN, P_DAMPING, P_IMPACT,
  P_SETTLE_TIME, P_SETTLE_SPEED, P_SERIES, P_PIXELS, P_S_RADIUS, P_S_KIND, P_S_MIN,
  P_S_MAX, P_S_MEAN, P_S_STD, P_S_DENSITY, P_S_YOUNGS, P_S_POISSON, P_S_FRICTION,
  P_S_WALL_FRICTION, P_S_RESTITUTION, P_S_KD, P_S_COUNT, P_S_MASS, P_LAYOUT, P_COUNT
};
#define NUM TM_PARAM_NUM_ROW
#define INT TM_PARAM_INT_ROW
#define ENUM TM_PARAM_ENUM_ROW
#define NUM_IF TM_PARAM_NUM_ROW_IF
#define INT_IF TM_PARAM_INT_ROW_IF
#define ENUM_IF TM_PARAM_ENUM_ROW_IF
#define STAR "{\"container\": {\"shape\": \"bent_star\"}}"
#define BAFFLES "{\"container\": {\"baffles\": {\"count\": 1}}}"
#define UNIFORM "{\"species\": [{\"radius_distribution\": {\"kind\": \"uniform\"}, \"mass_fraction\": 1}]}"
#define NORMAL "{\"species\": [{\"radius_distribution\": {\"kind\": \"normal\"}, \"mass_fraction\": 1}]}"
static const tm_param dem_params[P_COUNT] = {
    [P_SHAPE] = ENUM("/container/shape", SHAPES, "cylinder"),
    [P_RADIUS] = NUM("/container/radius", 0.05, 0, true, 100, false, "m"),
    [P_SIDES] = INT("/container/sides", 6, 3, 12),
    [P_LENGTH] = NUM("/container/length", NAN, 0, true, 100, false, "m"),
    [P_ENDS] = ENUM("/container/end_walls", ENDS, "rotating"),
    [P_INNER] = NUM_IF("/container/inner_radius", NAN, 0, true, 100, false, "m", STAR),
    [P_ARMS] = INT_IF("/container/arms", 5, 3, 12, STAR),
    [P_BEND] = NUM_IF("/container/bend", 0, -180, false, 180, false, "deg", STAR),
    [P_B_COUNT] = INT_IF("/container/baffles/count", NAN, 1, TM_BAFFLES_MAX, BAFFLES),
    [P_B_DEPTH] = NUM_IF("/container/baffles/depth", 0.2, 0, true, 1, false, "", BAFFLES),
    [P_B_WIDTH] = NUM_IF("/container/baffles/width", 0.15, 0, true, 1, false, "", BAFFLES),
    [P_B_DIR] = ENUM_IF("/container/baffles/direction", BDIRS, "out", BAFFLES),
    [P_LEVEL] = NUM("/fill/level", NAN, 0, true, 0.9, false, ""),
    [P_FILL_MASS] = NUM("/fill/mass_fraction", NAN, 0, true, 0.9, false, ""),
    [P_METHOD] = ENUM("/fill/method", METHODS, "lattice"),
    [P_DIRECTION] = ENUM("/rotation/direction", DIRS, "cw"),
    [P_RPM] = NUM("/rotation/rpm", 10, 0, true, 1000, false, "1/min"),
    [P_REVS] = NUM("/rotation/revolutions", 1, 0, true, 1e4, false, ""),
    [P_GRAVITY] = NUM("/gravity", 9.81, 0, false, 1000, false, "m/s^2"),
    [P_DT_FRACTION] = NUM("/dem/dt_fraction", 0.2, 0, true, 0.5, false, ""),
    [P_CONTACT_STEPS] = NUM("/dem/contact_steps", 32, 4, false, 1e4, false, ""),
    [P_SKIN] = NUM("/dem/skin", NAN, 0, true, INFINITY, false, "m"),
    [P_DAMPING] = ENUM("/dem/damping_model", DAMPINGS, "calibrated"),
    [P_IMPACT] = NUM("/dem/impact_speed", NAN, 0, true, 1000, false, "m/s"),
    [P_SETTLE_TIME] = NUM("/dem/settle/max_time", 1.0, 0, false, 1000, false, "s"),
    [P_SETTLE_SPEED] = NUM("/dem/settle/speed", 0.02, 0, true, 100, false, "m/s"),
    [P_SERIES] = INT("/dem/series_points", 50, 1, 10000),
    [P_PIXELS] = INT("/snapshots/pixels", 400, 16, 4096),
    [P_S_RADIUS] = NUM("/species/*/radius", NAN, 0, true, 1, false, "m"),
    [P_S_KIND] = ENUM_IF("/species/*/radius_distribution/kind", RDISTS, NULL, UNIFORM),
    [P_S_MIN] = NUM_IF("/species/*/radius_distribution/min", NAN, 0, true, 1, false, "m", UNIFORM),
    [P_S_MAX] = NUM_IF("/species/*/radius_distribution/max", NAN, 0, true, 1, false, "m", UNIFORM),
    [P_S_MEAN] = NUM_IF("/species/*/radius_distribution/mean", NAN, 0, true, 1, false, "m", NORMAL),
    [P_S_STD] = NUM_IF("/species/*/radius_distribution/std", NAN, 0, false, 1, false, "m", NORMAL),
    [P_S_DENSITY] = NUM("/species/*/density", 2500, 0, true, 1e5, false, "kg/m^3"),
    [P_S_YOUNGS] = NUM("/species/*/youngs_modulus", 1e7, 1e3, false, 1e13, false, "Pa"),
    [P_S_POISSON] = NUM("/species/*/poisson", 0.3, 0, false, 0.5, true, ""),
    [P_S_FRICTION] = NUM("/species/*/friction", 0.5, 0, false, 10, false, ""),
    [P_S_WALL_FRICTION] = NUM("/species/*/wall_friction", NAN, 0, false, 10, false, ""),
    [P_S_RESTITUTION] = NUM("/species/*/restitution", 0.5, 0.01, false, 1, false, ""),
    [P_S_KD] = NUM_IF("/species/*/damping_kd", NAN, 0, false, 1e12, false, "kg/(m s)",
                      "{\"dem\": {\"damping_model\": \"paper\"}}"),
    [P_S_COUNT] = INT("/species/*/count", NAN, 0, 100000000),
    [P_S_MASS] = NUM("/species/*/mass_fraction", NAN, 0, true, 1, false, ""),
    [P_LAYOUT] = ENUM("/initial/layout", dem_layouts, "mixed"),
};
#undef NUM
#undef INT
#undef ENUM
#undef NUM_IF
#undef INT_IF
#undef ENUM_IF
#undef STAR
#undef BAFFLES
#undef UNIFORM
#undef NORMAL
const tm_param_set dem_param_set = {"dem", dem_params, P_COUNT, NULL,
                                    "{\"species\": [{\"radius\": 0.001, \"mass_fraction\": 1}]}"};

static double num(const cJSON *sc, int id, double derived, tm_errors *errs) {
  return tm_param_num(sc, &dem_params[id], derived, errs);
}
static double num_k(const cJSON *sc, int id, int k, double derived, tm_errors *errs) {
  return tm_param_num_at(sc, &dem_params[id], k, derived, INFINITY, errs);
}
static int choice(const cJSON *sc, int id, tm_errors *errs) {
  return tm_param_enum(sc, &dem_params[id], errs);
}

static double mass_of(double r, double rho) {
  return rho * (4.0 / 3.0) * M_PI * r * r * r;
}

/* Mean particle volume of a species (m^3). */
static double mean_volume(const tm_dem_species_cfg *s) {
  if (s->dist == TM_DEM_RADIUS_UNIFORM) {
    double a = s->rmin, b = s->rmax;
    return (4.0 / 3.0) * M_PI * (b * b * b * b - a * a * a * a) / (4 * (b - a));
  }
  if (s->dist == TM_DEM_RADIUS_NORMAL) {
    double m = s->radius, d = s->rstd;
    return (4.0 / 3.0) * M_PI * (m * m * m + 3 * m * d * d);
  }
  return (4.0 / 3.0) * M_PI * s->radius * s->radius * s->radius;
}

/* gamma(e) is a bisection over an ODE: cache the few distinct e of a scene. */
typedef struct {
  int n;
  double e[2 * TM_DEM_MAX_SPECIES * TM_DEM_MAX_SPECIES], g[2 * TM_DEM_MAX_SPECIES * TM_DEM_MAX_SPECIES];
} gcache;

static double cached_gamma(gcache *gc, double e) {
  for (int i = 0; i < gc->n; i++)
    if (gc->e[i] == e) return gc->g[i];
  double g = tm_dem_gamma_for_restitution(e);
  if (gc->n < (int)(sizeof gc->e / sizeof gc->e[0])) {
    gc->e[gc->n] = e;
    gc->g[gc->n++] = g;
  }
  return g;
}

static void model_coefs(const tm_dem_scene *c, tm_dem_model *m, gcache *gc) {
  m->damping = c->damping;
  m->nspecies = c->nspecies;
  double v = c->impact_speed;
  for (int i = 0; i < c->nspecies; i++) {
    const tm_dem_species_cfg *a = &c->sp[i];
    for (int j = 0; j < c->nspecies; j++) {
      const tm_dem_species_cfg *b = &c->sp[j];
      tm_dem_contact_coef *k = &m->pair[i][j];
      /* coef_init with the calibrated model would solve gamma itself; fill the
       * moduli with the paper model, then set the damping here */
      tm_dem_coef_init(k, &a->mat, &b->mat, TM_DEM_DAMP_PAPER, 0);
      if (c->damping == TM_DEM_DAMP_CALIBRATED) {
        k->damp = cached_gamma(gc, k->e);
      } else if (!(a->has_kd && b->has_kd)) {
        double ra = a->radius, rb = b->radius;
        double ms = 1.0 / (1.0 / mass_of(ra, a->mat.density) + 1.0 / mass_of(rb, b->mat.density));
        k->damp = tm_dem_kd_for_restitution(k->e, v, ms, ra * rb / (ra + rb), k->ystar);
      }
    }
    tm_dem_contact_coef *w = &m->wall[i];
    tm_dem_coef_init(w, &a->mat, NULL, TM_DEM_DAMP_PAPER, 1);
    if (c->damping == TM_DEM_DAMP_CALIBRATED)
      w->damp = cached_gamma(gc, w->e);
    else if (!a->has_kd)
      w->damp = tm_dem_kd_for_restitution(w->e, v, mass_of(a->radius, a->mat.density),
                                          a->radius, w->ystar);
  }
}

/* Time scales at the smallest radius of each species (all scale with size). */
static void time_scales(tm_dem_scene *c, const tm_dem_model *m) {
  double v = c->impact_speed;
  double tc = INFINITY, tr = INFINITY, td = INFINITY;
  for (int i = 0; i < c->nspecies; i++) {
    const tm_dem_species_cfg *a = &c->sp[i];
    double ra = a->rmin, ma = mass_of(ra, a->mat.density);
    double r = tm_dem_rayleigh_time(ra, a->mat.density, a->mat.youngs, a->mat.poisson);
    if (r < tr) tr = r;
    for (int j = 0; j < c->nspecies; j++) {
      const tm_dem_species_cfg *b = &c->sp[j];
      double rb = b->rmin, mb = mass_of(rb, b->mat.density);
      double ms = ma * mb / (ma + mb), rs = ra * rb / (ra + rb);
      double t = tm_dem_hertz_time(ms, rs, m->pair[i][j].ystar, v);
      if (t < tc) tc = t;
      t = tm_dem_damping_time(&m->pair[i][j], c->damping, ms, rs, v);
      if (t < td) td = t;
    }
    double t = tm_dem_hertz_time(ma, ra, m->wall[i].ystar, v);
    if (t < tc) tc = t;
    t = tm_dem_damping_time(&m->wall[i], c->damping, ma, ra, v);
    if (t < td) td = t;
  }
  c->t_contact = tc;
  c->t_rayleigh = tr;
  c->t_damp = td;
  c->dt_limit = tm_dem_dt_limit(tc, tr, td);
  c->dt_auto_value = tm_dem_auto_dt(tc, tr, td, c->dt_fraction, c->contact_steps);
  c->dt = c->dt_auto ? c->dt_auto_value : c->dt_user;
}

/* Length of the container wall below height h of the cross-section. */
static double wetted_perimeter(const tm_shape *sh, double h) {
  if (sh->kind == TM_SHAPE_CIRCLE) {
    double R = sh->radius, f = (h + R) / (2 * R);
    if (f <= 0) return 0;
    if (f >= 1) return 2 * M_PI * R;
    return 2 * R * acos(1 - 2 * f);
  }
  double p = 0;
  for (int k = 0; k < sh->n; k++) {
    tm_vec2 a = sh->v[k], b = sh->v[(k + 1) % sh->n];
    double l = hypot(b.x - a.x, b.y - a.y);
    if (a.y <= h && b.y <= h) p += l;
    else if ((a.y < h) != (b.y < h)) p += l * fabs(h - fmin(a.y, b.y)) / fabs(b.y - a.y);
  }
  return p;
}

/* Outlines through the cross-section routines of engine/geometry.c clip
 * against a straight surface into TM_POLY_MAX + 1 vertices; a non-convex
 * outline gains up to half its vertex count doing so. */
#define DEM_OUTLINE_MAX (2 * TM_POLY_MAX / 3)

/* container.shape "polygon": the vertices, re-centred on their centroid (the
 * rotation axis), as the cross-section and as a profile wall. */
/* The outline v[0..n) (counter-clockwise, m) as the cross-section and the
 * profile wall, re-centred on its centroid (the rotation axis). */
static void outline_from(const tm_vec2 *v, int n, int from_vertices, tm_dem_scene *c,
                         tm_errors *errs) {
  tm_vec2 g;
  double area = tm_polygon_area(v, n, &g);
  double xy[2 * TM_POLY_MAX];
  for (int k = 0; k < n; k++) xy[2 * k] = v[k].x - g.x, xy[2 * k + 1] = v[k].y - g.y;
  const char *why = "";
  int bad = area > 0 ? tm_dem_profile_set(&c->profile, xy, n, 1, &why) : 0;
  if (!(area > 0)) why = "the polygon is clockwise or has zero area (give it counter-clockwise)";
  if (bad >= 0) {
    char ptr[64];
    if (from_vertices) snprintf(ptr, sizeof ptr, "/container/vertices/%d", bad);
    else snprintf(ptr, sizeof ptr, "/container");
    tm_errors_add(errs, ptr, "vertex %d: %s", bad, why);
    return;
  }
  if (!(c->profile.clear > 0)) {
    tm_errors_add(errs, from_vertices ? "/container/vertices" : "/container",
                  "the centroid of the outline (the rotation axis) lies outside it or on it");
    return;
  }
  tm_shape *s = &c->cross;
  memset(s, 0, sizeof *s);
  s->kind = TM_SHAPE_POLYGON;
  s->n = n;
  s->area = area;
  s->xmin = s->ymin = INFINITY;
  s->xmax = s->ymax = -INFINITY;
  for (int k = 0; k < n; k++) {
    s->v[k].x = xy[2 * k], s->v[k].y = xy[2 * k + 1];
    s->radius = fmax(s->radius, hypot(xy[2 * k], xy[2 * k + 1]));
    s->xmin = fmin(s->xmin, xy[2 * k]), s->xmax = fmax(s->xmax, xy[2 * k]);
    s->ymin = fmin(s->ymin, xy[2 * k + 1]), s->ymax = fmax(s->ymax, xy[2 * k + 1]);
  }
  c->radius = s->radius;
}


static void read_outline(const cJSON *scene, tm_dem_scene *c, tm_errors *errs) {
  const cJSON *arr = tm_json_at(scene, "/container/vertices");
  int n = cJSON_IsArray(arr) ? cJSON_GetArraySize(arr) : 0;
  if (n < 3 || n > DEM_OUTLINE_MAX) {
    tm_errors_add(errs, "/container/vertices",
                  "a polygon container needs 3 to %d vertices [[x, y], ...] in m, "
                  "counter-clockwise (got %d)", DEM_OUTLINE_MAX, n);
    return;
  }
  if (tm_json_has(scene, "/container/radius") || tm_json_has(scene, "/container/sides"))
    tm_errors_add(errs, tm_json_has(scene, "/container/radius") ? "/container/radius"
                                                               : "/container/sides",
                  "a polygon container takes its size from vertices; remove this field");
  tm_vec2 v[TM_POLY_MAX];
  for (int k = 0; k < n; k++) {
    const cJSON *p = cJSON_GetArrayItem(arr, k);
    const cJSON *x = cJSON_GetArrayItem(p, 0), *y = cJSON_GetArrayItem(p, 1);
    if (!cJSON_IsArray(p) || cJSON_GetArraySize(p) != 2 || !cJSON_IsNumber(x) ||
        !cJSON_IsNumber(y) || !isfinite(x->valuedouble) || !isfinite(y->valuedouble)) {
      char ptr[64];
      snprintf(ptr, sizeof ptr, "/container/vertices/%d", k);
      tm_errors_add(errs, ptr, "must be a point [x, y] in m");
      return;
    }
    v[k].x = x->valuedouble, v[k].y = y->valuedouble;
  }
  outline_from(v, n, 1, c, errs);
}

/* Baffles on a cylinder, slab or regular polygon, or a bent star: the shared
 * outline generators of engine/geometry.c (the geometric engine's fields and
 * defaults), read as a polygon outline. */
static void read_generated(const cJSON *scene, int shape, tm_dem_scene *c, tm_errors *errs) {
  tm_vec2 v[TM_POLY_MAX];
  const char *why = "";
  int n = -1, bad = -1;
  double R = c->radius;
  if (shape == DEM_SHAPE_STAR) {
    double inner = num(scene, P_INNER, 0.5 * R, errs);
    long arms = (long)num(scene, P_ARMS, NAN, errs);
    double bend = num(scene, P_BEND, NAN, errs);
    n = tm_bent_star_outline((int)arms, R, inner, bend, v, DEM_OUTLINE_MAX, &why);
    if (n < 0) tm_errors_add(errs, "/container/bend", "%s", why);
  } else {
    tm_baffles b;
    memset(&b, 0, sizeof b);
    b.count = (int)num(scene, P_B_COUNT, 1, errs);
    b.depth = R * num(scene, P_B_DEPTH, NAN, errs);
    b.width = R * num(scene, P_B_WIDTH, NAN, errs);
    b.inward = choice(scene, P_B_DIR, errs) == 1;
    const cJSON *an = tm_json_at(scene, "/container/baffles/angles");
    if (cJSON_IsArray(an) && cJSON_GetArraySize(an) == b.count) {
      for (int k = 0; k < b.count; k++) b.angles_deg[k] = cJSON_GetArrayItem(an, k)->valuedouble;
      b.n_angles = b.count;
    } else if (an) {
      tm_errors_add(errs, "/container/baffles/angles", "must hold count (%d) angles in degrees",
                    b.count);
      return;
    }
    /* the profile wall takes at most DEM_OUTLINE_MAX vertices */
    b.circle_points = DEM_OUTLINE_MAX - 4 * b.count - 4;
    if (b.circle_points > 120) b.circle_points = 120;
    n = tm_baffle_outline(shape == TM_DEM_POLYGON ? c->sides : 0, R, &b, v, TM_POLY_MAX, &bad,
                          &why);
    if (n < 0) tm_errors_add(errs, "/container/baffles", "baffle %d %s", bad, why);
  }
  if (n < 0) return;
  if (n > DEM_OUTLINE_MAX) {
    tm_errors_add(errs, "/container", "the outline has %d vertices; at most %d", n,
                  DEM_OUTLINE_MAX);
    return;
  }
  outline_from(v, n, 0, c, errs);
}

static void read_species(const cJSON *scene, tm_dem_scene *c, tm_errors *errs) {
  const cJSON *arr = tm_json_at(scene, "/species");
  if (!cJSON_IsArray(arr) || cJSON_GetArraySize(arr) < 1) {
    tm_errors_add(errs, "/species",
                  "must be a list of 1 to %d species, each {name, radius or "
                  "radius_distribution, density, youngs_modulus, poisson, "
                  "friction, restitution or damping_kd, count or mass_fraction}",
                  TM_DEM_MAX_SPECIES);
    return;
  }
  int n = cJSON_GetArraySize(arr);
  if (n > TM_DEM_MAX_SPECIES) {
    tm_errors_add(errs, "/species", "at most %d species are supported, got %d",
                  TM_DEM_MAX_SPECIES, n);
    n = TM_DEM_MAX_SPECIES;
  }
  c->nspecies = n;
  int n_count = 0, n_mass = 0;
  double mass_sum = 0;
  for (int k = 0; k < n; k++) {
    tm_dem_species_cfg *s = &c->sp[k];
    char p[96], q[128];
    snprintf(p, sizeof p, "/species/%d", k);
    if (!cJSON_IsObject(tm_json_at(scene, p))) {
      tm_errors_add(errs, p, "must be an object describing one species");
      continue;
    }
#define F(name) (snprintf(q, sizeof q, "%s/%s", p, name), q)
    snprintf(s->name, sizeof s->name, "%s", tm_json_str(scene, F("name"), "", errs));
    if (!s->name[0]) snprintf(s->name, sizeof s->name, "species %d", k);
    int has_r = tm_json_has(scene, F("radius")), has_d = tm_json_has(scene, F("radius_distribution"));
    if (has_r == has_d)
      tm_errors_add(errs, has_r ? F("radius_distribution") : F("radius"),
                    "give exactly one of radius (m) or radius_distribution "
                    "{kind uniform|normal, min, max | mean, std}");
    s->dist = TM_DEM_RADIUS_FIXED;
    s->radius = num_k(scene, P_S_RADIUS, k, 1e-3, errs); /* 1e-3: a placeholder */
    s->rmin = s->rmax = s->radius;
    if (has_d) {
      int kind = tm_param_enum_at(scene, &dem_params[P_S_KIND], k, "uniform", errs);
      if (kind == 0) {
        s->dist = TM_DEM_RADIUS_UNIFORM;
        s->rmin = num_k(scene, P_S_MIN, k, 0.9e-3, errs);
        s->rmax = num_k(scene, P_S_MAX, k, 1.1e-3, errs);
        if (!(s->rmax > s->rmin))
          tm_errors_add(errs, F("radius_distribution/max"),
                        "must be larger than radius_distribution/min (%g m)", s->rmin);
        s->radius = 0.5 * (s->rmin + s->rmax);
      } else if (kind == 1) {
        s->dist = TM_DEM_RADIUS_NORMAL;
        s->radius = num_k(scene, P_S_MEAN, k, 1e-3, errs);
        s->rstd = num_k(scene, P_S_STD, k, 0.1e-3, errs);
        if (s->rstd > 0.25 * s->radius)
          tm_errors_add(errs, F("radius_distribution/std"),
                        "must be at most a quarter of the mean (%g m): the "
                        "distribution is truncated at mean +- 3 std and radii must stay positive",
                        0.25 * s->radius);
        s->rmin = s->radius - 3 * s->rstd;
        s->rmax = s->radius + 3 * s->rstd;
      }
    }
    tm_dem_material *m = &s->mat;
    m->density = num_k(scene, P_S_DENSITY, k, NAN, errs);
    m->youngs = num_k(scene, P_S_YOUNGS, k, NAN, errs);
    m->poisson = num_k(scene, P_S_POISSON, k, NAN, errs);
    m->friction = num_k(scene, P_S_FRICTION, k, NAN, errs);
    m->wall_friction = num_k(scene, P_S_WALL_FRICTION, k, m->friction, errs);
    m->restitution = num_k(scene, P_S_RESTITUTION, k, NAN, errs);
    s->has_kd = tm_json_has(scene, F("damping_kd"));
    m->kd = num_k(scene, P_S_KD, k, 0, errs);
    int has_c = tm_json_has(scene, F("count")), has_m = tm_json_has(scene, F("mass_fraction"));
    if (has_c == has_m)
      tm_errors_add(errs, has_c ? F("mass_fraction") : F("count"),
                    "give exactly one of count (particles) or mass_fraction (of the bed mass)");
    s->count = (long)num_k(scene, P_S_COUNT, k, 0, errs);
    s->mass_fraction = num_k(scene, P_S_MASS, k, 0, errs);
    n_count += has_c;
    n_mass += has_m;
    mass_sum += s->mass_fraction;
#undef F
  }
  c->by_count = n_count > 0;
  if (n_count && n_mass)
    tm_errors_add(errs, "/species",
                  "give every species a count, or every species a "
                  "mass_fraction (with fill), not a mix");
  if (!n_count && n_mass == n && fabs(mass_sum - 1) > 1e-6)
    tm_errors_add(errs, "/species",
                  "the mass_fraction values must sum to 1 (they sum to %.6g)", mass_sum);
}

tm_status tm_dem_scene_read(const cJSON *scene, tm_dem_scene *c, tm_errors *errs) {
  return tm_dem_scene_read_ex(scene, c, errs, NULL);
}

tm_status tm_dem_scene_read_ex(const cJSON *scene, tm_dem_scene *c, tm_errors *errs,
                               const char *const *extra_outputs) {
  size_t before = errs->count;
  memset(c, 0, sizeof *c);
  read_species(scene, c, errs);
  if (c->nspecies == 0) return TM_EINVAL;
  c->rmax_all = 0;
  c->rmin_all = INFINITY;
  for (int k = 0; k < c->nspecies; k++) {
    if (c->sp[k].rmax > c->rmax_all) c->rmax_all = c->sp[k].rmax;
    if (c->sp[k].rmin < c->rmin_all) c->rmin_all = c->sp[k].rmin;
  }
  double dmax = 2 * c->rmax_all;

  c->shape = choice(scene, P_SHAPE, errs);
  c->radius = num(scene, P_RADIUS, NAN, errs);
  c->sides = (int)num(scene, P_SIDES, NAN, errs);
  double ldef = c->shape == TM_DEM_SLAB ? 4 * dmax : 0.02;
  c->length = num(scene, P_LENGTH, ldef, errs);
  c->end_walls_rotate = choice(scene, P_ENDS, errs) != 1;
  if (c->shape == DEM_SHAPE_STAR || tm_json_has(scene, "/container/baffles")) {
    if (c->shape == TM_DEM_OUTLINE)
      tm_errors_add(errs, "/container/baffles",
                    "a polygon gives its whole outline; baffles go on a cylinder, slab or "
                    "regular_polygon");
    read_generated(scene, c->shape, c, errs);
    c->shape = TM_DEM_OUTLINE;
  } else if (c->shape == TM_DEM_OUTLINE)
    read_outline(scene, c, errs);
  else if (c->shape == TM_DEM_POLYGON)
    tm_shape_regular(&c->cross, c->sides, c->radius);
  else
    tm_shape_circle(&c->cross, c->radius);
  if (c->shape == TM_DEM_OUTLINE && c->cross.n < 3) return TM_EINVAL;
  if (c->length < 2.05 * c->rmax_all)
    tm_errors_add(errs, "/container/length",
                  "must be at least one particle diameter (%.4g m) plus clearance, got %g m",
                  2.05 * c->rmax_all, c->length);
  double inner = c->shape == TM_DEM_POLYGON ? c->radius * cos(M_PI / c->sides) : c->radius;
  if (c->shape == TM_DEM_OUTLINE)
    inner = 0.5 * fmin(c->cross.xmax - c->cross.xmin, c->cross.ymax - c->cross.ymin);
  if (inner < 3 * dmax)
    tm_errors_add(errs, "/container/radius",
                  "the container is too small for these particles: its inner "
                  "radius %.4g m must be at least 3 largest diameters (%.4g m)",
                  inner, 3 * dmax);

  int has_level = tm_json_has(scene, "/fill/level"), has_mf = tm_json_has(scene, "/fill/mass_fraction");
  if (has_level && has_mf)
    tm_errors_add(errs, "/fill", "give exactly one of level or mass_fraction");
  c->lattice = choice(scene, P_METHOD, errs) == 1;
  if (c->by_count) {
    if (has_level || has_mf)
      tm_errors_add(errs, has_level ? "/fill/level" : "/fill/mass_fraction",
                    "the species give particle counts, so the fill follows from "
                    "them (it is reported after settling); remove this field or "
                    "give each species a mass_fraction instead of a count");
    c->fill_kind = TM_DEM_FILL_NONE;
  } else if (has_mf) {
    c->fill_kind = TM_DEM_FILL_MASS;
    c->fill_value = num(scene, P_FILL_MASS, 0.3, errs);
  } else {
    c->fill_kind = TM_DEM_FILL_LEVEL;
    c->fill_value = num(scene, P_LEVEL, 0.3, errs);
  }

  c->ccw = choice(scene, P_DIRECTION, errs) == 1;
  c->rpm = num(scene, P_RPM, NAN, errs);
  c->revolutions = num(scene, P_REVS, NAN, errs);
  c->gravity = num(scene, P_GRAVITY, NAN, errs);

  const cJSON *dt = tm_json_at(scene, "/dem/dt");
  c->dt_auto = 1;
  if (dt) {
    if (cJSON_IsString(dt) && strcmp(dt->valuestring, "auto") == 0) {
      c->dt_auto = 1;
    } else if (cJSON_IsNumber(dt) && dt->valuedouble > 0) {
      c->dt_auto = 0;
      c->dt_user = dt->valuedouble;
    } else {
      tm_errors_add(errs, "/dem/dt", "must be \"auto\" or a time step in seconds (> 0)");
    }
  }
  c->dt_fraction = num(scene, P_DT_FRACTION, NAN, errs);
  c->contact_steps = num(scene, P_CONTACT_STEPS, NAN, errs);
  /* at most the largest diameter (a bound from the species, not the schema's) */
  c->skin = tm_param_num_at(scene, &dem_params[P_SKIN], -1, 0.5 * c->rmin_all, dmax, errs);
  c->damping = choice(scene, P_DAMPING, errs) == 1
                   ? TM_DEM_DAMP_PAPER
                   : TM_DEM_DAMP_CALIBRATED;
  double omega = 2 * M_PI * c->rpm / 60;
  double vdef = sqrt(2 * c->gravity * 2 * c->radius) + omega * c->radius;
  if (vdef < 0.05) vdef = 0.05;
  c->impact_speed = num(scene, P_IMPACT, vdef, errs);
  c->settle_max_time = num(scene, P_SETTLE_TIME, NAN, errs);
  c->settle_speed = num(scene, P_SETTLE_SPEED, NAN, errs);
  c->series_points = (int)num(scene, P_SERIES, NAN, errs);
  if (c->damping == TM_DEM_DAMP_CALIBRATED)
    for (int k = 0; k < c->nspecies; k++)
      if (c->sp[k].has_kd) {
        char p[64];
        snprintf(p, sizeof p, "/species/%d/damping_kd", k);
        tm_errors_add(errs, p,
                      "damping_kd belongs to dem.damping_model \"paper\"; the "
                      "calibrated model takes restitution");
      }
  if (c->damping == TM_DEM_DAMP_PAPER) {
    int nkd = 0;
    for (int k = 0; k < c->nspecies; k++) nkd += c->sp[k].has_kd;
    if (nkd && nkd != c->nspecies)
      tm_errors_add(errs, "/species",
                    "with the paper damping give damping_kd for every species, "
                    "or for none (kd is then set from restitution at dem.impact_speed)");
  }

  c->layout = choice(scene, P_LAYOUT, errs);
  dem_layout_check(c, errs);

  /* outputs */
  c->seed = tm_json_int_range(scene, "/seed", 1, 0, 4294967295L, errs);
  /* dem's outputs first, then the caller's own (accepted, not read here) */
  const char *names[64];
  int nn = 0;
  for (int i = 0; OUTPUTS[i]; i++) names[nn++] = OUTPUTS[i];
  for (int i = 0; extra_outputs && extra_outputs[i] && nn < 63; i++) names[nn++] = extra_outputs[i];
  names[nn] = NULL;
  bool want[64] = {false};
  if (tm_json_outputs(scene, names, want, errs)) {
    c->out_lacey = want[0], c->out_seg = want[1], c->out_repose = want[2];
    c->out_ke = want[3], c->out_snap = want[4], c->out_vtk = want[5];
    c->out_core = want[6], c->out_iface = want[7];
    /* mixing and segregation compare species */
    const cJSON *o, *outs = tm_json_at(scene, "/outputs");
    int k = 0;
    if (cJSON_IsArray(outs)) cJSON_ArrayForEach(o, outs) {
      char p[32];
      snprintf(p, sizeof p, "/outputs/%d", k++);
      if (c->nspecies < 2 && cJSON_IsString(o) &&
          (!strcmp(o->valuestring, OUTPUTS[0]) || !strcmp(o->valuestring, OUTPUTS[1])))
        tm_errors_add(errs, p, "\"%s\" needs at least two species", o->valuestring);
    }
  } else {
    c->out_ke = c->out_repose = 1;
    c->out_lacey = c->out_seg = c->nspecies >= 2;
  }
  c->pixels = (int)num(scene, P_PIXELS, NAN, errs);
  const cJSON *sr = tm_json_at(scene, "/snapshots/revolutions");
  if (cJSON_IsArray(sr)) {
    int k = 0;
    const cJSON *o;
    cJSON_ArrayForEach(o, sr) {
      char p[64];
      snprintf(p, sizeof p, "/snapshots/revolutions/%d", k);
      if (!cJSON_IsNumber(o) || o->valuedouble < 0 || o->valuedouble > c->revolutions + 1e-9) {
        tm_errors_add(errs, p, "must be a number of revolutions in [0, %g]", c->revolutions);
      } else if (c->nsnap < TM_DEM_MAX_SNAP) {
        c->snap_rev[c->nsnap++] = o->valuedouble;
      }
      k++;
    }
  } else if (sr) {
    tm_errors_add(errs, "/snapshots/revolutions", "must be a list of revolutions");
  } else {
    c->nsnap = 2;
    c->snap_rev[0] = 0;
    c->snap_rev[1] = c->revolutions;
  }

  /* particle count */
  if (c->by_count) {
    c->n = 0;
    for (int k = 0; k < c->nspecies; k++) c->n += c->sp[k].count;
  } else if (errs->count == before) {
    double level = c->fill_kind == TM_DEM_FILL_MASS ? tm_fill_level(&c->cross, c->fill_value)
                                                 : c->fill_value;
    double h = c->cross.ymin + level * (c->cross.ymax - c->cross.ymin);
    double area = tm_shape_area_below(&c->cross, M_PI / 2, h);
    double vbed = c->length * area;
    double inv_rho = 0, dvol = 0, num = 0;
    for (int k = 0; k < c->nspecies; k++) {
      inv_rho += c->sp[k].mass_fraction / c->sp[k].mat.density;
      double nk = c->sp[k].mass_fraction / (c->sp[k].mat.density * mean_volume(&c->sp[k]));
      num += nk;
      dvol += nk * 2 * c->sp[k].radius;
    }
    dvol /= num;
    /* walls loosen the packing within about a radius: discount a layer of
     * half a diameter on the end walls and on the wetted container wall.
     * The diameter is the number-weighted mean: the layer at a wall is one
     * particle thick and in a mixture mostly the numerous small ones, which
     * fill the gaps the large ones leave there (the mass-weighted mean made
     * the 3:1 beds of Figure 18 settle 0.04-0.12 below the level asked;
     * `dem_fill settle`, tests/bench/README.md). The bulk packing is the
     * mixture's (dem_bed_packing, fill.c). */
    double wet = wetted_perimeter(&c->cross, h);
    double phi = dem_bed_packing(c) * fmax(0.2, 1 - dvol / c->length) *
                 fmax(0.2, 1 - 0.5 * dvol * wet / fmax(area, 1e-300));
    double mtot = phi * vbed / inv_rho;
    c->n = 0;
    for (int k = 0; k < c->nspecies; k++) {
      tm_dem_species_cfg *s = &c->sp[k];
      s->count = lround(s->mass_fraction * mtot / (s->mat.density * mean_volume(s)));
      c->n += s->count;
    }
  }
  if (c->n > 50000000)
    tm_errors_add(errs, c->by_count ? "/species" : "/fill",
                  "%ld particles exceed the engine's limit of 5e7", c->n);
  if (errs->count > before) return TM_EINVAL;

  tm_dem_model m;
  memset(&m, 0, sizeof m);
  gcache gc = {0};
  model_coefs(c, &m, &gc);
  time_scales(c, &m);
  if (!c->dt_auto && c->dt_user > c->dt_limit)
    tm_errors_add(errs, "/dem/dt",
                  "%g s is above the stable limit %.4g s for these materials "
                  "(half of min(Hertz contact time %.4g s at %.3g m/s, Rayleigh "
                  "time %.4g s), and the damping bound %.4g s); use a step <= "
                  "%.4g s, or \"auto\" (%.4g s: %g steps per contact, at most %g "
                  "Rayleigh times)",
                  c->dt_user, c->dt_limit, c->t_contact, c->impact_speed,
                  c->t_rayleigh, c->t_damp, c->dt_limit, c->dt_auto_value,
                  c->contact_steps, c->dt_fraction);
  return errs->count > before ? TM_EINVAL : TM_OK;
}

void tm_dem_scene_model(const tm_dem_scene *c, tm_dem_model *m) {
  memset(m, 0, sizeof *m);
  gcache gc = {0};
  model_coefs(c, m, &gc);
  double R = c->radius, L = c->length, mg = 2 * c->rmax_all;
  int nw = 0;
  if (c->shape == TM_DEM_POLYGON) {
    for (int k = 0; k < c->cross.n; k++) {
      tm_vec2 a = c->cross.v[k], b = c->cross.v[(k + 1) % c->cross.n];
      double ex = b.x - a.x, ey = b.y - a.y, l = hypot(ex, ey);
      tm_dem_wall *w = &m->walls[nw++];
      w->kind = TM_DEM_WALL_PLANE;
      w->n[0] = -ey / l, w->n[1] = ex / l, w->n[2] = 0;
      w->d = w->n[0] * a.x + w->n[1] * a.y;
      w->rotates = 1;
    }
  } else if (c->shape == TM_DEM_OUTLINE) {
    m->profile = c->profile; /* rotates with the container */
  } else {
    tm_dem_wall *w = &m->walls[nw++];
    w->kind = TM_DEM_WALL_CYLINDER;
    w->radius = R;
    w->rotates = 1;
  }
  tm_dem_wall *e0 = &m->walls[nw++], *e1 = &m->walls[nw++];
  e0->kind = e1->kind = TM_DEM_WALL_PLANE;
  e0->n[2] = 1, e0->d = 0;
  e1->n[2] = -1, e1->d = -L;
  e0->rotates = e1->rotates = c->end_walls_rotate;
  m->nwalls = nw;
  m->gravity[1] = -c->gravity;
  m->dt = c->dt;
  m->skin = c->skin;
  m->lo[0] = m->lo[1] = -R - mg;
  m->hi[0] = m->hi[1] = R + mg;
  m->lo[2] = -mg;
  m->hi[2] = L + mg;
  double omega = 2 * M_PI * c->rpm / 60;
  m->v_bound = 4 * (c->impact_speed + omega * R) + 1.0;
}

tm_status tm_dem_scene_build(const tm_dem_scene *c, int nthreads, gsl_rng *rng,
                             tm_dem_model *m, tm_dem_system **out, tm_errors *errs) {
  tm_dem_scene_model(c, m);
  tm_dem_system *s = tm_dem_create((int)(c->n > 0 ? c->n : 1), nthreads);
  *out = s;
  if (!s) return TM_ENOMEM;
  tm_status r = tm_dem_scene_fill(c, s, rng, errs);
  if (r != TM_OK) return r;
  return tm_dem_forces(s, m);
}

tm_status tm_dem_scene_settle_step(const tm_dem_scene *c, tm_dem_system *s, tm_dem_model *m,
                                   tm_dem_settle *st, long max_particle_steps, char *why,
                                   size_t why_len) {
  if (st->done) return TM_OK;
  long max_steps = (long)ceil(c->settle_max_time / c->dt);
  if (st->chunk_left <= 0) {
    /* the speed is checked every 0.01 s of settling */
    st->chunk_left = (long)ceil(0.01 / c->dt);
    if (st->chunk_left > max_steps - st->steps) st->chunk_left = max_steps - st->steps;
  }
  long n = st->chunk_left, cap = max_particle_steps / (s->n > 0 ? s->n : 1);
  if (cap < 1) cap = 1;
  if (n > cap) n = cap;
  if (n > 0) {
    tm_status r = tm_dem_run(s, m, n, why, why_len);
    if (r != TM_OK) return r;
    st->steps += n;
    st->chunk_left -= n;
  }
  if (st->chunk_left > 0) return TM_OK;
  /* settled: rms speed below the threshold, after at least the free-fall
   * time across the container */
  double v2 = 0;
  for (int i = 0; i < s->n; i++) {
    const double *v = s->vm + 4 * i;
    v2 += v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  }
  double rms = s->n ? sqrt(v2 / s->n) : 0;
  double tmin = sqrt(2 * 2 * c->radius / (c->gravity > 0 ? c->gravity : 1));
  double t = st->steps * c->dt;
  st->settled = rms < c->settle_speed && t >= fmin(tmin, c->settle_max_time);
  if (st->settled || st->steps >= max_steps) {
    double h = tm_dem_scene_surface_height(c, s);
    double lv = isnan(h) ? 0 : (h - c->cross.ymin) / (c->cross.ymax - c->cross.ymin);
    if (lv < 0) lv = 0;
    if (lv > 1) lv = 1;
    st->fill_level = lv;
    st->fill_mass = tm_fill_mass_fraction(&c->cross, lv);
    st->done = 1;
  }
  return TM_OK;
}

/* ---- engine ops ------------------------------------------------------------ */

/* A unit of work (one call of step) runs at most this many particle-steps,
 * so that cancellation is seen within a fraction of a second at any size
 * (about 0.1-0.4 s at 5e6-2e7 particle-steps per second). */
#define DEM_UNIT_PARTICLE_STEPS 2000000L

typedef struct {
  tm_dem_scene c;
  tm_dem_model m;
  tm_dem_system *s;
  gsl_rng *rng;
  int phase;              /* 0 settling, 1 turning, 2 done */
  double omega;           /* signed, rad/s */
  long rot_total, rot_done, settle_steps;
  long obs_every;
  int obs_due, snap_next, snap_due[TM_DEM_MAX_SNAP];
  tm_dem_settle settle;
  tm_dem_observer *obs;   /* the series and snapshots (shared with the hybrid) */
  double step_wall;       /* seconds spent in the step kernels */
  long particle_steps;
  double rot_wall;        /* of which while turning */
  double rot_cpu;         /* process CPU seconds while turning */
  long rot_particle_steps;
  long resumed_at;        /* steps done when restored from a checkpoint (cost) */
} dem_state;

static cJSON *describe(void) {
  cJSON *d = cJSON_CreateObject();
  cJSON_AddStringToObject(d, "schema", "engines/dem.schema.json");
  cJSON *o = cJSON_AddArrayToObject(d, "outputs");
  for (int i = 0; OUTPUTS[i]; i++) cJSON_AddItemToArray(o, cJSON_CreateString(OUTPUTS[i]));
  cJSON *s = cJSON_AddArrayToObject(d, "containers");
  for (int i = 0; SHAPES[i]; i++) cJSON_AddItemToArray(s, cJSON_CreateString(SHAPES[i]));
  cJSON_AddStringToObject(d, "contact",
                          "Hertz normal + damping (calibrated alpha^1/4 or paper kd*vn*alpha), "
                          "Mindlin tangential spring with Coulomb cap");
  cJSON_AddNumberToObject(d, "max_species", TM_DEM_MAX_SPECIES);
  /* What tests/conformance holds the engine to (tests/validation/dem/test_threads.c). */
  cJSON *pr = cJSON_AddObjectToObject(d, "promises");
  cJSON_AddBoolToObject(pr, "deterministic", 1);
  cJSON_AddBoolToObject(pr, "thread_count_invariant", 1);
  const char *tdep[] = {"/summary/memory_bytes_per_particle"}; /* per-thread buffers */
  cJSON_AddItemToObject(pr, "thread_dependent", cJSON_CreateStringArray(tdep, 1));
  return d;
}

static tm_status validate(const cJSON *scene, tm_errors *errs) {
  tm_dem_scene *c = malloc(sizeof *c);
  if (!c) return TM_ENOMEM;
  tm_status st = tm_dem_scene_read(scene, c, errs);
  /* a bed the fill cannot place is an invalid scene: refuse it now (422),
   * not when its run starts */
  if (st == TM_OK) st = tm_dem_scene_fits(c, errs);
  free(c);
  return st;
}

/* Bytes per particle of the system as measured (973 for a dense fcc bed with
 * its two pair lists and the subset bookkeeping, tests/validation/dem/test_engine.c),
 * rounded up. */
#define DEM_BYTES_PER_PARTICLE 1000.0

static tm_status estimate(const cJSON *scene, tm_estimate *est) {
  tm_dem_scene *c = malloc(sizeof *c);
  if (!c) return TM_ENOMEM;
  tm_errors e = {0};
  tm_status st = tm_dem_scene_read(scene, c, &e);
  tm_errors_free(&e);
  if (st == TM_OK) {
    double turn = c->revolutions * 60 / c->rpm / c->dt;
    double settle = c->settle_max_time / c->dt;
    est->elements = (double)c->n;
    est->steps = turn + settle;
    est->bytes = DEM_BYTES_PER_PARTICLE * (double)c->n + 1e6;
    est->seconds = (double)c->n * est->steps / 5e6;
    snprintf(est->driver, sizeof est->driver, "%s",
             c->by_count ? "/species" : "/fill/level");
  }
  free(c);
  return st;
}

static void destroy(void *p) {
  dem_state *st = p;
  if (!st) return;
  tm_dem_destroy(st->s);
  if (st->rng) gsl_rng_free(st->rng);
  tm_dem_observer_destroy(st->obs);
  free(st);
}

static double obs_ke(void *p) {
  dem_state *st = p;
  double ke;
  tm_dem_energy(st->s, &st->m, &ke, NULL, NULL);
  return ke;
}

static tm_status init(const cJSON *scene, void **out, tm_errors *errs) {
  dem_state *st = calloc(1, sizeof *st);
  *out = st;
  if (!st) return TM_ENOMEM;
  tm_status r = tm_dem_scene_read(scene, &st->c, errs);
  if (r != TM_OK) return r;
  st->rng = gsl_rng_alloc(gsl_rng_mt19937);
  if (!st->rng) return TM_ENOMEM;
  gsl_rng_set(st->rng, (unsigned long)st->c.seed);
  r = tm_dem_scene_build(&st->c, 0, st->rng, &st->m, &st->s, errs);
  if (r != TM_OK) return r;
  st->omega = (st->c.ccw ? 1 : -1) * 2 * M_PI * st->c.rpm / 60;
  st->rot_total = (long)ceil(st->c.revolutions * 60 / st->c.rpm / st->c.dt);
  if (st->rot_total < 1) st->rot_total = 1;
  st->obs_every = st->rot_total / st->c.series_points;
  if (st->obs_every < 1) st->obs_every = 1;
  tm_dem_observer_hooks h = {.kinetic_energy = obs_ke};
  st->obs = tm_dem_observer_create(&st->c, "dem", &h);
  if (!st->obs) return TM_ENOMEM;
  return TM_OK;
}

static long snap_step(const dem_state *st, int k) {
  return lround(st->c.snap_rev[k] / st->c.revolutions * (double)st->rot_total);
}

static tm_status run_steps(dem_state *st, long n, tm_errors *errs) {
  char why[320] = "";
  double t0 = tm_clock_wall(), c0 = tm_clock_cpu();
  tm_status r = tm_dem_run(st->s, &st->m, n, why, sizeof why);
  double w = tm_clock_wall() - t0;
  if (st->phase == 1) st->rot_cpu += tm_clock_cpu() - c0;
  st->step_wall += w;
  st->particle_steps += n * (long)st->s->n;
  if (st->phase == 1) {
    st->rot_wall += w;
    st->rot_particle_steps += n * (long)st->s->n;
  }
  if (r != TM_OK) {
    tm_errors_add(errs, "", "%s", why[0] ? why : tm_status_message(r));
    return r;
  }
  return TM_OK;
}

/* initial.layout on the settled bed: the shared recolouring on the bed in
 * id order (as the hybrid keeps it), written back to the system's slots. */
static tm_status apply_layout(dem_state *st) {
  tm_dem_system *s = st->s;
  dem_sync(s);
  size_t n = (size_t)(s->n > 0 ? s->n : 1);
  double *xr = malloc(sizeof(double) * 4 * n);
  int32_t *sp = malloc(sizeof(int32_t) * n);
  tm_status r = xr && sp ? TM_OK : TM_ENOMEM;
  if (r == TM_OK) {
    for (int k = 0; k < s->n; k++) {
      memcpy(xr + 4 * (size_t)s->tag[k], s->xr + 4 * (size_t)k, 4 * sizeof(double));
      sp[s->tag[k]] = s->species[k];
    }
    r = tm_dem_scene_layout(&st->c, s->n, xr, sp);
    for (int k = 0; r == TM_OK && k < s->n; k++) s->species[k] = sp[s->tag[k]];
  }
  free(xr);
  free(sp);
  return r;
}

static tm_status step(void *p, double *progress, bool *done, tm_errors *errs) {
  dem_state *st = p;
  const tm_dem_scene *c = &st->c;
  if (st->phase == 0) {
    char why[320] = "";
    long before = st->settle.steps;
    double t0 = tm_clock_wall();
    tm_status r = tm_dem_scene_settle_step(c, st->s, &st->m, &st->settle,
                                           DEM_UNIT_PARTICLE_STEPS, why, sizeof why);
    st->step_wall += tm_clock_wall() - t0;
    st->particle_steps += (st->settle.steps - before) * (long)st->s->n;
    if (r != TM_OK) {
      tm_errors_add(errs, "", "%s", why[0] ? why : tm_status_message(r));
      return r;
    }
    st->settle_steps = st->settle.steps;
    if (st->settle.done) {
      if (c->layout != TM_DEM_LAYOUT_MIXED) {
        r = apply_layout(st);
        if (r != TM_OK) return r;
      }
      st->phase = 1;
      st->m.omega = st->omega;
      st->obs_due = 1;
      for (int k = 0; k < c->nsnap; k++)
        if (snap_step(st, k) <= 0) st->snap_due[k] = 1;
    }
    double t = st->settle_steps * c->dt;
    *progress = 0.1 * fmin(1.0, t / fmax(c->settle_max_time, 1e-30));
    return TM_OK;
  }
  /* next event: an observation point or a snapshot */
  long next = (st->rot_done / st->obs_every + 1) * st->obs_every;
  if (next > st->rot_total) next = st->rot_total;
  for (int k = 0; k < c->nsnap; k++) {
    long q = snap_step(st, k);
    if (q > st->rot_done && q < next) next = q;
  }
  long unit = DEM_UNIT_PARTICLE_STEPS / (st->s->n > 0 ? st->s->n : 1);
  if (unit < 1) unit = 1;
  if (next - st->rot_done > unit) next = st->rot_done + unit; /* cancellation */
  long n = next - st->rot_done;
  if (n > 0) {
    tm_status r = run_steps(st, n, errs);
    if (r != TM_OK) return r;
    st->rot_done = next;
  }
  if (st->rot_done % st->obs_every == 0 || st->rot_done == st->rot_total) st->obs_due = 1;
  for (int k = 0; k < c->nsnap; k++)
    if (snap_step(st, k) == st->rot_done || (st->rot_done == st->rot_total && snap_step(st, k) >= st->rot_total))
      st->snap_due[k] = 1;
  *progress = 0.1 + 0.9 * (double)st->rot_done / (double)st->rot_total;
  if (st->rot_done >= st->rot_total) {
    st->phase = 2;
    *done = true;
  }
  return TM_OK;
}

static double revs(const dem_state *st) {
  return st->c.revolutions * (double)st->rot_done / (double)st->rot_total;
}

/* The bed as the observer sees it (the system's arrays, after a sync). */
static tm_dem_bed bed_of(dem_state *st) {
  tm_dem_system *s = st->s;
  dem_sync(s);
  tm_dem_bed b = {.n = s->n, .xr = s->xr, .species = s->species, .id = s->tag, .v = s->vm,
                  .angle = st->m.angle, .revolutions = revs(st),
                  .fill_mass = st->settle.fill_mass};
  return b;
}

static tm_status observe(void *p, tm_result *res) {
  dem_state *st = p;
  const tm_dem_scene *c = &st->c;
  if (st->obs_due) {
    st->obs_due = 0;
    tm_dem_bed b = bed_of(st);
    tm_status r = tm_dem_observer_sample(st->obs, &b, st, res);
    if (r != TM_OK) return r;
  }
  for (int k = 0; k < c->nsnap; k++) {
    if (!st->snap_due[k]) continue;
    st->snap_due[k] = 0;
    tm_dem_bed b = bed_of(st);
    tm_dem_observer_snapshot(st->obs, &b, k, res);
  }
  return TM_OK;
}

/* Restitution error of a head-on impact between two species-0 spheres at the
 * run's dt and impact speed, against the exact dimensionless calibration. */
static void dt_error(const dem_state *st, double *err, double *e_target) {
  const tm_dem_scene *c = &st->c;
  const tm_dem_species_cfg *sp = &c->sp[0];
  tm_dem_model m = st->m;
  m.nwalls = 0;
  m.gravity[0] = m.gravity[1] = m.gravity[2] = 0;
  m.omega = 0;
  m.v_bound = 0;
  double a = sp->radius, v = c->impact_speed;
  for (int k = 0; k < 3; k++) m.lo[k] = -4 * a, m.hi[k] = 4 * a;
  tm_dem_system *s = tm_dem_create(2, 1);
  *err = NAN;
  *e_target = NAN;
  if (!s) return;
  double gap = 2 * v * m.dt;
  tm_dem_add(s, -a - gap, 0, 0, a, sp->mat.density, 0);
  tm_dem_add(s, a + gap, 0, 0, a, sp->mat.density, 0);
  tm_dem_set_velocity(s, 0, 0.5 * v, 0, 0);
  tm_dem_set_velocity(s, 1, -0.5 * v, 0, 0);
  char why[64];
  int touched = 0;
  for (long k = 0; k < 1000000; k++) {
    if (tm_dem_run(s, &m, 1, why, sizeof why) != TM_OK) break;
    int i0 = s->tag[0] == 0 ? 0 : 1, i1 = 1 - i0;
    double al = 2 * a - (s->xr[4 * i1] - s->xr[4 * i0]);
    if (al > 0) touched = 1;
    if (touched && al <= 0) {
      double e = (s->vm[4 * i1] - s->vm[4 * i0]) / v;
      const tm_dem_contact_coef *k0 = &m.pair[0][0];
      double et = k0->e;
      if (c->damping == TM_DEM_DAMP_PAPER) {
        double ms = 0.5 * mass_of(a, sp->mat.density), rs = 0.5 * a;
        double kn = 4.0 / 3.0 * k0->ystar * sqrt(rs);
        double a0 = pow(ms * v * v / kn, 0.4);
        et = tm_dem_restitution_dimless(TM_DEM_DAMP_PAPER, k0->damp * a0 * a0 / (ms * v), NULL);
      }
      *err = fabs(e - et);
      *e_target = et;
      break;
    }
  }
  tm_dem_destroy(s);
}

static tm_status finish(void *p, tm_result *res, tm_errors *errs) {
  (void)errs;
  dem_state *st = p;
  const tm_dem_scene *c = &st->c;
  cJSON *doc = res->doc;
  tm_json_set_num(doc, "fill.level", st->settle.fill_level);
  tm_json_set_num(doc, "fill.mass_fraction", st->settle.fill_mass);
  cJSON *fill = tm_json_obj(doc, "fill");
  cJSON_AddBoolToObject(fill, "settled", st->settle.settled);
  tm_json_set_num(doc, "fill.settle_seconds", st->settle_steps * c->dt);
  cJSON *sm = tm_json_obj(doc, "summary");
  double ke;
  tm_dem_energy(st->s, &st->m, &ke, NULL, NULL);
  tm_dem_observer_summary(st->obs, sm);
  tm_json_set_num(sm, "dt", c->dt);
  tm_json_set_num(sm, "dt_auto", c->dt_auto_value);
  tm_json_set_num(sm, "dt_limit", c->dt_limit);
  tm_json_set_num(sm, "t_contact", c->t_contact);
  tm_json_set_num(sm, "t_rayleigh", c->t_rayleigh);
  if (isfinite(c->t_damp)) tm_json_set_num(sm, "t_damping", c->t_damp);
  tm_json_set_num(sm, "impact_speed", c->impact_speed);
  tm_json_set_num(sm, "particles", (double)st->s->n);
  tm_json_set_num(sm, "kinetic_energy_final", ke);
  tm_json_set_num(sm, "neighbor_rebuilds", (double)st->s->rebuilds);
  {
    /* neighbour pairs and touching pairs per particle (the step's cost) */
    const tm_dem_system *S = st->s;
    long pairs = tm_dem_pairs(S), touch = tm_dem_contacts(S);
    tm_json_set_num(sm, "pairs_per_particle", S->n ? (double)pairs / S->n : 0);
    tm_json_set_num(sm, "contacts_per_particle", S->n ? 2.0 * touch / S->n : 0);
  }
  cJSON_AddStringToObject(sm, "damping_model",
                          c->damping == TM_DEM_DAMP_PAPER ? "paper" : "calibrated");
  cJSON *spa = cJSON_AddArrayToObject(sm, "species");
  for (int k = 0; k < c->nspecies; k++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "name", c->sp[k].name);
    cJSON_AddNumberToObject(o, "count", (double)c->sp[k].count);
    cJSON_AddNumberToObject(o, c->damping == TM_DEM_DAMP_PAPER ? "damping_kd" : "damping_gamma",
                            st->m.pair[k][k].damp);
    cJSON_AddItemToArray(spa, o);
  }
  cJSON *cost = tm_json_obj(doc, "cost");
  long steps = st->settle_steps + st->rot_done;
  tm_json_set_num(cost, "particles", (double)st->s->n);
  /* Per-thread buffers make it depend on the thread count: cost, not summary. */
  tm_json_set_num(cost, "memory_bytes_per_particle", tm_dem_bytes_per_particle(st->s));
  tm_json_set_num(cost, "steps", (double)steps);
  /* of which this attempt ran steps - resumed_at (a checkpoint's resume) */
  if (st->resumed_at > 0) tm_json_set_num(cost, "resumed_at_steps", (double)st->resumed_at);
  tm_json_set_num(cost, "step_seconds", st->step_wall);
  tm_json_set_num(cost, "particle_steps_per_second",
                  st->step_wall > 0 ? (double)st->particle_steps / st->step_wall : 0);
  tm_json_set_num(cost, "rotation_steps", (double)st->rot_done);
  tm_json_set_num(cost, "rotation_seconds", st->rot_wall);
  tm_json_set_num(cost, "rotation_cpu_seconds", st->rot_cpu);
  tm_json_set_num(cost, "rotation_particle_steps_per_second",
                  st->rot_wall > 0 ? (double)st->rot_particle_steps / st->rot_wall : 0);
  double err, et;
  dt_error(st, &err, &et);
  if (isfinite(err)) {
    tm_json_set_num(doc, "error.estimate", err);
    cJSON *eo = tm_json_obj(doc, "error");
    cJSON_AddStringToObject(eo, "method",
                            "absolute restitution error of a head-on impact of two "
                            "species-0 spheres at the run's dt and impact speed, "
                            "against the exact calibration of the contact law");
    tm_json_set_num(eo, "restitution_target", et);
  }
  tm_dem_observer_mark(st->obs, res);
  return TM_OK;
}

/* Checkpoints: the fields of the state that change while running (init
 * rebuilds the rest from the scene), the generator, then the system
 * (engine/dem/checkpoint.c). A field added to dem_state that a step
 * changes belongs in this list. The measures of the last observation
 * (lacey, seg, repose, ke) are not saved: every run ends with an
 * observation after its last checkpoint, which sets them again. */
#define DEM_CKPT_FIELDS(X)                                                                    \
  X(m) X(phase) X(rot_done) X(settle_steps) X(obs_due) X(snap_next) X(snap_due) X(settle)    \
  X(step_wall) X(particle_steps) X(rot_wall) X(rot_cpu) X(rot_particle_steps)

static tm_status save(const void *p, unsigned char **data, size_t *len) {
  const dem_state *st = p;
  /* The shared observer's running state for core and interface_angle
   * (first-sample neighbours, tracer) is not saved yet: such a run takes
   * no checkpoint and starts over after a restart, which stays correct. */
  if (st->c.out_core || st->c.out_iface) return TM_EINVAL;
  tm_ckw w = {0};
#define DEM_PUT(f) TM_CKW(&w, st->f);
  DEM_CKPT_FIELDS(DEM_PUT)
#undef DEM_PUT
  tm_status r = dem_ckpt_save_rng(st->rng, &w);
  if (r == TM_OK) r = dem_ckpt_save_system(st->s, &w);
  if (r != TM_OK || w.failed) {
    free(w.p);
    return r != TM_OK ? r : TM_ENOMEM;
  }
  *data = w.p;
  *len = w.len;
  return TM_OK;
}

static tm_status restore(void *p, const unsigned char *data, size_t len) {
  dem_state *st = p;
  dem_state *tmp = malloc(sizeof *tmp);
  size_t rs = gsl_rng_size(st->rng);
  void *rb = malloc(rs);
  tm_status res = rb && tmp ? TM_EINVAL : TM_ENOMEM;
  if (res == TM_EINVAL) {
    *tmp = *st;
    tm_ckr r = {data, len, 0, false};
#define DEM_GET(f) TM_CKR(&r, tmp->f);
    DEM_CKPT_FIELDS(DEM_GET)
#undef DEM_GET
    /* the system comes last and is checked whole before it is written */
    if (!r.bad && dem_ckpt_read_rng(st->rng, &r, rb, rs) == rs)
      res = dem_ckpt_restore_system(st->s, &r);
    if (res == TM_OK) {
      memcpy(gsl_rng_state(st->rng), rb, rs);
      *st = *tmp;
      st->resumed_at = st->settle_steps + st->rot_done;
    }
  }
  free(rb);
  free(tmp);
  return res;
}

const tm_engine_ops tm_engine_dem = {
    .name = "dem",
    .title = "soft-sphere particle dynamics (Hertz-Mindlin, rotating drums, prisms, slabs)",
    .describe = describe,
    .validate = validate,
    .estimate = estimate,
    .init = init,
    .step = step,
    .observe = observe,
    .finish = finish,
    .destroy = destroy,
    .save = save,
    .restore = restore,
};
