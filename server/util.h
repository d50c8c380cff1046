/* Small helpers shared by the server modules: wall-clock time in milliseconds
 * and RFC 3339 text, a capped growable buffer, a 128-bit body hash for
 * Idempotency-Key matching, constant-time comparison and URL encoding. */
#ifndef SRV_UTIL_H
#define SRV_UTIL_H

#include <stdbool.h>
#include <stdio.h>
#include <stddef.h>
#include <stdint.h>

/* Milliseconds since the Unix epoch (CLOCK_REALTIME). */
int64_t srv_now_ms(void);
/* Monotonic seconds. */
double srv_mono(void);
/* Writes "YYYY-MM-DDTHH:MM:SS.mmmZ" (always UTC) into out (>= 32 bytes). */
void srv_rfc3339(int64_t ms, char *out, size_t cap);
/* Parses an RFC 3339 date-time (fractional seconds and Z or +hh:mm offsets);
 * returns false on anything else. */
bool srv_parse_rfc3339(const char *s, int64_t *ms);

/* A growable byte buffer; appends fail (and set `failed`) past `limit`, or
 * past SRV_BUF_MAX when limit is 0: no buffer grows without bound. */
#define SRV_BUF_MAX ((size_t)64 << 20)
typedef struct {
  char *p;
  size_t len, cap, limit;
  bool failed;
} srv_buf;
bool srv_buf_add(srv_buf *b, const void *data, size_t n);
bool srv_buf_printf(srv_buf *b, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
void srv_buf_free(srv_buf *b);
/* All of stream f (malloc'd, NUL-terminated; *len without the NUL, len may be
 * NULL), or NULL on a read error, out of memory or more than `limit` bytes. */
char *srv_read_stream(FILE *f, size_t limit, size_t *len);

/* Hex digest (32 chars + NUL) of two independent 64-bit FNV-1a variants: a
 * fingerprint for "same body", not a cryptographic hash. */
void srv_hash128(const void *data, size_t n, char out[33]);

/* Compares two byte strings in time that depends only on the lengths. */
bool srv_ct_equal(const char *a, size_t alen, const char *b, size_t blen);

/* Appends s percent-encoded (RFC 3986 unreserved characters kept). */
bool srv_buf_urlenc(srv_buf *b, const char *s);

/* Number parsing that rejects trailing garbage, NaN and infinities. */
bool srv_parse_double(const char *s, double *out);
bool srv_parse_long(const char *s, long *out);

/* Strict UTF-8 (RFC 3629): no overlong forms, no surrogates (CESU-8), nothing
 * past U+10FFFF. Returns the byte offset of the first invalid sequence, or n
 * when all n bytes are valid. */
size_t srv_utf8_invalid_at(const char *s, size_t n);
/* Copies s into out (cap bytes, NUL-terminated), each invalid byte replaced
 * by U+FFFD, so text echoed into JSON stays valid UTF-8. */
void srv_utf8_sanitize(const char *s, char *out, size_t cap);

#endif
