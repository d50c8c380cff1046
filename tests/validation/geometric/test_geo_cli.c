/* `tumbler run` on the ready-to-submit scenes of schema/examples: the CLI
 * prints a successful result whose numbers equal the library's own run of the
 * same scene (one code path), writes the snapshot PNGs, and refuses an invalid
 * scene with a non-zero exit and a problem+json naming the field.
 * Usage: test_geo_cli TUMBLER_BIN SOURCE_DIR WORK_DIR */
#include <gsl/gsl_errno.h>
#include <sys/stat.h>

#include "geo_test.h"

static char *slurp(FILE *f) {
  size_t cap = 1 << 16, n = 0;
  char *b = malloc(cap);
  size_t k;
  while (b && (k = fread(b + n, 1, cap - n - 1, f)) > 0) {
    n += k;
    if (n + 1 >= cap) {
      char *nb = realloc(b, cap *= 2);
      if (!nb) break;
      b = nb;
    }
  }
  if (b) b[n] = 0;
  return b;
}

static char *read_file(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  char *t = slurp(f);
  fclose(f);
  return t;
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  if (argc < 4) {
    printf("usage: %s TUMBLER_BIN SOURCE_DIR WORK_DIR\n", argv[0]);
    return 2;
  }
  char cmd[4096], path[2048];
  snprintf(path, sizeof path, "%s/schema/examples/geometric-triangle-snapshots.json", argv[2]);
  snprintf(cmd, sizeof cmd, "'%s' run '%s' --threads 1 --artifacts '%s/geo-cli-art' 2>/dev/null",
           argv[1], path, argv[3]);
  FILE *p = popen(cmd, "r");
  char *out = p ? slurp(p) : NULL;
  int rc = p ? pclose(p) : -1;
  CHECK(rc == 0, "tumbler run exit status %d", rc);
  cJSON *doc = out ? cJSON_Parse(out) : NULL;
  CHECK(doc != NULL, "tumbler run printed JSON");
  const cJSON *status = tm_json_at(doc, "/status");
  CHECK(cJSON_IsString(status) && strcmp(status->valuestring, "successful") == 0,
        "status successful");
  /* Same numbers as the library's run of the same scene. */
  char *scene = read_file(path);
  tm_result r;
  tm_errors e = {0};
  CHECK(scene && geo_run_text(scene, 1, &r, &e) == TM_OK, "library run");
  const cJSON *a = tm_json_at(doc, "/summary/efficiency");
  double lib = geo_num(&r, "/summary/efficiency");
  CHECK(cJSON_IsNumber(a) && a->valuedouble == lib, "CLI efficiency %g == library %g",
        cJSON_IsNumber(a) ? a->valuedouble : NAN, lib);
  printf("tumbler run: efficiency %.4f (library %.4f)\n", cJSON_IsNumber(a) ? a->valuedouble : NAN, lib);
  snprintf(path, sizeof path, "%s/geo-cli-art/snapshot-rev2.png", argv[3]);
  struct stat sb;
  CHECK(stat(path, &sb) == 0 && sb.st_size > 100, "snapshot written to %s", path);
  tm_result_free(&r);
  tm_errors_free(&e);
  cJSON_Delete(doc);
  free(out);
  free(scene);
  /* An invalid scene (a self-intersecting polygon): non-zero exit, problem+json
   * on stderr naming the field. */
  snprintf(path, sizeof path, "%s/geo-cli-bad.json", argv[3]);
  FILE *f = fopen(path, "w");
  if (f) {
    fputs("{\"engine\":\"geometric\",\"container\":{\"shape\":\"polygon\",\"vertices\":"
          "[[0,0],[2,0],[2,2],[3,1],[0,2]]}}", f);
    fclose(f);
  }
  snprintf(cmd, sizeof cmd, "'%s' run '%s' 2>&1 >/dev/null", argv[1], path);
  p = popen(cmd, "r");
  out = p ? slurp(p) : NULL;
  rc = p ? pclose(p) : -1;
  CHECK(rc != 0, "invalid scene: non-zero exit");
  CHECK(out && strstr(out, "/container/vertices/3"), "problem names /container/vertices/3: %s",
        out ? out : "(nothing)");
  free(out);
  printf("%s: %d failure(s)\n", __FILE__, check_failures);
  return check_failures ? 1 : 0;
}
