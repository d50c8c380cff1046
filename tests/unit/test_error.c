/* engine/error.c: status names and messages from the one X-macro list, and
 * the error list: growth, the TM_ERRORS_MAX cap with a count of what was
 * dropped, truncation of overlong text, clear and free. */
#include <stdlib.h>

#include "tumbler/error.h"
#include "../check.h"

int main(void) {
  CHECK_STR(tm_status_name(TM_OK), "TM_OK");
  CHECK_STR(tm_status_name(TM_EINVAL), "TM_EINVAL");
  CHECK_STR(tm_status_name(TM_EINTERNAL), "TM_EINTERNAL");
  CHECK_STR(tm_status_message(TM_ELIMIT), "scene exceeds a configured limit");
  CHECK_STR(tm_status_name((tm_status)TM_STATUS_COUNT), "TM_UNKNOWN");
  CHECK_STR(tm_status_message((tm_status)-1), "unknown status");
  for (int s = 0; s < TM_STATUS_COUNT; s++) {
    CHECK(strncmp(tm_status_name((tm_status)s), "TM_", 3) == 0);
    CHECK(tm_status_message((tm_status)s)[0] != 0);
  }

  tm_errors e = {0};
  CHECK(tm_errors_add(&e, "/fill/level", "is %g; must be %s", 1.5, "in (0, 1]") == TM_EINVAL);
  CHECK(e.count == 1);
  CHECK_STR(e.items[0].pointer, "/fill/level");
  CHECK_STR(e.items[0].detail, "is 1.5; must be in (0, 1]");
  CHECK(tm_errors_add(&e, NULL, "whole document") == TM_EINVAL);
  CHECK_STR(e.items[1].pointer, "");
  CHECK(tm_errors_add(NULL, "/x", "no list") == TM_EINVAL); /* harmless */

  /* Cap: the first TM_ERRORS_MAX are kept in order, the rest counted. */
  for (int i = 2; i < TM_ERRORS_MAX + 44; i++) tm_errors_add(&e, "/species/0", "item %d", i);
  CHECK(e.count == TM_ERRORS_MAX);
  CHECK(e.dropped == 44);
  CHECK_STR(e.items[TM_ERRORS_MAX - 1].detail, "item 255");

  /* Overlong text is cut to the item's buffers, NUL-terminated. */
  tm_errors_clear(&e);
  CHECK(e.count == 0 && e.dropped == 0);
  char longp[400], longd[1000];
  memset(longp, 'p', sizeof longp - 1);
  longp[sizeof longp - 1] = 0;
  memset(longd, 'd', sizeof longd - 1);
  longd[sizeof longd - 1] = 0;
  tm_errors_add(&e, longp, "%s", longd);
  CHECK(e.count == 1);
  CHECK(strlen(e.items[0].pointer) == sizeof e.items[0].pointer - 1);
  CHECK(strlen(e.items[0].detail) == sizeof e.items[0].detail - 1);
  tm_errors_free(&e);
  CHECK(e.items == NULL && e.count == 0 && e.cap == 0);
  tm_errors_free(&e); /* twice is harmless */
  tm_errors_free(NULL);
  return check_report("unit_error");
}
