/* The engine registry: one line per engine. */
#include <string.h>

#include "tumbler/engine.h"

extern const tm_engine_ops tm_engine_geometric;
extern const tm_engine_ops tm_engine_drum3d;
extern const tm_engine_ops tm_engine_dem;
extern const tm_engine_ops tm_engine_hybrid;

static const tm_engine_ops *const registry[] = {
    &tm_engine_geometric,
    &tm_engine_drum3d,
    &tm_engine_dem,
    &tm_engine_hybrid,
    NULL,
};

const tm_engine_ops *const *tm_engines(void) { return registry; }

const tm_engine_ops *tm_engine_find(const char *name) {
  if (!name) return NULL;
  for (int i = 0; registry[i]; i++)
    if (strcmp(registry[i]->name, name) == 0) return registry[i];
  return NULL;
}

const char *tm_version(void) { return "0.1.0"; }
