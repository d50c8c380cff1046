/* Particle storage, the cell list and the Verlet neighbour list. A rebuild sorts
 * particles by cell (slowest index along the longest grid axis, so a thread's
 * contiguous range touches a thin band of other ranges), builds a half list in
 * which each pair lives under its lower tag, and carries the tangential history
 * of every touching pair over from the previous list by tag. */
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "dem_kernel.h"

static void *xalloc(tm_dem_system *s, size_t n) {
  void *p = calloc(1, n ? n : 1);
  if (p) s->bytes += n;
  return p;
}

tm_dem_system *tm_dem_create(int cap, int nthreads) {
  if (cap < 1) cap = 1;
  tm_dem_system *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  s->cap = cap;
  s->nthreads = nthreads > 0 ? nthreads : omp_get_max_threads();
  if (s->nthreads < 1) s->nthreads = 1;
  size_t c = (size_t)cap;
  s->xr = xalloc(s, 32 * c);
  s->vm = xalloc(s, 32 * c);
  s->wi = xalloc(s, 32 * c);
  s->ft = xalloc(s, 64 * c);
  s->mass = xalloc(s, 8 * c);
  s->species = xalloc(s, 4 * c);
  s->tag = xalloc(s, 4 * c);
  s->frozen = xalloc(s, c);
  s->wslot = xalloc(s, 2 * TM_DEM_WALL_SLOTS * c);
  s->whist = xalloc(s, 3 * 8 * TM_DEM_WALL_SLOTS * c);
  s->x0 = xalloc(s, 24 * c);
  s->nb_start = xalloc(s, 4 * (c + 1));
  s->old_start = xalloc(s, 4 * (c + 1));
  s->old_of_tag = xalloc(s, 4 * c);
  s->index_of_tag = xalloc(s, 4 * c);
  s->old_owner = xalloc(s, 4 * c);
  s->mv_dst = xalloc(s, 4 * c);
  s->mark = xalloc(s, 4 * c);
  s->joiners = xalloc(s, 4 * c);
  s->fg_next = xalloc(s, 4 * c);
  s->fg_cell = xalloc(s, 4 * c);
  s->fg_x = xalloc(s, 24 * c);
  s->fg_pending = xalloc(s, 4 * c);
  s->cell_of = xalloc(s, 4 * c);
  s->perm = xalloc(s, 4 * c);
  s->scratch = xalloc(s, 24 * TM_DEM_WALL_SLOTS * c > 64 * c ? 24 * TM_DEM_WALL_SLOTS * c : 64 * c);
  s->fbuf = calloc((size_t)s->nthreads, sizeof *s->fbuf);
  s->span_lo = calloc((size_t)s->nthreads, sizeof(int));
  s->span_hi = calloc((size_t)s->nthreads, sizeof(int));
  if (!s->xr || !s->vm || !s->wi || !s->ft || !s->mass || !s->species ||
      !s->tag || !s->frozen || !s->wslot || !s->whist || !s->x0 ||
      !s->nb_start || !s->old_start || !s->old_of_tag || !s->index_of_tag ||
      !s->old_owner || !s->mv_dst || !s->mark || !s->joiners || !s->fg_next || !s->fg_cell ||
      !s->fg_x || !s->fg_pending || !s->cell_of ||
      !s->perm || !s->scratch || !s->fbuf || !s->span_lo || !s->span_hi) {
    tm_dem_destroy(s);
    return NULL;
  }
  if (s->nthreads > 1)
    for (int t = 0; t < s->nthreads; t++) {
      s->fbuf[t] = xalloc(s, 64 * c);
      if (!s->fbuf[t]) {
        tm_dem_destroy(s);
        return NULL;
      }
    }
  memset(s->wslot, -1, 2 * TM_DEM_WALL_SLOTS * c);
  memset(s->old_of_tag, 0xff, 4 * c);
  memset(s->fg_cell, 0xff, 4 * c);
  s->need_rebuild = 1;
  return s;
}

void tm_dem_destroy(tm_dem_system *s) {
  if (!s) return;
  free(s->xr);
  free(s->vm);
  free(s->wi);
  free(s->ft);
  free(s->mass);
  free(s->species);
  free(s->tag);
  free(s->frozen);
  free(s->wslot);
  free(s->whist);
  free(s->x0);
  free(s->nb_start);
  free(s->nb_j);
  free(s->nb_s);
  free(s->old_start);
  free(s->old_tag);
  free(s->old_s);
  free(s->old_of_tag);
  free(s->index_of_tag);
  free(s->old_owner);
  free(s->mv_dst);
  free(s->mark);
  free(s->joiners);
  free(s->fg_next);
  free(s->fg_cell);
  free(s->fg_x);
  free(s->fg_pending);
  free(s->fg_head);
  free(s->cell_start);
  free(s->cell_of);
  free(s->perm);
  free(s->scratch);
  if (s->fbuf)
    for (int t = 0; t < s->nthreads; t++) free(s->fbuf[t]);
  free(s->fbuf);
  free(s->span_lo);
  free(s->span_hi);
  free(s);
}

int tm_dem_add(tm_dem_system *s, double x, double y, double z, double radius,
               double density, int species) {
  if (s->n >= s->cap || radius <= 0 || density <= 0) return -1;
  dem_sync(s); /* a pending lazy turn of the passive ones must not reach this one */
  int i = s->n++;
  double m = density * (4.0 / 3.0) * M_PI * radius * radius * radius;
  double *p = s->xr + 4 * i;
  p[0] = x, p[1] = y, p[2] = z, p[3] = radius;
  double *v = s->vm + 4 * i;
  v[0] = v[1] = v[2] = 0, v[3] = 1.0 / m;
  double *w = s->wi + 4 * i;
  w[0] = w[1] = w[2] = 0, w[3] = 1.0 / (0.4 * m * radius * radius);
  s->mass[i] = m;
  s->species[i] = species;
  s->tag[i] = i;
  s->index_of_tag[i] = i;
  s->frozen[i] = 0;
  memset(s->wslot + TM_DEM_WALL_SLOTS * i, -1, 2 * TM_DEM_WALL_SLOTS);
  memset(s->whist + 3 * TM_DEM_WALL_SLOTS * i, 0,
         sizeof(double) * 3 * TM_DEM_WALL_SLOTS);
  memset(s->ft + 8 * i, 0, 64);
  s->need_rebuild = 1;
  s->join_scan = 1; /* a mobile particle beyond the active prefix */
  return i;
}

double tm_dem_bytes_per_particle(const tm_dem_system *s) {
  return (double)s->bytes / (double)(s->n > 0 ? s->n : s->cap);
}

/* Applies the move list of the rebuild (slot mv_dst[k] <- slot perm[k], a
 * permutation of the slots it names) to an array of records of sz bytes. */
static void permute(tm_dem_system *s, void *arr, size_t sz) {
  unsigned char *a = arr, *t = s->scratch;
  const int nm = s->mv_n;
  const int32_t *src = s->perm, *dst = s->mv_dst;
#pragma omp for schedule(static)
  for (int k = 0; k < nm; k++)
    memcpy(t + (size_t)k * sz, a + (size_t)src[k] * sz, sz);
#pragma omp for schedule(static)
  for (int k = 0; k < nm; k++)
    memcpy(a + (size_t)dst[k] * sz, t + (size_t)k * sz, sz);
}

static int grow_pairs(tm_dem_system *s, size_t need) {
  if (need <= s->nb_cap) return 0;
  size_t cap = need + need / 2 + 64;
  int32_t *j = realloc(s->nb_j, 4 * cap);
  if (!j) return -1;
  s->nb_j = j;
  double *h = realloc(s->nb_s, 24 * cap);
  if (!h) return -1;
  s->nb_s = h;
  s->bytes += 28 * (cap - s->nb_cap);
  s->nb_cap = cap;
  return 0;
}

/* Cell coordinates of a point (clamped to the grid). */
static inline void cell3(const tm_dem_system *s, const double *lo,
                         const double *inv, const double *p, int c[3]) {
  for (int k = 0; k < 3; k++) {
    int q = (int)((p[k] - lo[k]) * inv[k]);
    c[k] = q < 0 ? 0 : q >= s->ncell[k] ? s->ncell[k] - 1 : q;
  }
}

typedef struct {
  double inv[3], size;
  int nc[3], stride[3], have_old, old_n;
  tm_status st;
} rebuild_geo;

/* ---- the frozen grid --------------------------------------------------------
 * Frozen particles binned once, in the container's frame (lab = R(fz_angle)
 * p): as the container turns they stay in their cells, so the rebuild finds
 * the frozen ones within reach of the mobile particles without visiting the
 * others. Entries are by tag; a released particle keeps its entry until it is
 * frozen again (queries skip mobile ones). */

static inline int fg_cell_of(const tm_dem_system *s, const double *p) {
  int c[3];
  for (int k = 0; k < 3; k++) {
    int q = (int)((p[k] - s->fg_lo[k]) * s->fg_inv[k]);
    c[k] = q < 0 ? 0 : q >= s->fg_n[k] ? s->fg_n[k] - 1 : q;
  }
  return (c[2] * s->fg_n[1] + c[1]) * s->fg_n[0] + c[0];
}

static void fg_remove(tm_dem_system *s, int tag) {
  int c = s->fg_cell[tag];
  if (c < 0) return;
  int32_t *q = &s->fg_head[c];
  while (*q >= 0 && *q != tag) q = &s->fg_next[*q];
  if (*q == tag) *q = s->fg_next[tag];
  s->fg_cell[tag] = -1;
}

/* Enters particle i (frozen, position current) at its container-frame spot. */
static void fg_insert(tm_dem_system *s, int i) {
  int tag = s->tag[i];
  fg_remove(s, tag);
  const double *x = s->xr + 4 * i;
  double c = cos(s->fz_angle), sn = sin(s->fz_angle);
  double *p = s->fg_x + 3 * (size_t)tag;
  p[0] = c * x[0] + sn * x[1];
  p[1] = -sn * x[0] + c * x[1];
  p[2] = x[2];
  double rho = hypot(x[0], x[1]);
  if (rho > s->fg_rho) s->fg_rho = rho;
  int cell = fg_cell_of(s, p);
  s->fg_next[tag] = s->fg_head[cell];
  s->fg_head[cell] = tag;
  s->fg_cell[tag] = cell;
}

/* (Re)creates the grid over the model's box with every frozen particle. */
static tm_status fg_build(tm_dem_system *s, const tm_dem_model *m, double rmax) {
  double size = 2 * rmax + m->skin, ext[3];
  if (!(size > 0)) size = 1;
  for (int k = 0; k < 3; k++) {
    /* the box turned about z must stay inside: square in x-y */
    ext[k] = m->hi[k] - m->lo[k] > 0 ? m->hi[k] - m->lo[k] : size;
  }
  double half = 0;
  for (int k = 0; k < 2; k++) half = fmax(half, fmax(fabs(m->lo[k]), fabs(m->hi[k])));
  s->fg_lo[0] = s->fg_lo[1] = -half;
  s->fg_lo[2] = m->lo[2];
  ext[0] = ext[1] = 2 * half > 0 ? 2 * half : size;
  for (;;) {
    double cells = 1;
    for (int k = 0; k < 3; k++) cells *= fmax(1, ext[k] / size);
    if (cells <= 2.0 * s->cap + 4096) break;
    size *= 1.25;
  }
  size_t nc = 1;
  for (int k = 0; k < 3; k++) {
    s->fg_n[k] = (int)(ext[k] / size);
    if (s->fg_n[k] < 1) s->fg_n[k] = 1;
    s->fg_inv[k] = s->fg_n[k] / ext[k];
    nc *= (size_t)s->fg_n[k];
  }
  s->fg_size = size;
  if (nc != s->fg_cells || !s->fg_head) {
    free(s->fg_head);
    s->fg_head = malloc(4 * nc);
    if (!s->fg_head) return TM_ENOMEM;
    s->fg_cells = nc;
  }
  memset(s->fg_head, 0xff, 4 * nc);
  memset(s->fg_cell, 0xff, 4 * (size_t)s->cap);
  s->fg_rho = 0;
  s->fz_angle = 0;
  s->fg_rmax = rmax;
  for (int i = 0; i < s->n; i++)
    if (s->frozen[i]) fg_insert(s, i);
  s->fg_npending = 0;
  s->fg_valid = 1;
  return TM_OK;
}

/* Marks (mark[tag] = epoch) the frozen particles within reach (radii plus
 * skin) of the mobile particle i; the ones outside the active prefix are
 * appended to the joiner list. */
static void fg_reach(tm_dem_system *s, const tm_dem_model *m, int i, int *nj) {
  const double *x = s->xr + 4 * i;
  double c = cos(s->fz_angle), sn = sin(s->fz_angle);
  double p[3] = {c * x[0] + sn * x[1], -sn * x[0] + c * x[1], x[2]};
  double ri = x[3], reach = ri + s->fg_rmax + m->skin;
  int lo[3], hi[3];
  for (int k = 0; k < 3; k++) {
    double a = (p[k] - reach - s->fg_lo[k]) * s->fg_inv[k], b = (p[k] + reach - s->fg_lo[k]) * s->fg_inv[k];
    lo[k] = a < 0 ? 0 : a >= s->fg_n[k] ? s->fg_n[k] - 1 : (int)a;
    hi[k] = b < 0 ? 0 : b >= s->fg_n[k] ? s->fg_n[k] - 1 : (int)b;
  }
  const int ep = s->epoch;
  for (int e = lo[2]; e <= hi[2]; e++)
    for (int bb = lo[1]; bb <= hi[1]; bb++)
      for (int a = lo[0]; a <= hi[0]; a++)
        for (int t = s->fg_head[(e * s->fg_n[1] + bb) * s->fg_n[0] + a]; t >= 0; t = s->fg_next[t]) {
          if (s->mark[t] == ep) continue;
          int j = s->index_of_tag[t];
          if (!s->frozen[j]) continue;
          const double *q = s->fg_x + 3 * (size_t)t;
          double dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
          double rc = ri + s->xr[4 * j + 3] + m->skin;
          if (dx * dx + dy * dy + dz * dz >= rc * rc) continue;
          s->mark[t] = ep;
          if (j >= s->na) s->joiners[(*nj)++] = j;
        }
}

/* Applies the rotation the passive particles [na, n) have not been given
 * yet (they turn with the container, lazily). */
void dem_sync(tm_dem_system *s) {
  if (s->passive_turn == 0) return;
  double c = cos(s->passive_turn), sn = sin(s->passive_turn), om = s->omega_last;
  for (int i = s->na; i < s->n; i++) {
    double *p = s->xr + 4 * i, *v = s->vm + 4 * i, *w = s->wi + 4 * i;
    double x = c * p[0] - sn * p[1], y = sn * p[0] + c * p[1];
    p[0] = x, p[1] = y;
    v[0] = -om * y, v[1] = om * x, v[2] = 0;
    w[0] = w[1] = 0, w[2] = om;
  }
  s->passive_turn = 0;
}


/* Serial part: which particles are active (every mobile one and the frozen
 * ones within reach of one), the grid over them, their counting sort by cell
 * into the prefix [0, na) (the move list, applied by the team), and the swap
 * of the old list. Frozen particles out of reach are not visited (beyond the
 * slots the active ones leave or take). */
static tm_status rebuild_prep(tm_dem_system *s, const tm_dem_model *m, rebuild_geo *g) {
  g->st = TM_OK;
  g->have_old = 0;
  g->old_n = 0;
  dem_sync(s);
  const int n = s->n, na_old = s->na < n ? s->na : n;
  int nj = 0;
  if (++s->epoch == 0x7fffffff) {
    memset(s->mark, 0, 4 * (size_t)s->cap);
    s->epoch = 1;
  }
  const int ep = s->epoch;
  int32_t *items = s->cell_of; /* reused: the slots of the active ones */
  int na = 0;
  if (s->nfrozen == 0) {
    /* the common case: everything is active */
    for (int i = 0; i < n; i++) s->mark[s->tag[i]] = ep, items[na++] = i;
  } else {
    double rmax = 0;
    for (int i = 0; i < n && !s->fg_valid; i++) rmax = fmax(rmax, s->xr[4 * i + 3]);
    if (!s->fg_valid) {
      tm_status st = fg_build(s, m, rmax);
      if (st != TM_OK) return st;
    } else {
      for (int k = 0; k < s->fg_npending; k++) {
        int i = s->index_of_tag[s->fg_pending[k]];
        if (s->frozen[i]) fg_insert(s, i);
      }
      s->fg_npending = 0;
    }
    /* mobile ones: in the prefix, and beyond it after an add or a release */
    for (int i = 0; i < na_old; i++)
      if (!s->frozen[i]) s->mark[s->tag[i]] = ep;
    if (s->join_scan)
      for (int i = na_old; i < n; i++)
        if (!s->frozen[i]) s->mark[s->tag[i]] = ep, s->joiners[nj++] = i;
    int nmob = nj;
    for (int i = 0; i < na_old; i++)
      if (!s->frozen[i]) fg_reach(s, m, i, &nj);
    for (int k = 0; k < nmob; k++) fg_reach(s, m, s->joiners[k], &nj);
    for (int i = 0; i < na_old; i++)
      if (s->mark[s->tag[i]] == ep) items[na++] = i;
    for (int k = 0; k < nj; k++) items[na++] = s->joiners[k];
  }
  s->join_scan = 0;
  double rmax = 0, rmin = INFINITY;
  for (int k = 0; k < na; k++) {
    double r = s->xr[4 * items[k] + 3];
    if (r > rmax) rmax = r;
    if (r < rmin) rmin = r;
  }
  /* A pair is found (and owned) by its larger particle, which searches as
   * far as twice its own radius plus the skin. Cells fit the largest particle
   * unless sizes differ more than 2:1; then they fit the smallest, and the
   * large ones search a wider stencil instead of every small one. */
  double cut = (rmax > 2 * rmin ? 2 * rmin : 2 * rmax) + m->skin;
  if (cut <= 0) cut = 1;
  /* grid: cells at least `cut` wide; coarsen if it would dwarf the particles */
  double ext[3];
  for (int k = 0; k < 3; k++) ext[k] = m->hi[k] - m->lo[k] > 0 ? m->hi[k] - m->lo[k] : cut;
  double size = cut;
  for (;;) {
    double cells = 1;
    for (int k = 0; k < 3; k++) {
      double q = ext[k] / size;
      cells *= q < 1 ? 1 : q;
    }
    if (cells <= 8.0 * na + 4096) break;
    size *= 1.25;
  }
  int nc[3];
  for (int k = 0; k < 3; k++) {
    nc[k] = (int)(ext[k] / size);
    if (nc[k] < 1) nc[k] = 1;
  }
  int ncells = nc[0] * nc[1] * nc[2];
  if (ncells != s->ncells || !s->cell_start) {
    free(s->cell_start);
    s->cell_start = calloc((size_t)ncells + 2, sizeof(int32_t));
    if (!s->cell_start) return TM_ENOMEM;
    s->ncells = ncells;
  }
  s->ncell[0] = nc[0], s->ncell[1] = nc[1], s->ncell[2] = nc[2];
  s->cell_size = size;
  double inv[3];
  for (int k = 0; k < 3; k++) inv[k] = nc[k] / ext[k];
  /* linear cell index: slowest along the axis with most cells */
  int ax[3] = {0, 1, 2};
  for (int a = 0; a < 3; a++)
    for (int b = a + 1; b < 3; b++)
      if (nc[ax[b]] > nc[ax[a]]) {
        int t = ax[a];
        ax[a] = ax[b];
        ax[b] = t;
      }
  int stride[3];
  stride[ax[2]] = 1;
  stride[ax[1]] = nc[ax[2]];
  stride[ax[0]] = nc[ax[2]] * nc[ax[1]];

  /* counting sort of the active ones by cell: perm[k] (k < na) is the slot
   * of the particle that goes to k; mv_dst[k] = k */
  int32_t *cs = s->cell_start, *cid = s->mv_dst; /* mv_dst: cell ids for now */
  memset(cs, 0, sizeof(int32_t) * ((size_t)ncells + 2));
  for (int k = 0; k < na; k++) {
    int c[3];
    cell3(s, m->lo, inv, s->xr + 4 * items[k], c);
    int id = c[0] * stride[0] + c[1] * stride[1] + c[2] * stride[2];
    cid[k] = id;
    cs[id + 1]++;
  }
  for (int c = 0; c < ncells; c++) cs[c + 1] += cs[c];
  for (int k = 0; k < na; k++) s->perm[cs[cid[k]]++] = items[k];
  for (int c = ncells; c > 0; c--) cs[c] = cs[c - 1];
  cs[0] = 0;
  for (int k = 0; k < na; k++) s->mv_dst[k] = k;
  /* the others of the slots involved ([0, max(na, na_old)) and the joiners'
   * own slots) fill the slots the prefix does not use */
  int top = na > na_old ? na : na_old, nm = na, nf = 0; /* nf: free slots, = leftovers */
  int32_t *fre = items; /* free slots (items is no longer needed) */
  for (int q = na; q < top; q++) fre[nf++] = q;
  for (int k = 0; k < nj; k++)
    if (s->joiners[k] >= top) fre[nf++] = s->joiners[k];
  for (int q = 0; q < top; q++)
    if (s->mark[s->tag[q]] != ep) {
      s->perm[nm] = q;
      s->mv_dst[nm] = fre[nm - na];
      nm++;
    }
  if (nm - na != nf) return TM_EINTERNAL; /* a slot lost: cannot happen */
  s->mv_n = nm;
  s->na_next = na;

  /* keep the old list for the history transfer: partner indices -> tags
   * (the conversion loops run on the team, in tm_dem_rebuild_team) */
  int have_old = s->nb_j != NULL && s->rebuilds > 0;
  if (have_old) {
    int32_t *t32 = s->old_start;
    s->old_start = s->nb_start;
    s->nb_start = t32;
    int32_t *tj = s->old_tag;
    s->old_tag = s->nb_j;
    s->nb_j = tj;
    double *th = s->old_s;
    s->old_s = s->nb_s;
    s->nb_s = th;
    size_t tc = s->old_cap;
    s->old_cap = s->nb_cap;
    s->nb_cap = tc;
  }
  for (int k = 0; k < 3; k++) {
    g->inv[k] = inv[k];
    g->nc[k] = nc[k];
    g->stride[k] = stride[k];
  }
  g->size = size;
  g->have_old = have_old;
  g->old_n = have_old ? s->old_n : 0;
  return TM_OK;
}

/* Prefix sum of the counts and buffer growth (serial). */
static tm_status rebuild_grow(tm_dem_system *s) {
  int n = s->na_next;
  int32_t *cnt = s->nb_start;
  cnt[0] = 0;
  for (int i = 0; i < n; i++) cnt[i + 1] += cnt[i];
  if (grow_pairs(s, (size_t)cnt[n])) return TM_ENOMEM;
  if (s->old_cap < s->nb_cap) {
    /* keep both buffers the same size so the next swap needs no growth */
    int32_t *j = realloc(s->old_tag, 4 * s->nb_cap);
    if (!j) return TM_ENOMEM;
    s->old_tag = j;
    double *h = realloc(s->old_s, 24 * s->nb_cap);
    if (!h) return TM_ENOMEM;
    s->old_s = h;
    s->bytes += 28 * (s->nb_cap - s->old_cap);
    s->old_cap = s->nb_cap;
  }
  return TM_OK;
}

/* Where pass 2 writes: the new list and the previous one to carry the
 * tangential history from (matched by the partner's tag). */
typedef struct {
  int32_t *nbj;
  double *nbs;
  const int32_t *ostart, *otag, *oof;
  const double *os;
  int have_old, old_n;
} list_fill;

/* The partners particle i owns (the larger radius, ties by the lower tag;
 * never two frozen ones) within the skin, found in the cells around it.
 * Without `f` it counts them; with `f` it writes them at nb_start[i].. (the
 * counts' running total), touching pairs first and the others from the back
 * so the pair loop's contact branch flips about once per particle, each with
 * its history carried over. Inlined into both passes, so the count-only one
 * carries no writes. */
static inline __attribute__((always_inline)) int visit_partners(
    tm_dem_system *s, const tm_dem_model *m, const rebuild_geo *g, int i,
    const list_fill *f) {
  const double *xr = s->xr;
  const int32_t *tag = s->tag, *cs = s->cell_start;
  const uint8_t *fz = s->frozen;
  const double skin = m->skin;
  int c[3];
  cell3(s, m->lo, g->inv, xr + 4 * i, c);
  double xi = xr[4 * i], yi = xr[4 * i + 1], zi = xr[4 * i + 2], ri = xr[4 * i + 3];
  int k = 0, kf = 0, kb = 0, o0 = 0, o1 = 0;
  if (f) {
    kf = s->nb_start[i], kb = s->nb_start[i + 1];
    if (f->have_old && tag[i] < s->cap) {
      int io = f->oof[tag[i]];
      if (io >= 0 && io < f->old_n) o0 = f->ostart[io], o1 = f->ostart[io + 1];
    }
  }
  int nr = (int)ceil((2 * ri + skin) / g->size - 1e-12);
  if (nr < 1) nr = 1;
  for (int a = c[0] > nr ? c[0] - nr : 0; a <= c[0] + nr && a < g->nc[0]; a++)
    for (int b = c[1] > nr ? c[1] - nr : 0; b <= c[1] + nr && b < g->nc[1]; b++)
      for (int e = c[2] > nr ? c[2] - nr : 0; e <= c[2] + nr && e < g->nc[2]; e++) {
        int id = a * g->stride[0] + b * g->stride[1] + e * g->stride[2];
        for (int j = cs[id]; j < cs[id + 1]; j++) {
          double rj = xr[4 * j + 3];
          if (rj > ri || (rj == ri && tag[j] <= tag[i]) || (fz[i] && fz[j])) continue;
          double dx = xr[4 * j] - xi, dy = xr[4 * j + 1] - yi, dz = xr[4 * j + 2] - zi,
                 rc = ri + rj + skin;
          double d2 = dx * dx + dy * dy + dz * dz;
          if (d2 >= rc * rc) continue;
          k++;
          if (!f) continue;
          int slot = d2 < (ri + rj) * (ri + rj) ? kf++ : --kb;
          f->nbj[slot] = j;
          double *h = f->nbs + 3 * (size_t)slot;
          h[0] = h[1] = h[2] = 0;
          for (int q = o0; q < o1; q++)
            if (f->otag[q] == tag[j]) {
              h[0] = f->os[3 * (size_t)q];
              h[1] = f->os[3 * (size_t)q + 1];
              h[2] = f->os[3 * (size_t)q + 2];
              break;
            }
        }
      }
  return k;
}

/* The rebuild, called by every thread of the current team (or outside any
 * parallel region, where the worksharing loops run on the caller alone).
 * Each particle's count, list and carried history depend on nothing but the
 * sorted arrays, so the result is the same for any team size. Returns the
 * same status on every thread. */
tm_status tm_dem_rebuild_team(tm_dem_system *s, const tm_dem_model *m) {
  rebuild_geo g;
#pragma omp single copyprivate(g)
  { g.st = rebuild_prep(s, m, &g); }
  if (g.st != TM_OK) return g.st;
  const int n = s->na_next;
  if (g.have_old) {
    /* old_of_tag is -1 outside a rebuild; set for the old list's owners */
    const int old_n = g.old_n;
    const long npair = (long)s->old_start[old_n];
    int32_t *otag_w = s->old_tag, *oof_w = s->old_of_tag, *own = s->old_owner;
    const int32_t *tg = s->tag;
#pragma omp for schedule(static) nowait
    for (long k = 0; k < npair; k++) otag_w[k] = tg[otag_w[k]];
#pragma omp for schedule(static)
    for (int i = 0; i < old_n; i++) oof_w[tg[i]] = i, own[i] = tg[i];
  }

  /* reorder every per-particle array */
  permute(s, s->xr, 32);
  permute(s, s->vm, 32);
  permute(s, s->wi, 32);
  permute(s, s->ft, 64);
  permute(s, s->mass, 8);
  permute(s, s->species, 4);
  permute(s, s->tag, 4);
  permute(s, s->frozen, 1);
  permute(s, s->wslot, 2 * TM_DEM_WALL_SLOTS);
  permute(s, s->whist, 24 * TM_DEM_WALL_SLOTS);
#pragma omp single
  {
    if (s->user_perm) {
      /* the caller's contract is a whole permutation: new k <- old full[k] */
      int32_t *full = malloc(4 * (size_t)(s->n ? s->n : 1));
      if (full) {
        for (int k = 0; k < s->n; k++) full[k] = k;
        for (int k = 0; k < s->mv_n; k++) full[s->mv_dst[k]] = s->perm[k];
        s->user_perm(s->user, full, s->n);
        free(full);
      }
    }
  }
  {
    const int nm = s->mv_n;
    const int32_t *dst = s->mv_dst;
#pragma omp for schedule(static)
    for (int k = 0; k < nm; k++) s->index_of_tag[s->tag[dst[k]]] = dst[k];
  }

  /* pass 1: count partners; pass 2: fill the list and carry the history */
  int32_t *cnt = s->nb_start;
#pragma omp for schedule(static)
  for (int i = 0; i < n; i++) cnt[i + 1] = visit_partners(s, m, &g, i, NULL);
  tm_status st = TM_OK;
#pragma omp single copyprivate(st)
  { st = rebuild_grow(s); }
  if (st != TM_OK) return st;
  const list_fill fill = {.nbj = s->nb_j, .nbs = s->nb_s, .ostart = s->old_start,
                          .otag = s->old_tag, .oof = s->old_of_tag, .os = s->old_s,
                          .have_old = g.have_old, .old_n = g.old_n};
#pragma omp for schedule(static)
  for (int i = 0; i < n; i++) visit_partners(s, m, &g, i, &fill);

  /* reference positions for the skin test; per-thread ranges and the band of
   * foreign indices each thread writes into its own buffer */
  const double *xr = s->xr;
  const int32_t *nbj = s->nb_j;
  double *x0 = s->x0;
#pragma omp for schedule(static) nowait
  for (int i = 0; i < n; i++) {
    x0[3 * i] = xr[4 * i];
    x0[3 * i + 1] = xr[4 * i + 1];
    x0[3 * i + 2] = xr[4 * i + 2];
  }
  const int T = s->nthreads;
#pragma omp for schedule(static)
  for (int t = 0; t < T; t++) {
    int i0 = (int)((long)n * t / T), i1 = (int)((long)n * (t + 1) / T);
    int lo = n, hi = -1;
    for (int i = i0; i < i1; i++)
      for (int k = cnt[i]; k < cnt[i + 1]; k++) {
        int j = nbj[k];
        if (j >= i0 && j < i1) continue;
        if (j < lo) lo = j;
        if (j > hi) hi = j;
      }
    s->span_lo[t] = lo;
    s->span_hi[t] = hi;
  }
  if (g.have_old) {
    const int old_n = g.old_n;
    int32_t *oof_w = s->old_of_tag;
    const int32_t *own = s->old_owner;
#pragma omp for schedule(static)
    for (int i = 0; i < old_n; i++) oof_w[own[i]] = -1;
  }
#pragma omp single
  {
    s->old_n = n;
    s->na = n;
    s->rebuilds++;
    s->need_rebuild = 0;
    /* passive frozen ones are not skin-tested: rebuild before the turn of
     * the container could have carried one skin/2 (rho |dtheta|) */
    s->turn_left = s->n > n && s->fg_rho > 0 ? 0.5 * m->skin / s->fg_rho : INFINITY;
  }
  return TM_OK;
}

tm_status tm_dem_rebuild(tm_dem_system *s, const tm_dem_model *m) {
  int T = s->nthreads;
  /* Always a region of its own, of one thread when small: the team code's
   * orphaned worksharing constructs (omp for / single) would otherwise bind
   * to an enclosing region, e.g. the loop of a study's batch of runs
   * (tm_run_batch), and corrupt its schedule (a crash of `tumbler run` of
   * any dem sweep or study). */
  int nt = T > 1 && s->n > 2000 && !omp_in_parallel() ? T : 1;
  tm_status st = TM_OK;
#pragma omp parallel num_threads(nt)
  {
    tm_status r = tm_dem_rebuild_team(s, m);
    if (omp_get_thread_num() == 0) st = r;
  }
  return st;
}
