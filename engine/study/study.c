/* The study core (tumbler/study.h): children, kept results, the batch rule
 * (a kind's next() runs only when the previous batch is all back), the check
 * of a {"study": ...} body, and the in-process runner. Kinds live in their
 * own files and know nothing of how children are run. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "study_impl.h"
#include "tumbler/schema.h"
#include "tumbler/sweep.h"

struct tm_study {
  const study_kind *kind;
  void *data;
  cJSON *body;
  const tm_engine_ops *eng;
  cJSON **scenes; /* child scenes, by index */
  cJSON **docs;   /* kept results (NULL until back, or failed) */
  tm_status *st;
  char **msg;
  bool *back;
  int n, cap, received;
  int failed; /* index of the first failed child, -1 if none */
  bool done;
};

static const study_kind *const kinds[] = {
    &tm_study_kind_sweep, &tm_study_kind_optimum, &tm_study_kind_boundary_layer,
    &tm_study_kind_work_precision, &tm_study_kind_precession, NULL};

const char *const *tm_study_kinds(void) {
  static const char *names[sizeof kinds / sizeof kinds[0]];
  if (!names[0])
    for (int i = 0; kinds[i]; i++) names[i] = kinds[i]->name;
  return names;
}

static const study_kind *kind_of(const cJSON *body) {
  const cJSON *k = cJSON_GetObjectItemCaseSensitive(body, "study");
  if (!k) return tm_sweep_present(body) ? &tm_study_kind_sweep : NULL;
  if (!cJSON_IsString(k)) return NULL;
  for (int i = 0; kinds[i]; i++)
    if (strcmp(kinds[i]->name, k->valuestring) == 0) return kinds[i];
  return NULL;
}

bool tm_study_present(const cJSON *body) {
  return cJSON_IsObject(body) &&
         (cJSON_GetObjectItemCaseSensitive(body, "study") || tm_sweep_present(body));
}

const char *tm_study_kind(const cJSON *body) {
  const study_kind *k = kind_of(body);
  return k ? k->name : NULL;
}

const cJSON *tm_study_scene(const cJSON *body) {
  if (cJSON_GetObjectItemCaseSensitive(body, "study"))
    return cJSON_GetObjectItemCaseSensitive(body, "scene");
  return body;
}

/* Copies errors under a pointer prefix ("/scene"). */
static void errors_prefixed(tm_errors *to, const tm_errors *from, const char *prefix) {
  for (size_t i = 0; i < from->count; i++) {
    char p[300];
    snprintf(p, sizeof p, "%s%s", prefix, from->items[i].pointer);
    tm_errors_add(to, p, "%s", from->items[i].detail);
  }
}

static int expected_children(const tm_study *s) {
  int e = s->kind->expected ? s->kind->expected(s, s->data) : s->n;
  return e < s->n ? s->n : e;
}

tm_status tm_study_check(const cJSON *body, const tm_limits *limits,
                         tm_estimate *est_out, tm_errors *errs) {
  size_t before = errs->count;
  /* The body's schema first (schema/study.schema.json: every field named by
   * pointer, the scene's under /scene), then the kind's own checks. */
  if (tm_schema_validate_ref("study.schema.json", body, errs) != TM_OK || errs->count > before)
    return TM_EINVAL;
  const cJSON *k = cJSON_GetObjectItemCaseSensitive(body, "study");
  const study_kind *kind = kind_of(body);
  if (!kind || kind == &tm_study_kind_sweep) {
    char list[200] = "";
    size_t n = 0;
    for (int i = 0; kinds[i] && n < sizeof list - 1; i++)
      if (kinds[i] != &tm_study_kind_sweep)
        n += (size_t)snprintf(list + n, sizeof list - n, "%s\"%s\"", n ? ", " : "",
                              kinds[i]->name);
    return tm_errors_add(errs, "/study",
                         "%s; use one of %s (a sweep is a scene with a \"sweep\" block)",
                         cJSON_IsString(k) ? "unknown study kind" : "must be a string", list);
  }
  const cJSON *scene = cJSON_GetObjectItemCaseSensitive(body, "scene");
  if (!cJSON_IsObject(scene))
    return tm_errors_add(errs, "/scene", "is required: the scene the study's runs derive from");
  if (tm_sweep_present(scene))
    return tm_errors_add(errs, "/scene/sweep", "a study's scene cannot hold a sweep");
  int max_children = 0;
  cJSON *proto = NULL;
  if (kind->check(body, &max_children, &proto, errs) != TM_OK || errs->count > before) {
    cJSON_Delete(proto);
    return TM_EINVAL;
  }
  /* The runs are scenes: check the prototype in full, errors under /scene. */
  tm_errors se = {0};
  tm_estimate one = {0};
  tm_status st = tm_scene_check(proto ? proto : scene, NULL, &one, &se);
  errors_prefixed(errs, &se, "/scene");
  tm_errors_free(&se);
  cJSON_Delete(proto);
  if (st != TM_OK) return st == TM_ENOMEM ? st : TM_EINVAL;
  tm_estimate est = one;
  est.steps *= max_children;
  est.seconds *= max_children;
  if (limits && limits->max_seconds > 0 && est.seconds > limits->max_seconds)
    tm_errors_add(errs, "/scene", "estimated run time of the study's %d runs %.3g s exceeds "
                  "the limit max_seconds = %.3g s; reduce the scene or the study's runs",
                  max_children, est.seconds, limits->max_seconds);
  if (limits && limits->max_steps > 0 && est.steps > limits->max_steps)
    tm_errors_add(errs, "/scene", "estimated step count of the study's %d runs %.3g exceeds "
                  "the limit max_steps = %.3g", max_children, est.steps, limits->max_steps);
  if (limits && ((limits->max_elements > 0 && one.elements > limits->max_elements) ||
                 (limits->max_bytes > 0 && one.bytes > limits->max_bytes)))
    tm_errors_add(errs, "/scene", "one run of the study exceeds the size or memory limit");
  if (errs->count > before) return TM_ELIMIT;
  if (est_out) *est_out = est;
  return TM_OK;
}

tm_study *tm_study_create(const cJSON *body, const tm_engine_ops *eng, tm_errors *errs) {
  const study_kind *kind = kind_of(body);
  if (!kind) {
    tm_errors_add(errs, "/study", "not a study");
    return NULL;
  }
  tm_study *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  s->kind = kind;
  s->eng = eng;
  s->failed = -1;
  s->body = cJSON_Duplicate(body, 1);
  if (!s->body || kind->create(s, &s->data, errs) != TM_OK) {
    tm_study_destroy(s);
    return NULL;
  }
  return s;
}

const cJSON *study_body(const tm_study *s) { return s->body; }
const cJSON *study_base(const tm_study *s) { return tm_study_scene(s->body); }

tm_status study_add(tm_study *s, cJSON *scene) {
  if (!scene) return TM_ENOMEM;
  if (s->n >= TM_STUDY_MAX_CHILDREN) {
    cJSON_Delete(scene);
    return TM_ELIMIT;
  }
  if (s->n == s->cap) {
    int cap = s->cap ? 2 * s->cap : 64;
    cJSON **a = realloc(s->scenes, (size_t)cap * sizeof *a);
    if (a) s->scenes = a;
    cJSON **d = a ? realloc(s->docs, (size_t)cap * sizeof *d) : NULL;
    if (d) s->docs = d;
    tm_status *t = d ? realloc(s->st, (size_t)cap * sizeof *t) : NULL;
    if (t) s->st = t;
    char **m = t ? realloc(s->msg, (size_t)cap * sizeof *m) : NULL;
    if (m) s->msg = m;
    bool *b = m ? realloc(s->back, (size_t)cap * sizeof *b) : NULL;
    if (b) s->back = b;
    if (!b) {
      cJSON_Delete(scene);
      return TM_ENOMEM;
    }
    s->cap = cap;
  }
  s->scenes[s->n] = scene;
  s->docs[s->n] = NULL;
  s->st[s->n] = TM_OK;
  s->msg[s->n] = NULL;
  s->back[s->n] = false;
  s->n++;
  return TM_OK;
}

tm_status tm_study_iterate(tm_study *s, int *first, int *count) {
  *first = s->n;
  *count = 0;
  if (s->done || s->received < s->n) return TM_OK;
  if (s->failed >= 0) {
    s->done = true;
    return TM_OK;
  }
  tm_status st = s->kind->next(s, s->data);
  *count = s->n - *first;
  if (st != TM_OK) return st;
  if (*count == 0) s->done = true;
  return TM_OK;
}

const cJSON *tm_study_child(const tm_study *s, int i) {
  return i >= 0 && i < s->n ? s->scenes[i] : NULL;
}

tm_status tm_study_put(tm_study *s, int i, tm_status st, const cJSON *doc,
                       const char *message) {
  if (i < 0 || i >= s->n) return TM_EINVAL;
  if (s->back[i]) return TM_OK;
  s->back[i] = true;
  s->received++;
  s->st[i] = st;
  if (st == TM_OK && doc) {
    /* Everything but the series (large, and never read by a kind), except
     * the one the kind reads. */
    cJSON *keep = cJSON_CreateObject();
    const cJSON *it;
    cJSON_ArrayForEach(it, doc) {
      if (!keep || !it->string || strcmp(it->string, "series") == 0) continue;
      cJSON *c = cJSON_Duplicate(it, 1);
      if (!c) {
        cJSON_Delete(keep);
        keep = NULL;
        break;
      }
      cJSON_AddItemToObject(keep, it->string, c);
    }
    const cJSON *ks = s->kind->keep_series
                          ? cJSON_GetObjectItemCaseSensitive(
                                cJSON_GetObjectItemCaseSensitive(doc, "series"), s->kind->keep_series)
                          : NULL;
    if (keep && ks) {
      cJSON *sr = cJSON_AddObjectToObject(keep, "series");
      cJSON *c = sr ? cJSON_Duplicate(ks, 1) : NULL;
      if (c) cJSON_AddItemToObject(sr, s->kind->keep_series, c);
    }
    /* Through JSON text once, as a stored child's result is: cJSON prints
     * 15 significant digits when they read back within a relative epsilon,
     * so a result read from the store can differ from the computed one in
     * the last bits. Printing and parsing is idempotent after one round, so
     * a study sees the same numbers in process and in the daemon. */
    char *text = keep ? cJSON_PrintUnformatted(keep) : NULL;
    cJSON_Delete(keep);
    keep = text ? cJSON_Parse(text) : NULL;
    free(text);
    if (!keep)
      s->st[i] = TM_ENOMEM;
    else
      s->docs[i] = keep;
  } else if (st == TM_OK) {
    s->st[i] = TM_EINVAL;
  }
  if (s->st[i] != TM_OK) {
    s->msg[i] = strdup(message ? message : tm_status_message(s->st[i]));
    if (s->failed < 0 || i < s->failed) s->failed = i;
  }
  return TM_OK;
}

bool tm_study_test(const tm_study *s) { return s->done; }
int tm_study_issued(const tm_study *s) { return s->n; }
int tm_study_received(const tm_study *s) { return s->received; }

double tm_study_progress(const tm_study *s) {
  if (s->done) return 1;
  int e = expected_children(s);
  return e > 0 ? fmin(1.0, (double)s->received / e) : 0;
}

const cJSON *study_doc(const tm_study *s, int i) {
  return i >= 0 && i < s->n ? s->docs[i] : NULL;
}
tm_status study_status(const tm_study *s, int i) {
  return i >= 0 && i < s->n ? (s->back[i] ? s->st[i] : TM_ECANCELED) : TM_EINVAL;
}
const char *study_message(const tm_study *s, int i) {
  return i >= 0 && i < s->n ? s->msg[i] : NULL;
}

tm_status tm_study_finish(tm_study *s, tm_result *out, tm_errors *errs) {
  return s->kind->finish(s, s->data, out, errs);
}

void tm_study_destroy(tm_study *s) {
  if (!s) return;
  if (s->kind && s->kind->destroy) s->kind->destroy(s->data);
  for (int i = 0; i < s->n; i++) {
    cJSON_Delete(s->scenes[i]);
    cJSON_Delete(s->docs[i]);
    free(s->msg[i]);
  }
  free(s->scenes);
  free(s->docs);
  free(s->st);
  free(s->msg);
  free(s->back);
  cJSON_Delete(s->body);
  free(s);
}

/* ---- helpers for the kinds ------------------------------------------------ */

bool study_dotted_to_pointer(const char *dotted, char *out, size_t n) {
  size_t k = 0;
  if (!dotted || !*dotted || n < 2) return false;
  out[k++] = '/';
  for (const char *p = dotted; *p; p++) {
    if (k + 3 >= n) return false;
    if (*p == '.') {
      if (p[1] == 0 || p[1] == '.' || p == dotted) return false;
      out[k++] = '/';
    } else if (*p == '/' || *p == '~') {
      out[k++] = '~';
      out[k++] = *p == '/' ? '1' : '0';
    } else {
      out[k++] = *p;
    }
  }
  out[k] = 0;
  return true;
}

double study_base_seed(const cJSON *scene) {
  const cJSON *sd = tm_json_at(scene, "/seed");
  return cJSON_IsNumber(sd) ? sd->valuedouble : 1;
}

cJSON *study_scene_at(const cJSON *base, const char *pointer, double value,
                      int seed_offset) {
  cJSON *pt = cJSON_Duplicate(base, 1);
  if (!pt) return NULL;
  cJSON_DeleteItemFromObjectCaseSensitive(pt, "sweep");
  cJSON *num = cJSON_CreateNumber(value);
  bool ok = num && tm_json_put(pt, pointer, num);
  cJSON_Delete(num);
  if (ok && seed_offset > 0) {
    cJSON *sd = cJSON_CreateNumber(study_base_seed(base) + seed_offset);
    ok = sd != NULL;
    if (ok && cJSON_GetObjectItemCaseSensitive(pt, "seed"))
      cJSON_ReplaceItemInObjectCaseSensitive(pt, "seed", sd);
    else if (ok)
      cJSON_AddItemToObject(pt, "seed", sd);
  }
  if (!ok) {
    cJSON_Delete(pt);
    return NULL;
  }
  return pt;
}

double study_snap(double v) {
  double sc = pow(10, 12 - ceil(log10(fabs(v) + 1e-300)));
  if (v != 0 && isfinite(sc)) v = round(v * sc) / sc;
  return v;
}

void study_total_cost(const tm_study *s, tm_result *out) {
  cJSON *cost = tm_json_obj(out->doc, "cost");
  cJSON *mx = cJSON_CreateObject();
  double wall = 0, cpu = 0;
  for (int i = 0; i < s->n; i++) {
    const cJSON *d = s->docs[i];
    const cJSON *c = d ? cJSON_GetObjectItemCaseSensitive(d, "cost") : NULL, *it;
    cJSON_ArrayForEach(it, c) {
      if (!cJSON_IsNumber(it) || !it->string) continue;
      if (strcmp(it->string, "wall_seconds") == 0) {
        wall += it->valuedouble;
      } else if (strcmp(it->string, "cpu_seconds") == 0) {
        cpu += it->valuedouble;
      } else if (strcmp(it->string, "threads") != 0) {
        const cJSON *now = cJSON_GetObjectItemCaseSensitive(cost, it->string);
        tm_json_set_num(cost, it->string,
                        (cJSON_IsNumber(now) ? now->valuedouble : 0) + it->valuedouble);
        const cJSON *m = cJSON_GetObjectItemCaseSensitive(mx, it->string);
        if (!cJSON_IsNumber(m) || it->valuedouble > m->valuedouble)
          tm_json_set_num(mx, it->string, it->valuedouble);
      }
    }
    const cJSON *o, *outs = d ? cJSON_GetObjectItemCaseSensitive(d, "outputs") : NULL;
    cJSON_ArrayForEach(o, outs)
      if (cJSON_IsString(o)) tm_result_mark_output(out, o->valuestring);
  }
  tm_json_set_num(cost, "children", s->n);
  /* (the children's wall times overlap when they run in parallel: only
   * their CPU time adds up; the name is the sweep's, kept for its readers) */
  (void)wall;
  tm_json_set_num(cost, "points_cpu_seconds", cpu);
  if (mx) {
    cJSON_DeleteItemFromObjectCaseSensitive(cost, "max");
    cJSON_AddItemToObject(cost, "max", mx);
  }
}

/* ---- in process ------------------------------------------------------------- */

tm_status tm_study_run(const tm_engine_ops *eng, const cJSON *body,
                       const tm_run_opts *opts, tm_result *out, tm_errors *errs) {
  tm_study *s = tm_study_create(body, eng, errs);
  if (!s) return errs->count ? TM_EINVAL : TM_ENOMEM;
  tm_status st = TM_OK;
  while (st == TM_OK) {
    int first = 0, count = 0;
    st = tm_study_iterate(s, &first, &count);
    if (st != TM_OK || tm_study_test(s)) break;
    if (count == 0) { /* cannot happen in process: every child is back */
      st = TM_EINVAL;
      break;
    }
    tm_result *res = calloc((size_t)count, sizeof *res);
    tm_status *rst = calloc((size_t)count, sizeof *rst);
    tm_errors *rerr = calloc((size_t)count, sizeof *rerr);
    if (!res || !rst || !rerr) {
      st = TM_ENOMEM;
    } else {
      for (int k = 0; k < count; k++) tm_result_init(&res[k]);
      tm_run_batch(eng, (cJSON *const *)&s->scenes[first], count, opts,
                   tm_study_received(s), expected_children(s), res, rst, rerr);
      for (int k = 0; k < count; k++) {
        if (rst[k] == TM_ECANCELED) st = TM_ECANCELED;
        char msg[600] = "";
        for (size_t e = 0; e < rerr[k].count && strlen(msg) < 400; e++)
          snprintf(msg + strlen(msg), sizeof msg - strlen(msg), "%s%s%s%s", e ? "; " : "",
                   rerr[k].items[e].pointer, rerr[k].items[e].pointer[0] ? " " : "",
                   rerr[k].items[e].detail);
        tm_study_put(s, first + k, rst[k], res[k].doc, msg[0] ? msg : NULL);
      }
    }
    for (int k = 0; res && k < count; k++) {
      tm_result_free(&res[k]);
      tm_errors_free(&rerr[k]);
    }
    free(res);
    free(rst);
    free(rerr);
  }
  if (st == TM_OK) st = tm_study_finish(s, out, errs);
  tm_study_destroy(s);
  return st;
}
