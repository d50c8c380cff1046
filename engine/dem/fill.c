/* Filling: particles on a lattice from the bottom of the container (method
 * "lattice"), or released from a looser jittered lattice with a small downward
 * velocity (method "pour"); species shuffled over the sites with the scene's
 * seed. Settling is the engine's first phase; the bed height it reaches is
 * measured here from the tops of the particles in the central columns. */
#include <gsl/gsl_randist.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "dem_internal.h"

/* Is p inside the container with clearance cl? (container frame, angle 0) */
static int inside(const tm_dem_scene *c, double x, double y, double z, double cl) {
  if (z < cl || z > c->length - cl) return 0;
  if (c->shape == TM_DEM_OUTLINE) return tm_dem_profile_distance(&c->profile, x, y) >= cl;
  if (c->shape == TM_DEM_POLYGON) {
    for (int k = 0; k < c->cross.n; k++) {
      tm_vec2 a = c->cross.v[k], b = c->cross.v[(k + 1) % c->cross.n];
      double ex = b.x - a.x, ey = b.y - a.y, l = hypot(ex, ey);
      double nx = -ey / l, ny = ex / l;
      if (nx * (x - a.x) + ny * (y - a.y) < cl) return 0;
    }
    return 1;
  }
  double r = c->radius - cl;
  return r > 0 && x * x + y * y <= r * r;
}

static double draw_radius(const tm_dem_species_cfg *s, gsl_rng *rng) {
  if (s->dist == TM_DEM_RADIUS_UNIFORM) return s->rmin + (s->rmax - s->rmin) * gsl_rng_uniform(rng);
  if (s->dist == TM_DEM_RADIUS_NORMAL) {
    for (;;) {
      double g = gsl_ran_gaussian(rng, 1.0);
      if (fabs(g) <= 3) return s->radius + s->rstd * g;
    }
  }
  return s->radius;
}

/* Visits the lattice sites of spacing sp with clearance cl bottom-up (y,
 * then x, then z) until fn returns 0; returns how many it visited. */
static long visit_sites(const tm_dem_scene *c, double sp, double cl,
                        int (*fn)(void *u, const double p[3]), void *u) {
  long k = 0;
  double R = c->radius, L = c->length;
  int nz = (int)floor((L - 2 * cl) / sp) + 1;
  if (nz < 1) nz = 1;
  double z0 = nz == 1 ? 0.5 * L : 0.5 * (L - (nz - 1) * sp);
  for (double y = -R + cl; y <= R - cl; y += sp)
    for (double x = -R + cl; x <= R - cl; x += sp)
      for (int iz = 0; iz < nz; iz++) {
        double p[3] = {x, y, z0 + iz * sp};
        if (!inside(c, p[0], p[1], p[2], cl)) continue;
        k++;
        if (!fn(u, p)) return k;
      }
  return k;
}

typedef struct {
  long k, want;
  double *xyz;
} site_list;

static int list_site(void *u, const double p[3]) {
  site_list *l = u;
  if (l->xyz) memcpy(l->xyz + 3 * l->k, p, sizeof(double) * 3);
  return ++l->k < l->want;
}

/* Writes at most `want` sites to xyz (NULL: only count); returns how many. */
static long sites(const tm_dem_scene *c, double sp, double cl, long want, double *xyz) {
  site_list l = {0, want, xyz};
  if (want <= 0) return 0;
  visit_sites(c, sp, cl, list_site, &l);
  return l.k;
}

/* Two classes as the fill makes them (large: radius > 1.5 x the smallest),
 * by volume fraction xl of the solid and the ratio rho of their volume-
 * weighted mean diameters (small / large). The specific volume (1 / solid
 * fraction) lies between that of one size, v0 = 1 / DEM_PACKING, and
 * Furnas's limit of a vanishing size ratio, v_inf = max(xl v0 (the small
 * ones in the voids of the large), xl + (1 - xl) v0 (the large ones as
 * solid lumps in the small)); v = v0 - (v0 - v_inf) (1 - rho)^3.3. The
 * exponent is fitted: the 3:1 beds of Figure 18 (xl 0.75) settled 7 % denser
 * than one size at both f = 0.4 and 0.75 (`dem_fill settle`,
 * tests/bench/README.md), which 3.3 gives. */
double dem_bed_packing(const tm_dem_scene *c) {
  double rsmall = INFINITY;
  for (int q = 0; q < c->nspecies; q++)
    if (c->sp[q].mass_fraction > 0 && c->sp[q].radius < rsmall) rsmall = c->sp[q].radius;
  double vl = 0, vs = 0, dl = 0, ds = 0;
  for (int q = 0; q < c->nspecies; q++) {
    const tm_dem_species_cfg *s = &c->sp[q];
    if (!(s->mass_fraction > 0)) continue;
    double v = s->mass_fraction / s->mat.density;
    if (s->radius > 1.5 * rsmall) vl += v, dl += v * 2 * s->radius;
    else vs += v, ds += v * 2 * s->radius;
  }
  if (!(vl > 0) || !(vs > 0)) return DEM_PACKING;
  double xl = vl / (vl + vs), rho = (ds / vs) / (dl / vl);
  double v0 = 1 / DEM_PACKING, vinf = fmax(xl * v0, xl + (1 - xl) * v0);
  return 1 / (v0 - (v0 - vinf) * pow(1 - rho, 3.3));
}

/* The pointer of the field that sets the particle count. */
static const char *count_field(const tm_dem_scene *c) {
  if (c->by_count) return "/species";
  return c->fill_kind == TM_DEM_FILL_MASS ? "/fill/mass_fraction" : "/fill/level";
}

/* ---- beds with large particles -------------------------------------------
 * Species markedly larger than the smallest (radius > 1.5 x) go on a coarse
 * lattice (spacing from their largest radius), the others on the fine
 * lattice at the sites clear of every large one. The large ones take a
 * random subset of the coarse sites at or below a height ytop (the region),
 * the small ones the free fine sites of the region in random order, so the
 * bed starts mixed. ytop is the lowest height at which the region holds
 * them all (bisection to half a large radius); when even the whole container cannot hold them that
 * way, the large ones are packed lower (ytop lowered from the top in 16
 * steps) and the small ones also take the free sites above the region,
 * bottom-up. Neither large nor small ones can overlap their own kind on
 * their lattice, so whether a region works depends only on how many fine
 * sites the large ones block: a count per lattice row, which is what
 * tm_dem_scene_fits runs without placing anything. A site is blocked when a
 * small one anywhere in its jitter box would overlap a large one, so the
 * placed positions agree with the count. */
/* A close-packed lattice of spacing sp in the container with clearance cl:
 * square rows (x, z) of spacing sp, rows h apart in y, odd rows shifted by
 * sp / 2 in x, and in z too (fcc, h = sp / sqrt 2) when that holds more per
 * height than hexagonal layers (h = sp sqrt(3) / 2, the z layers aligned):
 * in a slab a few diameters thick the aligned layers win. Nearest sites are
 * sp apart either way. Site (i, j, k) at (ox_j + i sp, y0 + j h, oz_j + k sp). */
typedef struct {
  double sp, h, cl, x0, y0, z0;
  int nx, ny, nz, zshift;
  int zin[2];    /* z layers inside, by row parity (inside() tests z apart) */
  double zok[2]; /* one z inside, by parity */
} lattice;

static double lat_ox(const lattice *l, int j) { return l->x0 + (j & 1) * 0.5 * l->sp; }
static double lat_oz(const lattice *l, int j) { return l->z0 + (l->zshift && (j & 1)) * 0.5 * l->sp; }
static double lat_y(const lattice *l, int j) { return l->y0 + j * l->h; }

static void lat_site(const lattice *l, int i, int j, int k, double p[3]) {
  p[0] = lat_ox(l, j) + i * l->sp;
  p[1] = lat_y(l, j);
  p[2] = lat_oz(l, j) + k * l->sp;
}

static void lat_layers(lattice *l, double L) {
  for (int par = 0; par < 2; par++) {
    l->zin[par] = 0;
    l->zok[par] = 0.5 * L;
    for (int k = 0; k < l->nz; k++) {
      double z = lat_oz(l, par) + k * l->sp;
      if (z >= l->cl && z <= L - l->cl && !l->zin[par]++) l->zok[par] = z;
    }
  }
}

static void lat_init(lattice *l, const tm_dem_scene *c, double sp, double cl) {
  double R = c->radius, L = c->length;
  memset(l, 0, sizeof *l);
  l->sp = sp, l->cl = cl;
  l->x0 = l->y0 = -R + cl;
  l->nx = (int)floor((2 * R - 2 * cl) / sp) + 1;
  l->nz = (int)floor((L - 2 * cl) / sp) + 1;
  if (l->nx < 1) l->nx = 1;
  if (l->nz < 1) l->nz = 1;
  l->z0 = l->nz == 1 ? 0.5 * L : 0.5 * (L - (l->nz - 1) * sp);
  l->zshift = 1;
  lat_layers(l, L);
  double fcc = (l->zin[0] + l->zin[1]) / (2 * sp * sqrt(0.5));
  l->zshift = 0;
  lat_layers(l, L);
  double hex = l->zin[0] / (sp * 0.5 * sqrt(3.0));
  l->zshift = l->nz >= 2 && fcc > hex;
  lat_layers(l, L);
  l->h = sp * (l->zshift ? sqrt(0.5) : 0.5 * sqrt(3.0));
  l->ny = (int)floor((2 * R - 2 * cl) / l->h) + 1;
}

/* Sites of row j inside the container. */
static long lat_row(const lattice *l, const tm_dem_scene *c, int j) {
  long cnt = 0;
  double y = lat_y(l, j), ox = lat_ox(l, j);
  for (int i = 0; i < l->nx; i++) cnt += inside(c, ox + i * l->sp, y, l->zok[j & 1], l->cl);
  return cnt * l->zin[j & 1];
}

typedef struct {
  const tm_dem_scene *c;
  int big[TM_DEM_MAX_SPECIES];
  long nbig, nlat;
  double rbig, rlat;
  double jitb, jitl;     /* jitter of the large and the small ones (pour) */
  lattice lb, ls;        /* coarse (large) and fine (small) lattices */
  double *cs;            /* coarse sites, bottom-up */
  long ncs;
  long *idx;             /* shuffled coarse site indices */
  double *bx;            /* the placed large ones: x, y, z, r */
  int *bq;               /* their species */
  int rows;              /* fine rows tracked (enough to hold the bed, mf_init) */
  long *row_in;          /* fine sites of row j inside the container */
  long *row_blk;         /* of which blocked by the large ones */
  unsigned char *blk;    /* blocked flags, bit per fine site (j, i, k) */
  size_t nsites;
  double rcheck;         /* small radius + jitter reach */
} mixfill;

static void jitter(const tm_dem_scene *c, double jit, double sp, double cl, gsl_rng *rng,
                   double p[3]) {
  if (!(jit > 0)) return;
  p[0] += jit * (2 * gsl_rng_uniform(rng) - 1);
  p[1] += jit * (2 * gsl_rng_uniform(rng) - 1);
  if (c->length - 2 * cl > sp) p[2] += jit * (2 * gsl_rng_uniform(rng) - 1);
}

/* Marks the fine sites a large one at b blocks. */
static void block(mixfill *f, const double *b) {
  const lattice *l = &f->ls;
  double rex = 1.01 * (f->rcheck + b[3]), sp = l->sp;
  /* the rows, columns and layers within reach (one more each side against
   * rounding; the distance test below decides) */
  int j0 = (int)fmax(0, floor((b[1] - rex - l->y0) / l->h)),
      j1 = (int)fmin(f->rows - 1, ceil((b[1] + rex - l->y0) / l->h));
  for (int j = j0; j <= j1; j++) {
    double dy = lat_y(l, j) - b[1], ox = lat_ox(l, j), oz = lat_oz(l, j);
    int i0 = (int)fmax(0, floor((b[0] - rex - ox) / sp)),
        i1 = (int)fmin(l->nx - 1, ceil((b[0] + rex - ox) / sp));
    for (int i = i0; i <= i1; i++) {
      double dx = ox + i * sp - b[0];
      double h2 = rex * rex - dx * dx - dy * dy;
      if (h2 <= 0) continue;
      double h = sqrt(h2);
      int k0 = (int)fmax(0, floor((b[2] - h - oz) / sp)),
          k1 = (int)fmin(l->nz - 1, ceil((b[2] + h - oz) / sp));
      for (int k = k0; k <= k1; k++) {
        double p[3];
        lat_site(l, i, j, k, p);
        double dz = p[2] - b[2];
        if (dx * dx + dy * dy + dz * dz >= rex * rex) continue;
        size_t s = ((size_t)j * l->nx + i) * l->nz + k;
        if (f->blk[s >> 3] & (1u << (s & 7))) continue;
        if (!inside(f->c, p[0], p[1], p[2], l->cl)) continue;
        f->blk[s >> 3] |= (unsigned char)(1u << (s & 7));
        f->row_blk[j]++;
      }
    }
  }
}

/* Places the large ones in the coarse sites at or below ytop with rng and
 * counts the fine sites they block; -1 when there are too few sites. */
static int mf_large(mixfill *f, double ytop, gsl_rng *rng) {
  const tm_dem_scene *c = f->c;
  long nin = 0;
  while (nin < f->ncs && f->cs[3 * nin + 1] <= ytop) nin++;
  if (nin < f->nbig) return -1;
  for (long i = 0; i < nin; i++) f->idx[i] = i;
  gsl_ran_shuffle(rng, f->idx, (size_t)nin, sizeof(long));
  memset(f->blk, 0, (f->nsites + 7) / 8);
  memset(f->row_blk, 0, sizeof(long) * (size_t)f->rows);
  long k = 0;
  for (int q = 0; q < c->nspecies; q++)
    for (long j = 0; f->big[q] && j < c->sp[q].count; j++, k++) {
      const double *s = f->cs + 3 * f->idx[k];
      double *b = f->bx + 4 * k;
      b[0] = s[0], b[1] = s[1], b[2] = s[2];
      b[3] = draw_radius(&c->sp[q], rng);
      jitter(c, f->jitb, f->lb.sp, f->lb.cl, rng, b);
      f->bq[k] = q;
      block(f, b);
    }
  return 0;
}

/* Free fine sites at or below ytop (*in) and above it (*above). */
static void mf_count(const mixfill *f, double ytop, long *in, long *above) {
  *in = *above = 0;
  for (int j = 0; j < f->rows; j++) {
    long free_j = f->row_in[j] - f->row_blk[j];
    if (lat_y(&f->ls, j) <= ytop) *in += free_j;
    else *above += free_j;
  }
}

/* Writes the free fine sites (3 doubles each): those at or below ytop to
 * xin, the others to xab (NULL: skipped), bottom-up. */
static void mf_sites(const mixfill *f, double ytop, double *xin, double *xab) {
  const lattice *l = &f->ls;
  long a = 0, b = 0;
  for (int j = 0; j < f->rows; j++) {
    if (!f->row_in[j]) continue;
    int below = lat_y(l, j) <= ytop;
    if (!below && !xab) return;
    for (int i = 0; i < l->nx; i++)
      for (int k = 0; k < l->nz; k++) {
        size_t s = ((size_t)j * l->nx + i) * l->nz + k;
        if (f->blk[s >> 3] & (1u << (s & 7))) continue;
        double p[3];
        lat_site(l, i, j, k, p);
        if (!inside(f->c, p[0], p[1], p[2], l->cl)) continue;
        double *o = below ? xin + 3 * a++ : xab + 3 * b++;
        memcpy(o, p, sizeof p);
      }
  }
}

/* Does the region up to ytop hold everything (spill: the small ones may also
 * go above it)? Runs on a copy of the generator's state. */
static int mf_try(mixfill *f, double ytop, int spill, gsl_rng *work, const gsl_rng *rng) {
  gsl_rng_memcpy(work, rng);
  if (mf_large(f, ytop, work)) return 0;
  long in, above;
  mf_count(f, ytop, &in, &above);
  return in + (spill ? above : 0) >= f->nlat;
}

static void mf_free(mixfill *f) {
  free(f->cs);
  free(f->idx);
  free(f->bx);
  free(f->bq);
  free(f->row_in);
  free(f->row_blk);
  free(f->blk);
}

/* Sets up the lattices (dense: the lattice method, or the pour's loose
 * spacing failed), the coarse sites and the tracked rows of the fine one:
 * up to the first row below which the container holds, on top of the
 * small ones, every site all the large ones could block (a region that
 * high always works, so no search goes above it), else all rows. *top is
 * the height of that row (the container's top when all). */
static tm_status mf_init(mixfill *f, const tm_dem_scene *c, int dense, double *top) {
  memset(f, 0, sizeof *f);
  f->c = c;
  double rsmall = INFINITY;
  for (int q = 0; q < c->nspecies; q++)
    if (c->sp[q].count > 0 && c->sp[q].radius < rsmall) rsmall = c->sp[q].radius;
  for (int q = 0; q < c->nspecies; q++) {
    f->big[q] = c->sp[q].radius > 1.5 * rsmall;
    if (c->sp[q].count <= 0) continue;
    if (f->big[q]) {
      f->nbig += c->sp[q].count;
      f->rbig = fmax(f->rbig, c->sp[q].rmax);
    } else {
      f->nlat += c->sp[q].count;
      f->rlat = fmax(f->rlat, c->sp[q].rmax);
    }
  }
  /* pour: jitter within the spacing's slack, over sqrt 3 since
   * close-packed neighbours lie along diagonals */
  double fac = dense ? 1.03 : 1.3, slack = 1 / (2 * sqrt(3.0));
  double spb = fac * 2 * f->rbig, spl = fac * 2 * f->rlat;
  f->jitb = dense ? 0 : slack * (spb - 2 * f->rbig);
  f->jitl = dense ? 0 : slack * (spl - 2 * f->rlat);
  lat_init(&f->lb, c, spb, 1.02 * f->rbig + f->jitb);
  lat_init(&f->ls, c, spl, 1.02 * f->rlat + f->jitl);
  f->rcheck = f->rlat + sqrt(3.0) * f->jitl;
  const lattice *lb = &f->lb, *ls = &f->ls;
  f->ncs = 0;
  for (int j = 0; j < lb->ny; j++) f->ncs += lat_row(lb, c, j);
  f->cs = malloc(sizeof(double) * 3 * (size_t)(f->ncs > 0 ? f->ncs : 1));
  f->idx = malloc(sizeof(long) * (size_t)(f->ncs > 0 ? f->ncs : 1));
  f->bx = malloc(sizeof(double) * 4 * (size_t)(f->nbig > 0 ? f->nbig : 1));
  f->bq = malloc(sizeof(int) * (size_t)(f->nbig > 0 ? f->nbig : 1));
  if (!f->cs || !f->idx || !f->bx || !f->bq) return TM_ENOMEM;
  long n = 0;
  for (int j = 0; j < lb->ny; j++)
    for (int i = 0; i < lb->nx; i++)
      for (int k = 0; k < lb->nz; k++) {
        double p[3];
        lat_site(lb, i, j, k, p);
        if (inside(c, p[0], p[1], p[2], lb->cl) && n < f->ncs) memcpy(f->cs + 3 * n++, p, sizeof p);
      }
  f->ncs = n;
  double rex = 1.01 * (f->rcheck + f->rbig);
  double m = floor(2 * rex / ls->sp) + 2, my = floor(2 * rex / ls->h) + 2;
  double want = (double)f->nlat + (double)f->nbig * m * m * my;
  double ylo = f->ncs >= f->nbig && f->nbig > 0 ? f->cs[3 * (f->nbig - 1) + 1] : -INFINITY;
  f->row_in = malloc(sizeof(long) * (size_t)ls->ny);
  if (!f->row_in) return TM_ENOMEM;
  *top = c->cross.ymax;
  double have = 0;
  int j = 0;
  for (; j < ls->ny; j++) {
    double y = lat_y(ls, j);
    f->row_in[j] = lat_row(ls, c, j);
    have += (double)f->row_in[j];
    if (have >= want && y >= ylo) {
      *top = y;
      j++;
      break;
    }
  }
  f->rows = j;
  f->nsites = (size_t)f->rows * ls->nx * ls->nz;
  f->row_blk = malloc(sizeof(long) * (size_t)(f->rows > 0 ? f->rows : 1));
  f->blk = malloc((f->nsites + 7) / 8 + 1);
  if (!f->row_blk || !f->blk) return TM_ENOMEM;
  return TM_OK;
}

#ifndef MF_SHARE
#define MF_SHARE 0.5
#endif

/* Finds the region: *ytop and *spill, or -1 when nothing works. */
static int mf_search(mixfill *f, double top, gsl_rng *work, const gsl_rng *rng, double *ytop,
                     int *spill) {
  if (f->ncs < f->nbig) return -1;
  double lo = f->cs[3 * (f->nbig - 1) + 1], hi = top;
  *spill = 0;
  if (mf_try(f, hi, 0, work, rng)) {
    /* the large ones on at most MF_SHARE of the coarse sites, where there
     * is room: packed closer they crowd the middle of the region and leave
     * the band along the wall, where they cannot go, to the small ones */
    long want = (long)ceil(f->nbig / MF_SHARE);
    if (want <= f->ncs) lo = fmin(hi, fmax(lo, f->cs[3 * (want - 1) + 1]));
    /* to half a large radius (the bed's top is that rough), or 40 halvings */
    for (int it = 0; it < 40 && hi - lo > 0.5 * f->rbig; it++) {
      double mid = 0.5 * (lo + hi);
      if (mf_try(f, mid, 0, work, rng)) hi = mid;
      else lo = mid;
    }
    *ytop = hi;
    return 0;
  }
  *spill = 1;
  for (int k = 1; k <= 16; k++) {
    double y = hi - k / 16.0 * (hi - lo);
    if (mf_try(f, y, 1, work, rng)) {
      *ytop = y;
      return 0;
    }
  }
  return -1;
}

/* The whole search (pour: the loose spacing, then the dense one): on success
 * (0) f is set up for that spacing and *ytop, *spill found; 1 when nothing
 * fits, or a negative status. Either way the caller frees f (mf_free). */
static int mf_plan(mixfill *f, const tm_dem_scene *c, const gsl_rng *rng, double *ytop,
                   int *spill) {
  memset(f, 0, sizeof *f);
  gsl_rng *work = gsl_rng_clone(rng);
  if (!work) return -(int)TM_ENOMEM;
  int r = 1;
  for (int dense = c->lattice; dense <= 1 && r == 1; dense++) {
    double top;
    tm_status st = mf_init(f, c, dense, &top);
    if (st != TM_OK) {
      r = -(int)st;
      break;
    }
    if (mf_search(f, top, work, rng, ytop, spill) == 0) r = 0;
    else if (!dense) mf_free(f);
  }
  gsl_rng_free(work);
  return r;
}

static tm_status mf_refuse(const tm_dem_scene *c, const mixfill *f, tm_errors *errs) {
  return tm_errors_add(errs, count_field(c),
                       "%ld particles (%ld large, radius %.3g m) do not fit in the container: "
                       "the large ones on a lattice of spacing %.3g m, the others at "
                       "%.3g m in the gaps; lower the fill or the counts, or enlarge the "
                       "container",
                       c->n, f->nbig, f->rbig, f->lb.sp, f->ls.sp);
}

static tm_status fill_mixed(const tm_dem_scene *c, tm_dem_system *s, gsl_rng *rng,
                            tm_errors *errs) {
  mixfill f;
  double ytop = 0;
  int spill = 0;
  int r = mf_plan(&f, c, rng, &ytop, &spill);
  double *xin = NULL, *xab = NULL;
  int *lab = NULL;
  tm_status st = TM_OK;
  if (r < 0) {
    st = (tm_status)-r;
    goto done;
  }
  if (r == 1) {
    st = mf_refuse(c, &f, errs);
    goto done;
  }
  /* the same draws as the plan's last try, now on the scene's generator */
  if (mf_large(&f, ytop, rng)) {
    st = TM_EINTERNAL;
    goto done;
  }
  long nin, nab;
  mf_count(&f, ytop, &nin, &nab);
  if (!spill) nab = 0;
  xin = malloc(sizeof(double) * 3 * (size_t)(nin > 0 ? nin : 1));
  xab = malloc(sizeof(double) * 3 * (size_t)(nab > 0 ? nab : 1));
  lab = malloc(sizeof(int) * (size_t)(f.nlat > 0 ? f.nlat : 1));
  if (!xin || !xab || !lab) {
    st = TM_ENOMEM;
    goto done;
  }
  mf_sites(&f, ytop, xin, spill ? xab : NULL);
  gsl_ran_shuffle(rng, xin, (size_t)nin, 3 * sizeof(double));
  for (long k = 0; k < f.nbig; k++) {
    const double *b = f.bx + 4 * k;
    if (tm_dem_add(s, b[0], b[1], b[2], b[3], c->sp[f.bq[k]].mat.density, f.bq[k]) < 0) {
      st = TM_EINTERNAL;
      goto done;
    }
  }
  long k = 0;
  for (int q = 0; q < c->nspecies; q++)
    for (long i = 0; !f.big[q] && i < c->sp[q].count; i++) lab[k++] = q;
  gsl_ran_shuffle(rng, lab, (size_t)f.nlat, sizeof(int));
  for (long i = 0; i < f.nlat; i++) {
    const double *o = i < nin ? xin + 3 * i : xab + 3 * (i - nin);
    const tm_dem_species_cfg *q = &c->sp[lab[i]];
    double rad = draw_radius(q, rng), p[3] = {o[0], o[1], o[2]};
    jitter(c, f.jitl, f.ls.sp, f.ls.cl, rng, p);
    if (tm_dem_add(s, p[0], p[1], p[2], rad, q->mat.density, lab[i]) < 0) {
      st = TM_EINTERNAL;
      goto done;
    }
  }
done:
  free(xin);
  free(xab);
  free(lab);
  mf_free(&f);
  return st;
}

/* Beds of similar sizes: one lattice from the bottom. */
static tm_status fill_lattice(const tm_dem_scene *c, tm_dem_system *s, gsl_rng *rng,
                              tm_errors *errs) {
  long n = c->n;
  double rlat = 0;
  for (int q = 0; q < c->nspecies; q++)
    if (c->sp[q].count > 0 && c->sp[q].rmax > rlat) rlat = c->sp[q].rmax;
  double d = 2 * rlat;
  double dense = 1.03 * d, loose = 1.3 * d;
  double sp = c->lattice ? dense : loose;
  double jit = c->lattice ? 0 : 0.5 * (sp - d);
  double cl = 1.02 * rlat + jit;
  long cap = sites(c, sp, cl, n, NULL);
  if (cap < n && !c->lattice) {
    sp = dense;
    jit = 0.5 * (sp - d);
    cl = 1.02 * rlat + jit;
    cap = sites(c, sp, cl, n, NULL);
  }
  if (cap < n)
    return tm_errors_add(errs, count_field(c),
                         "%ld particles do not fit in the container on the "
                         "placement lattice (room for %ld at spacing %.3g m): "
                         "lower the fill or the counts, or enlarge the container",
                         n, cap, sp);
  if (!s) return TM_OK;
  double *xyz = malloc(sizeof(double) * 3 * (size_t)(cap > 0 ? cap : 1));
  int *lab = malloc(sizeof(int) * (size_t)n);
  tm_status st = TM_OK;
  if (!xyz || !lab) {
    st = TM_ENOMEM;
    goto done;
  }
  sites(c, sp, cl, cap, xyz);
  long k = 0;
  for (int q = 0; q < c->nspecies; q++)
    for (long i = 0; i < c->sp[q].count; i++) lab[k++] = q;
  gsl_ran_shuffle(rng, lab, (size_t)n, sizeof(int));
  for (long i = 0; i < n; i++) {
    const tm_dem_species_cfg *q = &c->sp[lab[i]];
    double r = draw_radius(q, rng);
    double p[3] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
    jitter(c, jit, sp, cl, rng, p);
    if (tm_dem_add(s, p[0], p[1], p[2], r, q->mat.density, lab[i]) < 0) {
      st = TM_EINTERNAL;
      goto done;
    }
  }
done:
  free(xyz);
  free(lab);
  return st;
}

static int has_large(const tm_dem_scene *c) {
  double rsmall = INFINITY;
  for (int q = 0; q < c->nspecies; q++)
    if (c->sp[q].count > 0 && c->sp[q].radius < rsmall) rsmall = c->sp[q].radius;
  for (int q = 0; q < c->nspecies; q++)
    if (c->sp[q].count > 0 && c->sp[q].radius > 1.5 * rsmall) return 1;
  return 0;
}

tm_status tm_dem_scene_fill(const tm_dem_scene *c, tm_dem_system *s, gsl_rng *rng,
                            tm_errors *errs) {
  if (c->n == 0) return TM_OK;
  tm_status st = has_large(c) ? fill_mixed(c, s, rng, errs) : fill_lattice(c, s, rng, errs);
  if (st != TM_OK) return st;
  double jit_v = c->lattice ? 0 : 0.1 * sqrt(c->gravity * 2 * c->rmax_all);
  if (jit_v > 0)
    for (int i = 0; i < s->n; i++) {
      s->vm[4 * i] = jit_v * (2 * gsl_rng_uniform(rng) - 1);
      s->vm[4 * i + 1] = -jit_v * (1 + gsl_rng_uniform(rng));
    }
  return TM_OK;
}

tm_status tm_dem_scene_fits(const tm_dem_scene *c, tm_errors *errs) {
  if (c->n == 0) return TM_OK;
  if (!has_large(c)) return fill_lattice(c, NULL, NULL, errs);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  if (!rng) return TM_ENOMEM;
  gsl_rng_set(rng, (unsigned long)c->seed);
  mixfill f;
  double ytop;
  int spill;
  int r = mf_plan(&f, c, rng, &ytop, &spill);
  tm_status st = r < 0 ? (tm_status)-r : r == 1 ? mf_refuse(c, &f, errs) : TM_OK;
  mf_free(&f);
  gsl_rng_free(rng);
  return st;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

double tm_dem_scene_surface_height(const tm_dem_scene *c, const tm_dem_system *s) {
  dem_sync((tm_dem_system *)s);
  if (s->n == 0) return NAN;
  double w = 2 * (2 * c->rmax_all);
  double half = 0.5 * c->radius;
  int nb = (int)ceil(2 * half / w);
  if (nb < 1) nb = 1;
  double *top = malloc(sizeof(double) * (size_t)nb);
  if (!top) return NAN;
  for (int b = 0; b < nb; b++) top[b] = -INFINITY;
  double best = -INFINITY;
  for (int i = 0; i < s->n; i++) {
    const double *p = s->xr + 4 * i;
    double t = p[1] + p[3];
    if (t > best) best = t;
    int b = (int)floor((p[0] + half) / w);
    if (b < 0 || b >= nb) continue;
    if (t > top[b]) top[b] = t;
  }
  int k = 0;
  for (int b = 0; b < nb; b++)
    if (isfinite(top[b])) top[k++] = top[b];
  double h = best;
  if (k > 0) {
    qsort(top, (size_t)k, sizeof(double), cmp_double);
    h = top[k / 2];
  }
  free(top);
  return h;
}
