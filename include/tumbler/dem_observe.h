/* The observer of a particle bed, shared by the dem and hybrid engines: the
 * series (kinetic energy, Lacey, segregation, repose angle, core,
 * interface_angle), the snapshots (PNG, VTK) and the summary keys they leave,
 * computed from plain bed arrays so that an engine need not hold a
 * tm_dem_system to be observed. Only what the scene asks for is computed or
 * allocated (the core bookkeeping exists only with "core" or
 * "interface_angle").
 *
 * core: the particles that have never been in the flowing layer since the
 * first sample (after settling), as the geometric engine's core is the
 * material that never entered a wedge. A particle leaves the core (for good)
 * when the distance to one of its reference neighbours (centres closer than
 * 1.25 (ri + rj) at the first sample) has changed by more than half their
 * mean diameter (ri + rj) / 2: flowing breaks neighbourhoods, a solid-body
 * turn of the container or a slow rigid precession of the core does not. A
 * particle with fewer than two reference neighbours (a rattler) leaves when
 * it has moved more than its own diameter in the container frame. Series
 * "core": the solid-volume share of the bed still in the core (1 at the
 * first sample; the geometric engine's "core" series is the same share of
 * cells); summary core_bed_fraction (last sample) and core_fraction =
 * core_bed_fraction x the settled mass (area) fraction of the bed, i.e. the
 * core's share of the container, the geometric engine's core_fraction.
 *
 * interface_angle: at the first sample the bed is split by the vertical line
 * through the container's axis (lab frame) into a tracer (x < 0) and the
 * rest. At every sample, within the core: the direction from the tracer's
 * centroid to the rest's centroid, in the container frame, against its
 * direction at the first sample (degrees, unwrapped, positive in the sense
 * of rotation): the rotation of the interface inside the core relative to
 * the container, i.e. the precession angle (paper Figures 15-16). NAN (no
 * point) while either side holds fewer than 5 core particles. */
#ifndef TUMBLER_DEM_OBSERVE_H
#define TUMBLER_DEM_OBSERVE_H

#include <stdint.h>

#include "tumbler/dem_scene.h"
#include "tumbler/engine.h"

/* One look at a bed: n particles in the lab frame. */
typedef struct {
  int n;
  const double *xr;         /* 4n: x, y, z, radius (lab frame) */
  const int32_t *species;   /* n */
  const int32_t *id;        /* n persistent ids 0..n-1, NULL: the index is the id */
  const double *v;          /* 4n lab velocities (x, y, z, ignored), NULL: zero */
  double angle;             /* container angle (rad): lab = R(angle) container */
  double revolutions;       /* the series' x */
  double fill_mass;         /* settled area fraction of the bed (for core_fraction) */
} tm_dem_bed;

/* What only the engine knows (called with the ctx given to
 * tm_dem_observer_sample). kinetic_energy is required with the
 * kinetic_energy output; repose_deg NULL: the column-top fit of
 * tm_dem_bed_repose_deg on the bed's lab arrays. */
typedef struct {
  double (*kinetic_energy)(void *ctx);
  double (*repose_deg)(void *ctx);
} tm_dem_observer_hooks;

typedef struct tm_dem_observer tm_dem_observer;

/* An observer of scene c (kept by pointer: it must outlive the observer)
 * for an engine named `engine` ("dem", "hybrid": the snapshot caption).
 * NULL on allocation failure. */
tm_dem_observer *tm_dem_observer_create(const tm_dem_scene *c, const char *engine,
                                        const tm_dem_observer_hooks *hooks);
void tm_dem_observer_destroy(tm_dem_observer *o);

/* An observation point: appends the requested series at b->revolutions
 * (repose only once it has turned, b->revolutions > 0). The first call
 * with core or interface_angle requested takes the reference. TM_OK or
 * TM_ENOMEM. */
tm_status tm_dem_observer_sample(tm_dem_observer *o, const tm_dem_bed *b, void *hook_ctx,
                                 tm_result *res);
/* Snapshot k of the scene (PNG and/or VTK artifacts, as requested). */
tm_status tm_dem_observer_snapshot(tm_dem_observer *o, const tm_dem_bed *b, int k,
                                   tm_result *res);
/* The summary keys of the last sample: lacey_final, segregation_final,
 * repose_angle_deg, and with core: core_bed_fraction, core_fraction,
 * core_method; with interface_angle: interface_angle_final_deg. */
void tm_dem_observer_summary(const tm_dem_observer *o, cJSON *summary);
/* Marks the outputs computed (tm_result_mark_output). */
void tm_dem_observer_mark(const tm_dem_observer *o, tm_result *res);

/* Last values (NAN before a sample), for engines and tests. */
double tm_dem_observer_core(const tm_dem_observer *o);
double tm_dem_observer_interface_deg(const tm_dem_observer *o);

/* The measures on plain arrays (dem's tm_dem_scene_* take a system). */
double tm_dem_bed_repose_deg(int n, const double *xr);
tm_status tm_dem_bed_snapshot_png(const tm_dem_scene *c, const tm_dem_bed *b, const char *engine,
                                  unsigned char **png, size_t *size);
tm_status tm_dem_bed_vtk(const tm_dem_bed *b, unsigned char **out, size_t *size);

#endif
