/* The bench figures' raster plotter (see plot.h). */
#include "plot.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/image.h"

/* 5x7 glyphs, one byte a row, bit 4 = leftmost column. */
typedef struct {
  char c;
  uint8_t row[7];
} glyph;

static const glyph k_font[] = {
    {'0', {14, 17, 19, 21, 25, 17, 14}}, {'1', {4, 12, 4, 4, 4, 4, 14}},
    {'2', {14, 17, 1, 2, 4, 8, 31}},     {'3', {31, 2, 4, 2, 1, 17, 14}},
    {'4', {2, 6, 10, 18, 31, 2, 2}},     {'5', {31, 16, 30, 1, 1, 17, 14}},
    {'6', {6, 8, 16, 30, 17, 17, 14}},   {'7', {31, 1, 2, 4, 8, 8, 8}},
    {'8', {14, 17, 17, 14, 17, 17, 14}}, {'9', {14, 17, 17, 15, 1, 2, 12}},
    {'.', {0, 0, 0, 0, 0, 12, 12}},      {'-', {0, 0, 0, 31, 0, 0, 0}},
    {'=', {0, 0, 31, 0, 31, 0, 0}},      {'(', {2, 4, 8, 8, 8, 4, 2}},
    {')', {8, 4, 2, 2, 2, 4, 8}},        {',', {0, 0, 0, 0, 12, 4, 8}},
    {'%', {24, 25, 2, 4, 8, 19, 3}},     {'/', {1, 1, 2, 4, 8, 16, 16}},
    {':', {0, 12, 12, 0, 12, 12, 0}},    {' ', {0, 0, 0, 0, 0, 0, 0}},
    {'a', {0, 0, 14, 1, 15, 17, 15}},    {'b', {16, 16, 22, 25, 17, 17, 30}},
    {'c', {0, 0, 14, 16, 16, 17, 14}},   {'d', {1, 1, 13, 19, 17, 17, 15}},
    {'e', {0, 0, 14, 17, 31, 16, 14}},   {'f', {6, 9, 8, 28, 8, 8, 8}},
    {'g', {0, 15, 17, 17, 15, 1, 14}},   {'h', {16, 16, 22, 25, 17, 17, 17}},
    {'i', {4, 0, 12, 4, 4, 4, 14}},      {'j', {2, 0, 6, 2, 2, 18, 12}},
    {'k', {16, 16, 18, 20, 24, 20, 18}}, {'l', {12, 4, 4, 4, 4, 4, 14}},
    {'m', {0, 0, 26, 21, 21, 17, 17}},   {'n', {0, 0, 22, 25, 17, 17, 17}},
    {'o', {0, 0, 14, 17, 17, 17, 14}},   {'p', {0, 0, 30, 17, 30, 16, 16}},
    {'q', {0, 0, 13, 19, 15, 1, 1}},     {'r', {0, 0, 22, 25, 16, 16, 16}},
    {'s', {0, 0, 14, 16, 14, 1, 30}},    {'t', {8, 8, 28, 8, 8, 9, 6}},
    {'u', {0, 0, 17, 17, 17, 19, 13}},   {'v', {0, 0, 17, 17, 17, 10, 4}},
    {'w', {0, 0, 17, 17, 21, 21, 10}},   {'x', {0, 0, 17, 10, 4, 10, 17}},
    {'y', {0, 0, 17, 17, 15, 1, 14}},    {'z', {0, 0, 31, 2, 4, 8, 31}},
    {'T', {31, 4, 4, 4, 4, 4, 4}},       {'E', {31, 16, 16, 30, 16, 16, 31}},
    {'D', {28, 18, 17, 17, 17, 18, 28}}, {'R', {30, 17, 17, 30, 20, 18, 17}},
    {'N', {17, 17, 25, 21, 19, 17, 17}}, {'M', {17, 27, 21, 21, 17, 17, 17}},
    {'O', {14, 17, 17, 17, 17, 17, 14}}, {'L', {16, 16, 16, 16, 16, 16, 31}},
};

static void put(plot *p, int x, int y, const uint8_t c[3]) {
  if (x < 0 || y < 0 || x >= p->w || y >= p->h) return;
  memcpy(p->rgb + 3 * ((size_t)y * p->w + x), c, 3);
}

static void rect(plot *p, int x, int y, int w, int h, const uint8_t c[3]) {
  for (int j = 0; j < h; j++)
    for (int i = 0; i < w; i++) put(p, x + i, y + j, c);
}

void plot_text(plot *p, int x, int y, const char *s, const uint8_t c[3], int scale) {
  for (; *s; s++, x += 6 * scale) {
    const glyph *g = NULL;
    for (size_t k = 0; k < sizeof k_font / sizeof k_font[0]; k++)
      if (k_font[k].c == *s) g = &k_font[k];
    if (!g) continue;
    for (int r = 0; r < 7; r++)
      for (int b = 0; b < 5; b++)
        if (g->row[r] & (16 >> b)) rect(p, x + b * scale, y + r * scale, scale, scale, c);
  }
}

int plot_init(plot *p, int w, int h, double x0, double x1, double y0, double y1) {
  memset(p, 0, sizeof *p);
  p->w = w;
  p->h = h;
  p->rgb = malloc((size_t)w * h * 3);
  if (!p->rgb) return -1;
  memset(p->rgb, 255, (size_t)w * h * 3);
  p->left = 90;
  p->right = w - 30;
  p->top = 30;
  p->bottom = h - 70;
  p->x0 = x0, p->x1 = x1, p->y0 = y0, p->y1 = y1;
  return 0;
}

void plot_free(plot *p) { free(p->rgb); }

static int px(const plot *p, double x) {
  return p->left + (int)lround((x - p->x0) / (p->x1 - p->x0) * (p->right - p->left));
}
static int py(const plot *p, double y) {
  return p->bottom - (int)lround((y - p->y0) / (p->y1 - p->y0) * (p->bottom - p->top));
}

void plot_axes(plot *p, double xstep, double ystep, const char *xlabel, const char *ylabel) {
  const uint8_t k[3] = {0, 0, 0}, grid[3] = {225, 225, 225};
  char buf[32];
  for (double x = p->x0; x <= p->x1 + 1e-9; x += xstep) {
    for (int y = p->top; y <= p->bottom; y++) put(p, px(p, x), y, grid);
    rect(p, px(p, x), p->bottom, 1, 6, k);
    snprintf(buf, sizeof buf, "%.2g", x);
    plot_text(p, px(p, x) - 3 * 2 * (int)strlen(buf), p->bottom + 12, buf, k, 2);
  }
  for (double y = p->y0; y <= p->y1 + 1e-9; y += ystep) {
    for (int x = p->left; x <= p->right; x++) put(p, x, py(p, y), grid);
    rect(p, p->left - 6, py(p, y), 6, 1, k);
    snprintf(buf, sizeof buf, "%.1f", y);
    plot_text(p, p->left - 12 - 12 * (int)strlen(buf), py(p, y) - 7, buf, k, 2);
  }
  rect(p, p->left, p->top, 2, p->bottom - p->top + 1, k);
  rect(p, p->left, p->bottom, p->right - p->left + 1, 2, k);
  plot_text(p, (p->left + p->right) / 2 - 6 * (int)strlen(xlabel), p->h - 32, xlabel, k, 2);
  plot_text(p, 8, p->top - 22, ylabel, k, 2);
}

static void seg(plot *p, int x0, int y0, int x1, int y1, const uint8_t c[3]) {
  int n = abs(x1 - x0) > abs(y1 - y0) ? abs(x1 - x0) : abs(y1 - y0);
  if (n == 0) n = 1;
  for (int i = 0; i <= n; i++) {
    int x = x0 + (x1 - x0) * i / n, y = y0 + (y1 - y0) * i / n;
    rect(p, x - 1, y - 1, 3, 3, c); /* 3 px wide */
  }
}

void plot_line(plot *p, const double *x, const double *y, int n, const uint8_t c[3]) {
  for (int i = 0; i + 1 < n; i++) seg(p, px(p, x[i]), py(p, y[i]), px(p, x[i + 1]), py(p, y[i + 1]), c);
  for (int i = 0; i < n; i++) rect(p, px(p, x[i]) - 3, py(p, y[i]) - 3, 7, 7, c);
}

void plot_vline(plot *p, double x, const uint8_t c[3]) {
  for (int y = p->top; y <= p->bottom; y++)
    if ((y / 6) % 2 == 0) rect(p, px(p, x), y, 2, 1, c);
}

void plot_legend(plot *p, int i, const char *name, const uint8_t c[3]) {
  const uint8_t k[3] = {0, 0, 0};
  int x = p->right - 230, y = p->top + 12 + i * 30;
  rect(p, x, y, 22, 18, c);
  plot_text(p, x + 32, y + 2, name, k, 2);
}

int plot_save(const plot *p, const char *path) {
  unsigned char *png = NULL;
  size_t n = 0;
  if (tm_png_encode_rgb(p->rgb, p->w, p->h, &png, &n) != TM_OK) return -1;
  FILE *f = fopen(path, "wb");
  if (!f) {
    free(png);
    return -1;
  }
  size_t w = fwrite(png, 1, n, f);
  fclose(f);
  free(png);
  return w == n ? 0 : -1;
}
