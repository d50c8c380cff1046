/* Shared helpers of the dem validation tests: a small model set-up without
 * walls (the checks are tests/check.h's). */
#ifndef DEM_TEST_H
#define DEM_TEST_H

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tumbler/dem.h"

#include "../../check.h"
/* The old counter's name, for branches written before check.h. */
#define dem_failures check_failures

/* A model of one species of material `mat`, no walls, no gravity. */
static inline void dem_test_model(tm_dem_model *m, const tm_dem_material *mat,
                           tm_dem_damping damping) {
  memset(m, 0, sizeof *m);
  m->damping = damping;
  m->nspecies = 1;
  tm_dem_coef_init(&m->pair[0][0], mat, mat, damping, 0);
  tm_dem_coef_init(&m->wall[0], mat, NULL, damping, 1);
  m->skin = 1e-4;
  for (int k = 0; k < 3; k++) m->lo[k] = -0.05, m->hi[k] = 0.05;
}

#endif
