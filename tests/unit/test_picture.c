/* engine/image.c tm_picture_png: a readable snapshot. A 40 x 30 field (grey
 * inside a square, white outside) scaled up to at least 300 px is decoded
 * with libpng and checked: the size (integer scale 8, plus the padding and
 * the text block), the field's colours where they should be, the outline
 * dark along the square's edges, the legend swatches in their colours under
 * the field, caption text (dark pixels) below them; the mask outline
 * variant draws the same edges; the same input gives the same bytes. */
#include <png.h>
#include <stdint.h>
#include <stdlib.h>

#include "tumbler/image.h"
#include "../check.h"

enum { FW = 40, FH = 30, PAD = 6 };

static uint8_t *decode(const unsigned char *png, size_t n, int *w, int *h) {
  png_image img;
  memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&img, png, n)) return NULL;
  img.format = PNG_FORMAT_RGB;
  uint8_t *rgb = malloc(PNG_IMAGE_SIZE(img));
  if (rgb && !png_image_finish_read(&img, NULL, rgb, 0, NULL)) {
    free(rgb);
    rgb = NULL;
  }
  *w = (int)img.width;
  *h = (int)img.height;
  png_image_free(&img);
  return rgb;
}

static const uint8_t *px(const uint8_t *rgb, int w, int x, int y) {
  return rgb + 3 * ((size_t)y * w + x);
}
static int dark(const uint8_t *p) { return p[0] < 80 && p[1] < 80 && p[2] < 80; }
/* The outline is anti-aliased across the pixel edge it lies on: look at the
 * pixels on both sides. */
static int dark_near(const uint8_t *rgb, int w, int x, int y) {
  for (int dy = -1; dy <= 0; dy++)
    for (int dx = -1; dx <= 0; dx++) {
      const uint8_t *p = rgb + 3 * ((size_t)(y + dy) * w + x + dx);
      if (p[0] < 110 && p[1] < 110 && p[2] < 110) return 1;
    }
  return 0;
}
static int is(const uint8_t *p, int r, int g, int b) {
  return abs(p[0] - r) < 8 && abs(p[1] - g) < 8 && abs(p[2] - b) < 8;
}

int main(void) {
  uint8_t field[FW * FH * 3], inside[FW * FH];
  /* the square [10, 30) x [5, 25) is the container, the left half red */
  for (int y = 0; y < FH; y++)
    for (int x = 0; x < FW; x++) {
      int in = x >= 10 && x < 30 && y >= 5 && y < 25;
      inside[y * FW + x] = (uint8_t)in;
      uint8_t *p = field + 3 * (y * FW + x);
      if (!in)
        p[0] = p[1] = p[2] = 255;
      else if (x < 20)
        tm_palette_species(0, p);
      else
        p[0] = p[1] = p[2] = 225;
    }
  const double outline[8] = {10, 5, 30, 5, 30, 25, 10, 25};
  tm_legend_item leg[2] = {{"species 0", {0}}, {"empty", {225, 225, 225}}};
  tm_palette_species(0, leg[0].rgb);
  tm_picture pic = {.min_width = 300, .outline = outline, .n_outline = 4, .legend = leg,
                    .n_legend = 2, .caption = "test \xc2\xb7 square \xc2\xb7 revolution 1"};
  unsigned char *png = NULL, *png2 = NULL, *png3 = NULL;
  size_t n = 0, n2 = 0, n3 = 0;
  CHECK(tm_picture_png(field, FW, FH, &pic, &png, &n) == TM_OK);
  CHECK(tm_picture_png(field, FW, FH, &pic, &png2, &n2) == TM_OK);
  CHECK(n == n2 && png && png2 && memcmp(png, png2, n) == 0);
  int w = 0, h = 0;
  uint8_t *img = png ? decode(png, n, &w, &h) : NULL;
  CHECK(img != NULL);
  if (!img) return 1;
  const int k = 8; /* the smallest integer scale with 40 k >= 300 */
  CHECK(w == FW * k + 2 * PAD);
  CHECK(h > FH * k + 2 * PAD + 20); /* legend and caption below */
  /* field colours: red at (15, 15), grey at (25, 15), white at (2, 2) */
  uint8_t red[3];
  tm_palette_species(0, red);
  CHECK(is(px(img, w, PAD + 15 * k, PAD + 15 * k), red[0], red[1], red[2]));
  CHECK(is(px(img, w, PAD + 25 * k, PAD + 15 * k), 225, 225, 225));
  CHECK(is(px(img, w, PAD + 2 * k, PAD + 2 * k), 255, 255, 255));
  /* the outline: dark on the square's edges, at a few places along each */
  int on = 0;
  for (int t = 1; t < 20; t += 3) {
    on += dark_near(img, w, PAD + (10 + t) * k, PAD + 5 * k);  /* top */
    on += dark_near(img, w, PAD + (10 + t) * k, PAD + 25 * k); /* bottom */
    on += dark_near(img, w, PAD + 10 * k, PAD + (5 + t) * k);  /* left */
    on += dark_near(img, w, PAD + 30 * k, PAD + (5 + t) * k);  /* right */
  }
  CHECK(on == 4 * 7);
  /* legend: both swatch colours somewhere in the rows under the field, and
   * dark caption pixels further down */
  int y0 = FH * k + 2 * PAD, got_red = 0, got_grey = 0, dark_below = 0;
  for (int y = y0; y < h; y++)
    for (int x = 0; x < w; x++) {
      const uint8_t *p = px(img, w, x, y);
      got_red += is(p, red[0], red[1], red[2]);
      got_grey += is(p, 225, 225, 225);
      dark_below += dark(p) && y > y0 + 30;
    }
  CHECK(got_red > 50 && got_grey > 50 && dark_below > 30);
  /* the mask variant outlines the same square */
  tm_picture pm = pic;
  pm.outline = NULL;
  pm.inside = inside;
  CHECK(tm_picture_png(field, FW, FH, &pm, &png3, &n3) == TM_OK);
  int w3 = 0, h3 = 0;
  uint8_t *img3 = png3 ? decode(png3, n3, &w3, &h3) : NULL;
  CHECK(img3 && w3 == w && h3 == h);
  if (img3) {
    int on3 = 0;
    for (int t = 1; t < 20; t += 3) {
      on3 += dark_near(img3, w, PAD + (10 + t) * k, PAD + 5 * k);
      on3 += dark_near(img3, w, PAD + 30 * k, PAD + (5 + t) * k);
    }
    CHECK(on3 == 2 * 7);
  }
  free(img);
  free(img3);
  free(png);
  free(png2);
  free(png3);
  return check_report("unit_picture");
}
