/* engine/image.c: the PNG encoder round trip. The encoded bytes are decoded
 * with libpng's simplified reader and every pixel compared; odd sizes catch
 * row-stride mistakes. Also the palette and the argument checks. */
#include <png.h>
#include <stdint.h>
#include <stdlib.h>

#include "tumbler/image.h"
#include "../check.h"

static void round_trip(int w, int h) {
  uint8_t *rgb = malloc((size_t)w * h * 3);
  /* A pattern where every channel of every pixel differs from its
   * neighbours, so a shifted row or swapped channel cannot pass. */
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      uint8_t *p = rgb + ((size_t)y * w + x) * 3;
      p[0] = (uint8_t)(x * 7 + y * 3);
      p[1] = (uint8_t)(x * 13 + y * 31 + 5);
      p[2] = (uint8_t)((x ^ y) * 11);
    }
  unsigned char *png = NULL;
  size_t size = 0;
  CHECK(tm_png_encode_rgb(rgb, w, h, &png, &size) == TM_OK);
  CHECK(png != NULL && size > 8);
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  CHECK(png && memcmp(png, sig, 8) == 0);

  png_image img;
  memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  CHECK(png_image_begin_read_from_memory(&img, png, size) != 0);
  CHECK((int)img.width == w && (int)img.height == h);
  img.format = PNG_FORMAT_RGB;
  uint8_t *back = malloc(PNG_IMAGE_SIZE(img));
  CHECK(png_image_finish_read(&img, NULL, back, 0, NULL) != 0);
  size_t diff = 0;
  for (size_t i = 0; i < (size_t)w * h * 3; i++) diff += back[i] != rgb[i];
  CHECK(diff == 0);
  png_image_free(&img);
  free(back);
  free(png);
  free(rgb);
}

int main(void) {
  round_trip(1, 1);
  round_trip(37, 23);
  round_trip(256, 256);

  unsigned char *png = (unsigned char *)1;
  size_t size = 0;
  uint8_t px[3] = {0};
  CHECK(tm_png_encode_rgb(NULL, 4, 4, &png, &size) == TM_EINVAL);
  CHECK(tm_png_encode_rgb(px, 0, 4, &png, &size) == TM_EINVAL);
  CHECK(tm_png_encode_rgb(px, 1, -1, &png, &size) == TM_EINVAL);

  uint8_t a[3], b[3], e[3];
  tm_palette_species(0, a);
  tm_palette_species(1, b);
  tm_palette_species(-1, e);
  CHECK(memcmp(a, b, 3) != 0);
  CHECK(e[0] == 255 && e[1] == 255 && e[2] == 255); /* empty space is white */
  for (int k = 0; k < 6; k++) {
    uint8_t c[3];
    tm_palette_species(k, c);
    CHECK(!(c[0] == 255 && c[1] == 255 && c[2] == 255));
  }
  return check_report("unit_image");
}
