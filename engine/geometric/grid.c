/* The geometric engine's grid kernel. The grid stays in the container frame and
 * gravity turns instead: the bed is always "the M occupied cells lowest along
 * the current surface normal" (ranked by key = n.p, ties by cell index), so an
 * avalanche is an exchange between the cells that leave that set (upper wedge)
 * and the cells that join it (lower wedge) — equal counts by construction,
 * mass conserved exactly. Only the region between the old and the new surface
 * (the two wedges) plus a thin band along the new surface is scanned, row by
 * row; the wedges' interiors are row runs (memcpy, neighbour pairs counted 16
 * cells at a time), only the band cells are ranked (histogram selection); the
 * interface counters are updated from the changed cells alone; the random map
 * places the wedge's contents front to back with ~8 random bits a cell.
 * Cost ~ wedge + surface length (tests/bench/README.md). */
#include <gsl/gsl_rng.h>
#include <math.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#include <stdlib.h>
#include <string.h>

#include "geo.h"

#define IDX(g, i, j) ((int32_t)(j) * (g)->nx + (int32_t)(i))

void geo_grid_free(geo_grid *g) {
  if (!g) return;
  free(g->cell);
  free(g->row_lo);
  free(g->row_hi);
  free(g->cand);
  free(g->up);
  free(g->down);
  free(g->layer);
  free(g->layer_d);
  free(g->scratch);
  free(g->tmp_species);
  free(g->touched);
  free(g->up_run);
  free(g->down_run);
  free(g->role);
  free(g->nc_leave);
  free(g->nc_join);
  free(g->nc_void);
  free(g->nc_stack);
  free(g->nc_bucket);
  free(g->line_occ);
  free(g->nc_anom);
  free(g->line_air);
  memset(g, 0, sizeof *g);
}

/* Cell size, dimensions (with a wall ring) and origin of the grid. */
static void grid_dims(geo_grid *g, const tm_shape *s, int cells) {
  double w = s->xmax - s->xmin, hgt = s->ymax - s->ymin;
  g->h = fmax(w, hgt) / cells;
  int cols = (int)ceil(w / g->h - 1e-9), rows = (int)ceil(hgt / g->h - 1e-9);
  g->nx = cols + 2;
  g->ny = rows + 2;
  g->x0 = 0.5 * (s->xmin + s->xmax) - 0.5 * (g->nx - 1) * g->h;
  g->y0 = 0.5 * (s->ymin + s->ymax) - 0.5 * (g->ny - 1) * g->h;
}

/* The x-extent [*xl, *xr] of the convex shape's chord at height y; false if
 * the line misses it. */
static bool chord_at(const tm_shape *s, double y, double *xl, double *xr) {
  if (s->kind == TM_SHAPE_CIRCLE) {
    double q = s->radius * s->radius - y * y;
    if (q < 0) return false;
    *xr = sqrt(q), *xl = -*xr;
    return true;
  }
  double lo = INFINITY, hi = -INFINITY;
  for (int i = 0; i < s->n; i++) {
    tm_vec2 a = s->v[i], b = s->v[(i + 1) % s->n];
    if (y < fmin(a.y, b.y) || y > fmax(a.y, b.y)) continue;
    double x0 = a.x, x1 = b.x; /* a horizontal edge at y: both ends */
    if (a.y != b.y) x0 = x1 = a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
    lo = fmin(lo, fmin(x0, x1));
    hi = fmax(hi, fmax(x0, x1));
  }
  *xl = lo, *xr = hi;
  return lo <= hi;
}

long geo_grid_inside(const tm_shape *s, int cells) {
  geo_grid g;
  memset(&g, 0, sizeof g);
  grid_dims(&g, s, cells);
  long inside = 0;
  if (s->nonconvex) { /* rows of several runs: the same point test as the build */
    for (int j = 1; j < g.ny - 1; j++)
      for (int i = 1; i < g.nx - 1; i++)
        inside += tm_shape_contains(s, (tm_vec2){g.x0 + i * g.h, g.y0 + j * g.h});
    return inside;
  }
  for (int j = 1; j < g.ny - 1; j++) {
    double y = g.y0 + j * g.h, xl, xr;
    if (!chord_at(s, y, &xl, &xr)) continue;
    /* the inside cells of a row of a convex shape are one run: start from
     * the chord's columns, then settle its two ends with the same point test
     * geo_grid_build uses */
#define IN(i) tm_shape_contains(s, (tm_vec2){g.x0 + (i) * g.h, y})
    int lo = (int)fmax(1, ceil((xl - g.x0) / g.h)), hi = (int)fmin(g.nx - 2, floor((xr - g.x0) / g.h));
    if (hi < lo) hi = lo - 1; /* a chord narrower than a column: empty, at lo */
    /* widen over rounding at the ends, then trim what is not inside */
    while (lo > 1 && IN(lo - 1)) lo--;
    while (hi < g.nx - 2 && IN(hi + 1)) hi++;
    while (lo <= hi && !IN(lo)) lo++;
    while (hi >= lo && !IN(hi)) hi--;
#undef IN
    if (hi >= lo) inside += hi - lo + 1;
  }
  return inside;
}

long geo_grid_bed_cells(double mass_fraction, long inside) {
  long M = lround(mass_fraction * (double)inside);
  return M > inside ? inside : M;
}

tm_status geo_grid_alloc(geo_grid *g, const tm_shape *s, int cells) {
  memset(g, 0, sizeof *g);
  grid_dims(g, s, cells);
  g->nc = s->nonconvex;
  size_t n = (size_t)g->nx * (size_t)g->ny;
  /* 64 spare bytes: count_run's 16-byte loads may end past the last row */
  g->cell = calloc(n + 64, 1);
  /* Row ranges for rows and, after them, column ranges (the scan runs along
   * whichever axis the surface crosses more steeply). */
  g->row_lo = malloc(sizeof(int32_t) * (size_t)(g->ny + g->nx));
  g->row_hi = malloc(sizeof(int32_t) * (size_t)(g->ny + g->nx));
  if (!g->cell || !g->row_lo || !g->row_hi) return TM_ENOMEM;
  int32_t *col_lo = g->row_lo + g->ny, *col_hi = g->row_hi + g->ny;
  for (int i = 0; i < g->nx; i++) {
    col_lo[i] = g->ny;
    col_hi[i] = -1;
  }
  g->inside = 0;
  return TM_OK;
}

void geo_grid_build_rows(geo_grid *g, const tm_shape *s, int j0, int j1) {
  int32_t *col_lo = g->row_lo + g->ny, *col_hi = g->row_hi + g->ny;
  for (int j = j0; j < j1; j++) {
    g->row_lo[j] = g->nx;
    g->row_hi[j] = -1;
    for (int i = 0; i < g->nx; i++) {
      tm_vec2 p = {g->x0 + i * g->h, g->y0 + j * g->h};
      bool in = i > 0 && j > 0 && i < g->nx - 1 && j < g->ny - 1 &&
                tm_shape_contains(s, p);
      g->cell[IDX(g, i, j)] = in ? GEO_FREE : GEO_WALL;
      if (in) {
        g->inside++;
        if (i < g->row_lo[j]) g->row_lo[j] = i;
        if (i > g->row_hi[j]) g->row_hi[j] = i;
        if (j < col_lo[i]) col_lo[i] = j;
        if (j > col_hi[i]) col_hi[i] = j;
      }
    }
  }
}

tm_status geo_grid_build(geo_grid *g, const tm_shape *s, int cells) {
  tm_status st = geo_grid_alloc(g, s, cells);
  if (st != TM_OK) return st;
  geo_grid_build_rows(g, s, 0, g->ny);
  return g->inside > 0 ? TM_OK : TM_EINVAL;
}

static int cand_cmp(const void *a, const void *b) {
  const geo_cand *p = a, *q = b;
  if (p->key < q->key) return -1;
  if (p->key > q->key) return 1;
  return (p->idx > q->idx) - (p->idx < q->idx);
}

static inline int lex_le(double ka, int32_t ia, double kb, int32_t ib) {
  return ka < kb || (ka == kb && ia <= ib);
}

static int grow(void **p, long *cap, long need, size_t size) {
  if (need <= *cap) return 0;
  long c = *cap ? *cap : 1024;
  while (c < need) c *= 2;
  void *q = realloc(*p, (size_t)c * size);
  if (!q) return -1;
  *p = q;
  *cap = c;
  return 0;
}

/* Marks as "in" (occ |= 2) the `need` lowest candidates by (key, idx) and
 * returns the last of them through *tk, *ti. A key histogram finds the bin
 * holding rank `need`; only that bin is sorted, so the cost is linear. */
static int select_lowest(geo_cand *c, long n, long need, double *tk,
                         int32_t *ti, geo_cand *scratch) {
  double lo = INFINITY, hi = -INFINITY;
  for (long i = 0; i < n; i++) {
    double k = c[i].key;
    lo = k < lo ? k : lo;
    hi = k > hi ? k : hi;
  }
  long nb = n < 65536 ? n : 65536;
  if (nb < 1) nb = 1;
  long *cnt = calloc((size_t)nb, sizeof *cnt);
  if (!cnt) return -1;
  double scale = hi > lo ? (double)nb / (hi - lo) : 0;
  for (long i = 0; i < n; i++) {
    long b = (long)((c[i].key - lo) * scale);
    if (b >= nb) b = nb - 1;
    if (b < 0) b = 0;
    cnt[b]++;
  }
  long before = 0, b = 0;
  while (b < nb && before + cnt[b] < need) before += cnt[b++];
  long m = 0;
  for (long i = 0; i < n; i++) {
    long bi = (long)((c[i].key - lo) * scale);
    if (bi >= nb) bi = nb - 1;
    if (bi < 0) bi = 0;
    if (bi < b) c[i].occ |= 2;
    else if (bi == b) scratch[m++] = c[i];
  }
  free(cnt);
  qsort(scratch, (size_t)m, sizeof *scratch, cand_cmp);
  long take = need - before;
  *tk = scratch[take - 1].key;
  *ti = scratch[take - 1].idx;
  for (long i = 0; i < n; i++) {
    long bi = (long)((c[i].key - lo) * scale);
    if (bi >= nb) bi = nb - 1;
    if (bi < 0) bi = 0;
    if (bi == b && lex_le(c[i].key, c[i].idx, *tk, *ti)) c[i].occ |= 2;
  }
  return 0;
}

typedef struct {
  double co, so, t_old; /* old normal and exact old threshold */
  double cn, sn, c;     /* new normal and the continuous cut, cell units */
  double m, bl;         /* band half width, boundary-layer depth (cells) */
} scan_lines;

/* The cells i of [lo0, hi0] with a*i + b <= t, as an interval widened by w
 * cells (w > 0: a superset for the caller's key tolerance; w <= 0: a first
 * guess of a subset, checked exactly by the caller). Empty: *lo > *hi. The
 * division can be huge or infinite when the line runs almost along the row:
 * everything is clamped in floating point before it becomes an index. */
static inline void interval_le(double a, double inv_a, double b, double t, long lo0, long hi0,
                        long w, long *lo, long *hi) {
  *lo = lo0;
  *hi = hi0;
  if (a == 0) {
    if (!(b <= t)) *hi = lo0 - 1;
    return;
  }
  /* a reciprocal instead of a division: the result is widened or checked */
  double x = (t - b) * inv_a;
  if (isnan(x)) {
    if (w <= 0) *hi = lo0 - 1; /* no guess: the caller scans it fully */
    return;
  }
  /* clamp first, then floor/ceil by hand (no libm call per row) */
  double cl0 = (double)lo0 - 4, cl1 = (double)hi0 + 4;
  x = x < cl0 ? cl0 : x > cl1 ? cl1 : x;
  long k = (long)x; /* truncation toward zero */
  if (a > 0) {
    if ((double)k > x) k--; /* floor */
    k += w;
    *hi = k >= hi0 ? hi0 : k < lo0 ? lo0 - 1 : k;
  } else {
    if ((double)k < x) k++; /* ceil */
    k -= w;
    *lo = k <= lo0 ? lo0 : k > hi0 ? hi0 + 1 : k;
  }
}

static inline void isect(long *lo, long *hi, long lo2, long hi2) {
  if (lo2 > *lo) *lo = lo2;
  if (hi2 < *hi) *hi = hi2;
}

typedef struct {
  long n, no, nu1, nd1, nl, nur, ndr, nu, nd;
} scan_count;

/* Full test of the occupied cells of row j, columns [x0, x1]: above the band
 * they leave (up[]), inside it they are candidates. */
static inline void test_occupied(geo_grid *g, const scan_lines *L, int j, long x0, long x1,
                                 scan_count *s) {
  const double lo_band = L->c - L->m, hi_band = L->c + L->m, snj = L->sn * (double)j;
  const int8_t *cell = g->cell;
  int32_t row = (int32_t)j * g->nx;
  for (long i = x0; i <= x1; i++) {
    int32_t id = row + (int32_t)i;
    if (cell[id] < 0) continue;
    double kn = L->cn * (double)i + snj;
    if (kn >= hi_band) {
      g->up[s->nu1++] = id;
      s->nu++;
    } else if (kn > lo_band) {
      geo_cand *c = &g->cand[s->n++];
      c->key = kn;
      c->idx = id;
      c->occ = 1;
      s->no++;
    }
  }
}

/* Full test of the free cells of row j, columns [x0, x1]: below the band
 * they join (down[]), inside it they are candidates. */
static inline void test_free(geo_grid *g, const scan_lines *L, int j, long x0, long x1,
                             scan_count *s) {
  const double lo_band = L->c - L->m, hi_band = L->c + L->m, snj = L->sn * (double)j;
  const int8_t *cell = g->cell;
  int32_t row = (int32_t)j * g->nx;
  for (long i = x0; i <= x1; i++) {
    int32_t id = row + (int32_t)i;
    if (cell[id] != GEO_FREE) continue;
    double kn = L->cn * (double)i + snj;
    if (kn <= lo_band) {
      g->down[s->nd1++] = id;
      s->nd++;
    } else if (kn < hi_band) {
      geo_cand *c = &g->cand[s->n++];
      c->key = kn;
      c->idx = id;
      c->occ = 0;
    }
  }
}

/* Shrinks [*lo, *hi] until both ends satisfy the (monotone along the row)
 * predicate "old key < t and new key >= hi_band" (up) or "old key > t and new
 * key <= lo_band" (down), with the keys computed exactly as the full tests and
 * the rank test compute them: then every cell between does too. */
static void sure_fix(const scan_lines *L, int j, int up, long *lo, long *hi) {
  const double lo_band = L->c - L->m, hi_band = L->c + L->m;
  const double soj = L->so * (double)j, snj = L->sn * (double)j;
  for (int end = 0; end < 2; end++)
    while (*lo <= *hi) {
      double i = (double)(end ? *hi : *lo);
      double ko = L->co * i + soj, kn = L->cn * i + snj;
      int ok = up ? (ko < L->t_old && kn >= hi_band) : (ko > L->t_old && kn <= lo_band);
      if (ok) break;
      if (end) (*hi)--;
      else (*lo)++;
    }
}

/* Scans, row by row (cache order), the cells that can change: occupied cells
 * below the old surface with a new key above the band's lower edge (they
 * leave or become candidates), free cells above the old surface with a new
 * key below the band's upper edge (they join or become candidates), and with
 * a boundary layer the occupied cells within bl of the old surface. Cells
 * surely in the upper wedge (occupied: old key < t; leaving: new key >=
 * c + m) and surely in the lower wedge become row runs without a per-cell
 * test; the rest take the full test, candidates (|key' - c| < m) go to the
 * exact rank selection. Returns the candidate count (occupied ones in *n_occ),
 * or -1 (no memory). */
static long scan_band(geo_grid *g, const scan_lines *L, long *n_occ, long *n_up,
                      long *n_down) {
  scan_count s = {0};
  const double lo_band = L->c - L->m, hi_band = L->c + L->m, t = L->t_old;
  /* key tolerance of the supersets: far above the rounding of a key (~1e-12)
   * and far below a cell's key step along the steeper axis */
  const double tol = 1e-6 * (1 + fabs(t) + fabs(L->c) + L->m + L->bl);
  const double co = L->co, cn = L->cn;
  const double ico = co != 0 ? 1 / co : 0, icn = cn != 0 ? 1 / cn : 0;
  for (int j = 1; j < g->ny - 1; j++) {
    long r0 = g->row_lo[j], r1 = g->row_hi[j];
    if (r0 > r1) continue;
    double soj = L->so * (double)j, snj = L->sn * (double)j;
    long span = r1 - r0 + 1;
    if (grow((void **)&g->cand, &g->cap_cand, s.n + span, sizeof *g->cand) ||
        grow((void **)&g->up, &g->cap_moved, s.nu1 + span, sizeof *g->up) ||
        grow((void **)&g->down, &g->cap_down, s.nd1 + span, sizeof *g->down) ||
        grow((void **)&g->up_run, &g->cap_up_run, s.nur + 1, sizeof *g->up_run) ||
        grow((void **)&g->down_run, &g->cap_down_run, s.ndr + 1, sizeof *g->down_run))
      return -1;
    int32_t row = (int32_t)j * g->nx;
    long a0, a1, b0, b1, lo2, hi2;
    /* Keys at the row's ends (margins of 2 cells): a row with nothing to do
     * (deep in the bed, far above it) is skipped on these alone. */
    double e0 = (double)r0 - 2, e1 = (double)r1 + 2;
    double ko0 = co * e0 + soj, ko1 = co * e1 + soj, kn0 = cn * e0 + snj, kn1 = cn * e1 + snj;
    double ko_min = ko0 < ko1 ? ko0 : ko1, ko_max = ko0 < ko1 ? ko1 : ko0;
    double kn_min = kn0 < kn1 ? kn0 : kn1, kn_max = kn0 < kn1 ? kn1 : kn0;
    int may_a = ko_min <= t + tol && kn_max >= lo_band - tol;
    int may_b = ko_max >= t - tol && kn_min <= hi_band + tol;
    int may_l = L->bl > 0 && ko_min <= t + tol && ko_max >= t - L->bl - tol;
    if (!may_a && !may_b && !may_l) continue;
    /* occupied side: old key <= t, new key > lo_band (superset) */
    a0 = r0, a1 = r0 - 1;
    if (may_a) interval_le(co, ico, soj, t + tol, r0, r1, 1, &a0, &a1);
    if (a0 <= a1) {
      interval_le(-cn, -icn, -snj, -lo_band + tol, r0, r1, 1, &lo2, &hi2);
      isect(&a0, &a1, lo2, hi2);
    }
    if (a0 <= a1) {
      /* surely leaving: old key < t, new key >= hi_band (inside the superset) */
      long u0, u1;
      interval_le(co, ico, soj, t - tol, r0, r1, 0, &u0, &u1);
      interval_le(-cn, -icn, -snj, -hi_band - tol, r0, r1, 0, &lo2, &hi2);
      isect(&u0, &u1, lo2, hi2);
      sure_fix(L, j, 1, &u0, &u1);
      if (u0 <= u1) {
        test_occupied(g, L, j, a0, a1 < u0 - 1 ? a1 : u0 - 1, &s);
        test_occupied(g, L, j, a0 > u1 + 1 ? a0 : u1 + 1, a1, &s);
        g->up_run[s.nur].id = row + (int32_t)u0;
        g->up_run[s.nur++].n = (int32_t)(u1 - u0 + 1);
        s.nu += u1 - u0 + 1;
      } else {
        test_occupied(g, L, j, a0, a1, &s);
      }
    }
    /* free side: old key >= t, new key < hi_band (superset) */
    b0 = r0, b1 = r0 - 1;
    if (may_b) interval_le(-co, -ico, -soj, -t + tol, r0, r1, 1, &b0, &b1);
    if (b0 <= b1) {
      interval_le(cn, icn, snj, hi_band + tol, r0, r1, 1, &lo2, &hi2);
      isect(&b0, &b1, lo2, hi2);
    }
    if (b0 <= b1) {
      /* surely joining: old key > t, new key <= lo_band */
      long d0, d1;
      interval_le(-co, -ico, -soj, -t - tol, r0, r1, 0, &d0, &d1);
      interval_le(cn, icn, snj, lo_band - tol, r0, r1, 0, &lo2, &hi2);
      isect(&d0, &d1, lo2, hi2);
      sure_fix(L, j, 0, &d0, &d1);
      if (d0 <= d1) {
        test_free(g, L, j, b0, b1 < d0 - 1 ? b1 : d0 - 1, &s);
        test_free(g, L, j, b0 > d1 + 1 ? b0 : d1 + 1, b1, &s);
        g->down_run[s.ndr].id = row + (int32_t)d0;
        g->down_run[s.ndr++].n = (int32_t)(d1 - d0 + 1);
        s.nd += d1 - d0 + 1;
      } else {
        test_free(g, L, j, b0, b1, &s);
      }
    }
    /* boundary layer: occupied, old depth t - key < bl */
    if (may_l) {
      long c0, c1;
      interval_le(co, ico, soj, t + tol, r0, r1, 1, &c0, &c1);
      interval_le(-co, -ico, -soj, -(t - L->bl) + tol, r0, r1, 1, &lo2, &hi2);
      isect(&c0, &c1, lo2, hi2);
      if (c0 <= c1 &&
          (grow((void **)&g->layer, &g->cap_layer, s.nl + span, sizeof *g->layer) ||
           grow((void **)&g->layer_d, &g->cap_layer_d, s.nl + span, sizeof *g->layer_d)))
        return -1;
      for (long i = c0; i <= c1; i++) {
        int32_t id = row + (int32_t)i;
        if (g->cell[id] < 0) continue;
        double d_old = t - (L->co * (double)i + soj);
        if (d_old < L->bl) {
          g->layer_d[s.nl] = d_old;
          g->layer[s.nl++] = id;
        }
      }
    }
  }
  g->n_layer = s.nl;
  g->n_up1 = s.nu1;
  g->n_down1 = s.nd1;
  g->n_up_run = s.nur;
  g->n_down_run = s.ndr;
  *n_occ = s.no;
  *n_up = s.nu;
  *n_down = s.nd;
  return s.n;
}

/* Core of both init and avalanche: makes the occupied set the M lowest cells
 * along phi_new, starting from a set of `current` cells that is the lowest
 * along (co, so) up to the exact threshold t_old. On return the occupied
 * cells that leave are up_run[] plus up[0..n_up1), the free cells that join
 * down_run[] plus down[0..n_down1) (n_moved and *n_down count each side),
 * layer[] holds the boundary-layer candidates (filtered by the caller), and
 * (tk, ti) the new exact threshold. */
static tm_status rebalance(geo_grid *g, double co, double so, double t_old,
                           double phi_new, double c_cells, long current,
                           double bl, long *n_down, double *tk, int32_t *ti) {
  scan_lines L = {co, so, t_old, cos(phi_new), sin(phi_new), c_cells, 0.75, bl};
  double diag = (double)g->nx + (double)g->ny + 4;
  long n = 0, nu = 0, nd = 0;
  for (;;) {
    long n_occ = 0;
    n = scan_band(g, &L, &n_occ, &nu, &nd);
    if (n < 0) return TM_ENOMEM;
    /* In-set count: M = (occupied below the band) + down + (in of band);
     * the occupied below the band are current - up - occupied in band. */
    long need = g->occupied - current + nu + n_occ - nd;
    /* The exact threshold must fall strictly inside the band: otherwise the
     * straight classification above or below it may be wrong; widen. */
    if ((need >= 1 && need <= n) || L.m > diag) {
      if (need < 1 || need > n) return TM_EINTERNAL; /* defensive: cannot happen */
      if (grow((void **)&g->scratch, &g->cap_scratch, n, sizeof *g->scratch))
        return TM_ENOMEM;
      if (select_lowest(g->cand, n, need, tk, ti, g->scratch)) return TM_ENOMEM;
      break;
    }
    L.m *= 2;
  }
  long nu1 = g->n_up1, nd1 = g->n_down1;
  if (grow((void **)&g->up, &g->cap_moved, nu1 + n, sizeof *g->up) ||
      grow((void **)&g->down, &g->cap_down, nd1 + n, sizeof *g->down))
    return TM_ENOMEM;
  for (long k = 0; k < n; k++) {
    int f = g->cand[k].occ;
    if (f == 1) g->up[nu1++] = g->cand[k].idx, nu++;          /* occupied, now out */
    else if (f == 2) g->down[nd1++] = g->cand[k].idx, nd++;   /* free, now in */
  }
  g->n_up1 = nu1;
  g->n_down1 = nd1;
  g->n_moved = nu;
  *n_down = nd;
  return TM_OK;
}

/* Uniform integers from a full 32-bit GSL generator (mt19937, taus2, ...),
 * its get function called through a cached pointer (no gsl_rng_get call).
 * below1: one integer in [0, b) (Lemire's multiply-shift with rejection:
 * unbiased). */
typedef struct {
  unsigned long (*get)(void *);
  void *st;
} fast_rng;

static inline uint32_t below1(fast_rng r, uint32_t b) {
  uint64_t m = (uint64_t)(uint32_t)r.get(r.st) * b;
  if ((uint32_t)m < b) {
    uint32_t thr = (uint32_t)(-b) % b;
    while ((uint32_t)m < thr) m = (uint64_t)(uint32_t)r.get(r.st) * b;
  }
  return (uint32_t)(m >> 32);
}

static int full32(const gsl_rng *rng) {
  return rng->type->min == 0 && rng->type->max == 0xffffffffUL;
}

/* Fisher-Yates shuffle with unbiased bounded draws: the general random map
 * (any species values, any GSL generator). */
static void shuffle8(int8_t *a, long n, gsl_rng *rng) {
  if (!full32(rng)) {
    for (long i = n - 1; i > 0; i--) {
      long j = (long)gsl_rng_uniform_int(rng, (unsigned long)i + 1);
      int8_t t = a[i];
      a[i] = a[j];
      a[j] = t;
    }
    return;
  }
  fast_rng r = {rng->type->get, rng->state};
  for (long i = n - 1; i > 0; i--) {
    long j = (long)below1(r, (uint32_t)i + 1);
    int8_t t = a[i];
    a[i] = a[j];
    a[j] = t;
  }
}

/* Counts the 1s of a[0..n) and reports (returns nonzero) whether any byte is
 * not 0 or 1. */
static int count_ones(const int8_t *a, long n, long *ones) {
  long k = 0, on = 0;
  int bad = 0;
#ifdef __SSE2__
  const __m128i zero = _mm_setzero_si128(), hi7 = _mm_set1_epi8((char)0xfe);
  __m128i acc = zero, or = zero;
  for (; k + 16 <= n; k += 16) {
    __m128i v = _mm_loadu_si128((const __m128i *)(a + k));
    or = _mm_or_si128(or, _mm_and_si128(v, hi7));
    acc = _mm_add_epi64(acc, _mm_sad_epu8(v, zero));
  }
  bad = _mm_movemask_epi8(_mm_cmpeq_epi8(or, zero)) != 0xffff;
  on = _mm_cvtsi128_si64(acc) + _mm_cvtsi128_si64(_mm_unpackhi_epi64(acc, acc));
#endif
  for (; k < n; k++) {
    on += a[k] == 1;
    bad |= (uint8_t)a[k] > 1;
  }
  *ones = on;
  return bad;
}

/* The random map of the wedge: its n contents (species 0 and 1) rearranged
 * uniformly at random, i.e. distributed exactly as a uniformly random
 * permutation would leave them. Built front to back without moving anything
 * around: position k takes a uniformly random one of the rem = n - k contents
 * still to place, which is a 1 with probability on / rem (on: 1s left). That
 * Bernoulli draw is exact and takes 8 random bits almost always: with r the
 * next 8 bits of a uniform u in [0, 1), u < on / rem is certain when
 * (r + 1) rem <= 256 on, impossible when r rem >= 256 on, and otherwise
 * (probability < 1/256) it is a fresh Bernoulli(D / rem), D = 256 on - r rem,
 * on the following bits. So one 32-bit draw places ~4 cells. Other species
 * values, or a generator without 32 full bits, fall back to Fisher-Yates. */
void geo_random_map(int8_t *a, long n, gsl_rng *rng) {
  if (n < 2) return;
  long ones = 0;
  if (count_ones(a, n, &ones) || !full32(rng)) {
    shuffle8(a, n, rng);
    return;
  }
  unsigned long (*get)(void *) = rng->type->get;
  void *st = rng->state;
  uint64_t on = (uint64_t)ones, rem = (uint64_t)n;
  long k = 0;
  /* One cell: the 8-bit comparison, branch-free but for the rare undecided
   * case 0 < d < rem (one unsigned compare: d - 1 wraps when t >= target),
   * which is resolved on fresh 32-bit draws (the same comparison, 32 bits at
   * a time). With on == 0 or on == rem it gives 0 or 1 for any bits, so the
   * blocks of 4 need no test inside. */
#define GEO_PLACE(W)                                                           \
  do {                                                                         \
    uint64_t target = on << 8, t = (uint64_t)((W) & 0xffu) * rem;             \
    uint64_t bit = t + rem <= target, d = target - t;                          \
    if (__builtin_expect(d - 1 < rem - 1, 0)) {                                \
      for (;;) {                                                               \
        uint64_t tt = (uint64_t)(uint32_t)get(st) * rem, tg = d << 32;         \
        if (tt + rem <= tg) {                                                  \
          bit = 1;                                                             \
          break;                                                               \
        }                                                                      \
        if (tt >= tg) break;                                                   \
        d = tg - tt;                                                           \
      }                                                                        \
    }                                                                          \
    a[k++] = (int8_t)bit;                                                      \
    on -= bit;                                                                 \
    rem--;                                                                     \
  } while (0)
  while (on > 0 && on < rem && rem >= 4) {
    uint32_t w = (uint32_t)get(st);
    GEO_PLACE(w);
    GEO_PLACE(w >> 8);
    GEO_PLACE(w >> 16);
    GEO_PLACE(w >> 24);
  }
  while (on > 0 && on < rem) {
    uint32_t w = (uint32_t)get(st);
    for (int c = 0; c < 4 && on > 0 && on < rem; c++, w >>= 8) GEO_PLACE(w);
  }
#undef GEO_PLACE
  /* what is left is all of one species */
  memset(a + k, on > 0 ? 1 : 0, (size_t)(n - k));
}

/* The fill in stages, each a pass over rows (or columns) that can stop after
 * a budget of cells and resume where it stopped: the same cells in the same
 * order as one pass, so the bed is the same however it is cut. */
enum { F_START, F_FULL, F_BELOW, F_REBALANCE, F_LAYOUT, F_COUNT, F_DONE };

tm_status geo_grid_fill_unit(geo_grid *g, const geo_config *cfg, geo_fill *f, double budget,
                             tm_errors *errs) {
  double work = 0;
  while (f->stage != F_DONE && work < budget) {
    switch (f->stage) {
    case F_START: {
      f->M = geo_grid_bed_cells(cfg->mass_fraction, g->inside);
      if (f->M < 2) /* refused by geo_config_parse; kept for direct callers */
        return tm_errors_add(errs, "/resolution/cells",
                             "the fill holds fewer than 2 cells at %d cells across; "
                             "raise the resolution or the fill", cfg->cells);
      g->occupied = f->M;
      g->phi = M_PI / 2;
      f->c = cos(g->phi);
      f->s = sin(g->phi);
      f->pos = 0;
      if (g->nc) {
        /* non-convex: the M lowest cells, pockets below the line filled */
        tm_status st = geo_nc_fill(g, f->M);
        if (st != TM_OK) return st;
        work += (double)g->nx * g->ny;
        f->stage = F_LAYOUT;
      } else if (f->M == g->inside) {
        f->stage = F_FULL;
      } else {
        /* Start from the cells below the continuous fill line, then
         * rebalance to exactly M by rank (the same exchange an avalanche
         * does). */
        double cm = tm_shape_cut_for_area(&cfg->shape, g->phi,
                                          (double)f->M / (double)g->inside * cfg->shape.area);
        f->cc = (cm - f->c * g->x0 - f->s * g->y0) / g->h;
        f->cur = 0;
        f->stage = F_BELOW;
      }
      break;
    }
    case F_FULL: {
      /* Full: every inside cell is occupied; no avalanche ever moves one. */
      for (; f->pos < g->ny && work < budget; f->pos++, work += g->nx) {
        int8_t *row = g->cell + (size_t)f->pos * (size_t)g->nx;
        for (int i = 0; i < g->nx; i++)
          if (row[i] == GEO_FREE) row[i] = 0;
      }
      if (f->pos == g->ny) {
        g->t_key = INFINITY;
        g->t_idx = INT32_MAX;
        f->stage = F_LAYOUT;
        f->pos = 0;
      }
      break;
    }
    case F_BELOW:
      for (; f->pos < g->ny && work < budget; f->pos++) {
        int j = f->pos;
        for (int i = g->row_lo[j]; i <= g->row_hi[j]; i++) {
          int32_t id = IDX(g, i, j);
          if (g->cell[id] == GEO_FREE && f->c * i + f->s * j <= f->cc) {
            g->cell[id] = 0;
            f->cur++;
          }
        }
        work += g->row_hi[j] - g->row_lo[j] + 2;
      }
      if (f->pos == g->ny) f->stage = F_REBALANCE;
      break;
    case F_REBALANCE: {
      long nd = 0;
      double tk;
      int32_t ti;
      tm_status st = rebalance(g, f->c, f->s, f->cc, g->phi, f->cc, f->cur, 0, &nd, &tk, &ti);
      if (st != TM_OK) return st;
      for (long r = 0; r < g->n_up_run; r++)
        memset(g->cell + g->up_run[r].id, GEO_FREE, (size_t)g->up_run[r].n);
      for (long k = 0; k < g->n_up1; k++) g->cell[g->up[k]] = GEO_FREE;
      for (long r = 0; r < g->n_down_run; r++)
        memset(g->cell + g->down_run[r].id, 0, (size_t)g->down_run[r].n);
      for (long k = 0; k < g->n_down1; k++) g->cell[g->down[k]] = 0;
      g->t_key = tk;
      g->t_idx = ti;
      work += (double)(g->nx + g->ny) * 16;
      f->stage = F_LAYOUT;
      f->pos = 0;
      break;
    }
    case F_LAYOUT: {
      g->co = f->c;
      g->so = f->s;
      /* Species layout (species 0 red, 1 blue; paper Figure 3: red right):
       * side by side by columns, top-bottom and region by rows. */
      long half = f->M / 2;
      bool by_column = cfg->layout == GEO_LAYOUT_SIDE;
      int lines = by_column ? g->nx : g->ny, len = by_column ? g->ny : g->nx;
      double per = cfg->layout == GEO_LAYOUT_REGION ? (double)len * (cfg->n_region + 1) : len;
      for (; f->pos < lines && work < budget; f->pos++, work += per)
        for (int q = 0; q < len; q++) {
          int32_t id = by_column ? IDX(g, f->pos, q) : IDX(g, q, f->pos);
          if (g->cell[id] < 0) continue;
          if (cfg->layout != GEO_LAYOUT_REGION) {
            g->cell[id] = (int8_t)(f->k1 < half ? 1 : 0);
            f->k1 += f->k1 < half;
          } else {
            tm_vec2 p = {g->x0 + q * g->h, g->y0 + f->pos * g->h};
            int in = geo_point_in_polygon(cfg->region, cfg->n_region, p);
            g->cell[id] = (int8_t)in;
            f->k1 += in;
          }
        }
      if (f->pos < lines) break;
      if (cfg->layout == GEO_LAYOUT_REGION && (f->k1 == 0 || f->k1 == f->M))
        return tm_errors_add(errs, "/initial/region",
                             "the region holds %s of the material; give a polygon "
                             "(container frame, metres from the centroid) that "
                             "covers part of the bed",
                             f->k1 == 0 ? "none" : "all");
      g->count1 = f->k1;
      f->stage = F_COUNT;
      f->pos = 1;
      f->pairs = f->unlike = 0;
      break;
    }
    case F_COUNT:
      for (; f->pos < g->ny - 1 && work < budget; f->pos++, work += g->nx) {
        int j = f->pos;
        for (int i = 1; i < g->nx - 1; i++) {
          int8_t a = g->cell[IDX(g, i, j)];
          if (a < 0) continue;
          int8_t r = g->cell[IDX(g, i + 1, j)], t = g->cell[IDX(g, i, j + 1)];
          if (r >= 0) f->pairs++, f->unlike += r != a;
          if (t >= 0) f->pairs++, f->unlike += t != a;
        }
      }
      if (f->pos >= g->ny - 1) {
        g->pairs = f->pairs;
        g->unlike = f->unlike;
        f->stage = F_DONE;
      }
      break;
    }
  }
  f->done = f->stage == F_DONE;
  return TM_OK;
}

tm_status geo_grid_fill(geo_grid *g, const geo_config *cfg, tm_errors *errs) {
  geo_fill f = {0};
  return geo_grid_fill_unit(g, cfg, &f, INFINITY, errs);
}

void geo_grid_count(const geo_grid *g, long *pairs, long *unlike) {
  long p = 0, u = 0;
  for (int j = 1; j < g->ny - 1; j++)
    for (int i = 1; i < g->nx - 1; i++) {
      int8_t a = g->cell[IDX(g, i, j)];
      if (a < 0) continue;
      int8_t r = g->cell[IDX(g, i + 1, j)], t = g->cell[IDX(g, i, j + 1)];
      if (r >= 0) p++, u += r != a;
      if (t >= 0) p++, u += t != a;
    }
  *pairs = p;
  *unlike = u;
}

double geo_grid_interface(const geo_grid *g) {
  double p = (double)g->count1 / (double)g->occupied;
  double den = 2 * p * (1 - p) * (double)g->pairs;
  return den > 0 ? (double)g->unlike / den : 0;
}

#ifdef __SSE2__
/* For the 16 cells from c: per byte, how many of the right, upper and lower
 * neighbours are occupied (cp, 0..3; free is -1, wall -2) and how many are
 * occupied with the other species (cu: a ^ b == 1). */
static inline void pair_counts16(const int8_t *c, int32_t nx, __m128i *cp, __m128i *cu) {
  const __m128i none = _mm_set1_epi8(-1), one = _mm_set1_epi8(1), zero = _mm_setzero_si128();
  __m128i a = _mm_loadu_si128((const __m128i *)c);
  __m128i r = _mm_loadu_si128((const __m128i *)(c + 1));
  __m128i t = _mm_loadu_si128((const __m128i *)(c + nx));
  __m128i b = _mm_loadu_si128((const __m128i *)(c - nx));
  *cp = _mm_sub_epi8(_mm_sub_epi8(_mm_sub_epi8(zero, _mm_cmpgt_epi8(r, none)),
                                  _mm_cmpgt_epi8(t, none)),
                     _mm_cmpgt_epi8(b, none));
  *cu = _mm_sub_epi8(_mm_sub_epi8(_mm_sub_epi8(zero, _mm_cmpeq_epi8(_mm_xor_si128(a, r), one)),
                                  _mm_cmpeq_epi8(_mm_xor_si128(a, t), one)),
                     _mm_cmpeq_epi8(_mm_xor_si128(a, b), one));
}
#endif

/* Pairs and unlike pairs between the occupied run cell[id .. id+n) and its
 * occupied 4-neighbours as the grid holds them now; the pairs inside the run
 * are counted once (each cell counts its right, upper and lower neighbour;
 * the run's first cell also its left one). The run cells are species 0/1, so
 * "occupied and different" is (a ^ b) == 1 (free -1 and wall -2 never give
 * 1 against 0 or 1). The border of WALL cells keeps every read in the grid. */
static void count_run(const int8_t *cell, int32_t id, long n, int32_t nx, long *pairs,
                      long *unlike) {
  const int8_t *c = cell + id;
  long p = c[-1] >= 0, u = (c[-1] ^ c[0]) == 1;
  long k = 0;
#ifdef __SSE2__
  const __m128i zero = _mm_setzero_si128();
  __m128i ap = zero, au = zero;
  for (; k + 16 <= n; k += 16) {
    __m128i cp, cu;
    pair_counts16(c + k, nx, &cp, &cu);
    ap = _mm_add_epi64(ap, _mm_sad_epu8(cp, zero));
    au = _mm_add_epi64(au, _mm_sad_epu8(cu, zero));
  }
  if (k < n) { /* the last 1..15 cells: full loads (the grid is padded), masked */
    const __m128i iota = _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    __m128i keep = _mm_cmplt_epi8(iota, _mm_set1_epi8((char)(n - k)));
    __m128i cp, cu;
    pair_counts16(c + k, nx, &cp, &cu);
    ap = _mm_add_epi64(ap, _mm_sad_epu8(_mm_and_si128(cp, keep), zero));
    au = _mm_add_epi64(au, _mm_sad_epu8(_mm_and_si128(cu, keep), zero));
    k = n;
  }
  p += _mm_cvtsi128_si64(ap) + _mm_cvtsi128_si64(_mm_unpackhi_epi64(ap, ap));
  u += _mm_cvtsi128_si64(au) + _mm_cvtsi128_si64(_mm_unpackhi_epi64(au, au));
#endif
  for (; k < n; k++) {
    int a = c[k], r = c[k + 1], t = c[k + nx], b = c[k - nx];
    p += (r >= 0) + (t >= 0) + (b >= 0);
    u += ((a ^ r) == 1) + ((a ^ t) == 1) + ((a ^ b) == 1);
  }
  *pairs += p;
  *unlike += u;
}

tm_status geo_grid_avalanche(geo_grid *g, double phi_new, double bl_cells,
                             double c_metres, gsl_rng *rng) {
  if (g->occupied >= g->inside) {
    g->phi = phi_new;
    g->n_moved = g->n_down = g->n_layer = 0;
    g->n_up1 = g->n_down1 = g->n_up_run = g->n_down_run = 0;
    return TM_OK;
  }
  double cn = cos(phi_new), sn = sin(phi_new);
  double cc = (c_metres - cn * g->x0 - sn * g->y0) / g->h;
  long nd = 0;
  double tk;
  int32_t ti;
  tm_status st = rebalance(g, g->co, g->so, g->t_key, phi_new, cc, g->occupied,
                           bl_cells, &nd, &tk, &ti);
  if (st != TM_OK) return st;
  g->n_down = nd;
  int8_t *cell = g->cell;
  const int32_t *up = g->up, *down = g->down;
  const geo_run *ur = g->up_run, *dr = g->down_run;
  long nu = g->n_moved, nu1 = g->n_up1, nd1 = g->n_down1;
  long nur = g->n_up_run, ndr = g->n_down_run;
  if (grow((void **)&g->tmp_species, &g->cap_tmp, nu + g->n_layer + 1, 1)) return TM_ENOMEM;
  int8_t *tmp = g->tmp_species;
  /* The interface counters are kept exact by taking every changed cell (or
   * run) out of the bed one at a time (its pairs with the cells still
   * occupied vanish: each pair is counted once, by whichever of its two cells
   * leaves first), then putting the new contents in one at a time (each new
   * pair counted once, by whichever cell arrives second). No marks. */
  long dp = 0, du = 0, pos = 0;
  const int32_t off[4] = {1, -1, g->nx, -g->nx};
  for (long r = 0; r < nur; r++) {
    memcpy(tmp + pos, cell + ur[r].id, (size_t)ur[r].n);
    long p = 0, u = 0;
    count_run(cell, ur[r].id, ur[r].n, g->nx, &p, &u);
    dp -= p;
    du -= u;
    memset(cell + ur[r].id, GEO_FREE, (size_t)ur[r].n);
    pos += ur[r].n;
  }
  for (long k = 0; k < nu1; k++) {
    int32_t c = up[k];
    int sc = cell[c];
    tmp[pos++] = (int8_t)sc;
    cell[c] = GEO_FREE;
    for (int q = 0; q < 4; q++) {
      int sd = cell[c + off[q]];
      dp -= sd >= 0;
      du -= (sd ^ sc) == 1;
    }
  }
  /* Boundary layer: cells that stay in the bed (not just emptied), lie within
   * bl of the old surface and are on the downslope side (the new surface is
   * above the old one there: new depth >= old depth). */
  long nl = 0;
  if (bl_cells > 0) {
    for (long k = 0; k < g->n_layer; k++) {
      int32_t id = g->layer[k];
      if (cell[id] < 0) continue; /* left with the upper wedge */
      int i = id % g->nx, j = id / g->nx;
      double d_new = tk - (cn * i + sn * j);
      if (d_new >= g->layer_d[k]) g->layer[nl++] = id;
    }
  }
  g->n_layer = nl;
  const int32_t *layer = g->layer;
  int8_t *t2 = tmp + nu;
  for (long k = 0; k < nl; k++) {
    int32_t c = layer[k];
    int sc = cell[c];
    t2[k] = (int8_t)sc;
    cell[c] = GEO_FREE;
    for (int q = 0; q < 4; q++) {
      int sd = cell[c + off[q]];
      dp -= sd >= 0;
      du -= (sd ^ sc) == 1;
    }
  }
  /* The random map: the upper wedge's contents land at uniformly random
   * places of the lower wedge (a random permutation, Fisher-Yates); the
   * boundary layer is permuted within itself. */
  geo_random_map(tmp, nu, rng);
  if (nl > 0) geo_random_map(t2, nl, rng);
  pos = 0;
  for (long r = 0; r < ndr; r++) {
    memcpy(cell + dr[r].id, tmp + pos, (size_t)dr[r].n);
    count_run(cell, dr[r].id, dr[r].n, g->nx, &dp, &du);
    pos += dr[r].n;
  }
  for (long k = 0; k < nd1; k++) {
    int32_t c = down[k];
    int sc = tmp[pos++];
    cell[c] = (int8_t)sc;
    for (int q = 0; q < 4; q++) {
      int sd = cell[c + off[q]];
      dp += sd >= 0;
      du += (sd ^ sc) == 1;
    }
  }
  for (long k = 0; k < nl; k++) {
    int32_t c = layer[k];
    int sc = t2[k];
    cell[c] = (int8_t)sc;
    for (int q = 0; q < 4; q++) {
      int sd = cell[c + off[q]];
      dp += sd >= 0;
      du += (sd ^ sc) == 1;
    }
  }
  g->pairs += dp;
  g->unlike += du;
  if (g->touched) {
    for (long r = 0; r < ndr; r++) memset(g->touched + dr[r].id, 1, (size_t)dr[r].n);
    for (long k = 0; k < nd1; k++) g->touched[down[k]] = 1;
    for (long k = 0; k < nl; k++) g->touched[layer[k]] = 1;
  }
  g->phi = phi_new;
  g->co = cn;
  g->so = sn;
  g->t_key = tk;
  g->t_idx = ti;
  g->wedge_cells += g->n_moved;
  return TM_OK;
}

int geo_point_in_polygon(const tm_vec2 *v, int n, tm_vec2 p) {
  int in = 0;
  for (int i = 0, j = n - 1; i < n; j = i++) {
    if ((v[i].y > p.y) != (v[j].y > p.y)) {
      double x = v[j].x + (p.y - v[j].y) * (v[i].x - v[j].x) / (v[i].y - v[j].y);
      if (p.x < x) in = !in;
    }
  }
  return in;
}
