/* srv_buf (server/util.c) has a cap: appends past `limit` fail and leave the
 * buffer failed (later appends fail too, nothing grows), and a buffer with
 * no limit stops at SRV_BUF_MAX instead of growing until memory runs out. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util.h"

static int failures;
#define CHECK(c)                                                                   \
  do {                                                                             \
    if (!(c)) {                                                                    \
      fprintf(stderr, "FAIL %s:%d: %s\n", __FILE__, __LINE__, #c);                 \
      failures++;                                                                  \
    }                                                                              \
  } while (0)

int main(void) {
  /* an explicit limit: exactly `limit` bytes fit */
  srv_buf b = {.limit = 100};
  char ten[10];
  memset(ten, 'x', sizeof ten);
  for (int i = 0; i < 10; i++) CHECK(srv_buf_add(&b, ten, sizeof ten));
  CHECK(b.len == 100 && !b.failed);
  CHECK(!srv_buf_add(&b, "y", 1));
  CHECK(b.failed && b.len == 100);
  CHECK(!srv_buf_printf(&b, "%d", 1)); /* failed stays failed */
  CHECK(b.len == 100 && b.cap <= 256);
  srv_buf_free(&b);

  /* printf past the limit in one go */
  srv_buf p = {.limit = 16};
  CHECK(!srv_buf_printf(&p, "%s", "0123456789abcdefg"));
  CHECK(p.failed && p.len == 0);
  srv_buf_free(&p);

  /* no limit given: SRV_BUF_MAX, reached in 1 MiB appends, then refusal */
  size_t chunk = (size_t)1 << 20;
  char *mb = malloc(chunk);
  CHECK(mb != NULL);
  if (mb) {
    memset(mb, 'z', chunk);
    srv_buf u = {0};
    size_t ok = 0;
    while (ok < 2 * SRV_BUF_MAX / chunk && srv_buf_add(&u, mb, chunk)) ok++;
    CHECK(ok * chunk == SRV_BUF_MAX);
    CHECK(u.failed && u.len == SRV_BUF_MAX);
    CHECK(u.cap <= 2 * SRV_BUF_MAX);
    srv_buf_free(&u);
    free(mb);
  }
  if (failures) return 1;
  printf("caps_buf: ok (limit 100: 100 bytes then refusal; no limit: %zu MiB then refusal)\n",
         SRV_BUF_MAX >> 20);
  return 0;
}
