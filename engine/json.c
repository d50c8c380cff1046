/* JSON-pointer access with defaults and range checks that name the field. */
#include "tumbler/json.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Decodes one pointer token (~0 -> ~, ~1 -> /) into buf. Returns NULL if
 * the token does not fit, so that a long key cannot match a truncated one. */
static const char *next_token(const char *p, char *buf, size_t n) {
  size_t k = 0;
  while (*p && *p != '/') {
    char c = *p++;
    if (c == '~' && (*p == '0' || *p == '1')) c = (*p++ == '0') ? '~' : '/';
    if (k + 1 >= n) return NULL;
    buf[k++] = c;
  }
  buf[k] = 0;
  return p;
}

const cJSON *tm_json_at(const cJSON *doc, const char *pointer) {
  if (!doc || !pointer) return NULL;
  const cJSON *cur = doc;
  const char *p = pointer;
  char tok[128];
  while (*p) {
    if (*p != '/') return NULL;
    p = next_token(p + 1, tok, sizeof tok);
    if (!p) return NULL;
    if (cJSON_IsArray(cur)) {
      /* RFC 6901: digits only, no sign or leading zero; bounded so that a
       * huge index cannot wrap onto a valid int. */
      size_t nd = strspn(tok, "0123456789");
      if (nd == 0 || tok[nd] || (tok[0] == '0' && nd > 1) || nd > 9) return NULL;
      long i = strtol(tok, NULL, 10);
      cur = cJSON_GetArrayItem(cur, (int)i);
    } else if (cJSON_IsObject(cur)) {
      cur = cJSON_GetObjectItemCaseSensitive(cur, tok);
    } else {
      return NULL;
    }
    if (!cur) return NULL;
  }
  return cur;
}

bool tm_json_has(const cJSON *doc, const char *pointer) {
  return tm_json_at(doc, pointer) != NULL;
}

double tm_json_num(const cJSON *doc, const char *pointer, double def,
                   tm_errors *errs) {
  const cJSON *n = tm_json_at(doc, pointer);
  if (!n) return def;
  if (!cJSON_IsNumber(n)) {
    tm_errors_add(errs, pointer, "must be a number");
    return def;
  }
  return n->valuedouble;
}

static void range_text(char *buf, size_t n, double lo, bool lo_open, double hi,
                       bool hi_open) {
  if (isinf(lo) && isinf(hi))
    snprintf(buf, n, "any finite number");
  else if (isinf(hi))
    snprintf(buf, n, "a number %s %g", lo_open ? ">" : ">=", lo);
  else if (isinf(lo))
    snprintf(buf, n, "a number %s %g", hi_open ? "<" : "<=", hi);
  else
    snprintf(buf, n, "a number in %c%g, %g%c", lo_open ? '(' : '[', lo, hi,
             hi_open ? ')' : ']');
}

/* The value as the user gave it: %g unless that would round it onto
 * something else (256.0000000000001 is not "256", which would contradict
 * "must be an integer"). */
static const char *value_text(double v, char buf[32]) {
  snprintf(buf, 32, "%g", v);
  if (isfinite(v) && strtod(buf, NULL) != v) snprintf(buf, 32, "%.17g", v);
  return buf;
}

double tm_json_num_range(const cJSON *doc, const char *pointer, double def,
                         double lo, bool lo_open, double hi, bool hi_open,
                         tm_errors *errs) {
  const cJSON *n = tm_json_at(doc, pointer);
  if (!n) return def;
  char want[96];
  range_text(want, sizeof want, lo, lo_open, hi, hi_open);
  if (!cJSON_IsNumber(n)) {
    tm_errors_add(errs, pointer, "must be %s", want);
    return def;
  }
  double v = n->valuedouble;
  bool bad = !isfinite(v) || (lo_open ? v <= lo : v < lo) ||
             (hi_open ? v >= hi : v > hi);
  if (bad) {
    char vt[32];
    tm_errors_add(errs, pointer, "is %s; must be %s", value_text(v, vt), want);
    return def;
  }
  return v;
}

long tm_json_int_range(const cJSON *doc, const char *pointer, long def, long lo,
                       long hi, tm_errors *errs) {
  const cJSON *n = tm_json_at(doc, pointer);
  if (!n) return def;
  if (!cJSON_IsNumber(n) || n->valuedouble != floor(n->valuedouble) ||
      n->valuedouble < (double)lo || n->valuedouble > (double)hi) {
    char vt[32];
    if (cJSON_IsNumber(n))
      tm_errors_add(errs, pointer, "is %s; must be an integer in [%ld, %ld]",
                    value_text(n->valuedouble, vt), lo, hi);
    else
      tm_errors_add(errs, pointer, "must be an integer in [%ld, %ld]", lo, hi);
    return def;
  }
  return (long)n->valuedouble;
}

const char *tm_json_str(const cJSON *doc, const char *pointer, const char *def,
                        tm_errors *errs) {
  const cJSON *n = tm_json_at(doc, pointer);
  if (!n) return def;
  if (!cJSON_IsString(n)) {
    tm_errors_add(errs, pointer, "must be a string");
    return def;
  }
  return n->valuestring;
}

int tm_json_enum(const cJSON *doc, const char *pointer, const char *def,
                 const char *const *choices, tm_errors *errs) {
  const char *s = tm_json_str(doc, pointer, def, NULL);
  const cJSON *n = tm_json_at(doc, pointer);
  if (n && !cJSON_IsString(n)) s = NULL;
  if (s)
    for (int i = 0; choices[i]; i++)
      if (strcmp(s, choices[i]) == 0) return i;
  char list[256] = "";
  size_t k = 0;
  for (int i = 0; choices[i] && k < sizeof list - 1; i++)
    k += (size_t)snprintf(list + k, sizeof list - k, "%s\"%s\"", i ? ", " : "",
                          choices[i]);
  if (n && cJSON_IsString(n))
    tm_errors_add(errs, pointer, "is \"%.60s\"; must be one of %s", s, list);
  else
    tm_errors_add(errs, pointer, "must be one of %s", list);
  return -1;
}

bool tm_json_outputs(const cJSON *scene, const char *const *names, bool *want,
                     tm_errors *errs) {
  const cJSON *outs = tm_json_at(scene, "/outputs");
  if (!outs) return false;
  if (!cJSON_IsArray(outs)) {
    tm_errors_add(errs, "/outputs", "must be an array of output names");
    return true;
  }
  int k = 0;
  const cJSON *o;
  cJSON_ArrayForEach(o, outs) {
    char p[32];
    snprintf(p, sizeof p, "/outputs/%d", k++);
    size_t before = errs ? errs->count : 0;
    int i = tm_json_enum(o, "", NULL, names, errs);
    if (i >= 0)
      want[i] = true;
    else if (errs && errs->count > before) /* tm_json_enum names "": re-point */
      snprintf(errs->items[errs->count - 1].pointer, sizeof errs->items[0].pointer, "%s", p);
  }
  return true;
}

bool tm_json_bool(const cJSON *doc, const char *pointer, bool def,
                  tm_errors *errs) {
  const cJSON *n = tm_json_at(doc, pointer);
  if (!n) return def;
  if (!cJSON_IsBool(n)) {
    tm_errors_add(errs, pointer, "must be true or false");
    return def;
  }
  return cJSON_IsTrue(n);
}

bool tm_scene_wants(const cJSON *scene, const char *name) {
  const cJSON *outs = tm_json_at(scene, "/outputs");
  const cJSON *o;
  cJSON_ArrayForEach(o, outs) {
    if (cJSON_IsString(o) && strcmp(o->valuestring, name) == 0) return true;
  }
  return false;
}

cJSON *tm_json_obj(cJSON *doc, const char *dotted) {
  char part[128];
  cJSON *cur = doc;
  const char *p = dotted;
  while (cur && *p) {
    size_t k = 0;
    while (*p && *p != '.' && k + 1 < sizeof part) part[k++] = *p++;
    part[k] = 0;
    if (*p == '.') p++;
    cJSON *next = cJSON_GetObjectItemCaseSensitive(cur, part);
    if (!next || !cJSON_IsObject(next)) {
      if (next) cJSON_DeleteItemFromObjectCaseSensitive(cur, part);
      next = cJSON_AddObjectToObject(cur, part);
    }
    cur = next;
  }
  return cur;
}

cJSON *tm_json_set_num(cJSON *doc, const char *dotted, double v) {
  const char *dot = strrchr(dotted, '.');
  cJSON *parent = doc;
  const char *key = dotted;
  if (dot) {
    char head[256];
    size_t n = (size_t)(dot - dotted);
    if (n >= sizeof head) return NULL;
    memcpy(head, dotted, n);
    head[n] = 0;
    parent = tm_json_obj(doc, head);
    key = dot + 1;
  }
  if (!parent) return NULL;
  cJSON_DeleteItemFromObjectCaseSensitive(parent, key);
  /* JSON has no NaN/Inf: store null rather than an invalid document. */
  if (!isfinite(v)) return cJSON_AddNullToObject(parent, key);
  return cJSON_AddNumberToObject(parent, key, v);
}

bool tm_json_put(cJSON *doc, const char *pointer, const cJSON *value) {
  if (!doc || !pointer || *pointer != '/') return false;
  cJSON *cur = doc;
  const char *p = pointer;
  char tok[128];
  for (;;) {
    p = next_token(p + 1, tok, sizeof tok);
    if (!p) return false;
    if (*p == 0) break;
    cJSON *next = cJSON_GetObjectItemCaseSensitive(cur, tok);
    if (!next) next = cJSON_AddObjectToObject(cur, tok);
    if (!next || !cJSON_IsObject(next)) return false;
    cur = next;
  }
  if (!cJSON_IsObject(cur)) return false;
  cJSON *copy = cJSON_Duplicate(value, 1);
  if (!copy) return false;
  if (cJSON_GetObjectItemCaseSensitive(cur, tok))
    cJSON_ReplaceItemInObjectCaseSensitive(cur, tok, copy);
  else
    cJSON_AddItemToObject(cur, tok, copy);
  return true;
}
