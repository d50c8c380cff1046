/* The exponential growth fit I(n) = I_inf - (I_inf - I0) exp(-k n) by variable
 * projection: for a given k the model is linear in (I_inf, I0), so a 1-D search
 * over k (log-spaced scan, then golden section) with 2x2 linear solves finds
 * the least-squares optimum without a starting guess. Robust where nothing
 * grows (flat data -> k = 0) and where growth is slower than the record
 * (I_inf is capped, so slow linear growth gives a small k, not a runaway). */
#include <math.h>

#include "geo.h"

/* Residual sum of squares at rate k; best (a = I_inf, b = I0) written back. */
static double rss_at(const double *x, const double *y, int n, double k,
                     double cap, double *a_out, double *b_out) {
  /* y ~ a (1 - e) + b e, e = exp(-k x) */
  double s11 = 0, s12 = 0, s22 = 0, t1 = 0, t2 = 0;
  for (int i = 0; i < n; i++) {
    double e = exp(-k * x[i]), u = 1 - e;
    s11 += u * u;
    s12 += u * e;
    s22 += e * e;
    t1 += u * y[i];
    t2 += e * y[i];
  }
  double det = s11 * s22 - s12 * s12;
  double a, b;
  if (det > 1e-14 * (s11 * s22 + 1e-300)) {
    a = (t1 * s22 - t2 * s12) / det;
    b = (s11 * t2 - s12 * t1) / det;
  } else {
    a = cap;
    b = s22 > 0 ? (t2 - a * s12) / s22 : 0;
  }
  if (a > cap) {
    a = cap;
    b = s22 > 0 ? (t2 - a * s12) / s22 : 0;
  }
  double r = 0;
  for (int i = 0; i < n; i++) {
    double e = exp(-k * x[i]);
    double d = y[i] - (a * (1 - e) + b * e);
    r += d * d;
  }
  *a_out = a;
  *b_out = b;
  return r;
}

void geo_fit_exponential(const double *x, const double *y, int n, double i_cap,
                         geo_fit *fit) {
  fit->n = n;
  fit->k = 0;
  fit->at_upper_bound = 0;
  fit->k_stderr = NAN;
  double mean = 0, ymin = INFINITY, ymax = -INFINITY, xmax = 0;
  for (int i = 0; i < n; i++) {
    mean += y[i];
    ymin = fmin(ymin, y[i]);
    ymax = fmax(ymax, y[i]);
    xmax = fmax(xmax, x[i]);
  }
  mean = n ? mean / n : 0;
  fit->i0 = fit->i_inf = mean;
  fit->r2 = 1;
  fit->rms = 0;
  if (n < 3 || !(xmax > 0) || ymax - ymin <= 1e-9 * fmax(1, fabs(mean))) {
    /* Nothing grows: the rate is zero (the model fits a constant exactly). */
    double r = 0;
    for (int i = 0; i < n; i++) r += (y[i] - mean) * (y[i] - mean);
    fit->rms = n ? sqrt(r / n) : 0;
    if (n > 0) fit->i0 = y[0];
    return;
  }
  /* Rates from 1e-4 to 1e3 per unit of x, scaled by the record length. */
  double klo = 1e-4 / xmax, khi = 1e3 * fmax(1, 1 / xmax);
  const int NS = 160;
  double best = INFINITY, bk = klo, a, b;
  int bi = 0;
  for (int i = 0; i < NS; i++) {
    double k = klo * pow(khi / klo, (double)i / (NS - 1));
    double r = rss_at(x, y, n, k, i_cap, &a, &b);
    if (r < best) best = r, bk = k, bi = i;
  }
  double lo = klo * pow(khi / klo, (double)(bi > 0 ? bi - 1 : 0) / (NS - 1));
  double hi = klo * pow(khi / klo, (double)(bi < NS - 1 ? bi + 1 : NS - 1) / (NS - 1));
  /* Golden section in log k. */
  double L = log(lo), H = log(hi), g = 0.5 * (sqrt(5.0) - 1);
  double c1 = H - g * (H - L), c2 = L + g * (H - L);
  double f1 = rss_at(x, y, n, exp(c1), i_cap, &a, &b);
  double f2 = rss_at(x, y, n, exp(c2), i_cap, &a, &b);
  for (int it = 0; it < 80 && H - L > 1e-10; it++) {
    if (f1 < f2) {
      H = c2, c2 = c1, f2 = f1;
      c1 = H - g * (H - L);
      f1 = rss_at(x, y, n, exp(c1), i_cap, &a, &b);
    } else {
      L = c1, c1 = c2, f1 = f2;
      c2 = L + g * (H - L);
      f2 = rss_at(x, y, n, exp(c2), i_cap, &a, &b);
    }
  }
  double k = exp(0.5 * (L + H));
  double r = rss_at(x, y, n, k, i_cap, &a, &b);
  if (best < r) k = bk, r = rss_at(x, y, n, k, i_cap, &a, &b);
  /* The slowest scanned rate stands for "no measurable growth". */
  if (bi == 0 && k <= klo * 1.0001) k = 0, r = rss_at(x, y, n, 0, i_cap, &a, &b);
  fit->k = k;
  fit->at_upper_bound = bi == NS - 1 && k >= khi * 0.9999;
  fit->i_inf = a;
  fit->i0 = b;
  double tss = 0;
  for (int i = 0; i < n; i++) tss += (y[i] - mean) * (y[i] - mean);
  fit->r2 = tss > 0 ? 1 - r / tss : 1;
  fit->rms = sqrt(r / n);
  /* Standard error of k: s^2 (J^T J)^-1 with J the model's gradient in
   * (I_inf, I0, k) at the optimum. */
  if (n > 3 && k > 0) {
    double A[3][3] = {{0}};
    for (int i = 0; i < n; i++) {
      double e = exp(-k * x[i]);
      double j[3] = {1 - e, e, (a - b) * x[i] * e};
      for (int p = 0; p < 3; p++)
        for (int q = 0; q < 3; q++) A[p][q] += j[p] * j[q];
    }
    double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                 A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                 A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    if (fabs(det) > 0) {
      double inv22 = (A[0][0] * A[1][1] - A[0][1] * A[1][0]) / det;
      double s2 = r / (n - 3);
      /* Successive avalanches share most of the bed, so the residuals are
       * serially correlated and the plain formula is far too optimistic:
       * inflate by the AR(1) factor sqrt((1 + rho) / (1 - rho)). */
      double num = 0, den = 0, prev = 0;
      for (int i = 0; i < n; i++) {
        double e = exp(-k * x[i]);
        double d = y[i] - (a * (1 - e) + b * e);
        if (i > 0) num += d * prev;
        den += d * d;
        prev = d;
      }
      double rho = den > 0 ? num / den : 0;
      if (rho < 0) rho = 0;
      if (rho > 0.99) rho = 0.99;
      if (inv22 >= 0) fit->k_stderr = sqrt(s2 * inv22 * (1 + rho) / (1 - rho));
    }
  }
}
