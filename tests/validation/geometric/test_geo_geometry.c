/* Geometry of the geometric engine against closed forms: mass fraction from
 * fill level for circle, square, triangle and hexagon (1e-3, formulas written
 * out independently below), the circle's core radius R(2f - 1), the clipped
 * core of a 256-gon against the same disk, and the triangle's core onset at
 * mass fraction 5/9, level 1/3 (MODEL.md section 1). Also checks the engine
 * reports the same numbers through a run. */
#include <gsl/gsl_errno.h>

#include "geo_test.h"
#include "tumbler/geometry.h"

static double mf_circle(double f) { /* segment of a unit disk below height 2f */
  double t = 2 * acos(1 - 2 * f);
  return (t - sin(t)) / (2 * M_PI);
}
static double mf_triangle(double f) { return 1 - (1 - f) * (1 - f); }
static double mf_hexagon(double f) { /* flat side down, R = 1, height sqrt 3 */
  double H = sqrt(3.0), A = 1.5 * sqrt(3.0);
  if (f > 0.5) return 1 - mf_hexagon(1 - f);
  double y = f * H;
  return (y + y * y / sqrt(3.0)) / A;
}

int main(void) {
  gsl_set_error_handler_off();
  tm_shape c, sq, tri, hex, p256;
  CHECK(tm_shape_circle(&c, 0.1), "circle");
  CHECK(tm_shape_regular(&sq, 4, 0.1), "square");
  CHECK(tm_shape_regular(&tri, 3, 0.1), "triangle");
  CHECK(tm_shape_regular(&hex, 6, 1.0), "hexagon");
  CHECK(tm_shape_regular(&p256, 256, 0.1), "256-gon");
  for (int i = 1; i <= 19; i++) {
    double f = 0.05 * i;
    char w[64];
    snprintf(w, sizeof w, "circle mass fraction at f=%.2f", f);
    CLOSE(tm_fill_mass_fraction(&c, f), mf_circle(f), 1e-3, w);
    snprintf(w, sizeof w, "square mass fraction at f=%.2f", f);
    CLOSE(tm_fill_mass_fraction(&sq, f), f, 1e-3, w);
    snprintf(w, sizeof w, "triangle mass fraction at f=%.2f", f);
    CLOSE(tm_fill_mass_fraction(&tri, f), mf_triangle(f), 1e-3, w);
    snprintf(w, sizeof w, "hexagon mass fraction at f=%.2f", f);
    CLOSE(tm_fill_mass_fraction(&hex, f), mf_hexagon(f), 1e-3, w);
    snprintf(w, sizeof w, "circle level back from mass fraction at f=%.2f", f);
    CLOSE(tm_fill_level(&c, mf_circle(f)), f, 1e-6, w);
  }
  /* MODEL.md's quoted values. */
  CLOSE(tm_fill_mass_fraction(&c, 0.25), 0.1955, 1e-4, "circle f=0.25");
  CLOSE(tm_fill_mass_fraction(&tri, 0.15), 0.2775, 1e-4, "triangle f=0.15");
  CLOSE(tm_fill_mass_fraction(&hex, 0.25), 0.208, 1e-3, "hexagon f=0.25");

  /* Core of the circle: a disk of radius R(2f-1) (f the fill level). */
  for (int i = 0; i <= 9; i++) {
    double f = 0.5 + 0.05 * i, R = 0.1;
    double r = R * (2 * f - 1), want = M_PI * r * r;
    double got = tm_shape_core_area(&c, mf_circle(f), 0, 1024, NULL, 0, NULL);
    char w[80];
    snprintf(w, sizeof w, "circle core area at f=%.2f (relative)", f);
    CLOSE(want > 0 ? got / want : got, want > 0 ? 1 : 0, 1e-6, w);
    /* The general clipping path on a 256-gon approximates the same disk:
     * the polygon differs from the circle by O(n^-2) ~ 1e-4 in area. */
    double mf = tm_fill_mass_fraction(&p256, f);
    double gp = tm_shape_core_area(&p256, mf, 0, 1024, NULL, 0, NULL);
    double Rp = p256.radius * cos(M_PI / 256); /* its apothem ~ R */
    double rp = tm_shape_cut_for_area(&p256, 1.0, mf * p256.area);
    (void)Rp;
    snprintf(w, sizeof w, "256-gon core area vs disk of its cut radius, f=%.2f", f);
    CLOSE(gp, M_PI * rp * rp * (rp > 0), 2e-3 * p256.area, w);
  }
  /* Below half full there is no core, in any shape. */
  CHECK(tm_shape_core_area(&tri, 0.45, 0, 1024, NULL, 0, NULL) == 0, "triangle core at 0.45");
  /* Triangle: the core starts at mass fraction 5/9, fill level 1/3. */
  double lvl = 0;
  double on = tm_shape_core_onset(&tri, 0, 1024, 1e-6, &lvl);
  CLOSE(on, 5.0 / 9.0, 1e-3, "triangle core onset mass fraction");
  CLOSE(lvl, 1.0 / 3.0, 1e-3, "triangle core onset level");
  /* Centrally symmetric shapes: onset at one half. */
  on = tm_shape_core_onset(&sq, 0, 1024, 1e-6, &lvl);
  CLOSE(on, 0.5, 1e-3, "square core onset");
  on = tm_shape_core_onset(&c, 0, 1024, 1e-6, &lvl);
  CLOSE(on, 0.5, 1e-3, "circle core onset");
  /* A boundary layer delays the onset (circle: the core radius is c - depth). */
  double on_bl = tm_shape_core_onset(&c, 0.01, 1024, 1e-6, &lvl);
  CLOSE(lvl, 0.5 + 0.01 / (2 * 0.1), 1e-4, "circle onset level with a 1 cm layer");
  CHECK(on_bl > 0.5, "boundary layer delays the onset");

  /* Through the engine: fill reported both ways, cores in the summary. */
  tm_result r;
  tm_errors e = {0};
  tm_status st = geo_run_text(
      "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\",\"radius\":0.1},"
      "\"fill\":{\"level\":0.75},\"rotation\":{\"revolutions\":1},"
      "\"resolution\":{\"cells\":128},\"outputs\":[\"core\"]}",
      1, &r, &e);
  CHECK(st == TM_OK, "circle f=0.75 run");
  geo_print_errors(&e);
  CLOSE(geo_num(&r, "/fill/mass_fraction"), mf_circle(0.75), 1e-6, "reported mass fraction");
  CLOSE(geo_num(&r, "/summary/geometric_core_fraction"), 0.25, 1e-6,
        "circle f=0.75 core fraction (R(2f-1))^2/R^2");
  /* The tracked core after one revolution contains the geometric one. */
  CHECK(geo_num(&r, "/summary/cells_never_in_wedge_fraction") >= 0.24,
        "cells never in a wedge %.4f >= geometric core",
        geo_num(&r, "/summary/cells_never_in_wedge_fraction"));
  tm_result_free(&r);
  tm_errors_free(&e);
  st = geo_run_text(
      "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":3},"
      "\"fill\":{\"mass_fraction\":0.2775},\"rotation\":{\"revolutions\":1},"
      "\"resolution\":{\"cells\":64},\"outputs\":[\"core\"]}",
      1, &r, &e);
  CHECK(st == TM_OK, "triangle by mass fraction");
  CLOSE(geo_num(&r, "/fill/level"), 0.15, 1e-6, "triangle level from mass fraction");
  tm_result_free(&r);
  tm_errors_free(&e);
  /* The wedges output: after exactly one avalanche (8 deg of 8 deg) the upper
   * and lower wedge polygons hold equal areas (the same material), and that
   * area is the cells moved times the cell area (to the grid's resolution). */
  for (int dir = 0; dir < 2; dir++) {
    char sc[512];
    snprintf(sc, sizeof sc,
             "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\","
             "\"sides\":3},\"fill\":{\"level\":0.3},\"rotation\":{\"direction\":\"%s\","
             "\"revolutions\":%.17g},\"material\":{\"delta\":8},\"resolution\":{\"cells\":512},"
             "\"outputs\":[\"wedges\"]}",
             dir ? "ccw" : "cw", 8.0 / 360.0);
    tm_status st3 = geo_run_text(sc, 1, &r, &e);
    CHECK(st3 == TM_OK, "one-avalanche run");
    geo_print_errors(&e);
    double area[2];
    for (int w = 0; w < 2; w++) {
      const cJSON *poly = tm_json_at(r.doc, w ? "/wedges/lower" : "/wedges/upper");
      tm_vec2 v[400];
      int n = 0;
      const cJSON *pt;
      cJSON_ArrayForEach(pt, poly) if (n < 400) {
        v[n].x = cJSON_GetArrayItem(pt, 0)->valuedouble;
        v[n].y = cJSON_GetArrayItem(pt, 1)->valuedouble;
        n++;
      }
      area[w] = n >= 3 ? fabs(tm_polygon_area(v, n, NULL)) : 0;
    }
    double h = geo_num(&r, "/cost/cell_size_m"), moved = geo_num(&r, "/cost/wedge_cells_moved");
    CHECK(geo_num(&r, "/summary/avalanches") == 1, "exactly one avalanche");
    CLOSE(area[0] / area[1], 1.0, 1e-9, "upper and lower wedge areas");
    CLOSE(moved * h * h / area[0], 1.0, 0.05, "cells moved x cell area vs wedge area");
    tm_result_free(&r);
    tm_errors_free(&e);
  }

  /* A 6-diameter boundary layer (1 mm particles) shrinks the core: both the
   * geometric core (offset by the depth) and the cells never reached. */
  double never[2], geo_core[2];
  for (int b = 0; b < 2; b++) {
    char sc[512];
    snprintf(sc, sizeof sc,
             "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\","
             "\"sides\":4},\"fill\":{\"level\":0.7},\"rotation\":{\"revolutions\":2},"
             "\"resolution\":{\"cells\":128},\"outputs\":[\"core\"]%s}",
             b ? ",\"boundary_layer\":{\"depth\":6,\"particle_diameter\":0.001}" : "");
    tm_status st2 = geo_run_text(sc, 1, &r, &e);
    CHECK(st2 == TM_OK, "square f=0.7 run (boundary layer %d)", b);
    never[b] = geo_num(&r, "/summary/cells_never_in_wedge_fraction");
    geo_core[b] = geo_num(&r, "/summary/core_fraction");
    tm_result_free(&r);
    tm_errors_free(&e);
  }
  printf("square f=0.7: core %.4f -> %.4f with the layer; never in a wedge %.4f -> %.4f\n",
         geo_core[0], geo_core[1], never[0], never[1]);
  CHECK(geo_core[1] < 0.8 * geo_core[0], "boundary layer shrinks the geometric core");
  CHECK(never[1] < 0.8 * never[0], "boundary layer shrinks the unmixed core");
  CHECK(fabs(never[1] - geo_core[1]) < 0.02, "unmixed core %.4f near the offset core %.4f",
        never[1], geo_core[1]);
  printf("%s: %d failure(s)\n", __FILE__, check_failures);
  return check_failures ? 1 : 0;
}
