/* The hybrid geometry (include/tumbler/hybrid.h) against constructions with
 * known answers: a synthetic bed of particles on a fine lattice below a
 * surface of known inclination (the centroid and column-top estimators must
 * find it), the surface that keeps an area (against tm_shape_area_below),
 * and the mobile-region area (against a Monte Carlo count of points and the
 * lattice count of tm_hybrid_classify). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "tumbler/hybrid.h"

static int failures;
#define CHECK(c, ...)                                  \
  do {                                                 \
    if (!(c)) {                                        \
      failures++;                                      \
      printf("FAIL %s:%d: ", __FILE__, __LINE__);      \
      printf(__VA_ARGS__);                             \
      printf("\n");                                    \
    }                                                  \
  } while (0)

/* Particles of radius r on a square lattice of spacing 2r inside the shape
 * and below the line l (container frame). */
static int lattice_bed(const tm_shape *s, const tm_hybrid_line *l, double r, double *xr, int cap) {
  int n = 0;
  double R = s->radius;
  for (double y = -R; y <= R; y += 2 * r)
    for (double x = -R; x <= R; x += 2 * r) {
      tm_vec2 p = {x, y};
      if (!tm_shape_contains(s, p)) continue;
      if (cos(l->phi) * x + sin(l->phi) * y > l->c) continue;
      if (n >= cap) return n;
      xr[4 * n] = x, xr[4 * n + 1] = y, xr[4 * n + 2] = 0, xr[4 * n + 3] = r;
      n++;
    }
  return n;
}

int main(void) {
  tm_shape shapes[2];
  tm_shape_circle(&shapes[0], 0.05);
  tm_shape_regular(&shapes[1], 6, 0.05);
  const char *names[2] = {"circle", "hexagon"};
  int cap = 200000;
  double *xr = malloc(sizeof(double) * 4 * cap);
  uint8_t *cls = malloc(cap);
  for (int k = 0; k < 2; k++) {
    const tm_shape *s = &shapes[k];
    for (int sense = -1; sense <= 1; sense += 2) {
      double theta = 0.7 * sense, incl = 27 * M_PI / 180, A = 0.4 * s->area;
      tm_hybrid_line l = tm_hybrid_surface_line(s, theta, sense, incl, A);
      /* the line keeps the area (reference: the shape's own clipping) */
      double a = tm_shape_area_below(s, l.phi, l.c);
      CHECK(fabs(a - A) < 1e-9 * s->area, "%s: area below %.10g, want %.10g", names[k], a, A);
      /* its inclination in the lab frame: normal at 90 deg + sense * incl */
      double lab = remainder(l.phi + theta - (M_PI / 2 + sense * incl), 2 * M_PI);
      CHECK(fabs(lab) < 1e-12, "%s: lab normal off by %g rad", names[k], lab);
      double r = 2.5e-4;
      int n = lattice_bed(s, &l, r, xr, cap);
      CHECK(n > 10000, "%s: lattice bed of %d particles", names[k], n);
      /* centroid estimator: exact for a straight surface up to the
       * lattice's discreteness (the tolerance: 0.2 deg, a tenth of the
       * smallest wedge angle the engine reports as a flow) */
      double b = tm_hybrid_surface_centroid(s, A, n, xr, theta, sense);
      CHECK(fabs(b - incl) < 0.2 * M_PI / 180, "%s sense %d: centroid inclination %.3f deg, want 27",
            names[k], sense, b * 180 / M_PI);
      /* column-top fit: columns of 4 radii see the lattice's steps */
      double f = tm_hybrid_surface_fit(n, xr, theta, sense, 8 * r, NULL);
      CHECK(fabs(f - incl) < 1.0 * M_PI / 180, "%s sense %d: fitted inclination %.3f deg, want 27",
            names[k], sense, f * 180 / M_PI);
      /* the split: static surface 6 deg below, boundary layer 3 mm */
      tm_hybrid_line ls = tm_hybrid_surface_line(s, theta, sense, 21 * M_PI / 180, A);
      double depth = 0.003, reach = 0.001;
      int nsh = 0, mob = tm_hybrid_classify(n, xr, &l, &ls, depth, reach, cls, &nsh);
      double am = tm_hybrid_mobile_area(s, &l, &ls, depth);
      double ar = tm_hybrid_mobile_area(s, &l, &ls, depth + reach);
      double cell = 4 * r * r; /* lattice area per particle */
      CHECK(fabs(mob * cell - am) < 0.03 * am, "%s: mobile %d particles x cell = %.4g m^2, region %.4g",
            names[k], mob, mob * cell, am);
      CHECK(fabs(nsh * cell - (ar - am)) < 0.06 * (ar - am), "%s: shell %d x cell = %.4g, band %.4g",
            names[k], nsh, nsh * cell, ar - am);
      CHECK(am > 0 && am < A && ar > am, "%s: 0 < mobile %.4g < bed %.4g", names[k], am, A);
      /* Monte Carlo count of the mobile region (a fixed LCG, 4e5 points:
       * standard error ~0.3 % of the region) */
      unsigned long long q = 12345;
      long in = 0, tot = 400000;
      double R = s->radius, cd = cos(l.phi), sd = sin(l.phi), cs = cos(ls.phi), ss = sin(ls.phi);
      for (long t = 0; t < tot; t++) {
        q = q * 6364136223846793005ULL + 1442695040888963407ULL;
        double x = R * (2.0 * (double)(q >> 11) / 9007199254740992.0 - 1);
        q = q * 6364136223846793005ULL + 1442695040888963407ULL;
        double y = R * (2.0 * (double)(q >> 11) / 9007199254740992.0 - 1);
        tm_vec2 p = {x, y};
        if (!tm_shape_contains(s, p)) continue;
        double hd = cd * x + sd * y - l.c, hs = cs * x + ss * y - ls.c;
        if (hd > 0) continue;
        if ((hd > hs ? hd : hs) > -depth) in++;
      }
      double mc = 4 * R * R * (double)in / tot;
      CHECK(fabs(mc - am) < 0.015 * am, "%s: mobile area %.5g, Monte Carlo %.5g", names[k], am, mc);
      /* a wider layer holds more */
      CHECK(tm_hybrid_mobile_area(s, &l, &ls, 2 * depth) > am, "%s: mobile area grows with depth",
            names[k]);
    }
  }
  free(xr);
  free(cls);
  printf("hybrid_geometry: %d failures\n", failures);
  return failures ? 1 : 0;
}
