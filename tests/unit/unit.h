/* A minimal test harness for the unit tests: checks record file:line and the
 * values involved, and main returns non-zero if any failed. Header-only so
 * each test file is one executable with no shared state. */
#ifndef TUMBLER_UNIT_H
#define TUMBLER_UNIT_H

#include <math.h>
#include <stdio.h>
#include <string.h>

static int unit_failures, unit_checks;

#define CHECK(cond)                                                            \
  do {                                                                         \
    unit_checks++;                                                             \
    if (!(cond)) {                                                             \
      unit_failures++;                                                         \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
    }                                                                          \
  } while (0)

/* |a - b| <= tol, reporting both values. */
#define CHECK_NEAR(a, b, tol)                                                  \
  do {                                                                         \
    double unit_a = (a), unit_b = (b), unit_t = (tol);                         \
    unit_checks++;                                                             \
    if (!(fabs(unit_a - unit_b) <= unit_t)) {                                  \
      unit_failures++;                                                         \
      fprintf(stderr, "%s:%d: %s = %.17g, expected %s = %.17g (tol %g)\n",     \
              __FILE__, __LINE__, #a, unit_a, #b, unit_b, unit_t);             \
    }                                                                          \
  } while (0)

#define CHECK_STR(a, b)                                                        \
  do {                                                                         \
    const char *unit_sa = (a), *unit_sb = (b);                                 \
    unit_checks++;                                                             \
    if (!unit_sa || !unit_sb || strcmp(unit_sa, unit_sb) != 0) {               \
      unit_failures++;                                                         \
      fprintf(stderr, "%s:%d: %s = \"%s\", expected \"%s\"\n", __FILE__,       \
              __LINE__, #a, unit_sa ? unit_sa : "(null)",                      \
              unit_sb ? unit_sb : "(null)");                                   \
    }                                                                          \
  } while (0)

/* Substring check for messages: they must say what would be accepted. */
#define CHECK_HAS(hay, needle)                                                 \
  do {                                                                         \
    const char *unit_h = (hay), *unit_n = (needle);                            \
    unit_checks++;                                                             \
    if (!unit_h || !strstr(unit_h, unit_n)) {                                  \
      unit_failures++;                                                         \
      fprintf(stderr, "%s:%d: \"%s\" does not contain \"%s\"\n", __FILE__,     \
              __LINE__, unit_h ? unit_h : "(null)", unit_n);                   \
    }                                                                          \
  } while (0)

static int unit_report(const char *name) {
  printf("%s: %d checks, %d failed\n", name, unit_checks, unit_failures);
  return unit_failures ? 1 : 0;
}

#endif
