/* initial.layout (tumbler/dem_scene.h): the one implementation the dem and
 * hybrid engines share; it recolours a settled bed by position. */
#include <stdlib.h>
#include <string.h>

#include "dem_internal.h"

const char *const dem_layouts[] = {"mixed", "side_by_side", "layered", NULL};

static int same_species(const tm_dem_species_cfg *a, const tm_dem_species_cfg *b) {
  return a->dist == b->dist && a->radius == b->radius && a->rmin == b->rmin &&
         a->rmax == b->rmax && a->rstd == b->rstd && a->mat.density == b->mat.density &&
         a->mat.youngs == b->mat.youngs && a->mat.poisson == b->mat.poisson &&
         a->mat.friction == b->mat.friction && a->mat.wall_friction == b->mat.wall_friction &&
         a->mat.restitution == b->mat.restitution && a->mat.kd == b->mat.kd &&
         a->has_kd == b->has_kd;
}

void dem_layout_check(const tm_dem_scene *c, tm_errors *errs) {
  if (c->layout <= TM_DEM_LAYOUT_MIXED) return;
  if (c->nspecies < 2)
    tm_errors_add(errs, "/initial/layout", "\"%s\" needs at least two species",
                  dem_layouts[c->layout]);
  for (int k = 1; k < c->nspecies; k++)
    if (!same_species(&c->sp[0], &c->sp[k])) {
      tm_errors_add(errs, "/initial/layout",
                    "\"%s\" recolours the settled bed by position, which keeps "
                    "its mechanics only when every species is mechanically "
                    "identical (species %d differs from species 0); use \"mixed\"",
                    dem_layouts[c->layout], k);
      break;
    }
}

/* by coordinate, then by id: the order a stable sort of the id-ordered keys
 * gives (glibc's merge sort, which the hybrid's layout used before) */
static int cmp_key(const void *a, const void *b) {
  const double *p = a, *q = b;
  if (p[0] != q[0]) return p[0] < q[0] ? -1 : 1;
  return p[1] < q[1] ? -1 : p[1] > q[1];
}

tm_status tm_dem_scene_layout(const tm_dem_scene *c, int n, const double *xr, int32_t *species) {
  if (c->layout == TM_DEM_LAYOUT_MIXED || n <= 0) return TM_OK;
  int ax = c->layout == TM_DEM_LAYOUT_SIDE ? 0 : 1;
  double *key = malloc(sizeof(double) * 2 * (size_t)n);
  if (!key) return TM_ENOMEM;
  for (int i = 0; i < n; i++) key[2 * i] = xr[4 * i + ax], key[2 * i + 1] = i;
  qsort(key, (size_t)n, 2 * sizeof(double), cmp_key);
  long k = 0;
  for (int q = 0; q < c->nspecies; q++)
    for (long j = 0; j < c->sp[q].count && k < n; j++, k++) species[(int)key[2 * k + 1]] = q;
  free(key);
  return TM_OK;
}
