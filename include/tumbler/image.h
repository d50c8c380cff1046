/* PNG encoding of RGB images into memory (libpng), and a small palette for
 * species fields. Thread-safe. */
#ifndef TUMBLER_IMAGE_H
#define TUMBLER_IMAGE_H

#include <stddef.h>
#include <stdint.h>

#include "tumbler/error.h"

/* Encodes a w x h 8-bit RGB image (row-major, 3 bytes a pixel, top row first)
 * to PNG. On success *out is malloc'd (caller frees) and *out_size set. */
tm_status tm_png_encode_rgb(const uint8_t *rgb, int w, int h,
                            unsigned char **out, size_t *out_size);

/* Colour of species k (0 = red, 1 = blue, 2 = yellow, ...), and of empty space. */
void tm_palette_species(int k, uint8_t rgb[3]);

/* A snapshot a person can read without the scene at hand: the field image
 * scaled up (nearest neighbour) to at least min_width pixels, the container
 * outline drawn over it, the rotation axis for a 3-D section, then under it
 * a legend of the colours and a caption. Coordinates are in field pixels
 * (x right, y down, 0..w and 0..h). Drawn with cairo; text in DejaVu Sans. */
typedef struct {
  const char *label; /* "red: species 0 (left half at rev 0)" */
  uint8_t rgb[3];
} tm_legend_item;

typedef struct {
  int min_width;          /* scale the field up to at least this (0 = as is) */
  const double *outline;  /* closed polygon x0,y0,x1,y1,... (NULL = none) */
  int n_outline;          /* its vertex count */
  /* Or (when outline is NULL) the container as a w x h mask, 1 inside: its
   * boundary is drawn along the pixel edges. For sections whose shape is not
   * a polygon at hand. */
  const uint8_t *inside;
  const double *axis;     /* NULL or {x0, y0, x1, y1}: a dash-dot axis line */
  const char *axis_label; /* text at the axis' end (NULL = none) */
  const tm_legend_item *legend;
  int n_legend;
  const char *caption;    /* one line: engine, shape, fill, revolution */
} tm_picture;

/* Composes pic over the w x h RGB field and encodes it to PNG (*out malloc'd,
 * caller frees). TM_ENOMEM or TM_EINTERNAL on failure. Thread-safe. */
tm_status tm_picture_png(const uint8_t *rgb, int w, int h, const tm_picture *pic,
                         unsigned char **out, size_t *out_size);

#endif
