/* Parent jobs and their children (see children.h). The studies in progress
 * live in a small table keyed by the parent's seq, under one mutex; the
 * numerics are libtumbler's (tumbler/study.h). A child that ends puts its
 * stored result into its study; when a batch is all back the study is asked
 * for the next one, whose children are inserted in one transaction and
 * queued as ordinary jobs. */
#include "children.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "jobs.h"
#include "metrics.h"
#include "sse.h"
#include "pipeline.h"
#include "tumbler/json.h"
#include "tumbler/study.h"
#include "util.h"

typedef struct {
  int64_t seq;      /* the parent */
  tm_study *study;
  int64_t *child;   /* seq of child i, 0 until inserted */
  int n_child, cap_child;
  double t0;        /* monotonic time the study was (re)built here */
  cJSON *body;      /* the parent's request (for its event watchers) */
} study_entry;

struct srv_children {
  pthread_mutex_t mu;
  srv_store *store;
  struct srv_jobs *jobs;
  study_entry *e;
  int n, cap;
};

srv_children *srv_children_create(srv_store *store, struct srv_jobs *jobs) {
  srv_children *c = calloc(1, sizeof *c);
  if (!c) return NULL;
  pthread_mutex_init(&c->mu, NULL);
  c->store = store;
  c->jobs = jobs;
  return c;
}

static void entry_free(study_entry *e) {
  tm_study_destroy(e->study);
  free(e->child);
  cJSON_Delete(e->body);
}

void srv_children_destroy(srv_children *c) {
  if (!c) return;
  for (int i = 0; i < c->n; i++) entry_free(&c->e[i]);
  free(c->e);
  pthread_mutex_destroy(&c->mu);
  free(c);
}

static study_entry *find(srv_children *c, int64_t seq) {
  for (int i = 0; i < c->n; i++)
    if (c->e[i].seq == seq) return &c->e[i];
  return NULL;
}

static void forget(srv_children *c, int64_t seq) {
  study_entry *e = find(c, seq);
  if (!e) return;
  entry_free(e);
  *e = c->e[--c->n];
}

/* A sweep's point for the parent's event watchers: the swept value of child
 * i and its summary metric (what the sweep's result will list). */
static void publish_point(study_entry *e, int i, const cJSON *doc) {
  const cJSON *body = e->body;
  const cJSON *param = tm_json_at(body, "/sweep/parameter");
  const cJSON *metric = tm_json_at(body, "/sweep/metric");
  const char *name = cJSON_IsString(metric) ? metric->valuestring : "efficiency";
  const cJSON *scene = tm_study_child(e->study, i);
  if (!doc || !scene || !cJSON_IsString(param)) return;
  char ptr[160];
  size_t k = 0;
  ptr[k++] = '/';
  for (const char *q = param->valuestring; *q && k + 1 < sizeof ptr; q++)
    ptr[k++] = *q == '.' ? '/' : *q;
  ptr[k] = 0;
  const cJSON *x = tm_json_at(scene, ptr);
  const cJSON *sum = cJSON_GetObjectItemCaseSensitive(doc, "summary");
  const cJSON *y = sum ? cJSON_GetObjectItemCaseSensitive(sum, name) : NULL;
  if (cJSON_IsNumber(x) && cJSON_IsNumber(y)) srv_sse_point(e->seq, name, x->valuedouble, y->valuedouble);
}

/* Hands child i's outcome to its study if it has ended; false while it is
 * still accepted or running. */
static bool collect(srv_children *c, study_entry *e, int i) {
  char state[16];
  char *msg = NULL;
  if (!srv_store_state(c->store, e->child[i], state, &msg)) return false;
  bool ended = true;
  if (strcmp(state, "successful") == 0) {
    cJSON *doc = srv_store_result(c->store, e->child[i], NULL);
    /* the store keeps series apart: the one the kind reads goes back in */
    const char *need = tm_study_series_needed(e->study);
    cJSON *one = doc && need ? srv_store_series(c->store, e->child[i], need) : NULL;
    if (one) {
      cJSON *sr = cJSON_GetObjectItemCaseSensitive(doc, "series");
      if (!cJSON_IsObject(sr)) {
        cJSON_DeleteItemFromObjectCaseSensitive(doc, "series");
        sr = cJSON_AddObjectToObject(doc, "series");
      }
      if (sr) cJSON_AddItemToObject(sr, need, one);
      else cJSON_Delete(one);
    }
    publish_point(e, i, doc);
    tm_study_put(e->study, i, doc ? TM_OK : TM_EIO, doc,
                 doc ? NULL : "the child's result could not be read");
    cJSON_Delete(doc);
  } else if (strcmp(state, "failed") == 0) {
    tm_study_put(e->study, i, TM_EINVAL, NULL, msg ? msg : "the child failed");
  } else if (strcmp(state, "dismissed") == 0) {
    tm_study_put(e->study, i, TM_ECANCELED, NULL, "the child job was dismissed");
  } else {
    ended = false;
  }
  free(msg);
  return ended;
}

/* Stores the study's analysis as the parent's result (or its failure). */
static void finish_parent(srv_children *c, study_entry *e, const cJSON *body) {
  tm_result res;
  tm_errors errs = {0};
  if (tm_result_init(&res) != TM_OK) {
    srv_store_fail(c->store, e->seq, "out of memory");
    return;
  }
  double c0 = tm_clock_cpu();
  tm_status st = tm_study_finish(e->study, &res, &errs);
  const cJSON *base = tm_study_scene(body);
  const cJSON *en = tm_json_at(base, "/engine");
  tm_run_decorate(&res, cJSON_IsString(en) ? en->valuestring : NULL,
                  cJSON_GetObjectItemCaseSensitive(body, "study") ? body : base, st, NULL,
                  tm_clock_wall() - (srv_mono() - e->t0), c0);
  if (st == TM_OK) {
    srv_result_rows rr;
    if (!srv_result_rows_make(&rr, &res, false))
      srv_store_fail(c->store, e->seq, "out of memory while storing the result");
    else if (srv_store_finish(c->store, e->seq, &rr.out)) {
      srv_metrics_job_duration(srv_mono() - e->t0);
      srv_sse_progress(e->seq, 100);
      srv_sse_status(e->seq, "successful", 100);
    }
    srv_result_rows_free(&rr);
  } else {
    char *msg = srv_errors_text(st, &errs);
    if (srv_store_fail(c->store, e->seq, msg)) srv_sse_status(e->seq, "failed", NAN);
    fprintf(stderr, "children: study %lld failed: %s\n", (long long)e->seq, msg);
    free(msg);
  }
  tm_errors_free(&errs);
  tm_result_free(&res);
}

/* Inserts children first .. first+count-1 (or finds them, on a replay) and
 * queues the new ones; collects those that have already ended. */
static bool spawn(srv_children *c, study_entry *e, int first, int count) {
  srv_child_row *rows = calloc((size_t)count, sizeof *rows);
  char **texts = calloc((size_t)count, sizeof *texts);
  bool ok = rows && texts;
  if (ok && first + count > e->cap_child) {
    int cap = e->cap_child ? e->cap_child : 64;
    while (cap < first + count) cap *= 2;
    int64_t *p = realloc(e->child, (size_t)cap * sizeof *p);
    ok = p != NULL;
    if (p) {
      e->child = p;
      e->cap_child = cap;
    }
  }
  for (int k = 0; ok && k < count; k++) {
    const cJSON *scene = tm_study_child(e->study, first + k);
    texts[k] = scene ? cJSON_PrintUnformatted(scene) : NULL;
    if (!texts[k]) {
      ok = false;
      break;
    }
    const cJSON *en = tm_json_at(scene, "/engine");
    const cJSON *label = tm_json_at(scene, "/label");
    const cJSON *fill = tm_json_at(scene, "/fill/level");
    rows[k].index = first + k;
    rows[k].job = (srv_new_job){.scene = texts[k],
                                .scene_len = strlen(texts[k]),
                                .engine = cJSON_IsString(en) ? en->valuestring : "",
                                .label = cJSON_IsString(label) ? label->valuestring : NULL,
                                .fill_level = cJSON_IsNumber(fill) ? fill->valuedouble : NAN};
    srv_scene_shape(scene, &rows[k].job.shape, &rows[k].job.shape_name);
  }
  if (ok) ok = srv_store_insert_children(c->store, e->seq, rows, (size_t)count) == 0;
  if (ok) {
    for (int k = 0; k < count; k++) e->child[first + k] = rows[k].seq;
    e->n_child = first + count;
    for (int k = 0; k < count; k++) {
      if (rows[k].created)
        srv_jobs_enqueue_keyed(c->jobs, rows[k].seq, e->seq, false);
      else
        collect(c, e, first + k);
    }
  }
  for (int k = 0; texts && k < count; k++) free(texts[k]);
  free(texts);
  free(rows);
  return ok;
}

/* Drives the study as far as the results in hand allow. */
static void pump(srv_children *c, study_entry *e, const cJSON *body) {
  for (;;) {
    if (tm_study_received(e->study) < tm_study_issued(e->study)) {
      srv_store_progress(c->store, e->seq, 100.0 * tm_study_progress(e->study));
      /* watchers hear of each finished child (the last one's is the 100 %
       * sent with the parent's result) */
      if (tm_study_received(e->study) > 0)
        srv_sse_progress(e->seq, 100.0 * tm_study_progress(e->study));
      return;
    }
    int first = 0, count = 0;
    if (tm_study_iterate(e->study, &first, &count) != TM_OK) {
      srv_store_fail(c->store, e->seq, "the study could not propose its next runs");
      forget(c, e->seq);
      return;
    }
    if (tm_study_test(e->study) || count == 0) {
      finish_parent(c, e, body);
      forget(c, e->seq);
      return;
    }
    if (!spawn(c, e, first, count)) {
      srv_store_fail(c->store, e->seq, "the study's runs could not be stored");
      forget(c, e->seq);
      return;
    }
  }
}

/* Builds the study of a running parent (replaying its stored children is
 * the first pump). NULL when the parent is not running or on failure. */
static study_entry *build(srv_children *c, int64_t seq, const cJSON *body) {
  char state[16];
  if (!srv_store_state(c->store, seq, state, NULL) || strcmp(state, "running") != 0)
    return NULL;
  tm_errors errs = {0};
  tm_study *s = tm_study_create(body, NULL, &errs);
  if (!s) {
    char *msg = srv_errors_text(TM_EINVAL, &errs);
    srv_store_fail(c->store, seq, msg);
    free(msg);
    tm_errors_free(&errs);
    return NULL;
  }
  tm_errors_free(&errs);
  if (c->n == c->cap) {
    int cap = c->cap ? 2 * c->cap : 16;
    study_entry *p = realloc(c->e, (size_t)cap * sizeof *p);
    if (!p) {
      tm_study_destroy(s);
      srv_store_fail(c->store, seq, "out of memory");
      return NULL;
    }
    c->e = p;
    c->cap = cap;
  }
  study_entry *e = &c->e[c->n++];
  *e = (study_entry){.seq = seq, .study = s, .t0 = srv_mono(), .body = cJSON_Duplicate(body, 1)};
  return e;
}

void srv_children_start(srv_children *c, int64_t seq, const cJSON *body) {
  pthread_mutex_lock(&c->mu);
  study_entry *e = find(c, seq);
  if (!e) e = build(c, seq, body);
  if (e) pump(c, e, body);
  pthread_mutex_unlock(&c->mu);
}

void srv_children_job_ended(srv_children *c, int64_t seq) {
  int64_t parent = 0;
  int index = 0;
  if (!srv_store_parent_of(c->store, seq, &parent, &index)) return;
  pthread_mutex_lock(&c->mu);
  study_entry *e = find(c, parent);
  cJSON *body = NULL;
  char *text = NULL;
  if (!e || index >= e->n_child || e->child[index] != seq || collect(c, e, index)) {
    /* Rebuilt from the store when this process does not hold the study (a
     * restart): the replay collects this child with the others. */
    text = srv_store_scene(c->store, parent);
    body = text ? cJSON_Parse(text) : NULL;
    if (!e && body) e = build(c, parent, body);
    if (e && body) pump(c, e, body);
  }
  pthread_mutex_unlock(&c->mu);
  cJSON_Delete(body);
  free(text);
}

long srv_children_dismiss(srv_children *c, int64_t seq, bool all) {
  pthread_mutex_lock(&c->mu);
  forget(c, seq);
  int64_t *seqs = NULL;
  size_t n = 0;
  long count = srv_store_dismiss_children(c->store, seq, all, &seqs, &n);
  for (size_t i = 0; i < n; i++) srv_jobs_cancel(c->jobs, seqs[i]);
  pthread_mutex_unlock(&c->mu);
  free(seqs);
  return count;
}
