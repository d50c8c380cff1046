/* The grid Lacey index (geo.h, geo_grid_lacey): the dem engine's measure on
 * the geometric grid, so both engines' mixing can be compared with one
 * measure (tests/bench/hybrid/ident.sh). With equal sizes the dem formula
 * (engine/dem/output.c) is M = (s0^2 - s^2) / (s0^2 - sR^2), s^2 the
 * volume-weighted variance of the sampled cells' fraction x of species 0
 * about its mean p, s0^2 = p (1 - p), sR^2 = p (1 - p) / n with n the mean
 * particles per sampled cell. Grid cells stand for volume; the particles a
 * sample holds are the caller's (a grid cell is not a particle). */
#include <math.h>
#include <stdlib.h>

#include "geo.h"

double geo_grid_lacey(const geo_grid *g, const tm_shape *shape, double cell, double ppc) {
  if (!(cell > 0) || !(ppc > 0) || !(g->h > 0)) return NAN;
  int bx = (int)ceil((shape->xmax - shape->xmin) / cell), by = (int)ceil((shape->ymax - shape->ymin) / cell);
  if (bx < 1) bx = 1;
  if (by < 1) by = 1;
  size_t nb = (size_t)bx * by;
  long *acc = calloc(2 * nb, sizeof(long));
  if (!acc) return NAN;
  for (int j = 1; j < g->ny - 1; j++) {
    double y = g->y0 + j * g->h;
    int qy = (int)floor((y - shape->ymin) / cell);
    if (qy < 0 || qy >= by) continue;
    for (int i = 1; i < g->nx - 1; i++) {
      int8_t c = g->cell[(size_t)j * g->nx + i];
      if (c < 0) continue;
      int qx = (int)floor((g->x0 + i * g->h - shape->xmin) / cell);
      if (qx < 0 || qx >= bx) continue;
      size_t q = (size_t)qy * bx + qx;
      acc[2 * q]++;
      acc[2 * q + 1] += c == 0;
    }
  }
  long vmax = 0;
  for (size_t q = 0; q < nb; q++)
    if (acc[2 * q] > vmax) vmax = acc[2 * q];
  double sv = 0, sva = 0;
  long cells = 0;
  for (size_t q = 0; q < nb; q++) {
    if (acc[2 * q] <= 0 || 4 * acc[2 * q] < vmax) continue;
    sv += (double)acc[2 * q];
    sva += (double)acc[2 * q + 1];
    cells++;
  }
  double pm = sv > 0 ? sva / sv : NAN, var = 0;
  for (size_t q = 0; q < nb; q++) {
    if (acc[2 * q] <= 0 || 4 * acc[2 * q] < vmax) continue;
    double x = (double)acc[2 * q + 1] / (double)acc[2 * q];
    var += (double)acc[2 * q] * (x - pm) * (x - pm);
  }
  free(acc);
  if (cells < 2 || !(pm > 0 && pm < 1)) return NAN;
  var /= sv;
  /* a full sample cell: (cell / h)^2 grid cells holding ppc particles */
  double full = (cell / g->h) * (cell / g->h), vbar = sv / (double)cells;
  double n = ppc * fmin(1.0, vbar / full);
  double s0 = pm * (1 - pm), sr = s0 / n;
  return (s0 - var) / (s0 - sr);
}
