/* The shared bed observer's core and interface_angle (tumbler/dem_observe.h)
 * on a hand-built bed whose answer is known by construction: a square
 * lattice (spacing one diameter) in a disc; between samples the container
 * turns, the inner disc turns rigidly by a known extra angle (a precessing
 * core) and the outer ring expands (a flowing layer: every distance there
 * doubles). Expected: the core is the inner-disc particles whose four lattice
 * neighbours are all in the inner disc (the 1.25 (ri + rj) neighbourhood of
 * a square lattice: the four at one diameter), and the interface angle is the
 * extra turn (the core and its split are symmetric about the split's
 * normal, so the centroids turn with it), exactly up to rounding; the ids
 * are permuted between samples as dem's sorting does. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/dem_observe.h"

#include "../../check.h"

#define L 20          /* lattice half-width, diameters */
#define RB 19.5       /* bed radius */
#define RC 9.5        /* rigid inner disc radius */

static int in_disc(int i, int j, double r) { return i * i + j * j <= r * r; }

int main(void) {
  static tm_dem_scene sc;
  memset(&sc, 0, sizeof sc);
  sc.out_core = sc.out_iface = 1;
  sc.ccw = 1;
  sc.nspecies = 1;
  sc.radius = 25;
  sc.length = 1;
  static double ref[4 * 2000];
  static int gi[2000], gj[2000];
  int n = 0;
  for (int j = -L; j <= L; j++)
    for (int i = -L; i <= L; i++) {
      if (!in_disc(i, j, RB)) continue;
      ref[4 * n] = i, ref[4 * n + 1] = j, ref[4 * n + 2] = 0, ref[4 * n + 3] = 0.5;
      gi[n] = i, gj[n] = j;
      n++;
    }
  /* expected core: inner disc, with all four lattice neighbours inner */
  int expect = 0;
  for (int k = 0; k < n; k++) {
    int i = gi[k], j = gj[k];
    if (in_disc(i, j, RC) && in_disc(i + 1, j, RC) && in_disc(i - 1, j, RC) &&
        in_disc(i, j + 1, RC) && in_disc(i, j - 1, RC))
      expect++;
  }
  static int32_t sp[2000], id[2000];
  tm_dem_observer *o = tm_dem_observer_create(&sc, "dem", NULL);
  CHECK(o != NULL);
  tm_result res;
  tm_result_init(&res);
  /* first sample: the container at angle 0 (lab = container) */
  for (int k = 0; k < n; k++) id[k] = k;
  tm_dem_bed b = {.n = n, .xr = ref, .species = sp, .id = id, .angle = 0, .revolutions = 0,
                  .fill_mass = 0.8};
  CHECK(tm_dem_observer_sample(o, &b, NULL, &res) == TM_OK);
  CHECK_NEAR(tm_dem_observer_core(o), 1.0, 1e-15);
  CHECK_NEAR(tm_dem_observer_interface_deg(o), 0.0, 1e-12);
  /* a pure solid-body turn of the container: still all core, no precession */
  static double lab[4 * 2000];
  {
    double a = 1.3, ca = cos(a), sa = sin(a);
    for (int k = 0; k < n; k++) {
      const double *p = ref + 4 * k;
      lab[4 * k] = ca * p[0] - sa * p[1], lab[4 * k + 1] = sa * p[0] + ca * p[1];
      lab[4 * k + 2] = 0, lab[4 * k + 3] = 0.5;
    }
    b.xr = lab, b.angle = a, b.revolutions = 0.2;
    CHECK(tm_dem_observer_sample(o, &b, NULL, &res) == TM_OK);
    CHECK_NEAR(tm_dem_observer_core(o), 1.0, 1e-15);
    CHECK_NEAR(tm_dem_observer_interface_deg(o), 0.0, 1e-9);
  }
  /* the core precesses by `extra` (cumulative, through a full turn: the
   * unwrapping), the ring flows; the array order is reversed (ids kept) */
  const double extras[] = {10, 100, 200, 370};
  for (int e = 0; e < 4; e++) {
    double ex = extras[e] * M_PI / 180, a = 2.0 + e, ca = cos(a), sa = sin(a);
    for (int k = 0; k < n; k++) {
      const double *p = ref + 4 * k;
      double x = p[0], y = p[1];
      if (in_disc(gi[k], gj[k], RC)) {
        double cx = cos(ex), sx = sin(ex);
        double u = cx * x - sx * y, v = sx * x + cx * y;
        x = u, y = v;
      } else {
        x *= 2, y *= 2;
      }
      int q = n - 1 - k; /* reversed order */
      lab[4 * q] = ca * x - sa * y, lab[4 * q + 1] = sa * x + ca * y;
      lab[4 * q + 2] = 0, lab[4 * q + 3] = 0.5;
      id[q] = k;
    }
    b.angle = a, b.revolutions = 1 + e;
    CHECK(tm_dem_observer_sample(o, &b, NULL, &res) == TM_OK);
    CHECK_NEAR(tm_dem_observer_core(o), (double)expect / n, 1e-12);
    CHECK_NEAR(tm_dem_observer_interface_deg(o), extras[e], 1e-9);
  }
  printf("lattice %d particles, core %d (%.4f), interface %.6f deg\n", n, expect,
         tm_dem_observer_core(o), tm_dem_observer_interface_deg(o));
  cJSON *sm = cJSON_CreateObject();
  tm_dem_observer_summary(o, sm);
  const cJSON *cf = cJSON_GetObjectItem(sm, "core_fraction");
  CHECK(cJSON_IsNumber(cf) && fabs(cf->valuedouble - 0.8 * expect / n) < 1e-12,
        "core_fraction = core_bed_fraction x fill mass");
  CHECK(cJSON_GetObjectItem(sm, "interface_angle_final_deg") != NULL);
  const cJSON *cs = cJSON_GetObjectItem(cJSON_GetObjectItem(res.doc, "series"), "core");
  CHECK(cs != NULL && cJSON_GetArraySize(cJSON_GetObjectItem(cs, "points")) == 6,
        "one core point per sample");
  cJSON_Delete(sm);
  tm_dem_observer_destroy(o);
  /* clockwise: an extra turn against the rotation is positive in its sense */
  sc.ccw = 0;
  o = tm_dem_observer_create(&sc, "dem", NULL);
  for (int k = 0; k < n; k++) id[k] = k;
  b.xr = ref, b.angle = 0, b.revolutions = 0;
  tm_dem_observer_sample(o, &b, NULL, &res);
  for (int k = 0; k < n; k++) {
    const double *p = ref + 4 * k;
    double x = p[0], y = p[1], ex = -15 * M_PI / 180;
    if (in_disc(gi[k], gj[k], RC)) {
      double u = cos(ex) * x - sin(ex) * y, v = sin(ex) * x + cos(ex) * y;
      x = u, y = v;
    } else {
      x *= 2, y *= 2;
    }
    lab[4 * k] = x, lab[4 * k + 1] = y, lab[4 * k + 2] = 0, lab[4 * k + 3] = 0.5;
  }
  b.xr = lab, b.revolutions = 1;
  tm_dem_observer_sample(o, &b, NULL, &res);
  CHECK_NEAR(tm_dem_observer_interface_deg(o), 15.0, 1e-9);
  tm_dem_observer_destroy(o);
  tm_result_free(&res);
  return check_report("validation_studies_observe");
}
