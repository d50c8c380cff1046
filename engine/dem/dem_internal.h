/* Private to engine/dem: the kernel layout (dem_kernel.h, no JSON) and the
 * scene side (tumbler/dem_scene.h), plus constants the engine files share. */
#ifndef TUMBLER_DEM_INTERNAL_H
#define TUMBLER_DEM_INTERNAL_H

#include "dem_kernel.h"
#include "tumbler/dem_scene.h"
#include "tumbler/engine.h"

#define DEM_PACKING 0.58 /* solid fraction of a settled random bed */

/* Solid fraction of the settled bed of c's species by mass_fraction, away
 * from walls: DEM_PACKING for particles of similar sizes, more when small
 * ones fill the gaps between markedly larger ones (fill.c). */
double dem_bed_packing(const tm_dem_scene *c);

#endif
