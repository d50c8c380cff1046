/* The geometric engine (paper §"Mixing by Tumbling", MODEL.md §1): a 2-D bed in
 * a convex container mixed by avalanching wedges with a random map inside the
 * wedge. This file is the ops table: scene -> run state -> avalanches ->
 * metrics (interface series, exponential fit, efficiency, cores, snapshots,
 * wedges). The numerics live in grid.c (wedge exchange, interface), fit.c and
 * engine/geometry.c (the geometric core). */
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geo.h"
#include "ckpt_buf.h"
#include "tumbler/image.h"
#include "tumbler/json.h"

#define DEG (M_PI / 180.0)
#define CORE_NPHI 1024

typedef struct {
  geo_config cfg;
  geo_grid g;
  gsl_rng *rng;
  double turned_deg, total_deg; /* container rotation so far / in all */
  long avalanches;
  double delta_sum_deg;
  double c_old, c_new, phi_old; /* last avalanche's surfaces (metres, rad) */
  double area_bed;              /* continuous area held by the M cells */
  /* interface after every avalanche (x in revolutions): the fit's data */
  double *sx, *sy;
  long ns, cap_s;
  /* interface at whole revolutions */
  double *px, *py;
  long np, cap_p;
  int next_rev;  /* next integer revolution to record */
  int next_snap; /* next snapshot to take */
  /* PNG snapshots, kept until finish hands them to the result */
  unsigned char *snap_png[GEO_MAX_SNAPSHOTS];
  size_t snap_size[GEO_MAX_SNAPSHOTS];
  double snap_at[GEO_MAX_SNAPSHOTS];
  int n_snaps_taken;
  /* per whole revolution (with rev 0): share of the bed never in an
   * avalanche (core output), void components and cells (voids output) */
  double *core_x, *core_y;
  long n_core, cap_core;
  double *void_x, *void_n, *void_a_x, *void_a;
  long n_void, cap_void, n_void_a, cap_void_a;
  /* grid Lacey index after every avalanche (lacey output) */
  double *lac_x, *lac_y;
  long n_lac, cap_lac;
  /* The set-up runs in the first steps, in units of GEO_SETUP_CELLS cells, so
   * a cancel is seen within a unit at any grid size: SETUP_GRID classifies
   * rows from build_row, SETUP_FILL fills the bed, then READY. */
  int setup, build_row;
  geo_fill fill;
} geo_state;

enum { SETUP_GRID, SETUP_FILL, SETUP_READY };
/* About 0.1-0.3 s of one core (a point-in-shape test or a fill visit each). */
#define GEO_SETUP_CELLS 8e6

static int push2(double **a, double **b, long *n, long *cap, double x, double y) {
  if (*n == *cap) {
    long c = *cap ? *cap * 2 : 256;
    double *na = realloc(*a, (size_t)c * sizeof *na);
    if (!na) return -1;
    *a = na;
    double *nb = realloc(*b, (size_t)c * sizeof *nb);
    if (!nb) return -1;
    *b = nb;
    *cap = c;
  }
  (*a)[*n] = x;
  (*b)[*n] = y;
  (*n)++;
  return 0;
}

/* ---- validate / estimate ------------------------------------------------- */

static tm_status geo_validate(const cJSON *scene, tm_errors *errs) {
  geo_config cfg;
  return geo_config_parse(scene, &cfg, errs);
}

/* Cost model (calibrated on this machine, tests/bench/README.md): an
 * avalanche costs ~10 ns per cell of its two wedges (under load; ~8 measured)
 * plus a band of ~8 cells along the surface; building the grid ~20 ns a cell;
 * the core geometry is milliseconds; the fit ~2.4 us per avalanche. */
static void estimate_cfg(const geo_config *cfg, tm_estimate *e) {
  double N = cfg->cells;
  double w = cfg->shape.xmax - cfg->shape.xmin, h = cfg->shape.ymax - cfg->shape.ymin;
  double cell = fmax(w, h) / N;
  double inside = cfg->shape.area / (cell * cell);
  double delta = cfg->delta_deg > 0 ? cfg->delta_deg : 8;
  double steps = cfg->revolutions * 360.0 / delta;
  /* surface chord at the fill, as a share of the container width */
  double chord = N;
  if (cfg->mass_fraction < 1 && cfg->mass_fraction > 0) {
    double c = tm_shape_cut_for_area(&cfg->shape, M_PI / 2, cfg->mass_fraction * cfg->shape.area);
    double s = 0;
    if (cfg->shape.kind == TM_SHAPE_CIRCLE) {
      double R = cfg->shape.radius;
      s = 2 * sqrt(fmax(R * R - c * c, 0));
    } else {
      s = w; /* upper bound: the polygon's width */
    }
    chord = s / cell;
  }
  double wedge = 0.25 * chord * chord * tan(fmin(delta, 60) * DEG);
  /* the boundary layer adds a band of its depth along the old surface */
  double bl_cells = fmin(cfg->bl_depth / cell, N);
  double per = wedge + (8 + 2 * bl_cells) * chord + 50;
  /* non-convex: the level search, the flow's reach and the collapses cost
   * 2.0-3.6x a convex avalanche with the same cells in instructions
   * (tests/bench/nonconvex/cost.sh, session 5): 4x covers them. Before,
   * a flat 5x stood in for the grid build too, which is priced below. */
  if (cfg->shape.nonconvex) per *= 4;
  double grid_cells = (w / cell + 2) * (h / cell + 2);
  e->elements = inside;
  e->steps = steps;
  /* every avalanche keeps its interface value (16 B); as a JSON series point
   * it costs ~250 B more */
  e->bytes = grid_cells * (1.0 + (cfg->want_core ? 1 : 0)) + per * 60 +
             (cfg->want_interface ? steps * 270 : steps * 16) + 1e6 +
             (cfg->want_lacey ? steps * 270 : 0) +
             (cfg->want_snapshots ? 4.0 * cfg->snap_pixels * cfg->snap_pixels : 0);
  /* the fit evaluates the model ~240 times over every avalanche's value */
  /* a non-convex outline's grid build tests every cell against every edge
   * (69e6 instructions for the 4-baffle circle's 26,000 cells, half of a
   * 8-revolution run's); 6 ns an edge puts estimate/CPU at 1.5-3.0 for
   * bench_geo_nonconvex's cases at 160 and 320 cells (the circle's 2.3-3.8) */
  double build_cell = 20e-9 + (cfg->shape.nonconvex ? 6e-9 * cfg->shape.n : 0);
  e->seconds = steps * per * 10e-9 + grid_cells * build_cell + 0.02 +
               (cfg->want_efficiency ? steps * 240 * 10e-9 : 0) +
               (cfg->want_lacey ? steps * grid_cells * 3e-9 : 0); /* a grid pass each */
  /* Name the field that drives the cost: the grid unless the avalanche count
   * dominates (tiny delta, many revolutions). */
  if (steps * (8 * chord + 50) > 4 * grid_cells)
    snprintf(e->driver, sizeof e->driver, "/rotation/revolutions");
  else
    snprintf(e->driver, sizeof e->driver, "/resolution/cells");
  snprintf(e->driver_size, sizeof e->driver_size, "/resolution/cells");
  snprintf(e->driver_steps, sizeof e->driver_steps, "/rotation/revolutions");
}

static tm_status geo_estimate(const cJSON *scene, tm_estimate *e) {
  geo_config cfg;
  tm_errors errs = {0};
  tm_status st = geo_config_parse(scene, &cfg, &errs);
  tm_errors_free(&errs);
  if (st != TM_OK) return st;
  memset(e, 0, sizeof *e);
  estimate_cfg(&cfg, e);
  return TM_OK;
}

/* ---- snapshots ----------------------------------------------------------- */

/* The snapshot as a readable picture (engine/image.c): the container's
 * outline in pixel coordinates of the field, the colours, a caption. */
static tm_status snapshot_picture(const geo_state *s, const uint8_t *rgb, int W, int H,
                                  double rev, unsigned char **png, size_t *size) {
  const geo_grid *g = &s->g;
  const tm_shape *sh = &s->cfg.shape;
  int gw = g->nx - 2, gh = g->ny - 2, n = sh->kind == TM_SHAPE_CIRCLE ? 180 : sh->n;
  double *xy = malloc(2 * sizeof *xy * (size_t)n);
  if (!xy) return TM_ENOMEM;
  for (int i = 0; i < n; i++) {
    tm_vec2 p = sh->kind == TM_SHAPE_CIRCLE
                    ? (tm_vec2){sh->radius * cos(2 * M_PI * i / n), sh->radius * sin(2 * M_PI * i / n)}
                    : sh->v[i];
    xy[2 * i] = (p.x - g->x0 - 0.5 * g->h) * W / (gw * g->h);
    xy[2 * i + 1] = H - (p.y - g->y0 - 0.5 * g->h) * H / (gh * g->h);
  }
  static const char *const names[] = {"triangle", "square", "pentagon", "hexagon"};
  char shape[64], caption[256];
  if (s->cfg.shape_kind == 0)
    snprintf(shape, sizeof shape, "circle");
  else if (s->cfg.shape_kind == 1 && s->cfg.sides >= 3 && s->cfg.sides <= 6)
    snprintf(shape, sizeof shape, "%s", names[s->cfg.sides - 3]);
  else if (s->cfg.shape_kind == 1)
    snprintf(shape, sizeof shape, "regular polygon, %d sides", s->cfg.sides);
  else
    snprintf(shape, sizeof shape, "polygon, %d vertices", sh->n);
  snprintf(caption, sizeof caption, "geometric \xc2\xb7 %s \xc2\xb7 fill level %.3g (area %.3g) \xc2\xb7 revolution %g",
           shape, s->cfg.level, s->cfg.mass_fraction, rev);
  tm_legend_item leg[3] = {{"species 0", {0}}, {"species 1", {0}}, {"empty", {225, 225, 225}}};
  tm_palette_species(0, leg[0].rgb);
  tm_palette_species(1, leg[1].rgb);
  tm_picture pic = {.min_width = 384, .outline = xy, .n_outline = n, .legend = leg,
                    .n_legend = 3, .caption = caption};
  tm_status st = tm_picture_png(rgb, W, H, &pic, png, size);
  free(xy);
  return st;
}

static tm_status take_snapshot(geo_state *s, double rev) {
  if (s->n_snaps_taken >= GEO_MAX_SNAPSHOTS) return TM_OK;
  const geo_grid *g = &s->g;
  int P = s->cfg.snap_pixels;
  int gw = g->nx - 2, gh = g->ny - 2;
  int W = gw >= gh ? P : (int)fmax(1, lround((double)P * gw / gh));
  int H = gh >= gw ? P : (int)fmax(1, lround((double)P * gh / gw));
  uint8_t *rgb = malloc((size_t)W * H * 3);
  if (!rgb) return TM_ENOMEM;
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      int i = 1 + (int)((x + 0.5) * gw / W), j = 1 + (int)((H - 1 - y + 0.5) * gh / H);
      int8_t st = g->cell[j * g->nx + i];
      uint8_t *px = rgb + 3 * ((size_t)y * W + x);
      if (st >= 0) {
        tm_palette_species(st, px);
      } else if (st == GEO_FREE) {
        px[0] = px[1] = px[2] = 225; /* empty container */
      } else if (st == GEO_VOID) {
        px[0] = 40, px[1] = 40, px[2] = 40; /* sealed under an arch */
      } else {
        px[0] = px[1] = px[2] = 255;
      }
    }
  unsigned char *png = NULL;
  size_t size = 0;
  tm_status st = snapshot_picture(s, rgb, W, H, rev, &png, &size);
  free(rgb);
  if (st != TM_OK) return st;
  s->snap_png[s->n_snaps_taken] = png;
  s->snap_size[s->n_snaps_taken] = size;
  s->snap_at[s->n_snaps_taken] = rev;
  s->n_snaps_taken++;
  return TM_OK;
}

/* ---- init / step ---------------------------------------------------------- */

static tm_status record_bed(geo_state *s, double rev);

static tm_status geo_init(const cJSON *scene, void **state, tm_errors *errs) {
  geo_state *s = calloc(1, sizeof *s);
  *state = s;
  if (!s) return TM_ENOMEM;
  tm_status st = geo_config_parse(scene, &s->cfg, errs);
  if (st != TM_OK) return st;
  /* the grid's memory now (so a refusal comes at init); its cells in steps */
  st = geo_grid_alloc(&s->g, &s->cfg.shape, s->cfg.cells);
  if (st != TM_OK) return st;
  s->g.nc_theta_s = s->cfg.static_deg * DEG;
  s->g.nc_dir = s->cfg.direction;
  if (s->cfg.want_core) {
    s->g.touched = calloc((size_t)s->g.nx * s->g.ny, 1);
    if (!s->g.touched) return TM_ENOMEM;
  }
  s->rng = gsl_rng_alloc(gsl_rng_taus2);
  if (!s->rng) return TM_ENOMEM;
  gsl_rng_set(s->rng, s->cfg.seed);
  s->setup = SETUP_GRID;
  return TM_OK;
}

/* One unit of the set-up (budget in cells; INFINITY: all of it). */
static tm_status geo_setup(geo_state *s, double budget, tm_errors *errs) {
  if (s->setup == SETUP_GRID) {
    int per = s->g.nx > 0 ? s->g.nx : 1;
    int rows = budget >= (double)s->g.ny * per ? s->g.ny : (int)(budget / per) + 1;
    int j1 = s->g.ny - s->build_row > rows ? s->build_row + rows : s->g.ny;
    geo_grid_build_rows(&s->g, &s->cfg.shape, s->build_row, j1);
    s->build_row = j1;
    if (j1 < s->g.ny) return TM_OK;
    if (s->g.inside <= 0)
      return tm_errors_add(errs, "/resolution/cells",
                           "no grid cell lies inside the container; raise the resolution");
    s->setup = SETUP_FILL;
    return TM_OK;
  }
  tm_status st = geo_grid_fill_unit(&s->g, &s->cfg, &s->fill, budget, errs);
  if (st != TM_OK || !s->fill.done) return st;
  s->setup = SETUP_READY;
  s->total_deg = s->cfg.revolutions * 360.0;
  s->area_bed = (double)s->g.occupied / (double)s->g.inside * s->cfg.shape.area;
  s->phi_old = s->g.phi;
  s->c_old = s->c_new = tm_shape_cut_for_area(&s->cfg.shape, s->g.phi, s->area_bed);
  double I = geo_grid_interface(&s->g);
  if (push2(&s->sx, &s->sy, &s->ns, &s->cap_s, 0, I)) return TM_ENOMEM;
  if (push2(&s->px, &s->py, &s->np, &s->cap_p, 0, I)) return TM_ENOMEM;
  if (s->cfg.want_lacey &&
      push2(&s->lac_x, &s->lac_y, &s->n_lac, &s->cap_lac, 0,
            geo_grid_lacey(&s->g, &s->cfg.shape, s->cfg.lacey_cell, s->cfg.lacey_ppc)))
    return TM_ENOMEM;
  st = record_bed(s, 0);
  if (st != TM_OK) return st;
  s->next_rev = 1;
  return TM_OK;
}

/* The whole set-up at once (a restore needs the grid it overwrites). */
static tm_status geo_setup_all(geo_state *s, tm_errors *errs) {
  tm_status st = TM_OK;
  while (st == TM_OK && s->setup != SETUP_READY) st = geo_setup(s, INFINITY, errs);
  return st;
}

static double draw_delta(geo_state *s) {
  double m = s->cfg.delta_deg, sd = s->cfg.delta_spread_deg;
  if (!(sd > 0)) return m;
  /* A normal draw truncated to (0, 60] deg by redrawing: a negative or huge
   * step is not an avalanche. */
  for (int i = 0; i < 1000; i++) {
    double d = m + gsl_ran_gaussian(s->rng, sd);
    if (d > 1e-3 && d <= 60) return d;
  }
  return m;
}

/* The core and voids values of the current bed at revolution `rev`. */
static tm_status record_bed(geo_state *s, double rev) {
  if (s->cfg.want_core) {
    long never = 0;
    for (long k = 0; k < (long)s->g.nx * s->g.ny; k++)
      if (s->g.cell[k] >= 0 && !s->g.touched[k]) never++;
    if (push2(&s->core_x, &s->core_y, &s->n_core, &s->cap_core, rev,
              (double)never / (double)s->g.occupied))
      return TM_ENOMEM;
  }
  if (s->cfg.want_voids) {
    long cells = 0, comps = s->g.nc ? geo_nc_void_count(&s->g, &cells) : 0;
    if (comps < 0) return TM_ENOMEM;
    if (push2(&s->void_x, &s->void_n, &s->n_void, &s->cap_void, rev, (double)comps) ||
        push2(&s->void_a_x, &s->void_a, &s->n_void_a, &s->cap_void_a, rev,
              (double)cells / (double)s->g.inside))
      return TM_ENOMEM;
  }
  return TM_OK;
}

/* Records everything due before the container turns past `upto` degrees. */
static tm_status record_until(geo_state *s, double upto) {
  double I = geo_grid_interface(&s->g);
  while (s->next_rev * 360.0 <= upto + 1e-9 && s->next_rev <= s->cfg.revolutions + 1e-9) {
    if (push2(&s->px, &s->py, &s->np, &s->cap_p, s->next_rev, I)) return TM_ENOMEM;
    tm_status st = record_bed(s, s->next_rev);
    if (st != TM_OK) return st;
    s->next_rev++;
  }
  if (s->cfg.want_snapshots)
    while (s->next_snap < s->cfg.n_snap &&
           s->cfg.snap_rev[s->next_snap] * 360.0 <= upto + 1e-9) {
      tm_status st = take_snapshot(s, s->cfg.snap_rev[s->next_snap]);
      if (st != TM_OK) return st;
      s->next_snap++;
    }
  return TM_OK;
}

static tm_status geo_step(void *state, double *progress, bool *done, tm_errors *errs) {
  geo_state *s = state;
  if (s->setup != SETUP_READY) {
    *progress = 0;
    return geo_setup(s, GEO_SETUP_CELLS, errs);
  }
  double d = draw_delta(s);
  /* Everything due while the bed rests before this avalanche: snapshots and
   * per-revolution values strictly before the avalanche's angle. */
  tm_status st = record_until(s, fmin(s->turned_deg + d - 1e-7, s->total_deg));
  if (st != TM_OK) {
    tm_errors_add(errs, "", "out of memory while recording the run");
    return st;
  }
  if (s->turned_deg + d > s->total_deg + 1e-9) {
    st = record_until(s, s->total_deg);
    if (st != TM_OK) return st;
    s->turned_deg = s->total_deg;
    *progress = 1;
    *done = true;
    return TM_OK;
  }
  double phi_new = s->g.phi + s->cfg.direction * d * DEG;
  /* non-convex: the kernel estimates its level from the last one (a cut of
   * the outline polygon costs more than the avalanche); the continuous cut
   * is kept for the wedges output */
  double c = s->g.nc && s->g.nc_have_level
                 ? s->c_new
                 : tm_shape_cut_for_area(&s->cfg.shape, phi_new, s->area_bed);
  double bl = s->cfg.bl_depth / s->g.h;
  s->phi_old = s->g.phi;
  s->c_old = s->c_new;
  st = s->g.nc ? geo_nc_avalanche(&s->g, phi_new, c, s->rng)
               : geo_grid_avalanche(&s->g, phi_new, bl, c, s->rng);
  if (st != TM_OK) {
    tm_errors_add(errs, "", "out of memory during an avalanche");
    return st;
  }
  s->c_new = c;
  s->turned_deg += d;
  s->avalanches++;
  s->delta_sum_deg += d;
  if (push2(&s->sx, &s->sy, &s->ns, &s->cap_s, s->turned_deg / 360.0,
            geo_grid_interface(&s->g)) ||
      (s->cfg.want_lacey &&
       push2(&s->lac_x, &s->lac_y, &s->n_lac, &s->cap_lac, s->turned_deg / 360.0,
             geo_grid_lacey(&s->g, &s->cfg.shape, s->cfg.lacey_cell, s->cfg.lacey_ppc)))) {
    tm_errors_add(errs, "", "out of memory while recording the run");
    return TM_ENOMEM;
  }
  *progress = s->turned_deg / s->total_deg;
  return TM_OK;
}

/* ---- finish -------------------------------------------------------------- */

static cJSON *polygon_json(const tm_vec2 *v, int n) {
  cJSON *a = cJSON_CreateArray();
  for (int i = 0; a && i < n; i++) {
    double xy[2] = {v[i].x, v[i].y};
    cJSON_AddItemToArray(a, cJSON_CreateDoubleArray(xy, 2));
  }
  return a;
}

static void add_wedges(geo_state *s, tm_result *res) {
  /* two clips of a non-convex outline may each double its vertex count */
  const int cap = 4 * TM_POLY_MAX + 16;
  tm_vec2 *a = malloc(2 * (size_t)cap * sizeof *a);
  if (!a) return;
  tm_vec2 *b = a + cap;
  cJSON *w = cJSON_AddObjectToObject(res->doc, "wedges");
  if (!w) {
    free(a);
    return;
  }
  tm_vec2 no = {cos(s->phi_old), sin(s->phi_old)}, nn = {cos(s->g.phi), sin(s->g.phi)};
  tm_vec2 mo = {-no.x, -no.y}, mn = {-nn.x, -nn.y};
  for (int which = 0; which < 2; which++) {
    int n = tm_shape_outline(&s->cfg.shape, 256, a);
    if (s->avalanches > 0) {
      if (which == 0) { /* upper: below the old surface, above the new */
        n = tm_polygon_clip(a, n, no, s->c_old, b);
        n = tm_polygon_clip(b, n, mn, -s->c_new, a);
      } else { /* lower: below the new surface, above the old */
        n = tm_polygon_clip(a, n, nn, s->c_new, b);
        n = tm_polygon_clip(b, n, mo, -s->c_old, a);
      }
    } else {
      n = 0;
    }
    cJSON_AddItemToObject(w, which == 0 ? "upper" : "lower", polygon_json(a, n < 3 ? 0 : n));
  }
  tm_json_set_num(w, "normal_before_deg", fmod(s->phi_old / DEG, 360.0));
  tm_json_set_num(w, "normal_after_deg", fmod(s->g.phi / DEG, 360.0));
  free(a);
}

static tm_status geo_finish(void *state, tm_result *res, tm_errors *errs) {
  geo_state *s = state;
  const geo_config *cfg = &s->cfg;
  (void)errs;
  cJSON *doc = res->doc;
  tm_json_set_num(doc, "fill.level", cfg->level);
  tm_json_set_num(doc, "fill.mass_fraction", cfg->mass_fraction);
  tm_json_set_num(doc, "fill.cells", (double)s->g.occupied);
  cJSON *sum = tm_json_obj(doc, "summary");
  double I_final = geo_grid_interface(&s->g);
  tm_json_set_num(sum, "interface_final", I_final);
  tm_json_set_num(sum, "avalanches", (double)s->avalanches);
  tm_json_set_num(sum, "delta_mean_deg",
                  s->avalanches ? s->delta_sum_deg / s->avalanches : cfg->delta_deg);
  double core_bare = -1, core = -1;
  if (cfg->want_efficiency || cfg->want_core) {
    core_bare = tm_shape_core_area(&cfg->shape, cfg->mass_fraction, 0, CORE_NPHI,
                                   NULL, 0, NULL) / cfg->shape.area;
    core = cfg->bl_depth > 0
               ? tm_shape_core_area(&cfg->shape, cfg->mass_fraction, cfg->bl_depth,
                                    CORE_NPHI, NULL, 0, NULL) / cfg->shape.area
               : core_bare;
    if (core_bare < 0 || core < 0) return TM_ENOMEM;
    tm_json_set_num(sum, "core_fraction", core);
    tm_json_set_num(sum, "geometric_core_fraction", core_bare);
  }
  if (cfg->want_efficiency) {
    geo_fit fit;
    geo_fit_exponential(s->sx, s->sy, (int)s->ns, 1.1, &fit);
    /* A fitted rate above the avalanche frequency means the growth finished
     * within one avalanche, which the record cannot resolve. Two cases: the
     * first avalanche mixed the bed (a large wedge: the rate is the avalanche
     * frequency, the fastest the record can show), or it only randomised the
     * wedge holding the initial interface and little happened after (wedges
     * that tile the bed exactly: what mixing there is comes after that jump).
     * Refit from the first avalanche on and tell them apart by how much of
     * the total growth the jump made. */
    double per_rev = s->avalanches > 0 && s->turned_deg > 0
                         ? s->avalanches / (s->turned_deg / 360.0) : 0;
    bool refit = per_rev > 0 && fit.k > per_rev && s->ns > 4;
    double i_start = s->ns > 0 ? s->sy[0] : 0; /* the measured initial interface */
    double mixed = fmax(0, cfg->mass_fraction - core);
    double i_expected = cfg->mass_fraction > 0 ? mixed / cfg->mass_fraction : 0;
    if (refit) {
      geo_fit_exponential(s->sx + 1, s->sy + 1, (int)s->ns - 1, 1.1, &fit);
      /* Mixed by the first avalanche: it made at least half of the growth to
       * the mixed state (not merely most of a small growth). */
      if (s->sy[1] - i_start >= 0.5 * (i_expected - i_start)) {
        fit.k = per_rev;
        fit.at_upper_bound = 1;
        fit.i0 = i_start;
      }
    }
    /* Efficiency is rate x mixed amount, which presumes the fit's plateau is
     * the mixed state of the material outside the core (I ~ its share of the
     * bed). Where the interface saturates far below that — half-full beds
     * whose wedges tile exactly and mix only within themselves — the rate of
     * reaching the plateau says nothing about mixing: weight by the share of
     * the expected growth that the plateau realises (1 wherever it mixes). */
    double share = 1;
    if (fit.k > 0 && i_expected > fit.i0)
      share = fmin(1, fmax(0, (fit.i_inf - fit.i0) / (i_expected - fit.i0)));
    tm_json_set_num(sum, "efficiency", fit.k * mixed * share);
    tm_json_set_num(sum, "plateau_share", share);
    tm_json_set_num(sum, "rate_per_rev", fit.k);
    if (cfg->rpm > 0) {
      tm_json_set_num(sum, "rate_per_second", fit.k * cfg->rpm / 60.0);
      tm_json_set_num(sum, "seconds_per_revolution", 60.0 / cfg->rpm);
    }
    tm_json_set_num(sum, "mixed_area_fraction", mixed);
    cJSON *f = tm_json_obj(sum, "fit");
    cJSON_AddStringToObject(f, "model", "I(n) = i_inf - (i_inf - i0) exp(-k n), n in revolutions");
    cJSON_AddStringToObject(f, "data", "interface after every avalanche");
    tm_json_set_num(f, "r2", fit.r2);
    tm_json_set_num(f, "rms", fit.rms);
    tm_json_set_num(f, "i_inf", fit.i_inf);
    tm_json_set_num(f, "i0", fit.i0);
    tm_json_set_num(f, "k", fit.k);
    tm_json_set_num(f, "k_stderr", fit.k_stderr);
    tm_json_set_num(f, "points", fit.n);
    cJSON_AddBoolToObject(f, "refit_after_first_avalanche", refit);
    /* The rate is a lower bound: growth faster than the record resolves. */
    cJSON_AddBoolToObject(f, "rate_is_lower_bound", fit.at_upper_bound != 0);
    cJSON *e = tm_json_obj(doc, "error");
    tm_json_set_num(e, "estimate", isfinite(fit.k_stderr) ? fit.k_stderr * mixed * share : 0);
    cJSON_DeleteItemFromObjectCaseSensitive(e, "method");
    cJSON_AddStringToObject(e, "method",
                            "standard error of the fitted rate k (least squares over "
                            "the per-avalanche interface, inflated for serially "
                            "correlated residuals) times the mixed area fraction; "
                            "the grid error is not included (see the resolution "
                            "study in tests/bench/README.md)");
    tm_result_mark_output(res, "efficiency");
  }
  if (cfg->want_core) {
    long never = 0;
    for (long k = 0; k < (long)s->g.nx * s->g.ny; k++)
      if (s->g.cell[k] >= 0 && !s->g.touched[k]) never++;
    tm_json_set_num(sum, "cells_never_in_wedge_fraction", (double)never / (double)s->g.inside);
    /* the series: share of the bed never in an avalanche, per revolution */
    cJSON *cp = tm_result_series(res, "core", "revolutions", "bed_fraction_never_avalanched");
    for (long i = 0; i < s->n_core; i++) tm_series_add(cp, s->core_x[i], s->core_y[i]);
    tm_json_set_num(sum, "core_bed_fraction", (double)never / (double)s->g.occupied);
    if (s->g.nc) {
      /* no half-plane core in a non-convex container (material shifts): the
       * core is what the run tracked, as a share of the container as for
       * convex ones; the half-plane value stays as geometric_core_fraction */
      tm_json_set_num(sum, "core_fraction", (double)never / (double)s->g.inside);
      cJSON_AddStringToObject(sum, "core_fraction_method",
                              "tracked: cells never in an avalanche over the container's "
                              "cells (non-convex container)");
    }
    double lvl = 1;
    double mf = tm_shape_core_onset(&cfg->shape, cfg->bl_depth, 512, 2e-5, &lvl);
    tm_json_set_num(sum, "core_onset.level", lvl);
    tm_json_set_num(sum, "core_onset.mass_fraction", mf);
    cJSON_AddStringToObject(tm_json_obj(sum, "core_onset"), "method",
                            "bisection on the geometric core area (first mass fraction "
                            "with a non-empty core, 512 orientations, to 2e-5)");
    tm_result_mark_output(res, "core");
  }
  if (cfg->want_interface) {
    cJSON *pts = tm_result_series(res, "interface", "revolutions", "interface");
    for (long i = 0; i < s->ns; i++) tm_series_add(pts, s->sx[i], s->sy[i]);
    tm_result_mark_output(res, "interface");
  }
  if (cfg->want_lacey) {
    cJSON *pts = tm_result_series(res, "lacey", "revolutions", "Lacey index");
    for (long i = 0; i < s->n_lac; i++) tm_series_add(pts, s->lac_x[i], s->lac_y[i]);
    if (s->n_lac > 0) tm_json_set_num(sum, "lacey_final", s->lac_y[s->n_lac - 1]);
    cJSON *l = tm_json_obj(sum, "lacey");
    tm_json_set_num(l, "cell_m", cfg->lacey_cell);
    tm_json_set_num(l, "particles_per_cell", cfg->lacey_ppc);
    tm_result_mark_output(res, "lacey");
  }
  if (cfg->want_interface || cfg->want_efficiency) {
    cJSON *pts = tm_result_series(res, "interface_per_rev", "revolutions", "interface");
    for (long i = 0; i < s->np; i++) tm_series_add(pts, s->px[i], s->py[i]);
  }
  if (cfg->want_snapshots) {
    for (int i = 0; i < s->n_snaps_taken; i++) {
      char name[96];
      snprintf(name, sizeof name, "snapshot-rev%g.png", s->snap_at[i]);
      tm_status st = tm_result_add_artifact(res, name, "image/png", s->snap_png[i],
                                            s->snap_size[i]);
      s->snap_png[i] = NULL;
      if (st != TM_OK) return st;
    }
    tm_result_mark_output(res, "snapshots");
  }
  if (cfg->want_voids) {
    cJSON *vn = tm_result_series(res, "voids_count", "revolutions", "void_components");
    for (long i = 0; i < s->n_void; i++) tm_series_add(vn, s->void_x[i], s->void_n[i]);
    cJSON *va = tm_result_series(res, "voids_area", "revolutions", "container_fraction");
    for (long i = 0; i < s->n_void_a; i++) tm_series_add(va, s->void_a_x[i], s->void_a[i]);
    cJSON *v = tm_json_obj(sum, "voids");
    tm_json_set_num(v, "cells_sealed", (double)s->g.voids_formed);
    tm_json_set_num(v, "arches_collapsed", (double)s->g.arches_collapsed);
    tm_json_set_num(v, "opened_at_surface", (double)s->g.voids_opened);
    tm_json_set_num(v, "cells_shifted", (double)s->g.shifted_cells);
    tm_json_set_num(v, "area_fraction_final", (double)s->g.void_cells / (double)s->g.inside);
    tm_result_mark_output(res, "voids");
  }
  if (cfg->want_wedges) {
    add_wedges(s, res);
    tm_result_mark_output(res, "wedges");
  }
  cJSON *cost = tm_json_obj(doc, "cost");
  tm_json_set_num(cost, "cells", (double)s->g.inside);
  tm_json_set_num(cost, "steps", (double)s->avalanches);
  tm_json_set_num(cost, "wedge_cells_moved", s->g.wedge_cells);
  tm_json_set_num(cost, "cell_size_m", s->g.h);
  return TM_OK;
}

static void geo_destroy(void *state) {
  geo_state *s = state;
  if (!s) return;
  geo_grid_free(&s->g);
  if (s->rng) gsl_rng_free(s->rng);
  free(s->sx);
  free(s->sy);
  free(s->px);
  free(s->py);
  free(s->core_x);
  free(s->core_y);
  free(s->void_x);
  free(s->void_n);
  free(s->void_a_x);
  free(s->void_a);
  free(s->lac_x);
  free(s->lac_y);
  for (int i = 0; i < GEO_MAX_SNAPSHOTS; i++) free(s->snap_png[i]);
  free(s);
}

/* A JSON array of a NULL-terminated name list. */
static cJSON *names_array(const char *const *names) {
  cJSON *a = cJSON_CreateArray();
  for (int i = 0; a && names[i]; i++) cJSON_AddItemToArray(a, cJSON_CreateString(names[i]));
  return a;
}

static cJSON *geo_describe(void) {
  cJSON *d = cJSON_CreateObject();
  cJSON_AddStringToObject(d, "schema", "engines/geometric.schema.json");
  cJSON_AddItemToObject(d, "outputs", names_array(geo_output_names));
  cJSON_AddItemToObject(d, "containers", names_array(geo_shape_names));
  cJSON_AddStringToObject(d, "model",
                          "2-D wedge mapping with a random map inside the wedge "
                          "(MODEL.md section 1)");
  /* the defaults a client most often wants, from the parameter table */
  cJSON *def = cJSON_AddObjectToObject(d, "defaults");
  static const int shown[] = {GEO_P_CELLS, GEO_P_LEVEL, GEO_P_REVS, GEO_P_THETA_D,
                              GEO_P_THETA_S};
  for (size_t i = 0; i < sizeof shown / sizeof shown[0]; i++) {
    const tm_param *p = &geo_params[shown[i]];
    char key[64];
    snprintf(key, sizeof key, "%s", p->pointer + 1);
    for (char *c = key; *c; c++)
      if (*c == '/') *c = '.';
    tm_json_set_num(def, key, p->def);
  }
  cJSON_AddBoolToObject(d, "deterministic", 1);
  /* What tests/conformance holds the engine to. */
  cJSON *pr = cJSON_AddObjectToObject(d, "promises");
  cJSON_AddBoolToObject(pr, "deterministic", 1);
  cJSON_AddBoolToObject(pr, "thread_count_invariant", 1);
  return d;
}

/* ---- checkpoints ---------------------------------------------------------- */

/* What a step changes and init does not rebuild: the generator, the run's
 * counters and records, the grid's cells and surface, the snapshots taken. */
static tm_status geo_save(const void *state, unsigned char **data, size_t *len) {
  const geo_state *s = state;
  /* during the set-up there is nothing a restore could not rebuild: no
   * checkpoint (the driver skips it) */
  if (s->setup != SETUP_READY) return TM_ENOMEM;
  const geo_grid *g = &s->g;
  tm_ckw b = {0};
  size_t rs = gsl_rng_size(s->rng), ncell = (size_t)g->nx * (size_t)g->ny;
  TM_CKW(&b, rs);
  tm_ckw_put(&b, gsl_rng_state(s->rng), rs);
  TM_CKW(&b, s->turned_deg);
  TM_CKW(&b, s->avalanches);
  TM_CKW(&b, s->delta_sum_deg);
  TM_CKW(&b, s->c_old);
  TM_CKW(&b, s->c_new);
  TM_CKW(&b, s->phi_old);
  TM_CKW(&b, s->next_rev);
  TM_CKW(&b, s->next_snap);
  TM_CKW(&b, s->ns);
  tm_ckw_put(&b, s->sx, (size_t)s->ns * sizeof *s->sx);
  tm_ckw_put(&b, s->sy, (size_t)s->ns * sizeof *s->sy);
  TM_CKW(&b, s->np);
  tm_ckw_put(&b, s->px, (size_t)s->np * sizeof *s->px);
  tm_ckw_put(&b, s->py, (size_t)s->np * sizeof *s->py);
  TM_CKW(&b, ncell);
  tm_ckw_put(&b, g->cell, ncell);
  TM_CKW(&b, g->phi);
  TM_CKW(&b, g->co);
  TM_CKW(&b, g->so);
  TM_CKW(&b, g->t_key);
  TM_CKW(&b, g->t_idx);
  TM_CKW(&b, g->pairs);
  TM_CKW(&b, g->unlike);
  TM_CKW(&b, g->wedge_cells);
  bool touched = g->touched != NULL;
  TM_CKW(&b, touched);
  if (touched) tm_ckw_put(&b, g->touched, ncell);
  /* A non-convex run's arch and void bookkeeping (nc.c) is not in this
   * format: such a run takes no checkpoint and starts over after a restart
   * (the same result, only later). */
  if (g->nc) {
    free(b.p);
    return TM_EINVAL;
  }
  TM_CKW(&b, s->n_core);
  tm_ckw_put(&b, s->core_x, (size_t)s->n_core * sizeof *s->core_x);
  tm_ckw_put(&b, s->core_y, (size_t)s->n_core * sizeof *s->core_y);
  TM_CKW(&b, s->n_void);
  tm_ckw_put(&b, s->void_x, (size_t)s->n_void * sizeof *s->void_x);
  tm_ckw_put(&b, s->void_n, (size_t)s->n_void * sizeof *s->void_n);
  TM_CKW(&b, s->n_void_a);
  tm_ckw_put(&b, s->void_a_x, (size_t)s->n_void_a * sizeof *s->void_a_x);
  tm_ckw_put(&b, s->void_a, (size_t)s->n_void_a * sizeof *s->void_a);
  TM_CKW(&b, s->n_snaps_taken);
  for (int i = 0; i < s->n_snaps_taken; i++) {
    TM_CKW(&b, s->snap_size[i]);
    TM_CKW(&b, s->snap_at[i]);
    tm_ckw_put(&b, s->snap_png[i], s->snap_size[i]);
  }
  if (s->cfg.want_lacey) { /* only then: other runs' bytes stay as they were */
    TM_CKW(&b, s->n_lac);
    tm_ckw_put(&b, s->lac_x, (size_t)s->n_lac * sizeof *s->lac_x);
    tm_ckw_put(&b, s->lac_y, (size_t)s->n_lac * sizeof *s->lac_y);
  }
  if (b.failed) {
    free(b.p);
    return TM_ENOMEM;
  }
  *data = b.p;
  *len = b.len;
  return TM_OK;
}

/* Reads a pair of n-double arrays (x then y, sharing one capacity). */
static bool geo_get_pair(tm_ckr *r, double **x, double **y, long *cap, long n) {
  if (n < 0 || (size_t)n > (r->len - r->pos) / (2 * sizeof(double))) return !(r->bad = true);
  long c = n > *cap ? n : *cap;
  double *nx = realloc(*x, (size_t)(c ? c : 1) * sizeof *nx);
  if (nx) *x = nx;
  double *ny = nx ? realloc(*y, (size_t)(c ? c : 1) * sizeof *ny) : NULL;
  if (ny) *y = ny;
  if (!nx || !ny) return !(r->bad = true);
  *cap = c;
  return tm_ckr_get(r, nx, (size_t)n * sizeof *nx) && tm_ckr_get(r, ny, (size_t)n * sizeof *ny);
}

static tm_status geo_restore(void *state, const unsigned char *data, size_t len) {
  geo_state *s = state;
  geo_grid *g = &s->g;
  tm_errors e = {0};
  tm_status su = geo_setup_all(s, &e); /* the grid the bytes overwrite */
  tm_errors_free(&e);
  if (su != TM_OK) return TM_EINVAL;
  tm_ckr r = {data, len, 0, false};
  size_t rs = 0, ncell = 0;
  TM_CKR(&r, rs);
  if (rs != gsl_rng_size(s->rng)) return TM_EINVAL;
  tm_ckr_get(&r, gsl_rng_state(s->rng), rs);
  TM_CKR(&r, s->turned_deg);
  TM_CKR(&r, s->avalanches);
  TM_CKR(&r, s->delta_sum_deg);
  TM_CKR(&r, s->c_old);
  TM_CKR(&r, s->c_new);
  TM_CKR(&r, s->phi_old);
  TM_CKR(&r, s->next_rev);
  TM_CKR(&r, s->next_snap);
  long ns = 0, np = 0;
  TM_CKR(&r, ns);
  if (!geo_get_pair(&r, &s->sx, &s->sy, &s->cap_s, ns)) return TM_EINVAL;
  s->ns = ns;
  TM_CKR(&r, np);
  if (!geo_get_pair(&r, &s->px, &s->py, &s->cap_p, np)) return TM_EINVAL;
  s->np = np;
  TM_CKR(&r, ncell);
  if (r.bad || ncell != (size_t)g->nx * (size_t)g->ny) return TM_EINVAL;
  tm_ckr_get(&r, g->cell, ncell);
  TM_CKR(&r, g->phi);
  TM_CKR(&r, g->co);
  TM_CKR(&r, g->so);
  TM_CKR(&r, g->t_key);
  TM_CKR(&r, g->t_idx);
  TM_CKR(&r, g->pairs);
  TM_CKR(&r, g->unlike);
  TM_CKR(&r, g->wedge_cells);
  bool touched = false;
  TM_CKR(&r, touched);
  if (touched != (g->touched != NULL)) return TM_EINVAL;
  if (touched) tm_ckr_get(&r, g->touched, ncell);
  if (g->nc) return TM_EINVAL;
  long nco = 0, nvo = 0, nva = 0;
  TM_CKR(&r, nco);
  if (!geo_get_pair(&r, &s->core_x, &s->core_y, &s->cap_core, nco)) return TM_EINVAL;
  s->n_core = nco;
  TM_CKR(&r, nvo);
  if (!geo_get_pair(&r, &s->void_x, &s->void_n, &s->cap_void, nvo)) return TM_EINVAL;
  s->n_void = nvo;
  TM_CKR(&r, nva);
  if (!geo_get_pair(&r, &s->void_a_x, &s->void_a, &s->cap_void_a, nva)) return TM_EINVAL;
  s->n_void_a = nva;
  int n = 0;
  TM_CKR(&r, n);
  if (r.bad || n < 0 || n > GEO_MAX_SNAPSHOTS) return TM_EINVAL;
  for (int i = 0; i < s->n_snaps_taken; i++) {
    free(s->snap_png[i]);
    s->snap_png[i] = NULL;
  }
  s->n_snaps_taken = 0;
  for (int i = 0; i < n; i++) {
    size_t sz = 0;
    double at = 0;
    TM_CKR(&r, sz);
    TM_CKR(&r, at);
    if (r.bad || sz > r.len - r.pos) return TM_EINVAL;
    unsigned char *png = malloc(sz ? sz : 1);
    if (!png) return TM_ENOMEM;
    tm_ckr_get(&r, png, sz);
    s->snap_png[i] = png;
    s->snap_size[i] = sz;
    s->snap_at[i] = at;
    s->n_snaps_taken = i + 1;
  }
  if (s->cfg.want_lacey) {
    long nl = 0;
    TM_CKR(&r, nl);
    if (!geo_get_pair(&r, &s->lac_x, &s->lac_y, &s->cap_lac, nl)) return TM_EINVAL;
    s->n_lac = nl;
  }
  return r.bad || r.pos != r.len ? TM_EINVAL : TM_OK;
}

const tm_engine_ops tm_engine_geometric = {
    .name = "geometric",
    .title = "2-D wedge-mapping model of mixing in slowly rotated containers",
    .describe = geo_describe,
    .validate = geo_validate,
    .estimate = geo_estimate,
    .init = geo_init,
    .step = geo_step,
    .observe = NULL,
    .finish = geo_finish,
    .destroy = geo_destroy,
    .save = geo_save,
    .restore = geo_restore,
};
