/* Shared helpers of the dem validation tests: a check macro that counts
 * failures, and a small model set-up without walls. */
#ifndef DEM_TEST_H
#define DEM_TEST_H

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tumbler/dem.h"

static int dem_failures;

#define CHECK(cond, ...)                                              \
  do {                                                                \
    if (!(cond)) {                                                    \
      dem_failures++;                                                 \
      printf("FAIL %s:%d: ", __FILE__, __LINE__);                     \
      printf(__VA_ARGS__);                                            \
      printf("\n");                                                   \
    }                                                                 \
  } while (0)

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
