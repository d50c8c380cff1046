/* The contact law's paths against a golden file, lane by lane.
 *
 * law_golden.txt holds the force, both torques and the new tangential
 * history of 96 pair contacts (a fixed configuration: the first 48 with the
 * calibrated damping, the rest with the paper's; sticking and sliding,
 * frozen partners, separating contacts whose dashpot would pull). Where the
 * numbers come from: `dem_law --write FILE` evaluates the law of MODEL.md
 * section 3 written out here in long double (law_ld below, in its textbook
 * form: m* = 1/(1/mi + 1/mj), R* = ri rj/(ri + rj), not in the code's
 * operation order), independent of engine/dem/law_core.h. Cases within 1e-6
 * of a branch (Coulomb limit, zero normal force) are redrawn, so the branch
 * is the same in any precision.
 *
 * Checks: (1) the long double law still gives the file's numbers (1e-15
 * relative: the file is not stale); (2) every path the build and CPU have
 * (0 scalar dem_law, 1 portable batch, 2 SSE2, 3 AVX2) agrees with the
 * golden values, per case and quantity relative to the case's largest
 * component (torques: to |f| times the lever arm), within
 * tol = 1e-14 (ri + rj) / alpha + 1e-13: the overlap alpha = ri + rj - |d| is
 * a difference, so its double rounding (1.1e-16 (ri + rj) / alpha relative)
 * reaches the Hertz force amplified 1.5x and the rest of the law adds a few
 * ulps; the bound leaves a factor of about 60 on that; (3) all paths give
 * the same bits as path 0, lane by lane (law_core.h: the same operations in
 * the same order). */
#include <gsl/gsl_rng.h>
#include <stdlib.h>

#include "dem_test.h"

#define NCASE 96
#define DT 2e-6

static int law_ld(const tm_dem_law_case *c, int paper, tm_dem_law_out *o, long double *margin) {
  long double d[3] = {c->d[0], c->d[1], c->d[2]};
  long double dist = sqrtl(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  long double n[3] = {d[0] / dist, d[1] / dist, d[2] / dist};
  long double ri = c->ri, rj = c->rj, alpha = ri + rj - dist;
  long double li = ri - alpha / 2, lj = rj - alpha / 2;
  long double rstar = ri * rj / (ri + rj);
  long double mstar = 1.0L / ((long double)c->mi_inv + c->mj_inv);
  /* relative surface velocity: v - (li wi + lj wj) x n */
  long double a[3], vr[3];
  for (int k = 0; k < 3; k++) a[k] = li * c->wi[k] + lj * c->wj[k];
  long double axn[3] = {a[1] * n[2] - a[2] * n[1], a[2] * n[0] - a[0] * n[2],
                        a[0] * n[1] - a[1] * n[0]};
  for (int k = 0; k < 3; k++) vr[k] = c->v[k] - axn[k];
  long double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
  long double kn = 4.0L / 3.0L * c->ystar * sqrtl(rstar);
  long double fel = kn * powl(alpha, 1.5L);
  long double cd = paper ? c->damp * alpha : c->damp * sqrtl(mstar * kn) * powl(alpha, 0.25L);
  long double fn = fel - cd * vn;
  long double m1 = fabsl(fn) / fel;
  if (fn < 0) fn = 0;
  long double s[3], sn = c->s[0] * n[0] + c->s[1] * n[1] + c->s[2] * n[2];
  for (int k = 0; k < 3; k++) s[k] = c->s[k] - sn * n[k] + (vr[k] - vn * n[k]) * DT;
  long double kt = 8.0L * c->gstar * sqrtl(rstar * alpha);
  long double sl = sqrtl(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
  long double lim = c->mu * fn;
  long double m2 = lim > 0 ? fabsl(kt * sl / lim - 1) : 1;
  if (kt * sl > lim && sl > 0)
    for (int k = 0; k < 3; k++) s[k] *= lim / (kt * sl);
  long double f[3];
  for (int k = 0; k < 3; k++) f[k] = -fn * n[k] + kt * s[k];
  long double nf[3] = {n[1] * f[2] - n[2] * f[1], n[2] * f[0] - n[0] * f[2],
                       n[0] * f[1] - n[1] * f[0]};
  for (int k = 0; k < 3; k++) {
    o->f[k] = (double)f[k];
    o->ti[k] = (double)(li * nf[k]);
    o->tj[k] = (double)(lj * nf[k]);
    o->s[k] = (double)s[k];
  }
  if (margin) *margin = m1 < m2 ? m1 : m2;
  return 1;
}

/* The fixed configuration (seeded). */
static void cases(tm_dem_law_case *c) {
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 2024);
#define U(a, b) ((a) + ((b) - (a)) * gsl_rng_uniform(rng))
  for (int k = 0; k < NCASE;) {
    tm_dem_law_case x;
    memset(&x, 0, sizeof x);
    x.ri = U(0.4e-3, 1.5e-3);
    x.rj = U(0.4e-3, 1.5e-3);
    double th = U(0, M_PI), ph = U(0, 2 * M_PI), ov = (x.ri + x.rj) * pow(10, U(-5, -1.7));
    double dist = x.ri + x.rj - ov;
    x.d[0] = dist * sin(th) * cos(ph), x.d[1] = dist * sin(th) * sin(ph), x.d[2] = dist * cos(th);
    double rho = U(1000, 8000);
    x.mi_inv = 1 / (rho * 4.0 / 3.0 * M_PI * x.ri * x.ri * x.ri);
    x.mj_inv = k % 7 == 3 ? 0 : 1 / (rho * 4.0 / 3.0 * M_PI * x.rj * x.rj * x.rj);
    for (int q = 0; q < 3; q++) {
      x.v[q] = U(-1, 1);
      x.wi[q] = U(-60, 60);
      x.wj[q] = U(-60, 60);
    }
    double Y = pow(10, U(6, 9)), nu = U(0.2, 0.4);
    x.ystar = Y / (2 * (1 - nu * nu));
    x.gstar = Y / (4 * (2 - nu) * (1 + nu));
    x.mu = k % 5 == 0 ? 0 : U(0.05, 0.9);
    x.damp = k < NCASE / 2 ? U(0, 1.6) : U(0, 5e4);
    /* history: from untouched to far past the Coulomb limit */
    double smag = ov * pow(10, U(-4, 0.5));
    for (int q = 0; q < 3; q++) x.s[q] = smag * U(-1, 1);
    tm_dem_law_out o;
    long double margin;
    law_ld(&x, k >= NCASE / 2, &o, &margin);
    if (margin < 1e-6) continue; /* too near a branch: redraw */
    c[k++] = x;
  }
#undef U
  gsl_rng_free(rng);
}

static const char *OUT_NAMES[4] = {"force", "torque i", "torque j", "history"};

static double *field(tm_dem_law_out *o, int w) {
  return w == 0 ? o->f : w == 1 ? o->ti : w == 2 ? o->tj : o->s;
}

int main(int argc, char **argv) {
  setvbuf(stdout, NULL, _IOLBF, 0);
  static tm_dem_law_case c[NCASE];
  static tm_dem_law_out ref[NCASE], gold[NCASE], got[4][NCASE];
  cases(c);
  for (int k = 0; k < NCASE; k++) law_ld(&c[k], k >= NCASE / 2, &ref[k], NULL);
  if (argc == 3 && !strcmp(argv[1], "--write")) {
    FILE *f = fopen(argv[2], "w");
    if (!f) return 2;
    fprintf(f, "# tests/validation/dem/law_golden.txt: written by `dem_law --write` (test_law.c):\n"
               "# the contact law of MODEL.md section 3 in long double, dt = %g s, per case\n"
               "# fx fy fz  tix tiy tiz  tjx tjy tjz  sx sy sz (SI)\n", DT);
    for (int k = 0; k < NCASE; k++) {
      for (int w = 0; w < 4; w++)
        for (int q = 0; q < 3; q++) fprintf(f, "%.17g%s", field(&ref[k], w)[q], w == 3 && q == 2 ? "\n" : " ");
    }
    fclose(f);
    printf("wrote %s\n", argv[2]);
    return 0;
  }
  FILE *f = fopen(TUMBLER_SOURCE_DIR "/tests/validation/dem/law_golden.txt", "r");
  CHECK(f != NULL, "no golden file");
  if (!f) return 1;
  char line[1024];
  int k = 0;
  while (k < NCASE && fgets(line, sizeof line, f)) {
    if (line[0] == '#') continue;
    char *p = line;
    for (int w = 0; w < 4; w++)
      for (int q = 0; q < 3; q++) field(&gold[k], w)[q] = strtod(p, &p);
    k++;
  }
  fclose(f);
  CHECK(k == NCASE, "golden file has %d cases, want %d", k, NCASE);
  /* 1: the file is what the long double law gives */
  double stale = 0;
  for (int i = 0; i < NCASE; i++)
    for (int w = 0; w < 4; w++) {
      double sc = 0;
      for (int q = 0; q < 3; q++) sc = fmax(sc, fabs(field(&gold[i], w)[q]));
      for (int q = 0; q < 3; q++)
        if (sc > 0) stale = fmax(stale, fabs(field(&ref[i], w)[q] - field(&gold[i], w)[q]) / sc);
    }
  printf("golden file against the long double law: %.3g\n", stale);
  CHECK(stale <= 1e-15, "golden file stale (%.3g)", stale);
  int slides = 0, clipped = 0, frozen = 0;
  for (int i = 0; i < NCASE; i++) frozen += c[i].mj_inv == 0;
  /* 2, 3: every path */
  int have[4];
  for (int p = 0; p < 4; p++) {
    have[p] = tm_dem_law_eval(p, TM_DEM_DAMP_CALIBRATED, DT, NCASE / 2, c, got[p]) &&
              tm_dem_law_eval(p, TM_DEM_DAMP_PAPER, DT, NCASE / 2, c + NCASE / 2,
                              got[p] + NCASE / 2);
    if (!have[p]) {
      printf("path %d: not in this build or CPU\n", p);
      continue;
    }
    double worst[4] = {0};
    int diffbits = 0;
    for (int i = 0; i < NCASE; i++) {
      double dist = sqrt(c[i].d[0] * c[i].d[0] + c[i].d[1] * c[i].d[1] + c[i].d[2] * c[i].d[2]);
      double rs = c[i].ri + c[i].rj, tol = 1e-14 * rs / (rs - dist) + 1e-13;
      double fmag = 0;
      for (int q = 0; q < 3; q++) fmag = fmax(fmag, fabs(gold[i].f[q]));
      for (int w = 0; w < 4; w++) {
        double sc = 0;
        for (int q = 0; q < 3; q++) sc = fmax(sc, fabs(field(&gold[i], w)[q]));
        if (w == 1) sc = fmag * c[i].ri;
        if (w == 2) sc = fmag * c[i].rj;
        for (int q = 0; q < 3; q++) {
          /* error in units of the case's tolerance */
          double e = sc > 0 ? fabs(field(&got[p][i], w)[q] - field(&gold[i], w)[q]) / sc / tol : 0;
          worst[w] = fmax(worst[w], e);
          if (p > 0 && field(&got[p][i], w)[q] != field(&got[0][i], w)[q]) diffbits++;
        }
      }
    }
    printf("path %d: largest deviation from the golden file in units of tol: force %.3g, "
           "torque i %.3g, torque j %.3g, history %.3g; numbers differing from path 0: %d\n",
           p, worst[0], worst[1], worst[2], worst[3], diffbits);
    for (int w = 0; w < 4; w++)
      CHECK(worst[w] <= 1, "path %d: %s off the golden file by %.3g tol", p, OUT_NAMES[w],
            worst[w]);
    CHECK(p == 0 || diffbits == 0, "path %d differs from the scalar law in %d numbers", p,
          diffbits);
  }
  CHECK(have[0] && have[1], "the scalar and portable paths must always exist");
  /* the configuration covers the branches */
  for (int i = 0; i < NCASE; i++) {
    /* sliding: |s| reached the Coulomb cap; clipped: no normal force */
    double fsq = 0, s2 = 0;
    for (int q = 0; q < 3; q++) fsq += gold[i].f[q] * gold[i].f[q], s2 += gold[i].s[q] * gold[i].s[q];
    double dist = sqrt(c[i].d[0] * c[i].d[0] + c[i].d[1] * c[i].d[1] + c[i].d[2] * c[i].d[2]);
    double fn = -(gold[i].f[0] * c[i].d[0] + gold[i].f[1] * c[i].d[1] + gold[i].f[2] * c[i].d[2]) / dist;
    double rstar = c[i].ri * c[i].rj / (c[i].ri + c[i].rj), alpha = c[i].ri + c[i].rj - dist;
    double kt = 8 * c[i].gstar * sqrt(rstar * alpha);
    if (fabs(fn) < 1e-30) clipped++;
    else if (kt * sqrt(s2) >= c[i].mu * fn * (1 - 1e-9)) slides++;
  }
  printf("cases: %d, %d with a frozen partner, %d sliding, %d with the dashpot clipped\n", NCASE,
         frozen, slides, clipped);
  CHECK(slides > 5 && clipped > 2 && frozen > 5, "the configuration misses a branch");
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
