/* Checkpoints of a dem system (the engine's save/restore ops, dem.c): the
 * particle arrays in their current order, the last forces (the next step
 * opens with a half kick from them), the wall contacts' tangential history,
 * the skin test's reference positions and the neighbour list itself with its
 * tangential history, so the restored run sums every force in the same order
 * and rebuilds at the same steps: it continues bit for bit. A list rebuilt
 * at restore would hold the pairs in another order (and other pairs within
 * the skin). What a rebuild makes from scratch (cell list, scratch, the old
 * list) is not saved; the per-thread spans of the force buffers are
 * recomputed for the restoring run's thread count. Systems with frozen
 * particles (the hybrid's subsets) are not supported. */
#include <gsl/gsl_rng.h>

#include "dem_internal.h"

#define DEM_CKPT_MAGIC 0x444d434bu /* "KCMD" */

/* The per-particle arrays and their bytes per particle, in the order they
 * are written; save and restore both walk this one list. */
#define DEM_CKPT_ARRAYS(X)                                                    \
  X(xr, 32) X(vm, 32) X(wi, 32) X(ft, 64) X(mass, 8) X(species, 4) X(tag, 4) \
  X(frozen, 1) X(wslot, 2 * TM_DEM_WALL_SLOTS) X(whist, 24 * TM_DEM_WALL_SLOTS) \
  X(x0, 24) X(mark, 4)

tm_status dem_ckpt_save_system(const tm_dem_system *s, tm_ckw *w) {
  if (s->nfrozen > 0 || s->na != s->n) return TM_EINVAL;
  uint32_t magic = DEM_CKPT_MAGIC;
  int32_t n = s->n, cap = s->cap, na = s->na, old_n = s->old_n;
  int32_t need = s->need_rebuild, join = s->join_scan, epoch = s->epoch;
  int64_t npairs = s->nb_j ? s->nb_start[s->na] : 0;
  TM_CKW(w, magic);
  TM_CKW(w, n);
  TM_CKW(w, cap);
  TM_CKW(w, na);
  TM_CKW(w, old_n);
  TM_CKW(w, need);
  TM_CKW(w, join);
  TM_CKW(w, epoch);
  TM_CKW(w, npairs);
  TM_CKW(w, s->steps);
  TM_CKW(w, s->rebuilds);
  TM_CKW(w, s->team_steps);
  TM_CKW(w, s->work);
  TM_CKW(w, s->time);
  TM_CKW(w, s->passive_turn);
  TM_CKW(w, s->omega_last);
  TM_CKW(w, s->turn_left);
  size_t c = (size_t)n;
#define DEM_PUT_ARRAY(f, per) tm_ckw_put(w, s->f, (size_t)(per) * c);
  DEM_CKPT_ARRAYS(DEM_PUT_ARRAY)
#undef DEM_PUT_ARRAY
  tm_ckw_put(w, s->nb_start, 4 * (c + 1));
  if (npairs > 0) {
    tm_ckw_put(w, s->nb_j, 4 * (size_t)npairs);
    tm_ckw_put(w, s->nb_s, 24 * (size_t)npairs);
  }
  return w->failed ? TM_ENOMEM : TM_OK;
}

/* Bytes of the arrays for n particles and npairs pairs. */
static size_t arrays_bytes(size_t n, size_t npairs) {
  return n * (32 * 3 + 64 + 8 + 4 + 4 + 1 + 2 * TM_DEM_WALL_SLOTS + 24 * TM_DEM_WALL_SLOTS +
              24 + 4) +
         4 * (n + 1) + 28 * npairs;
}

tm_status dem_ckpt_restore_system(tm_dem_system *s, tm_ckr *r) {
  uint32_t magic = 0;
  int32_t n = 0, cap = 0, na = 0, old_n = 0, need = 0, join = 0, epoch = 0;
  int64_t npairs = 0;
  long steps = 0, rebuilds = 0, team = 0, work = 0;
  double time = 0, pturn = 0, om = 0, tleft = 0;
  TM_CKR(r, magic);
  TM_CKR(r, n);
  TM_CKR(r, cap);
  TM_CKR(r, na);
  TM_CKR(r, old_n);
  TM_CKR(r, need);
  TM_CKR(r, join);
  TM_CKR(r, epoch);
  TM_CKR(r, npairs);
  TM_CKR(r, steps);
  TM_CKR(r, rebuilds);
  TM_CKR(r, team);
  TM_CKR(r, work);
  TM_CKR(r, time);
  TM_CKR(r, pturn);
  TM_CKR(r, om);
  TM_CKR(r, tleft);
  /* everything is checked before the system is touched */
  if (r->bad || magic != DEM_CKPT_MAGIC || n != s->n || cap != s->cap || na != n ||
      old_n < 0 || old_n > n || npairs < 0 || npairs > INT32_MAX ||
      tm_ckr_left(r) != arrays_bytes((size_t)n, (size_t)npairs))
    return TM_EINVAL;
  size_t c = (size_t)n;
  const unsigned char *base = r->p + r->pos;
  const unsigned char *tags = base + c * (32 * 3 + 64 + 8 + 4);
  const unsigned char *starts =
      base + c * (32 * 3 + 64 + 8 + 4 + 4 + 1 + 2 * TM_DEM_WALL_SLOTS + 24 * TM_DEM_WALL_SLOTS +
                  24 + 4);
  /* tags are a permutation of 0..n-1; the list's starts rise to npairs and
   * its partners are indices */
  unsigned char *seen = calloc(c ? c : 1, 1);
  if (!seen) return TM_ENOMEM;
  int ok = 1;
  for (size_t i = 0; i < c && ok; i++) {
    int32_t t;
    memcpy(&t, tags + 4 * i, 4);
    ok = t >= 0 && t < n && !seen[t];
    if (ok) seen[t] = 1;
  }
  free(seen);
  int32_t prev = 0;
  for (size_t i = 0; i <= c && ok; i++) {
    int32_t v;
    memcpy(&v, starts + 4 * i, 4);
    ok = (i == 0 ? v == 0 : v >= prev) && v <= npairs;
    prev = v;
  }
  ok = ok && prev == npairs;
  const unsigned char *js = starts + 4 * (c + 1);
  for (int64_t k = 0; k < npairs && ok; k++) {
    int32_t j;
    memcpy(&j, js + 4 * k, 4);
    ok = j >= 0 && j < n;
  }
  if (!ok) return TM_EINVAL;
  if ((size_t)npairs > s->nb_cap || !s->nb_j) {
    size_t want = (size_t)npairs > 0 ? (size_t)npairs : 1;
    int32_t *nj = realloc(s->nb_j, 4 * want);
    if (!nj) return TM_ENOMEM;
    s->nb_j = nj;
    double *ns = realloc(s->nb_s, 24 * want);
    if (!ns) return TM_ENOMEM;
    s->nb_s = ns;
    s->bytes += 28 * (want - s->nb_cap);
    s->nb_cap = want;
  }
#define DEM_GET_ARRAY(f, per) tm_ckr_get(r, s->f, (size_t)(per) * c);
  DEM_CKPT_ARRAYS(DEM_GET_ARRAY)
#undef DEM_GET_ARRAY
  tm_ckr_get(r, s->nb_start, 4 * (c + 1));
  if (npairs > 0) {
    tm_ckr_get(r, s->nb_j, 4 * (size_t)npairs);
    tm_ckr_get(r, s->nb_s, 24 * (size_t)npairs);
  }
  for (int i = 0; i < n; i++) s->index_of_tag[s->tag[i]] = i;
  s->na = s->na_next = na;
  s->old_n = old_n;
  s->need_rebuild = need;
  s->join_scan = join;
  s->epoch = epoch;
  s->steps = steps;
  s->rebuilds = rebuilds;
  s->team_steps = team;
  s->work = work;
  s->time = time;
  s->passive_turn = pturn;
  s->omega_last = om;
  s->turn_left = tleft;
  /* the band of foreign indices each thread writes (neighbor.c) */
  const int T = s->nthreads;
  for (int t = 0; t < T; t++) {
    int i0 = (int)((long)na * t / T), i1 = (int)((long)na * (t + 1) / T);
    int lo = na, hi = -1;
    for (int i = i0; i < i1; i++)
      for (int k = s->nb_start[i]; k < s->nb_start[i + 1]; k++) {
        int j = s->nb_j[k];
        if (j >= i0 && j < i1) continue;
        if (j < lo) lo = j;
        if (j > hi) hi = j;
      }
    s->span_lo[t] = lo;
    s->span_hi[t] = hi;
  }
  return TM_OK;
}

tm_status dem_ckpt_save_rng(const gsl_rng *g, tm_ckw *w) {
  uint64_t n = gsl_rng_size(g);
  TM_CKW(w, n);
  tm_ckw_put(w, gsl_rng_state(g), (size_t)n);
  return w->failed ? TM_ENOMEM : TM_OK;
}

/* Reads a generator's state into buf (cap bytes); returns its size or 0. */
size_t dem_ckpt_read_rng(const gsl_rng *g, tm_ckr *r, void *buf, size_t cap) {
  uint64_t n = 0;
  if (!TM_CKR(r, n) || n != gsl_rng_size(g) || n > cap || !tm_ckr_get(r, buf, (size_t)n))
    return 0;
  return (size_t)n;
}
