/* The geometric engine in non-convex containers (baffles, stars, any simple
 * polygon). Convex containers never come here: grid.c's wedge exchange is
 * exact for them and stays byte for byte what it was.
 *
 * The rule, per avalanche (new surface normal n, key = n.p in cell units):
 *  1. Level. The bed becomes the M lowest cells by (key, index) among the
 *     cells open to it (inside, not void): one level, which in a non-convex
 *     container may cut the outline in several separate pools. Bed cells
 *     above it leave (they run down the surface), free cells below it are
 *     to be filled.
 *  2. Voids. A free cell below the level is filled only if the flow can
 *     reach it: grains run down the new surface at the static angle theta_s
 *     and go on down only along paths at least that steep (seal_unreached).
 *     Where a baffle blocks the flow (a pocket passed over, the part of it
 *     behind its lip) the cells stay empty under the material that covers
 *     them: they become VOID, the level is found again without them (the
 *     bed rises), until nothing new is sealed.
 *  3. Deposit. The leaving cells' contents land on the cells to be filled by
 *     geo_random_map (the wedge's random map; counts are equal by
 *     construction, so mass is conserved exactly).
 *  4. Arches. A void holds while the cell straight above its highest cell
 *     (the 4-neighbour most along n) is the wall: the arch is carried by the
 *     container. If that cell is free air the void has reached the surface
 *     and opens (its cells become free, the next avalanche fills them). If it
 *     is bed material the arch has nothing to rest on and collapses: every
 *     void cell, highest first, is filled by shifting the bed one cell along
 *     the straight line from it through the container's centroid up to the
 *     free surface (a dent there, refilled by the next avalanche). That
 *     shift is how the bulk, core included, moves toward the baffle; lines
 *     through the centroid make two collapses half a turn apart in a
 *     point-symmetric container undo each other.
 * Cost: one pass over the inside cells per level search (usually 1-3), plus
 * the cells moved. */
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "geo.h"

#define IDX(g, i, j) ((int32_t)(j) * (g)->nx + (int32_t)(i))


enum { R_NONE = 0, R_JOIN = 1, R_LEAVE = 2, R_FAIL = 3, R_OPEN = 4, R_ANOM = 5 };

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

static tm_status count_lines(geo_grid *g);

static tm_status ensure_scratch(geo_grid *g) {
  if (g->role) return TM_OK;
  g->role = calloc((size_t)g->nx * g->ny, 1);
  if (!g->role) return TM_ENOMEM;
  return count_lines(g);
}

/* ---- per-line counts ------------------------------------------------------ */

/* A cell changes between bed (>= 0), free and void: its row and column
 * counts follow. */
static inline void recount(geo_grid *g, int32_t c, int8_t from, int8_t to) {
  int32_t j = c / g->nx, i = c % g->nx + g->ny;
  int df = (to >= 0) - (from >= 0), da = (to == GEO_FREE) - (from == GEO_FREE);
  g->line_occ[j] += df, g->line_occ[i] += df;
  g->line_air[j] += da, g->line_air[i] += da;
}

static tm_status count_lines(geo_grid *g) {
  size_t n = (size_t)(g->ny + g->nx);
  if (!g->line_occ) g->line_occ = malloc(n * sizeof *g->line_occ);
  if (!g->line_air) g->line_air = malloc(n * sizeof *g->line_air);
  if (!g->line_occ || !g->line_air) return TM_ENOMEM;
  memset(g->line_occ, 0, n * sizeof *g->line_occ);
  memset(g->line_air, 0, n * sizeof *g->line_air);
  for (int32_t c = 0; c < g->nx * g->ny; c++) recount(g, c, GEO_WALL, g->cell[c]);
  return TM_OK;
}

/* ---- exact interface bookkeeping for single cells ------------------------ */

static inline void take_out(geo_grid *g, int32_t c, int8_t now) {
  int sc = g->cell[c];
  recount(g, c, (int8_t)sc, now);
  const int32_t off[4] = {1, -1, g->nx, -g->nx};
  g->cell[c] = now;
  for (int q = 0; q < 4; q++) {
    int sd = g->cell[c + off[q]];
    g->pairs -= sd >= 0;
    g->unlike -= sd >= 0 && sd != sc;
  }
}

static inline void put_in(geo_grid *g, int32_t c, int8_t sc) {
  const int32_t off[4] = {1, -1, g->nx, -g->nx};
  recount(g, c, g->cell[c], sc);
  g->cell[c] = sc;
  for (int q = 0; q < 4; q++) {
    int sd = g->cell[c + off[q]];
    g->pairs += sd >= 0;
    g->unlike += sd >= 0 && sd != sc;
  }
}

/* A bed cell changes species: pairs and line counts stay. */
static inline void retype(geo_grid *g, int32_t c, int8_t sc) {
  const int32_t off[4] = {1, -1, g->nx, -g->nx};
  int8_t was = g->cell[c];
  g->cell[c] = sc;
  for (int q = 0; q < 4; q++) {
    int sd = g->cell[c + off[q]];
    g->unlike += sd >= 0 ? (sd != sc) - (sd != was) : 0;
  }
}

/* ---- the level ----------------------------------------------------------- */

typedef struct {
  double key;
  int32_t idx;
  int8_t occ;
} nc_cand;

static inline int cand_less(const nc_cand *a, const nc_cand *b) {
  return a->key < b->key || (a->key == b->key && a->idx < b->idx);
}

/* Moves the k smallest of c[0..n) to the front (k <= n), by quickselect on
 * (key, idx): linear on average, deterministic (middle pivot). */
static void select_k(nc_cand *c, long n, long k) {
  long lo = 0, hi = n - 1;
  while (lo < hi && k > lo && k <= hi) {
    nc_cand piv = c[lo + (hi - lo) / 2];
    long i = lo, j = hi;
    while (i <= j) {
      while (cand_less(&c[i], &piv)) i++;
      while (cand_less(&piv, &c[j])) j--;
      if (i <= j) {
        nc_cand t = c[i];
        c[i] = c[j];
        c[j] = t;
        i++;
        j--;
      }
    }
    if (k <= j) hi = j;
    else if (k >= i) lo = i;
    else break;
  }
}

/* nc_cand lives in the grid's geo_cand scratch (same size). */
_Static_assert(sizeof(nc_cand) == sizeof(geo_cand), "candidate scratch is shared");

/* The real interval of i with a i + b <= t (le) or >= t (!le); empty: lo > hi. */
static void half_line(double a, double b, double t, int le, double *lo, double *hi) {
  *lo = -INFINITY, *hi = INFINITY;
  if (!le) a = -a, b = -b, t = -t;
  if (a == 0) {
    if (!(b <= t)) *lo = 1, *hi = 0;
    return;
  }
  double x = (t - b) / a;
  if (a > 0) *hi = x;
  else *lo = x;
}

typedef struct {
  long n_leave, n_join, n_cand, n_cocc;
  double lo, hi;
} level_scan;

/* Classifies the cells i0..i1 of line j against the band [lo, hi]. */
static inline void scan_range(geo_grid *g, level_scan *L, double ka, double kb_j, int32_t id0,
                              int32_t step, int i0, int i1) {
  nc_cand *cand = (nc_cand *)g->cand;
  const int8_t *cell = g->cell;
  const uint8_t *role = g->role;
  int32_t id = id0 + (int32_t)i0 * step;
  for (int i = i0; i <= i1; i++, id += step) {
    int8_t st = cell[id];
    if (st == GEO_WALL || st == GEO_VOID || role[id] == R_ANOM) continue;
    double k = ka * (double)i + kb_j;
    if (st >= 0) {
      if (k >= L->hi) g->nc_leave[L->n_leave++] = id;
      else if (k > L->lo) cand[L->n_cand++] = (nc_cand){k, id, 1}, L->n_cocc++;
    } else {
      if (k <= L->lo) g->nc_join[L->n_join++] = id;
      else if (k < L->hi) cand[L->n_cand++] = (nc_cand){k, id, 0};
    }
  }
}

/* Finds the level holding `target` cells along (cn, sn) from the cells open
 * to the bed, starting from the estimate cc (cell units): fills nc_leave
 * (bed cells above it) and nc_join (free cells below it). Returns the counts
 * through *nl, *nj, or -1 on no memory. When the bed is the lowest cells
 * under the last level (apart from the listed anomalies), a line is scanned
 * only where the old and the new classification can differ. */
static int find_level(geo_grid *g, double cn, double sn, double cc, long target, int local,
                      double old_rel, long *nl, long *nj) {
  double m = 2.0, diag = (double)g->nx + (double)g->ny + 4;
  long occ_now = g->occupied;
  const double to = old_rel + g->co * g->ox + g->so * g->oy; /* old level, old keys */
  for (long k = 0; k < g->n_anom; k++) g->role[g->nc_anom[k]] = R_ANOM;
  for (;;) {
    level_scan L = {0, 0, 0, 0, cc - m, cc + m};
    const double lo = L.lo, hi = L.hi;
    /* Lines across the band: rows when the surface is flatter than 45 deg
     * in the grid, else columns; a line wholly below the band with no free
     * cell, or wholly above it with no bed cell, has nothing to list. */
    const int by_rows = fabs(sn) >= fabs(cn);
    const int nlines = by_rows ? g->ny : g->nx;
    const int32_t *lo_of = by_rows ? g->row_lo : g->row_lo + g->ny;
    const int32_t *hi_of = by_rows ? g->row_hi : g->row_hi + g->ny;
    const int32_t *occ_of = by_rows ? g->line_occ : g->line_occ + g->ny;
    const int32_t *air_of = by_rows ? g->line_air : g->line_air + g->ny;
    const int32_t step = by_rows ? 1 : g->nx, lstep = by_rows ? g->nx : 1;
    const double ka = by_rows ? cn : sn, kb = by_rows ? sn : cn; /* along, across */
    const double kao = by_rows ? g->co : g->so, kbo = by_rows ? g->so : g->co;
    for (int j = 1; j < nlines - 1; j++) {
      int r0 = lo_of[j], r1 = hi_of[j];
      if (r0 > r1) continue;
      double kb_j = kb * (double)j, e0 = ka * (double)r0 + kb_j, e1 = ka * (double)r1 + kb_j;
      double kmin = e0 < e1 ? e0 : e1, kmax = e0 < e1 ? e1 : e0;
      if (kmax <= lo && air_of[j] == 0) continue;
      if (kmin >= hi && occ_of[j] == 0) continue;
      long span = r1 - r0 + 1;
      if (grow((void **)&g->nc_leave, &g->cap_leave, L.n_leave + span, sizeof *g->nc_leave) ||
          grow((void **)&g->nc_join, &g->cap_join, L.n_join + span, sizeof *g->nc_join) ||
          grow((void **)&g->cand, &g->cap_cand, L.n_cand + span + g->n_anom, sizeof(geo_cand)))
        return -1;
      int32_t id0 = (int32_t)j * lstep;
      if (!local) {
        scan_range(g, &L, ka, kb_j, id0, step, r0, r1);
        continue;
      }
      /* Nothing to list where a cell is surely below both levels (bed that
       * stays) or surely above both (air that stays): two intervals, shrunk
       * by a cell for rounding; scan the rest of the line. */
      double kbo_j = kbo * (double)j, a0, a1, b0, b1;
      double s0, s1, u0, u1;
      half_line(kao, kbo_j, to - 1, 1, &a0, &a1);
      half_line(ka, kb_j, lo, 1, &b0, &b1);
      s0 = fmax(a0, b0), s1 = fmin(a1, b1);
      half_line(kao, kbo_j, to + 1, 0, &a0, &a1);
      half_line(ka, kb_j, hi, 0, &b0, &b1);
      u0 = fmax(a0, b0), u1 = fmin(a1, b1);
      double sk[2][2] = {{s0, s1}, {u0, u1}};
      if (sk[1][0] < sk[0][0]) {
        double t0 = sk[0][0], t1 = sk[0][1];
        sk[0][0] = sk[1][0], sk[0][1] = sk[1][1], sk[1][0] = t0, sk[1][1] = t1;
      }
      long from = r0;
      for (int q = 0; q < 2; q++) {
        if (!(sk[q][0] <= sk[q][1])) continue;
        double x0 = fmax(sk[q][0], (double)r0 - 2) + 1, x1 = fmin(sk[q][1], (double)r1 + 2) - 1;
        long k0 = (long)ceil(x0), k1 = (long)floor(x1);
        if (k0 > k1) continue;
        if (k0 > from) scan_range(g, &L, ka, kb_j, id0, step, (int)from, (int)(k0 - 1 < r1 ? k0 - 1 : r1));
        if (k1 + 1 > from) from = k1 + 1;
      }
      if (from <= r1) scan_range(g, &L, ka, kb_j, id0, step, (int)from, r1);
    }
    /* the anomalies, one by one */
    for (long k = 0; k < g->n_anom; k++) {
      int32_t id = g->nc_anom[k];
      if (g->cell[id] != GEO_FREE) continue;
      double key = cn * (double)(id % g->nx) + sn * (double)(id / g->nx);
      nc_cand *cand = (nc_cand *)g->cand;
      if (key <= lo) g->nc_join[L.n_join++] = id;
      else if (key < hi) cand[L.n_cand++] = (nc_cand){key, id, 0};
    }
    long n_leave = L.n_leave, n_join = L.n_join, n_cand = L.n_cand, n_cocc = L.n_cocc;
    /* cells of the new bed still to take from the band */
    long need = target - (occ_now - n_leave - n_cocc) - n_join;
    if ((need >= 0 && need <= n_cand) || m > diag) {
      if ((need < 0 || need > n_cand) && local) { /* defensive: scan everything */
        local = 0;
        m = 2.0;
        continue;
      }
      if (need < 0 || need > n_cand) return -1; /* defensive: cannot happen */
      nc_cand *cand = (nc_cand *)g->cand;
      select_k(cand, n_cand, need);
      if (grow((void **)&g->nc_leave, &g->cap_leave, n_leave + n_cand, sizeof *g->nc_leave) ||
          grow((void **)&g->nc_join, &g->cap_join, n_join + n_cand, sizeof *g->nc_join))
        return -1;
      cand = (nc_cand *)g->cand;
      for (long k = 0; k < n_cand; k++) {
        if (k < need && !cand[k].occ) g->nc_join[n_join++] = cand[k].idx;
        else if (k >= need && cand[k].occ) g->nc_leave[n_leave++] = cand[k].idx;
      }
      /* the level reached: the highest key taken (for the next estimate) */
      double top = lo;
      for (long k = 0; k < need; k++) top = cand[k].key > top ? cand[k].key : top;
      g->nc_level = top - (cn * g->ox + sn * g->oy);
      g->nc_have_level = 1;
      for (long k = 0; k < g->n_anom; k++) g->role[g->nc_anom[k]] = R_NONE;
      *nl = n_leave;
      *nj = n_join;
      return 0;
    }
    m *= 2;
  }
}

/* ---- cells the flow cannot reach ---------------------------------------- */

/* The grains of an avalanche run down the new surface at the static angle
 * theta_s and go on down only along paths that descend at least that
 * steeply (flatter, they stop): a free cell below the level fills only if
 * such a path leads to it from the flow. Read upwards: from the cell, steps
 * within 90 deg - theta_s of straight up (against gravity, which in the
 * container frame is the surface normal n turned by theta_s toward the
 * upslope side) through cells that are not wall, void or bed that stays,
 * to the open air above the level or to the leaving material. A pocket
 * whose mouth faces downslope, or the part of it behind the baffle's lip
 * upstream, is passed over: the flow is blocked by the baffle and a void
 * stays under the material that covers the mouth (the paper's Figure 8b).
 * Steps are the primitive offsets up to 3 cells (directions every 8-18
 * deg; a step checks the cells it crosses) whose rise is at least half a
 * cell, so the cells can be taken highest first in half-cell buckets and
 * every step's end is decided before its start. Marks the unreached cells
 * VOID and removes them from nc_join; returns how many, -1 on no memory. */
typedef struct {
  int dx, dy, nm;
  int mx[2], my[2]; /* the cells the step crosses */
  int32_t lin, lm[2]; /* the same as index offsets */
} nc_step;

static int reach_steps(double ux, double uy, double cone, nc_step *st) {
  int n = 0;
  double al[48], cc = cos(cone) - 1e-9;
  for (int dx = -3; dx <= 3; dx++)
    for (int dy = -3; dy <= 3; dy++) {
      int a = abs(dx), b = abs(dy), g = a, h = b;
      while (h) {
        int t = g % h;
        g = h;
        h = t;
      }
      if (g != 1) continue; /* zero or not primitive */
      double rise = ux * dx + uy * dy, cosang = rise / sqrt((double)(dx * dx + dy * dy));
      if (rise < 0.501 || cosang < cc) continue;
      nc_step s = {dx, dy, 0, {0, 0}, {0, 0}, 0, {0, 0}};
      int m = a > b ? a : b;
      for (int k = 1; k < m; k++) {
        s.mx[s.nm] = (int)lround((double)dx * k / m);
        s.my[s.nm] = (int)lround((double)dy * k / m);
        s.nm++;
      }
      /* best aligned first: most cells find a way on their first step */
      int q = n++;
      for (; q > 0 && al[q - 1] < cosang; q--) st[q] = st[q - 1], al[q] = al[q - 1];
      st[q] = s, al[q] = cosang;
    }
  return n;
}

static long seal_unreached(geo_grid *g, double cn, double sn, long nl, long *nj) {
  long n = *nj;
  if (n == 0) return 0;
  uint8_t *role = g->role;
  const int8_t *cell = g->cell;
  double ts = g->nc_dir ? g->nc_theta_s : 52 * M_PI / 180;
  int dir = g->nc_dir ? g->nc_dir : 1;
  /* up (against gravity): n turned by theta_s toward upslope, -t, where the
   * downslope tangent t is n turned by -90 deg (cw rotation) or +90 (ccw) */
  double ux = cos(ts) * cn - sin(ts) * dir * sn, uy = cos(ts) * sn + sin(ts) * dir * cn;
  nc_step steps[48];
  int ns = reach_steps(ux, uy, 0.5 * M_PI - ts, steps);
  /* as index offsets: a step's first crossed cell is a neighbour, so from an
   * inside cell it stops at the grid's outer ring of wall cells before it
   * could leave the grid (the crossed cells are checked first) */
  for (int q = 0; q < ns; q++) {
    steps[q].lin = steps[q].dy * g->nx + steps[q].dx;
    for (int m = 0; m < steps[q].nm; m++) steps[q].lm[m] = steps[q].my[m] * g->nx + steps[q].mx[m];
  }
  for (long k = 0; k < nl; k++) role[g->nc_leave[k]] = R_LEAVE;
  for (long k = 0; k < n; k++) role[g->nc_join[k]] = R_JOIN;
  if (grow((void **)&g->nc_stack, &g->cap_stack, n + 1, sizeof *g->nc_stack)) return -1;
  /* First pass: follow the best-aligned step from each joining cell through
   * joining cells; a chain that ends in the air, the flow or a cell already
   * reached is reached. A chain that is blocked is marked R_FAIL (a later
   * chain stops there) and only those cells go through the full rule, with
   * the reached cells as sources: the same answer, at a cost of one step per
   * cell where nothing is sealed. */
  int32_t *chain = g->nc_stack;
  long n_fail = 0;
  {
    const nc_step *s0 = &steps[0];
    for (long k = 0; k < n; k++) {
      int32_t x = g->nc_join[k];
      long len = 0;
      while (role[x] == R_JOIN && ns > 0) {
        chain[len++] = x;
        int pass = 1;
        for (int m = 0; m < s0->nm && pass; m++) {
          int32_t y = x + s0->lm[m];
          pass = cell[y] == GEO_FREE || role[y] == R_LEAVE;
        }
        if (!pass) break;
        x += s0->lin;
      }
      int open = role[x] == R_OPEN || role[x] == R_LEAVE || (cell[x] == GEO_FREE && role[x] == R_NONE);
      for (long h = 0; h < len; h++) role[chain[h]] = open ? R_OPEN : R_FAIL;
      n_fail += open ? 0 : len;
    }
    if (n_fail == 0) {
      for (long k = 0; k < n; k++) role[g->nc_join[k]] = R_NONE;
      for (long k = 0; k < nl; k++) role[g->nc_leave[k]] = R_NONE;
      return 0;
    }
  }
  /* the blocked cells highest first: half-cell buckets of u.p */
  if (grow((void **)&g->nc_bucket, &g->cap_bucket, 2 * n_fail + 1, sizeof *g->nc_bucket)) return -1;
  int32_t *qk = g->nc_bucket, *fail = g->nc_bucket + n_fail;
  long qmin = LONG_MAX, qmax = LONG_MIN, f = 0;
  for (long k = 0; k < n; k++) {
    int32_t id = g->nc_join[k];
    if (role[id] != R_FAIL) continue;
    long q = (long)floor(2.0 * (ux * (double)(id % g->nx) + uy * (double)(id / g->nx)));
    qk[f] = (int32_t)q;
    fail[f++] = id;
    qmin = q < qmin ? q : qmin;
    qmax = q > qmax ? q : qmax;
  }
  long nb = qmax - qmin + 1;
  if (grow((void **)&g->nc_bucket, &g->cap_bucket, nb + 1 + 3 * n_fail, sizeof *g->nc_bucket))
    return -1;
  qk = g->nc_bucket, fail = g->nc_bucket + n_fail;
  int32_t *start = g->nc_bucket + 2 * n_fail, *order = g->nc_bucket + 2 * n_fail + nb + 1;
  memset(start, 0, (size_t)(nb + 1) * sizeof *start);
  for (long k = 0; k < n_fail; k++) start[qmax - qk[k] + 1]++;
  for (long b = 0; b < nb; b++) start[b + 1] += start[b];
  for (long k = 0; k < n_fail; k++) order[start[qmax - qk[k]]++] = fail[k];
  int32_t *sealed_ids = g->nc_stack;
  long sealed = 0;
  for (long k = 0; k < n_fail; k++) {
    int32_t c = order[k];
    int ok = 0;
    for (int q = 0; q < ns && !ok; q++) {
      int src = 1;
      for (int m = 0; m < steps[q].nm && src; m++) {
        int32_t x = c + steps[q].lm[m];
        src = cell[x] == GEO_FREE || role[x] == R_LEAVE; /* air, joining or flow */
      }
      int32_t d = c + steps[q].lin;
      ok = src && ((cell[d] == GEO_FREE && role[d] == R_NONE) || role[d] == R_LEAVE ||
                   role[d] == R_OPEN);
    }
    if (ok) role[c] = R_OPEN;
    else sealed_ids[sealed++] = c;
  }
  for (long k = 0; k < n; k++) role[g->nc_join[k]] = R_NONE;
  for (long k = 0; k < nl; k++) role[g->nc_leave[k]] = R_NONE;
  if (sealed == 0) return 0;
  if (grow((void **)&g->nc_void, &g->cap_void, g->n_void_list + sealed, sizeof *g->nc_void))
    return -1;
  for (long k = 0; k < sealed; k++) {
    recount(g, sealed_ids[k], GEO_FREE, GEO_VOID);
    g->cell[sealed_ids[k]] = GEO_VOID;
    g->nc_void[g->n_void_list++] = sealed_ids[k];
  }
  g->void_cells += sealed;
  long m = 0;
  for (long k = 0; k < n; k++)
    if (g->cell[g->nc_join[k]] == GEO_FREE) g->nc_join[m++] = g->nc_join[k];
  *nj = m;
  return sealed;
}

/* ---- arches -------------------------------------------------------------- */

/* A free cell left below the level (the next level search lists it). When
 * the list cannot grow, the next search scans every line instead. */
static void add_anomaly(geo_grid *g, int32_t c) {
  if (grow((void **)&g->nc_anom, &g->cap_anom, g->n_anom + 1, sizeof *g->nc_anom)) {
    g->nc_have_level = 0;
    return;
  }
  g->nc_anom[g->n_anom++] = c;
}

/* Fills void cell c by shifting the bed one cell along the line from c
 * through the centroid: the bed cells on it up to the first free cell move
 * one step toward c (other voids on the line are jumped, they collapse in
 * their own turn). Where the wall blocks the line first, the void moves up
 * to the wall. */
static void shift_into(geo_grid *g, int32_t c) {
  int ci = c % g->nx, cj = c / g->nx;
  double dx = g->ox - ci, dy = g->oy - cj, len = hypot(dx, dy);
  if (len < 0.5) { /* at the centroid: straight up */
    dx = cos(g->phi), dy = sin(g->phi), len = 1;
  }
  dx /= len, dy /= len;
  int32_t *col = g->nc_stack;
  long k = 0, cap = g->cap_stack;
  int32_t prev = c;
  int8_t end = GEO_WALL;
  for (int s = 1; s < 4 * (g->nx + g->ny); s++) {
    /* nearest cell (floor(x + 0.5): lround's result except at exact
     * halves, which the path never lands on in practice; inline, it is
     * the walk's main cost) */
    double fx = ci + s * dx + 0.5, fy = cj + s * dy + 0.5;
    if (fx < 0 || fy < 0) break;
    long i = (long)fx, j = (long)fy;
    if (i < 0 || j < 0 || i >= g->nx || j >= g->ny) break;
    int32_t id = IDX(g, i, j);
    if (id == prev) continue;
    prev = id;
    int8_t st = g->cell[id];
    if (st >= 0) {
      if (k >= cap) break;
      col[k++] = id;
      continue;
    }
    if (st == GEO_VOID) continue; /* another void: the material jumps it */
    end = st;
    break;
  }
  if (k == 0) return;
  /* c takes col[0]'s contents, col[i] col[i+1]'s, the last one becomes free
   * (the line reached the air) or the void (the line was blocked). */
  recount(g, c, GEO_VOID, GEO_FREE);
  g->cell[c] = GEO_FREE; /* was VOID: no pairs to remove */
  g->void_cells--;
  put_in(g, c, g->cell[col[0]]);
  if (g->touched) g->touched[c] = g->touched[col[0]];
  /* bed to bed along the line: occupancy and pairs stay, only unlike pairs
   * change, and only where the species changes */
  for (long i = 0; i + 1 < k; i++) {
    int8_t was = g->cell[col[i]], sp = g->cell[col[i + 1]];
    if (g->touched) g->touched[col[i]] = g->touched[col[i + 1]];
    if (sp != was) retype(g, col[i], sp);
  }
  int32_t last = col[k - 1];
  take_out(g, last, GEO_FREE);
  if (g->touched) g->touched[last] = 0;
  g->shifted_cells += k;
  if (end == GEO_FREE) {
    /* the dent is at the surface: grains resting above it (the line reached
     * the air sideways, through a corner) settle into it, so it opens to the
     * air above and the next avalanche fills it */
    const double cn = g->co, sn = g->so;
    const int32_t up = fabs(cn) >= fabs(sn) ? (cn > 0 ? 1 : -1) : (sn > 0 ? g->nx : -g->nx);
    while (g->cell[last + up] >= 0) {
      int32_t a = last + up;
      put_in(g, last, g->cell[a]);
      if (g->touched) g->touched[last] = g->touched[a];
      take_out(g, a, GEO_FREE);
      if (g->touched) g->touched[a] = 0;
      last = a;
      g->shifted_cells++;
    }
    add_anomaly(g, last);
  }
  if (end != GEO_FREE) { /* blocked: the void moved up to the blocker */
    recount(g, last, GEO_FREE, GEO_VOID);
    g->cell[last] = GEO_VOID;
    g->void_cells++;
    if (g->n_void_list < g->cap_void) g->nc_void[g->n_void_list++] = last;
  }
}

/* Labels the void components and applies the arch rule to each. */
static tm_status arches(geo_grid *g) {
  if (g->void_cells == 0) {
    g->n_void_list = 0;
    return TM_OK;
  }
  /* the list may hold ids that stopped being voids: compact it */
  long m = 0;
  for (long k = 0; k < g->n_void_list; k++)
    if (g->cell[g->nc_void[k]] == GEO_VOID && !g->role[g->nc_void[k]]) {
      g->role[g->nc_void[k]] = 1;
      g->nc_void[m++] = g->nc_void[k];
    }
  for (long k = 0; k < m; k++) g->role[g->nc_void[k]] = 0;
  g->n_void_list = m;
  if (grow((void **)&g->nc_stack, &g->cap_stack, 4 * (g->nx + g->ny) + m + 16,
           sizeof *g->nc_stack) ||
      grow((void **)&g->nc_join, &g->cap_join, m + 1, sizeof *g->nc_join) ||
      grow((void **)&g->nc_void, &g->cap_void, 2 * m + 16, sizeof *g->nc_void))
    return TM_ENOMEM;
  const double cn = g->co, sn = g->so;
  const int32_t off[4] = {1, -1, g->nx, -g->nx};
  /* the neighbour most along n */
  int32_t up = fabs(cn) >= fabs(sn) ? (cn > 0 ? 1 : -1) : (sn > 0 ? g->nx : -g->nx);
  long n0 = m, n_mark = 0;
  for (long k = 0; k < n0; k++) {
    int32_t seed = g->nc_void[k];
    if (g->cell[seed] != GEO_VOID || g->role[seed]) continue;
    /* the component, in nc_join */
    long nc = 0;
    g->role[seed] = 1;
    g->nc_join[nc++] = seed;
    for (long h = 0; h < nc; h++) {
      int32_t x = g->nc_join[h];
      for (int q = 0; q < 4; q++) {
        int32_t d = x + off[q];
        if (g->cell[d] == GEO_VOID && !g->role[d]) {
          if (grow((void **)&g->nc_join, &g->cap_join, nc + 2, sizeof *g->nc_join))
            return TM_ENOMEM;
          g->role[d] = 1;
          g->nc_join[nc++] = d;
        }
      }
    }
    /* the marks, to clear at the end (nc_bucket is seal_trapped's scratch,
     * free here) */
    if (grow((void **)&g->nc_bucket, &g->cap_bucket, n_mark + nc, sizeof *g->nc_bucket))
      return TM_ENOMEM;
    memcpy(g->nc_bucket + n_mark, g->nc_join, (size_t)nc * sizeof *g->nc_join);
    n_mark += nc;
    int32_t top = seed;
    double ktop = -INFINITY;
    for (long h = 0; h < nc; h++) {
      int32_t x = g->nc_join[h];
      double kk = cn * (x % g->nx) + sn * (x / g->nx);
      if (kk > ktop || (kk == ktop && x > top)) ktop = kk, top = x;
    }
    int8_t above = g->cell[top + up];
    if (above == GEO_WALL) continue; /* the container carries the arch */
    if (above == GEO_FREE) {         /* reached the surface: opens */
      for (long h = 0; h < nc; h++) {
        recount(g, g->nc_join[h], GEO_VOID, GEO_FREE);
        g->cell[g->nc_join[h]] = GEO_FREE;
        add_anomaly(g, g->nc_join[h]);
      }
      g->void_cells -= nc;
      g->voids_opened++;
      continue;
    }
    /* collapse, highest cells first (a simple insertion by key: components
     * are small) */
    g->arches_collapsed++;
    int32_t *comp = g->nc_join;
    for (long a = 1; a < nc; a++) {
      int32_t x = comp[a];
      double kx = cn * (x % g->nx) + sn * (x / g->nx);
      long b = a;
      while (b > 0 && cn * (comp[b - 1] % g->nx) + sn * (comp[b - 1] / g->nx) < kx) {
        comp[b] = comp[b - 1];
        b--;
      }
      comp[b] = x;
    }
    for (long h = 0; h < nc; h++) {
      int32_t x = comp[h];
      if (g->cell[x] == GEO_VOID) shift_into(g, x);
    }
  }
  /* component marks, including cells that stopped being voids */
  for (long k = 0; k < n_mark; k++) g->role[g->nc_bucket[k]] = 0;
  return TM_OK;
}

/* ---- public -------------------------------------------------------------- */

tm_status geo_nc_fill(geo_grid *g, long M) {
  tm_status st = ensure_scratch(g);
  if (st != TM_OK) return st;
  g->ox = -g->x0 / g->h;
  g->oy = -g->y0 / g->h;
  long nl = 0, nj = 0;
  long keep = g->occupied;
  g->occupied = 0;
  double cc = 0.5 * (g->ny - 1);
  if (find_level(g, 0.0, 1.0, cc, M, 0, 0.0, &nl, &nj) < 0) return TM_ENOMEM;
  for (long k = 0; k < nj; k++) g->cell[g->nc_join[k]] = 0;
  g->occupied = keep;
  st = count_lines(g);
  if (st != TM_OK) return st;
  g->phi = M_PI / 2;
  g->co = 0;
  g->so = 1;
  return TM_OK;
}

tm_status geo_nc_avalanche(geo_grid *g, double phi_new, double c_metres, gsl_rng *rng) {
  tm_status st = ensure_scratch(g);
  if (st != TM_OK) return st;
  double cn = cos(phi_new), sn = sin(phi_new);
  /* estimate of the level: the last level at the same distance from the
   * centroid (the band widens if it is off), else the continuous cut */
  double cc = g->nc_have_level ? g->nc_level + cn * g->ox + sn * g->oy
                               : (c_metres - cn * g->x0 - sn * g->y0) / g->h;
  long nl = 0, nj = 0;
  /* sealing raises the level, which may seal more: until nothing new (each
   * round seals at least one cell, so this ends; 64 rounds is far beyond
   * what a container needs, after which the last level is taken as is) */
  const int local = g->nc_have_level;
  const double old_rel = g->nc_level;
  for (int it = 0;; it++) {
    if (find_level(g, cn, sn, cc, g->occupied, local, old_rel, &nl, &nj) < 0) return TM_ENOMEM;
    if (it >= 64) break;
    long sealed = seal_unreached(g, cn, sn, nl, &nj);
    if (sealed < 0) return TM_ENOMEM;
    g->voids_formed += sealed;
    if (sealed == 0) break;
  }
  if (nl != nj) return TM_EINTERNAL; /* defensive: the level keeps M cells */
  if (grow((void **)&g->tmp_species, &g->cap_tmp, nl + 1, 1)) return TM_ENOMEM;
  int8_t *tmp = g->tmp_species;
  for (long k = 0; k < nl; k++) {
    int32_t c = g->nc_leave[k];
    tmp[k] = g->cell[c];
    take_out(g, c, GEO_FREE);
    if (g->touched) g->touched[c] = 0;
  }
  geo_random_map(tmp, nl, rng);
  for (long k = 0; k < nj; k++) {
    put_in(g, g->nc_join[k], tmp[k]);
    if (g->touched) g->touched[g->nc_join[k]] = 1;
  }
  g->n_anom = 0; /* every anomaly was listed, so the bed is consistent again */
  g->n_moved = nl;
  g->n_down = nj;
  g->wedge_cells += nl;
  g->phi = phi_new;
  g->co = cn;
  g->so = sn;
  return arches(g);
}

long geo_nc_void_count(geo_grid *g, long *cells) {
  *cells = g->void_cells;
  if (g->void_cells == 0 || !g->role) return 0;
  if (grow((void **)&g->nc_stack, &g->cap_stack, g->void_cells + 1, sizeof *g->nc_stack))
    return -1;
  const int32_t off[4] = {1, -1, g->nx, -g->nx};
  long comps = 0;
  int32_t *stack = g->nc_stack;
  for (long k = 0; k < g->n_void_list; k++) {
    int32_t s = g->nc_void[k];
    if (g->cell[s] != GEO_VOID || g->role[s]) continue;
    comps++;
    long top = 0;
    g->role[s] = 1;
    if (top < g->cap_stack) stack[top++] = s;
    while (top > 0) {
      int32_t x = stack[--top];
      for (int q = 0; q < 4; q++) {
        int32_t d = x + off[q];
        if (g->cell[d] == GEO_VOID && !g->role[d] && top < g->cap_stack) {
          g->role[d] = 1;
          stack[top++] = d;
        }
      }
    }
  }
  for (long k = 0; k < g->n_void_list; k++) g->role[g->nc_void[k]] = 0;
  return comps;
}
