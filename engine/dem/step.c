/* The time step: velocity Verlet over the mobile particles, forces from the
 * half list (Newton's third law; each thread writes its own index range
 * directly and foreign partners into a private buffer that is reduced over the
 * thin band it touched), analytic walls, blow-up detection. No allocation
 * except at a neighbour rebuild that outgrows its buffers. */
/* -O3 for the kernels: measured 5-10 % faster than the project's -O2 here. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("O3", "no-math-errno")
#endif
#include <omp.h>
#include <stdio.h>
#include <string.h>

#include "dem_kernel.h"

/* Current wall geometry: rotating planes turned by the container angle. */
typedef struct {
  int kind, rotates;
  double n[3], d, radius;
} wall_now;

/* The walls at a container angle; the entry after the last possible wall
 * (w[TM_DEM_MAX_WALLS]) carries cos and sin of the profile's angle. */
#define TM_DEM_WALLS_NOW (TM_DEM_MAX_WALLS + 1)
static int walls_at(const tm_dem_model *m, double angle, wall_now *w) {
  double c = cos(angle), sn = sin(angle);
  w[TM_DEM_MAX_WALLS].n[0] = m->profile.rotates ? c : 1;
  w[TM_DEM_MAX_WALLS].n[1] = m->profile.rotates ? sn : 0;
  for (int k = 0; k < m->nwalls; k++) {
    const tm_dem_wall *W = &m->walls[k];
    w[k].kind = W->kind;
    w[k].rotates = W->rotates;
    w[k].d = W->d;
    w[k].radius = W->radius;
    if (W->rotates) {
      w[k].n[0] = c * W->n[0] - sn * W->n[1];
      w[k].n[1] = sn * W->n[0] + c * W->n[1];
    } else {
      w[k].n[0] = W->n[0];
      w[k].n[1] = W->n[1];
    }
    w[k].n[2] = W->n[2];
  }
  return m->nwalls;
}

/* One wall contact of particle i with feature id (its history slot is
 * found or taken, and marked in *touched): nc the unit normal from the centre
 * towards the wall, dist the centre's distance to the wall surface. */
static inline void wall_contact(tm_dem_system *s, const tm_dem_model *m, int i, int id,
                                const double nc[3], double dist, int rotates, double *F,
                                unsigned *touched) {
  const double *p = s->xr + 4 * i;
  double r = p[3];
  int16_t *slot = s->wslot + TM_DEM_WALL_SLOTS * i;
  double alpha = r - dist;
  if (dist < 0) alpha = r; /* beyond the wall: cap the push (blow-up
                              detection reports it if it keeps going) */
  double arm = r - 0.5 * alpha;
  double cp[3] = {p[0] + arm * nc[0], p[1] + arm * nc[1], p[2] + arm * nc[2]};
  const double *v = s->vm + 4 * i, *om = s->wi + 4 * i;
  double vw0 = 0, vw1 = 0;
  if (rotates) vw0 = -m->omega * cp[1], vw1 = m->omega * cp[0];
  /* surface velocity of i at the contact: v + om x (arm nc) */
  double vr[3] = {vw0 - (v[0] + arm * (om[1] * nc[2] - om[2] * nc[1])),
                  vw1 - (v[1] + arm * (om[2] * nc[0] - om[0] * nc[2])),
                  -(v[2] + arm * (om[0] * nc[1] - om[1] * nc[0]))};
  int q = -1, freeq = -1;
  for (int z = 0; z < TM_DEM_WALL_SLOTS; z++) {
    if (slot[z] == id) q = z;
    else if (slot[z] < 0 && freeq < 0 && !(*touched >> z & 1)) freeq = z;
  }
  double tmp[3] = {0, 0, 0}, *h = tmp;
  if (q < 0 && freeq >= 0) {
    q = freeq;
    slot[q] = (int16_t)id;
    double *hh = s->whist + 3 * (TM_DEM_WALL_SLOTS * (size_t)i + q);
    hh[0] = hh[1] = hh[2] = 0;
  }
  if (q >= 0) {
    h = s->whist + 3 * (TM_DEM_WALL_SLOTS * (size_t)i + q);
    *touched |= 1u << q;
  }
  double f[3];
  const tm_dem_contact_coef *c = &m->wall[s->species[i]];
  dem_law(c, m->damping == TM_DEM_DAMP_PAPER, r, 1.0 / v[3], alpha, nc, vr, h, m->dt, f);
  F[0] += f[0], F[1] += f[1], F[2] += f[2];
  F[3] += arm * (nc[1] * f[2] - nc[2] * f[1]);
  F[4] += arm * (nc[2] * f[0] - nc[0] * f[2]);
  F[5] += arm * (nc[0] * f[1] - nc[1] * f[0]);
}

/* The features of the profile wall that particle i touches, in the container
 * frame (q: its centre turned back by the container angle): callback per
 * contact with the feature id, the unit normal towards the wall (container
 * frame) and the distance. Returns the count. Shared by the step and the
 * energy (so both see the same contacts). */
typedef struct {
  int id;
  double nx, ny, dist;
} profile_hit;

static int profile_hits(const tm_dem_profile *P, double qx, double qy, double r,
                        profile_hit *out, int cap) {
  int n = P->n, k = 0;
  if (qx * qx + qy * qy < (P->clear - r) * (P->clear - r) && P->clear > r) return 0;
  /* closest point parameters of every edge near enough, and the nearest
   * feature overall (for a centre outside the outline) */
  double best = INFINITY;
  profile_hit near = {-1, 0, 0, 0};
  int inside_cross = 0; /* crossings of a ray towards +x: point in polygon */
  int prev_clamped_end = 0; /* the previous edge's closest point is its end */
  int first_clamped_start = 0;
  for (int e = 0; e < n; e++) {
    int e1 = e + 1 == n ? 0 : e + 1;
    double ax = P->x[e], ay = P->y[e], bx = P->x[e1], by = P->y[e1];
    if ((ay > qy) != (by > qy) && qx < ax + (qy - ay) * (bx - ax) / (by - ay)) inside_cross ^= 1;
    double dx = qx - ax, dy = qy - ay;
    double t = dx * P->ex[e] + dy * P->ey[e];
    int cs = t <= 0, ce = t >= P->len[e];
    if (e == 0) first_clamped_start = cs;
    /* vertex e: the closest point of edge e-1 (clamped at its end) and of
     * edge e (clamped at its start) */
    if (e > 0 && cs && prev_clamped_end) {
      double d = hypot(dx, dy);
      if (d < best) best = d, near = (profile_hit){DEM_PROFILE_ID + n + e, -dx / d, -dy / d, d};
      if (d < r && k < cap) out[k++] = (profile_hit){DEM_PROFILE_ID + n + e, -dx / d, -dy / d, d};
    }
    if (!cs && !ce) {
      /* inward normal of a counter-clockwise edge: (-ey, ex) */
      double dist = -dx * P->ey[e] + dy * P->ex[e];
      double ad = fabs(dist);
      if (ad < best) best = ad, near = (profile_hit){DEM_PROFILE_ID + e, P->ey[e], -P->ex[e], ad};
      if (dist >= 0 && dist < r && k < cap)
        out[k++] = (profile_hit){DEM_PROFILE_ID + e, P->ey[e], -P->ex[e], dist};
    }
    prev_clamped_end = ce;
  }
  /* vertex 0: closes the loop */
  if (prev_clamped_end && first_clamped_start) {
    double dx = qx - P->x[0], dy = qy - P->y[0], d = hypot(dx, dy);
    if (d < best) best = d, near = (profile_hit){DEM_PROFILE_ID + n, -dx / d, -dy / d, d};
    if (d < r && k < cap) out[k++] = (profile_hit){DEM_PROFILE_ID + n, -dx / d, -dy / d, d};
  }
  if (!inside_cross && near.id >= 0) {
    /* escaped: the nearest feature pushes it back (normal reversed, capped) */
    out[0] = (profile_hit){near.id, -near.nx, -near.ny, -near.dist};
    return 1;
  }
  return k;
}

/* Wall contacts of particle i, added to F (8 doubles). */
static inline void wall_forces(tm_dem_system *s, const tm_dem_model *m,
                               const wall_now *w, int nw, int i, double *F) {
  const double *p = s->xr + 4 * i;
  double r = p[3];
  unsigned touched = 0;
  for (int k = 0; k < nw; k++) {
    double dist, nc[3];
    if (w[k].kind == TM_DEM_WALL_PLANE) {
      dist = w[k].n[0] * p[0] + w[k].n[1] * p[1] + w[k].n[2] * p[2] - w[k].d;
      if (dist >= r) continue;
      nc[0] = -w[k].n[0], nc[1] = -w[k].n[1], nc[2] = -w[k].n[2];
    } else {
      double rp2 = p[0] * p[0] + p[1] * p[1];
      double lim = w[k].radius - r;
      if (lim > 0 && rp2 <= lim * lim) continue;
      double rp = dem_sqrt(rp2);
      dist = w[k].radius - rp;
      if (dist >= r || rp <= 0) continue;
      nc[0] = p[0] / rp, nc[1] = p[1] / rp, nc[2] = 0;
    }
    wall_contact(s, m, i, k, nc, dist, w[k].rotates, F, &touched);
  }
  const tm_dem_profile *P = &m->profile;
  if (P->n >= 3) {
    double c = w[TM_DEM_MAX_WALLS].n[0], sn = w[TM_DEM_MAX_WALLS].n[1];
    double qx = c * p[0] + sn * p[1], qy = -sn * p[0] + c * p[1];
    profile_hit hit[TM_DEM_WALL_SLOTS + 2];
    int nh = profile_hits(P, qx, qy, r, hit, TM_DEM_WALL_SLOTS + 2);
    for (int h = 0; h < nh; h++) {
      /* the normal back in the lab frame */
      double nc[3] = {c * hit[h].nx - sn * hit[h].ny, sn * hit[h].nx + c * hit[h].ny, 0};
      wall_contact(s, m, i, hit[h].id, nc, hit[h].dist, P->rotates, F, &touched);
    }
  }
  /* contacts that ended free their history slots */
  int16_t *slot = s->wslot + TM_DEM_WALL_SLOTS * i;
  for (int z = 0; z < TM_DEM_WALL_SLOTS; z++)
    if (!(touched >> z & 1)) slot[z] = -1;
}

/* The pair loop runs in three phases over batches of touching pairs: a
 * gather (list walk, squared-distance test before any square root, inputs
 * copied into structure-of-arrays), the contact law over the batch (branch
 * free, 4 lanes with AVX2 where the CPU has it, chosen at run time, else 2
 * with SSE2), and a scatter of forces, torques and histories. Why: in the
 * scalar loop the law's three to four dependent square roots and divisions
 * per contact were 85 % of the step; four lanes at a time took the LIGGGHTS
 * drum from 8.7e6 to 1.27e7 particle-steps per CPU second (SSE2: 1.07e7). */
#define DEM_BATCH 64
typedef struct {
  /* inputs: separation (j - i), radii, 1/mi + 1/mj, vj - vi, spins, law
   * coefficients, tangential history (updated in place) */
  double dx[DEM_BATCH], dy[DEM_BATCH], dz[DEM_BATCH], d2[DEM_BATCH];
  double ri[DEM_BATCH], rj[DEM_BATCH], sm[DEM_BATCH];
  double vx[DEM_BATCH], vy[DEM_BATCH], vz[DEM_BATCH];
  double oix[DEM_BATCH], oiy[DEM_BATCH], oiz[DEM_BATCH];
  double ojx[DEM_BATCH], ojy[DEM_BATCH], ojz[DEM_BATCH];
  double ys[DEM_BATCH], gs[DEM_BATCH], mu[DEM_BATCH], dmp[DEM_BATCH];
  double s0[DEM_BATCH], s1[DEM_BATCH], s2[DEM_BATCH];
  /* outputs: force on i, torques on i and j */
  double f0[DEM_BATCH], f1[DEM_BATCH], f2[DEM_BATCH];
  double ti0[DEM_BATCH], ti1[DEM_BATCH], ti2[DEM_BATCH];
  double tj0[DEM_BATCH], tj1[DEM_BATCH], tj2[DEM_BATCH];
  int32_t i[DEM_BATCH], j[DEM_BATCH], k[DEM_BATCH];
} __attribute__((aligned(64))) dem_batch;

/* The portable batch loop: law_simd.h with scalar lanes (the fallback of
 * the intrinsics versions below; 7.9e6 particle-steps/s on the LIGGGHTS
 * drum against 1.27e7 with AVX2). */
#define V_T double
#define V_W 1
#define V_LOAD(p) (*(p))
#define V_STORE(p, v) (*(p) = (v))
#define V_ADD(a, b) ((a) + (b))
#define V_SUB(a, b) ((a) - (b))
#define V_MUL(a, b) ((a) * (b))
#define V_DIV(a, b) ((a) / (b))
#define V_SQRT(a) sqrt(a)
#define V_SET1(x) ((double)(x))
#define V_LT(a, b) ((a) < (b))
#define V_GT(a, b) ((a) > (b))
#define V_SELECT(m, a, b) ((m) ? (a) : (b))
static inline __attribute__((always_inline)) void batch_law_body(
    dem_batch *restrict b, int cnt, const int paper, const double dt)
#include "law_simd.h"
#undef V_T
#undef V_W
#undef V_LOAD
#undef V_STORE
#undef V_ADD
#undef V_SUB
#undef V_MUL
#undef V_DIV
#undef V_SQRT
#undef V_SET1
#undef V_LT
#undef V_GT
#undef V_SELECT

static void batch_law_base(dem_batch *restrict b, int cnt, int paper, double dt) {
  if (paper) batch_law_body(b, cnt, 1, dt);
  else batch_law_body(b, cnt, 0, dt);
}

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__) && !defined(DEM_NO_SIMD)
#include <immintrin.h>
#define DEM_HAVE_SIMD 1
/* The law in intrinsics (law_simd.h), four lanes with AVX2, two with SSE2
 * (x86-64's baseline). Written out because GCC keeps libm's errno branch
 * around sqrt here, even under no-math-errno, and then refuses to vectorise
 * the loop. -DDEM_NO_AVX2 skips the AVX2 version, -DDEM_NO_SIMD both (to
 * validate the other paths on an AVX2 machine, e.g.
 * cmake -DCMAKE_C_FLAGS=-DDEM_NO_AVX2). */
#define V_LOAD(p) V_(load_pd)(p)
#define V_STORE(p, v) V_(store_pd)(p, v)
#define V_MUL(a, b) V_(mul_pd)(a, b)
#define V_ADD(a, b) V_(add_pd)(a, b)
#define V_SUB(a, b) V_(sub_pd)(a, b)
#define V_DIV(a, b) V_(div_pd)(a, b)
#define V_SQRT(a) V_(sqrt_pd)(a)
#define V_SET1(x) V_(set1_pd)(x)

#if !defined(DEM_NO_AVX2)
#define DEM_HAVE_AVX2 1
#define V_T __m256d
#define V_W 4
#define V_(op) _mm256_##op
#define V_LT(a, b) _mm256_cmp_pd(a, b, _CMP_LT_OQ)
#define V_GT(a, b) _mm256_cmp_pd(a, b, _CMP_GT_OQ)
#define V_SELECT(m, a, b) _mm256_blendv_pd(b, a, m)
__attribute__((target("avx2"))) static void batch_law_avx2(dem_batch *restrict b, int cnt,
                                                           int paper, double dt)
#include "law_simd.h"
#undef V_T
#undef V_W
#undef V_
#undef V_LT
#undef V_GT
#undef V_SELECT
#endif

#define V_T __m128d
#define V_W 2
#define V_(op) _mm_##op
#define V_LT(a, b) _mm_cmplt_pd(a, b)
#define V_GT(a, b) _mm_cmpgt_pd(a, b)
#define V_SELECT(m, a, b) _mm_or_pd(_mm_and_pd(m, a), _mm_andnot_pd(m, b))
static void batch_law_sse2(dem_batch *restrict b, int cnt, int paper, double dt)
#include "law_simd.h"
#endif

/* Fills lanes [cnt, cnt rounded up to 4) with a harmless contact (unit
 * overlap, no motion, zero moduli) so the vector law never reads garbage. */
static int batch_pad(dem_batch *b, int cnt) {
  int end = (cnt + 3) & ~3;
  for (int q = cnt; q < end; q++) {
    b->dx[q] = b->dy[q] = b->dz[q] = 0;
    b->d2[q] = b->ri[q] = b->rj[q] = b->sm[q] = 1;
    b->vx[q] = b->vy[q] = b->vz[q] = 0;
    b->oix[q] = b->oiy[q] = b->oiz[q] = b->ojx[q] = b->ojy[q] = b->ojz[q] = 0;
    b->ys[q] = b->gs[q] = b->mu[q] = b->dmp[q] = 0;
    b->s0[q] = b->s1[q] = b->s2[q] = 0;
  }
  return end;
}

static void batch_law(dem_batch *restrict b, int cnt, int paper, double dt) {
#ifdef DEM_HAVE_SIMD
#ifdef DEM_HAVE_AVX2
  if (__builtin_cpu_supports("avx2")) { /* a load of libgcc's CPU model */
    batch_law_avx2(b, batch_pad(b, cnt), paper, dt);
    return;
  }
#endif
  batch_law_sse2(b, batch_pad(b, cnt), paper, dt);
  (void)batch_law_base; /* the portable path, kept for other CPUs */
#else
  (void)batch_pad;
  batch_law_base(b, cnt, paper, dt);
#endif
}

int tm_dem_law_eval(int path, tm_dem_damping model, double dt, int n,
                    const tm_dem_law_case *c, tm_dem_law_out *out) {
  int paper = model == TM_DEM_DAMP_PAPER;
#ifdef DEM_HAVE_SIMD
  if (path == 3) {
#ifdef DEM_HAVE_AVX2
    if (!__builtin_cpu_supports("avx2")) return 0;
#else
    return 0;
#endif
  }
#else
  if (path >= 2) return 0;
#endif
  if (path < 0 || path > 3) return 0;
  static dem_batch b; /* tests only: 6 KB off the stack */
  for (int k0 = 0; k0 < n; k0 += DEM_BATCH) {
    int cnt = n - k0 < DEM_BATCH ? n - k0 : DEM_BATCH;
    for (int q = 0; q < cnt; q++) {
      const tm_dem_law_case *x = c + k0 + q;
      b.dx[q] = x->d[0], b.dy[q] = x->d[1], b.dz[q] = x->d[2];
      b.d2[q] = x->d[0] * x->d[0] + x->d[1] * x->d[1] + x->d[2] * x->d[2];
      b.ri[q] = x->ri, b.rj[q] = x->rj, b.sm[q] = x->mi_inv + x->mj_inv;
      b.vx[q] = x->v[0], b.vy[q] = x->v[1], b.vz[q] = x->v[2];
      b.oix[q] = x->wi[0], b.oiy[q] = x->wi[1], b.oiz[q] = x->wi[2];
      b.ojx[q] = x->wj[0], b.ojy[q] = x->wj[1], b.ojz[q] = x->wj[2];
      b.ys[q] = x->ystar, b.gs[q] = x->gstar, b.mu[q] = x->mu, b.dmp[q] = x->damp;
      b.s0[q] = x->s[0], b.s1[q] = x->s[1], b.s2[q] = x->s[2];
    }
    if (path == 0) {
      /* the batch's geometry in scalar, then dem_law */
      for (int q = 0; q < cnt; q++) {
        double dist = sqrt(b.d2[q]), id = 1.0 / dist;
        double nn[3] = {b.dx[q] * id, b.dy[q] * id, b.dz[q] * id};
        double ri = b.ri[q], rj = b.rj[q], rs = ri + rj, alpha = rs - dist, ha = 0.5 * alpha;
        double li = ri - ha, lj = rj - ha;
        double ax = li * b.oix[q] + lj * b.ojx[q], ay = li * b.oiy[q] + lj * b.ojy[q],
               az = li * b.oiz[q] + lj * b.ojz[q];
        double vr[3] = {b.vx[q] - (ay * nn[2] - az * nn[1]), b.vy[q] - (az * nn[0] - ax * nn[2]),
                        b.vz[q] - (ax * nn[1] - ay * nn[0])};
        double sm = b.sm[q], qi = 1.0 / (sm * rs), mstar = rs * qi, rstar = ri * rj * sm * qi;
        tm_dem_contact_coef cf = {b.ys[q], b.gs[q], b.mu[q], b.dmp[q], 0};
        double sv[3] = {b.s0[q], b.s1[q], b.s2[q]}, f[3];
        dem_law(&cf, paper, rstar, mstar, alpha, nn, vr, sv, dt, f);
        b.s0[q] = sv[0], b.s1[q] = sv[1], b.s2[q] = sv[2];
        b.f0[q] = f[0], b.f1[q] = f[1], b.f2[q] = f[2];
        double cx = nn[1] * f[2] - nn[2] * f[1], cy = nn[2] * f[0] - nn[0] * f[2],
               cz = nn[0] * f[1] - nn[1] * f[0];
        b.ti0[q] = li * cx, b.ti1[q] = li * cy, b.ti2[q] = li * cz;
        b.tj0[q] = lj * cx, b.tj1[q] = lj * cy, b.tj2[q] = lj * cz;
      }
    } else if (path == 1) {
      batch_law_base(&b, cnt, paper, dt);
    }
#ifdef DEM_HAVE_SIMD
    else if (path == 2) {
      batch_law_sse2(&b, batch_pad(&b, cnt), paper, dt);
    }
#ifdef DEM_HAVE_AVX2
    else {
      batch_law_avx2(&b, batch_pad(&b, cnt), paper, dt);
    }
#endif
#endif
    for (int q = 0; q < cnt; q++) {
      tm_dem_law_out *o = out + k0 + q;
      o->f[0] = b.f0[q], o->f[1] = b.f1[q], o->f[2] = b.f2[q];
      o->ti[0] = b.ti0[q], o->ti[1] = b.ti1[q], o->ti[2] = b.ti2[q];
      o->tj[0] = b.tj0[q], o->tj[1] = b.tj1[q], o->tj[2] = b.tj2[q];
      o->s[0] = b.s0[q], o->s[1] = b.s1[q], o->s[2] = b.s2[q];
    }
  }
  return 1;
}

/* Law + scatter of one batch: forces on i (always in this thread's range) and
 * j (into ft when in range, else into the thread's buffer), histories back. */
static void batch_flush(dem_batch *restrict b, int cnt, int paper, double dt,
                        double *restrict ft, double *restrict buf, int i0,
                        unsigned span, double *restrict hist) {
  batch_law(b, cnt, paper, dt);
  for (int q = 0; q < cnt; q++) {
    double *Fi = ft + 8 * (size_t)b->i[q];
    int j = b->j[q];
    Fi[0] += b->f0[q], Fi[1] += b->f1[q], Fi[2] += b->f2[q];
    Fi[3] += b->ti0[q], Fi[4] += b->ti1[q], Fi[5] += b->ti2[q];
    double *Fj = ((unsigned)(j - i0) < span ? ft : buf) + 8 * (size_t)j;
    Fj[0] -= b->f0[q], Fj[1] -= b->f1[q], Fj[2] -= b->f2[q];
    Fj[3] += b->tj0[q], Fj[4] += b->tj1[q], Fj[5] += b->tj2[q];
    double *h = hist + 3 * (size_t)b->k[q];
    h[0] = b->s0[q], h[1] = b->s1[q], h[2] = b->s2[q];
  }
}

/* Pair and wall forces for particles [i0, i1) of thread t. */
static void forces_range(tm_dem_system *s, const tm_dem_model *m,
                         const wall_now *w, int nw, int i0, int i1,
                         double *restrict buf) {
  const double *restrict xr = s->xr;
  const double *restrict vm = s->vm;
  const double *restrict wi = s->wi;
  double *restrict ft = s->ft;
  const int32_t *restrict start = s->nb_start;
  const int32_t *restrict nbj = s->nb_j;
  double *restrict hist = s->nb_s;
  const int32_t *restrict sp = s->species;
  const uint8_t *restrict fz = s->frozen;
  const int paper = m->damping == TM_DEM_DAMP_PAPER;
  const double dt = m->dt;
  const unsigned span = (unsigned)(i1 - i0);
  dem_batch b;
  int cnt = 0;
  for (int i = i0; i < i1; i++) {
    const double xi = xr[4 * i], yi = xr[4 * i + 1], zi = xr[4 * i + 2],
                 ri = xr[4 * i + 3];
    const double mii = vm[4 * i + 3];
    const tm_dem_contact_coef *ci = m->pair[sp[i]];
    for (int k = start[i]; k < start[i + 1]; k++) {
      int j = nbj[k];
      double dx = xr[4 * j] - xi, dy = xr[4 * j + 1] - yi,
             dz = xr[4 * j + 2] - zi;
      double rj = xr[4 * j + 3];
      double rs = ri + rj;
      double d2 = dx * dx + dy * dy + dz * dz;
      double *h = hist + 3 * (size_t)k;
      if (d2 >= rs * rs) {
        if (h[0] != 0 || h[1] != 0 || h[2] != 0) h[0] = h[1] = h[2] = 0;
        continue;
      }
      const tm_dem_contact_coef *c = ci + sp[j];
      b.i[cnt] = i, b.j[cnt] = j, b.k[cnt] = k;
      b.dx[cnt] = dx, b.dy[cnt] = dy, b.dz[cnt] = dz, b.d2[cnt] = d2;
      b.ri[cnt] = ri, b.rj[cnt] = rj;
      /* m* = 1/(1/mi + 1/mj) and R* = ri rj / (ri + rj) with one division;
       * a frozen particle has 1/m = 0 in vm (it acts as a wall) */
      b.sm[cnt] = mii + vm[4 * j + 3];
      b.vx[cnt] = vm[4 * j] - vm[4 * i];
      b.vy[cnt] = vm[4 * j + 1] - vm[4 * i + 1];
      b.vz[cnt] = vm[4 * j + 2] - vm[4 * i + 2];
      b.oix[cnt] = wi[4 * i], b.oiy[cnt] = wi[4 * i + 1], b.oiz[cnt] = wi[4 * i + 2];
      b.ojx[cnt] = wi[4 * j], b.ojy[cnt] = wi[4 * j + 1], b.ojz[cnt] = wi[4 * j + 2];
      b.ys[cnt] = c->ystar, b.gs[cnt] = c->gstar, b.mu[cnt] = c->mu, b.dmp[cnt] = c->damp;
      b.s0[cnt] = h[0], b.s1[cnt] = h[1], b.s2[cnt] = h[2];
      if (++cnt == DEM_BATCH) {
        batch_flush(&b, cnt, paper, dt, ft, buf, i0, span, hist);
        cnt = 0;
      }
    }
    if ((nw || m->profile.n) && !fz[i]) wall_forces(s, m, w, nw, i, ft + 8 * (size_t)i);
  }
  if (cnt) batch_flush(&b, cnt, paper, dt, ft, buf, i0, span, hist);
}

static void forces_now(tm_dem_system *s, const tm_dem_model *m) {
  wall_now w[TM_DEM_WALLS_NOW];
  int nw = walls_at(m, m->angle, w);
  int n = s->na, T = s->nthreads;
  if (T == 1 || n < 2000) {
    memset(s->ft, 0, 64 * (size_t)n);
    double *dummy = s->ft; /* every partner is in range */
    forces_range(s, m, w, nw, 0, n, dummy);
    return;
  }
#pragma omp parallel num_threads(T)
  {
    int t = omp_get_thread_num(), nt = omp_get_num_threads();
    if (nt == T) {
      int i0 = (int)((long)n * t / T), i1 = (int)((long)n * (t + 1) / T);
      memset(s->ft + 8 * (size_t)i0, 0, 64 * (size_t)(i1 - i0));
      double *buf = s->fbuf[t];
      if (s->span_hi[t] >= s->span_lo[t])
        memset(buf + 8 * (size_t)s->span_lo[t], 0,
               64 * (size_t)(s->span_hi[t] - s->span_lo[t] + 1));
#pragma omp barrier
      forces_range(s, m, w, nw, i0, i1, buf);
#pragma omp barrier
      for (int u = 0; u < T; u++) {
        if (u == t || s->span_hi[u] < s->span_lo[u]) continue;
        int a = s->span_lo[u] > i0 ? s->span_lo[u] : i0;
        int b = s->span_hi[u] + 1 < i1 ? s->span_hi[u] + 1 : i1;
        const double *src = s->fbuf[u];
        for (int i = a; i < b; i++)
          for (int q = 0; q < 6; q++) s->ft[8 * (size_t)i + q] += src[8 * (size_t)i + q];
      }
    } else if (t == 0) {
      /* fewer threads than planned (nested or limited): do it serially */
      memset(s->ft, 0, 64 * (size_t)n);
      forces_range(s, m, w, nw, 0, n, s->ft);
    }
  }
}

tm_status tm_dem_forces(tm_dem_system *s, const tm_dem_model *m) {
  if (s->need_rebuild) {
    tm_status st = tm_dem_rebuild(s, m);
    if (st != TM_OK) return st;
  }
  forces_now(s, m);
  return TM_OK;
}

/* Kick-drift over particles [i0, i1): v += k (F/m + g), w += k T/I,
 * x += dt v for mobile particles (k = dt/2 on the first step of a call, dt
 * afterwards: the closing half kick of one step fused with the opening one of
 * the next); frozen ones turn with the container. Returns flags: 1 moved
 * beyond skin/2, 2 too fast (or NaN), 4 outside the grid box; *worst gets
 * the offender. */
static int kick_drift(tm_dem_system *s, const tm_dem_model *m, double k, int i0,
                      int i1, double *vmax2_out, int *worst) {
  double *restrict xr = s->xr, *restrict vm = s->vm, *restrict wi = s->wi;
  const double *restrict ft = s->ft, *restrict x0 = s->x0;
  const uint8_t *restrict fz = s->frozen;
  const double dt = m->dt, gx = m->gravity[0], gy = m->gravity[1], gz = m->gravity[2];
  const double lim2 = 0.25 * m->skin * m->skin;
  const double vb2 = m->v_bound > 0 ? m->v_bound * m->v_bound : INFINITY;
  const double om = m->omega, ca = cos(om * dt), sa = sin(om * dt);
  const double margin = s->cell_size > 0 ? s->cell_size : 0;
  const double lo0 = m->lo[0] - margin, lo1 = m->lo[1] - margin, lo2 = m->lo[2] - margin;
  const double hi0 = m->hi[0] + margin, hi1 = m->hi[1] + margin, hi2 = m->hi[2] + margin;
  int flags = 0, bad = -1;
  double vmax2 = 0;
  for (int i = i0; i < i1; i++) {
    double *p = xr + 4 * i, *v = vm + 4 * i, *w = wi + 4 * i;
    const double *F = ft + 8 * (size_t)i;
    if (fz[i]) {
      double x = ca * p[0] - sa * p[1], y = sa * p[0] + ca * p[1];
      p[0] = x, p[1] = y;
      v[0] = -om * y, v[1] = om * x, v[2] = 0;
      w[0] = w[1] = 0, w[2] = om;
    } else {
      double im = v[3], ii = w[3];
      v[0] += k * (F[0] * im + gx);
      v[1] += k * (F[1] * im + gy);
      v[2] += k * (F[2] * im + gz);
      w[0] += k * F[3] * ii;
      w[1] += k * F[4] * ii;
      w[2] += k * F[5] * ii;
      p[0] += dt * v[0];
      p[1] += dt * v[1];
      p[2] += dt * v[2];
    }
    double ex = p[0] - x0[3 * i], ey = p[1] - x0[3 * i + 1], ez = p[2] - x0[3 * i + 2];
    if (ex * ex + ey * ey + ez * ez > lim2) flags |= 1;
    double v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if (v2 > vmax2) vmax2 = v2;
    if (!(v2 <= vb2)) { /* also catches NaN */
      flags |= 2;
      bad = i;
    }
    if (p[0] < lo0 || p[0] > hi0 || p[1] < lo1 || p[1] > hi1 || p[2] < lo2 || p[2] > hi2) {
      flags |= 4;
      bad = i;
    }
  }
  *vmax2_out = vmax2;
  *worst = bad;
  return flags;
}

/* The closing half kick of the last step of a call, over [i0, i1). */
static void half_kick(tm_dem_system *s, const tm_dem_model *m, int i0, int i1) {
  double *restrict vm = s->vm, *restrict wi = s->wi;
  const double *restrict ft = s->ft;
  const uint8_t *restrict fz = s->frozen;
  const double h = 0.5 * m->dt, gx = m->gravity[0], gy = m->gravity[1], gz = m->gravity[2];
  for (int i = i0; i < i1; i++) {
    if (fz[i]) continue;
    double *v = vm + 4 * i, *w = wi + 4 * i;
    const double *F = ft + 8 * (size_t)i;
    double im = v[3], ii = w[3];
    v[0] += h * (F[0] * im + gx);
    v[1] += h * (F[1] * im + gy);
    v[2] += h * (F[2] * im + gz);
    w[0] += h * F[3] * ii;
    w[1] += h * F[4] * ii;
    w[2] += h * F[5] * ii;
  }
}

static void explain(const tm_dem_system *s, const tm_dem_model *m, int flags,
                    double vmax2, int bad, char *why, size_t why_len) {
  if (flags & 2) {
    snprintf(why, why_len,
             "kinetic energy grew without input at t = %.6g s (step %ld): a "
             "particle reached %.3g m/s, above the physical bound %.3g m/s "
             "for this scene; the time step %.3g s is too large for these "
             "materials (use dem.dt \"auto\" or a smaller dem.dt_fraction)",
             s->time, s->steps, sqrt(vmax2), m->v_bound, m->dt);
  } else {
    const double *p = s->xr + 4 * (bad >= 0 ? bad : 0);
    snprintf(why, why_len,
             "particle %d left the container at t = %.6g s (position %.4g, "
             "%.4g, %.4g m): the contacts are too soft for this step or the "
             "time step is too large",
             s->tag[bad >= 0 ? bad : 0], s->time, p[0], p[1], p[2]);
  }
}

/* One thread: the plain loop. */
static tm_status run_serial(tm_dem_system *s, tm_dem_model *m, long nsteps,
                            char *why, size_t why_len) {
  const double turn = m->omega * m->dt;
  for (long step = 0; step < nsteps; step++) {
    double vmax2;
    int bad;
    int flags = kick_drift(s, m, step == 0 ? 0.5 * m->dt : m->dt, 0, s->na, &vmax2, &bad);
    m->angle += turn;
    s->passive_turn += turn;
    s->fz_angle += turn;
    s->turn_left -= fabs(turn);
    if (s->turn_left < 0) flags |= 1;
    s->time += m->dt;
    s->steps++;
    if (flags & 6) {
      explain(s, m, flags, vmax2, bad, why, why_len);
      return TM_EUNSTABLE;
    }
    if (flags & 1) {
      tm_status st = tm_dem_rebuild(s, m);
      if (st != TM_OK) {
        snprintf(why, why_len, "out of memory rebuilding the neighbour list");
        return st;
      }
    }
    s->work += s->na; /* the force loop's particles */
    wall_now w[TM_DEM_WALLS_NOW];
    int nw = walls_at(m, m->angle, w);
    memset(s->ft, 0, 64 * (size_t)s->na);
    forces_range(s, m, w, nw, 0, s->na, s->ft);
    if (s->hook && s->hook(s->hook_user, s, m, s->steps)) break;
  }
  half_kick(s, m, 0, s->na);
  return TM_OK;
}

#define DEM_MAX_THREADS 256

/* Several threads: one parallel region for all the steps of the call, two
 * barriers a step (dem_barrier: an adaptive bounded spin, then sleep). Thread
 * t owns particles [n t/T, n (t+1)/T): it kicks and drifts them, zeroes and
 * accumulates their forces (foreign partners go to its buffer), and after the
 * pair-loop barrier adds the other threads' buffers over its range; the next
 * step's first barrier orders that before the buffers are cleared again. */
static tm_status run_parallel(tm_dem_system *s, tm_dem_model *m, long nsteps,
                              char *why, size_t why_len) {
  const int T = s->nthreads;
  const double turn = m->omega * m->dt;
  long work = 0;
  int tflags[DEM_MAX_THREADS], tbad[DEM_MAX_THREADS];
  double tvmax[DEM_MAX_THREADS];
  const double angle0 = m->angle, time0 = s->time;
  const long steps0 = s->steps;
  long done = 0;
  int fl_end = 0, fewer = 0, hook_stop = 0;
  tm_status rst = TM_OK;
  dem_barrier bar;
  dem_barrier_init(&bar, T, s->barrier_spin_ns);
#pragma omp parallel num_threads(T)
  {
    int t = omp_get_thread_num();
    if (omp_get_num_threads() != T) {
#pragma omp single
      fewer = 1;
    } else {
      /* the active prefix can change at a rebuild (frozen ones come into
       * reach): the ranges follow it */
      int n = s->na;
      int i0 = (int)((long)n * t / T), i1 = (int)((long)n * (t + 1) / T);
      long step;
      int fl = 0;
      int stop = 0;
      for (step = 0; step < nsteps && !stop; step++) {
        tflags[t] = kick_drift(s, m, step == 0 ? 0.5 * m->dt : m->dt, i0, i1, &tvmax[t], &tbad[t]);
        if (t == 0) {
          /* the passive frozen ones turn with the container unseen (a
           * rebuild in this call brings them up to date) */
          s->passive_turn += turn;
          s->fz_angle += turn;
          s->turn_left -= fabs(turn);
          if (s->turn_left < 0) tflags[0] |= 1;
        }
        dem_barrier_wait(&bar);
        fl = 0;
        for (int u = 0; u < T; u++) fl |= tflags[u];
        if (fl & 6) break;
        if (fl & 1) {
          /* every thread of this region takes part in the rebuild's
           * passes; the status is the same on all of them */
          tm_status r = tm_dem_rebuild_team(s, m);
          if (r != TM_OK) {
            if (t == 0) rst = r;
            break;
          }
          n = s->na;
          i0 = (int)((long)n * t / T), i1 = (int)((long)n * (t + 1) / T);
        }
        if (t == 0) work += n;
        wall_now w[TM_DEM_WALLS_NOW];
        int nw = walls_at(m, angle0 + (step + 1) * m->omega * m->dt, w);
        memset(s->ft + 8 * (size_t)i0, 0, 64 * (size_t)(i1 - i0));
        double *buf = s->fbuf[t];
        if (s->span_hi[t] >= s->span_lo[t])
          memset(buf + 8 * (size_t)s->span_lo[t], 0,
                 64 * (size_t)(s->span_hi[t] - s->span_lo[t] + 1));
        forces_range(s, m, w, nw, i0, i1, buf);
        dem_barrier_wait(&bar);
        for (int u = 0; u < T; u++) {
          if (u == t || s->span_hi[u] < s->span_lo[u]) continue;
          int a = s->span_lo[u] > i0 ? s->span_lo[u] : i0;
          int b = s->span_hi[u] + 1 < i1 ? s->span_hi[u] + 1 : i1;
          const double *src = s->fbuf[u];
          double *dst = s->ft;
          for (int i = a; i < b; i++)
            for (int q = 0; q < 6; q++) dst[8 * (size_t)i + q] += src[8 * (size_t)i + q];
        }
        if (s->hook) {
          /* forces complete on every range: the hook runs alone, then the
           * team reads its verdict */
          dem_barrier_wait(&bar);
          if (t == 0) {
            /* the caller's view of the counters as of this step */
            s->steps = steps0 + step + 1;
            m->angle = angle0 + (step + 1) * m->omega * m->dt;
            hook_stop = s->hook(s->hook_user, s, m, s->steps);
          }
          dem_barrier_wait(&bar);
          stop = hook_stop;
        }
      }
      if (step == nsteps || stop) half_kick(s, m, i0, i1);
      if (t == 0) {
        done = stop ? step : step < nsteps ? step + 1 : nsteps;
        fl_end = step < nsteps && !stop ? fl : 0;
      }
    }
  }
  if (fewer) return run_serial(s, m, nsteps, why, why_len);
  m->angle = angle0 + done * m->omega * m->dt;
  s->time = time0 + done * m->dt;
  s->steps = steps0 + done;
  s->team_steps += done;
  s->work += work;
  s->barrier_spin_ns = atomic_load(&bar.spin_ns);
  if (rst != TM_OK) {
    snprintf(why, why_len, "out of memory rebuilding the neighbour list");
    return rst;
  }
  if (fl_end & 6) {
    double vmax2 = 0;
    int bad = -1;
    for (int u = 0; u < T; u++) {
      if (tvmax[u] > vmax2) vmax2 = tvmax[u];
      if (tbad[u] > bad) bad = tbad[u];
    }
    explain(s, m, fl_end, vmax2, bad, why, why_len);
    return TM_EUNSTABLE;
  }
  return TM_OK;
}

tm_status tm_dem_run(tm_dem_system *s, tm_dem_model *m, long nsteps,
                     char *why, size_t why_len) {
  if (s->need_rebuild) {
    tm_status st = tm_dem_forces(s, m);
    if (st != TM_OK) return st;
  }
  if (nsteps <= 0) return TM_OK;
  if (s->passive_turn != 0 && s->omega_last != m->omega) dem_sync(s);
  s->omega_last = m->omega;
  if (s->nthreads > 1 && s->nthreads <= DEM_MAX_THREADS && s->na >= 2000)
    return run_parallel(s, m, nsteps, why, why_len);
  return run_serial(s, m, nsteps, why, why_len);
}

void tm_dem_set_frozen(tm_dem_system *s, int i, int frozen) {
  if (i < 0 || i >= s->n) return;
  frozen = frozen ? 1 : 0;
  if (s->frozen[i] == frozen) return;
  if (i >= s->na) dem_sync(s);
  s->frozen[i] = (uint8_t)frozen;
  s->vm[4 * i + 3] = frozen ? 0 : 1.0 / s->mass[i];
  s->nfrozen += frozen ? 1 : -1;
  if (frozen && s->fg_valid) {
    if (s->fg_npending < s->cap) s->fg_pending[s->fg_npending++] = s->tag[i];
    else s->fg_valid = 0; /* rebin them all at the next rebuild */
  }
  if (!frozen && i >= s->na) s->join_scan = 1;
  s->need_rebuild = 1;
}

void tm_dem_energy(const tm_dem_system *s, const tm_dem_model *m, double *ke,
                   double *pe_grav, double *pe_elastic) {
  double k = 0, g = 0, e = 0;
  dem_sync((tm_dem_system *)s);
  for (int i = 0; i < s->n; i++) {
    const double *v = s->vm + 4 * i, *w = s->wi + 4 * i, *p = s->xr + 4 * i;
    double mass = s->mass[i];
    double inertia = 1.0 / w[3];
    k += 0.5 * mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
         0.5 * inertia * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    g -= mass * (m->gravity[0] * p[0] + m->gravity[1] * p[1] +
                 m->gravity[2] * p[2]);
    for (int q = s->nb_start[i]; s->nb_j && i < s->na && q < s->nb_start[i + 1]; q++) {
      int j = s->nb_j[q];
      const double *pj = s->xr + 4 * j;
      double dx = pj[0] - p[0], dy = pj[1] - p[1], dz = pj[2] - p[2];
      double rs = p[3] + pj[3];
      double d = sqrt(dx * dx + dy * dy + dz * dz);
      if (d >= rs) continue;
      double a = rs - d, rstar = p[3] * pj[3] / rs;
      const tm_dem_contact_coef *c = &m->pair[s->species[i]][s->species[j]];
      e += (8.0 / 15.0) * c->ystar * sqrt(rstar) * a * a * sqrt(a);
      const double *h = s->nb_s + 3 * (size_t)q;
      double kt = 8 * c->gstar * sqrt(rstar * a);
      e += 0.5 * kt * (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    }
  }
  /* walls */
  wall_now w[TM_DEM_WALLS_NOW];
  int nw = walls_at(m, m->angle, w);
  for (int i = 0; i < s->n; i++) {
    const double *p = s->xr + 4 * i;
    for (int q = 0; q < nw; q++) {
      double dist = w[q].kind == TM_DEM_WALL_PLANE
                        ? w[q].n[0] * p[0] + w[q].n[1] * p[1] + w[q].n[2] * p[2] - w[q].d
                        : w[q].radius - sqrt(p[0] * p[0] + p[1] * p[1]);
      if (dist >= p[3]) continue;
      double a = p[3] - dist;
      const tm_dem_contact_coef *c = &m->wall[s->species[i]];
      e += (8.0 / 15.0) * c->ystar * sqrt(p[3]) * a * a * sqrt(a);
    }
    if (m->profile.n >= 3 && !s->frozen[i]) {
      double c = w[TM_DEM_MAX_WALLS].n[0], sn = w[TM_DEM_MAX_WALLS].n[1];
      profile_hit hit[TM_DEM_WALL_SLOTS + 2];
      int nh = profile_hits(&m->profile, c * p[0] + sn * p[1], -sn * p[0] + c * p[1], p[3], hit,
                            TM_DEM_WALL_SLOTS + 2);
      for (int h = 0; h < nh; h++) {
        double a = p[3] - hit[h].dist;
        const tm_dem_contact_coef *cc = &m->wall[s->species[i]];
        e += (8.0 / 15.0) * cc->ystar * sqrt(p[3]) * a * a * sqrt(a);
      }
    }
  }
  if (ke) *ke = k;
  if (pe_grav) *pe_grav = g;
  if (pe_elastic) *pe_elastic = e;
}
