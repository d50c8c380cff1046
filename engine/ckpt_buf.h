/* Private helpers for engines' save/restore ops (engine.h): a growable write
 * buffer and a bounds-checked reader. Values are copied as the machine holds
 * them: a checkpoint is resumed by the same build. Header-only, static. */
#ifndef TM_CKPT_BUF_H
#define TM_CKPT_BUF_H

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  unsigned char *p;
  size_t len, cap;
  bool failed;
} tm_ckw;

static inline void tm_ckw_put(tm_ckw *b, const void *d, size_t n) {
  if (b->failed || !n) return;
  if (b->len + n > b->cap) {
    size_t c = b->cap ? b->cap : 65536;
    while (c < b->len + n) c *= 2;
    unsigned char *np = realloc(b->p, c);
    if (!np) {
      b->failed = true;
      return;
    }
    b->p = np;
    b->cap = c;
  }
  memcpy(b->p + b->len, d, n);
  b->len += n;
}

typedef struct {
  const unsigned char *p;
  size_t len, pos;
  bool bad;
} tm_ckr;

static inline bool tm_ckr_get(tm_ckr *r, void *d, size_t n) {
  if (r->bad || r->len - r->pos < n) {
    r->bad = true;
    return false;
  }
  if (n) memcpy(d, r->p + r->pos, n);
  r->pos += n;
  return true;
}

/* Bytes left to read: bounds a length read from the data before it is used. */
static inline size_t tm_ckr_left(const tm_ckr *r) { return r->bad ? 0 : r->len - r->pos; }

#define TM_CKW(b, v) tm_ckw_put(b, &(v), sizeof(v))
#define TM_CKR(r, v) tm_ckr_get(r, &(v), sizeof(v))

#endif
