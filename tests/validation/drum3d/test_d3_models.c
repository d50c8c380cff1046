/* drum3d reference numbers, checked independently of the engine:
 * - MODEL.md's centroid values (D = L = 1: 0.26000, 0.28981, 0.34260, 0.40384)
 *   against (a) the engine's series, (b) an explicit finite-difference solution
 *   of the diffusion equation written here, (c) the engine's Crank-Nicolson
 *   table for a uniform section;
 * - the shared geometry's exact area of a circle inside a convex polygon
 *   against the circular-segment formula and a fine polygonal disk. */
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "d3_test.h"
#include "drum3d/d3_internal.h"
#include "tumbler/geometry.h"

/* Explicit FTCS on nx cells of [0, 1], no-flux ends, marker in x < 1/2:
 * centroid at tau. Stable for dt <= h^2/2; second order in h. */
static double fd_centroid(double tau, int nx) {
  double h = 1.0 / nx, dt = 0.4 * h * h;
  int steps = (int)ceil(tau / dt);
  dt = tau / steps;
  double *c = malloc(2 * (size_t)nx * sizeof *c), *d = c + nx;
  for (int j = 0; j < nx; j++)
    c[j] = (j + 0.5) * h < 0.5 ? 1 : 0;
  for (int k = 0; k < steps; k++) {
    for (int j = 0; j < nx; j++) {
      double w = j > 0 ? c[j - 1] : c[j], e = j < nx - 1 ? c[j + 1] : c[j];
      d[j] = c[j] + dt / (h * h) * (w - 2 * c[j] + e);
    }
    double *t = c;
    c = d;
    d = t;
  }
  double num = 0, den = 0;
  for (int j = 0; j < nx; j++) {
    num += c[j] * (j + 0.5) * h;
    den += c[j];
  }
  free(c < d ? c : d);
  return num / den;
}

int main(void) {
  gsl_set_error_handler_off();
  const double tau[4] = {0.005, 0.02, 0.05, 0.1};
  const double ref[4] = {0.26000, 0.28981, 0.34260, 0.40384}; /* MODEL.md */
  for (int i = 0; i < 4; i++) {
    double s = d3_centroid_series(tau[i]);
    CHECK(fabs(s - ref[i]) < 6e-6, "series at tau=%g: %.6f vs MODEL.md %.5f",
          tau[i], s, ref[i]);
    double f = fd_centroid(tau[i], 400);
    CHECK(fabs(f - ref[i]) < 2e-5, "explicit FD (400 cells) at tau=%g: %.6f",
          tau[i], f);
    CHECK(fabs(f - s) < 2e-5, "series and FD agree at tau=%g (|d| = %.1e)",
          tau[i], fabs(f - s));
  }
  /* The short-time branch of the series (1/4 + 2 tau) joins the full sum. */
  double lo = d3_centroid_series(0.002 - 1e-12), hi = d3_centroid_series(0.002);
  CHECK(fabs(lo - hi) < 1e-11,
        "short-time branch continuous at tau=0.002 (%.2e)", fabs(lo - hi));
  CHECK(fabs(d3_centroid_series(3.0) - 0.5) < 1e-12, "fully mixed at tau=3");

  /* Crank-Nicolson table with uniform areas reproduces the series. */
  int nt = 1001, nc = 256;
  double dtau = 0.2 / (nt - 1);
  double *a = malloc((size_t)nc * sizeof *a),
         *tab = malloc((size_t)nt * sizeof *tab);
  for (int j = 0; j < nc; j++)
    a[j] = 1.0;
  CHECK(d3_fd_table(a, a, nc, dtau, nt, tab), "Crank-Nicolson table built");
  double worst = 0;
  for (int k = 25; k < nt; k++) /* from tau = 0.005 on */
    worst = fmax(worst, fabs(tab[k] - d3_centroid_series(k * dtau)));
  CHECK(worst < 2e-4,
        "CN table vs series over tau in [0.005, 0.2]: max |d| = %.2e", worst);
  free(a);
  free(tab);

  /* Exact disk area inside a convex polygon. */
  tm_shape disk;
  tm_shape_circle(&disk, 0.7);
  double c = 0.3; /* half plane y <= c as a big square clipped */
  tm_vec2 half[4] = {{-5, -5}, {5, -5}, {5, c}, {-5, c}};
  double want = tm_shape_area_below(&disk, M_PI / 2, c);
  double got = tm_shape_area_in_convex(&disk, half, 4);
  CHECK(fabs(got - want) < 1e-13,
        "disk below a chord: %.15f vs segment formula %.15f", got, want);
  /* A wedge between two lines through an interior point, against a 2^16-gon
   * disk clipped the same way (area error ~ R^2 (2 pi)^3 / (12 n^2)). */
  tm_vec2 wedge[3] = {{0.1, -0.05}, {3, -1}, {3, 2}};
  got = tm_shape_area_in_convex(&disk, wedge, 3);
  int nv = 65536;
  tm_vec2 *poly = malloc((size_t)(nv + 8) * sizeof *poly),
          *tmp = malloc((size_t)(nv + 8) * sizeof *tmp);
  double rr = 0.7 * sqrt(2 * M_PI / (nv * sin(2 * M_PI / nv))); /* same area */
  for (int k = 0; k < nv; k++) {
    poly[k].x = rr * cos(2 * M_PI * k / nv);
    poly[k].y = rr * sin(2 * M_PI * k / nv);
  }
  int m = nv;
  for (int e = 0; e < 3; e++) {
    tm_vec2 p = wedge[e], q = wedge[(e + 1) % 3];
    double ex = q.x - p.x, ey = q.y - p.y, len = hypot(ex, ey);
    tm_vec2 n = {ey / len, -ex / len};
    m = tm_polygon_clip(poly, m, n, n.x * p.x + n.y * p.y, tmp);
    tm_vec2 *t = poly;
    poly = tmp;
    tmp = t;
  }
  want = tm_polygon_area(poly, m, NULL);
  CHECK(fabs(got - want) < 1e-8,
        "disk inside a wedge: %.12f vs 65536-gon %.12f", got, want);
  free(poly);
  free(tmp);
  /* A polygon shape: the unit square inside a triangle, by hand = 0.5. */
  tm_shape sq;
  tm_shape_regular(&sq, 4, sqrt(0.5)); /* side 1, centred */
  tm_vec2 tri[3] = {{-0.5, -0.5}, {0.5, -0.5}, {-0.5, 0.5}};
  got = tm_shape_area_in_convex(&sq, tri, 3);
  CHECK(fabs(got - 0.5) < 1e-12, "square inside its half triangle: %.15f", got);
  printf("%s\n", check_failures ? "FAILED" : "all passed");
  return check_failures ? 1 : 0;
}
