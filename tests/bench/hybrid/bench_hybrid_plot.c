/* Plots one series of several result files (tumbler run output) against
 * revolutions: files whose engine is dem in red, hybrid in blue, one line per
 * file (seeds). Usage:
 *   bench_hybrid_plot OUT.png SERIES YMIN YMAX TITLE result.json...  */
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plot.h"

static cJSON *load(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *b = malloc((size_t)n + 1);
  if (!b) {
    fclose(f);
    return NULL;
  }
  size_t k = fread(b, 1, (size_t)n, f);
  fclose(f);
  b[k] = 0;
  cJSON *j = cJSON_Parse(b);
  free(b);
  return j;
}

int main(int argc, char **argv) {
  if (argc < 7) {
    fprintf(stderr, "usage: %s OUT.png SERIES YMIN YMAX TITLE result.json...\n", argv[0]);
    return 2;
  }
  const char *series = argv[2];
  double y0 = atof(argv[3]), y1 = atof(argv[4]), xmax = 0;
  int nf = argc - 6;
  cJSON **docs = calloc((size_t)nf, sizeof *docs);
  for (int i = 0; i < nf; i++) {
    docs[i] = load(argv[6 + i]);
    const cJSON *pts = cJSON_GetObjectItem(
        cJSON_GetObjectItem(cJSON_GetObjectItem(docs[i], "series"), series), "points");
    const cJSON *p;
    cJSON_ArrayForEach(p, pts) {
      double x = cJSON_GetArrayItem(p, 0)->valuedouble;
      if (x > xmax) xmax = x;
    }
  }
  plot pl;
  if (plot_init(&pl, 640, 420, 0, xmax > 0 ? xmax : 1, y0, y1)) return 1;
  plot_axes(&pl, xmax > 1 ? 0.5 : 0.05, (y1 - y0) / 5, "revolutions", series);
  const uint8_t red[3] = {200, 40, 40}, blue[3] = {40, 80, 200}, black[3] = {0, 0, 0};
  plot_text(&pl, pl.left + 150, 8, argv[5], black, 1); /* right of the y label */
  for (int i = 0; i < nf; i++) {
    const char *eng = cJSON_GetStringValue(cJSON_GetObjectItem(docs[i], "engine"));
    const cJSON *pts = cJSON_GetObjectItem(
        cJSON_GetObjectItem(cJSON_GetObjectItem(docs[i], "series"), series), "points");
    int n = cJSON_GetArraySize(pts), k = 0;
    double *x = malloc(sizeof(double) * (size_t)(n + 1)), *y = malloc(sizeof(double) * (size_t)(n + 1));
    const cJSON *p;
    cJSON_ArrayForEach(p, pts) {
      x[k] = cJSON_GetArrayItem(p, 0)->valuedouble;
      y[k] = cJSON_GetArrayItem(p, 1)->valuedouble;
      k++;
    }
    int hy = eng && !strcmp(eng, "hybrid");
    plot_line(&pl, x, y, k, hy ? blue : red);
    free(x);
    free(y);
  }
  plot_legend(&pl, 0, "full dem", red);
  plot_legend(&pl, 1, "hybrid", blue);
  int r = plot_save(&pl, argv[1]);
  plot_free(&pl);
  for (int i = 0; i < nf; i++) cJSON_Delete(docs[i]);
  free(docs);
  return r ? 1 : 0;
}
