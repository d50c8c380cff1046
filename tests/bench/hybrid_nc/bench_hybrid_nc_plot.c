/* Plots one series of several result files (tumbler run output) against
 * revolutions, one colour and legend entry per case (the same label on
 * several files: seeds of one case, drawn in its colour). Usage:
 *   bench_hybrid_nc_plot OUT.png SERIES YMIN YMAX TITLE LABEL=result.json...
 * (tests/bench/README.md, "hybrid in non-convex containers"). */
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

static const cJSON *points(const cJSON *doc, const char *series) {
  return cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "series"), series),
                             "points");
}

int main(int argc, char **argv) {
  if (argc < 7) {
    fprintf(stderr, "usage: %s OUT.png SERIES YMIN YMAX TITLE LABEL=result.json...\n", argv[0]);
    return 2;
  }
  static const uint8_t pal[][3] = {{0, 0, 0},     {200, 40, 40}, {40, 80, 200}, {30, 150, 60},
                                   {200, 120, 0}, {140, 40, 170}, {0, 160, 170}, {120, 120, 120}};
  const int npal = (int)(sizeof pal / sizeof pal[0]);
  const char *series = argv[2];
  double y0 = atof(argv[3]), y1 = atof(argv[4]), xmax = 0;
  int nf = argc - 6;
  cJSON **docs = calloc((size_t)nf, sizeof *docs);
  char **label = calloc((size_t)nf, sizeof *label);
  if (!docs || !label) return 1;
  for (int i = 0; i < nf; i++) {
    label[i] = strdup(argv[6 + i]);
    char *eq = strchr(label[i], '=');
    if (!eq) {
      fprintf(stderr, "%s: want LABEL=result.json\n", argv[6 + i]);
      return 2;
    }
    *eq = 0;
    docs[i] = load(eq + 1);
    if (!docs[i]) {
      fprintf(stderr, "%s: not a JSON result\n", eq + 1);
      return 1;
    }
    const cJSON *p;
    cJSON_ArrayForEach(p, points(docs[i], series)) {
      double x = cJSON_GetArrayItem(p, 0)->valuedouble;
      if (x > xmax) xmax = x;
    }
  }
  plot pl;
  if (plot_init(&pl, 720, 460, 0, xmax > 0 ? xmax : 1, y0, y1)) return 1;
  plot_axes(&pl, xmax > 10 ? 5 : xmax > 2 ? 1 : xmax > 1 ? 0.5 : 0.05, (y1 - y0) / 5, "revolutions",
            series);
  const uint8_t black[3] = {0, 0, 0};
  plot_text(&pl, pl.left + 150, 8, argv[5], black, 1); /* right of the y label */
  int nl = 0;
  int *col = calloc((size_t)nf, sizeof *col);
  if (!col) return 1;
  for (int i = 0; i < nf; i++) {
    int first = i;
    for (int j = 0; j < i && first == i; j++)
      if (!strcmp(label[j], label[i])) first = j;
    if (first == i) {
      col[i] = nl % npal;
      plot_legend(&pl, nl++, label[i], pal[col[i]]);
    } else {
      col[i] = col[first];
    }
    const cJSON *pts = points(docs[i], series), *p;
    int n = cJSON_GetArraySize(pts), k = 0;
    double *x = malloc(sizeof(double) * (size_t)(n + 1)), *y = malloc(sizeof(double) * (size_t)(n + 1));
    if (!x || !y) return 1;
    cJSON_ArrayForEach(p, pts) {
      x[k] = cJSON_GetArrayItem(p, 0)->valuedouble;
      y[k] = cJSON_GetArrayItem(p, 1)->valuedouble;
      k++;
    }
    plot_line(&pl, x, y, k, pal[col[i]]);
    free(x);
    free(y);
  }
  int r = plot_save(&pl, argv[1]);
  plot_free(&pl);
  for (int i = 0; i < nf; i++) cJSON_Delete(docs[i]), free(label[i]);
  free(docs);
  free(label);
  free(col);
  return r ? 1 : 0;
}
