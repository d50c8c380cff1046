/* Files embedded at build time (cmake/embed.cmake): the scene and result
 * schemas in libtumbler (tm_schema_files) and the SQLite migrations in the
 * binary (tm_migration_files). Each index is sorted by path and ends with a
 * row whose path is NULL. `text` is NUL-terminated; use strlen for its size. */
#ifndef TUMBLER_EMBEDDED_H
#define TUMBLER_EMBEDDED_H

#include <stddef.h>

typedef struct {
  const char *path; /* relative to schema/ (or schema/db/): "engines/geometric.schema.json" */
  const char *text;
  size_t unused;
} tm_embedded_file;

extern const tm_embedded_file tm_schema_files[];
/* Only in the tumbler binary (server/), not in libtumbler. */
extern const tm_embedded_file tm_migration_files[];

#endif
