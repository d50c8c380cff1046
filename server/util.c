/* Time, buffers, hashing and parsing helpers for the server (no SQLite, no
 * HTTP here, so every module and `tumbler run` can use them). */
#include "util.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int64_t srv_now_ms(void) {
  struct timespec t;
  clock_gettime(CLOCK_REALTIME, &t);
  return (int64_t)t.tv_sec * 1000 + t.tv_nsec / 1000000;
}

double srv_mono(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void srv_rfc3339(int64_t ms, char *out, size_t cap) {
  time_t s = (time_t)(ms / 1000);
  struct tm tm;
  gmtime_r(&s, &tm);
  snprintf(out, cap, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
           tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
           (int)(ms % 1000));
}

static bool digits(const char *s, int n, int *v) {
  *v = 0;
  for (int i = 0; i < n; i++) {
    if (!isdigit((unsigned char)s[i])) return false;
    *v = *v * 10 + (s[i] - '0');
  }
  return true;
}

bool srv_parse_rfc3339(const char *s, int64_t *ms) {
  int Y, M, D, h, m, sec;
  if (!s || strlen(s) < 20) return false;
  if (!digits(s, 4, &Y) || s[4] != '-' || !digits(s + 5, 2, &M) || s[7] != '-' ||
      !digits(s + 8, 2, &D) || (s[10] != 'T' && s[10] != 't' && s[10] != ' ') ||
      !digits(s + 11, 2, &h) || s[13] != ':' || !digits(s + 14, 2, &m) ||
      s[16] != ':' || !digits(s + 17, 2, &sec))
    return false;
  if (M < 1 || M > 12 || D < 1 || D > 31 || h > 23 || m > 59 || sec > 60)
    return false;
  const char *p = s + 19;
  int frac_ms = 0;
  if (*p == '.') {
    p++;
    int n = 0;
    double scale = 100;
    while (isdigit((unsigned char)*p)) {
      if (n < 3) frac_ms += (int)((*p - '0') * scale);
      scale /= 10;
      n++;
      p++;
    }
    if (n == 0) return false;
  }
  int off = 0;
  if (*p == 'Z' || *p == 'z') {
    p++;
  } else if (*p == '+' || *p == '-') {
    int oh, om;
    if (!digits(p + 1, 2, &oh) || p[3] != ':' || !digits(p + 4, 2, &om))
      return false;
    off = (oh * 60 + om) * (*p == '-' ? -1 : 1);
    p += 6;
  } else {
    return false;
  }
  if (*p) return false;
  struct tm tm = {0};
  tm.tm_year = Y - 1900;
  tm.tm_mon = M - 1;
  tm.tm_mday = D;
  tm.tm_hour = h;
  tm.tm_min = m;
  tm.tm_sec = sec;
  time_t t = timegm(&tm);
  *ms = ((int64_t)t - (int64_t)off * 60) * 1000 + frac_ms;
  return true;
}

char *srv_read_stream(FILE *f, size_t limit, size_t *len) {
  srv_buf b = {.limit = limit};
  char chunk[65536];
  size_t n;
  while ((n = fread(chunk, 1, sizeof chunk, f)) > 0)
    if (!srv_buf_add(&b, chunk, n)) break;
  if (!b.p) srv_buf_add(&b, "", 0);
  if (b.failed || ferror(f)) {
    srv_buf_free(&b);
    return NULL;
  }
  if (len) *len = b.len;
  return b.p;
}

bool srv_buf_add(srv_buf *b, const void *data, size_t n) {
  if (b->failed) return false;
  size_t limit = b->limit ? b->limit : SRV_BUF_MAX;
  if (n > limit || b->len > limit - n) {
    b->failed = true;
    return false;
  }
  if (b->len + n + 1 > b->cap) {
    size_t cap = b->cap ? b->cap : 256;
    while (cap < b->len + n + 1) cap *= 2;
    char *p = realloc(b->p, cap);
    if (!p) {
      b->failed = true;
      return false;
    }
    b->p = p;
    b->cap = cap;
  }
  if (n) memcpy(b->p + b->len, data, n);
  b->len += n;
  b->p[b->len] = 0;
  return true;
}

bool srv_buf_printf(srv_buf *b, const char *fmt, ...) {
  char small[512];
  va_list ap;
  va_start(ap, fmt);
  int n = vsnprintf(small, sizeof small, fmt, ap);
  va_end(ap);
  if (n < 0) return false;
  if ((size_t)n < sizeof small) return srv_buf_add(b, small, (size_t)n);
  char *big = malloc((size_t)n + 1);
  if (!big) return false;
  va_start(ap, fmt);
  vsnprintf(big, (size_t)n + 1, fmt, ap);
  va_end(ap);
  bool ok = srv_buf_add(b, big, (size_t)n);
  free(big);
  return ok;
}

void srv_buf_free(srv_buf *b) {
  free(b->p);
  memset(b, 0, sizeof *b);
}

void srv_hash128(const void *data, size_t n, char out[33]) {
  const unsigned char *p = data;
  uint64_t h1 = 0xcbf29ce484222325ULL, h2 = 0x84222325cbf29ce4ULL;
  for (size_t i = 0; i < n; i++) {
    h1 = (h1 ^ p[i]) * 0x100000001b3ULL;
    h2 = (h2 * 0x100000001b3ULL) ^ p[i] ^ (h2 >> 29);
  }
  h2 ^= (uint64_t)n;
  snprintf(out, 33, "%016llx%016llx", (unsigned long long)h1,
           (unsigned long long)h2);
}

bool srv_ct_equal(const char *a, size_t alen, const char *b, size_t blen) {
  /* Walk the longer length so the time does not reveal a common prefix. */
  size_t n = alen > blen ? alen : blen;
  unsigned char diff = (unsigned char)(alen != blen);
  for (size_t i = 0; i < n; i++) {
    unsigned char x = i < alen ? (unsigned char)a[i] : 0;
    unsigned char y = i < blen ? (unsigned char)b[i] : 0;
    diff |= (unsigned char)(x ^ y);
  }
  return diff == 0;
}

bool srv_buf_urlenc(srv_buf *b, const char *s) {
  static const char hex[] = "0123456789ABCDEF";
  for (; *s; s++) {
    unsigned char c = (unsigned char)*s;
    if (isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      if (!srv_buf_add(b, s, 1)) return false;
    } else {
      char e[3] = {'%', hex[c >> 4], hex[c & 15]};
      if (!srv_buf_add(b, e, 3)) return false;
    }
  }
  return true;
}

bool srv_parse_double(const char *s, double *out) {
  if (!s || !*s) return false;
  char *end = NULL;
  errno = 0;
  double v = strtod(s, &end);
  if (errno || !end || *end || !isfinite(v)) return false;
  *out = v;
  return true;
}

bool srv_parse_long(const char *s, long *out) {
  if (!s || !*s) return false;
  char *end = NULL;
  errno = 0;
  long v = strtol(s, &end, 10);
  if (errno || !end || *end) return false;
  *out = v;
  return true;
}

/* Length of the valid UTF-8 sequence at p (n bytes left), 0 if invalid. The
 * second-byte ranges exclude overlongs (E0, F0), surrogates (ED) and
 * code points past U+10FFFF (F4). */
static size_t utf8_seq(const unsigned char *p, size_t n) {
  unsigned c = p[0];
  if (c < 0x80) return 1;
  size_t len;
  unsigned lo = 0x80, hi = 0xBF;
  if (c >= 0xC2 && c <= 0xDF) {
    len = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    len = 3;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;
  } else if (c >= 0xF0 && c <= 0xF4) {
    len = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (n < len || p[1] < lo || p[1] > hi) return 0;
  for (size_t i = 2; i < len; i++)
    if (p[i] < 0x80 || p[i] > 0xBF) return 0;
  return len;
}

size_t srv_utf8_invalid_at(const char *s, size_t n) {
  const unsigned char *p = (const unsigned char *)s;
  size_t i = 0;
  while (i < n) {
    size_t k = utf8_seq(p + i, n - i);
    if (!k) return i;
    i += k;
  }
  return n;
}

void srv_utf8_sanitize(const char *s, char *out, size_t cap) {
  const unsigned char *p = (const unsigned char *)s;
  size_t n = strlen(s), i = 0, o = 0;
  if (!cap) return;
  while (i < n && o + 4 < cap) {
    size_t k = utf8_seq(p + i, n - i);
    if (k) {
      memcpy(out + o, p + i, k);
      o += k;
      i += k;
    } else {
      memcpy(out + o, "\xEF\xBF\xBD", 3);
      o += 3;
      i++;
    }
  }
  out[o] = 0;
}
