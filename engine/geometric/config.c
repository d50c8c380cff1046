/* Reading a geometric scene into a geo_config: defaults from
 * schema/engines/geometric.schema.json, one error per invalid field (JSON
 * pointer + what would be accepted), and the cross-field rules a schema cannot
 * state (static < dynamic angle, convexity naming the vertex, exactly one fill
 * form). Robust against any input, schema-checked or not. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "geo.h"
#include "param.h"
#include "tumbler/json.h"

const char *const geo_shape_names[] = {"circle", "regular_polygon", "polygon", "bent_star",
                                       NULL};
static const char *const baffle_dirs[] = {"out", "in", NULL};
static const char *const dirs[] = {"cw", "ccw", NULL};
static const char *const layouts[] = {"side_by_side", "top_bottom", "region", NULL};

/* Every scalar field the engine reads, written once (engine/param.h): the
 * reader below reads through these rows, geo_describe reports from them,
 * and tests/conformance/test_params.c checks each against
 * schema/engines/geometric.schema.json (and the scene schema it refers to).
 * A NAN default is derived by the reader (inner_radius half the radius,
 * pixels the cells) or means "absent" (sides, baffle count, mass_fraction,
 * rpm, delta, particle_diameter). */
#define NUM TM_PARAM_NUM_ROW
#define INT TM_PARAM_INT_ROW
#define ENUM TM_PARAM_ENUM_ROW
/* read only for these shapes (param.h's `when`) */
#define POLY "{\"container\": {\"shape\": \"regular_polygon\"}}"
#define STAR "{\"container\": {\"shape\": \"bent_star\"}}"
#define LACEY "{\"outputs\": [\"lacey\"]}"
const tm_param geo_params[GEO_P_COUNT] = {
    [GEO_P_SHAPE] = ENUM("/container/shape", geo_shape_names, "circle"),
    [GEO_P_RADIUS] = NUM("/container/radius", 0.1, 0, true, 1e4, false, "m"),
    [GEO_P_SIDES] = TM_PARAM_INT_ROW_IF("/container/sides", NAN, 3, 12, POLY),
    [GEO_P_INNER] = TM_PARAM_NUM_ROW_IF("/container/inner_radius", NAN, 0, true, 1e4, false, "m", STAR),
    [GEO_P_ARMS] = TM_PARAM_INT_ROW_IF("/container/arms", 5, 3, 12, STAR),
    [GEO_P_BEND] = TM_PARAM_NUM_ROW_IF("/container/bend", 0, -180, false, 180, false, "deg", STAR),
    [GEO_P_B_COUNT] = INT("/container/baffles/count", NAN, 1, TM_BAFFLES_MAX),
    [GEO_P_B_DEPTH] = NUM("/container/baffles/depth", 0.2, 0, true, 1, false, ""),
    [GEO_P_B_WIDTH] = NUM("/container/baffles/width", 0.15, 0, true, 1, false, ""),
    [GEO_P_B_DIR] = ENUM("/container/baffles/direction", baffle_dirs, "out"),
    [GEO_P_LEVEL] = NUM("/fill/level", 0.25, 0, true, 1, false, ""),
    [GEO_P_MASS] = NUM("/fill/mass_fraction", NAN, 0, true, 1, false, ""),
    [GEO_P_DIRECTION] = ENUM("/rotation/direction", dirs, "cw"),
    [GEO_P_REVS] = NUM("/rotation/revolutions", 10, 0, true, 1e5, false, ""),
    [GEO_P_RPM] = NUM("/rotation/rpm", NAN, 0, true, 1e4, false, "1/min"),
    [GEO_P_THETA_D] = NUM("/material/dynamic_angle", 60, 0, true, 90, true, "deg"),
    [GEO_P_THETA_S] = NUM("/material/static_angle", 52, 0, false, 90, true, "deg"),
    [GEO_P_DELTA] = NUM("/material/delta", NAN, 0, true, 60, false, "deg"),
    [GEO_P_SPREAD] = NUM("/material/delta_spread", 0, 0, false, 30, false, "deg"),
    [GEO_P_BL_DEPTH] = NUM("/boundary_layer/depth", 0, 0, false, 1e4, false, ""),
    [GEO_P_BL_DIAM] = NUM("/boundary_layer/particle_diameter", NAN, 0, true, 1, false, "m"),
    [GEO_P_LAYOUT] = ENUM("/initial/layout", layouts, "side_by_side"),
    [GEO_P_CELLS] = INT("/resolution/cells", 256, 4, 65536),
    [GEO_P_PIXELS] = INT("/snapshots/pixels", NAN, 16, 4096),
    [GEO_P_LACEY_CELL] = TM_PARAM_NUM_ROW_IF("/lacey/cell", NAN, 0, true, 1e4, false, "m", LACEY),
    [GEO_P_LACEY_PPC] = TM_PARAM_NUM_ROW_IF("/lacey/particles_per_cell", NAN, 1, false, 1e9, false, "", LACEY),
};
#undef POLY
#undef STAR
#undef LACEY
const int geo_param_count = GEO_P_COUNT;
const tm_param_set geo_param_set = {"geometric", geo_params, GEO_P_COUNT, NULL, NULL};
#undef NUM
#undef INT
#undef ENUM

static double num(const cJSON *sc, int id, double derived, tm_errors *errs) {
  return tm_param_num(sc, &geo_params[id], derived, errs);
}
static int choice(const cJSON *sc, int id, tm_errors *errs) {
  return tm_param_enum(sc, &geo_params[id], errs);
}

static const char *const k_top[] = {"engine", "label", "seed", "outputs", "sweep",
                                    "container", "fill", "rotation", "material",
                                    "boundary_layer", "initial", "resolution",
                                    "snapshots", "lacey", NULL};
static const char *const k_container[] = {"shape", "radius", "sides", "vertices", "baffles",
                                          "arms", "inner_radius", "bend", NULL};
static const char *const k_baffles[] = {"count", "depth", "width", "direction", "angles", NULL};
static const char *const k_fill[] = {"level", "mass_fraction", NULL};
static const char *const k_rotation[] = {"direction", "revolutions", "rpm", NULL};
static const char *const k_material[] = {"dynamic_angle", "static_angle", "delta",
                                         "delta_spread", NULL};
static const char *const k_bl[] = {"depth", "particle_diameter", NULL};
static const char *const k_initial[] = {"layout", "region", NULL};
static const char *const k_resolution[] = {"cells", NULL};
static const char *const k_snapshots[] = {"revolutions", "pixels", NULL};
static const char *const k_lacey[] = {"cell", "particles_per_cell", NULL};
const char *const geo_output_names[] = {"interface", "efficiency", "core",
                                        "snapshots", "wedges", "voids", "lacey", NULL};

/* Refuses members not in `allowed` (a misspelt field must not be ignored). */
static void check_keys(const cJSON *obj, const char *ptr,
                       const char *const *allowed, tm_errors *errs) {
  if (!obj) return;
  if (!cJSON_IsObject(obj)) {
    tm_errors_add(errs, ptr, "must be an object");
    return;
  }
  const cJSON *m;
  cJSON_ArrayForEach(m, obj) {
    bool ok = false;
    for (int i = 0; allowed[i]; i++)
      if (m->string && strcmp(m->string, allowed[i]) == 0) ok = true;
    if (!ok) {
      char list[320] = "";
      size_t k = 0;
      for (int i = 0; allowed[i] && k < sizeof list - 1; i++)
        k += (size_t)snprintf(list + k, sizeof list - k, "%s%s", i ? ", " : "",
                              allowed[i]);
      char p[128];
      snprintf(p, sizeof p, "%s/%.60s", ptr, m->string ? m->string : "");
      tm_errors_add(errs, p, "unknown field; %s accepts: %s", *ptr ? ptr : "the scene", list);
    }
  }
}

/* Reads [[x, y], ...] into v (at most cap); returns the count or -1 after
 * adding an error. */
static int read_points(const cJSON *scene, const char *ptr, tm_vec2 *v, int cap,
                       tm_errors *errs) {
  const cJSON *a = tm_json_at(scene, ptr);
  if (!cJSON_IsArray(a)) {
    tm_errors_add(errs, ptr, "must be an array of [x, y] points in metres (3 to %d)", cap);
    return -1;
  }
  int n = cJSON_GetArraySize(a);
  if (n < 3 || n > cap) {
    tm_errors_add(errs, ptr, "has %d points; must have 3 to %d [x, y] points", n, cap);
    return -1;
  }
  int i = 0;
  const cJSON *pt;
  cJSON_ArrayForEach(pt, a) {
    const cJSON *x = cJSON_GetArrayItem(pt, 0), *y = cJSON_GetArrayItem(pt, 1);
    if (!cJSON_IsArray(pt) || cJSON_GetArraySize(pt) != 2 || !cJSON_IsNumber(x) ||
        !cJSON_IsNumber(y) || !isfinite(x->valuedouble) || !isfinite(y->valuedouble)) {
      char p[128];
      snprintf(p, sizeof p, "%s/%d", ptr, i);
      tm_errors_add(errs, p, "must be a point [x, y] of two finite numbers (metres)");
      return -1;
    }
    v[i].x = x->valuedouble;
    v[i].y = y->valuedouble;
    i++;
  }
  return n;
}

/* A simple (not self-intersecting) polygon of non-zero area, either sense;
 * returns the vertex at fault or -1. */
static int simple_polygon_check(const tm_vec2 *v, int n, const char **why) {
  for (int i = 0; i < n; i++) {
    const tm_vec2 p = v[i], q = v[(i + 1) % n];
    if (p.x == q.x && p.y == q.y) {
      *why = "repeats the previous vertex";
      return (i + 1) % n;
    }
  }
  for (int i = 0; i < n; i++)
    for (int j = i + 2; j < n; j++) {
      if (i == 0 && j == n - 1) continue;
      tm_vec2 a = v[i], b = v[(i + 1) % n], c = v[j], d = v[(j + 1) % n];
      double d1 = (d.x - c.x) * (a.y - c.y) - (d.y - c.y) * (a.x - c.x);
      double d2 = (d.x - c.x) * (b.y - c.y) - (d.y - c.y) * (b.x - c.x);
      double d3 = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
      double d4 = (b.x - a.x) * (d.y - a.y) - (b.y - a.y) * (d.x - a.x);
      if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) &&
          ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) {
        *why = "its edge crosses another edge (self-intersecting polygon)";
        return j;
      }
    }
  if (tm_polygon_area(v, n, NULL) == 0) {
    *why = "the polygon has zero area";
    return 0;
  }
  return -1;
}

/* The region must hold part of the bed, not none or all of it: checked on a
 * lattice of up to 256 x 256 samples of the resting bed (the run re-checks on
 * its own grid). */
static void region_covers_bed(const geo_config *cfg, tm_errors *errs) {
  const tm_shape *s = &cfg->shape;
  int K = cfg->cells < 256 ? (cfg->cells > 16 ? cfg->cells : 16) : 256;
  double yf = s->ymin + cfg->level * (s->ymax - s->ymin);
  long in = 0, bed = 0;
  for (int j = 0; j < K; j++)
    for (int i = 0; i < K; i++) {
      tm_vec2 p = {s->xmin + (i + 0.5) * (s->xmax - s->xmin) / K,
                   s->ymin + (j + 0.5) * (s->ymax - s->ymin) / K};
      if (p.y > yf || !tm_shape_contains(s, p)) continue;
      bed++;
      in += geo_point_in_polygon(cfg->region, cfg->n_region, p);
    }
  if (bed > 0 && (in == 0 || in == bed))
    tm_errors_add(errs, "/initial/region",
                  "the region holds %s of the material; give a polygon (container "
                  "frame, metres from the container's centroid, resting orientation) "
                  "that covers part of the bed", in == 0 ? "none" : "all");
}

tm_status geo_config_parse(const cJSON *scene, geo_config *cfg, tm_errors *errs) {
  size_t before = errs->count;
  memset(cfg, 0, sizeof *cfg);
  if (!cJSON_IsObject(scene)) return tm_errors_add(errs, "", "a scene must be a JSON object");
  check_keys(scene, "", k_top, errs);
  check_keys(tm_json_at(scene, "/container"), "/container", k_container, errs);
  check_keys(tm_json_at(scene, "/container/baffles"), "/container/baffles", k_baffles, errs);
  check_keys(tm_json_at(scene, "/fill"), "/fill", k_fill, errs);
  check_keys(tm_json_at(scene, "/rotation"), "/rotation", k_rotation, errs);
  check_keys(tm_json_at(scene, "/material"), "/material", k_material, errs);
  check_keys(tm_json_at(scene, "/boundary_layer"), "/boundary_layer", k_bl, errs);
  check_keys(tm_json_at(scene, "/initial"), "/initial", k_initial, errs);
  check_keys(tm_json_at(scene, "/resolution"), "/resolution", k_resolution, errs);
  check_keys(tm_json_at(scene, "/snapshots"), "/snapshots", k_snapshots, errs);
  check_keys(tm_json_at(scene, "/lacey"), "/lacey", k_lacey, errs);

  /* container */
  int shape = choice(scene, GEO_P_SHAPE, errs);
  double radius = num(scene, GEO_P_RADIUS, NAN, errs);
  bool shape_ok = false;
  cfg->shape_kind = shape;
  if (shape == 0) {
    shape_ok = tm_shape_circle(&cfg->shape, radius);
  } else if (shape == 1) {
    if (!tm_json_has(scene, "/container/sides")) {
      tm_errors_add(errs, "/container/sides",
                    "is required for a regular_polygon: an integer from 3 to 12");
    } else {
      long sides = (long)num(scene, GEO_P_SIDES, 0, errs);
      if (sides >= 3) {
        cfg->sides = (int)sides;
        shape_ok = tm_shape_regular(&cfg->shape, (int)sides, radius);
      }
    }
  } else if (shape == 2) {
    if (tm_json_has(scene, "/container/radius"))
      tm_errors_add(errs, "/container/radius",
                    "is not used by a polygon (its size is given by its vertices); remove it");
    tm_vec2 v[TM_POLY_MAX];
    int n = read_points(scene, "/container/vertices", v, TM_POLY_MAX, errs);
    if (n >= 3) {
      const char *why = "";
      int bad = tm_polygon_check_simple(v, n, &why);
      if (bad >= 0) {
        char p[96];
        snprintf(p, sizeof p, "/container/vertices/%d", bad);
        tm_errors_add(errs, p,
                      "vertex %d %s; a container polygon must be simple (not "
                      "self-intersecting), counter-clockwise, with at least 3 "
                      "distinct vertices and non-zero area; it may be non-convex",
                      bad, why);
      } else {
        shape_ok = tm_shape_outline_polygon(&cfg->shape, v, n);
      }
    }
  } else if (shape == 3) {
    double inner = num(scene, GEO_P_INNER, 0.5 * radius, errs);
    long arms = (long)num(scene, GEO_P_ARMS, NAN, errs);
    double bend = num(scene, GEO_P_BEND, NAN, errs);
    if (tm_json_has(scene, "/container/inner_radius") && !(inner < radius)) {
      tm_errors_add(errs, "/container/inner_radius",
                    "is %g m; must be below radius (%g m): the valleys between the arms",
                    inner, radius);
    } else if (arms >= 3 && isfinite(bend) && inner > 0) {
      tm_vec2 v[TM_POLY_MAX];
      const char *why = "";
      int n = tm_bent_star_outline((int)arms, radius, inner, bend, v, TM_POLY_MAX, &why);
      if (n < 0)
        tm_errors_add(errs, "/container/bend", "%s (bend %g deg, %ld arms, inner_radius %g of "
                      "radius)", why, bend, arms, inner / radius);
      else
        shape_ok = tm_shape_outline_polygon(&cfg->shape, v, n);
    }
  }
  if (shape != 3)
    for (int k = 0; k < 3; k++) {
      static const char *const star[] = {"/container/arms", "/container/inner_radius",
                                         "/container/bend"};
      if (tm_json_has(scene, star[k]))
        tm_errors_add(errs, star[k], "is only used with shape \"bent_star\"; remove it or "
                      "set the shape");
    }
  /* baffles on a circle or a regular polygon: one outline polygon */
  if (tm_json_has(scene, "/container/baffles")) {
    if (shape != 0 && shape != 1) {
      tm_errors_add(errs, "/container/baffles",
                    "baffles go on a circle or a regular_polygon; a polygon or bent_star "
                    "already gives its whole outline");
    } else if (shape_ok) {
      tm_baffles b;
      memset(&b, 0, sizeof b);
      b.count = (int)num(scene, GEO_P_B_COUNT, 0, errs);
      if (!tm_json_has(scene, "/container/baffles/count"))
        tm_errors_add(errs, "/container/baffles/count",
                      "is required: the number of baffles, 1 to %d", TM_BAFFLES_MAX);
      b.depth = radius * num(scene, GEO_P_B_DEPTH, NAN, errs);
      b.width = radius * num(scene, GEO_P_B_WIDTH, NAN, errs);
      int d = choice(scene, GEO_P_B_DIR, errs);
      b.inward = d == 1;
      const cJSON *an = tm_json_at(scene, "/container/baffles/angles");
      bool angles_ok = true;
      if (an) {
        if (!cJSON_IsArray(an) || cJSON_GetArraySize(an) != b.count) {
          tm_errors_add(errs, "/container/baffles/angles",
                        "must be an array of count (%d) angles in degrees, counter-clockwise "
                        "from +x", b.count);
          angles_ok = false;
        } else {
          int i = 0;
          const cJSON *a;
          cJSON_ArrayForEach(a, an) {
            if (!cJSON_IsNumber(a) || !isfinite(a->valuedouble) || fabs(a->valuedouble) > 720) {
              char p[80];
              snprintf(p, sizeof p, "/container/baffles/angles/%d", i);
              tm_errors_add(errs, p, "must be an angle in degrees in [-720, 720]");
              angles_ok = false;
            } else {
              b.angles_deg[i] = a->valuedouble;
            }
            i++;
          }
          b.n_angles = b.count;
        }
      }
      if (b.count >= 1 && b.depth > 0 && b.width > 0 && angles_ok) {
        tm_vec2 v[TM_POLY_MAX];
        const char *why = "";
        int bad = -1;
        int n = tm_baffle_outline(shape == 1 ? cfg->sides : 0, radius, &b, v, TM_POLY_MAX,
                                  &bad, &why);
        if (n < 0) {
          char p[80];
          if (bad >= 0 && b.n_angles)
            snprintf(p, sizeof p, "/container/baffles/angles/%d", bad);
          else
            snprintf(p, sizeof p, "/container/baffles");
          tm_errors_add(errs, p, "baffle %d %s", bad, why);
          shape_ok = false;
        } else {
          shape_ok = tm_shape_outline_polygon(&cfg->shape, v, n);
          cfg->baffled = shape_ok;
          if (!shape_ok)
            tm_errors_add(errs, "/container/baffles", "the baffled outline is not a simple "
                          "polygon: space the baffles further apart");
        }
      }
    }
  }
  if (shape != 2 && tm_json_has(scene, "/container/vertices"))
    tm_errors_add(errs, "/container/vertices",
                  "is only used with shape \"polygon\"; remove it or set the shape");
  if (shape != 1 && tm_json_has(scene, "/container/sides"))
    tm_errors_add(errs, "/container/sides",
                  "is only used with shape \"regular_polygon\"; remove it or set the shape");

  /* fill */
  bool has_level = tm_json_has(scene, "/fill/level");
  bool has_mf = tm_json_has(scene, "/fill/mass_fraction");
  double level = num(scene, GEO_P_LEVEL, NAN, errs);
  size_t e_mf = errs->count;
  double mf = num(scene, GEO_P_MASS, NAN, errs);
  if (!has_mf || errs->count > e_mf) mf = NAN; /* absent or refused: not a fill */
  if (has_level && has_mf)
    tm_errors_add(errs, "/fill",
                  "give either level or mass_fraction, not both (the result reports both)");
  if (shape_ok) {
    if (has_mf && !has_level && isfinite(mf)) {
      cfg->mass_fraction = mf;
      cfg->level = mf >= 1 ? 1 : tm_fill_level(&cfg->shape, mf);
    } else {
      cfg->level = level;
      cfg->mass_fraction = level >= 1 ? 1 : tm_fill_mass_fraction(&cfg->shape, level);
    }
  }

  /* rotation */
  int dir = choice(scene, GEO_P_DIRECTION, errs);
  cfg->direction = dir == 1 ? -1 : 1;
  cfg->revolutions = num(scene, GEO_P_REVS, NAN, errs);
  cfg->rpm = num(scene, GEO_P_RPM, 0, errs);

  /* material */
  bool has_delta = tm_json_has(scene, "/material/delta");
  bool has_angles = tm_json_has(scene, "/material/dynamic_angle") ||
                    tm_json_has(scene, "/material/static_angle");
  double dyn = num(scene, GEO_P_THETA_D, NAN, errs);
  double sta = num(scene, GEO_P_THETA_S, NAN, errs);
  cfg->static_deg = sta;
  if (has_delta && has_angles) {
    tm_errors_add(errs, "/material/delta",
                  "give either delta or the dynamic and static angles, not both");
  } else if (has_delta) {
    cfg->delta_deg = num(scene, GEO_P_DELTA, 8, errs);
  } else if (sta >= dyn) {
    tm_errors_add(errs, "/material/static_angle",
                  "is %g deg; must be below the dynamic angle (%g deg): the "
                  "avalanche step is their difference", sta, dyn);
  } else if (dyn - sta > 60) {
    tm_errors_add(errs, "/material/static_angle",
                  "the avalanche step dynamic_angle - static_angle is %g deg; it "
                  "must be at most 60 deg", dyn - sta);
  } else {
    cfg->delta_deg = dyn - sta;
  }
  cfg->delta_spread_deg = num(scene, GEO_P_SPREAD, NAN, errs);

  /* boundary layer */
  cfg->bl_diameters = num(scene, GEO_P_BL_DEPTH, NAN, errs);
  cfg->particle_diameter = num(scene, GEO_P_BL_DIAM, 0, errs);
  if (cfg->bl_diameters > 0 && !tm_json_has(scene, "/boundary_layer/particle_diameter"))
    tm_errors_add(errs, "/boundary_layer/particle_diameter",
                  "is required when boundary_layer.depth > 0: the particle diameter "
                  "in metres (> 0)");
  cfg->bl_depth = cfg->bl_diameters * cfg->particle_diameter;
  if (cfg->bl_depth > 0 && shape_ok && cfg->shape.nonconvex)
    tm_errors_add(errs, "/boundary_layer/depth",
                  "the boundary layer is not modelled in non-convex containers yet; "
                  "set it to 0 or use a convex container");

  /* initial layout */
  int lay = choice(scene, GEO_P_LAYOUT, errs);
  cfg->layout = lay < 0 ? 0 : lay;
  if (lay == GEO_LAYOUT_REGION) {
    int n = read_points(scene, "/initial/region", cfg->region, GEO_MAX_REGION, errs);
    if (n >= 3) {
      const char *why = "";
      int bad = simple_polygon_check(cfg->region, n, &why);
      if (bad >= 0) {
        char p[96];
        snprintf(p, sizeof p, "/initial/region/%d", bad);
        tm_errors_add(errs, p, "vertex %d %s; the region must be a simple polygon "
                      "with non-zero area", bad, why);
      } else {
        cfg->n_region = n;
        if (shape_ok) region_covers_bed(cfg, errs);
      }
    }
  } else if (tm_json_has(scene, "/initial/region")) {
    tm_errors_add(errs, "/initial/region",
                  "is only used with layout \"region\"; remove it or set the layout");
  }

  /* resolution */
  cfg->cells = (int)num(scene, GEO_P_CELLS, NAN, errs);
  /* The bed needs at least 2 cells (an avalanche exchanges cells of one bed).
   * The area estimate is off by less than the cells along the perimeter of a
   * convex container (< 2 (nx + ny)); count exactly (a chord per row) only
   * when that margin matters. */
  if (shape_ok && cfg->cells >= 4 && cfg->mass_fraction > 0) {
    double w = cfg->shape.xmax - cfg->shape.xmin, ht = cfg->shape.ymax - cfg->shape.ymin;
    double h = fmax(w, ht) / cfg->cells;
    double est = cfg->shape.area / (h * h), margin = 2 * (w + ht) / h + 8;
    if (cfg->mass_fraction * (est - margin) < 2) {
      long inside = geo_grid_inside(&cfg->shape, cfg->cells);
      long bed = geo_grid_bed_cells(cfg->mass_fraction, inside);
      if (bed < 2)
        tm_errors_add(errs, has_mf && !has_level ? "/fill/mass_fraction" : "/fill/level",
                      "leaves %ld of the %ld cells inside the container at "
                      "resolution.cells = %d; the bed needs at least 2: raise the "
                      "fill or the resolution", bed, inside, cfg->cells);
    }
  }

  /* outputs (interface and efficiency when none are named) */
  bool want[7] = {false};
  if (!tm_json_outputs(scene, geo_output_names, want, errs)) want[0] = want[1] = true;
  cfg->want_interface = want[0];
  cfg->want_efficiency = want[1];
  cfg->want_core = want[2];
  cfg->want_snapshots = want[3];
  cfg->want_wedges = want[4];
  cfg->want_voids = want[5];
  cfg->want_lacey = want[6];
  /* the grid Lacey index: sample cells of 3 particle diameters (dem's
   * default, tm_dem_lacey_cell) when a diameter is given, else of 8 grid
   * cells; a full one holds a particle per grid cell unless told */
  {
    double h = shape_ok ? fmax(cfg->shape.xmax - cfg->shape.xmin, cfg->shape.ymax - cfg->shape.ymin) /
                              (cfg->cells > 0 ? cfg->cells : 1)
                        : NAN;
    double cdef = cfg->particle_diameter > 0 ? 3 * cfg->particle_diameter : 8 * h;
    cfg->lacey_cell = num(scene, GEO_P_LACEY_CELL, cdef, errs);
    cfg->lacey_ppc = num(scene, GEO_P_LACEY_PPC, (cfg->lacey_cell / h) * (cfg->lacey_cell / h), errs);
    if (shape_ok && cfg->lacey_cell < h)
      tm_errors_add(errs, "/lacey/cell", "is %g m, below the grid cell (%g m at resolution.cells "
                    "= %d); raise it or the resolution", cfg->lacey_cell, h, cfg->cells);
    if (tm_json_has(scene, "/lacey") && !cfg->want_lacey)
      tm_errors_add(errs, "/lacey", "is only used with \"lacey\" in outputs; add it or remove this");
  }

  /* snapshots */
  cfg->snap_pixels = (int)num(scene, GEO_P_PIXELS, cfg->cells > 4096 ? 4096 : cfg->cells, errs);
  const cJSON *sr = tm_json_at(scene, "/snapshots/revolutions");
  if (sr) {
    if (!cJSON_IsArray(sr) || cJSON_GetArraySize(sr) < 1 ||
        cJSON_GetArraySize(sr) > GEO_MAX_SNAPSHOTS) {
      tm_errors_add(errs, "/snapshots/revolutions",
                    "must be an array of 1 to %d revolution counts in [0, "
                    "rotation.revolutions]", GEO_MAX_SNAPSHOTS);
    } else {
      int i = 0;
      const cJSON *r;
      cJSON_ArrayForEach(r, sr) {
        char p[64];
        snprintf(p, sizeof p, "/snapshots/revolutions/%d", i);
        double v = tm_json_num_range(r, "", NAN, 0, false, cfg->revolutions, false, NULL);
        if (!cJSON_IsNumber(r) || !isfinite(v)) {
          tm_errors_add(errs, p, "must be a number of revolutions in [0, %g] "
                        "(rotation.revolutions)", cfg->revolutions);
        } else {
          cfg->snap_rev[cfg->n_snap++] = v;
        }
        i++;
      }
      /* Sorted, so the run can take them in order. */
      for (int a = 1; a < cfg->n_snap; a++)
        for (int b = a; b > 0 && cfg->snap_rev[b] < cfg->snap_rev[b - 1]; b--) {
          double t = cfg->snap_rev[b];
          cfg->snap_rev[b] = cfg->snap_rev[b - 1];
          cfg->snap_rev[b - 1] = t;
        }
    }
  } else {
    cfg->snap_rev[0] = 0;
    cfg->snap_rev[1] = cfg->revolutions;
    cfg->n_snap = 2;
  }

  /* seed */
  const cJSON *seed = tm_json_at(scene, "/seed");
  if (seed) {
    if (!cJSON_IsNumber(seed) || seed->valuedouble < 0 ||
        seed->valuedouble != floor(seed->valuedouble) || seed->valuedouble > 4294967295.0)
      tm_errors_add(errs, "/seed", "must be an integer in [0, 4294967295]");
    else
      cfg->seed = (unsigned long)seed->valuedouble;
  } else {
    cfg->seed = 1;
  }
  return errs->count > before ? TM_EINVAL : TM_OK;
}
