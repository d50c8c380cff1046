/* Runs one scene file through tm_scene_check + tm_run (the CLI's path) and
 * prints the result document without its long series; used by the dem
 * benchmark script while `tumbler run` is not relied on.
 * usage: dem_run scene.json [threads] [artifact-dir]
 * (DEM_RUN_SERIES=full prints whole series) */
#include <gsl/gsl_errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/engine.h"

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s scene.json [threads] [artifact-dir]\n", argv[0]);
    return 2;
  }
  gsl_set_error_handler_off();
  FILE *f = fopen(argv[1], "rb");
  if (!f) {
    perror(argv[1]);
    return 2;
  }
  static char text[1 << 20];
  size_t len = fread(text, 1, sizeof text - 1, f);
  fclose(f);
  size_t off = 0;
  cJSON *scene = tm_scene_parse(text, len, &off);
  if (!scene) {
    fprintf(stderr, "JSON syntax error at byte %zu\n", off);
    return 2;
  }
  tm_errors errs = {0};
  tm_limits lim = tm_limits_default();
  tm_estimate est;
  tm_status st = tm_scene_check(scene, &lim, &est, &errs);
  if (st != TM_OK) {
    for (size_t i = 0; i < errs.count; i++)
      fprintf(stderr, "invalid: %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
    return 3;
  }
  tm_run_opts o = {0};
  o.threads = argc > 2 ? atoi(argv[2]) : 0;
  o.limits = lim;
  tm_result r;
  tm_result_init(&r);
  st = tm_run(scene, &o, &r, &errs);
  for (size_t i = 0; i < errs.count; i++)
    fprintf(stderr, "error: %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
  if (argc > 3)
    for (size_t i = 0; i < r.n_artifacts; i++) {
      char path[1024];
      snprintf(path, sizeof path, "%s/%s", argv[3], r.artifacts[i].name);
      FILE *g = fopen(path, "wb");
      if (g) {
        fwrite(r.artifacts[i].data, 1, r.artifacts[i].size, g);
        fclose(g);
      }
    }
  /* shorten series to their last point for printing (DEM_RUN_SERIES=full
   * keeps them) */
  cJSON *series = cJSON_GetObjectItem(r.doc, "series");
  cJSON *s;
  const char *keep = getenv("DEM_RUN_SERIES");
  if (!keep || strcmp(keep, "full")) cJSON_ArrayForEach(s, series) {
    cJSON *pts = cJSON_GetObjectItem(s, "points");
    int n = cJSON_GetArraySize(pts);
    cJSON_AddNumberToObject(s, "count", n);
    while (cJSON_GetArraySize(pts) > 3) cJSON_DeleteItemFromArray(pts, 1);
  }
  char *out = cJSON_Print(r.doc);
  printf("%s\n", out);
  free(out);
  tm_result_free(&r);
  tm_errors_free(&errs);
  cJSON_Delete(scene);
  return st == TM_OK ? 0 : 1;
}
