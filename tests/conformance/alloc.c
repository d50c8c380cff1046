/* Counting, failure-injecting allocator for the conformance suite. The test
 * executable is linked with -Wl,--wrap=malloc,calloc,realloc,free, so every
 * call from libtumbler's static objects (and from cJSON, whose hooks point
 * here) lands in __wrap_*. Live blocks are kept in a hash set, so a pointer
 * that some shared library allocated with the real malloc is still freed
 * correctly (it is simply not counted). */
#include "alloc.h"

#include <execinfo.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

void *__real_malloc(size_t n);
void *__real_calloc(size_t k, size_t n);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t k, size_t n);
void *__wrap_realloc(void *p, size_t n);
void __wrap_free(void *p);

/* Open addressing over pointers; 0 = empty, 1 = deleted. The table itself
 * comes from the real allocator and is never counted. */
static uintptr_t *g_tab;
static size_t g_cap, g_used, g_dead;
static long g_live;
static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;
static atomic_long g_calls[2]; /* allocations since conf_alloc_arm, by kind */
static atomic_long g_fail_at;  /* 0 = never fail */
static atomic_int g_fail_kind;
static atomic_int g_fired;

static size_t slot_of(uintptr_t p, size_t cap) {
  uint64_t h = (uint64_t)p * 0x9E3779B97F4A7C15ull;
  return (size_t)(h >> 20) & (cap - 1);
}

static void grow(void) {
  size_t cap = g_cap ? g_cap * 2 : (size_t)1 << 16;
  if (g_cap && g_used - g_dead < g_cap / 4) cap = g_cap; /* just sweep tombstones */
  uintptr_t *t = __real_calloc(cap, sizeof *t);
  if (!t) abort(); /* the test's own bookkeeping: nothing sensible to do */
  for (size_t i = 0; i < g_cap; i++)
    if (g_tab[i] > 1) {
      size_t j = slot_of(g_tab[i], cap);
      while (t[j]) j = (j + 1) & (cap - 1);
      t[j] = g_tab[i];
    }
  __real_free(g_tab);
  g_tab = t;
  g_used -= g_dead;
  g_dead = 0;
  g_cap = cap;
}

static void track(void *p) {
  pthread_mutex_lock(&g_lock);
  if ((g_used + 1) * 2 > g_cap) grow();
  size_t j = slot_of((uintptr_t)p, g_cap);
  while (g_tab[j] > 1) j = (j + 1) & (g_cap - 1);
  if (g_tab[j] == 1)
    g_dead--;
  else
    g_used++;
  g_tab[j] = (uintptr_t)p;
  g_live++;
  pthread_mutex_unlock(&g_lock);
}

/* Removes p if tracked; returns whether it was. */
static int untrack(void *p) {
  int found = 0;
  pthread_mutex_lock(&g_lock);
  if (g_cap) {
    size_t j = slot_of((uintptr_t)p, g_cap);
    while (g_tab[j]) {
      if (g_tab[j] == (uintptr_t)p) {
        g_tab[j] = 1;
        g_dead++;
        g_live--;
        found = 1;
        break;
      }
      j = (j + 1) & (g_cap - 1);
    }
  }
  pthread_mutex_unlock(&g_lock);
  return found;
}

/* Counts one allocation; true if this one is to fail. */
static int should_fail_kind(int kind) {
  long n = atomic_fetch_add(&g_calls[kind], 1) + 1;
  long at = atomic_load(&g_fail_at);
  if (at > 0 && n == at && atomic_load(&g_fail_kind) == kind) {
    atomic_store(&g_fired, 1);
    /* CONF_BACKTRACE=1: where the failing allocation was made (addr2line). */
    if (getenv("CONF_BACKTRACE")) {
      void *pc[16];
      backtrace_symbols_fd(pc, backtrace(pc, 16), 2);
    }
    return 1;
  }
  return 0;
}
static int should_fail(void) { return should_fail_kind(CONF_DIRECT); }

void *__wrap_malloc(size_t n) {
  if (should_fail()) return NULL;
  void *p = __real_malloc(n);
  if (p) track(p);
  return p;
}

void *__wrap_calloc(size_t k, size_t n) {
  if (should_fail()) return NULL;
  void *p = __real_calloc(k, n);
  if (p) track(p);
  return p;
}

void *__wrap_realloc(void *p, size_t n) {
  if (!p) return __wrap_malloc(n);
  if (n == 0) {
    __wrap_free(p);
    return NULL;
  }
  if (should_fail()) return NULL; /* p stays valid, as realloc promises */
  int tracked = untrack(p);
  void *q = __real_realloc(p, n);
  if (q) {
    if (tracked) track(q);
  } else if (tracked) {
    track(p);
  }
  return q;
}

void __wrap_free(void *p) {
  if (!p) return;
  untrack(p);
  __real_free(p);
}

void conf_alloc_arm(int kind, long fail_at) {
  atomic_store(&g_calls[0], 0);
  atomic_store(&g_calls[1], 0);
  atomic_store(&g_fired, 0);
  atomic_store(&g_fail_kind, kind);
  atomic_store(&g_fail_at, fail_at);
}

long conf_alloc_calls(int kind) { return atomic_load(&g_calls[kind]); }
int conf_alloc_fired(void) { return atomic_load(&g_fired); }

long conf_alloc_live(void) {
  pthread_mutex_lock(&g_lock);
  long n = g_live;
  pthread_mutex_unlock(&g_lock);
  return n;
}

static void *hook_malloc(size_t n) {
  if (should_fail_kind(CONF_CJSON)) return NULL;
  void *p = __real_malloc(n);
  if (p) track(p);
  return p;
}
static void hook_free(void *p) { __wrap_free(p); }

void conf_alloc_hook_cjson(void) {
  cJSON_Hooks h = { hook_malloc, hook_free };
  cJSON_InitHooks(&h);
}
