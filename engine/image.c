/* PNG encoding into a growable memory buffer (libpng write callbacks). */
#include "tumbler/image.h"

#include <png.h>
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
