/* The type of a file embedded at build time (cmake/embed.cmake): cmake's
 * tumbler_embed_set writes an index of them, sorted by path and ended by a
 * row whose path is NULL. Each index is declared where it is read (the
 * schemas in engine/schema.c, the migrations in server/store.c), so this
 * header names no data. `text` is NUL-terminated; use strlen for its size. */
#ifndef TUMBLER_EMBEDDED_H
#define TUMBLER_EMBEDDED_H

#include <stddef.h>

typedef struct {
  const char *path; /* relative to the embedded folder: "engines/geometric.schema.json" */
  const char *text;
  size_t unused;
} tm_embedded_file;

#endif
