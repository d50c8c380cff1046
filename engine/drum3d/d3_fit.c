/* drum3d axial-diffusion models and the fit of D to the marker centroid: the
 * analytic series of MODEL.md §2 (uniform cross-section), a Crank-Nicolson
 * solution of the area-weighted diffusion equation (varying sections), and a
 * one-parameter least-squares fit in log D (coarse scan, then golden section).
 */
#include <math.h>
#include <stdlib.h>

#include "d3_internal.h"

double d3_centroid_series(double tau) {
  if (!(tau > 0))
    return 0.25;
  /* Before the front from x = 1/2 feels the end walls (images at distance
   * 1/2 contribute ~exp(-1/(16 tau)) < 1e-13 here) the centroid grows exactly
   * as 1/4 + 2 tau (the step's erfc profile moves sum x c by tau). */
  if (tau < 0.002)
    return 0.25 + 2 * tau;
  /* xbar/L = 1/2 - (8/pi^3) sum (-1)^k/(2k+1)^3 exp(-(2k+1)^2 pi^2 tau). For
   * small tau the terms decay only like 1/(2k+1)^3, so sum until they are
   * negligible (the exponential cuts in at k ~ 1/(pi sqrt(tau))). */
  double s = 0;
  for (int k = 0; k < 2000000; k++) {
    double m = 2.0 * k + 1;
    double t = exp(-m * m * M_PI * M_PI * tau) / (m * m * m);
    s += (k & 1) ? -t : t;
    if (t < 1e-17)
      break;
  }
  return 0.5 - 8.0 / (M_PI * M_PI * M_PI) * s;
}

bool d3_fd_table(const double *a, const double *k, int ns, double dtau, int nt,
                 double *tab) {
  /* Finite volumes of width h = 1/ns (length scaled to 1): the marker amount
   * in cell j is a_j c_j h; the flux through a face is the harmonic mean of
   * the neighbours' conductances times the gradient. Crank-Nicolson,
   * sub-stepped so that the early, steep profile is resolved. */
  double *c = malloc(6 * (size_t)ns * sizeof *c);
  if (!c)
    return false;
  double *lo = c + ns, *di = lo + ns, *up = di + ns, *rhs = up + ns,
         *cp = rhs + ns;
  double h = 1.0 / ns;
  for (int j = 0; j < ns; j++)
    c[j] = (j + 0.5) * h < 0.5 ? 1.0 : 0.0;
  int sub = 8;
  double dt = dtau / sub;
  for (int q = 0; q < nt; q++) {
    double num = 0, den = 0;
    for (int j = 0; j < ns; j++) {
      num += a[j] * c[j] * (j + 0.5) * h;
      den += a[j] * c[j];
    }
    tab[q] = den > 0 ? num / den : 0.5;
    if (q == nt - 1)
      break;
    for (int r = 0; r < sub; r++) {
      for (int j = 0; j < ns; j++) {
        double kw = 0, ke = 0, aj = a[j] > 0 ? a[j] : 1e-300;
        if (j > 0 && k[j - 1] > 0 && k[j] > 0)
          kw = 2 * k[j - 1] * k[j] / (k[j - 1] + k[j]);
        if (j < ns - 1 && k[j + 1] > 0 && k[j] > 0)
          ke = 2 * k[j + 1] * k[j] / (k[j + 1] + k[j]);
        double rw = 0.5 * dt * kw / (aj * h * h),
               re = 0.5 * dt * ke / (aj * h * h);
        lo[j] = -rw;
        up[j] = -re;
        di[j] = 1 + rw + re;
        double cw = j > 0 ? c[j - 1] : 0, ce = j < ns - 1 ? c[j + 1] : 0;
        rhs[j] = c[j] + rw * (cw - c[j]) + re * (ce - c[j]);
      }
      /* Thomas algorithm (diagonally dominant: stable without pivoting). */
      cp[0] = up[0] / di[0];
      rhs[0] /= di[0];
      for (int j = 1; j < ns; j++) {
        double m = di[j] - lo[j] * cp[j - 1];
        cp[j] = up[j] / m;
        rhs[j] = (rhs[j] - lo[j] * rhs[j - 1]) / m;
      }
      c[ns - 1] = rhs[ns - 1];
      for (int j = ns - 2; j >= 0; j--)
        c[j] = rhs[j] - cp[j] * c[j + 1];
    }
  }
  free(c);
  return true;
}

static double sse_at(double logd, const double *t, const double *y, int n,
                     double L, double (*model)(double, const void *),
                     const void *ctx) {
  double d = exp(logd), s = 0;
  for (int i = 0; i < n; i++) {
    double e = y[i] - model(d * t[i] / (L * L), ctx);
    s += e * e;
  }
  return s;
}

d3_fit d3_fit_centroid(const double *t, const double *y, int n, int nfit,
                       double L, double (*model)(double tau, const void *ctx),
                       const void *ctx) {
  d3_fit f = {0};
  f.points = nfit < n ? nfit : n;
  int m = f.points;
  double tmax = 0;
  for (int i = 0; i < m; i++)
    tmax = fmax(tmax, t[i]);
  if (m < 3 || !(tmax > 0))
    return f;
  /* D t_max / L^2 from 1e-7 (nothing happened) to 3 (fully mixed). */
  double a = log(1e-7 * L * L / tmax), b = log(3.0 * L * L / tmax);
  int nscan = 80, best = 0;
  double bs = INFINITY;
  for (int k = 0; k <= nscan; k++) {
    double s = sse_at(a + (b - a) * k / nscan, t, y, m, L, model, ctx);
    if (s < bs) {
      bs = s;
      best = k;
    }
  }
  double lo = a + (b - a) * (best > 0 ? best - 1 : 0) / nscan;
  double hi = a + (b - a) * (best < nscan ? best + 1 : nscan) / nscan;
  const double g = 0.5 * (sqrt(5.0) - 1);
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = sse_at(x1, t, y, m, L, model, ctx),
         f2 = sse_at(x2, t, y, m, L, model, ctx);
  for (int it = 0; it < 200 && hi - lo > 1e-10; it++) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = sse_at(x1, t, y, m, L, model, ctx);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = sse_at(x2, t, y, m, L, model, ctx);
    }
  }
  f.d = exp(0.5 * (lo + hi));
  double mean = 0;
  for (int i = 0; i < n; i++)
    mean += y[i];
  mean /= n;
  double sst = 0, sse = 0, mx = 0;
  for (int i = 0; i < n; i++) {
    double e = y[i] - model(f.d * t[i] / (L * L), ctx);
    sse += e * e;
    sst += (y[i] - mean) * (y[i] - mean);
    mx = fmax(mx, fabs(e));
  }
  f.r2 = sst > 0 ? 1 - sse / sst : 0;
  /* Residuals are fractions of L; report them as fractions of L/2. */
  f.rms = 2 * sqrt(sse / n);
  f.max_dev = 2 * mx;
  f.ok = isfinite(f.d);
  return f;
}
