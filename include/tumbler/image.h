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

#endif
