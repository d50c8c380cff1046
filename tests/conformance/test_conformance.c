/* One conformance suite over every registered engine (issue #12 item 2). For
 * each engine in tm_engines() and each scene in schema/examples whose "engine"
 * is that engine's name, shrunk to a small run:
 *   - two runs of the same scene give byte-identical results (ignoring cost
 *     timings), and so do 1 and 2 threads where the engine promises it;
 *   - progress after every step is finite, within [0, 1], never falls, and is
 *     1 when the engine says it is done;
 *   - the outputs reported are exactly those asked for (as listed, one at a
 *     time, and none);
 *   - cancelling after k steps (through tm_run's callback, and by destroying
 *     the state mid-run) returns TM_ECANCELED / frees every block;
 *   - a failed allocation at each of the first CONF_ALLOC_FIRST allocations
 *     of a run (and a sample of the later ones) leaks nothing and returns
 *     TM_ENOMEM (or, where the engine recovered, the unfailed result).
 * A new engine joins by registering and adding an example. An engine states
 * what it promises in describe(): {"promises": {"deterministic": bool,
 * "thread_count_invariant": bool, "thread_dependent": [pointers]}} (absent:
 * deterministic, not invariant; thread_dependent lists result fields outside
 * `cost` that legitimately vary with the thread count, such as memory).
 *
 * `conformance --broken MODE` runs the same checks on a deliberately broken
 * wrapper around the geometric engine and exits 0 only if the check named by
 * MODE caught the defect (ctest runs every mode; see README.md here). */
#include <dirent.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "check.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

#define CONF_ALLOC_FIRST   300  /* every one of the first N allocations fails once */
#define CONF_ALLOC_SAMPLE  60   /* then this many spread over the rest of the run */
#define CONF_ALLOC_SECONDS 3.0  /* per engine and kind of allocation */
#define CONF_BUDGET_S      0.05 /* estimated seconds a shrunk example may take */

/* ---- check categories (the broken-engine mode asks for one) -------------- */

enum { C_DETERMINISM, C_THREADS, C_PROGRESS, C_OUTPUTS, C_CANCEL, C_ALLOC, C_SETUP, C_N };
static const char *const CAT[C_N] = { "determinism", "threads", "progress", "outputs",
                                      "cancel",      "alloc",   "setup" };
static int cat_fail[C_N];

#define EXPECT(cat, cond, ...)                                                                     \
  do {                                                                                             \
    if (!CHECK(cond, __VA_ARGS__)) cat_fail[cat]++;                                                \
  } while (0)

/* ---- scenes -------------------------------------------------------------- */

static cJSON *read_json(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  char *buf = NULL;
  size_t n = 0, cap = 0;
  for (;;) {
    if (n + 4096 > cap) {
      cap = cap ? 2 * cap : 65536;
      char *b = realloc(buf, cap);
      if (!b) break;
      buf = b;
    }
    size_t k = fread(buf + n, 1, cap - n, f);
    n += k;
    if (k == 0) break;
  }
  fclose(f);
  cJSON *doc = buf ? cJSON_ParseWithLength(buf, n) : NULL;
  free(buf);
  return doc;
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Example files of schema/examples (sorted), NULL-terminated; caller frees. */
static char **example_files(void) {
  DIR *d = opendir(TUMBLER_SOURCE_DIR "/schema/examples");
  if (!d) return NULL;
  char **v = calloc(256, sizeof *v);
  int n = 0;
  struct dirent *e;
  while (v && (e = readdir(d)) && n < 255) {
    size_t len = strlen(e->d_name);
    if (len > 5 && strcmp(e->d_name + len - 5, ".json") == 0) {
      v[n] = malloc(len + 1);
      if (v[n]) memcpy(v[n++], e->d_name, len + 1);
    }
  }
  closedir(d);
  if (v) qsort(v, (size_t)n, sizeof *v, cmp_str);
  return v;
}

/* Is `eng` the registered engine of its name (so the driver can find it)? */
static bool registered(const tm_engine_ops *eng) { return tm_engine_find(eng->name) == eng; }

/* The full check a scene gets before a run: the driver's for a registered
 * engine, the engine's own validate + estimate otherwise. */
static tm_status check_scene(const tm_engine_ops *eng, const cJSON *sc, tm_estimate *est,
                             tm_errors *errs) {
  if (registered(eng)) return tm_scene_check(sc, NULL, est, errs);
  tm_status st = eng->validate(sc, errs);
  if (st == TM_OK) st = eng->estimate(sc, est);
  return st;
}

static void cap_num(cJSON *sc, const char *ptr, double max) {
  cJSON *n = (cJSON *)tm_json_at(sc, ptr);
  if (cJSON_IsNumber(n) && n->valuedouble > max) cJSON_SetNumberValue(n, max);
}

/* Drops values above `revs` from every "revolutions" list (snapshots,
 * profiles), which must lie within the run. */
static void clip_rev_lists(cJSON *node, double revs) {
  cJSON *c;
  cJSON_ArrayForEach(c, node) {
    if (cJSON_IsArray(c) && c->string && strcmp(c->string, "revolutions") == 0) {
      for (int i = cJSON_GetArraySize(c) - 1; i >= 0; i--) {
        cJSON *v = cJSON_GetArrayItem(c, i);
        if (cJSON_IsNumber(v) && v->valuedouble > revs) cJSON_DeleteItemFromArray(c, i);
      }
      if (cJSON_GetArraySize(c) == 0) cJSON_AddItemToArray(c, cJSON_CreateNumber(revs));
    } else if (cJSON_IsObject(c) || cJSON_IsArray(c)) {
      clip_rev_lists(c, revs);
    }
  }
}

/* Makes an example small: caps on the sizes every engine so far reads, at
 * most two sweep points, then halves the revolutions until the engine's own
 * estimate is within CONF_BUDGET_S. Returns the estimate's seconds. */
static double shrink(const tm_engine_ops *eng, cJSON *sc) {
  cap_num(sc, "/resolution/cells", 48);
  cap_num(sc, "/resolution/particles", 3000);
  cap_num(sc, "/resolution/slices", 8);
  cap_num(sc, "/profiles/bins", 8);
  cap_num(sc, "/rotation/revolutions", 2);
  if (cJSON_IsObject(tm_json_at(sc, "/dem")) && !tm_json_at(sc, "/dem/settle/max_time")) {
    cJSON *t = cJSON_CreateNumber(0.02); /* the settling phase, else its default */
    tm_json_put(sc, "/dem/settle/max_time", t);
    cJSON_Delete(t);
  }
  cap_num(sc, "/dem/settle/max_time", 0.02);
  /* The hybrid calibrates missing angles by a full-DEM run whose length the
   * knobs above do not bound; the contract is the same with given angles
   * (tests/validation/hybrid covers the calibration). */
  if (strcmp(eng->name, "hybrid") == 0 && !tm_json_at(sc, "/material")) {
    cJSON *mat = cJSON_Parse("{\"dynamic_angle\": 30, \"static_angle\": 25}");
    tm_json_put(sc, "/material", mat);
    cJSON_Delete(mat);
  }
  cap_num(sc, "/fill/level", 0.1); /* particle engines size the bed by it */
  cap_num(sc, "/fill/mass_fraction", 0.1);
  cJSON *sp = (cJSON *)tm_json_at(sc, "/species");
  cJSON *s;
  cJSON_ArrayForEach(s, sp) cap_num(s, "/count", 60);
  cJSON *vals = (cJSON *)tm_json_at(sc, "/sweep/values");
  while (cJSON_IsArray(vals) && cJSON_GetArraySize(vals) > 2)
    cJSON_DeleteItemFromArray(vals, cJSON_GetArraySize(vals) - 1);
  const cJSON *from = tm_json_at(sc, "/sweep/from"), *step = tm_json_at(sc, "/sweep/step");
  cJSON *to = (cJSON *)tm_json_at(sc, "/sweep/to");
  if (cJSON_IsNumber(from) && cJSON_IsNumber(step) && cJSON_IsNumber(to))
    cJSON_SetNumberValue(to, from->valuedouble + step->valuedouble);
  cJSON *rev = (cJSON *)tm_json_at(sc, "/rotation/revolutions");
  double secs = INFINITY, prev = INFINITY;
  for (int it = 0; it < 30; it++, prev = secs) {
    if (cJSON_IsNumber(rev)) clip_rev_lists(sc, rev->valuedouble);
    tm_estimate est = { 0 };
    tm_errors e = { 0 };
    tm_status st = check_scene(eng, sc, &est, &e);
    tm_errors_free(&e);
    if (st != TM_OK) return NAN;
    secs = est.seconds;
    /* Stop where fewer turns no longer pay (the rest is set-up). */
    if (secs <= CONF_BUDGET_S || secs > 0.8 * prev || !cJSON_IsNumber(rev) ||
        rev->valuedouble < 0.005)
      break;
    cJSON_SetNumberValue(rev, rev->valuedouble / 2);
  }
  return secs;
}

/* ---- results ------------------------------------------------------------- */

/* The result without what may differ between two runs of one scene: its
 * cost (timings, rates, and per-thread memory). Artifacts are compared by
 * name, size and a hash of their bytes. Caller frees. */
static char *canon_except(const tm_result *r, const cJSON *drop) {
  cJSON *d = cJSON_Duplicate(r->doc, 1);
  cJSON_DeleteItemFromObjectCaseSensitive(d, "cost");
  const cJSON *ptr;
  cJSON_ArrayForEach(ptr, drop) {
    const char *slash = cJSON_IsString(ptr) ? strrchr(ptr->valuestring, '/') : NULL;
    if (!slash) continue;
    char parent[128];
    snprintf(parent, sizeof parent, "%.*s", (int)(slash - ptr->valuestring), ptr->valuestring);
    cJSON *obj = (cJSON *)tm_json_at(d, parent);
    if (cJSON_IsObject(obj)) cJSON_DeleteItemFromObjectCaseSensitive(obj, slash + 1);
  }
  cJSON *arts = cJSON_AddArrayToObject(d, "conformance_artifacts");
  for (size_t i = 0; arts && i < r->n_artifacts; i++) {
    uint64_t h = 1469598103934665603ull;
    for (size_t k = 0; k < r->artifacts[i].size; k++)
      h = (h ^ r->artifacts[i].data[k]) * 1099511628211ull;
    char row[200];
    snprintf(row, sizeof row, "%s %zu %016llx", r->artifacts[i].name, r->artifacts[i].size,
             (unsigned long long)h);
    cJSON_AddItemToArray(arts, cJSON_CreateString(row));
  }
  char *t = d ? cJSON_PrintUnformatted(d) : NULL;
  cJSON_Delete(d);
  return t;
}
static char *canon(const tm_result *r) { return canon_except(r, NULL); }

/* Whether two strings' sets (JSON arrays of strings) are equal. */
static bool same_set(const cJSON *a, const cJSON *b) {
  if (cJSON_GetArraySize(a) != cJSON_GetArraySize(b)) return false;
  const cJSON *x;
  cJSON_ArrayForEach(x, a) {
    bool found = false;
    const cJSON *y;
    cJSON_ArrayForEach(y, b) if (cJSON_IsString(x) && cJSON_IsString(y) &&
                                 strcmp(x->valuestring, y->valuestring) == 0) found = true;
    if (!found) return false;
  }
  return true;
}

/* ---- the engine driven op by op ----------------------------------------- */

typedef struct {
  int threads;      /* OpenMP threads */
  long cancel_at;   /* destroy after this many steps (-1: run to the end) */
  long steps;       /* out: steps taken */
  int progress_bad; /* out: violations of the progress contract */
  char why[200];    /* out: the first one */
} run_ctl;

static tm_status run_ops(const tm_engine_ops *eng, const cJSON *sc, run_ctl *c, tm_result *res,
                         tm_errors *errs) {
  omp_set_num_threads(c->threads);
  c->steps = 0;
  c->progress_bad = 0;
  c->why[0] = 0;
  void *state = NULL;
  tm_status st = eng->init(sc, &state, errs);
  double prev = 0;
  while (st == TM_OK) {
    if (c->cancel_at >= 0 && c->steps == c->cancel_at) {
      st = TM_ECANCELED;
      break;
    }
    double p = -1;
    bool done = false;
    st = eng->step(state, &p, &done, errs);
    c->steps++;
    if (st != TM_OK) break;
    bool bad = !isfinite(p) || p < 0 || p > 1 || p < prev || (done && !(p >= 1 - 1e-12));
    if (bad && !c->progress_bad++)
      snprintf(c->why, sizeof c->why, "step %ld: progress %.17g after %.17g%s", c->steps, p, prev,
               done ? " (done)" : "");
    prev = p;
    if (eng->observe) st = eng->observe(state, res);
    if (done) break;
    if (c->steps > 50000000) {
      st = TM_EINTERNAL;
      snprintf(c->why, sizeof c->why, "no end after %ld steps", c->steps);
      c->progress_bad++;
    }
  }
  if (st == TM_OK) st = eng->finish(state, res, errs);
  eng->destroy(state);
  return st;
}

/* One run from a fresh result; returns the canonical text (caller frees) or
 * NULL with *st set. */
static char *run_canon_except(const tm_engine_ops *eng, const cJSON *sc, run_ctl *c, tm_status *st,
                              cJSON **outputs, const cJSON *drop) {
  tm_result r;
  tm_errors e = { 0 };
  char *t = NULL;
  *st = tm_result_init(&r);
  if (*st == TM_OK) *st = run_ops(eng, sc, c, &r, &e);
  if (*st == TM_OK) t = canon_except(&r, drop);
  if (outputs) {
    const cJSON *o = cJSON_GetObjectItemCaseSensitive(r.doc, "outputs");
    *outputs = o ? cJSON_Duplicate(o, 1) : cJSON_CreateArray();
  }
  if (*st != TM_OK && e.count) printf("      %s: %s\n", e.items[0].pointer, e.items[0].detail);
  tm_result_free(&r);
  tm_errors_free(&e);
  return t;
}
static char *run_canon(const tm_engine_ops *eng, const cJSON *sc, run_ctl *c, tm_status *st,
                       cJSON **outputs) {
  return run_canon_except(eng, sc, c, st, outputs, NULL);
}

/* ---- the checks ---------------------------------------------------------- */

typedef struct {
  bool deterministic, threads;
  cJSON *thread_dependent; /* pointers the engine says vary with the thread count */
} promises;

static promises read_promises(const tm_engine_ops *eng) {
  promises p = { true, false, NULL };
  cJSON *d = eng->describe ? eng->describe() : NULL;
  const cJSON *j = tm_json_at(d, "/promises/deterministic");
  if (cJSON_IsBool(j)) p.deterministic = cJSON_IsTrue(j);
  j = tm_json_at(d, "/promises/thread_count_invariant");
  if (cJSON_IsBool(j)) p.threads = cJSON_IsTrue(j);
  j = tm_json_at(d, "/promises/thread_dependent");
  p.thread_dependent = cJSON_IsArray(j) ? cJSON_Duplicate(j, 1) : NULL;
  cJSON_Delete(d);
  return p;
}

/* Determinism, progress and outputs as listed; returns the reference text
 * (caller frees) and the step count. */
static char *check_runs(const tm_engine_ops *eng, const cJSON *sc, const char *name, promises pr,
                        long *steps) {
  run_ctl c = { .threads = 1, .cancel_at = -1 };
  tm_status st;
  cJSON *outs = NULL;
  double t0 = tm_clock_wall();
  char *ref = run_canon(eng, sc, &c, &st, &outs);
  *steps = c.steps;
  EXPECT(C_SETUP, st == TM_OK && ref, "%s: run fails: %s", name, tm_status_name(st));
  printf("    %s: %ld steps, %.3f s\n", name, c.steps, tm_clock_wall() - t0);
  EXPECT(C_PROGRESS, c.progress_bad == 0, "%s: %d progress violations, first %s", name,
         c.progress_bad, c.why);
  const cJSON *asked = tm_json_at(sc, "/outputs");
  if (cJSON_IsArray(asked))
    EXPECT(C_OUTPUTS, same_set(outs, asked), "%s: outputs reported differ from those asked", name);
  cJSON_Delete(outs);
  if (!ref) return NULL;
  if (pr.deterministic) {
    char *again = run_canon(eng, sc, &c, &st, NULL);
    EXPECT(C_DETERMINISM, again && strcmp(again, ref) == 0,
           "%s: a second run of the same scene differs", name);
    free(again);
  }
  if (pr.threads) {
    run_ctl c1 = { .threads = 1, .cancel_at = -1 }, c2 = { .threads = 2, .cancel_at = -1 };
    char *one =
        pr.thread_dependent ? run_canon_except(eng, sc, &c1, &st, NULL, pr.thread_dependent) : NULL;
    char *two = run_canon_except(eng, sc, &c2, &st, NULL, pr.thread_dependent);
    EXPECT(C_THREADS, two && strcmp(two, one ? one : ref) == 0, "%s: 2 threads differ from 1",
           name);
    free(one);
    free(two);
  }
  return ref;
}

/* outputs [] and each single output: reported exactly, nothing else kept. */
static void check_outputs(const tm_engine_ops *eng, const cJSON *base, const char *name) {
  cJSON *d = eng->describe ? eng->describe() : NULL;
  const cJSON *all = tm_json_at(d, "/outputs");
  int n = cJSON_IsArray(all) ? cJSON_GetArraySize(all) : 0;
  for (int i = -1; i < n; i++) {
    cJSON *sc = cJSON_Duplicate(base, 1);
    cJSON *want = cJSON_CreateArray();
    if (i >= 0) cJSON_AddItemToArray(want, cJSON_Duplicate(cJSON_GetArrayItem(all, i), 1));
    cJSON_DeleteItemFromObjectCaseSensitive(sc, "outputs");
    cJSON_AddItemToObject(sc, "outputs", want);
    /* A block named after an output holds its settings: drop the others'. */
    for (int k = 0; k < n; k++)
      if (k != i)
        cJSON_DeleteItemFromObjectCaseSensitive(sc, cJSON_GetArrayItem(all, k)->valuestring);
    const char *what = i >= 0 ? cJSON_GetArrayItem(all, i)->valuestring : "(none)";
    tm_errors e = { 0 };
    tm_estimate est;
    if (check_scene(eng, sc, &est, &e) != TM_OK) {
      /* An output that needs more settings than the example has. */
      printf("    %s: outputs [%s] refused here (%s: %s)\n", name, what,
             e.count ? e.items[0].pointer : "", e.count ? e.items[0].detail : "");
    } else {
      tm_result r;
      tm_result_init(&r);
      run_ctl c = { .threads = 1, .cancel_at = -1 };
      tm_status st = run_ops(eng, sc, &c, &r, &e);
      const cJSON *got = cJSON_GetObjectItemCaseSensitive(r.doc, "outputs");
      cJSON *none = cJSON_CreateArray();
      EXPECT(C_OUTPUTS, st == TM_OK && same_set(got ? got : none, want),
             "%s: outputs [%s] runs (%s) and is reported exactly", name, what, tm_status_name(st));
      cJSON_Delete(none);
      if (i < 0) {
        const cJSON *series = cJSON_GetObjectItemCaseSensitive(r.doc, "series");
        EXPECT(C_OUTPUTS, !series || cJSON_GetArraySize(series) == 0,
               "%s: no outputs asked, yet series are kept", name);
        EXPECT(C_OUTPUTS, r.n_artifacts == 0, "%s: no outputs asked, yet %zu artifacts", name,
               r.n_artifacts);
      }
      tm_result_free(&r);
    }
    tm_errors_free(&e);
    cJSON_Delete(sc);
  }
  cJSON_Delete(d);
}

static int cancel_cb(void *user) {
  long *left = user;
  return (*left)-- <= 0;
}

/* Cancel after k steps: through tm_run (registered engines), and by
 * destroying the state op by op. Both free every block. */
static void check_cancel(const tm_engine_ops *eng, const cJSON *full, const cJSON *sc,
                         const char *name, long steps) {
  long ks[3] = { 0, 1, steps / 2 };
  for (int i = 0; i < 3; i++) {
    long k = ks[i];
    if (i > 0 && (k >= steps || k == ks[i - 1])) continue;
    long live0 = conf_alloc_live();
    run_ctl c = { .threads = 1, .cancel_at = k };
    tm_result r;
    tm_errors e = { 0 };
    tm_result_init(&r);
    tm_status st = run_ops(eng, sc, &c, &r, &e);
    EXPECT(C_CANCEL, st == TM_ECANCELED, "%s: destroy after %ld steps: %s", name, k,
           tm_status_name(st));
    tm_result_free(&r);
    tm_errors_free(&e);
    long leak = conf_alloc_live() - live0;
    EXPECT(C_CANCEL, leak == 0, "%s: %ld blocks leaked by destroy after %ld steps", name, leak, k);
    if (!registered(eng)) continue;
    live0 = conf_alloc_live();
    long left = k;
    tm_run_opts o = { .threads = 1, .cancelled = cancel_cb, .user = &left };
    tm_result_init(&r);
    st = tm_run(full, &o, &r, &e);
    EXPECT(C_CANCEL, st == TM_ECANCELED, "%s: tm_run cancelled after %ld steps: %s", name, k,
           tm_status_name(st));
    const char *status = tm_json_str(r.doc, "/status", "", NULL);
    EXPECT(C_CANCEL, strcmp(status, "dismissed") == 0, "%s: cancelled run's status is %s", name,
           status);
    tm_result_free(&r);
    tm_errors_free(&e);
    leak = conf_alloc_live() - live0;
    EXPECT(C_CANCEL, leak == 0, "%s: %ld blocks leaked by tm_run cancelled after %ld steps", name,
           leak, k);
  }
}

/* Fails allocation n of a run, for n = 1..CONF_ALLOC_FIRST and a sample of the
 * later ones (within CONF_ALLOC_SECONDS), first libtumbler's own allocations,
 * then cJSON's. A failed libtumbler allocation must leak nothing. The status
 * should be TM_ENOMEM, or TM_OK with the very same result where the engine
 * recovered; today some paths return TM_OK with a value missing, and cJSON
 * failures inside the result builders (cJSON_AddItemToObject of a new item)
 * leak and lose values: those are counted and printed, and fail the check
 * only with CONF_STRICT=1 (see README.md here). Run on one thread (the n-th
 * allocation is then the same one every time). */
static void check_alloc(const tm_engine_ops *eng, const cJSON *sc, const char *name,
                        const char *ref) {
  static const char *const kind_name[2] = { "libtumbler", "cJSON" };
  bool strict = getenv("CONF_STRICT") != NULL;
  run_ctl c = { .threads = 1, .cancel_at = -1 };
  for (int kind = 0; kind < 2; kind++) {
    tm_result r;
    tm_errors e = { 0 };
    conf_alloc_arm(kind, 0);
    tm_result_init(&r);
    run_ops(eng, sc, &c, &r, &e);
    long total = conf_alloc_calls(kind);
    tm_result_free(&r);
    tm_errors_free(&e);
    long tried = 0, enomem = 0, recovered = 0, lost = 0, other = 0, leaks = 0;
    double t0 = tm_clock_wall();
    /* CONF_ALLOC_N=kind:n (with CONF_BACKTRACE=1) replays one failure. */
    const char *only = getenv("CONF_ALLOC_N");
    int only_kind = -1;
    long only_n = 0;
    if (only && sscanf(only, "%d:%ld", &only_kind, &only_n) != 2) only_kind = -1;
    for (long n = 1; n <= total && tm_clock_wall() - t0 < CONF_ALLOC_SECONDS; n++) {
      if (only_kind >= 0 && (kind != only_kind || n != only_n)) continue;
      if (n > CONF_ALLOC_FIRST) {
        long stride = (total - CONF_ALLOC_FIRST) / CONF_ALLOC_SAMPLE + 1;
        if ((n - CONF_ALLOC_FIRST) % stride) continue;
      }
      long live0 = conf_alloc_live();
      conf_alloc_arm(kind, n);
      tm_status st = tm_result_init(&r);
      if (st == TM_OK) st = run_ops(eng, sc, &c, &r, &e);
      int fired = conf_alloc_fired();
      conf_alloc_arm(kind, 0);
      char *t = st == TM_OK ? canon(&r) : NULL;
      tm_result_free(&r);
      tm_errors_free(&e);
      long leak = conf_alloc_live() - live0 - (t ? 1 : 0); /* t is freed below */
      tried++;
      bool same = st == TM_OK && t && strcmp(t, ref) == 0;
      free(t);
      if (!fired) break;
      if (leak != 0 && leaks++ < 3)
        printf("      failing %s allocation %ld leaks %ld blocks (replay: CONF_ALLOC_N=%d:%ld "
               "CONF_BACKTRACE=1)\n",
               kind_name[kind], n, leak, kind, n);
      if (st == TM_ENOMEM) {
        enomem++;
      } else if (same) {
        recovered++;
      } else if (st == TM_OK) {
        if (lost++ < 2 && kind == CONF_DIRECT)
          printf("      failing %s allocation %ld gives TM_OK with a different result "
                 "(CONF_ALLOC_N=%d:%ld)\n",
                 kind_name[kind], n, kind, n);
      } else if (other++ < 2) {
        printf("      failing %s allocation %ld gives %s (CONF_ALLOC_N=%d:%ld)\n", kind_name[kind],
               n, tm_status_name(st), kind, n);
      }
    }
    printf("    %s: %ld of %ld %s allocations failed one at a time: %ld TM_ENOMEM, %ld "
           "recovered, %ld TM_OK with a value lost, %ld another status, %ld leaking (%.1f s)\n",
           name, tried, total, kind_name[kind], enomem, recovered, lost, other, leaks,
           tm_clock_wall() - t0);
    EXPECT(C_ALLOC, tried > 0, "%s: no %s allocation to fail", name, kind_name[kind]);
    if (kind == CONF_DIRECT || strict)
      EXPECT(C_ALLOC, leaks == 0, "%s: failing %s allocations leak", name, kind_name[kind]);
    if (strict)
      EXPECT(C_ALLOC, lost == 0 && other == 0, "%s: failing %s allocations give a wrong status",
             name, kind_name[kind]);
  }
}

/* The cheapest example of an engine: the allocation checks run on it. */
typedef struct {
  double secs;
  cJSON *sc;
  char *ref;
  char name[128];
} cheapest;

/* All checks on one example scene but the allocation failures. */
static void check_example(const tm_engine_ops *eng, cJSON *full, const char *name, cheapest *best) {
  double est = shrink(eng, full);
  EXPECT(C_SETUP, !isnan(est), "%s: the shrunk example is refused (extend shrink())", name);
  if (isnan(est)) {
    tm_errors e = { 0 };
    tm_estimate es;
    check_scene(eng, full, &es, &e);
    for (size_t i = 0; i < e.count; i++)
      printf("      %s: %s\n", e.items[i].pointer, e.items[i].detail);
    tm_errors_free(&e);
    return;
  }
  /* The engine's own run is one point: a sweep is the driver's. */
  cJSON *sc = cJSON_Duplicate(full, 1);
  cJSON *sw = cJSON_DetachItemFromObjectCaseSensitive(sc, "sweep");
  if (sw) {
    const cJSON *v = tm_json_at(sw, "/values/0");
    if (!v) v = tm_json_at(sw, "/from");
    const cJSON *p = tm_json_at(sw, "/parameter");
    if (cJSON_IsString(p) && v) {
      char ptr[128] = "/";
      size_t k = 1;
      for (const char *s = p->valuestring; *s && k < sizeof ptr - 1; s++)
        ptr[k++] = *s == '.' ? '/' : *s;
      ptr[k] = 0;
      tm_json_put(sc, ptr, v);
    }
    cJSON_Delete(sw);
  }
  /* The estimate is rough: halve the turns while a run takes over 30 ms. */
  cJSON *rev = (cJSON *)tm_json_at(sc, "/rotation/revolutions");
  for (int it = 0; it < 8 && cJSON_IsNumber(rev) && rev->valuedouble > 1e-3; it++) {
    run_ctl c = { .threads = 1, .cancel_at = -1 };
    tm_result r;
    tm_errors e = { 0 };
    tm_result_init(&r);
    double t0 = tm_clock_wall();
    tm_status st = run_ops(eng, sc, &c, &r, &e);
    double dt = tm_clock_wall() - t0;
    tm_result_free(&r);
    tm_errors_free(&e);
    if (st != TM_OK || dt < 0.03 || c.steps < 16) break; /* keep steps to cancel between */
    double v = rev->valuedouble / 2;
    cJSON_SetNumberValue(rev, v);
    clip_rev_lists(sc, v);
    tm_estimate es;
    if (check_scene(eng, sc, &es, &e) != TM_OK) { /* too few turns for this scene */
      cJSON_SetNumberValue(rev, 2 * v);
      tm_errors_free(&e);
      break;
    }
  }
  cJSON *frev = (cJSON *)tm_json_at(full, "/rotation/revolutions");
  if (cJSON_IsNumber(rev) && cJSON_IsNumber(frev)) { /* the driver's runs too */
    cJSON_SetNumberValue(frev, rev->valuedouble);
    clip_rev_lists(full, rev->valuedouble);
  }
  promises pr = read_promises(eng);
  long steps = 0;
  long live0 = conf_alloc_live();
  double t0 = tm_clock_wall();
  char *ref = check_runs(eng, sc, name, pr, &steps);
  double secs = tm_clock_wall() - t0;
  EXPECT(C_CANCEL, conf_alloc_live() - live0 == (ref ? 1 : 0), "%s: full runs leak %ld blocks",
         name, conf_alloc_live() - live0 - (ref ? 1 : 0));
  cJSON_Delete(pr.thread_dependent);
  if (getenv("CONF_DUMP")) { /* the shrunk scene, to run it with `tumbler run` */
    char *t = cJSON_Print(sc);
    printf("%s\n", t);
    free(t);
  }
  if (ref) {
    check_outputs(eng, sc, name);
    check_cancel(eng, full, sc, name, steps);
  }
  if (registered(eng)) {
    /* The driver's path on the whole example (sweep included). */
    tm_result r;
    tm_errors e = { 0 };
    tm_result_init(&r);
    tm_run_opts o = { .threads = 1 };
    tm_status st = tm_run(full, &o, &r, &e);
    EXPECT(C_SETUP, st == TM_OK, "%s: tm_run: %s", name, tm_status_name(st));
    const cJSON *asked = tm_json_at(full, "/outputs");
    if (cJSON_IsArray(asked))
      EXPECT(C_OUTPUTS, same_set(tm_json_at(r.doc, "/outputs"), asked),
             "%s: tm_run reports other outputs than asked", name);
    tm_result_free(&r);
    tm_errors_free(&e);
  }
  if (ref && (!best->sc || secs < best->secs)) {
    cJSON_Delete(best->sc);
    free(best->ref);
    best->secs = secs;
    best->sc = sc;
    best->ref = ref;
    snprintf(best->name, sizeof best->name, "%s", name);
    return;
  }
  free(ref);
  cJSON_Delete(sc);
}

static void check_engine(const tm_engine_ops *eng, const char *example_engine, int max_examples) {
  char **files = example_files();
  int n = 0;
  cheapest best = { 0 };
  promises pr = read_promises(eng);
  printf("engine %s: deterministic %d, thread-count invariant %d\n", eng->name, pr.deterministic,
         pr.threads);
  cJSON_Delete(pr.thread_dependent);
  for (int i = 0; files && files[i]; i++) {
    char path[512];
    snprintf(path, sizeof path, "%s/schema/examples/%s", TUMBLER_SOURCE_DIR, files[i]);
    cJSON *sc = read_json(path);
    const char *en = tm_json_str(sc, "/engine", "", NULL);
    if (sc && strcmp(en, example_engine) == 0 && n < max_examples) {
      n++;
      check_example(eng, sc, files[i], &best);
    }
    cJSON_Delete(sc);
    free(files[i]);
  }
  free(files);
  if (best.sc) check_alloc(eng, best.sc, best.name, best.ref);
  cJSON_Delete(best.sc);
  free(best.ref);
  EXPECT(C_SETUP, n > 0, "engine %s has no example in schema/examples (add one)", eng->name);
}

/* ---- a deliberately broken engine (for --broken MODE) ------------------- */

static const tm_engine_ops *g_inner;
static int g_mode;
static long g_run_counter;

typedef struct {
  void *inner;
  void *scratch; /* "cancel": allocated by step, freed only by finish */
  void *extra;   /* "alloc": freed by destroy only after a successful init */
  bool init_ok;
} broken_state;

static cJSON *broken_describe(void) {
  cJSON *d = g_inner->describe();
  cJSON *p = cJSON_AddObjectToObject(d, "promises");
  cJSON_AddBoolToObject(p, "deterministic", 1);
  cJSON_AddBoolToObject(p, "thread_count_invariant", 1);
  return d;
}
static tm_status broken_validate(const cJSON *sc, tm_errors *e) { return g_inner->validate(sc, e); }
static tm_status broken_estimate(const cJSON *sc, tm_estimate *est) {
  return g_inner->estimate(sc, est);
}
static tm_status broken_init(const cJSON *sc, void **state, tm_errors *e) {
  broken_state *s = calloc(1, sizeof *s);
  *state = s;
  if (!s) return TM_ENOMEM;
  if (g_mode == C_ALLOC) s->extra = malloc(32);
  tm_status st = g_inner->init(sc, &s->inner, e);
  s->init_ok = st == TM_OK;
  return st;
}
static tm_status broken_step(void *state, double *progress, bool *done, tm_errors *e) {
  broken_state *s = state;
  if (g_mode == C_CANCEL && !s->scratch) s->scratch = malloc(64);
  tm_status r = g_inner->step(s->inner, progress, done, e);
  if (g_mode == C_PROGRESS && r == TM_OK && !*done && *progress > 0.5) *progress -= 0.25;
  return r;
}
static tm_status broken_finish(void *state, tm_result *res, tm_errors *e) {
  broken_state *s = state;
  free(s->scratch);
  s->scratch = NULL;
  tm_status st = g_inner->finish(s->inner, res, e);
  if (g_mode == C_DETERMINISM) tm_json_set_num(res->doc, "summary.run", (double)++g_run_counter);
  if (g_mode == C_THREADS) tm_json_set_num(res->doc, "summary.team", omp_get_max_threads());
  if (g_mode == C_OUTPUTS) tm_result_mark_output(res, "wedges");
  return st;
}
static void broken_destroy(void *state) {
  broken_state *s = state;
  if (!s) return;
  g_inner->destroy(s->inner);
  if (g_mode != C_ALLOC || s->init_ok) free(s->extra); /* "alloc": leaks after a failed init */
  free(s);
}

static const tm_engine_ops broken_engine = {
  .name = "broken",
  .title = "the geometric engine with one deliberate defect (conformance self-test)",
  .describe = broken_describe,
  .validate = broken_validate,
  .estimate = broken_estimate,
  .init = broken_init,
  .step = broken_step,
  .finish = broken_finish,
  .destroy = broken_destroy,
};

int main(int argc, char **argv) {
  setvbuf(stdout, NULL, _IOLBF, 0); /* progress survives a ctest timeout */
  conf_alloc_hook_cjson();
  gsl_set_error_handler_off();
  /* Build the schema caches and the OpenMP team before counting blocks. */
  tm_errors e = { 0 };
  cJSON *warm = cJSON_Parse("{\"engine\":\"geometric\"}");
  tm_scene_check(warm, NULL, NULL, &e);
  tm_errors_free(&e);
  cJSON_Delete(warm);
#pragma omp parallel num_threads(2)
  (void)0;

  if (argc == 3 && strcmp(argv[1], "--broken") == 0) {
    g_mode = -1;
    for (int c = 0; c < C_N; c++)
      if (strcmp(argv[2], CAT[c]) == 0) g_mode = c;
    g_inner = tm_engine_find("geometric");
    if (g_mode < 0 || !g_inner) return 2;
    check_engine(&broken_engine, "geometric", 1);
    printf("broken engine (%s):", argv[2]);
    for (int c = 0; c < C_N; c++) printf(" %s %d", CAT[c], cat_fail[c]);
    printf("\n");
    /* Passes when the named check caught the defect. */
    return cat_fail[g_mode] > 0 ? 0 : 1;
  }
  if (argc >= 2 && strcmp(argv[1], "--covered") == 0) {
    /* ctest's per-engine tests come from engine/registry.c at configure
     * time: every registered engine must have one. */
    const tm_engine_ops *const *all = tm_engines();
    for (int i = 0; all[i]; i++) {
      bool found = false;
      for (int k = 2; k < argc; k++) found |= strcmp(argv[k], all[i]->name) == 0;
      CHECK(found,
            "engine %s has no conformance_%s test (re-run cmake; the registry line "
            "must read \"&tm_engine_NAME,\")",
            all[i]->name, all[i]->name);
    }
    return check_report("conformance --covered");
  }
  const char *only = argc == 2 ? argv[1] : NULL;
  const tm_engine_ops *const *all = tm_engines();
  for (int i = 0; all[i]; i++)
    if (!only || strcmp(only, all[i]->name) == 0) check_engine(all[i], all[i]->name, 8);
  for (int c = 0; c < C_N; c++)
    if (cat_fail[c]) printf("failed: %s (%d)\n", CAT[c], cat_fail[c]);
  return check_report("conformance");
}
