/* The drum3d engine (MODEL.md §2): a 3-D tumbler cut into slices along its
 * axis, each slice avalanching with its own 2-D wedge (shared geometry),
 * particles re-placed at random in the lower wedge and stepped along the axis
 * by a Gaussian, optional wobbling avalanches along the axis. One step() plans
 * a batch of avalanches (their geometry never depends on the particles) and
 * applies it block by block; results are byte-identical at any thread count
 * for one seed (one GSL generator per fixed block of particles). */
#include <gsl/gsl_randist.h>
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "ckpt_buf.h"
#include "d3_engine.h"
#include "tumbler/json.h"

/* ---- seeding --------------------------------------------------------------
 */

static unsigned long mix64(unsigned long long x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  x ^= x >> 31;
  return (unsigned long)(x & 0xffffffffUL) | 1UL; /* never 0 (GSL's default) */
}

/* ---- geometry of the container --------------------------------------------
 */

static bool build_sections(d3_state *st) {
  const d3_cfg *c = &st->cfg;
  for (int s = 0; s < st->ns; s++) {
    double zm = (s + 0.5) * st->dz, r;
    bool ok;
    switch (c->shape) {
    case D3_CONE: {
      double u = fabs(2 * zm / c->L - 1); /* 0 at the middle, 1 at the ends */
      r = c->radius - (c->radius - c->end_radius) * u;
      ok = d3_section_circle(&st->sec[s], fmax(r, 1e-6 * c->radius));
      break;
    }
    case D3_SPHERE: {
      double q = zm - c->radius;
      r = sqrt(fmax(c->radius * c->radius - q * q, 0));
      ok = d3_section_circle(&st->sec[s], fmax(r, 1e-6 * c->radius));
      break;
    }
    case D3_VEE: {
      double q = zm - c->radius;
      double w = 2 * sqrt(fmax(c->radius * c->radius - q * q, 0));
      ok = d3_section_vee(&st->sec[s], fmax(w, 1e-6 * c->radius), c->length,
                          0.5 * c->angle);
      break;
    }
    case D3_PRISM:
      ok = d3_section_polygon(&st->sec[s], c->sides, c->radius);
      break;
    default:
      ok = d3_section_circle(&st->sec[s], c->radius);
    }
    if (!ok)
      return false;
    st->same_prev[s] =
        s > 0 && memcmp(&st->sec[s], &st->sec[s - 1], sizeof st->sec[s]) == 0;
    if (st->vjoin && !d3_section_join(&st->sec[s], st->vjoin + 2 * s))
      return false;
  }
  st->rmax = 0;
  for (int s = 0; s < st->ns; s++) {
    const d3_section *q = &st->sec[s];
    double xs[2] = {q->xmin, q->xmax}, ys[2] = {q->ymin, q->ymax};
    for (int i = 0; i < 2; i++)
      for (int j = 0; j < 2; j++)
        st->rmax = fmax(st->rmax, hypot(xs[i], ys[j]));
  }
  return true;
}

static void vee_fill(d3_state *st);

/* Bed areas below the horizontal plane y = h in every slice (at rest). */
static double fill_plane(d3_state *st, double h, double *a) {
  double v = 0;
  for (int s = 0; s < st->ns; s++) {
    a[s] = d3_section_area_below(&st->sec[s], M_PI / 2, h);
    v += a[s];
  }
  return v;
}

/* Fill by level: the horizontal plane at that height fraction of the whole
 * container (at rest) cuts every slice; by mass fraction: the plane holding
 * that fraction of the (sliced) container volume, found by bisection. */
static void set_fill(d3_state *st) {
  /* The container's true height (its widest section), not the sliced one. */
  d3_section widest;
  bool ok = st->cfg.shape == D3_VEE
                ? d3_section_vee(&widest, 2 * st->cfg.radius, st->cfg.length,
                                 0.5 * st->cfg.angle)
            : st->cfg.shape == D3_PRISM
                ? d3_section_polygon(&widest, st->cfg.sides, st->cfg.radius)
                : d3_section_circle(&widest, st->cfg.radius);
  double ymin = ok ? widest.ymin : INFINITY,
         ymax = ok ? widest.ymax : -INFINITY;
  double vol = 0;
  for (int s = 0; s < st->ns; s++) {
    ymin = fmin(ymin, st->sec[s].ymin);
    ymax = fmax(ymax, st->sec[s].ymax);
    vol += st->sec[s].area;
  }
  double h;
  if (st->cfg.by_level) {
    h = ymin + st->cfg.level * (ymax - ymin);
  } else {
    double lo = ymin, hi = ymax, target = st->cfg.mass_fraction * vol;
    for (int it = 0; it < 200 && hi - lo > 1e-15 * (ymax - ymin); it++) {
      double mid = 0.5 * (lo + hi);
      if (fill_plane(st, mid, st->a_ref) < target)
        lo = mid;
      else
        hi = mid;
    }
    h = 0.5 * (lo + hi);
  }
  double v = fill_plane(st, h, st->a_ref);
  st->level = (h - ymin) / (ymax - ymin);
  st->mass_fraction = v / vol;
  for (int s = 0; s < st->ns; s++) {
    st->a_bed[s] = st->a_ref[s];
    st->c[s] = d3_section_cut(&st->sec[s], M_PI / 2, st->a_ref[s]);
  }
  if (st->vm)
    vee_fill(st);
}

/* ---- wedges -----------------------------------------------------------------
 */

/* New offsets, upper-wedge areas and lower wedges of every slice for an
 * avalanche from the surface at st->phi to the one at phi2 (written to
 * c_new, w, reg; ns each). Returns the wedge fraction of the bed. */
static double wedges(d3_state *st, double phi2, double *c_new, double *w,
                     d3_region *reg) {
  tm_vec2 n1 = {cos(st->phi), sin(st->phi)}, n2 = {cos(phi2), sin(phi2)};
  double wsum = 0, asum = 0;
  for (int s = 0; s < st->ns; s++) {
    if (st->same_prev[s] && st->a_bed[s] == st->a_bed[s - 1] &&
        st->c[s] == st->c[s - 1]) {
      c_new[s] = c_new[s - 1];
      w[s] = w[s - 1];
      reg[s] = reg[s - 1];
    } else if (st->a_bed[s] <= 0) {
      c_new[s] = d3_section_cut(&st->sec[s], phi2, 0);
      w[s] = 0;
      memset(&reg[s], 0, sizeof reg[s]);
    } else {
      c_new[s] = d3_section_cut(&st->sec[s], phi2, st->a_bed[s]);
      d3_region up;
      d3_region_build(&up, &st->sec[s], n1, st->c[s], n2, c_new[s]);
      w[s] = up.area;
      d3_region_build(&reg[s], &st->sec[s], n2, c_new[s], n1, st->c[s]);
    }
    wsum += w[s];
    asum += st->a_bed[s];
  }
  return asum > 0 ? wsum / asum : 0;
}

/* ---- V-blender: a pile per leg --------------------------------------------
 * The pool rule (issue #10). Along the surface normal n the junction segment
 * of a slice has a lowest point s_min; a surface above it joins the legs into
 * one pool with one surface (the first-order model), a surface below it
 * leaves each leg its own pile, each with its own surface at the same angle.
 * While separate, a pile keeps its area through an avalanche; a pile that
 * would rise above s_min spills the excess over the junction into the other
 * leg; and when the two together reach s_min they merge. Each slice's area is
 * kept exactly in every case: the second leg's area is the total less the
 * first's. */

static double vee_smin(const d3_state *st, int s, tm_vec2 n) {
  const tm_vec2 *j = &st->vjoin[2 * s];
  return fmin(n.x * j[0].x + n.y * j[0].y, n.x * j[1].x + n.y * j[1].y);
}

/* Piles of slice s at normal angle phi holding `total` with leg areas m_in
 * before the turn: writes the new leg areas m and offsets c; returns bit 0
 * set if the legs hold separate piles, bit 1 if a pile spilled. */
static int vee_pools(const d3_state *st, int s, double phi, double total,
                     const double m_in[2], double m[2], double c[2]) {
  const d3_section *q = &st->sec[s];
  double smin = vee_smin(st, s, (tm_vec2){cos(phi), sin(phi)});
  double a0 = d3_part_area_below(q, 0, phi, smin),
         a1 = d3_part_area_below(q, 1, phi, smin);
  int f = 0;
  if (total >= a0 + a1) {
    double cc = d3_section_cut(q, phi, total);
    c[0] = c[1] = cc;
    m[0] = fmin(d3_part_area_below(q, 0, phi, cc), total);
    m[1] = total - m[0];
    return f;
  }
  f = 1;
  m[0] = fmin(fmax(m_in[0], 0), total);
  m[1] = total - m[0];
  if (m[0] > a0) {
    m[0] = a0;
    m[1] = total - a0;
    f |= 2;
  } else if (m[1] > a1) {
    m[1] = a1;
    m[0] = total - a1;
    f |= 2;
  }
  for (int k = 0; k < 2; k++)
    c[k] = d3_part_cut(q, k, phi, m[k]);
  return f;
}

/* The legs' areas, offsets and separation at rest under the fill plane. */
static void vee_fill(d3_state *st) {
  for (int s = 0; s < st->ns; s++) {
    double m_in[2] = {d3_part_area_below(&st->sec[s], 0, M_PI / 2, st->c[s]), 0};
    int f = vee_pools(st, s, M_PI / 2, st->a_bed[s], m_in, st->vm + 2 * s,
                      st->vc + 2 * s);
    st->vsplit[s] = f & 1;
  }
}

/* Plans a rotational avalanche of the V-blender from st->phi to phi2 into
 * pl (ns), the new leg areas and offsets into st->vtmp (2ns each); commits
 * nothing. Returns the wedge fraction of the bed. */
static double vee_plan_rotational(d3_state *st, double phi2, d3_vee_plan *pl) {
  const int ns = st->ns;
  tm_vec2 n1 = {cos(st->phi), sin(st->phi)}, n2 = {cos(phi2), sin(phi2)};
  double *mn = st->vtmp, *cn = st->vtmp + 2 * ns, wsum = 0, asum = 0;
  for (int s = 0; s < ns; s++) {
    d3_vee_plan *q = &pl[s];
    const d3_section *sec = &st->sec[s];
    const double *c = st->vc + 2 * s;
    memset(q, 0, sizeof *q);
    if (!(st->a_bed[s] > 0)) {
      for (int k = 0; k < 2; k++) {
        mn[2 * s + k] = 0;
        q->c[k] = cn[2 * s + k] = d3_part_cut(sec, k, phi2, 0);
      }
      q->split = st->vsplit[s];
      continue;
    }
    int f = vee_pools(st, s, phi2, st->a_bed[s], st->vm + 2 * s, mn + 2 * s,
                      cn + 2 * s);
    q->split = f & 1;
    q->spill = (f & 2) != 0;
    /* Flow over the junction whenever the legs are one pool before or after,
     * or a pile spills: then the map is the slice's, as in one pool. */
    q->across = !st->vsplit[s] || !q->split || q->spill;
    for (int k = 0; k < 2; k++) {
      d3_region up;
      q->c[k] = cn[2 * s + k];
      d3_region_build_part(&up, sec, k, n1, c[k], n2, q->c[k]);
      q->w[k] = up.area;
      d3_region_build_part(&q->gain[k], sec, k, n2, q->c[k], n1, c[k]);
      wsum += q->w[k];
    }
    asum += st->a_bed[s];
  }
  return asum > 0 ? wsum / asum : 0;
}

static void vee_commit_rotational(d3_state *st, const d3_vee_plan *pl) {
  const int ns = st->ns;
  memcpy(st->vm, st->vtmp, 2 * (size_t)ns * sizeof *st->vm);
  memcpy(st->vc, st->vtmp + 2 * ns, 2 * (size_t)ns * sizeof *st->vc);
  for (int s = 0; s < ns; s++) {
    st->vsplit[s] = (uint8_t)pl[s].split;
    st->c[s] = fmax(st->vc[2 * s], st->vc[2 * s + 1]);
    st->w_sum[s] += pl[s].w[0] + pl[s].w[1];
    if (st->a_bed[s] > 0) {
      st->vee_slice_events++;
      st->vee_split_events += pl[s].split && st->vm[2 * s] > 0 && st->vm[2 * s + 1] > 0;
      st->vee_spills += pl[s].spill;
    }
  }
}

/* The offset h of a tilted surface c_ref[s] + zoff(s) tilt + h whose bed
 * (leg k of a V-blender, or the whole section when k < 0) holds vol, by
 * bisection (every wobble). */
static double tilt_level(const d3_state *st, int k, const double *cref,
                             double tilt, double vol) {
  double span = 4 * st->rmax + fabs(tilt) * st->L, lo = -span, hi = span;
  for (int it = 0; it < 200 && hi - lo > 1e-14 * span; it++) {
    double h = 0.5 * (lo + hi), v = 0;
    for (int s = 0; s < st->ns; s++) {
      if (!(st->a_ref[s] > 0))
        continue;
      double c = cref[s] + ((s + 0.5) * st->dz - 0.5 * st->L) * tilt + h;
      v += k < 0 ? d3_section_area_below(&st->sec[s], st->phi, c)
                 : d3_part_area_below(&st->sec[s], k, st->phi, c);
    }
    if (v < vol)
      lo = h;
    else
      hi = h;
  }
  return 0.5 * (lo + hi);
}

/* Plans wobbling avalanche k of the V-blender to the axial slope tilt. The
 * bed is one 3-D pool if any slice joins its legs: then the tilted surface is
 * the whole section's, as for the other containers. Otherwise each leg's pile
 * is its own pool along its arm: it tilts about its share of the untilted
 * fill and keeps its volume, and no particle changes leg. */
static void vee_plan_wobble(d3_state *st, int k, double tilt) {
  const int ns = st->ns;
  d3_vee_plan *pl = st->ev_vee + (size_t)k * ns;
  tm_vec2 n = {cos(st->phi), sin(st->phi)};
  double *tg = st->vtmp, *cref = st->vtmp + 2 * ns;
  bool one = false;
  double vol = 0;
  for (int s = 0; s < ns; s++) {
    one = one || (st->a_ref[s] > 0 && !st->vsplit[s]);
    vol += st->a_bed[s];
  }
  if (one) {
    for (int s = 0; s < ns; s++)
      cref[s] = d3_section_cut(&st->sec[s], st->phi, st->a_ref[s]);
    double h = tilt_level(st, -1, cref, tilt, vol);
    for (int s = 0; s < ns; s++)
      tg[2 * s] = tg[2 * s + 1] =
          cref[s] + ((s + 0.5) * st->dz - 0.5 * st->L) * tilt + h;
  } else {
    for (int g = 0; g < 2; g++) {
      double vg = 0;
      for (int s = 0; s < ns; s++)
        vg += st->vm[2 * s + g];
      double *cr = cref + (size_t)g * ns;
      for (int s = 0; s < ns; s++)
        cr[s] = st->a_ref[s] > 0
                    ? d3_part_cut(&st->sec[s], g, st->phi,
                                  vol > 0 ? st->a_ref[s] * vg / vol : 0)
                    : 0;
      double h = tilt_level(st, g, cr, tilt, vg);
      for (int s = 0; s < ns; s++)
        tg[2 * s + g] = cr[s] + ((s + 0.5) * st->dz - 0.5 * st->L) * tilt + h;
    }
  }
  double cum = 0, cumk[2] = {0, 0};
  for (int s = 0; s < ns; s++) {
    d3_vee_plan *q = &pl[s];
    memset(q, 0, sizeof *q);
    for (int g = 0; g < 2; g++) {
      double cold = st->vc[2 * s + g];
      q->c[g] = INFINITY;
      if (st->a_ref[s] > 0) {
        double t = tg[2 * s + g];
        if (t > cold)
          d3_region_build_part(&q->gain[g], &st->sec[s], g, n, t, n, cold);
        if (t < cold)
          q->c[g] = t;
      }
      cum += q->gain[g].area;
      cumk[g] += q->gain[g].area;
      q->w[g] = one ? cum : cumk[g];
    }
  }
  for (int s = 0; s < ns; s++) {
    if (!(st->a_ref[s] > 0))
      continue;
    const d3_section *sec = &st->sec[s];
    double *m = st->vm + 2 * s, *c = st->vc + 2 * s;
    c[0] = tg[2 * s];
    c[1] = tg[2 * s + 1];
    if (one) {
      st->a_bed[s] = d3_section_area_below(sec, st->phi, c[0]);
      m[0] = fmin(d3_part_area_below(sec, 0, st->phi, c[0]), st->a_bed[s]);
      m[1] = st->a_bed[s] - m[0];
      st->vsplit[s] = !(c[0] > vee_smin(st, s, n));
    } else {
      m[0] = d3_part_area_below(sec, 0, st->phi, c[0]);
      m[1] = d3_part_area_below(sec, 1, st->phi, c[1]);
      st->a_bed[s] = m[0] + m[1];
    }
    st->c[s] = fmax(c[0], c[1]);
  }
  st->ev_kind[k] = one ? 1 : 2;
  st->vee_leg_wobbles += !one;
  st->ev_n[k] = n;
}

static double draw_delta(d3_state *st) {
  double d = st->delta;
  if (st->cfg.delta_spread > 0) {
    double sd = st->cfg.delta_spread * M_PI / 180;
    /* Truncated normal: an avalanche always turns the surface forward and
     * never past the dynamic angle. */
    for (int k = 0; k < 1000; k++) {
      d = st->delta + sd * gsl_ran_gaussian_ziggurat(st->grng, 1.0);
      if (d > 0.05 * st->delta && d < st->cfg.theta_d * M_PI / 180)
        break;
      d = st->delta;
    }
  }
  return d;
}

/* ---- particles ------------------------------------------------------------
 */

/* Threads for a particle loop: at least four blocks (~65k particles, ~0.7 ms
 * of work per avalanche) a thread, since every avalanche ends in a barrier
 * that costs more than it saves on a busy machine. The result does not
 * depend on it (one generator per block). */
static int team(const d3_state *st) {
  int t = omp_get_max_threads(), k = (int)(st->nb / 4);
  if (k < 1)
    k = 1;
  return t < k ? t : k;
}

/* Sums event k's accumulators over the blocks, in block order. */
static void acc_reduce(d3_state *st, int k) {
  for (size_t b = 0; b < st->nb; b++) {
    d3_acc *a = &st->acc[b * (size_t)st->batch + k];
    st->msum += a->dsum;
    st->msum2 += a->dsum2;
    st->asum += a->dall;
    st->moves += a->moves;
    st->fails += a->fails;
    memset(a, 0, sizeof *a);
  }
}

static bool place_particles(d3_state *st) {
  int ns = st->ns;
  double vol = 0;
  for (int s = 0; s < ns; s++)
    vol += st->a_ref[s];
  if (!(vol > 0))
    return false;
  /* Exact counts per slice in proportion to the bed (largest remainder). */
  long *cnt = calloc((size_t)ns + 1, sizeof *cnt);
  double *rem = malloc((size_t)ns * sizeof *rem);
  if (!cnt || !rem) {
    free(cnt);
    free(rem);
    return false;
  }
  long given = 0;
  for (int s = 0; s < ns; s++) {
    double q = (double)st->n * st->a_ref[s] / vol;
    cnt[s] = (long)floor(q);
    rem[s] = q - cnt[s];
    given += cnt[s];
  }
  while (given < (long)st->n) {
    int best = 0;
    for (int s = 1; s < ns; s++)
      if (rem[s] > rem[best])
        best = s;
    cnt[best]++;
    rem[best] = -1;
    given++;
  }
  free(rem);
  /* cnt -> starting index of every slice. */
  long acc = 0;
  for (int s = 0; s <= ns; s++) {
    long k = s < ns ? cnt[s] : 0;
    cnt[s] = acc;
    acc += k;
  }
  double *half = malloc((size_t)ns * sizeof *half);
  if (!half) {
    free(cnt);
    return false;
  }
  tm_vec2 up = {0, 1};
  for (int s = 0; s < ns; s++) {
    half[s] = d3_section_cut(&st->sec[s], M_PI / 2, 0.5 * st->a_ref[s]);
    /* The bed of every slice at rest, as a sampling region (scratch). */
    d3_region_build(&st->reg[s], &st->sec[s], up, st->c[s], up,
                    st->sec[s].ymin - 1);
  }
  int bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad) num_threads(team(st))
  for (long b = 0; b < (long)st->nb; b++) {
    size_t i0 = (size_t)b * D3_BLOCK, i1 = i0 + D3_BLOCK;
    if (i1 > st->n)
      i1 = st->n;
    gsl_rng *r = st->rng[b];
    int s = 0;
    while (s < ns - 1 && cnt[s + 1] <= (long)i0)
      s++;
    for (size_t i = i0; i < i1; i++) {
      while (s < ns - 1 && cnt[s + 1] <= (long)i)
        s++;
      tm_vec2 p = {0, 0};
      if (!d3_region_sample(&st->reg[s], &st->sec[s], r, &p))
        bad++;
      st->x[i] = p.x;
      st->y[i] = p.y;
      double z = (s + gsl_rng_uniform(r)) * st->dz;
      if (st->z)
        st->z[i] = z;
      switch (st->cfg.layout) {
      case D3_AXIAL_HALVES:
        st->sp[i] = z < 0.5 * st->L;
        break;
      case D3_SIDE_BY_SIDE:
        st->sp[i] = p.x < 0;
        break;
      default:
        st->sp[i] = p.y < half[s];
        break;
      }
    }
  }
  free(half);
  free(cnt);
  st->nmark = 0;
  st->msum = st->msum2 = st->asum = 0;
  for (size_t i = 0; i < st->n && st->z; i++)
    st->asum += st->z[i];
  st->asum0 = st->asum;
  for (size_t i = 0; i < st->n; i++)
    if (st->sp[i]) {
      st->nmark++;
      if (st->z) {
        st->msum += st->z[i];
        st->msum2 += st->z[i] * st->z[i];
      }
    }
  return bad == 0;
}

/* ---- records ----------------------------------------------------------------
 */

/* Records every event up to D3_MAX_RECORDS, then thins them: every other
 * record is dropped and only every 2nd, 4th, ... event is kept from then on,
 * so that a run of a million revolutions stays within a few MB. */
#define D3_MAX_RECORDS 262144

static bool record(d3_state *st, double t) {
  if (st->rec_stride == 0)
    st->rec_stride = 1;
  if (st->rec_skip > 0) {
    st->rec_skip--;
    return true;
  }
  st->rec_skip = st->rec_stride - 1;
  if (st->nrec == D3_MAX_RECORDS) {
    size_t k = 0;
    for (size_t i = 0; i < st->nrec; i += 2, k++) {
      st->rec_t[k] = st->rec_t[i];
      st->rec_c[k] = st->rec_c[i];
      st->rec_v[k] = st->rec_v[i];
      st->rec_f[k] = st->rec_f[i];
    }
    st->nrec = k;
    st->rec_stride *= 2;
    st->rec_skip = st->rec_stride - 1;
  }
  if (st->nrec == st->caprec) {
    size_t cap = st->caprec ? 2 * st->caprec : 1024;
    double *t = realloc(st->rec_t, cap * sizeof *t);
    if (!t)
      return false;
    st->rec_t = t;
    double *c = realloc(st->rec_c, cap * sizeof *c);
    if (!c)
      return false;
    st->rec_c = c;
    double *v = realloc(st->rec_v, cap * sizeof *v);
    if (!v)
      return false;
    st->rec_v = v;
    double *f = realloc(st->rec_f, cap * sizeof *f);
    if (!f)
      return false;
    st->rec_f = f;
    st->caprec = cap;
  }
  double m = st->nmark ? st->msum / st->nmark : 0.5 * st->L;
  double v = st->nmark ? st->msum2 / st->nmark - m * m : 0;
  st->rec_t[st->nrec] = t;
  st->rec_c[st->nrec] = m / st->L;
  st->rec_v[st->nrec] = v / (st->L * st->L);
  st->rec_f[st->nrec] = (m - (st->asum - st->asum0) / st->n) / st->L;
  st->nrec++;
  return true;
}

/* Everything due before the next event at time t_next (the state holds
 * unchanged until then): profiles, interface, snapshots. */
static tm_status emit_due(d3_state *st, double t_next) {
  const d3_cfg *c = &st->cfg;
  if (c->want[D3_OUT_PROFILES])
    while (st->prof_done < c->nprof && c->prof_t[st->prof_done] < t_next) {
      cJSON *p = d3_profile(st, c->prof_t[st->prof_done]);
      if (!p)
        return TM_ENOMEM;
      cJSON_AddItemToArray(st->profiles, p);
      st->prof_done++;
    }
  if (c->want[D3_OUT_SNAPSHOTS])
    while (st->snap_done < c->nsnap && c->snap_t[st->snap_done] < t_next) {
      tm_status s = d3_snapshot(st, c->snap_t[st->snap_done], st->snaps);
      if (s != TM_OK)
        return s;
      st->snap_done++;
    }
  if (c->want[D3_OUT_INTERFACE])
    while (st->next_iface < t_next && st->next_iface <= c->revolutions + 1e-9) {
      double mean = 0;
      tm_status s = d3_interface(st, st->iface_last, &mean);
      if (s != TM_OK)
        return s;
      tm_series_add(st->iface, st->next_iface, mean);
      st->next_iface += 1;
    }
  return TM_OK;
}

/* ---- ops --------------------------------------------------------------------
 */

static void destroy(void *p) {
  d3_state *st = p;
  if (!st)
    return;
  if (st->rng)
    for (size_t b = 0; b < st->nb; b++)
      gsl_rng_free(st->rng[b]);
  free(st->rng);
  if (st->grng)
    gsl_rng_free(st->grng);
  free(st->acc);
  free(st->sec);
  free(st->same_prev);
  free(st->a_ref);
  free(st->a_bed);
  free(st->c);
  free(st->reg);
  free(st->tmp_a);
  free(st->tmp_b);
  free(st->w_sum);
  free(st->ev_kind);
  free(st->ev_n);
  free(st->ev_t);
  free(st->ev_c);
  free(st->ev_w);
  free(st->ev_reg);
  free(st->x);
  free(st->y);
  free(st->z);
  free(st->sp);
  free(st->rec_t);
  free(st->rec_c);
  free(st->rec_v);
  free(st->rec_f);
  free(st->iface_last);
  free(st->vm);
  free(st->vc);
  free(st->vtmp);
  free(st->vsplit);
  free(st->vjoin);
  free(st->ev_vee);
  cJSON_Delete(st->profiles);
  cJSON_Delete(st->iface);
  if (st->snaps) {
    tm_result_free(st->snaps);
    free(st->snaps);
  }
  d3_cfg_free(&st->cfg);
  free(st);
}

static tm_status validate(const cJSON *scene, tm_errors *errs) {
  d3_cfg c;
  tm_status s = d3_cfg_read(scene, &c, errs);
  if (s != TM_OK)
    return s;
  /* Geometry that the numbers alone do not rule out. */
  if (c.shape == D3_VEE && c.length < 2 * c.radius)
    tm_errors_add(errs, "/container/length",
                  "is %g m; a V-blender arm must be at least its diameter "
                  "(%g m) long",
                  c.length, 2 * c.radius);
  d3_cfg_free(&c);
  return errs->count ? TM_EINVAL : TM_OK;
}

static tm_status estimate(const cJSON *scene, tm_estimate *e) {
  tm_errors errs = {0};
  d3_cfg c;
  tm_status s = d3_cfg_read(scene, &c, &errs);
  tm_errors_free(&errs);
  if (s != TM_OK)
    return s;
  double delta = (c.theta_d - c.theta_s) * M_PI / 180;
  double events = c.revolutions * 2 * M_PI / delta + 1;
  double n = (double)c.particles;
  memset(e, 0, sizeof *e);
  e->elements = n;
  e->steps = events;
  e->bytes =
      n * (c.axial ? 25.0 : 17.0) + (n / D3_BLOCK + 2) * 5200.0 +
      c.slices * (double)(sizeof(d3_section) + sizeof(d3_region) + 64) +
      /* V-blender: the legs' piles and a plan per slice and event */
      (c.shape == D3_VEE ? c.slices * (80.0 + fmin(64, fmax(1, 53000 / c.slices)) *
                                                  sizeof(d3_vee_plan))
                         : 0) +
      fmin(events, 262144.0) * 24.0 +
      (c.want[D3_OUT_INTERFACE] ? n * 12.0 : 0) +
      /* snapshots: one raw image at a time, and the PNGs kept until
       * the end (4 a time; mostly flat, ~0.5 byte a pixel) */
      (c.want[D3_OUT_SNAPSHOTS] ? 4.0 * c.pixels * c.pixels * 3 +
                                      c.nsnap * 4.0 * c.pixels * c.pixels * 0.5
                                : 0);
  /* Measured on this machine (tests/bench/README.md): ~11 ns of one core
   * per particle and avalanche at f = 0.25 (4 ns to find the wedge members,
   * ~80 ns per particle moved, about a tenth of the bed). */
  e->seconds = n * events * (4e-9 + 0.1 * 8e-8) + 0.05;
  snprintf(e->driver, sizeof e->driver, "/resolution/particles");
  d3_cfg_free(&c);
  return TM_OK;
}

static tm_status init(const cJSON *scene, void **out, tm_errors *errs) {
  d3_state *st = calloc(1, sizeof *st);
  *out = st;
  if (!st)
    return TM_ENOMEM;
  tm_status s = d3_cfg_read(scene, &st->cfg, errs);
  if (s != TM_OK)
    return s;
  const d3_cfg *c = &st->cfg;
  st->ns = c->axial ? c->slices : 1;
  st->L = c->L;
  st->dz = st->L / st->ns;
  size_t ns = (size_t)st->ns;
  st->sec = calloc(ns, sizeof *st->sec);
  st->same_prev = calloc(ns, sizeof *st->same_prev);
  st->a_ref = calloc(ns, sizeof(double));
  st->a_bed = calloc(ns, sizeof(double));
  st->c = calloc(ns, sizeof(double));
  st->reg = calloc(ns, sizeof *st->reg);
  st->tmp_a = calloc(ns, sizeof(double));
  st->tmp_b = calloc(ns, sizeof(double));
  st->w_sum = calloc(ns, sizeof(double));
  /* Batch size: up to 64 events, the per-slice plans within ~8 MB. */
  st->batch = (int)(53000 / ns);
  if (st->batch > 64)
    st->batch = 64;
  if (st->batch < 1)
    st->batch = 1;
  size_t nbs = (size_t)st->batch * ns;
  st->ev_kind = calloc((size_t)st->batch, 1);
  st->ev_n = calloc((size_t)st->batch, sizeof *st->ev_n);
  st->ev_t = calloc((size_t)st->batch, sizeof(double));
  st->ev_c = calloc(nbs, sizeof(double));
  st->ev_w = calloc(nbs, sizeof(double));
  st->ev_reg = calloc(nbs, sizeof *st->ev_reg);
  if (!st->sec || !st->same_prev || !st->a_ref || !st->a_bed || !st->c ||
      !st->reg || !st->tmp_a || !st->tmp_b || !st->w_sum || !st->ev_kind ||
      !st->ev_n || !st->ev_t || !st->ev_c || !st->ev_w || !st->ev_reg)
    return TM_ENOMEM;
  if (c->shape == D3_VEE) {
    st->vm = calloc(2 * ns, sizeof(double));
    st->vc = calloc(2 * ns, sizeof(double));
    st->vtmp = calloc(4 * ns, sizeof(double));
    st->vsplit = calloc(ns, 1);
    st->vjoin = calloc(2 * ns, sizeof *st->vjoin);
    st->ev_vee = calloc(nbs, sizeof *st->ev_vee);
    if (!st->vm || !st->vc || !st->vtmp || !st->vsplit || !st->vjoin || !st->ev_vee)
      return TM_ENOMEM;
  }
  if (!build_sections(st)) {
    tm_errors_add(errs, "/container",
                  "the container's cross-sections are "
                  "degenerate; check radius and length");
    return TM_EINVAL;
  }
  set_fill(st);
  st->n = (size_t)c->particles;
  st->x = malloc(st->n * sizeof(double));
  st->y = malloc(st->n * sizeof(double));
  st->z = c->axial ? malloc(st->n * sizeof(double)) : NULL;
  st->sp = malloc(st->n);
  if (!st->x || !st->y || (c->axial && !st->z) || !st->sp)
    return TM_ENOMEM;
  st->nb = (st->n + D3_BLOCK - 1) / D3_BLOCK;
  st->rng = calloc(st->nb, sizeof *st->rng);
  st->acc = calloc(st->nb * (size_t)st->batch, sizeof *st->acc);
  if (!st->rng || !st->acc)
    return TM_ENOMEM;
  for (size_t b = 0; b < st->nb; b++) {
    st->rng[b] = gsl_rng_alloc(gsl_rng_mt19937);
    if (!st->rng[b])
      return TM_ENOMEM;
    gsl_rng_set(st->rng[b], mix64(((unsigned long long)c->seed << 24) + b));
  }
  st->grng = gsl_rng_alloc(gsl_rng_mt19937);
  if (!st->grng)
    return TM_ENOMEM;
  gsl_rng_set(st->grng,
              mix64(((unsigned long long)c->seed << 24) ^ 0xA5A5A5ULL));

  st->sgn = c->direction == 0 ? 1 : -1;
  st->phi = M_PI / 2;
  st->delta = (c->theta_d - c->theta_s) * M_PI / 180;
  st->rps = c->has_rpm ? c->rpm / 60 : 0;
  /* Wedge fraction of one avalanche at the initial fill: gives the axial step
   * from a requested diffusivity, D = p sigma^2 omega / (2 delta). */
  st->wedge_p0 =
      st->vm ? vee_plan_rotational(st, st->phi + st->sgn * st->delta, st->ev_vee)
             : wedges(st, st->phi + st->sgn * st->delta, st->ev_c, st->ev_w,
                      st->ev_reg);
  if (c->has_diffusivity) {
    if (!(st->wedge_p0 > 0)) {
      tm_errors_add(errs, "/fill",
                    "no material avalanches at this fill, so no axial step "
                    "gives the requested diffusivity");
      return TM_EINVAL;
    }
    double omega = 2 * M_PI * st->rps;
    st->sigma =
        sqrt(2 * c->axial_diffusivity * st->delta / (st->wedge_p0 * omega));
  } else {
    st->sigma = c->axial_step;
  }
  if (!place_particles(st)) {
    tm_errors_add(errs, "/fill",
                  "the fill leaves no material to place "
                  "particles in; raise the fill");
    return TM_EINVAL;
  }
  st->wob_sign = 1;
  st->next_delta = draw_delta(st);
  st->clock = 0;
  if (c->want[D3_OUT_PROFILES] && !(st->profiles = cJSON_CreateArray()))
    return TM_ENOMEM;
  if (c->want[D3_OUT_INTERFACE]) {
    st->iface = cJSON_CreateArray();
    st->iface_last = calloc(ns, sizeof(double));
    if (!st->iface || !st->iface_last)
      return TM_ENOMEM;
  }
  if (c->want[D3_OUT_SNAPSHOTS]) {
    st->snaps = calloc(1, sizeof *st->snaps);
    if (!st->snaps || tm_result_init(st->snaps) != TM_OK)
      return TM_ENOMEM;
  }
  if (c->axial && !record(st, 0))
    return TM_ENOMEM;
  return TM_OK;
}

/* Plans rotational avalanche k of the batch: its wedges, and the bed's
 * surfaces after it. */
static void plan_rotational(d3_state *st, int k) {
  double phi2 = st->phi + st->sgn * st->next_delta;
  size_t o = (size_t)k * st->ns;
  double p;
  if (st->vm) {
    p = vee_plan_rotational(st, phi2, st->ev_vee + o);
    vee_commit_rotational(st, st->ev_vee + o);
  } else {
    p = wedges(st, phi2, st->ev_c + o, st->ev_w + o, st->ev_reg + o);
  }
  st->ev_kind[k] = 0;
  st->ev_n[k] = (tm_vec2){cos(phi2), sin(phi2)};
  st->phi = phi2;
  for (int s = 0; s < st->ns && !st->vm; s++) {
    st->c[s] = st->ev_c[o + s];
    st->w_sum[s] += st->ev_w[o + s];
  }
  st->p_sum += p;
  st->var_added += p * st->sigma * st->sigma;
  st->n_rot++;
  st->next_delta = draw_delta(st);
  if (st->cfg.wobble_ratio > 0) {
    st->wob_credit += st->cfg.wobble_ratio;
    while (st->wob_credit >= 1 - 1e-9) {
      st->wob_pending++;
      st->wob_credit -= 1;
    }
    st->wob_group = st->wob_pending;
    st->wob_index = 0;
  }
}

/* Plans wobbling avalanche k: the bed surface turns in the vertical plane
 * through the axis to the axial slope wob_sign * amplitude / 2 (relative to
 * the untilted fill), or by one step of a swing made of the group's wobbles;
 * the top layer of the slices that lose material will land at random in the
 * layers the other slices gain (volume conserved exactly). */
static void plan_wobble(d3_state *st, int k) {
  int ns = st->ns;
  size_t o = (size_t)k * ns;
  double a = st->cfg.wobble_amplitude, slope;
  if (st->cfg.wobble_swing && st->wob_group > 1) {
    /* One swing from -a/2 to +a/2 (times wob_sign) in wob_group steps. */
    slope = st->wob_sign * (-0.5 * a + (st->wob_index + 1) * a / st->wob_group);
    if (++st->wob_index == st->wob_group)
      st->wob_sign = -st->wob_sign;
  } else {
    slope = st->wob_sign * 0.5 * a;
    st->wob_sign = -st->wob_sign;
  }
  double tilt = tan(slope);
  if (st->vm) {
    vee_plan_wobble(st, k, tilt);
    st->n_wob++;
    st->wob_pending--;
    return;
  }
  double *cref = st->tmp_a, *target = st->tmp_b;
  double vol = 0;
  for (int s = 0; s < ns; s++) {
    cref[s] = d3_section_cut(&st->sec[s], st->phi, st->a_ref[s]);
    vol += st->a_bed[s];
  }
  double h = tilt_level(st, -1, cref, tilt, vol);
  tm_vec2 n = {cos(st->phi), sin(st->phi)};
  double cum = 0, *c_to = st->ev_c + o, *cdf = st->ev_w + o;
  d3_region *gain = st->ev_reg + o;
  for (int s = 0; s < ns; s++) {
    memset(&gain[s], 0, sizeof gain[s]);
    if (!(st->a_ref[s] > 0)) {
      target[s] = st->c[s];
    } else {
      target[s] = cref[s] + ((s + 0.5) * st->dz - 0.5 * st->L) * tilt + h;
      if (target[s] > st->c[s])
        d3_region_build(&gain[s], &st->sec[s], n, target[s], n, st->c[s]);
    }
    cum += gain[s].area;
    cdf[s] = cum;
    /* A particle leaves slice s if it is above a lowered surface. */
    c_to[s] = target[s] < st->c[s] ? target[s] : INFINITY;
  }
  st->ev_kind[k] = 1;
  st->ev_n[k] = n;
  for (int s = 0; s < ns; s++) {
    if (!(st->a_ref[s] > 0))
      continue;
    st->c[s] = target[s];
    st->a_bed[s] = d3_section_area_below(&st->sec[s], st->phi, target[s]);
  }
  st->n_wob++;
  st->wob_pending--;
}

/* Particle moves one step may make (events x particles): about 0.1 s of one
 * core (tests/bench/README.md, "Cancellation gap"). A smaller batch only
 * splits the same work over more steps: each block has its own generator
 * and accumulators, so the result does not depend on it. */
#define D3_STEP_MOVES 8e6

/* Applies the planned batch to blocks [b0, b1) (one parallel sweep). */
static void apply_blocks(d3_state *st, size_t b0, size_t b1) {
  const int ns = st->ns, m = st->nev;
  int nt = team(st), kt = (int)((b1 - b0) / 4);
  if (nt > kt)
    nt = kt < 1 ? 1 : kt;
#pragma omp parallel for schedule(static) num_threads(nt)
  for (long b = (long)b0; b < (long)b1; b++) {
    size_t i0 = (size_t)b * D3_BLOCK, i1 = i0 + D3_BLOCK;
    if (i1 > st->n)
      i1 = st->n;
    for (int k = 0; k < m; k++) {
      size_t o = (size_t)k * ns;
      d3_acc *acc = &st->acc[(size_t)b * st->batch + k];
      if (st->vm) {
        d3_vee_event e = {.ns = ns,
                          .dz = st->dz,
                          .L = st->L,
                          .sigma = st->sigma,
                          .n = st->ev_n[k],
                          .wobble = st->ev_kind[k],
                          .plan = st->ev_vee + o,
                          .sec = st->sec};
        d3_kernel_vee(&e, i0, i1, st->x, st->y, st->z, st->sp, st->rng[b], acc);
      } else if (st->ev_kind[k] == 0) {
        d3_avalanche a = {.ns = ns,
                          .dz = st->dz,
                          .L = st->L,
                          .sigma = st->sigma,
                          .n_new = st->ev_n[k],
                          .c_new = st->ev_c + o,
                          .w = st->ev_w + o,
                          .lower = st->ev_reg + o,
                          .sec = st->sec};
        d3_kernel_avalanche(&a, i0, i1, st->x, st->y, st->z, st->sp, st->rng[b],
                            acc);
      } else {
        d3_wobble w = {.ns = ns,
                       .dz = st->dz,
                       .n = st->ev_n[k],
                       .c_to = st->ev_c + o,
                       .cdf = st->ev_w + o,
                       .gain = st->ev_reg + o,
                       .sec = st->sec};
        d3_kernel_wobble(&w, i0, i1, st->x, st->y, st->z, st->sp, st->rng[b],
                         acc);
      }
    }
  }
}

/* Once every block has had the batch: sums each event's accumulators in
 * block order and records it. */
static bool finish_batch(d3_state *st) {
  const int m = st->nev;
  for (int k = 0; k < m; k++) {
    acc_reduce(st, k);
    if (st->cfg.axial && !record(st, st->ev_t[k]))
      return false;
  }
  st->nev = 0;
  return true;
}

/* Time of the next event (revolutions): a pending wobble takes as long as a
 * mean rotational avalanche; the first rotational avalanche comes after the
 * bed has turned from rest (theta_s) through its first step. */
static double next_time(const d3_state *st) {
  if (st->wob_pending > 0)
    return st->clock + st->delta / (2 * M_PI);
  if (st->n_rot == 0 && st->n_wob == 0)
    return (st->cfg.theta_s * M_PI / 180 + st->next_delta) / (2 * M_PI);
  return st->clock + st->next_delta / (2 * M_PI);
}

/* The earliest output time still to be recorded (INFINITY if none). */
static double next_due(const d3_state *st) {
  const d3_cfg *c = &st->cfg;
  double t = INFINITY;
  if (c->want[D3_OUT_PROFILES] && st->prof_done < c->nprof)
    t = fmin(t, c->prof_t[st->prof_done]);
  if (c->want[D3_OUT_SNAPSHOTS] && st->snap_done < c->nsnap)
    t = fmin(t, c->snap_t[st->snap_done]);
  if (c->want[D3_OUT_INTERFACE])
    t = fmin(t, st->next_iface);
  return t;
}

/* Progress within the run, counting the blocks of a batch in flight. */
static double progress_of(const d3_state *st) {
  double t = st->clock;
  if (st->nev > 0 && st->nb > 0)
    t = st->clock0 + (st->clock - st->clock0) * (double)st->b_next / (double)st->nb;
  return fmin(1, t / st->cfg.revolutions);
}

/* One step: the next blocks of the batch in flight, at most D3_STEP_MOVES
 * particle moves (at least one block). With no batch in flight, first plans
 * one of up to st->batch events, stopping early where an output is due (its
 * state is the one before the first later event). */
static tm_status step(void *p, double *progress, bool *done, tm_errors *errs) {
  d3_state *st = p;
  if (st->nev > 0) {
    double per = D3_STEP_MOVES / ((double)st->nev * D3_BLOCK);
    size_t k = per < 1 ? 1 : (size_t)per;
    size_t b1 = st->nb - st->b_next > k ? st->b_next + k : st->nb;
    apply_blocks(st, st->b_next, b1);
    st->b_next = b1;
    if (b1 == st->nb && !finish_batch(st)) {
      tm_errors_add(errs, "", "the avalanche step failed (out of memory)");
      return TM_ENOMEM;
    }
    *progress = progress_of(st);
    return TM_OK;
  }
  const double end = st->cfg.revolutions * (1 + 1e-12);
  double tn = next_time(st);
  bool last = tn > end;
  tm_status s = emit_due(st, last ? INFINITY : tn);
  if (s != TM_OK) {
    tm_errors_add(errs, "", "recording an output failed (out of memory)");
    return s;
  }
  if (last) {
    *progress = 1;
    *done = true;
    return TM_OK;
  }
  double due = next_due(st);
  st->nev = 0;
  st->clock0 = st->clock;
  st->b_next = 0;
  while (st->nev < st->batch) {
    tn = next_time(st);
    if (tn > end || (st->nev > 0 && tn > due))
      break;
    st->clock = tn;
    if (st->wob_pending > 0)
      plan_wobble(st, st->nev);
    else
      plan_rotational(st, st->nev);
    st->ev_t[st->nev++] = tn;
  }
  return step(st, progress, done, errs);
}

/* Series points, at most ~2000 (every k-th record plus the last). */
static void add_series(tm_result *res, const char *name, const char *ylab,
                       const double *t, const double *y, size_t n) {
  cJSON *pts = tm_result_series(res, name, "revolutions", ylab);
  size_t k = n > 2000 ? (n + 1999) / 2000 : 1;
  for (size_t i = 0; i < n; i += k)
    tm_series_add(pts, t[i], y[i]);
  if (n > 0 && (n - 1) % k)
    tm_series_add(pts, t[n - 1], y[n - 1]);
}

typedef struct {
  const double *tab;
  int nt;
  double dtau;
} fd_ctx;

static double fd_model(double tau, const void *ctx) {
  const fd_ctx *f = ctx;
  double u = tau / f->dtau;
  if (!(u > 0))
    return f->tab[0];
  if (u >= f->nt - 1)
    return f->tab[f->nt - 1];
  int k = (int)u;
  double a = u - k;
  return (1 - a) * f->tab[k] + a * f->tab[k + 1];
}

static double series_model(double tau, const void *ctx) {
  (void)ctx;
  return d3_centroid_series(tau);
}

static tm_status finish(void *p, tm_result *res, tm_errors *errs) {
  d3_state *st = p;
  const d3_cfg *c = &st->cfg;
  (void)errs;
  cJSON *doc = res->doc;
  /* The last event may have been thinned out of the records: keep it. */
  if (c->axial && st->nrec > 0 && st->rec_t[st->nrec - 1] != st->clock) {
    st->rec_skip = 0;
    if (!record(st, st->clock))
      return TM_ENOMEM;
  }
  tm_json_set_num(doc, "fill.level", st->level);
  tm_json_set_num(doc, "fill.mass_fraction", st->mass_fraction);
  cJSON *sum = tm_json_obj(doc, "summary");
  double t_rot = st->n_rot ? st->p_sum / st->n_rot : st->wedge_p0;
  /* D implied by the step: p sigma^2 per rotational avalanche, 2 pi / delta
   * avalanches per revolution of pure rotation. */
  double d_exp_rev = t_rot * st->sigma * st->sigma * (2 * M_PI / st->delta) / 2;
  tm_json_set_num(sum, "axial_step", st->sigma);
  tm_json_set_num(sum, "wedge_fraction", t_rot);
  tm_json_set_num(sum, "axial_diffusivity_expected_per_rev", d_exp_rev);
  if (st->rps > 0)
    tm_json_set_num(sum, "axial_diffusivity_expected", d_exp_rev * st->rps);
  tm_json_set_num(sum, "rotational_avalanches", (double)st->n_rot);
  tm_json_set_num(sum, "wobbling_avalanches", (double)st->n_wob);
  if (st->vm) {
    /* The V-blender's piles: how often a slice's legs held two separate
     * piles, both with material (slice-avalanches with a bed), how often one
     * spilled over the junction, how many slices hold two at the end, and
     * the wobbles that tilted each leg's pile on its own. */
    int split = 0, bed = 0;
    for (int s = 0; s < st->ns; s++)
      if (st->a_bed[s] > 0) {
        bed++;
        split += st->vsplit[s] && st->vm[2 * s] > 0 && st->vm[2 * s + 1] > 0;
      }
    cJSON *pl = tm_json_obj(sum, "piles");
    tm_json_set_num(pl, "two_pile_fraction",
                    st->vee_slice_events
                        ? (double)st->vee_split_events / st->vee_slice_events
                        : 0);
    tm_json_set_num(pl, "spills", (double)st->vee_spills);
    tm_json_set_num(pl, "two_pile_slices_final", split);
    tm_json_set_num(pl, "slices_with_bed", bed);
    tm_json_set_num(pl, "leg_wobbles", (double)st->vee_leg_wobbles);
  }
  if (c->axial && st->nrec > 0) {
    tm_json_set_num(sum, "centroid_final", st->rec_c[st->nrec - 1]);
    tm_json_set_num(sum, "axial_variance_final", st->rec_v[st->nrec - 1]);
  }
  /* Fill consistency: particles per slice against the bed's share. */
  if (c->axial) {
    long *cnt = calloc((size_t)st->ns, sizeof *cnt);
    if (cnt) {
      for (size_t i = 0; i < st->n; i++)
        cnt[d3_slice_of(st->z[i], st->dz, st->ns)]++;
      double vol = 0, dev = 0;
      for (int s = 0; s < st->ns; s++)
        vol += st->a_bed[s];
      for (int s = 0; s < st->ns; s++) {
        double e = (double)st->n * st->a_bed[s] / vol;
        if (e > 0)
          dev = fmax(dev, fabs(cnt[s] - e) / sqrt(e));
      }
      tm_json_set_num(sum, "slice_fill_max_z", dev);
      free(cnt);
    }
  }
  double err = NAN;
  const char *err_method = "";
  if (c->axial && c->layout == D3_AXIAL_HALVES && st->nmark > 0 &&
      st->nrec > 0) {
    double sd = sqrt(fmax(st->rec_v[st->nrec - 1], 0) / st->nmark);
    err = 2 * sd; /* standard error of the centroid, fraction of L/2 */
    err_method = "standard error of the marker centroid (fraction of L/2) "
                 "from the particle count";
  }
  if (c->want[D3_OUT_DIFFUSIVITY]) {
    size_t n = st->nrec;
    double *t = malloc((n + 1) * sizeof *t);
    double *tab = NULL;
    fd_ctx fc = {0};
    /* one section all along: the MODEL.md series fits; else the
     * finite-volume model of the varying sections */
    bool cyl = c->shape == D3_CYL || c->shape == D3_PRISM;
    if (t) {
      /* Event times shifted to the diffusion origin: after k rotational
       * avalanches the step has acted k times, as continuous diffusion does
       * by time k delta / omega. */
      for (size_t i = 0; i < n; i++)
        t[i] = fmax(st->rec_t[i] - c->theta_s / 360, 0);
      if (!cyl) {
        fc.nt = 6001;
        fc.dtau = 3.0 / (fc.nt - 1);
        /* Capacity: the bed's section; conductance: the mean wedge area over
         * the wedge fraction (Metropolis moves between slices s and s' at
         * the rate of the smaller wedge), so that D is the step's D. */
        int nf = st->ns * 4;
        double *a = malloc(2 * (size_t)nf * sizeof *a), *kk = a ? a + nf : NULL;
        tab = malloc((size_t)fc.nt * sizeof *tab);
        double wsum = 0, asum = 0;
        for (int j = 0; j < st->ns; j++) {
          wsum += st->w_sum[j];
          asum += st->a_ref[j];
        }
        if (a && tab && wsum > 0) {
          for (int j = 0; j < nf; j++) {
            a[j] = st->a_ref[j / 4];
            kk[j] = st->w_sum[j / 4] * asum / wsum;
          }
          if (!d3_fd_table(a, kk, nf, fc.dtau, fc.nt, tab)) {
            free(tab);
            tab = NULL;
          }
        } else {
          free(tab);
          tab = NULL;
        }
        free(a);
        fc.tab = tab;
      }
      if (cyl || tab) {
        /* Fit the rise up to 96 % of the way from 1/4 to 1/2 (at least ten
         * points): beyond it the curve holds little but noise. */
        /* With wobbling the fill profile tilts back and forth and carries
         * the marker's centroid with it; fit the centroid relative to the
         * bed's own centroid shift instead. */
        const double *y = c->wobble_ratio > 0 ? st->rec_f : st->rec_c;
        int nfit = 0;
        while (nfit < (int)n && y[nfit] < 0.49)
          nfit++;
        if (nfit < (int)n)
          nfit++;
        if (nfit < 10)
          nfit = (int)n < 10 ? (int)n : 10;
        double (*model)(double, const void *) = cyl ? series_model : fd_model;
        const void *mctx = cyl ? NULL : &fc;
        d3_fit f = d3_fit_centroid(t, y, (int)n, nfit, st->L, model, mctx);
        /* A second, shape-free estimate: the D whose diffusion curve reaches
         * 80 % of the way (centroid 0.45) when the run does. */
        double d45 = NAN;
        for (size_t i = 1; i < n; i++)
          if (y[i] >= 0.45) {
            double a0 = y[i - 1], a1 = y[i];
            double t45 = t[i - 1] + (t[i] - t[i - 1]) * (0.45 - a0) /
                                        (a1 - a0 > 0 ? a1 - a0 : 1);
            double lo = 0, hi = 3;
            for (int it = 0; it < 100; it++) {
              double mid = 0.5 * (lo + hi);
              if (model(mid, mctx) < 0.45)
                lo = mid;
              else
                hi = mid;
            }
            if (t45 > 0)
              d45 = 0.5 * (lo + hi) * st->L * st->L / t45;
            break;
          }
        tm_json_set_num(sum, "axial_diffusivity_per_rev", f.d);
        if (st->rps > 0)
          tm_json_set_num(sum, "axial_diffusivity", f.d * st->rps);
        if (d_exp_rev > 0)
          tm_json_set_num(sum, "axial_diffusivity_ratio", f.d / d_exp_rev);
        if (c->wobble_ratio > 0 && d_exp_rev > 0)
          tm_json_set_num(sum, "wobble_enhancement", f.d / d_exp_rev);
        if (isfinite(d45)) {
          tm_json_set_num(sum, "axial_diffusivity_mixing_time_per_rev", d45);
          if (st->rps > 0)
            tm_json_set_num(sum, "axial_diffusivity_mixing_time",
                            d45 * st->rps);
          if (c->wobble_ratio > 0 && d_exp_rev > 0)
            tm_json_set_num(sum, "wobble_enhancement_mixing_time",
                            d45 / d_exp_rev);
        }
        /* The fitted curve at the recorded times, for plots of the centroid
         * against its model (only beside the centroid series it fits). */
        if (f.ok && c->want[D3_OUT_CENTROID] && c->wobble_ratio <= 0) {
          double *ym = malloc((n ? n : 1) * sizeof *ym);
          if (ym) {
            for (size_t i = 0; i < n; i++)
              ym[i] = model(f.d * t[i] / (st->L * st->L), mctx);
            add_series(res, "centroid_model",
                       "fitted 1-D diffusion model of the centroid / L",
                       st->rec_t, ym, n);
            free(ym);
          }
        }
        cJSON *fit = tm_json_obj(sum, "fit");
        cJSON_AddStringToObject(
            fit, "model",
            cyl ? "centroid of 1-D diffusion, no-flux ends (MODEL.md series)"
                : "centroid of 1-D diffusion through a varying section: "
                  "capacity the slice bed areas, conductance the mean wedge "
                  "areas (Crank-Nicolson)");
        tm_json_set_num(fit, "r2", f.r2);
        tm_json_set_num(fit, "rms_deviation", f.rms);
        tm_json_set_num(fit, "max_deviation", f.max_dev);
        tm_json_set_num(fit, "points", f.points);
        tm_json_set_num(fit, "points_total", (double)n);
        tm_json_set_num(fit, "time_origin_rev", c->theta_s / 360);
        cJSON_AddStringToObject(fit, "deviation_units", "fraction of L/2");
        if (f.ok) {
          err = fmax(f.rms, isfinite(err) ? err : 0);
          err_method = "rms deviation of the centroid from the fitted "
                       "diffusion curve (fraction of L/2), at least the "
                       "centroid's standard error";
        }
      }
    }
    free(t);
    free(tab);
    tm_result_mark_output(res, "axial_diffusivity");
  }
  if (c->want[D3_OUT_CENTROID]) {
    add_series(res, "centroid", "marker centroid along the axis / L", st->rec_t,
               st->rec_c, st->nrec);
    tm_result_mark_output(res, "centroid");
  }
  if (c->want[D3_OUT_VARIANCE]) {
    add_series(res, "axial_variance", "variance of marker z / L^2", st->rec_t,
               st->rec_v, st->nrec);
    tm_result_mark_output(res, "axial_variance");
  }
  if (c->want[D3_OUT_PROFILES]) {
    cJSON_AddItemToObject(doc, "profiles", st->profiles);
    st->profiles = NULL;
    tm_result_mark_output(res, "profiles");
  }
  if (c->want[D3_OUT_INTERFACE]) {
    cJSON *s = tm_json_obj(doc, "series");
    cJSON *o = cJSON_AddObjectToObject(s, "interface");
    cJSON_AddStringToObject(o, "x", "revolutions");
    cJSON_AddStringToObject(o, "y",
                            "radial interfacial length per slice "
                            "(mean over slices; random mixture = 1)");
    cJSON_AddItemToObject(o, "points", st->iface);
    st->iface = NULL;
    cJSON *per = cJSON_AddObjectToObject(doc, "interface_slices");
    double *zc = malloc((size_t)st->ns * sizeof *zc);
    if (zc) {
      for (int k = 0; k < st->ns; k++)
        zc[k] = (k + 0.5) / st->ns;
      cJSON_AddItemToObject(per, "z", cJSON_CreateDoubleArray(zc, st->ns));
      free(zc);
    }
    cJSON_AddItemToObject(per, "interface",
                          cJSON_CreateDoubleArray(st->iface_last, st->ns));
    tm_result_mark_output(res, "interface");
  }
  if (c->want[D3_OUT_SNAPSHOTS] && st->snaps) {
    for (size_t i = 0; i < st->snaps->n_artifacts; i++) {
      tm_artifact *a = &st->snaps->artifacts[i];
      tm_result_add_artifact(res, a->name, a->type, a->data, a->size);
      a->data = NULL;
    }
    st->snaps->n_artifacts = 0;
    tm_result_mark_output(res, "snapshots");
  }
  if (isfinite(err)) {
    tm_json_set_num(doc, "error.estimate", err);
    cJSON_AddStringToObject(tm_json_obj(doc, "error"), "method", err_method);
  }
  cJSON *cost = tm_json_obj(doc, "cost");
  tm_json_set_num(cost, "particles", (double)st->n);
  tm_json_set_num(cost, "slices", st->ns);
  tm_json_set_num(cost, "steps", (double)(st->n_rot + st->n_wob));
  tm_json_set_num(cost, "moves", (double)st->moves);
  tm_json_set_num(cost, "placement_failures", (double)st->fails);
  tm_json_set_num(cost, "axial_state_bytes",
                  st->z ? (double)(st->n * sizeof(double)) : 0);
  return TM_OK;
}

static cJSON *describe(void) {
  cJSON *d = cJSON_CreateObject();
  if (!d)
    return NULL;
  cJSON_AddStringToObject(d, "schema", "engines/drum3d.schema.json");
  const char *shp[] = {"cylinder", "double_cone", "v_blender", "sphere", "regular_polygon"};
  cJSON_AddItemToObject(d, "containers", cJSON_CreateStringArray(shp, 5));
  cJSON_AddItemToObject(d, "outputs",
                        cJSON_CreateStringArray(d3_output_names, D3_OUT_COUNT));
  const char *lay[] = {"axial_halves", "side_by_side", "top_bottom"};
  cJSON_AddItemToObject(d, "layouts", cJSON_CreateStringArray(lay, 3));
  cJSON_AddStringToObject(d, "model",
                          "slices avalanche with their own 2-D wedge; wedge "
                          "particles re-placed at random and stepped along the "
                          "axis by a Gaussian (MODEL.md section 2)");
  /* What tests/conformance holds the engine to: one generator per block of
   * particles, so any thread count gives the same bytes. */
  cJSON *pr = cJSON_AddObjectToObject(d, "promises");
  cJSON_AddBoolToObject(pr, "deterministic", 1);
  cJSON_AddBoolToObject(pr, "thread_count_invariant", 1);
  return d;
}

/* ---- checkpoints ------------------------------------------------------------
 */

/* What the steps change and init does not rebuild from the scene: the
 * surfaces, the particles, every generator, the protocol's counters, the
 * records and the outputs gathered so far. Scratch (event batch, regions)
 * is rebuilt by the next step. */
#define D3_SCALARS(X)                                                                \
  X(phi) X(clock) X(next_delta) X(n_rot) X(n_wob) X(moves) X(fails) X(wob_credit)     \
  X(wob_pending) X(wob_sign) X(wob_group) X(wob_index) X(var_added) X(p_sum) X(msum) \
  X(msum2) X(asum) X(nrec) X(rec_stride) X(rec_skip) X(prof_done) X(snap_done)       \
  X(next_iface)

static void d3_put_rng(tm_ckw *b, const gsl_rng *r) {
  size_t n = gsl_rng_size(r);
  TM_CKW(b, n);
  tm_ckw_put(b, gsl_rng_state(r), n);
}

static bool d3_get_rng(tm_ckr *r, gsl_rng *g) {
  size_t n = 0;
  return TM_CKR(r, n) && n == gsl_rng_size(g) && tm_ckr_get(r, gsl_rng_state(g), n);
}

static void d3_put_json(tm_ckw *b, const cJSON *j) {
  char *t = j ? cJSON_PrintUnformatted(j) : NULL;
  size_t n = t ? strlen(t) : 0;
  if (j && !t) b->failed = true;
  TM_CKW(b, n);
  tm_ckw_put(b, t, n);
  free(t);
}

static tm_status d3_save(const void *p, unsigned char **data, size_t *len) {
  const d3_state *st = p;
  tm_ckw b = {0};
#define PUT_ONE(f) TM_CKW(&b, st->f);
  D3_SCALARS(PUT_ONE)
#undef PUT_ONE
  size_t ns = (size_t)st->ns;
  tm_ckw_put(&b, st->a_bed, ns * sizeof *st->a_bed);
  tm_ckw_put(&b, st->c, ns * sizeof *st->c);
  tm_ckw_put(&b, st->w_sum, ns * sizeof *st->w_sum);
  if (st->iface_last) tm_ckw_put(&b, st->iface_last, ns * sizeof *st->iface_last);
  if (st->vm) {
    tm_ckw_put(&b, st->vm, 2 * ns * sizeof *st->vm);
    tm_ckw_put(&b, st->vc, 2 * ns * sizeof *st->vc);
    tm_ckw_put(&b, st->vsplit, ns);
    TM_CKW(&b, st->vee_slice_events);
    TM_CKW(&b, st->vee_split_events);
    TM_CKW(&b, st->vee_spills);
    TM_CKW(&b, st->vee_leg_wobbles);
  }
  tm_ckw_put(&b, st->x, st->n * sizeof *st->x);
  tm_ckw_put(&b, st->y, st->n * sizeof *st->y);
  if (st->z) tm_ckw_put(&b, st->z, st->n * sizeof *st->z);
  tm_ckw_put(&b, st->sp, st->n * sizeof *st->sp);
  for (size_t i = 0; i < st->nb; i++) d3_put_rng(&b, st->rng[i]);
  d3_put_rng(&b, st->grng);
  tm_ckw_put(&b, st->acc, st->nb * (size_t)st->batch * sizeof *st->acc);
  double *rec[4] = {st->rec_t, st->rec_c, st->rec_v, st->rec_f};
  for (int k = 0; k < 4; k++)
    if (rec[k]) tm_ckw_put(&b, rec[k], st->nrec * sizeof(double));
  d3_put_json(&b, st->profiles);
  d3_put_json(&b, st->iface);
  size_t na = st->snaps ? st->snaps->n_artifacts : 0;
  TM_CKW(&b, na);
  for (size_t i = 0; i < na; i++) {
    const tm_artifact *a = &st->snaps->artifacts[i];
    tm_ckw_put(&b, a->name, sizeof a->name);
    tm_ckw_put(&b, a->type, sizeof a->type);
    TM_CKW(&b, a->size);
    tm_ckw_put(&b, a->data, a->size);
  }
  if (b.failed) {
    free(b.p);
    return TM_ENOMEM;
  }
  *data = b.p;
  *len = b.len;
  return TM_OK;
}

static cJSON *d3_get_json(tm_ckr *r, bool *ok) {
  size_t n = 0;
  if (!TM_CKR(r, n) || n > tm_ckr_left(r)) {
    *ok = false;
    return NULL;
  }
  if (!n) return NULL;
  cJSON *j = cJSON_ParseWithLength((const char *)r->p + r->pos, n);
  r->pos += n;
  if (!j) *ok = false;
  return j;
}

static tm_status d3_restore(void *p, const unsigned char *data, size_t len) {
  d3_state *st = p;
  tm_ckr r = {data, len, 0, false};
#define GET_ONE(f) TM_CKR(&r, st->f);
  D3_SCALARS(GET_ONE)
#undef GET_ONE
  if (r.bad) return TM_EINVAL;
  size_t ns = (size_t)st->ns;
  tm_ckr_get(&r, st->a_bed, ns * sizeof *st->a_bed);
  tm_ckr_get(&r, st->c, ns * sizeof *st->c);
  tm_ckr_get(&r, st->w_sum, ns * sizeof *st->w_sum);
  if (st->iface_last) tm_ckr_get(&r, st->iface_last, ns * sizeof *st->iface_last);
  if (st->vm) {
    tm_ckr_get(&r, st->vm, 2 * ns * sizeof *st->vm);
    tm_ckr_get(&r, st->vc, 2 * ns * sizeof *st->vc);
    tm_ckr_get(&r, st->vsplit, ns);
    TM_CKR(&r, st->vee_slice_events);
    TM_CKR(&r, st->vee_split_events);
    TM_CKR(&r, st->vee_spills);
    TM_CKR(&r, st->vee_leg_wobbles);
  }
  tm_ckr_get(&r, st->x, st->n * sizeof *st->x);
  tm_ckr_get(&r, st->y, st->n * sizeof *st->y);
  if (st->z) tm_ckr_get(&r, st->z, st->n * sizeof *st->z);
  tm_ckr_get(&r, st->sp, st->n * sizeof *st->sp);
  bool ok = !r.bad;
  for (size_t i = 0; ok && i < st->nb; i++) ok = d3_get_rng(&r, st->rng[i]);
  ok = ok && d3_get_rng(&r, st->grng);
  ok = ok && tm_ckr_get(&r, st->acc, st->nb * (size_t)st->batch * sizeof *st->acc);
  /* The records: one capacity for the four arrays, as record() keeps it. */
  if (!ok || st->nrec > tm_ckr_left(&r) / sizeof(double)) return TM_EINVAL;
  if (st->nrec > st->caprec) {
    size_t cap = st->nrec;
    double **rec[4] = {&st->rec_t, &st->rec_c, &st->rec_v, &st->rec_f};
    for (int k = 0; k < 4; k++) {
      double *np = realloc(*rec[k], cap * sizeof **rec[k]);
      if (!np) return TM_ENOMEM;
      *rec[k] = np;
    }
    st->caprec = cap;
  }
  double *rec[4] = {st->rec_t, st->rec_c, st->rec_v, st->rec_f};
  for (int k = 0; k < 4; k++)
    if (rec[k]) tm_ckr_get(&r, rec[k], st->nrec * sizeof(double));
  cJSON *prof = d3_get_json(&r, &ok), *iface = d3_get_json(&r, &ok);
  if (!ok || (!prof) != (!st->profiles) || (!iface) != (!st->iface)) {
    cJSON_Delete(prof);
    cJSON_Delete(iface);
    return TM_EINVAL;
  }
  if (prof) {
    cJSON_Delete(st->profiles);
    st->profiles = prof;
  }
  if (iface) {
    cJSON_Delete(st->iface);
    st->iface = iface;
  }
  size_t na = 0;
  TM_CKR(&r, na);
  if (r.bad || (na && !st->snaps)) return TM_EINVAL;
  for (size_t i = 0; i < na; i++) {
    char name[96], type[48];
    size_t sz = 0;
    tm_ckr_get(&r, name, sizeof name);
    tm_ckr_get(&r, type, sizeof type);
    TM_CKR(&r, sz);
    if (r.bad || sz > tm_ckr_left(&r) || !memchr(name, 0, sizeof name) ||
        !memchr(type, 0, sizeof type))
      return TM_EINVAL;
    unsigned char *d = malloc(sz ? sz : 1);
    if (!d) return TM_ENOMEM;
    tm_ckr_get(&r, d, sz);
    if (tm_result_add_artifact(st->snaps, name, type, d, sz) != TM_OK) return TM_ENOMEM;
  }
  return r.bad || r.pos != r.len ? TM_EINVAL : TM_OK;
}

const tm_engine_ops tm_engine_drum3d = {
    .name = "drum3d",
    .title = "3-D tumblers: axial diffusion, varying cross-sections, wobbling",
    .describe = describe,
    .validate = validate,
    .estimate = estimate,
    .init = init,
    .step = step,
    .observe = NULL,
    .finish = finish,
    .destroy = destroy,
    .save = d3_save,
    .restore = d3_restore};
