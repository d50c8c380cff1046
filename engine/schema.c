/* An interpreter of a JSON Schema 2020-12 subset (see schema.h) over the
 * schemas embedded in libtumbler. The embedded files are parsed once
 * (pthread_once) and read-only afterwards, so validation is thread-safe. Every
 * violation becomes one tm_errors item at the instance's JSON pointer, saying
 * what would be accepted; recursion, work and uniqueness checks are bounded
 * because scenes come from the network. */
#include "tumbler/schema.h"

#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "schema_lint.h"
#include "tumbler/embedded.h"
#include "tumbler/json.h"

/* The schema files (schema/, schema/engines/), embedded by cmake. */
extern const tm_embedded_file tm_schema_files[];

#define MAX_DOCS 64
#define MAX_DEPTH 96              /* nested schema applications */
#define MAX_VISITS 4000000L       /* schema applications per validation */
#define MAX_UNIQUE_PAIRS 4000000L /* pairwise comparisons for uniqueItems */
#define PTR_MAX 512

/* ---- the embedded documents --------------------------------------------- */

typedef struct {
  const char *path; /* relative to schema/, from the embedded index */
  char uri[256];    /* TM_SCHEMA_BASE + path: base for relative refs */
  char id[256];     /* the document's own $id, if any */
  cJSON *root;      /* NULL if the text did not parse */
  size_t bad_offset;
} schema_doc;

static schema_doc g_docs[MAX_DOCS];
static int g_ndocs;
static pthread_once_t g_once = PTHREAD_ONCE_INIT;

static void load_docs(void) {
  for (int i = 0; tm_schema_files[i].path && g_ndocs < MAX_DOCS; i++) {
    schema_doc *d = &g_docs[g_ndocs++];
    d->path = tm_schema_files[i].path;
    snprintf(d->uri, sizeof d->uri, "%s%s", TM_SCHEMA_BASE, d->path);
    const char *text = tm_schema_files[i].text;
    const char *end = NULL;
    d->root = cJSON_ParseWithLengthOpts(text, strlen(text), &end, 0);
    if (!d->root) d->bad_offset = end ? (size_t)(end - text) : 0;
    const cJSON *id = d->root ? cJSON_GetObjectItemCaseSensitive(d->root, "$id") : NULL;
    if (cJSON_IsString(id)) {
      /* Drop an empty trailing fragment ("...json#"). */
      snprintf(d->id, sizeof d->id, "%s", id->valuestring);
      size_t n = strlen(d->id);
      if (n && d->id[n - 1] == '#') d->id[n - 1] = 0;
    }
  }
}

static void ensure_loaded(void) { pthread_once(&g_once, load_docs); }

static const schema_doc *doc_by_uri(const char *uri) {
  for (int i = 0; i < g_ndocs; i++)
    if (strcmp(g_docs[i].uri, uri) == 0 || (g_docs[i].id[0] && strcmp(g_docs[i].id, uri) == 0))
      return &g_docs[i];
  return NULL;
}

static const schema_doc *doc_by_path(const char *path) {
  for (int i = 0; i < g_ndocs; i++)
    if (strcmp(g_docs[i].path, path) == 0) return &g_docs[i];
  return NULL;
}

/* Removes "." and ".." path segments after the first `keep` bytes (the
 * "scheme://host/" part), in place, as RFC 3986 §5.2.4 does. */
static void remove_dot_segments(char *uri, size_t keep) {
  size_t len = strlen(uri);
  if (keep > len) return;
  char *out = uri + keep, *in = uri + keep;
  char *w = out;
  while (*in) {
    char *slash = strchr(in, '/');
    size_t n = slash ? (size_t)(slash - in) : strlen(in);
    if (n == 1 && in[0] == '.') {
      /* skip */
    } else if (n == 2 && in[0] == '.' && in[1] == '.') {
      /* drop the last written segment */
      if (w > out) {
        w--; /* the '/' that ended it */
        while (w > out && w[-1] != '/') w--;
      }
    } else {
      memmove(w, in, n);
      w += n;
      if (slash) *w++ = '/';
    }
    in += n + (slash ? 1 : 0);
  }
  *w = 0;
}

/* Resolves the document part of `ref` against the base URI of `from` (RFC
 * 3986 reduced to what the schemas use: fragment-only refs, relative paths
 * with ./ and ../, absolute https URIs) into target ("" for the same
 * document). Returns the fragment (after '#', "" if none), NULL if too long. */
static const char *ref_target(const schema_doc *from, const char *ref, char *target, size_t n) {
  const char *hash = strchr(ref, '#');
  size_t plen = hash ? (size_t)(hash - ref) : strlen(ref);
  target[0] = 0;
  if (plen == 0) return hash ? hash + 1 : "";
  if (plen >= 256) return NULL;
  char part[256];
  memcpy(part, ref, plen);
  part[plen] = 0;
  if (strstr(part, "://")) {
    snprintf(target, n, "%s", part);
  } else {
    const char *base = from->id[0] ? from->id : from->uri;
    const char *slash = strrchr(base, '/');
    size_t blen = slash ? (size_t)(slash - base + 1) : 0; /* keep the '/' */
    const char *host_end = strstr(base, "://");
    size_t root_len = 0; /* "scheme://host/" */
    if (host_end) {
      const char *s = strchr(host_end + 3, '/');
      root_len = s ? (size_t)(s - base + 1) : strlen(base);
    }
    if (part[0] == '/')
      snprintf(target, n, "%.*s%s", (int)(root_len ? root_len - 1 : 0), base, part);
    else
      snprintf(target, n, "%.*s%s", (int)blen, base, part);
    remove_dot_segments(target, root_len);
  }
  return hash ? hash + 1 : "";
}

/* Resolves `ref` from document `from`; on success sets *doc and *node. */
static bool resolve_ref(const schema_doc *from, const char *ref, const schema_doc **doc,
                        const cJSON **node) {
  char target[512];
  const char *frag = ref_target(from, ref, target, sizeof target);
  if (!frag) return false;
  const schema_doc *d = target[0] ? doc_by_uri(target) : from;
  if (!d || !d->root) return false;
  const cJSON *n = d->root;
  if (*frag) {
    if (*frag != '/') return false; /* plain-name anchors are not in the subset */
    n = tm_json_at(d->root, frag);
  }
  if (!n) return false;
  *doc = d;
  *node = n;
  return true;
}

/* Why `ref` does not resolve, for the message. */
static void ref_problem(const schema_doc *from, const char *ref, char *buf, size_t n) {
  char target[512];
  const char *frag = ref_target(from, ref, target, sizeof target);
  const schema_doc *d = frag && target[0] ? doc_by_uri(target) : from;
  if (!frag)
    snprintf(buf, n, "the reference is too long");
  else if (!d)
    snprintf(buf, n, "no embedded schema has the URI %.200s", target);
  else if (!d->root)
    snprintf(buf, n, "the embedded file %.100s is not valid JSON (byte %zu)", d->path,
             d->bad_offset);
  else
    snprintf(buf, n, "%.100s has no node at \"#%.100s\"", d->path, frag);
}

/* ---- the validation context --------------------------------------------- */

typedef struct {
  tm_errors *errs;
  bool quiet;                 /* count violations without recording them (if, not) */
  long nerr;                  /* violations seen so far, recorded or not */
  int depth;                  /* current schema nesting */
  long visits;                /* work done, bounded by MAX_VISITS */
  bool exhausted;             /* a guard tripped; stop descending */
  char exhausted_at[PTR_MAX]; /* where, and why (reported even if it */
  char exhausted_why[96];     /* tripped inside a quiet if/not test) */
  char ptr[PTR_MAX];          /* JSON pointer of the current instance */
  size_t plen;
  int ptr_depth; /* tokens in ptr */
  /* Evidence used to pick the most helpful branch of a failed oneOf/anyOf. */
  int branch_base; /* ptr_depth where the branch was entered */
  /* The "properties" of an enclosing schema applied to the same object, so
   * that a "required" in an if/then or oneOf branch can still say what the
   * missing field accepts. */
  const cJSON *props_hint;
  const schema_doc *props_hint_doc;
  int props_hint_depth;
  int hard;     /* wrong discriminator: const/enum/type at the branch's top */
  int evidence; /* matched const/enum and present required fields */
} vctx;

static bool apply(vctx *c, const schema_doc *doc, const cJSON *s, const cJSON *inst);

static void push_token(vctx *c, const char *tok, size_t *saved) {
  *saved = c->plen;
  size_t k = c->plen;
  if (k + 1 < PTR_MAX) c->ptr[k++] = '/';
  for (const char *p = tok; *p && k + 2 < PTR_MAX; p++) {
    if (*p == '~' || *p == '/') {
      c->ptr[k++] = '~';
      c->ptr[k++] = *p == '~' ? '0' : '1';
    } else {
      c->ptr[k++] = *p;
    }
  }
  c->ptr[k] = 0;
  c->plen = k;
  c->ptr_depth++;
}

static void push_index(vctx *c, int i, size_t *saved) {
  char buf[24];
  snprintf(buf, sizeof buf, "%d", i);
  push_token(c, buf, saved);
}

static void pop_token(vctx *c, size_t saved) {
  c->plen = saved;
  c->ptr[saved] = 0;
  c->ptr_depth--;
}

/* Records one violation at the current pointer (or at `ptr` if non-NULL),
 * skipping exact duplicates (the top-level schema and an engine schema may
 * both constrain the same field). */
static void fail_at(vctx *c, const char *ptr, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void fail_at(vctx *c, const char *ptr, const char *fmt, ...) {
  c->nerr++;
  if (c->quiet || !c->errs) return;
  char detail[sizeof((tm_error_item *)0)->detail];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(detail, sizeof detail, fmt, ap);
  va_end(ap);
  const char *p = ptr ? ptr : c->ptr;
  /* A full list only counts (tm_errors_add): skip the duplicate scan. */
  for (size_t i = 0; c->errs->count < TM_ERRORS_MAX && i < c->errs->count; i++)
    if (strncmp(c->errs->items[i].pointer, p, sizeof c->errs->items[i].pointer - 1) == 0 &&
        strcmp(c->errs->items[i].detail, detail) == 0)
      return;
  tm_errors_add(c->errs, p, "%s", detail);
}

/* ---- text helpers -------------------------------------------------------- */

typedef struct {
  char *b;
  size_t n, k;
} sbuf;

static void sb_add(sbuf *s, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb_add(sbuf *s, const char *fmt, ...) {
  if (s->k + 1 >= s->n) return;
  va_list ap;
  va_start(ap, fmt);
  int w = vsnprintf(s->b + s->k, s->n - s->k, fmt, ap);
  va_end(ap);
  if (w < 0) return;
  s->k += (size_t)w;
  if (s->k >= s->n) s->k = s->n - 1;
}

/* A JSON value as short text: strings quoted and cut, containers named. */
static void value_text(const cJSON *v, char *buf, size_t n) {
  if (cJSON_IsString(v)) {
    size_t len = strlen(v->valuestring);
    if (len > 48)
      snprintf(buf, n, "\"%.45s...\"", v->valuestring);
    else
      snprintf(buf, n, "\"%s\"", v->valuestring);
  } else if (cJSON_IsNumber(v)) {
    snprintf(buf, n, "%.10g", v->valuedouble);
  } else if (cJSON_IsTrue(v)) {
    snprintf(buf, n, "true");
  } else if (cJSON_IsFalse(v)) {
    snprintf(buf, n, "false");
  } else if (cJSON_IsNull(v)) {
    snprintf(buf, n, "null");
  } else if (cJSON_IsArray(v)) {
    snprintf(buf, n, "an array");
  } else {
    snprintf(buf, n, "an object");
  }
}

/* "is 13", "is \"cwx\"", "is an object": what the instance is. */
static void is_text(const cJSON *v, char *buf, size_t n) {
  char t[64];
  value_text(v, t, sizeof t);
  snprintf(buf, n, "is %s", t);
}

static const char *type_phrase(const char *t) {
  if (strcmp(t, "number") == 0) return "a number";
  if (strcmp(t, "integer") == 0) return "an integer";
  if (strcmp(t, "string") == 0) return "a string";
  if (strcmp(t, "boolean") == 0) return "true or false";
  if (strcmp(t, "null") == 0) return "null";
  if (strcmp(t, "object") == 0) return "an object";
  if (strcmp(t, "array") == 0) return "an array";
  return t;
}

static bool known_type(const char *t) {
  static const char *const types[] = {"number", "integer", "string", "boolean",
                                      "null",   "object",  "array"};
  for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
    if (strcmp(t, types[i]) == 0) return true;
  return false;
}

static const cJSON *kw(const cJSON *s, const char *name) {
  return cJSON_IsObject(s) ? cJSON_GetObjectItemCaseSensitive(s, name) : NULL;
}

static bool num_kw(const cJSON *s, const char *name, double *v) {
  const cJSON *k = kw(s, name);
  if (!cJSON_IsNumber(k)) return false;
  *v = k->valuedouble;
  return true;
}

/* Numeric bounds of a schema as text: " >= 3", " in (0, 1]", "" if none. */
static void range_suffix(const cJSON *s, sbuf *out) {
  double lo = 0, hi = 0, x;
  bool has_lo = false, has_hi = false, lo_open = false, hi_open = false;
  if (num_kw(s, "minimum", &x)) has_lo = true, lo = x;
  if (num_kw(s, "exclusiveMinimum", &x) && (!has_lo || x >= lo))
    has_lo = true, lo = x, lo_open = true;
  if (num_kw(s, "maximum", &x)) has_hi = true, hi = x;
  if (num_kw(s, "exclusiveMaximum", &x) && (!has_hi || x <= hi))
    has_hi = true, hi = x, hi_open = true;
  if (has_lo && has_hi)
    sb_add(out, " in %c%.10g, %.10g%c", lo_open ? '(' : '[', lo, hi, hi_open ? ')' : ']');
  else if (has_lo)
    sb_add(out, " %s %.10g", lo_open ? ">" : ">=", lo);
  else if (has_hi)
    sb_add(out, " %s %.10g", hi_open ? "<" : "<=", hi);
}

static void length_suffix(const cJSON *s, sbuf *out, const char *unit) {
  double lo = -1, hi = -1;
  bool l = num_kw(s, strcmp(unit, "item") == 0 ? "minItems" : "minLength", &lo);
  bool h = num_kw(s, strcmp(unit, "item") == 0 ? "maxItems" : "maxLength", &hi);
  if (l && h && lo == hi)
    sb_add(out, " of exactly %.0f %s%s", lo, unit, lo == 1 ? "" : "s");
  else if (l && h)
    sb_add(out, " of %.0f to %.0f %ss", lo, hi, unit);
  else if (l && lo > 0)
    sb_add(out, " of at least %.0f %s%s", lo, unit, lo == 1 ? "" : "s");
  else if (h)
    sb_add(out, " of at most %.0f %s%s", hi, unit, hi == 1 ? "" : "s");
}

static void list_values(const cJSON *arr, sbuf *out) {
  const cJSON *v;
  int i = 0;
  cJSON_ArrayForEach(v, arr) {
    char t[64];
    value_text(v, t, sizeof t);
    sb_add(out, "%s%s", i++ ? ", " : "", t);
  }
}

/* Summarises the values schema `s` accepts ("a number > 0", "one of \"cw\",
 * \"ccw\"", "an object with field \"level\""). Returns false for schemas too
 * rich to summarise in a phrase. */
static bool describe(const schema_doc *doc, const cJSON *s, sbuf *out, int depth) {
  if (depth > 8) return false;
  if (cJSON_IsTrue(s)) {
    sb_add(out, "any value");
    return true;
  }
  if (!cJSON_IsObject(s)) return false;
  const cJSON *ref = kw(s, "$ref");
  if (cJSON_IsString(ref)) {
    const schema_doc *d2;
    const cJSON *n2;
    if (!resolve_ref(doc, ref->valuestring, &d2, &n2)) return false;
    return describe(d2, n2, out, depth + 1);
  }
  const cJSON *c = kw(s, "const");
  if (c) {
    char t[64];
    value_text(c, t, sizeof t);
    sb_add(out, "%s", t);
    return true;
  }
  const cJSON *e = kw(s, "enum");
  if (cJSON_IsArray(e)) {
    if (cJSON_GetArraySize(e) == 1) {
      list_values(e, out);
    } else {
      sb_add(out, "one of ");
      list_values(e, out);
    }
    return true;
  }
  const cJSON *alts = kw(s, "anyOf");
  if (!alts) alts = kw(s, "oneOf");
  if (cJSON_IsArray(alts)) {
    const cJSON *b;
    int i = 0;
    cJSON_ArrayForEach(b, alts) {
      if (i++) sb_add(out, " or ");
      if (!describe(doc, b, out, depth + 1)) return false;
    }
    return i > 0;
  }
  const cJSON *type = kw(s, "type");
  const cJSON *req = kw(s, "required");
  if (cJSON_IsString(type)) {
    const char *t = type->valuestring;
    sb_add(out, "%s", type_phrase(t));
    if (strcmp(t, "number") == 0 || strcmp(t, "integer") == 0) range_suffix(s, out);
    if (strcmp(t, "string") == 0) length_suffix(s, out, "character");
    if (strcmp(t, "array") == 0) {
      length_suffix(s, out, "item");
      const cJSON *items = kw(s, "items");
      if (cJSON_IsObject(items)) {
        char tmp[160];
        sbuf ib = {tmp, sizeof tmp, 0};
        tmp[0] = 0;
        if (describe(doc, items, &ib, depth + 1)) sb_add(out, ", each %s", tmp);
      }
    }
  } else if (cJSON_IsArray(type)) {
    const cJSON *t;
    int i = 0, n = cJSON_GetArraySize(type);
    cJSON_ArrayForEach(t, type) {
      if (!cJSON_IsString(t)) return false;
      const char *tn = t->valuestring;
      sb_add(out, "%s%s", i == 0 ? "" : (i == n - 1 ? " or " : ", "), type_phrase(tn));
      /* Bounds belong to the type they constrain: "a number >= 0 or null". */
      if (strcmp(tn, "number") == 0 || strcmp(tn, "integer") == 0) range_suffix(s, out);
      if (strcmp(tn, "string") == 0) length_suffix(s, out, "character");
      i++;
    }
  } else if (cJSON_IsArray(req)) {
    /* Without a type, "an object with field x" is only true if nothing
     * constrains the fields' values. */
    const cJSON *p, *props = kw(s, "properties");
    cJSON_ArrayForEach(p, props) {
      if (!cJSON_IsTrue(p)) return false;
    }
    sb_add(out, "an object");
  } else {
    return false;
  }
  if (cJSON_IsArray(req) && cJSON_GetArraySize(req) > 0) {
    sb_add(out, " with field%s ", cJSON_GetArraySize(req) > 1 ? "s" : "");
    list_values(req, out);
  }
  return true;
}

/* "must be <describe>" or, failing that, the fallback text. */
static void must_be(const schema_doc *doc, const cJSON *s, char *buf, size_t n,
                    const char *fallback) {
  sbuf b = {buf, n, 0};
  buf[0] = 0;
  sb_add(&b, "must be ");
  if (!describe(doc, s, &b, 0)) {
    b.k = 0;
    buf[0] = 0;
    sb_add(&b, "%s", fallback);
  }
}

/* Edit distance of short keys, for "did you mean" hints (bounded input). */
static int edit_distance(const char *a, const char *b) {
  size_t la = strlen(a), lb = strlen(b);
  if (la > 40 || lb > 40) return 99;
  int prev[41], cur[41];
  for (size_t j = 0; j <= lb; j++) prev[j] = (int)j;
  for (size_t i = 1; i <= la; i++) {
    cur[0] = (int)i;
    for (size_t j = 1; j <= lb; j++) {
      int sub = prev[j - 1] + (a[i - 1] != b[j - 1]);
      int del = prev[j] + 1, ins = cur[j - 1] + 1;
      cur[j] = sub < del ? (sub < ins ? sub : ins) : (del < ins ? del : ins);
    }
    memcpy(prev, cur, sizeof(int) * (lb + 1));
  }
  return prev[lb];
}

/* ---- keyword checks ------------------------------------------------------ */

static bool is_type(const cJSON *v, const char *t) {
  if (strcmp(t, "object") == 0) return cJSON_IsObject(v);
  if (strcmp(t, "array") == 0) return cJSON_IsArray(v);
  if (strcmp(t, "string") == 0) return cJSON_IsString(v);
  if (strcmp(t, "boolean") == 0) return cJSON_IsBool(v);
  if (strcmp(t, "null") == 0) return cJSON_IsNull(v);
  /* JSON has no NaN or infinity; cJSON reads 1e999 as inf: refuse it. */
  if (strcmp(t, "number") == 0) return cJSON_IsNumber(v) && isfinite(v->valuedouble);
  if (strcmp(t, "integer") == 0)
    return cJSON_IsNumber(v) && isfinite(v->valuedouble) && floor(v->valuedouble) == v->valuedouble;
  return false;
}

static bool at_branch_top(const vctx *c, int extra) {
  return c->ptr_depth - c->branch_base <= extra;
}

static void check_type(vctx *c, const schema_doc *doc, const cJSON *s, const cJSON *type,
                       const cJSON *inst) {
  bool ok = false;
  if (cJSON_IsString(type)) {
    ok = is_type(inst, type->valuestring);
  } else if (cJSON_IsArray(type)) {
    const cJSON *t;
    cJSON_ArrayForEach(t, type) {
      if (cJSON_IsString(t) && is_type(inst, t->valuestring)) ok = true;
    }
  } else {
    return;
  }
  if (ok) return;
  if (!c->quiet && at_branch_top(c, 0)) c->hard++;
  char is[80], want[256];
  is_text(inst, is, sizeof is);
  must_be(doc, s, want, sizeof want, "must be of another type");
  if (cJSON_IsNumber(inst) && !isfinite(inst->valuedouble))
    fail_at(c, NULL, "is not a finite number; %s", want);
  else
    fail_at(c, NULL, "%s; %s", is, want);
}

static void check_number(vctx *c, const cJSON *s, const cJSON *inst) {
  if (!cJSON_IsNumber(inst) || !isfinite(inst->valuedouble)) return;
  double v = inst->valuedouble, x;
  bool bad = (num_kw(s, "minimum", &x) && v < x) || (num_kw(s, "exclusiveMinimum", &x) && v <= x) ||
             (num_kw(s, "maximum", &x) && v > x) || (num_kw(s, "exclusiveMaximum", &x) && v >= x);
  if (!bad) return;
  char buf[160];
  sbuf b = {buf, sizeof buf, 0};
  buf[0] = 0;
  const cJSON *type = kw(s, "type");
  bool integer = cJSON_IsString(type) && strcmp(type->valuestring, "integer") == 0;
  sb_add(&b, "%s", integer ? "an integer" : "a number");
  range_suffix(s, &b);
  fail_at(c, NULL, "is %.10g; must be %s", v, buf);
}

static size_t utf8_length(const char *s) {
  size_t n = 0;
  for (const unsigned char *p = (const unsigned char *)s; *p; p++)
    if ((*p & 0xC0) != 0x80) n++;
  return n;
}

static void check_string(vctx *c, const cJSON *s, const cJSON *inst) {
  if (!cJSON_IsString(inst)) return;
  double lo, hi;
  size_t n = utf8_length(inst->valuestring);
  bool bad = (num_kw(s, "minLength", &lo) && (double)n < lo) ||
             (num_kw(s, "maxLength", &hi) && (double)n > hi);
  if (!bad) return;
  char buf[160];
  sbuf b = {buf, sizeof buf, 0};
  buf[0] = 0;
  sb_add(&b, "a string");
  length_suffix(s, &b, "character");
  fail_at(c, NULL, "has %zu characters; must be %s", n, buf);
}

/* Total order on scalars for the sorted uniqueness check. */
static int scalar_rank(const cJSON *v) {
  if (cJSON_IsNull(v)) return 0;
  if (cJSON_IsFalse(v)) return 1;
  if (cJSON_IsTrue(v)) return 2;
  if (cJSON_IsNumber(v)) return 3;
  return 4;
}

typedef struct {
  const cJSON *v;
  int index;
} ranked;

static int cmp_scalar(const void *pa, const void *pb) {
  const ranked *a = pa, *b = pb;
  int ra = scalar_rank(a->v), rb = scalar_rank(b->v);
  if (ra != rb) return ra - rb;
  int r = 0;
  if (ra == 3)
    r = a->v->valuedouble < b->v->valuedouble ? -1 : a->v->valuedouble > b->v->valuedouble;
  else if (ra == 4)
    r = strcmp(a->v->valuestring, b->v->valuestring);
  return r ? r : a->index - b->index;
}

static void report_duplicate(vctx *c, int later, const cJSON *later_v, int first) {
  size_t saved;
  char t[64];
  value_text(later_v, t, sizeof t);
  push_index(c, later, &saved);
  fail_at(c, NULL, "repeats item %d (%s); items must be unique", first, t);
  pop_token(c, saved);
}

static void check_unique(vctx *c, const cJSON *inst) {
  int n = cJSON_GetArraySize(inst);
  if (n < 2) return;
  bool scalars = true;
  const cJSON *v;
  cJSON_ArrayForEach(v, inst) {
    if (cJSON_IsArray(v) || cJSON_IsObject(v)) scalars = false;
  }
  if (scalars) {
    ranked *r = malloc((size_t)n * sizeof *r);
    if (!r) {
      fail_at(c, NULL, "could not check that items are unique (out of memory)");
      return;
    }
    int i = 0;
    cJSON_ArrayForEach(v, inst) r[i] = (ranked){v, i}, i++;
    qsort(r, (size_t)n, sizeof *r, cmp_scalar);
    /* Equal items are adjacent, in document order: report later copies
     * against the start of their run, tracked as we go (walking back to it
     * for every copy made n identical items cost n^2 / 2 comparisons). */
    int first = 0;
    for (i = 1; i < n; i++) {
      if (scalar_rank(r[i].v) == scalar_rank(r[i - 1].v) && cJSON_Compare(r[i].v, r[i - 1].v, 1))
        report_duplicate(c, r[i].index, r[i].v, r[first].index);
      else
        first = i;
    }
    free(r);
    return;
  }
  if ((long)n * (long)n / 2 > MAX_UNIQUE_PAIRS) {
    fail_at(c, NULL, "has %d structured items; uniqueness can be checked for at most %d", n,
            (int)sqrt(2.0 * MAX_UNIQUE_PAIRS));
    return;
  }
  int i = 0;
  const cJSON *a;
  cJSON_ArrayForEach(a, inst) {
    int j = 0;
    const cJSON *b;
    cJSON_ArrayForEach(b, inst) {
      if (j >= i) break;
      if (cJSON_Compare(a, b, 1)) {
        report_duplicate(c, i, a, j);
        break;
      }
      j++;
    }
    i++;
  }
}

static void check_array(vctx *c, const schema_doc *doc, const cJSON *s, const cJSON *inst) {
  if (!cJSON_IsArray(inst)) return;
  int n = cJSON_GetArraySize(inst);
  double lo, hi;
  bool bad = (num_kw(s, "minItems", &lo) && n < lo) || (num_kw(s, "maxItems", &hi) && n > hi);
  if (bad) {
    char buf[160];
    sbuf b = {buf, sizeof buf, 0};
    buf[0] = 0;
    sb_add(&b, "an array");
    length_suffix(s, &b, "item");
    fail_at(c, NULL, "has %d item%s; must be %s", n, n == 1 ? "" : "s", buf);
  }
  const cJSON *prefix = kw(s, "prefixItems");
  const cJSON *items = kw(s, "items");
  int np = cJSON_IsArray(prefix) ? cJSON_GetArraySize(prefix) : 0;
  const cJSON *ps = cJSON_IsArray(prefix) ? prefix->child : NULL;
  int i = 0;
  const cJSON *v;
  cJSON_ArrayForEach(v, inst) {
    if (c->exhausted) break;
    size_t saved;
    if (i < np) {
      push_index(c, i, &saved);
      apply(c, doc, ps, v);
      pop_token(c, saved);
      ps = ps->next;
    } else if (cJSON_IsFalse(items)) {
      push_index(c, i, &saved);
      fail_at(c, NULL, "unexpected item; the array takes at most %d item%s", np,
              np == 1 ? "" : "s");
      pop_token(c, saved);
    } else if (items) {
      push_index(c, i, &saved);
      apply(c, doc, items, v);
      pop_token(c, saved);
    }
    i++;
  }
  const cJSON *u = kw(s, "uniqueItems");
  if (cJSON_IsTrue(u)) check_unique(c, inst);
}

static int cmp_member(const void *pa, const void *pb) {
  const ranked *a = pa, *b = pb;
  int r = strcmp(a->v->string, b->v->string);
  return r ? r : a->index - b->index;
}

/* JSON allows repeated member names but their meaning is undefined (RFC 8259
 * §4); cJSON keeps both and readers see the first. Refuse them. */
static void check_duplicate_keys(vctx *c, const cJSON *inst) {
  int n = cJSON_GetArraySize(inst);
  if (n < 2) return;
  ranked *r = malloc((size_t)n * sizeof *r);
  if (!r) return;
  int i = 0;
  const cJSON *m;
  cJSON_ArrayForEach(m, inst) r[i] = (ranked){m, i}, i++;
  qsort(r, (size_t)n, sizeof *r, cmp_member);
  for (i = 1; i < n; i++)
    if (strcmp(r[i].v->string, r[i - 1].v->string) == 0) {
      size_t saved;
      push_token(c, r[i].v->string, &saved);
      fail_at(c, NULL, "field given more than once; give each field once");
      pop_token(c, saved);
    }
  free(r);
}

static void check_object(vctx *c, const schema_doc *doc, const cJSON *s, const cJSON *inst) {
  if (!cJSON_IsObject(inst)) return;
  const cJSON *props = kw(s, "properties");
  const cJSON *addl = kw(s, "additionalProperties");
  const cJSON *req = kw(s, "required");
  if (cJSON_IsArray(req)) {
    const cJSON *r;
    cJSON_ArrayForEach(r, req) {
      if (!cJSON_IsString(r)) continue;
      if (cJSON_GetObjectItemCaseSensitive(inst, r->valuestring)) {
        if (!c->quiet && at_branch_top(c, 0)) c->evidence++;
        continue;
      }
      size_t saved;
      push_token(c, r->valuestring, &saved);
      char want[256] = "";
      const cJSON *ps = props ? cJSON_GetObjectItemCaseSensitive(props, r->valuestring) : NULL;
      const schema_doc *pd = doc;
      if (!ps && c->props_hint && c->props_hint_depth == c->ptr_depth - 1) { /* after the push */
        ps = cJSON_GetObjectItemCaseSensitive(c->props_hint, r->valuestring);
        pd = c->props_hint_doc;
      }
      if (ps) must_be(pd, ps, want, sizeof want, "");
      fail_at(c, NULL, "required field missing%s%s", want[0] ? "; " : "", want);
      pop_token(c, saved);
    }
  }
  check_duplicate_keys(c, inst);
  const cJSON *m;
  cJSON_ArrayForEach(m, inst) {
    if (c->exhausted) break;
    const cJSON *ps = props ? cJSON_GetObjectItemCaseSensitive(props, m->string) : NULL;
    size_t saved;
    if (ps) {
      push_token(c, m->string, &saved);
      apply(c, doc, ps, m);
      pop_token(c, saved);
    } else if (cJSON_IsFalse(addl)) {
      push_token(c, m->string, &saved);
      char buf[300];
      sbuf b = {buf, sizeof buf, 0};
      buf[0] = 0;
      const cJSON *p;
      const char *best = NULL;
      /* Suggest only close matches: one edit for short names, two for long. */
      int best_d = strlen(m->string) >= 5 ? 3 : 2;
      cJSON_ArrayForEach(p, props) {
        int d = edit_distance(m->string, p->string);
        if (d < best_d) best_d = d, best = p->string;
      }
      if (best) sb_add(&b, "did you mean \"%s\"? ", best);
      sb_add(&b, "accepted fields are: ");
      int i = 0;
      cJSON_ArrayForEach(p, props) sb_add(&b, "%s%s", i++ ? ", " : "", p->string);
      if (!i) sb_add(&b, "none");
      fail_at(c, NULL, "unknown field; %s", buf);
      pop_token(c, saved);
    } else if (addl) {
      push_token(c, m->string, &saved);
      apply(c, doc, addl, m);
      pop_token(c, saved);
    }
  }
}

/* Runs `s` on `inst` into a private error list, keeping the branch evidence. */
typedef struct {
  tm_errors errs;
  long nerr;
  int hard, evidence;
  int max_rel_depth; /* deepest error pointer below the branch (0 = at it) */
} branch_run;

static void run_branch(vctx *c, const schema_doc *doc, const cJSON *s, const cJSON *inst,
                       branch_run *out) {
  memset(out, 0, sizeof *out);
  tm_errors *saved_errs = c->errs;
  long saved_nerr = c->nerr;
  int saved_base = c->branch_base, saved_hard = c->hard, saved_ev = c->evidence;
  c->errs = &out->errs;
  c->branch_base = c->ptr_depth;
  c->hard = c->evidence = 0;
  apply(c, doc, s, inst);
  out->nerr = c->nerr - saved_nerr;
  out->hard = c->hard;
  out->evidence = c->evidence;
  for (size_t i = 0; i < out->errs.count; i++) {
    int d = 0;
    for (const char *p = out->errs.items[i].pointer + c->plen; *p; p++) d += *p == '/';
    if (d > out->max_rel_depth) out->max_rel_depth = d;
  }
  c->errs = saved_errs;
  c->nerr = saved_nerr;
  c->branch_base = saved_base;
  c->hard = saved_hard;
  c->evidence = saved_ev;
}

static bool better_branch(const branch_run *a, const branch_run *b) {
  if (a->hard != b->hard) return a->hard < b->hard;
  if (a->evidence != b->evidence) return a->evidence > b->evidence;
  return a->nerr < b->nerr;
}

static bool quiet_valid(vctx *c, const schema_doc *doc, const cJSON *s, const cJSON *inst) {
  bool q = c->quiet;
  long n = c->nerr;
  c->quiet = true;
  apply(c, doc, s, inst);
  c->quiet = q;
  bool ok = c->nerr == n;
  c->nerr = n;
  return ok;
}

/* oneOf / anyOf: on failure report the most helpful branch (the one whose
 * discriminating const/required matched); for a scalar with every branch
 * failing right at it, one combined "must be A or B". */
static void check_alternatives(vctx *c, const schema_doc *doc, const cJSON *alts, const cJSON *inst,
                               bool one) {
  int n = cJSON_GetArraySize(alts);
  if (n <= 0) return;
  if (c->quiet) {
    int pass = 0;
    const cJSON *b;
    cJSON_ArrayForEach(b, alts) {
      if (quiet_valid(c, doc, b, inst)) pass++;
      if (!one && pass) return;
      if (pass > 1) break;
    }
    if (pass == 0 || (one && pass > 1)) c->nerr++;
    return;
  }
  branch_run *runs = calloc((size_t)n, sizeof *runs);
  if (!runs) {
    fail_at(c, NULL, "could not be validated (out of memory)");
    return;
  }
  int pass = 0, first_pass = -1, second_pass = -1, best = -1;
  bool all_flat = true;
  int i = 0;
  const cJSON *b;
  cJSON_ArrayForEach(b, alts) {
    run_branch(c, doc, b, inst, &runs[i]);
    if (runs[i].nerr == 0) {
      pass++;
      if (first_pass < 0)
        first_pass = i;
      else if (second_pass < 0)
        second_pass = i;
      if (!one) break;
    } else {
      if (runs[i].max_rel_depth > 0) all_flat = false;
      if (best < 0 || better_branch(&runs[i], &runs[best])) best = i;
    }
    i++;
  }
  if (one && pass > 1) {
    char d1[160] = "", d2[160] = "";
    sbuf b1 = {d1, sizeof d1, 0}, b2 = {d2, sizeof d2, 0};
    const cJSON *s1 = cJSON_GetArrayItem(alts, first_pass),
                *s2 = cJSON_GetArrayItem(alts, second_pass);
    if (describe(doc, s1, &b1, 0) && describe(doc, s2, &b2, 0))
      fail_at(c, NULL, "must match exactly one alternative, but matches both %s and %s", d1, d2);
    else
      fail_at(c, NULL, "must match exactly one alternative, but matches alternatives %d and %d",
              first_pass + 1, second_pass + 1);
  } else if (pass == 0) {
    char buf[300];
    sbuf sb = {buf, sizeof buf, 0};
    buf[0] = 0;
    bool combined = all_flat && !cJSON_IsObject(inst) && !cJSON_IsArray(inst);
    if (combined) {
      char is[80];
      is_text(inst, is, sizeof is);
      sb_add(&sb, "%s; must be ", is);
      size_t head = sb.k;
      char seen[8][160]; /* the same phrase twice reads badly */
      int nseen = 0;
      cJSON_ArrayForEach(b, alts) {
        char one_desc[160] = "";
        sbuf ob = {one_desc, sizeof one_desc, 0};
        if (!describe(doc, b, &ob, 0) || !one_desc[0] || nseen == 8) {
          combined = false;
          break;
        }
        bool dup = false;
        for (int k = 0; k < nseen; k++) dup = dup || strcmp(seen[k], one_desc) == 0;
        if (dup) continue;
        memcpy(seen[nseen++], one_desc, sizeof one_desc);
        sb_add(&sb, "%s%s", sb.k > head ? " or " : "", one_desc);
      }
    }
    if (combined) {
      fail_at(c, NULL, "%s", buf);
    } else {
      tm_errors *e = &runs[best].errs;
      for (size_t k = 0; k < e->count; k++)
        fail_at(c, e->items[k].pointer, "%s", e->items[k].detail);
      /* Violations beyond the branch's list cap still count. */
      c->nerr += runs[best].nerr - (long)(e->count ? e->count : 0);
      if (e->count == 0) fail_at(c, NULL, "matches none of the accepted alternatives");
      if (c->errs) c->errs->dropped += e->dropped;
    }
  }
  for (int k = 0; k < n; k++) tm_errors_free(&runs[k].errs);
  free(runs);
}

static void check_not(vctx *c, const schema_doc *doc, const cJSON *sub, const cJSON *inst) {
  if (!quiet_valid(c, doc, sub, inst)) return;
  const cJSON *req = kw(sub, "required");
  int nreq = cJSON_IsArray(req) ? cJSON_GetArraySize(req) : 0;
  /* {"required": [a, b]} and its strict-mode spelling with
   * "properties": {a: true, b: true} both mean "not a and b together". */
  bool only_required = nreq > 0;
  const cJSON *k;
  cJSON_ArrayForEach(k, sub) {
    if (strcmp(k->string, "required") == 0) continue;
    if (strcmp(k->string, "properties") != 0 || !cJSON_IsObject(k)) {
      only_required = false;
      continue;
    }
    const cJSON *p;
    cJSON_ArrayForEach(p, k) {
      if (!cJSON_IsTrue(p)) only_required = false;
    }
  }
  if (nreq == 2 && only_required) {
    fail_at(c, NULL, "must not have both \"%s\" and \"%s\"; give only one of them",
            cJSON_GetArrayItem(req, 0)->valuestring, cJSON_GetArrayItem(req, 1)->valuestring);
    return;
  }
  char buf[300];
  sbuf b = {buf, sizeof buf, 0};
  buf[0] = 0;
  if (only_required) {
    sb_add(&b, "must not have all of the fields ");
    list_values(req, &b);
    fail_at(c, NULL, "%s", buf);
    return;
  }
  sb_add(&b, "must not be ");
  if (describe(doc, sub, &b, 0))
    fail_at(c, NULL, "%s", buf);
  else
    fail_at(c, NULL, "matches a form that is excluded here");
}

static void check_enum_const(vctx *c, const cJSON *s, const cJSON *inst) {
  const cJSON *cst = kw(s, "const");
  if (cst) {
    if (cJSON_Compare(cst, inst, 1)) {
      if (!c->quiet && at_branch_top(c, 1)) c->evidence++;
    } else {
      if (!c->quiet && at_branch_top(c, 1)) c->hard++;
      char is[80], t[64];
      is_text(inst, is, sizeof is);
      value_text(cst, t, sizeof t);
      fail_at(c, NULL, "%s; must be %s", is, t);
    }
  }
  const cJSON *e = kw(s, "enum");
  if (cJSON_IsArray(e)) {
    const cJSON *v;
    bool found = false;
    cJSON_ArrayForEach(v, e) {
      if (cJSON_Compare(v, inst, 1)) found = true;
    }
    if (found) {
      if (!c->quiet && at_branch_top(c, 1)) c->evidence++;
    } else {
      if (!c->quiet && at_branch_top(c, 1)) c->hard++;
      char buf[300], is[80];
      sbuf b = {buf, sizeof buf, 0};
      buf[0] = 0;
      is_text(inst, is, sizeof is);
      if (cJSON_GetArraySize(e) == 1) {
        sb_add(&b, "%s; must be ", is);
      } else {
        sb_add(&b, "%s; must be one of ", is);
      }
      list_values(e, &b);
      fail_at(c, NULL, "%s", buf);
    }
  }
}

/* Applies schema `s` (from document `doc`) to `inst` at c->ptr. Returns true
 * if no violation was found. */
static bool apply(vctx *c, const schema_doc *doc, const cJSON *s, const cJSON *inst) {
  long before = c->nerr;
  if (c->exhausted) return false;
  if (++c->visits > MAX_VISITS || c->depth >= MAX_DEPTH) {
    c->exhausted = true;
    snprintf(c->exhausted_at, sizeof c->exhausted_at, "%s", c->ptr);
    if (c->depth >= MAX_DEPTH)
      snprintf(c->exhausted_why, sizeof c->exhausted_why,
               "nested too deeply to validate (more than %d levels)", MAX_DEPTH);
    else
      snprintf(c->exhausted_why, sizeof c->exhausted_why, "the document is too large to validate");
    fail_at(c, NULL, "%s", c->exhausted_why);
    return false;
  }
  if (cJSON_IsTrue(s)) return true;
  if (cJSON_IsFalse(s)) {
    fail_at(c, NULL, "is not allowed here");
    return false;
  }
  if (!cJSON_IsObject(s)) return true;
  c->depth++;
  const cJSON *ref = kw(s, "$ref");
  if (cJSON_IsString(ref)) {
    const schema_doc *d2;
    const cJSON *n2;
    if (resolve_ref(doc, ref->valuestring, &d2, &n2))
      apply(c, d2, n2, inst);
    else {
      char why[256];
      ref_problem(doc, ref->valuestring, why, sizeof why);
      fail_at(c, NULL,
              "cannot be validated: the schema reference \"%.80s\" does not resolve: %s "
              "(a defect of the embedded schemas)",
              ref->valuestring, why);
    }
  }
  const cJSON *saved_hint = c->props_hint;
  const schema_doc *saved_hint_doc = c->props_hint_doc;
  int saved_hint_depth = c->props_hint_depth;
  const cJSON *props = kw(s, "properties");
  if (cJSON_IsObject(props) && cJSON_IsObject(inst)) {
    c->props_hint = props;
    c->props_hint_doc = doc;
    c->props_hint_depth = c->ptr_depth;
  }
  const cJSON *type = kw(s, "type");
  if (type) check_type(c, doc, s, type, inst);
  check_enum_const(c, s, inst);
  check_number(c, s, inst);
  check_string(c, s, inst);
  check_array(c, doc, s, inst);
  check_object(c, doc, s, inst);
  const cJSON *all = kw(s, "allOf");
  if (cJSON_IsArray(all)) {
    const cJSON *b;
    cJSON_ArrayForEach(b, all) apply(c, doc, b, inst);
  }
  const cJSON *any = kw(s, "anyOf");
  if (cJSON_IsArray(any)) check_alternatives(c, doc, any, inst, false);
  const cJSON *one = kw(s, "oneOf");
  if (cJSON_IsArray(one)) check_alternatives(c, doc, one, inst, true);
  const cJSON *not = kw(s, "not");
  if (not ) check_not(c, doc, not, inst);
  const cJSON *iff = kw(s, "if");
  if (iff) {
    const cJSON *then = kw(s, "then"), *els = kw(s, "else");
    if (quiet_valid(c, doc, iff, inst)) {
      if (then) apply(c, doc, then, inst);
    } else if (els) {
      apply(c, doc, els, inst);
    }
  }
  c->props_hint = saved_hint;
  c->props_hint_doc = saved_hint_doc;
  c->props_hint_depth = saved_hint_depth;
  c->depth--;
  return c->nerr == before;
}

/* ---- public API ---------------------------------------------------------- */

static tm_status validate_with(const schema_doc *doc, const cJSON *s, const cJSON *inst,
                               tm_errors *errs) {
  if (!inst) return tm_errors_add(errs, "", "no document to validate");
  vctx *c = calloc(1, sizeof *c);
  if (!c) {
    tm_errors_add(errs, "", "could not be validated (out of memory)");
    return TM_EINVAL;
  }
  c->errs = errs;
  bool ok = apply(c, doc, s, inst);
  if (c->exhausted) {
    /* Never pass a document that was not fully checked. */
    ok = false;
    c->quiet = false;
    fail_at(c, c->exhausted_at, "%s", c->exhausted_why);
  }
  free(c);
  return ok ? TM_OK : TM_EINVAL;
}

static bool doc_usable(const schema_doc *d, tm_errors *errs) {
  if (d && d->root) return true;
  if (d)
    tm_errors_add(errs, "",
                  "cannot be validated: the embedded schema %s is not valid JSON "
                  "(byte %zu); this is a defect of the build",
                  d->path, d->bad_offset);
  return false;
}

tm_status tm_schema_validate(const cJSON *scene, tm_errors *errs) {
  ensure_loaded();
  const schema_doc *d = doc_by_path("scene.schema.json");
  if (!d) return tm_errors_add(errs, "", "cannot be validated: scene.schema.json is not embedded");
  /* A broken engine schema surfaces where it is referenced, not here. */
  if (!doc_usable(d, errs)) return TM_EINVAL;
  return validate_with(d, d->root, scene, errs);
}

tm_status tm_schema_validate_ref(const char *ref, const cJSON *doc, tm_errors *errs) {
  ensure_loaded();
  if (!ref) return tm_errors_add(errs, "", "no schema named");
  char full[512];
  if (strstr(ref, "://") || ref[0] == '#')
    snprintf(full, sizeof full, "%s", ref);
  else
    snprintf(full, sizeof full, "%s%s", TM_SCHEMA_BASE, ref);
  const char *hash = strchr(full, '#');
  char uri[512];
  snprintf(uri, sizeof uri, "%.*s", hash ? (int)(hash - full) : (int)strlen(full), full);
  const schema_doc *d = doc_by_uri(uri);
  if (!d) return tm_errors_add(errs, "", "unknown schema \"%.200s\"", ref);
  if (!doc_usable(d, errs)) return TM_EINVAL;
  const schema_doc *d2;
  const cJSON *node;
  if (!resolve_ref(d, hash ? hash : "", &d2, &node))
    return tm_errors_add(errs, "", "schema fragment \"%.200s\" does not resolve", ref);
  return validate_with(d2, node, doc, errs);
}

tm_status tm_schema_validate_with(const cJSON *schema, const cJSON *doc, tm_errors *errs) {
  ensure_loaded();
  schema_doc *d = calloc(1, sizeof *d);
  if (!d) return tm_errors_add(errs, "", "could not be validated (out of memory)");
  d->path = "(inline)";
  snprintf(d->uri, sizeof d->uri, "%sinline.schema.json", TM_SCHEMA_BASE);
  const cJSON *id = kw(schema, "$id");
  if (cJSON_IsString(id)) snprintf(d->id, sizeof d->id, "%s", id->valuestring);
  d->root = (cJSON *)schema; /* read only */
  tm_status st = validate_with(d, schema, doc, errs);
  free(d);
  return st;
}

const char *tm_schema_text(const char *path) {
  for (int i = 0; path && tm_schema_files[i].path; i++)
    if (strcmp(tm_schema_files[i].path, path) == 0) return tm_schema_files[i].text;
  return NULL;
}

const char *tm_schema_scene_text(void) {
  const char *t = tm_schema_text("scene.schema.json");
  return t ? t : "{}";
}

/* ---- lint of the embedded schemas ---------------------------------------- */

typedef enum {
  K_ANY,
  K_SCHEMA,
  K_SCHEMA_ARRAY,
  K_SCHEMA_MAP,
  K_NUMBER,
  K_COUNT,
  K_BOOL,
  K_STRING,
  K_STRING_ARRAY,
  K_ARRAY,
  K_TYPE
} kw_kind;

static const struct {
  const char *name;
  kw_kind kind;
} g_keywords[] = {
    {"$schema", K_STRING},
    {"$id", K_STRING},
    {"$ref", K_STRING},
    {"$defs", K_SCHEMA_MAP},
    {"$comment", K_STRING},
    {"title", K_STRING},
    {"description", K_STRING},
    {"default", K_ANY},
    {"examples", K_ARRAY},
    {"type", K_TYPE},
    {"enum", K_ARRAY},
    {"const", K_ANY},
    {"minimum", K_NUMBER},
    {"maximum", K_NUMBER},
    {"exclusiveMinimum", K_NUMBER},
    {"exclusiveMaximum", K_NUMBER},
    {"minLength", K_COUNT},
    {"maxLength", K_COUNT},
    {"minItems", K_COUNT},
    {"maxItems", K_COUNT},
    {"uniqueItems", K_BOOL},
    {"required", K_STRING_ARRAY},
    {"properties", K_SCHEMA_MAP},
    {"additionalProperties", K_SCHEMA},
    {"items", K_SCHEMA},
    {"prefixItems", K_SCHEMA_ARRAY},
    {"oneOf", K_SCHEMA_ARRAY},
    {"anyOf", K_SCHEMA_ARRAY},
    {"allOf", K_SCHEMA_ARRAY},
    {"not", K_SCHEMA},
    {"if", K_SCHEMA},
    {"then", K_SCHEMA},
    {"else", K_SCHEMA},
};

typedef struct {
  const schema_doc *doc;
  tm_errors *errs;
  int in_condition; /* inside if/not: a test, not a field definition */
  char ptr[PTR_MAX];
} lint_ctx;

static void lint_fail(lint_ctx *l, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void lint_fail(lint_ctx *l, const char *fmt, ...) {
  char detail[320], where[400];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(detail, sizeof detail, fmt, ap);
  va_end(ap);
  snprintf(where, sizeof where, "%.60s#%.300s", l->doc->path, l->ptr);
  tm_errors_add(l->errs, where, "%s", detail);
}

static void lint_schema(lint_ctx *l, const cJSON *s, int depth, bool is_property);

static void lint_value(lint_ctx *l, const cJSON *s, const cJSON *v, const char *what) {
  tm_errors tmp = {0};
  if (validate_with(l->doc, s, v, &tmp) != TM_OK) {
    char t[64];
    value_text(v, t, sizeof t);
    const tm_error_item *it = tmp.count ? &tmp.items[0] : NULL;
    lint_fail(l, "%s %s is refused by its own schema: %s%s%.200s", what, t, it ? it->pointer : "",
              it && it->pointer[0] ? ": " : "", it ? it->detail : "");
  }
  tm_errors_free(&tmp);
}

static void lint_child(lint_ctx *l, const char *tok, const cJSON *s, int depth, bool is_property) {
  size_t n = strlen(l->ptr);
  size_t k = n;
  if (k + 1 < PTR_MAX) l->ptr[k++] = '/';
  for (const char *p = tok; *p && k + 2 < PTR_MAX; p++) {
    if (*p == '~' || *p == '/') {
      l->ptr[k++] = '~';
      l->ptr[k++] = *p == '~' ? '0' : '1';
    } else {
      l->ptr[k++] = *p;
    }
  }
  l->ptr[k] = 0;
  lint_schema(l, s, depth + 1, is_property);
  l->ptr[n] = 0;
}

static void lint_schema(lint_ctx *l, const cJSON *s, int depth, bool is_property) {
  if (depth > MAX_DEPTH) return lint_fail(l, "schema nested too deeply");
  if (cJSON_IsBool(s)) return;
  if (!cJSON_IsObject(s)) return lint_fail(l, "a schema must be an object or a boolean");
  if (is_property && !l->in_condition && !cJSON_IsString(kw(s, "description")) &&
      !cJSON_IsString(kw(s, "$ref")))
    lint_fail(l, "property has no \"description\" (say what it is, with its unit)");
  const cJSON *m;
  cJSON_ArrayForEach(m, s) {
    int k = -1;
    for (size_t i = 0; i < sizeof g_keywords / sizeof g_keywords[0]; i++)
      if (strcmp(g_keywords[i].name, m->string) == 0) k = (int)i;
    size_t n = strlen(l->ptr);
    snprintf(l->ptr + n, PTR_MAX - n, "/%s", m->string);
    if (k < 0) {
      lint_fail(l, "keyword \"%s\" is outside the subset the validator interprets", m->string);
      l->ptr[n] = 0;
      continue;
    }
    bool ok = true;
    const cJSON *e;
    switch (g_keywords[k].kind) {
    case K_ANY:
      break;
    case K_STRING:
      ok = cJSON_IsString(m);
      break;
    case K_BOOL:
      ok = cJSON_IsBool(m);
      break;
    case K_NUMBER:
      ok = cJSON_IsNumber(m);
      break;
    case K_COUNT:
      ok = cJSON_IsNumber(m) && m->valuedouble >= 0 && floor(m->valuedouble) == m->valuedouble;
      break;
    case K_ARRAY:
      ok = cJSON_IsArray(m);
      break;
    case K_STRING_ARRAY:
      ok = cJSON_IsArray(m);
      cJSON_ArrayForEach(e, m) ok = ok && cJSON_IsString(e);
      break;
    case K_TYPE:
      if (cJSON_IsString(m)) {
        ok = known_type(m->valuestring);
      } else {
        ok = cJSON_IsArray(m) && cJSON_GetArraySize(m) > 0;
        cJSON_ArrayForEach(e, m) ok = ok && cJSON_IsString(e) && known_type(e->valuestring);
      }
      break;
    case K_SCHEMA: {
      bool cond = strcmp(m->string, "if") == 0 || strcmp(m->string, "not") == 0;
      l->ptr[n] = 0;
      l->in_condition += cond;
      lint_child(l, m->string, m, depth, false);
      l->in_condition -= cond;
      snprintf(l->ptr + n, PTR_MAX - n, "/%s", m->string);
      break;
    }
    case K_SCHEMA_ARRAY: {
      ok = cJSON_IsArray(m) && cJSON_GetArraySize(m) > 0;
      int i = 0;
      cJSON_ArrayForEach(e, m) {
        char idx[16];
        snprintf(idx, sizeof idx, "%d", i++);
        lint_child(l, idx, e, depth, false);
      }
      break;
    }
    case K_SCHEMA_MAP:
      ok = cJSON_IsObject(m);
      cJSON_ArrayForEach(e, m)
          lint_child(l, e->string, e, depth, strcmp(m->string, "properties") == 0);
      break;
    }
    if (!ok) lint_fail(l, "keyword \"%s\" has a value of the wrong type", m->string);
    if (strcmp(m->string, "$ref") == 0 && cJSON_IsString(m)) {
      const schema_doc *d2;
      const cJSON *n2;
      if (!resolve_ref(l->doc, m->valuestring, &d2, &n2)) {
        char why[256];
        ref_problem(l->doc, m->valuestring, why, sizeof why);
        lint_fail(l, "reference \"%.80s\" does not resolve: %s", m->valuestring, why);
      }
    }
    l->ptr[n] = 0;
  }
  /* A documented default (or example) must itself be accepted. */
  const cJSON *dflt = kw(s, "default"), *ex;
  if (dflt) lint_value(l, s, dflt, "default");
  cJSON_ArrayForEach(ex, kw(s, "examples")) lint_value(l, s, ex, "example");
  const cJSON *props = kw(s, "properties"), *req = kw(s, "required");
  const cJSON *addl = kw(s, "additionalProperties");
  if (cJSON_IsFalse(addl) && cJSON_IsArray(req)) {
    cJSON_ArrayForEach(m, req) {
      if (cJSON_IsString(m) && !cJSON_GetObjectItemCaseSensitive(props, m->valuestring))
        lint_fail(l, "required field \"%s\" is not among the properties", m->valuestring);
    }
  }
}

tm_status tm_schema_lint_with(const cJSON *schema, tm_errors *errs) {
  ensure_loaded();
  size_t before = errs->count + errs->dropped;
  lint_ctx *l = calloc(1, sizeof *l);
  schema_doc *d = calloc(1, sizeof *d);
  if (!l || !d) {
    free(l);
    free(d);
    return tm_errors_add(errs, "", "out of memory");
  }
  d->path = "(inline)";
  snprintf(d->uri, sizeof d->uri, "%sinline.schema.json", TM_SCHEMA_BASE);
  const cJSON *id = kw(schema, "$id");
  if (cJSON_IsString(id)) snprintf(d->id, sizeof d->id, "%s", id->valuestring);
  d->root = (cJSON *)schema; /* read only */
  l->errs = errs;
  l->doc = d;
  lint_schema(l, schema, 0, false);
  free(l);
  free(d);
  return errs->count + errs->dropped > before ? TM_EINVAL : TM_OK;
}

tm_status tm_schema_lint(tm_errors *errs) {
  ensure_loaded();
  size_t before = errs->count + errs->dropped;
  lint_ctx *l = calloc(1, sizeof *l);
  if (!l) return tm_errors_add(errs, "", "out of memory");
  l->errs = errs;
  for (int i = 0; i < g_ndocs; i++) {
    l->doc = &g_docs[i];
    l->ptr[0] = 0;
    if (!g_docs[i].root) {
      doc_usable(&g_docs[i], errs);
      continue;
    }
    const cJSON *sch = kw(g_docs[i].root, "$schema");
    if (!cJSON_IsString(sch) ||
        strcmp(sch->valuestring, "https://json-schema.org/draft/2020-12/schema") != 0)
      lint_fail(l, "\"$schema\" must be \"https://json-schema.org/draft/2020-12/schema\"");
    if (g_docs[i].id[0] && strcmp(g_docs[i].id, g_docs[i].uri) != 0)
      lint_fail(l, "\"$id\" is \"%s\"; must be \"%s\" (its path under the schema base)",
                g_docs[i].id, g_docs[i].uri);
    lint_schema(l, g_docs[i].root, 0, false);
  }
  free(l);
  return errs->count + errs->dropped > before ? TM_EINVAL : TM_OK;
}
