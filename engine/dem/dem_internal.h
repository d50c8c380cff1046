/* Private to engine/dem: the kernel layout (dem_kernel.h, no JSON) and the
 * scene side (tumbler/dem_scene.h), plus constants the engine files share. */
#ifndef TUMBLER_DEM_INTERNAL_H
#define TUMBLER_DEM_INTERNAL_H

#include "../ckpt_buf.h"
#include "dem_kernel.h"
#include "tumbler/dem_scene.h"
#include "tumbler/engine.h"

#define DEM_PACKING 0.58 /* solid fraction of a settled random bed */

/* Solid fraction of the settled bed of c's species by mass_fraction, away
 * from walls: DEM_PACKING for particles of similar sizes, more when small
 * ones fill the gaps between markedly larger ones (fill.c). */
double dem_bed_packing(const tm_dem_scene *c);

/* Checkpoints of a system (checkpoint.c; the writer and reader of
 * engine/ckpt_buf.h). save: TM_OK, TM_ENOMEM, or TM_EINVAL for a system with
 * frozen particles. restore onto a system freshly built from the same scene
 * (same count and capacity): the system's bytes must be the last of the
 * reader's; everything is checked before the system is written (TM_EINVAL
 * leaves it as it was). */
tm_status dem_ckpt_save_system(const tm_dem_system *s, tm_ckw *w);
tm_status dem_ckpt_restore_system(tm_dem_system *s, tm_ckr *r);
tm_status dem_ckpt_save_rng(const gsl_rng *g, tm_ckw *w);
/* Reads a generator state of g's type into buf (cap bytes): its size, or 0. */
size_t dem_ckpt_read_rng(const gsl_rng *g, tm_ckr *r, void *buf, size_t cap);

/* initial.layout (layout.c): the names by TM_DEM_LAYOUT_*, NULL-ended, and
 * the reader's check of a chosen layout against the species. */
extern const char *const dem_layouts[];
void dem_layout_check(const tm_dem_scene *c, tm_errors *errs);

#endif
