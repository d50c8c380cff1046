/* PNG encoding into a growable memory buffer (libpng write callbacks), and
 * readable snapshots: the field with its container outline, axis, legend and
 * caption, drawn with cairo (text in DejaVu Sans through fontconfig). */
#include "tumbler/image.h"

#include <cairo.h>
#include <math.h>
#include <png.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  unsigned char *data;
  size_t size, cap;
  int failed;
} membuf;

static void write_cb(png_structp png, png_bytep bytes, png_size_t n) {
  membuf *m = png_get_io_ptr(png);
  if (m->failed) return;
  if (m->size + n > m->cap) {
    size_t cap = m->cap ? m->cap : 4096;
    while (cap < m->size + n) cap *= 2;
    unsigned char *d = realloc(m->data, cap);
    if (!d) {
      m->failed = 1;
      return;
    }
    m->data = d;
    m->cap = cap;
  }
  memcpy(m->data + m->size, bytes, n);
  m->size += n;
}

static void flush_cb(png_structp png) { (void)png; }

tm_status tm_png_encode_rgb(const uint8_t *rgb, int w, int h,
                            unsigned char **out, size_t *out_size) {
  if (!rgb || w <= 0 || h <= 0 || !out || !out_size) return TM_EINVAL;
  membuf m = {0};
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
  png_infop info = png ? png_create_info_struct(png) : NULL;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    return TM_ENOMEM;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    free(m.data);
    return TM_EINTERNAL;
  }
  png_set_write_fn(png, &m, write_cb, flush_cb);
  png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < h; y++)
    png_write_row(png, (png_const_bytep)(rgb + (size_t)y * (size_t)w * 3));
  png_write_end(png, NULL);
  png_destroy_write_struct(&png, &info);
  if (m.failed) {
    free(m.data);
    return TM_ENOMEM;
  }
  *out = m.data;
  *out_size = m.size;
  return TM_OK;
}

void tm_palette_species(int k, uint8_t rgb[3]) {
  static const uint8_t pal[][3] = {{214, 39, 40},  {31, 119, 180}, {255, 200, 40},
                                   {44, 160, 44},  {148, 103, 189}, {140, 86, 75}};
  if (k < 0) {
    rgb[0] = rgb[1] = rgb[2] = 255;
    return;
  }
  memcpy(rgb, pal[k % 6], 3);
}

/* ---- readable snapshots (cairo) ------------------------------------------- */

static cairo_status_t png_sink(void *user, const unsigned char *data, unsigned int n) {
  membuf *m = user;
  if (m->size + n > m->cap) {
    size_t cap = m->cap ? m->cap : 4096;
    while (cap < m->size + n) cap *= 2;
    unsigned char *d = realloc(m->data, cap);
    if (!d) return CAIRO_STATUS_NO_MEMORY;
    m->data = d;
    m->cap = cap;
  }
  memcpy(m->data + m->size, data, n);
  m->size += n;
  return CAIRO_STATUS_SUCCESS;
}

/* Lays out the legend swatches left to right, wrapping at width W; returns
 * the height used (draws only when draw is set). */
static double legend_rows(cairo_t *cr, const tm_picture *pic, double W, double y0, double fs,
                          bool draw) {
  double x = 8, y = y0, row = fs * 1.6;
  for (int i = 0; i < pic->n_legend; i++) {
    cairo_text_extents_t te;
    cairo_text_extents(cr, pic->legend[i].label, &te);
    double wi = fs * 1.2 + 6 + te.x_advance + 14;
    if (x > 8 && x + wi > W - 4) {
      x = 8;
      y += row;
    }
    if (draw) {
      const uint8_t *c = pic->legend[i].rgb;
      cairo_rectangle(cr, x, y - fs, fs * 1.2, fs * 1.0);
      cairo_set_source_rgb(cr, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
      cairo_fill_preserve(cr);
      cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
      cairo_set_line_width(cr, 1);
      cairo_stroke(cr);
      cairo_move_to(cr, x + fs * 1.2 + 6, y);
      cairo_show_text(cr, pic->legend[i].label);
    }
    x += wi;
  }
  return pic->n_legend ? y - y0 + row : 0;
}

/* Breaks the caption into lines narrower than W at its " \xc2\xb7 " separators;
 * returns the line count (at most 4) and draws them when draw is set. */
static int caption_lines(cairo_t *cr, const char *cap, double W, double y, double fs, bool draw) {
  char buf[512];
  snprintf(buf, sizeof buf, "%s", cap);
  const char *sep = " \xc2\xb7 ";
  char *line = buf;
  int n = 0;
  while (*line && n < 4) {
    char *cut = NULL, *p = line;
    for (;;) {
      char *q = strstr(p, sep);
      char save = 0;
      if (q) save = *q, *q = 0;
      cairo_text_extents_t te;
      cairo_text_extents(cr, line, &te);
      if (q) *q = save;
      if (te.x_advance > W - 16 && cut) break;
      if (!q) {
        cut = NULL;
        break;
      }
      cut = q;
      p = q + strlen(sep);
    }
    char *next = NULL;
    if (cut) {
      *cut = 0;
      next = cut + strlen(sep);
    }
    if (draw) {
      cairo_move_to(cr, 8, y + n * fs * 1.35);
      cairo_show_text(cr, line);
    }
    n++;
    if (!next) break;
    line = next;
  }
  return n;
}

tm_status tm_picture_png(const uint8_t *rgb, int w, int h, const tm_picture *pic,
                         unsigned char **out, size_t *out_size) {
  *out = NULL;
  *out_size = 0;
  if (w <= 0 || h <= 0) return TM_EINTERNAL;
  int k = 1;
  while (pic->min_width > 0 && w * k < pic->min_width && k < 64) k++;
  /* pad: room for the outline's stroke at the field's edges */
  const double pad = 6;
  double W = (double)w * k + 2 * pad, fs = W < 400 ? 11 : W < 800 ? 13 : 15;
  /* The field as a cairo surface (xRGB, 4 bytes a pixel). */
  cairo_surface_t *field = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
  if (cairo_surface_status(field) != CAIRO_STATUS_SUCCESS) return TM_ENOMEM;
  cairo_surface_flush(field);
  unsigned char *fp = cairo_image_surface_get_data(field);
  int stride = cairo_image_surface_get_stride(field);
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      const uint8_t *s = rgb + 3 * ((size_t)y * w + x);
      uint32_t v = (uint32_t)s[0] << 16 | (uint32_t)s[1] << 8 | s[2];
      memcpy(fp + (size_t)y * stride + 4 * (size_t)x, &v, 4);
    }
  cairo_surface_mark_dirty(field);

  /* Measure the text block under the field, then draw on one surface. */
  cairo_surface_t *probe = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1, 1);
  cairo_t *pc = cairo_create(probe);
  cairo_select_font_face(pc, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(pc, fs);
  double lh = legend_rows(pc, pic, W, 0, fs, false);
  int ncap = pic->caption ? caption_lines(pc, pic->caption, W, 0, fs, false) : 0;
  cairo_destroy(pc);
  cairo_surface_destroy(probe);
  double cap_h = ncap ? fs * (0.45 + 1.35 * ncap) : 0;
  int H = (int)ceil((double)h * k + 2 * pad + 10 + lh + cap_h + 6);
  cairo_surface_t *img = cairo_image_surface_create(CAIRO_FORMAT_RGB24, (int)W, H);
  cairo_t *cr = cairo_create(img);
  tm_status st = TM_OK;
  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS) st = TM_ENOMEM;
  if (st == TM_OK) {
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_translate(cr, pad, pad);
    cairo_save(cr);
    cairo_scale(cr, k, k);
    cairo_set_source_surface(cr, field, 0, 0);
    cairo_pattern_set_filter(cairo_get_source(cr), CAIRO_FILTER_NEAREST);
    cairo_rectangle(cr, 0, 0, w, h);
    cairo_fill(cr);
    cairo_restore(cr);
    if (pic->outline && pic->n_outline >= 3) {
      for (int i = 0; i < pic->n_outline; i++)
        (i ? cairo_line_to : cairo_move_to)(cr, pic->outline[2 * i] * k, pic->outline[2 * i + 1] * k);
      cairo_close_path(cr);
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
      cairo_set_line_width(cr, W < 400 ? 1.5 : 2);
      cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
      cairo_stroke(cr);
    }
    if (!pic->outline && pic->inside) {
      /* every pixel edge between inside and outside (the image border counts
       * as outside), joined into runs along each row and column */
      const uint8_t *in = pic->inside;
#define IN(x, y) ((x) >= 0 && (y) >= 0 && (x) < w && (y) < h && in[(size_t)(y) * w + (x)])
      for (int y = 0; y <= h; y++)
        for (int x = 0; x < w;) {
          if (IN(x, y) == IN(x, y - 1)) {
            x++;
            continue;
          }
          int x1 = x;
          while (x1 < w && IN(x1, y) != IN(x1, y - 1) && IN(x1, y) == IN(x, y)) x1++;
          cairo_move_to(cr, (double)x * k, (double)y * k);
          cairo_line_to(cr, (double)x1 * k, (double)y * k);
          x = x1;
        }
      for (int x = 0; x <= w; x++)
        for (int y = 0; y < h;) {
          if (IN(x, y) == IN(x - 1, y)) {
            y++;
            continue;
          }
          int y1 = y;
          while (y1 < h && IN(x, y1) != IN(x - 1, y1) && IN(x, y1) == IN(x, y)) y1++;
          cairo_move_to(cr, (double)x * k, (double)y * k);
          cairo_line_to(cr, (double)x * k, (double)y1 * k);
          y = y1;
        }
#undef IN
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
      cairo_set_line_width(cr, W < 400 ? 1.5 : 2);
      cairo_set_line_cap(cr, CAIRO_LINE_CAP_SQUARE);
      cairo_stroke(cr);
    }
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, fs);
    if (pic->axis) {
      const double dash[] = {10, 3, 2, 3};
      cairo_set_dash(cr, dash, 4, 0);
      cairo_move_to(cr, pic->axis[0] * k, pic->axis[1] * k);
      cairo_line_to(cr, pic->axis[2] * k, pic->axis[3] * k);
      cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
      cairo_set_line_width(cr, 1.2);
      cairo_stroke(cr);
      cairo_set_dash(cr, NULL, 0, 0);
      if (pic->axis_label) {
        cairo_text_extents_t te;
        cairo_text_extents(cr, pic->axis_label, &te);
        double x = fmin(pic->axis[2] * k + 4, W - 2 * pad - te.x_advance - 2);
        cairo_move_to(cr, fmax(2, x), fmax(fs, pic->axis[3] * k - 4));
        cairo_show_text(cr, pic->axis_label);
      }
    }
    cairo_translate(cr, -pad, pad);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    legend_rows(cr, pic, W, (double)h * k + 10 + fs, fs, true);
    if (pic->caption) {
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
      caption_lines(cr, pic->caption, W, (double)h * k + 10 + lh + fs * 1.2, fs, true);
    }
    cairo_surface_flush(img);
    membuf m = {0};
    if (cairo_surface_write_to_png_stream(img, png_sink, &m) != CAIRO_STATUS_SUCCESS) {
      free(m.data);
      st = TM_ENOMEM;
    } else {
      *out = m.data;
      *out_size = m.size;
    }
  }
  cairo_destroy(cr);
  cairo_surface_destroy(img);
  cairo_surface_destroy(field);
  return st;
}
