/* The one check header of the test suite (unit, validation, conformance; the
 * integration harness prints through it too). A check records file:line and
 * what was compared, counts failures, and main returns check_report(name).
 * Header-only: each test file is one executable with its own counters.
 *
 *   CHECK(cond)               prints the condition's text when it fails
 *   CHECK(cond, fmt, ...)     prints the printf-style message instead
 *   CHECK_NEAR(a, b, tol)     |a - b| <= tol, both values printed
 *   CHECK_STR(a, b)           equal strings (NULL never equals)
 *   CHECK_HAS(hay, needle)    needle is a substring of hay
 *
 * CHECK is an expression with the value of cond (if (!CHECK(...)) return;).
 * Define CHECK_VERBOSE 1 before including to print passing checks as well
 * ("ok    message"), for tests whose passing numbers are worth reading. */
#ifndef TUMBLER_TEST_CHECK_H
#define TUMBLER_TEST_CHECK_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#ifndef CHECK_VERBOSE
#define CHECK_VERBOSE 0
#endif

static int check_failures, check_count;

/* Records one check; the message is printed on failure (and on success when
 * verbose). Returns ok. */
__attribute__((unused)) static int check_vat(int ok, int verbose, const char *file, int line,
                                             const char *fmt, va_list ap) {
  check_count++;
  if (!ok) check_failures++;
  if (ok && !verbose) return ok;
  if (ok)
    printf("ok    ");
  else
    printf("FAIL %s:%d: ", file, line);
  vprintf(fmt, ap);
  putchar('\n');
  fflush(stdout);
  return ok;
}

__attribute__((unused, format(printf, 4, 5))) static int check_at(int ok, const char *file,
                                                                  int line, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  ok = check_vat(ok, CHECK_VERBOSE, file, line, fmt, ap);
  va_end(ap);
  return ok;
}

/* CHECK(cond) or CHECK(cond, fmt, ...): picks by the argument count (up to
 * 40 arguments) so both forms stay plain C11. */
#define CHECK_1_(cond)      check_at(!!(cond), __FILE__, __LINE__, "%s", #cond)
#define CHECK_N_(cond, ...) check_at(!!(cond), __FILE__, __LINE__, __VA_ARGS__)
#define CHECK_PICK_(a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15, a16, a17,    \
                    a18, a19, a20, a21, a22, a23, a24, a25, a26, a27, a28, a29, a30, a31, a32,     \
                    a33, a34, a35, a36, a37, a38, a39, a40, name, ...)                             \
  name
#define CHECK(...)                                                                                 \
  CHECK_PICK_(__VA_ARGS__, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_,   \
              CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_,      \
              CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_,      \
              CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_,      \
              CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_,      \
              CHECK_1_, 0)                                                                         \
  (__VA_ARGS__)

/* |a - b| <= tol, reporting both values. */
#define CHECK_NEAR(a, b, tol)                                                                      \
  do {                                                                                             \
    double check_a_ = (a), check_b_ = (b), check_t_ = (tol);                                       \
    CHECK(fabs(check_a_ - check_b_) <= check_t_, "%s = %.17g, expected %s = %.17g (tol %g)", #a,   \
          check_a_, #b, check_b_, check_t_);                                                       \
  } while (0)

#define CHECK_STR(a, b)                                                                            \
  do {                                                                                             \
    const char *check_sa_ = (a), *check_sb_ = (b);                                                 \
    CHECK(check_sa_ &&check_sb_ &&strcmp(check_sa_, check_sb_) == 0,                               \
          "%s = \"%s\", expected \"%s\"", #a, check_sa_ ? check_sa_ : "(null)",                    \
          check_sb_ ? check_sb_ : "(null)");                                                       \
  } while (0)

/* Substring check for messages: they must say what would be accepted. */
#define CHECK_HAS(hay, needle)                                                                     \
  do {                                                                                             \
    const char *check_h_ = (hay), *check_n_ = (needle);                                            \
    CHECK(check_h_ &&strstr(check_h_, check_n_), "\"%s\" does not contain \"%s\"",                 \
          check_h_ ? check_h_ : "(null)", check_n_);                                               \
  } while (0)

/* Prints "name: N checks, M failed"; the exit status of main. */
__attribute__((unused)) static int check_report(const char *name) {
  printf("%s: %d checks, %d failed\n", name, check_count, check_failures);
  fflush(stdout);
  return check_failures ? 1 : 0;
}

#endif
