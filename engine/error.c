/* Status messages and the error list used by every validator. */
#include "tumbler/error.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const status_messages[] = {
#define TM_X_MSG(code, msg) msg,
    TM_STATUS_LIST(TM_X_MSG)
#undef TM_X_MSG
};
static const char *const status_names[] = {
#define TM_X_NAME(code, msg) #code,
    TM_STATUS_LIST(TM_X_NAME)
#undef TM_X_NAME
};

const char *tm_status_message(tm_status s) {
  if ((int)s < 0 || s >= TM_STATUS_COUNT) return "unknown status";
  return status_messages[s];
}

const char *tm_status_name(tm_status s) {
  if ((int)s < 0 || s >= TM_STATUS_COUNT) return "TM_UNKNOWN";
  return status_names[s];
}

tm_status tm_errors_add(tm_errors *e, const char *pointer, const char *fmt, ...) {
  if (!e) return TM_EINVAL;
  if (e->count >= TM_ERRORS_MAX) {
    e->dropped++;
    return TM_EINVAL;
  }
  if (e->count == e->cap) {
    size_t cap = e->cap ? e->cap * 2 : 8;
    tm_error_item *items = realloc(e->items, cap * sizeof *items);
    if (!items) {
      e->dropped++;
      return TM_EINVAL;
    }
    e->items = items;
    e->cap = cap;
  }
  tm_error_item *it = &e->items[e->count++];
  snprintf(it->pointer, sizeof it->pointer, "%s", pointer ? pointer : "");
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(it->detail, sizeof it->detail, fmt, ap);
  va_end(ap);
  return TM_EINVAL;
}

void tm_errors_clear(tm_errors *e) {
  if (!e) return;
  e->count = 0;
  e->dropped = 0;
}

void tm_errors_free(tm_errors *e) {
  if (!e) return;
  free(e->items);
  memset(e, 0, sizeof *e);
}
