/* Status codes and error lists shared by every module of libtumbler.
 * One X-macro list yields the enum and the message table; the server maps codes
 * to HTTP statuses in one table of its own (engines know nothing of HTTP). */
#ifndef TUMBLER_ERROR_H
#define TUMBLER_ERROR_H

#include <stddef.h>

#define TM_STATUS_LIST(X)                                                      \
  X(TM_OK, "ok")                                                               \
  X(TM_EINVAL, "invalid scene")                                                \
  X(TM_ELIMIT, "scene exceeds a configured limit")                             \
  X(TM_ENOMEM, "out of memory")                                                \
  X(TM_ECANCELED, "cancelled")                                                 \
  X(TM_EUNSTABLE, "numerical instability detected")                            \
  X(TM_EIO, "input/output error")                                              \
  X(TM_EINTERNAL, "internal error")

typedef enum {
#define TM_X_ENUM(code, msg) code,
  TM_STATUS_LIST(TM_X_ENUM)
#undef TM_X_ENUM
      TM_STATUS_COUNT
} tm_status;

/* Returns a static, human-readable text for a status; never NULL. */
const char *tm_status_message(tm_status s);
/* Returns the status's symbolic name ("TM_EINVAL"); never NULL. */
const char *tm_status_name(tm_status s);

/* One problem with the input: the JSON pointer (RFC 6901) of the field at fault
 * ("" for the whole document) and what would be accepted. */
typedef struct {
  char pointer[128];
  char detail[320];
} tm_error_item;

/* A growable list of problems (capped at TM_ERRORS_MAX; further adds are
 * counted in `dropped`). Zero-initialise, then tm_errors_free(). Not thread-safe. */
#define TM_ERRORS_MAX 256
typedef struct {
  tm_error_item *items;
  size_t count;
  size_t cap;
  size_t dropped;
} tm_errors;

/* Adds a problem; printf-style detail. Returns TM_EINVAL so validators can
 * `return tm_errors_add(...)`. Truncates overlong text, never fails. */
tm_status tm_errors_add(tm_errors *e, const char *pointer, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
void tm_errors_clear(tm_errors *e);
void tm_errors_free(tm_errors *e);

#endif
