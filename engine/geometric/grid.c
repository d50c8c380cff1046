/* The geometric engine's grid kernel. The grid stays in the container frame and
 * gravity turns instead: the bed is always "the M occupied cells lowest along
 * the current surface normal" (ranked by key = n.p, ties by cell index), so an
 * avalanche is an exchange between the cells that leave that set (upper wedge)
 * and the cells that join it (lower wedge) — equal counts by construction,
 * mass conserved exactly. Only the region between the old and the new surface
 * (the two wedges) plus a thin band along the new surface is scanned; only the
 * cells in that band are ranked (histogram selection); the interface counters
 * are updated from the changed cells alone. Cost ~ wedge + surface length. */
#include <gsl/gsl_rng.h>
#include <math.h>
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
  memset(g, 0, sizeof *g);
}

tm_status geo_grid_build(geo_grid *g, const tm_shape *s, int cells) {
  memset(g, 0, sizeof *g);
  double w = s->xmax - s->xmin, hgt = s->ymax - s->ymin;
  g->h = fmax(w, hgt) / cells;
  int cols = (int)ceil(w / g->h - 1e-9), rows = (int)ceil(hgt / g->h - 1e-9);
  g->nx = cols + 2;
  g->ny = rows + 2;
  g->x0 = 0.5 * (s->xmin + s->xmax) - 0.5 * (g->nx - 1) * g->h;
  g->y0 = 0.5 * (s->ymin + s->ymax) - 0.5 * (g->ny - 1) * g->h;
  size_t n = (size_t)g->nx * (size_t)g->ny;
  g->cell = malloc(n);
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
  for (int j = 0; j < g->ny; j++) {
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

/* Scans the region between the old and the new surface. Occupied cells above
 * the band (key' >= c + m) go straight to up[], free cells below it (key' <=
 * c - m) straight to down[]; cells inside the band (|key' - c| < m) become
 * candidates for the exact rank selection; occupied cells within bl of the old
 * surface become boundary-layer candidates (old depth in layer_d). Returns
 * the candidate count (occupied ones in *n_occ), or -1 (no memory). */
static long scan_band(geo_grid *g, const scan_lines *L, long *n_occ, long *n_up,
                      long *n_down) {
  long n = 0, nu = 0, nd = 0, no = 0, nl = 0;
  double cm = 0.5 * (L->co + L->cn), sm = 0.5 * (L->so + L->sn);
  bool by_row = fabs(cm) >= fabs(sm);
  int outer_n = by_row ? g->ny : g->nx;
  const int32_t *olo = by_row ? g->row_lo : g->row_lo + g->ny;
  const int32_t *ohi = by_row ? g->row_hi : g->row_hi + g->ny;
  /* inner coordinate where a*inner + b*outer = t */
  double a_o = by_row ? L->co : L->so, b_o = by_row ? L->so : L->co;
  double a_n = by_row ? L->cn : L->sn, b_n = by_row ? L->sn : L->cn;
  const double lo_band = L->c - L->m, hi_band = L->c + L->m;
  const int8_t *cell = g->cell;
  const int32_t stride = by_row ? 1 : g->nx;
  for (int o = 0; o < outer_n; o++) {
    if (olo[o] > ohi[o]) continue;
    double xa = (L->t_old - b_o * o) / a_o;
    double x1 = (lo_band - b_n * o) / a_n;
    double x2 = (hi_band - b_n * o) / a_n;
    double lo = xa < x1 ? xa : x1, hi = xa > x1 ? xa : x1;
    lo = lo < x2 ? lo : x2;
    hi = hi > x2 ? hi : x2;
    if (L->bl > 0) {
      double xb = (L->t_old - L->bl - b_o * o) / a_o;
      lo = lo < xb ? lo : xb;
      hi = hi > xb ? hi : xb;
    }
    long ilo = (long)floor(lo) - 1, ihi = (long)ceil(hi) + 1;
    if (ilo < olo[o]) ilo = olo[o];
    if (ihi > ohi[o]) ihi = ohi[o];
    if (ilo > ihi) continue;
    long span = ihi - ilo + 1;
    if (grow((void **)&g->cand, &g->cap_cand, n + span, sizeof *g->cand) ||
        grow((void **)&g->up, &g->cap_moved, nu + span, sizeof *g->up) ||
        grow((void **)&g->down, &g->cap_down, nd + span, sizeof *g->down))
      return -1;
    if (L->bl > 0 && (grow((void **)&g->layer, &g->cap_layer, nl + span, sizeof *g->layer) ||
                      grow((void **)&g->layer_d, &g->cap_layer_d, nl + span,
                           sizeof *g->layer_d)))
      return -1;
    /* key' along the line: k0 + dk * inner */
    double dk = by_row ? L->cn : L->sn;
    double k0 = by_row ? L->sn * o : L->cn * o;
    double dko = by_row ? L->co : L->so, k0o = by_row ? L->so * o : L->co * o;
    /* Cells more than one cell beyond a band edge are classified from their
     * state alone (their key is at least |dk| >= 0.38 from the edge, far
     * beyond rounding): the wedges' interiors need no key. The band and its
     * one-cell margins take the full test. Without a boundary layer only. */
    long sure_up_lo = ihi + 1, sure_up_hi = ihi, sure_dn_lo = ihi + 1, sure_dn_hi = ihi;
    if (L->bl <= 0) {
      double xh = (hi_band - k0) / dk, xl = (lo_band - k0) / dk;
      if (dk > 0) {
        sure_up_lo = (long)ceil(xh) + 1, sure_up_hi = ihi;   /* key' >= hi_band */
        sure_dn_lo = ilo, sure_dn_hi = (long)floor(xl) - 1; /* key' <= lo_band */
      } else {
        sure_up_lo = ilo, sure_up_hi = (long)floor(xh) - 1;
        sure_dn_lo = (long)ceil(xl) + 1, sure_dn_hi = ihi;
      }
    }
    int32_t id0 = by_row ? IDX(g, ilo, o) : IDX(g, o, ilo);
    long in = ilo;
    while (in <= ihi) {
      int32_t id = id0 + (int32_t)(in - ilo) * stride;
      if (in >= sure_up_lo && in <= sure_up_hi) {
        long end = sure_up_hi < ihi ? sure_up_hi : ihi;
        for (; in <= end; in++, id += stride)
          if (cell[id] >= 0) g->up[nu++] = id;
        continue;
      }
      if (in >= sure_dn_lo && in <= sure_dn_hi) {
        long end = sure_dn_hi < ihi ? sure_dn_hi : ihi;
        for (; in <= end; in++, id += stride)
          if (cell[id] == GEO_FREE) g->down[nd++] = id;
        continue;
      }
      /* full test for one cell */
      int8_t st = cell[id];
      if (st != GEO_WALL) {
        double kn = k0 + dk * (double)in;
        if (st >= 0) {
          if (kn >= hi_band) {
            g->up[nu++] = id;
          } else if (kn > lo_band) {
            geo_cand *c = &g->cand[n++];
            c->key = kn;
            c->idx = id;
            c->occ = 1;
            no++;
          }
          if (L->bl > 0) {
            double d_old = L->t_old - (k0o + dko * (double)in);
            if (d_old < L->bl) {
              g->layer_d[nl] = d_old;
              g->layer[nl++] = id;
            }
          }
        } else if (kn <= lo_band) {
          g->down[nd++] = id;
        } else if (kn < hi_band) {
          geo_cand *c = &g->cand[n++];
          c->key = kn;
          c->idx = id;
          c->occ = 0;
        }
      }
      in++;
    }
  }
  g->n_layer = nl;
  *n_occ = no;
  *n_up = nu;
  *n_down = nd;
  return n;
}

/* Core of both init and avalanche: makes the occupied set the M lowest cells
 * along phi_new, starting from a set of `current` cells that is the lowest
 * along (co, so) up to the exact threshold t_old. On return up[0..n_moved)
 * lists the occupied cells that leave, down[0..n_down) the free cells that
 * join, layer[] the boundary-layer candidates (filtered by the caller), and
 * (tk, ti) the new exact threshold. */
static tm_status rebalance(geo_grid *g, double co, double so, double t_old,
                           double phi_new, double c_cells, long current,
                           double bl, long *n_down, double *tk, int32_t *ti) {
  scan_lines L = {co, so, t_old, cos(phi_new), sin(phi_new), c_cells, 2.0, bl};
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
  if (grow((void **)&g->up, &g->cap_moved, nu + n, sizeof *g->up) ||
      grow((void **)&g->down, &g->cap_down, nd + n, sizeof *g->down))
    return TM_ENOMEM;
  for (long k = 0; k < n; k++) {
    int f = g->cand[k].occ;
    if (f == 1) g->up[nu++] = g->cand[k].idx;        /* occupied, now out */
    else if (f == 2) g->down[nd++] = g->cand[k].idx; /* free, now in */
  }
  g->n_moved = nu;
  *n_down = nd;
  return TM_OK;
}

/* Uniform integer in [0, n) from 32 random bits (Lemire's multiply-shift with
 * rejection: unbiased); mt19937 gives exactly 32 bits per draw. */
static inline uint32_t rand_below(gsl_rng *rng, uint32_t n) {
  uint64_t m = (uint64_t)(uint32_t)gsl_rng_get(rng) * n;
  uint32_t l = (uint32_t)m;
  if (l < n) {
    uint32_t t = (uint32_t)(-n) % n;
    while (l < t) {
      m = (uint64_t)(uint32_t)gsl_rng_get(rng) * n;
      l = (uint32_t)m;
    }
  }
  return (uint32_t)(m >> 32);
}

/* Fisher-Yates shuffle with unbiased bounded draws from the GSL generator. */
static void shuffle8(int8_t *a, long n, gsl_rng *rng) {
  for (long i = n - 1; i > 0; i--) {
    long j = (long)rand_below(rng, (uint32_t)(i + 1));
    int8_t t = a[i];
    a[i] = a[j];
    a[j] = t;
  }
}

tm_status geo_grid_fill(geo_grid *g, const geo_config *cfg, tm_errors *errs) {
  long M = lround(cfg->mass_fraction * (double)g->inside);
  if (M > g->inside) M = g->inside;
  if (M < 2)
    return tm_errors_add(errs, "/resolution/cells",
                         "the fill holds fewer than 2 cells at %d cells across; "
                         "raise the resolution or the fill", cfg->cells);
  g->occupied = M;
  g->phi = M_PI / 2;
  double c = cos(g->phi), s = sin(g->phi);
  if (M == g->inside) {
    /* Full: every inside cell is occupied; no avalanche ever moves one. */
    for (long k = 0; k < (long)g->nx * g->ny; k++)
      if (g->cell[k] == GEO_FREE) g->cell[k] = 0;
    g->t_key = INFINITY;
    g->t_idx = INT32_MAX;
  } else {
    /* Start from the cells below the continuous fill line, then rebalance to
     * exactly M by rank (the same exchange an avalanche does). */
    double cm = tm_shape_cut_for_area(&cfg->shape, g->phi,
                                      (double)M / (double)g->inside * cfg->shape.area);
    double cc = (cm - c * g->x0 - s * g->y0) / g->h;
    long cur = 0;
    for (int j = 0; j < g->ny; j++)
      for (int i = g->row_lo[j]; i <= g->row_hi[j]; i++) {
        int32_t id = IDX(g, i, j);
        if (g->cell[id] == GEO_FREE && c * i + s * j <= cc) {
          g->cell[id] = 0;
          cur++;
        }
      }
    long nd = 0;
    double tk;
    int32_t ti;
    tm_status st = rebalance(g, c, s, cc, g->phi, cc, cur, 0, &nd, &tk, &ti);
    if (st != TM_OK) return st;
    for (long k = 0; k < g->n_moved; k++) g->cell[g->up[k]] = GEO_FREE;
    for (long k = 0; k < nd; k++) g->cell[g->down[k]] = 0;
    g->t_key = tk;
    g->t_idx = ti;
  }
  g->co = c;
  g->so = s;
  /* Species layout (species 0 red, 1 blue; paper Figure 3: red right). */
  long half = M / 2, k1 = 0;
  if (cfg->layout == GEO_LAYOUT_SIDE) {
    for (int i = 0; i < g->nx; i++)
      for (int j = 0; j < g->ny; j++) {
        int32_t id = IDX(g, i, j);
        if (g->cell[id] >= 0) g->cell[id] = (int8_t)(k1 < half ? 1 : 0), k1 += k1 < half;
      }
  } else if (cfg->layout == GEO_LAYOUT_TOP) {
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++) {
        int32_t id = IDX(g, i, j);
        if (g->cell[id] >= 0) g->cell[id] = (int8_t)(k1 < half ? 1 : 0), k1 += k1 < half;
      }
  } else {
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++) {
        int32_t id = IDX(g, i, j);
        if (g->cell[id] < 0) continue;
        tm_vec2 p = {g->x0 + i * g->h, g->y0 + j * g->h};
        int in = geo_point_in_polygon(cfg->region, cfg->n_region, p);
        g->cell[id] = (int8_t)in;
        k1 += in;
      }
    if (k1 == 0 || k1 == M)
      return tm_errors_add(errs, "/initial/region",
                           "the region holds %s of the material; give a polygon "
                           "(container frame, metres from the centroid) that "
                           "covers part of the bed",
                           k1 == 0 ? "none" : "all");
  }
  g->count1 = k1;
  geo_grid_count(g, &g->pairs, &g->unlike);
  return TM_OK;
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

tm_status geo_grid_avalanche(geo_grid *g, double phi_new, double bl_cells,
                             double c_metres, gsl_rng *rng) {
  if (g->occupied >= g->inside) {
    g->phi = phi_new;
    g->n_moved = g->n_down = g->n_layer = 0;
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
  long nu = g->n_moved;
  if (grow((void **)&g->tmp_species, &g->cap_tmp, nu + g->n_layer + 1, 1)) return TM_ENOMEM;
  int8_t *tmp = g->tmp_species;
  /* The interface counters are kept exact by taking every changed cell out of
   * the bed one at a time (its pairs with the cells still occupied vanish:
   * each pair is counted once, by whichever of its two cells leaves first),
   * then putting the new contents in one at a time (each new pair counted
   * once, by whichever cell arrives second). No marks, one pass each way. */
  long dp = 0, du = 0;
  const int32_t off[4] = {1, -1, g->nx, -g->nx};
  for (long k = 0; k < nu; k++) {
    int32_t c = up[k];
    int sc = cell[c];
    tmp[k] = (int8_t)sc;
    cell[c] = GEO_FREE;
    for (int q = 0; q < 4; q++) {
      int sd = cell[c + off[q]];
      if (sd >= 0) dp--, du -= sd != sc;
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
      if (sd >= 0) dp--, du -= sd != sc;
    }
  }
  /* The random map: the upper wedge's contents land at uniformly random
   * places of the lower wedge (a random permutation, Fisher-Yates); the
   * boundary layer is permuted within itself. */
  shuffle8(tmp, nu, rng);
  if (nl > 0) shuffle8(t2, nl, rng);
  for (long k = 0; k < nd; k++) {
    int32_t c = down[k];
    int sc = tmp[k];
    cell[c] = (int8_t)sc;
    for (int q = 0; q < 4; q++) {
      int sd = cell[c + off[q]];
      if (sd >= 0) dp++, du += sd != sc;
    }
  }
  for (long k = 0; k < nl; k++) {
    int32_t c = layer[k];
    int sc = t2[k];
    cell[c] = (int8_t)sc;
    for (int q = 0; q < 4; q++) {
      int sd = cell[c + off[q]];
      if (sd >= 0) dp++, du += sd != sc;
    }
  }
  g->pairs += dp;
  g->unlike += du;
  if (g->touched) {
    for (long k = 0; k < nd; k++) g->touched[down[k]] = 1;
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
