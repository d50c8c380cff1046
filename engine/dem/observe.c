/* The bed observer shared by dem and hybrid (tumbler/dem_observe.h gives the
 * definitions of core and interface_angle). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/dem.h"
#include "tumbler/dem_observe.h"
#include "tumbler/json.h"

#define OBS_K 12           /* reference neighbours kept per particle */
#define OBS_NEAR 1.25      /* neighbours: centres closer than 1.25 (ri + rj) */
#define OBS_BREAK 0.5      /* left the core: a distance changed by 0.5 (ri + rj) */
#define OBS_MIN_SIDE 5     /* interface: core particles needed on each side */

struct tm_dem_observer {
  const tm_dem_scene *c;
  char engine[16];
  tm_dem_observer_hooks h;
  double lacey, seg, repose;
  /* core bookkeeping, by particle id (only with core or interface_angle) */
  int track, nref;
  double *ref;             /* 3n container-frame positions at the reference */
  double *cur;             /* 3n container-frame positions now */
  double *rad;             /* n radii */
  int32_t *nb;             /* OBS_K per id, -1: none */
  float *nbd;              /* reference distances */
  uint8_t *out, *tracer;   /* left the core; tracer side of the interface */
  double core, iface, phi0, phi_prev, fill_mass;
  int have_phi;
};

tm_dem_observer *tm_dem_observer_create(const tm_dem_scene *c, const char *engine,
                                        const tm_dem_observer_hooks *hooks) {
  tm_dem_observer *o = calloc(1, sizeof *o);
  if (!o) return NULL;
  o->c = c;
  snprintf(o->engine, sizeof o->engine, "%s", engine ? engine : "dem");
  if (hooks) o->h = *hooks;
  o->lacey = o->seg = o->repose = o->core = o->iface = NAN;
  o->track = c->out_core || c->out_iface;
  return o;
}

void tm_dem_observer_destroy(tm_dem_observer *o) {
  if (!o) return;
  free(o->ref);
  free(o->cur);
  free(o->rad);
  free(o->nb);
  free(o->nbd);
  free(o->out);
  free(o->tracer);
  free(o);
}

double tm_dem_observer_core(const tm_dem_observer *o) { return o->core; }
double tm_dem_observer_interface_deg(const tm_dem_observer *o) { return o->iface; }

/* Container-frame positions by id into dst (3n). */
static void to_container(const tm_dem_bed *b, double *dst) {
  double ca = cos(b->angle), sa = sin(b->angle);
  for (int i = 0; i < b->n; i++) {
    const double *p = b->xr + 4 * i;
    int id = b->id ? b->id[i] : i;
    double *q = dst + 3 * id;
    q[0] = ca * p[0] + sa * p[1];
    q[1] = -sa * p[0] + ca * p[1];
    q[2] = p[2];
  }
}

/* The reference: positions, radii, tracer side, neighbour lists (a cell
 * grid of side 2 OBS_NEAR rmax over the bed's box). */
static tm_status take_reference(tm_dem_observer *o, const tm_dem_bed *b) {
  int n = b->n;
  size_t nn = (size_t)(n > 0 ? n : 1);
  o->ref = malloc(sizeof(double) * 3 * nn);
  o->cur = malloc(sizeof(double) * 3 * nn);
  o->rad = malloc(sizeof(double) * nn);
  o->nb = malloc(sizeof(int32_t) * OBS_K * nn);
  o->nbd = malloc(sizeof(float) * OBS_K * nn);
  o->out = calloc(nn, 1);
  o->tracer = calloc(nn, 1);
  if (!o->ref || !o->cur || !o->rad || !o->nb || !o->nbd || !o->out || !o->tracer)
    return TM_ENOMEM;
  o->nref = n;
  to_container(b, o->ref);
  double rmax = 0, lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int i = 0; i < n; i++) {
    const double *p = b->xr + 4 * i;
    int id = b->id ? b->id[i] : i;
    o->rad[id] = p[3];
    if (p[3] > rmax) rmax = p[3];
    o->tracer[id] = p[0] < 0; /* left of the vertical through the axis, lab frame */
  }
  for (int i = 0; i < n; i++)
    for (int k = 0; k < 3; k++) {
      double x = o->ref[3 * i + k];
      if (x < lo[k]) lo[k] = x;
      if (x > hi[k]) hi[k] = x;
    }
  for (size_t q = 0; q < OBS_K * nn; q++) o->nb[q] = -1;
  if (n < 2 || !(rmax > 0)) return TM_OK;
  double h = 2 * OBS_NEAR * rmax;
  int nc[3];
  size_t ncell = 1;
  for (int k = 0; k < 3; k++) {
    nc[k] = (int)floor((hi[k] - lo[k]) / h) + 1;
    ncell *= (size_t)nc[k];
  }
  if (ncell > 4 * nn + 64) return TM_EINVAL; /* a bed is dense; this one is not */
  int32_t *head = malloc(sizeof(int32_t) * ncell), *next = malloc(sizeof(int32_t) * nn);
  if (!head || !next) {
    free(head);
    free(next);
    return TM_ENOMEM;
  }
  for (size_t q = 0; q < ncell; q++) head[q] = -1;
  int (*cellof)[3] = malloc(sizeof(int[3]) * nn);
  if (!cellof) {
    free(head);
    free(next);
    return TM_ENOMEM;
  }
  for (int i = 0; i < n; i++) {
    for (int k = 0; k < 3; k++) cellof[i][k] = (int)floor((o->ref[3 * i + k] - lo[k]) / h);
    size_t q = ((size_t)cellof[i][2] * nc[1] + cellof[i][1]) * nc[0] + cellof[i][0];
    next[i] = head[q];
    head[q] = i;
  }
  for (int i = 0; i < n; i++) {
    int cnt = 0;
    const double *pi = o->ref + 3 * i;
    for (int dz = -1; dz <= 1; dz++)
      for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
          int x = cellof[i][0] + dx, y = cellof[i][1] + dy, z = cellof[i][2] + dz;
          if (x < 0 || y < 0 || z < 0 || x >= nc[0] || y >= nc[1] || z >= nc[2]) continue;
          for (int j = head[((size_t)z * nc[1] + y) * nc[0] + x]; j >= 0; j = next[j]) {
            if (j == i || cnt >= OBS_K) continue;
            const double *pj = o->ref + 3 * j;
            double d = sqrt((pi[0] - pj[0]) * (pi[0] - pj[0]) + (pi[1] - pj[1]) * (pi[1] - pj[1]) +
                            (pi[2] - pj[2]) * (pi[2] - pj[2]));
            if (d < OBS_NEAR * (o->rad[i] + o->rad[j])) {
              o->nb[OBS_K * i + cnt] = j;
              o->nbd[OBS_K * i + cnt] = (float)d;
              cnt++;
            }
          }
        }
  }
  free(cellof);
  free(head);
  free(next);
  return TM_OK;
}

static double dist3(const double *a, const double *b) {
  return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
              (a[2] - b[2]) * (a[2] - b[2]));
}

/* Updates the core set and measures the core and the interface angle. */
static void track(tm_dem_observer *o, const tm_dem_bed *b) {
  int n = o->nref;
  to_container(b, o->cur);
  for (int i = 0; i < n; i++) {
    if (o->out[i]) continue;
    const int32_t *nb = o->nb + OBS_K * i;
    int cnt = 0, broke = 0;
    for (int k = 0; k < OBS_K && nb[k] >= 0; k++) {
      int j = nb[k];
      cnt++;
      double d = dist3(o->cur + 3 * i, o->cur + 3 * j);
      if (fabs(d - o->nbd[OBS_K * i + k]) > OBS_BREAK * (o->rad[i] + o->rad[j])) broke = 1;
    }
    if (cnt < 2 && dist3(o->cur + 3 * i, o->ref + 3 * i) > 2 * o->rad[i]) broke = 1;
    if (broke) {
      o->out[i] = 1;
      /* a broken pair takes both out */
      for (int k = 0; k < OBS_K && nb[k] >= 0; k++) {
        int j = nb[k];
        double d = dist3(o->cur + 3 * i, o->cur + 3 * j);
        if (fabs(d - o->nbd[OBS_K * i + k]) > OBS_BREAK * (o->rad[i] + o->rad[j])) o->out[j] = 1;
      }
    }
  }
  double vin = 0, vall = 0, c[2][2] = {{0, 0}, {0, 0}};
  int side[2] = {0, 0};
  for (int i = 0; i < n; i++) {
    double r = o->rad[i], v = r * r * r;
    vall += v;
    if (o->out[i]) continue;
    vin += v;
    int t = o->tracer[i];
    c[t][0] += o->cur[3 * i];
    c[t][1] += o->cur[3 * i + 1];
    side[t]++;
  }
  o->core = vall > 0 ? vin / vall : NAN;
  o->iface = NAN;
  if (side[0] < OBS_MIN_SIDE || side[1] < OBS_MIN_SIDE) return;
  /* from the tracer's centroid to the rest's */
  double dx = c[0][0] / side[0] - c[1][0] / side[1], dy = c[0][1] / side[0] - c[1][1] / side[1];
  double phi = atan2(dy, dx);
  if (!o->have_phi) {
    o->have_phi = 1;
    o->phi0 = o->phi_prev = phi;
  }
  while (phi - o->phi_prev > M_PI) phi -= 2 * M_PI;
  while (phi - o->phi_prev < -M_PI) phi += 2 * M_PI;
  o->phi_prev = phi;
  o->iface = (o->c->ccw ? 1 : -1) * (phi - o->phi0) * 180 / M_PI;
}

tm_status tm_dem_observer_sample(tm_dem_observer *o, const tm_dem_bed *b, void *ctx,
                                 tm_result *res) {
  const tm_dem_scene *c = o->c;
  double x = b->revolutions;
  if (c->out_ke && o->h.kinetic_energy)
    tm_series_add(tm_result_series(res, "kinetic_energy", "revolutions", "J"), x,
                  o->h.kinetic_energy(ctx));
  if (c->out_lacey) {
    double R = c->radius, lo[3] = {-R, -R, 0}, hi[3] = {R, R, c->length};
    o->lacey = b->n >= 2 && c->nspecies >= 2
                   ? tm_dem_lacey_index(b->n, b->xr, b->species, 0, tm_dem_lacey_cell(b->n, b->xr),
                                        lo, hi, NULL)
                   : NAN;
    if (isfinite(o->lacey))
      tm_series_add(tm_result_series(res, "lacey", "revolutions", "Lacey index"), x, o->lacey);
  }
  if (c->out_seg) {
    /* the small species: smallest mean radius, species 0 on a tie */
    int small = 0;
    for (int k = 1; k < c->nspecies; k++)
      if (c->sp[k].radius < c->sp[small].radius) small = k;
    o->seg = b->n >= 2 && c->nspecies >= 2 ? tm_dem_segregation_index(b->n, b->xr, b->species, small)
                                          : NAN;
    if (isfinite(o->seg))
      tm_series_add(tm_result_series(res, "segregation", "revolutions",
                                     "radial segregation index"), x, o->seg);
  }
  if (c->out_repose && x > 0) {
    o->repose = o->h.repose_deg ? o->h.repose_deg(ctx) : tm_dem_bed_repose_deg(b->n, b->xr);
    if (isfinite(o->repose))
      tm_series_add(tm_result_series(res, "repose_angle", "revolutions", "degrees"), x, o->repose);
  }
  if (o->track) {
    o->fill_mass = b->fill_mass;
    if (!o->nref && b->n > 0) {
      tm_status st = take_reference(o, b);
      if (st != TM_OK) return st;
    }
    if (b->n != o->nref) return TM_OK; /* particles lost or added: not the same bed */
    track(o, b);
    if (c->out_core && isfinite(o->core))
      tm_series_add(tm_result_series(res, "core", "revolutions", "bed_fraction_never_flowed"), x,
                    o->core);
    if (c->out_iface && isfinite(o->iface))
      tm_series_add(tm_result_series(res, "interface_angle", "revolutions",
                                     "degrees, in the container frame, in the sense of rotation"),
                    x, o->iface);
  }
  return TM_OK;
}

tm_status tm_dem_observer_snapshot(tm_dem_observer *o, const tm_dem_bed *b, int k,
                                   tm_result *res) {
  const tm_dem_scene *c = o->c;
  char name[96];
  if (c->out_snap) {
    unsigned char *png = NULL;
    size_t size = 0;
    if (tm_dem_bed_snapshot_png(c, b, o->engine, &png, &size) == TM_OK) {
      snprintf(name, sizeof name, "snapshot-rev%g.png", c->snap_rev[k]);
      tm_result_add_artifact(res, name, "image/png", png, size);
    }
  }
  if (c->out_vtk) {
    unsigned char *v = NULL;
    size_t size = 0;
    if (tm_dem_bed_vtk(b, &v, &size) == TM_OK) {
      snprintf(name, sizeof name, "particles-rev%g.vtk", c->snap_rev[k]);
      tm_result_add_artifact(res, name, "application/vnd.vtk", v, size);
    }
  }
  return TM_OK;
}

void tm_dem_observer_summary(const tm_dem_observer *o, cJSON *sm) {
  const tm_dem_scene *c = o->c;
  if (c->out_lacey && isfinite(o->lacey)) tm_json_set_num(sm, "lacey_final", o->lacey);
  if (c->out_seg && isfinite(o->seg)) tm_json_set_num(sm, "segregation_final", o->seg);
  if (c->out_repose && isfinite(o->repose)) tm_json_set_num(sm, "repose_angle_deg", o->repose);
  double fill_mass = o->fill_mass;
  if (c->out_core && isfinite(o->core)) {
    tm_json_set_num(sm, "core_bed_fraction", o->core);
    if (isfinite(fill_mass)) tm_json_set_num(sm, "core_fraction", o->core * fill_mass);
    cJSON_AddStringToObject(sm, "core_method",
                            "particles never in the flowing layer since the first sample: "
                            "none of their neighbours (closer than 1.25 (ri + rj)) came nearer "
                            "or went further by half their mean diameter; core_fraction is the "
                            "core's share of the container (bed fraction x mass fraction)");
  }
  if (c->out_iface && isfinite(o->iface)) tm_json_set_num(sm, "interface_angle_final_deg", o->iface);
}

void tm_dem_observer_mark(const tm_dem_observer *o, tm_result *res) {
  const tm_dem_scene *c = o->c;
  if (c->out_lacey) tm_result_mark_output(res, "lacey");
  if (c->out_seg) tm_result_mark_output(res, "segregation");
  if (c->out_repose) tm_result_mark_output(res, "repose_angle");
  if (c->out_ke) tm_result_mark_output(res, "kinetic_energy");
  if (c->out_snap) tm_result_mark_output(res, "snapshots");
  if (c->out_vtk) tm_result_mark_output(res, "vtk");
  if (c->out_core) tm_result_mark_output(res, "core");
  if (c->out_iface) tm_result_mark_output(res, "interface_angle");
}
