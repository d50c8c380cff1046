/* The dem engine's scene side, callable by other engines (the hybrid): read a
 * dem-style scene into a configuration (defaults applied, errors by JSON
 * pointer), build its model (contact coefficients, walls, gravity, step),
 * place the particles of the fill, settle them in bounded units of work, and
 * the scene-aware measures (Lacey, segregation, repose, snapshots, VTK).
 * A scene read here ignores its "engine" field and any object the dem engine
 * does not know (e.g. "hybrid"); the caller's own schema checks those. */
#ifndef TUMBLER_DEM_SCENE_H
#define TUMBLER_DEM_SCENE_H

#include <cjson/cJSON.h>
#include <gsl/gsl_rng.h>

#include "tumbler/dem.h"
#include "tumbler/error.h"
#include "tumbler/geometry.h"

enum { TM_DEM_CYLINDER = 0, TM_DEM_POLYGON = 1, TM_DEM_SLAB = 2, TM_DEM_OUTLINE = 3 };
enum { TM_DEM_RADIUS_FIXED = 0, TM_DEM_RADIUS_UNIFORM = 1, TM_DEM_RADIUS_NORMAL = 2 };
enum { TM_DEM_FILL_NONE = 0, TM_DEM_FILL_LEVEL = 1, TM_DEM_FILL_MASS = 2 };
#define TM_DEM_MAX_SNAP 64
/* initial.layout: as filled, or the settled bed recoloured by position */
enum { TM_DEM_LAYOUT_MIXED = 0, TM_DEM_LAYOUT_SIDE = 1, TM_DEM_LAYOUT_LAYERED = 2 };

typedef struct {
  char name[64];
  int dist;                  /* TM_DEM_RADIUS_* */
  double radius;             /* fixed radius or distribution mean */
  double rmin, rmax, rstd;   /* distribution bounds / spread */
  tm_dem_material mat;
  int has_kd;                /* damping_kd given */
  long count;                /* particles (given or from the fill) */
  double mass_fraction;      /* of the bed mass, when counts are not given */
} tm_dem_species_cfg;

/* Everything the engine reads from a scene, with defaults applied. */
typedef struct {
  int nspecies;
  tm_dem_species_cfg sp[TM_DEM_MAX_SPECIES];
  int by_count;              /* species amounts are counts */
  int shape;                 /* TM_DEM_CYLINDER, _POLYGON (regular), _SLAB, _OUTLINE (any
                                simple polygon, container.shape "polygon") */
  double radius, length;     /* m: circumradius, axial length */
  int sides;
  int end_walls_rotate;
  tm_shape cross;            /* cross-section (centroid at the origin) */
  tm_dem_profile profile;    /* TM_DEM_OUTLINE: the outline as a profile wall */
  int fill_kind;             /* TM_DEM_FILL_* */
  double fill_value;
  int lattice;               /* fill.method lattice (else pour) */
  double rpm, revolutions;
  int ccw;
  double gravity;
  int dt_auto;
  double dt_user, dt_fraction, contact_steps, skin, impact_speed;
  tm_dem_damping damping;
  double settle_max_time, settle_speed;
  int out_lacey, out_seg, out_repose, out_ke, out_snap, out_vtk;
  int out_core, out_iface;    /* core, interface_angle (tumbler/dem_observe.h) */
  int nsnap;
  double snap_rev[TM_DEM_MAX_SNAP];
  int pixels;
  int series_points;
  long seed;
  int layout;                /* TM_DEM_LAYOUT_* (initial.layout) */
  /* derived */
  long n;                    /* total particles */
  double rmax_all, rmin_all;
  double t_contact, t_rayleigh, t_damp, dt_limit, dt_auto_value, dt;
} tm_dem_scene;

/* Reads and checks a scene. Adds errors (by JSON pointer) to errs; returns
 * TM_OK or TM_EINVAL (TM_ENOMEM never: c is the caller's). */
tm_status tm_dem_scene_read(const cJSON *scene, tm_dem_scene *c, tm_errors *errs);
/* The same, also accepting the output names of extra_outputs (a NULL-ended
 * list, e.g. an engine's own outputs on top of dem's; NULL: none) in
 * "outputs"; dem's own out_* flags are set as usual, the extra ones are the
 * caller's to read. */
tm_status tm_dem_scene_read_ex(const cJSON *scene, tm_dem_scene *c, tm_errors *errs,
                               const char *const *extra_outputs);

/* Builds the contact coefficients and walls of the model (m is overwritten;
 * omega 0: the container at rest, as for settling). */
void tm_dem_scene_model(const tm_dem_scene *c, tm_dem_model *m);

/* Places c->n particles into s (which must have room: tm_dem_create(c->n)):
 * lattice from the bottom, or a jittered sparse lattice (pour) with small
 * random velocities; species shuffled with rng. TM_EINVAL with a message
 * naming the field if they do not fit. */
tm_status tm_dem_scene_fill(const tm_dem_scene *c, tm_dem_system *s, gsl_rng *rng,
                            tm_errors *errs);
/* Decides, without placing anything, whether tm_dem_scene_fill of c with a
 * fresh generator seeded from c->seed (as the dem and hybrid engines fill)
 * succeeds: TM_OK, or TM_EINVAL with the same error by JSON pointer the fill
 * would give (/fill/level, /fill/mass_fraction or /species). Costs one pass
 * over the placement lattice (beds with markedly larger particles: about a
 * dozen passes over the region). For validate. */
tm_status tm_dem_scene_fits(const tm_dem_scene *c, tm_errors *errs);

/* Creates the system (nthreads as tm_dem_create), builds the model, fills and
 * evaluates the first forces: what the dem engine does before settling.
 * On failure *s may be non-NULL (the caller destroys it). */
tm_status tm_dem_scene_build(const tm_dem_scene *c, int nthreads, gsl_rng *rng,
                             tm_dem_model *m, tm_dem_system **s, tm_errors *errs);

/* Settling, in bounded units of work (so a caller can check cancellation
 * between calls). Zero-initialise, then call tm_dem_scene_settle_step until
 * done. Settled: rms speed below dem.settle.speed after at least the free-fall
 * time across the container (or dem.settle.max_time reached). */
typedef struct {
  long steps;                /* settling steps taken */
  int settled;               /* the speed criterion was met (else max_time) */
  int done;
  double fill_level;         /* reached: height fraction of the cross-section */
  double fill_mass;          /* the same as an area fraction */
  long chunk_left;           /* internal: steps left before the next check */
} tm_dem_settle;
/* Runs at most max_particle_steps / n steps (at least one) of the settling;
 * sets st->done (and the fill reached) when it ends. The model must be at
 * rest (m->omega 0). TM_OK, or the status of tm_dem_run with why filled. */
tm_status tm_dem_scene_settle_step(const tm_dem_scene *c, tm_dem_system *s, tm_dem_model *m,
                                   tm_dem_settle *st, long max_particle_steps, char *why,
                                   size_t why_len);

/* initial.layout, shared by the dem and hybrid engines: with a layout other
 * than mixed, recolours the settled bed by position, species 0 taking its
 * count of the lowest x (side_by_side) or y (layered), then species 1, and
 * so on. xr (4 per particle, container frame) and species are indexed by
 * particle id (the fill's tag), which also breaks ties of equal coordinates,
 * so the same bed gets the same colouring whatever order a caller keeps.
 * Needs mechanically identical species (the reader refuses others), so the
 * recolouring changes no force. TM_OK, TM_ENOMEM. */
tm_status tm_dem_scene_layout(const tm_dem_scene *c, int n, const double *xr, int32_t *species);

/* Height of the free surface (m, container frame at angle 0) from the top of
 * the particles in the central columns; NAN when empty. */
double tm_dem_scene_surface_height(const tm_dem_scene *c, const tm_dem_system *s);

/* Measures (tm_dem_lacey_index and tm_dem_segregation_index of dem.h with the
 * scene's box and species; NAN with one species). */
double tm_dem_scene_lacey(const tm_dem_scene *c, const tm_dem_system *s);
double tm_dem_scene_segregation(const tm_dem_scene *c, const tm_dem_system *s);
/* Dynamic angle of repose (degrees) from a line fit of the free surface. */
double tm_dem_scene_repose_deg(const tm_dem_scene *c, const tm_dem_system *s);
/* End-view PNG at container angle `angle` (rad), coloured by species, with
 * the container outline, a legend of the species and a caption naming
 * `engine` ("dem", "hybrid"), the container, the fill and the revolution. */
tm_status tm_dem_scene_snapshot_png(const tm_dem_scene *c, const tm_dem_system *s,
                                    double angle, const char *engine, unsigned char **png,
                                    size_t *size);
/* Legacy VTK particle file (ParaView). */
tm_status tm_dem_vtk(const tm_dem_system *s, unsigned char **out, size_t *size);

#endif
