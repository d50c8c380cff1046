/* Checkpoint bytes (see checkpoint.h). Layout, all integers little-endian
 * as the machine writes them (a checkpoint is resumed by the same build):
 * "TMCKPT01", u64 scene fingerprint, u32 name length + engine name, i64
 * steps, u64 + document JSON, u32 artifact count, per artifact name[96]
 * type[48] u64 size + bytes, u64 + engine bytes, u64 FNV-1a of all before. */
#include "tumbler/checkpoint.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define MAGIC "TMCKPT01"

static uint64_t fnv(const void *p, size_t n, uint64_t h) {
  const unsigned char *c = p;
  for (size_t i = 0; i < n; i++) h = (h ^ c[i]) * 0x100000001b3ULL;
  return h;
}

static uint64_t scene_print(const cJSON *scene) {
  char *t = cJSON_PrintUnformatted(scene);
  uint64_t h = t ? fnv(t, strlen(t), 0xcbf29ce484222325ULL) : 0;
  free(t);
  return h;
}

typedef struct {
  unsigned char *p;
  size_t len, cap;
  int failed;
} wbuf;

static void put(wbuf *b, const void *d, size_t n) {
  if (b->failed) return;
  if (b->len + n > b->cap) {
    size_t c = b->cap ? b->cap : 4096;
    while (c < b->len + n) c *= 2;
    unsigned char *np = realloc(b->p, c);
    if (!np) {
      b->failed = 1;
      return;
    }
    b->p = np;
    b->cap = c;
  }
  if (n) memcpy(b->p + b->len, d, n);
  b->len += n;
}

static void put64(wbuf *b, uint64_t v) { put(b, &v, sizeof v); }
static void put32(wbuf *b, uint32_t v) { put(b, &v, sizeof v); }

tm_status tm_checkpoint_pack(const tm_engine_ops *eng, const void *state, const cJSON *scene,
                             long steps, const tm_result *partial, unsigned char **out,
                             size_t *out_len) {
  *out = NULL;
  *out_len = 0;
  if (!eng->save) return TM_EINVAL;
  unsigned char *eb = NULL;
  size_t en = 0;
  tm_status st = eng->save(state, &eb, &en);
  if (st != TM_OK) return st;
  char *doc = partial && partial->doc ? cJSON_PrintUnformatted(partial->doc) : NULL;
  wbuf b = {0};
  put(&b, MAGIC, 8);
  put64(&b, scene_print(scene));
  put32(&b, (uint32_t)strlen(eng->name));
  put(&b, eng->name, strlen(eng->name));
  put64(&b, (uint64_t)steps);
  put64(&b, doc ? strlen(doc) : 0);
  if (doc) put(&b, doc, strlen(doc));
  size_t na = partial ? partial->n_artifacts : 0;
  put32(&b, (uint32_t)na);
  for (size_t i = 0; i < na; i++) {
    const tm_artifact *a = &partial->artifacts[i];
    put(&b, a->name, sizeof a->name);
    put(&b, a->type, sizeof a->type);
    put64(&b, a->size);
    put(&b, a->data, a->size);
  }
  put64(&b, en);
  put(&b, eb, en);
  uint64_t h = fnv(b.p, b.len, 0xcbf29ce484222325ULL);
  put64(&b, h);
  free(eb);
  free(doc);
  if (b.failed || !doc) {
    free(b.p);
    return TM_ENOMEM;
  }
  *out = b.p;
  *out_len = b.len;
  return TM_OK;
}

typedef struct {
  const unsigned char *p;
  size_t len, pos;
  int bad;
} rbuf;

static const void *take(rbuf *r, size_t n) {
  if (r->bad || r->len - r->pos < n) {
    r->bad = 1;
    return NULL;
  }
  const void *d = r->p + r->pos;
  r->pos += n;
  return d;
}

static uint64_t take64(rbuf *r) {
  uint64_t v = 0;
  const void *d = take(r, sizeof v);
  if (d) memcpy(&v, d, sizeof v);
  return v;
}

static uint32_t take32(rbuf *r) {
  uint32_t v = 0;
  const void *d = take(r, sizeof v);
  if (d) memcpy(&v, d, sizeof v);
  return v;
}

tm_status tm_checkpoint_unpack(const tm_engine_ops *eng, void *state, const cJSON *scene,
                               const void *data, size_t len, tm_result *res, long *steps) {
  if (!eng->restore || !data || len < 8 + 8 + 8) return TM_EINVAL;
  uint64_t h;
  memcpy(&h, (const unsigned char *)data + len - 8, 8);
  if (memcmp(data, MAGIC, 8) != 0 || fnv(data, len - 8, 0xcbf29ce484222325ULL) != h)
    return TM_EINVAL;
  rbuf r = {data, len - 8, 8, 0};
  if (take64(&r) != scene_print(scene)) return TM_EINVAL;
  uint32_t nl = take32(&r);
  const char *name = take(&r, nl);
  if (!name || nl != strlen(eng->name) || memcmp(name, eng->name, nl) != 0) return TM_EINVAL;
  long st_steps = (long)take64(&r);
  uint64_t dl = take64(&r);
  const char *doc = take(&r, dl);
  cJSON *d = doc ? cJSON_ParseWithLength(doc, dl) : NULL;
  if (!d) return TM_EINVAL;
  uint32_t na = take32(&r);
  tm_result tmp;
  if (tm_result_init(&tmp) != TM_OK) {
    cJSON_Delete(d);
    return TM_ENOMEM;
  }
  for (uint32_t i = 0; i < na && !r.bad; i++) {
    const char *an = take(&r, 96), *at = take(&r, 48);
    uint64_t sz = take64(&r);
    const void *ad = take(&r, sz);
    if (!ad || memchr(an, 0, 96) == NULL || memchr(at, 0, 48) == NULL) break;
    unsigned char *copy = malloc(sz ? sz : 1);
    if (!copy) {
      r.bad = 1;
      break;
    }
    memcpy(copy, ad, sz);
    tm_result_add_artifact(&tmp, an, at, copy, sz);
  }
  uint64_t en = take64(&r);
  const unsigned char *eb = take(&r, en);
  tm_status st = r.bad || r.pos != r.len ? TM_EINVAL : eng->restore(state, eb, en);
  if (st != TM_OK) {
    cJSON_Delete(d);
    tm_result_free(&tmp);
    return TM_EINVAL;
  }
  /* The partial result replaces what init produced. */
  cJSON_Delete(tmp.doc);
  tmp.doc = d;
  tm_result_free(res);
  *res = tmp;
  *steps = st_steps;
  return TM_OK;
}
