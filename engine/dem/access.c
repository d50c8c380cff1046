/* Accessors of the opaque particle system (tumbler/dem.h): what another
 * engine (the hybrid) and the tests read and change without the layout. */
#include <string.h>

#include "dem_kernel.h"

int tm_dem_count(const tm_dem_system *s) { return s->n; }
int tm_dem_capacity(const tm_dem_system *s) { return s->cap; }
/* The passive frozen particles turn lazily: bring them up to date before
 * anyone reads them (the system is logically unchanged). */
const double *tm_dem_positions(const tm_dem_system *s) {
  dem_sync((tm_dem_system *)s);
  return s->xr;
}
const double *tm_dem_velocities(const tm_dem_system *s) {
  dem_sync((tm_dem_system *)s);
  return s->vm;
}
const double *tm_dem_spins(const tm_dem_system *s) {
  dem_sync((tm_dem_system *)s);
  return s->wi;
}
const double *tm_dem_forces_now(const tm_dem_system *s) { return s->ft; }
const double *tm_dem_masses(const tm_dem_system *s) { return s->mass; }
const int32_t *tm_dem_species(const tm_dem_system *s) { return s->species; }
const int32_t *tm_dem_tags(const tm_dem_system *s) { return s->tag; }
const uint8_t *tm_dem_frozen_flags(const tm_dem_system *s) { return s->frozen; }

int tm_dem_index_of(const tm_dem_system *s, int tag) {
  return tag >= 0 && tag < s->n ? s->index_of_tag[tag] : -1;
}

void tm_dem_set_position(tm_dem_system *s, int i, double x, double y, double z) {
  if (i < 0 || i >= s->n) return;
  dem_sync(s);
  double *p = s->xr + 4 * i;
  p[0] = x, p[1] = y, p[2] = z;
  if (s->frozen[i]) {
    /* its place in the frozen grid moves too */
    if (s->fg_valid && s->fg_npending < s->cap) s->fg_pending[s->fg_npending++] = s->tag[i];
    else s->fg_valid = 0;
    s->need_rebuild = 1;
  }
}

void tm_dem_set_velocity(tm_dem_system *s, int i, double vx, double vy, double vz) {
  if (i < 0 || i >= s->n) return;
  dem_sync(s);
  double *v = s->vm + 4 * i;
  v[0] = vx, v[1] = vy, v[2] = vz;
}

void tm_dem_set_spin(tm_dem_system *s, int i, double wx, double wy, double wz) {
  if (i < 0 || i >= s->n) return;
  dem_sync(s);
  double *w = s->wi + 4 * i;
  w[0] = wx, w[1] = wy, w[2] = wz;
}

static inline void turn(double *p, double c, double sn) {
  double x = c * p[0] - sn * p[1], y = sn * p[0] + c * p[1];
  p[0] = x, p[1] = y;
}

void tm_dem_rotate(tm_dem_system *s, double angle, const int *idx, int count) {
  double c = cos(angle), sn = sin(angle);
  if (!idx) {
    /* the passive ones take the turn lazily, like the container's */
    for (int i = 0; i < s->na; i++) {
      turn(s->xr + 4 * i, c, sn);
      turn(s->vm + 4 * i, c, sn);
      turn(s->wi + 4 * i, c, sn);
      turn(s->x0 + 3 * i, c, sn);
      for (int q = 0; q < TM_DEM_WALL_SLOTS; q++)
        turn(s->whist + 3 * (TM_DEM_WALL_SLOTS * (size_t)i + q), c, sn);
    }
    if (s->na < s->n) {
      /* velocities of the passive ones are omega x r at sync: turn the
       * positions only, through the pending angle */
      s->passive_turn += angle;
    }
    s->fz_angle += angle;
    size_t np = tm_dem_pairs(s);
    for (size_t k = 0; k < np; k++) turn(s->nb_s + 3 * k, c, sn);
    return;
  }
  dem_sync(s);
  for (int k = 0; k < count; k++) {
    int i = idx[k];
    if (i < 0 || i >= s->n) continue;
    turn(s->xr + 4 * i, c, sn);
    turn(s->vm + 4 * i, c, sn);
    turn(s->wi + 4 * i, c, sn);
    if (s->frozen[i]) s->fg_valid = 0; /* rebin the frozen ones */
  }
  s->need_rebuild = 1;
}

void tm_dem_stop(tm_dem_system *s) {
  dem_sync(s);
  for (int i = 0; i < s->n; i++) {
    double *v = s->vm + 4 * i, *w = s->wi + 4 * i;
    v[0] = v[1] = v[2] = 0;
    w[0] = w[1] = w[2] = 0;
  }
}

double tm_dem_kinetic_mobile(const tm_dem_system *s) {
  double k = 0;
  /* mobile ones sit in the prefix, unless released since the last rebuild */
  int end = s->join_scan ? s->n : s->na;
  for (int i = 0; i < end; i++) {
    if (s->frozen[i]) continue;
    const double *v = s->vm + 4 * i, *w = s->wi + 4 * i;
    k += 0.5 * s->mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
         0.5 / w[3] * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  }
  return k;
}

void tm_dem_invalidate(tm_dem_system *s) { s->need_rebuild = 1; }

void tm_dem_set_perm_callback(tm_dem_system *s,
                              void (*fn)(void *user, const int32_t *perm, int n), void *user) {
  s->user_perm = fn;
  s->user = user;
}

long tm_dem_steps(const tm_dem_system *s) { return s->steps; }
long tm_dem_team_steps(const tm_dem_system *s) { return s->team_steps; }
long tm_dem_rebuilds(const tm_dem_system *s) { return s->rebuilds; }
double tm_dem_time(const tm_dem_system *s) { return s->time; }
int tm_dem_threads(const tm_dem_system *s) { return s->nthreads; }
long tm_dem_work(const tm_dem_system *s) { return s->work; }

long tm_dem_pairs(const tm_dem_system *s) {
  return s->nb_j && s->na ? (long)s->nb_start[s->na] : 0;
}

long tm_dem_contacts(const tm_dem_system *s) {
  long touch = 0;
  if (!s->nb_j) return 0;
  for (int i = 0; i < s->na; i++)
    for (int k = s->nb_start[i]; k < s->nb_start[i + 1]; k++) {
      const double *a = s->xr + 4 * i, *b = s->xr + 4 * s->nb_j[k];
      double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2], rs = a[3] + b[3];
      if (dx * dx + dy * dy + dz * dz < rs * rs) touch++;
    }
  return touch;
}

void tm_dem_set_frozen_many(tm_dem_system *s, const int *idx, int count, int frozen) {
  if (!idx) {
    for (int i = 0; i < s->n; i++) tm_dem_set_frozen(s, i, frozen);
    return;
  }
  for (int k = 0; k < count; k++) tm_dem_set_frozen(s, idx[k], frozen);
}
