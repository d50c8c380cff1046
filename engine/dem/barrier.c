/* The step loop's barrier. libgomp's barrier either sleeps at once
 * (OMP_WAIT_POLICY=passive: every step pays two futex wake-ups, about 10 % of
 * a two-thread step on the reference drum) or spins for a long time (active:
 * a preempted partner costs the spinner its time slice). This one spins for a
 * bounded time that adapts: it doubles when a sleeping thread's partner came
 * soon after all (the cores are ours, the step was merely unbalanced) and
 * halves when the partner came later than the longest spin after that
 * (another job holds a core: spinning would only give our share of it away). */
#include <limits.h>
#include <stdatomic.h>
#include <time.h>
#ifdef __linux__
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>
#else
#include <sched.h>
#endif
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define DEM_PAUSE() _mm_pause()
#else
#define DEM_PAUSE() ((void)0)
#endif

#include "dem_kernel.h"

/* bounds of the spin before a thread sleeps */
#define DEM_SPIN_MIN_NS 1000L
#define DEM_SPIN_MAX_NS 100000L

static long now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1000000000L + ts.tv_nsec;
}

static void sleep_while(_Atomic int *word, int value) {
#ifdef __linux__
  syscall(SYS_futex, (int *)word, FUTEX_WAIT_PRIVATE, value, NULL, NULL, 0);
#else
  (void)word, (void)value;
  sched_yield();
#endif
}

static void wake_all(_Atomic int *word) {
#ifdef __linux__
  syscall(SYS_futex, (int *)word, FUTEX_WAKE_PRIVATE, INT_MAX, NULL, NULL, 0);
#else
  (void)word;
#endif
}

void dem_barrier_init(dem_barrier *b, int nthreads, long spin_ns) {
  atomic_init(&b->arrived, 0);
  atomic_init(&b->phase, 0);
  atomic_init(&b->sleepers, 0);
  if (spin_ns < DEM_SPIN_MIN_NS || spin_ns > DEM_SPIN_MAX_NS) spin_ns = DEM_SPIN_MAX_NS / 4;
  atomic_init(&b->spin_ns, spin_ns);
  b->nthreads = nthreads;
}

void dem_barrier_wait(dem_barrier *b) {
  /* the phase word flips once per barrier; read it before arriving */
  int phase = atomic_load_explicit(&b->phase, memory_order_acquire);
  if (atomic_fetch_add_explicit(&b->arrived, 1, memory_order_acq_rel) == b->nthreads - 1) {
    atomic_store_explicit(&b->arrived, 0, memory_order_relaxed);
    atomic_store(&b->phase, !phase); /* seq_cst: pairs with the sleepers check */
    if (atomic_load(&b->sleepers) > 0) wake_all(&b->phase);
    return;
  }
  const long limit = atomic_load_explicit(&b->spin_ns, memory_order_relaxed);
  long t0 = 0;
  for (int spin = 0; atomic_load_explicit(&b->phase, memory_order_acquire) == phase; spin++) {
    DEM_PAUSE();
    if ((spin & 31) != 31) continue;
    long t = now_ns();
    if (!t0) t0 = t;
    else if (t - t0 > limit) break;
  }
  if (atomic_load_explicit(&b->phase, memory_order_acquire) != phase) return;
  /* either the last thread sees us counted, or we see its new phase: both
   * sides use sequentially consistent operations on the two words */
  atomic_fetch_add(&b->sleepers, 1);
  while (atomic_load(&b->phase) == phase) sleep_while(&b->phase, phase);
  atomic_fetch_sub(&b->sleepers, 1);
  /* a partner that came within the longest spin after ours ended was merely
   * late: spin longer next time; one that took longer was away (preempted):
   * shorter */
  long waited = now_ns() - t0;
  long next = waited < limit + DEM_SPIN_MAX_NS ? 2 * limit : limit / 2;
  if (next > DEM_SPIN_MAX_NS) next = DEM_SPIN_MAX_NS;
  if (next < DEM_SPIN_MIN_NS) next = DEM_SPIN_MIN_NS;
  atomic_store_explicit(&b->spin_ns, next, memory_order_relaxed);
}
