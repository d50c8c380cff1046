/* A filter for the differential test (schema_differential.py): reads one JSON
 * document a line on stdin and prints, a line each, "OK" or "INVALID <first
 * pointer> | <detail>" from tm_schema_validate (scenes) or, with an argument,
 * tm_schema_validate_ref(argv[1], ...). Not a test by itself. */
#include <stdio.h>
#include <stdlib.h>

#include "tumbler/schema.h"

int main(int argc, char **argv) {
  size_t cap = 1 << 20;
  char *line = malloc(cap);
  if (!line) return 2;
  while (fgets(line, (int)cap, stdin)) {
    cJSON *d = cJSON_Parse(line);
    tm_errors e = {0};
    tm_status st = !d ? TM_EINVAL
                   : argc > 1 ? tm_schema_validate_ref(argv[1], d, &e)
                              : tm_schema_validate(d, &e);
    if (st == TM_OK)
      printf("OK\n");
    else
      printf("INVALID %s | %s\n", e.count ? e.items[0].pointer : "?",
             e.count ? e.items[0].detail : "unparsable line");
    tm_errors_free(&e);
    cJSON_Delete(d);
  }
  free(line);
  return 0;
}
