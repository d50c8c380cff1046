/* Private header of the geometric (2-D wedge-mapping) engine: the parsed scene,
 * the run state, and the plain-array kernels (grid, avalanche, interface, fit)
 * that the engine file drives. Nothing here is public API. */
#ifndef TUMBLER_GEO_H
#define TUMBLER_GEO_H

#include <cjson/cJSON.h>
#include <gsl/gsl_rng.h>
#include <stdbool.h>
#include <stdint.h>

#include "param.h"
#include "tumbler/engine.h"
#include "tumbler/geometry.h"

#define GEO_MAX_SNAPSHOTS 64
#define GEO_MAX_REGION 256

enum { GEO_LAYOUT_SIDE, GEO_LAYOUT_TOP, GEO_LAYOUT_REGION };

/* The rows of the engine's parameter table (config.c, engine/param.h). */
enum {
  GEO_P_SHAPE, GEO_P_RADIUS, GEO_P_SIDES, GEO_P_INNER, GEO_P_ARMS, GEO_P_BEND,
  GEO_P_B_COUNT, GEO_P_B_DEPTH, GEO_P_B_WIDTH, GEO_P_B_DIR, GEO_P_LEVEL, GEO_P_MASS,
  GEO_P_DIRECTION, GEO_P_REVS, GEO_P_RPM, GEO_P_THETA_D, GEO_P_THETA_S, GEO_P_DELTA,
  GEO_P_SPREAD, GEO_P_BL_DEPTH, GEO_P_BL_DIAM, GEO_P_LAYOUT, GEO_P_CELLS, GEO_P_PIXELS,
  GEO_P_LACEY_CELL, GEO_P_LACEY_PPC,
  GEO_P_COUNT
};
extern const tm_param geo_params[GEO_P_COUNT];
extern const int geo_param_count;
/* The names the reader accepts at /outputs and /container/shape (describe). */
extern const char *const geo_output_names[];
extern const char *const geo_shape_names[];

/* Everything the engine reads from a scene, with defaults applied. */
typedef struct {
  tm_shape shape;          /* container in its resting orientation, centroid at 0 */
  int shape_kind;          /* 0 circle, 1 regular polygon, 2 polygon, 3 bent star */
  int sides;               /* regular polygon side count */
  double level, mass_fraction; /* fill, both always set */
  int direction;           /* +1 cw container rotation (surface normal turns ccw
                              in the container frame), -1 ccw */
  double revolutions;      /* > 0 */
  double rpm;              /* 0 = no time axis */
  double delta_deg;        /* mean avalanche step */
  double delta_spread_deg; /* standard deviation per avalanche (0 = fixed) */
  double static_deg;       /* static angle of repose (the flow's reach in
                              non-convex containers) */
  double bl_depth;         /* boundary layer depth in metres (0 = off) */
  double bl_diameters, particle_diameter;
  int layout;
  int n_region;
  tm_vec2 region[GEO_MAX_REGION];
  int cells;               /* cells across the container */
  int n_snap;
  double snap_rev[GEO_MAX_SNAPSHOTS];
  int snap_pixels;
  unsigned long seed;
  bool want_interface, want_efficiency, want_core, want_snapshots, want_wedges, want_voids;
  bool baffled;            /* circle or regular polygon carrying baffles */
  bool want_lacey;         /* output lacey: the grid Lacey index (lacey.c) */
  double lacey_cell;       /* its sample-cell side, m */
  double lacey_ppc;        /* particles in a full sample cell (random mixture) */
} geo_config;

/* Parses and checks a scene (robust to any input). Adds one error per invalid
 * field; returns TM_OK or TM_EINVAL. */
tm_status geo_config_parse(const cJSON *scene, geo_config *cfg, tm_errors *errs);

/* ---- the grid ----------------------------------------------------------- */

/* Cell states. Species are 0..1; the grid has a one-cell border of WALL so the
 * 4-neighbours of an inside cell always exist. */
#define GEO_WALL ((int8_t)-2)
#define GEO_FREE ((int8_t)-1)
/* Free space sealed under an overhang (non-convex containers only): not
 * available to the bed until its arch collapses or it meets the open air. */
#define GEO_VOID ((int8_t)-3)

typedef struct {
  double key;  /* projection on the new surface normal, in cell units */
  int32_t idx; /* cell index: the deterministic tie-break */
  int32_t occ; /* bit 0: occupied before the avalanche; bit 1: in the new set */
} geo_cand;

/* A run of cells along one row (ids id .. id+n-1) that all leave or all join
 * the bed: copied with memcpy, their neighbour pairs counted 16 at a time. */
typedef struct {
  int32_t id, n;
} geo_run;

typedef struct {
  int nx, ny;          /* grid incl. border */
  double h;            /* cell size, m */
  double x0, y0;       /* container-frame coordinates of cell (0,0)'s centre */
  int8_t *cell;        /* nx*ny states */
  int32_t *row_lo, *row_hi; /* per row: first/last inside cell (empty: lo > hi) */
  long inside;         /* cells inside the container */
  long occupied;       /* M: constant */
  long count1;         /* cells of species 1: constant */
  /* Exact rank threshold of the current set: every occupied cell has
   * (key, idx) <= (t_key, t_idx) along the current normal, every free one >. */
  double phi;          /* current surface normal angle (radians) */
  double co, so;       /* cos/sin of phi, exactly as used for the keys */
  double t_key;
  int32_t t_idx;
  /* Interface counters, kept exact incrementally. */
  long pairs;          /* occupied-occupied 4-neighbour pairs */
  long unlike;         /* of those, pairs of different species */
  /* Scratch, sized once. */
  geo_cand *cand, *scratch;
  long cap_cand, cap_scratch;
  /* Leaving / joining cells of the last avalanche: the wedges' interiors as
   * row runs, the cells near the surfaces one by one in up[] / down[].
   * n_moved / n_down count both (runs and single cells). */
  int32_t *up, *down;
  long n_up1, n_down1;  /* single cells in up[] / down[] */
  long n_moved, n_down, cap_moved, cap_down;
  geo_run *up_run, *down_run;
  long n_up_run, n_down_run, cap_up_run, cap_down_run;
  int32_t *layer;      /* boundary-layer cells of the last avalanche */
  double *layer_d;     /* their depth below the old surface (cells) */
  long n_layer, cap_layer, cap_layer_d;
  double wedge_cells;  /* cells moved so far (upper-wedge cells, summed) */
  int8_t *tmp_species; long cap_tmp;
  uint8_t *touched;    /* core tracking (NULL unless wanted): 1 once material
                          from a wedge or the boundary layer sat here */
  /* ---- non-convex containers (nc.c; all zero/NULL for convex ones) ---- */
  int nc;              /* the container is non-convex: avalanches take nc.c */
  uint8_t *role;       /* per-cell scratch of an avalanche (0 when idle) */
  int32_t *nc_leave, *nc_join, *nc_void, *nc_stack, *nc_bucket;
  long cap_leave, cap_join, cap_void, cap_stack, cap_bucket;
  long n_void_list;    /* ids in nc_void (some may have stopped being VOID) */
  long void_cells;     /* cells in the VOID state now */
  long voids_formed;   /* cells sealed so far */
  long arches_collapsed, voids_opened; /* void components so far */
  long shifted_cells;  /* cell moves made by collapses (core shifts) */
  double ox, oy;       /* the container's centroid (rotation axis), cell units */
  int32_t *nc_anom;    /* free cells below the level made by the arches since
                          the last avalanche (dents, opened voids) */
  long n_anom, cap_anom;
  double nc_level;     /* last level's key relative to the centroid (cells) */
  double nc_theta_s;   /* static angle (rad) and rotation sense (+1 cw, -1 ccw)
                          for the flow's reach; nc_dir 0: 52 deg, cw */
  int nc_dir;
  int nc_have_level;
  int32_t *line_occ, *line_air; /* per row, then per column (ny + nx): bed and
                                   free (not void) cells, so a level search
                                   skips lines with nothing to list */
} geo_grid;

tm_status geo_grid_build(geo_grid *g, const tm_shape *s, int cells);
/* Cells of the grid inside the container (what geo_grid_build counts,
 * without allocating the grid: one chord per row, O(cells x vertices)). */
long geo_grid_inside(const tm_shape *s, int cells);
/* The bed's cell count at a mass fraction: the M lowest cells. */
long geo_grid_bed_cells(double mass_fraction, long inside);
void geo_grid_free(geo_grid *g);
/* Fills the M lowest cells (along +y, the resting orientation) and lays out
 * the species. Returns TM_EINVAL with a message if the layout yields one
 * species only. */
tm_status geo_grid_fill(geo_grid *g, const geo_config *cfg, tm_errors *errs);
/* The same two in units bounded by work (init bounded by work, #12): alloc
 * sets the grid up empty; build_rows classifies rows [j0, j1) (all rows
 * once, in order; then inside > 0 or the grid is unusable); fill_unit
 * advances the fill by about `budget` cells visited, f zeroed at first,
 * f->done at the end. The bed is the same as geo_grid_fill's. */
typedef struct {
  int stage, pos;
  long M, cur, k1, pairs, unlike;
  double c, s, cc;
  bool done;
} geo_fill;
tm_status geo_grid_alloc(geo_grid *g, const tm_shape *s, int cells);
void geo_grid_build_rows(geo_grid *g, const tm_shape *s, int j0, int j1);
tm_status geo_grid_fill_unit(geo_grid *g, const geo_config *cfg, geo_fill *f, double budget,
                             tm_errors *errs);
/* Recounts pairs/unlike over the whole bed (initialisation and tests). */
void geo_grid_count(const geo_grid *g, long *pairs, long *unlike);
/* The interface measure I = unlike / (2 p (1-p) pairs). */
double geo_grid_interface(const geo_grid *g);
/* Lacey index of the grid (lacey.c), the dem engine's measure
 * (tm_dem_lacey_index) on cells: square sample cells of side `cell` (m)
 * tiling the container's bounding box from its lower left corner, each
 * grid cell a unit of volume, a sample cell weighted by its occupied cells,
 * cells under a quarter of the fullest one not sampled; the random-mixture
 * variance p (1 - p) / n with n = ppc times the mean fill of a sampled
 * cell (ppc: particles a full sample cell holds). NAN with fewer than two
 * sampled cells or one species missing. */
double geo_grid_lacey(const geo_grid *g, const tm_shape *shape, double cell, double ppc);
/* One avalanche: turns the surface normal to phi_new, moves the upper wedge
 * into the lower one by a random permutation (rng), mixes the boundary layer
 * of depth bl (cells) within itself, updates the interface counters
 * incrementally. Cost ~ wedge (plus a band of a few cells along the surface).
 * Returns TM_OK or TM_ENOMEM. */
tm_status geo_grid_avalanche(geo_grid *g, double phi_new, double bl_cells,
                             double c_metres, gsl_rng *rng);
/* c_metres: the continuous cut n(phi_new).p = c holding the bed's area (from
 * tm_shape_cut_for_area): the band to scan is centred on it. */
/* The random map inside a wedge: rearranges a[0..n) (species 0/1) uniformly
 * at random — distributed exactly as a uniformly random permutation leaves
 * them — with ~8 random bits a cell; other values or generators without 32
 * full bits take a Fisher-Yates shuffle. Exposed for the statistical check in
 * tests/bench/geometric/bench_geo_randmap.c. */
void geo_random_map(int8_t *a, long n, gsl_rng *rng);
/* ---- non-convex containers (nc.c) ---------------------------------------
 * The rule (README "Non-convex containers"): after each turn by delta the
 * bed is the M lowest cells along the new normal among the cells the flow
 * can fill; a free cell below that level that cannot pass its air to the open
 * air above without dipping below its own height is sealed as a void; a void
 * whose highest cell has bed material (not the wall) straight above it
 * collapses: each of its cells is filled by shifting the bed one cell along
 * the line from it through the container's centroid to the free surface. */

/* Fills the M lowest cells (resting orientation), no voids. */
tm_status geo_nc_fill(geo_grid *g, long M);
/* One avalanche of the non-convex rule (see above); the moved material is
 * placed by geo_random_map. TM_OK or TM_ENOMEM. */
tm_status geo_nc_avalanche(geo_grid *g, double phi_new, double c_metres, gsl_rng *rng);
/* Current void components (4-connected VOID cells) and their cells. */
long geo_nc_void_count(geo_grid *g, long *cells);

/* Crossing-number point-in-polygon test (any simple polygon). */
int geo_point_in_polygon(const tm_vec2 *v, int n, tm_vec2 p);

/* ---- the exponential fit ------------------------------------------------- */

typedef struct {
  double k, i_inf, i0; /* I(n) = i_inf - (i_inf - i0) exp(-k n) */
  double r2, rms;      /* quality over the fitted points */
  double k_stderr;     /* standard error of k from the Jacobian, inflated for
                          serially correlated residuals (NaN if n/a) */
  int n;               /* points used */
  int at_upper_bound;  /* k is the top of the searched range: a lower bound of
                          the true rate, which the record cannot resolve */
} geo_fit;

/* Fits the model to (x[i], y[i]); robust where nothing grows (k = 0). i_inf is
 * capped at i_cap (the random-mixture value plus noise, e.g. 1.05). */
void geo_fit_exponential(const double *x, const double *y, int n, double i_cap,
                         geo_fit *fit);

#endif
