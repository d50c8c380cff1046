/* A tiny RGB raster plotter for the bench figures: axes with ticks and
 * numeric labels, polylines with point markers, a legend of coloured boxes
 * with names, all drawn with a 5x7 bitmap font. Output via tm_png_encode_rgb.
 * No external plotting packages. */
#ifndef GEO_BENCH_PLOT_H
#define GEO_BENCH_PLOT_H

#include <stdint.h>

typedef struct {
  int w, h;
  uint8_t *rgb;
  int left, right, top, bottom; /* plot area in pixels */
  double x0, x1, y0, y1;        /* data range */
} plot;

int plot_init(plot *p, int w, int h, double x0, double x1, double y0, double y1);
void plot_free(plot *p);
void plot_axes(plot *p, double xstep, double ystep, const char *xlabel, const char *ylabel);
void plot_line(plot *p, const double *x, const double *y, int n, const uint8_t rgb[3]);
void plot_vline(plot *p, double x, const uint8_t rgb[3]); /* dashed */
void plot_text(plot *p, int x, int y, const char *s, const uint8_t rgb[3], int scale);
void plot_legend(plot *p, int i, const char *name, const uint8_t rgb[3]);
int plot_save(const plot *p, const char *path);

#endif
