/* engine/geometry.c against closed forms: fill level -> mass fraction for the
 * paper's shapes (circle by the circular-segment formula, square f -> f,
 * triangle 1 - (1 - f)^2, hexagon and pentagon by the trapezoid below the
 * cut), the inverse tm_fill_level to 1e-9, polygon checks naming the vertex at
 * fault, and half-plane clipping areas. */
#include <math.h>

#include "tumbler/geometry.h"
#include "../check.h"

/* Circle of radius R filled to height h = 2Rf: the circular segment
 * A = R^2 acos(1 - h/R) - (R - h) sqrt(2Rh - h^2). */
static double circle_fraction(double f) {
  double R = 1, h = 2 * R * f;
  double a = R * R * acos(1 - h / R) - (R - h) * sqrt(2 * R * h - h * h);
  return a / (M_PI * R * R);
}

/* Regular polygon resting on a side, filled to below its widest chord: the
 * bed is a trapezoid. Bottom edge width w0 = 2R sin(pi/n) at depth
 * y0 = -R cos(pi/n); the next vertices are at angle -pi/2 +- 3pi/n. */
static double trapezoid_fraction(int n, double f) {
  double R = 1;
  double y0 = -R * cos(M_PI / n), w0 = 2 * R * sin(M_PI / n);
  double a1 = -M_PI / 2 + 3 * M_PI / n;
  double y1 = R * sin(a1), w1 = 2 * R * cos(a1);
  double H = (n % 2 ? R : R * cos(M_PI / n)) - y0; /* odd n: a vertex on top */
  double h = f * H;
  double wh = w0 + (w1 - w0) * h / (y1 - y0);
  double area = 0.5 * h * (w0 + wh);
  return area / (0.5 * n * R * R * sin(2 * M_PI / n));
}

static void test_fill_fractions(void) {
  tm_shape circ, tri, sq, pent, hex;
  CHECK(tm_shape_circle(&circ, 1));
  CHECK(tm_shape_regular(&tri, 3, 1));
  CHECK(tm_shape_regular(&sq, 4, 1));
  CHECK(tm_shape_regular(&pent, 5, 1));
  CHECK(tm_shape_regular(&hex, 6, 1));

  /* The numbers quoted in MODEL.md / the paper's Table 1 geometry. */
  CHECK_NEAR(tm_fill_mass_fraction(&circ, 0.25), 0.1955, 5e-5);
  CHECK_NEAR(tm_fill_mass_fraction(&tri, 0.15), 1 - 0.85 * 0.85, 1e-12);
  CHECK_NEAR(tm_fill_mass_fraction(&hex, 0.25), 5.0 / 24.0, 1e-12); /* 0.2083 */
  CHECK_NEAR(tm_fill_mass_fraction(&pent, 0.25), 0.2516, 5e-5);
  CHECK_NEAR(trapezoid_fraction(6, 0.25), 5.0 / 24.0, 1e-14); /* the reference itself */
  CHECK_NEAR(trapezoid_fraction(4, 0.3), 0.3, 1e-14);

  for (int i = 1; i < 20; i++) {
    double f = i / 20.0;
    CHECK_NEAR(tm_fill_mass_fraction(&circ, f), circle_fraction(f), 1e-12);
    CHECK_NEAR(tm_fill_mass_fraction(&sq, f), f, 1e-12);
    CHECK_NEAR(tm_fill_mass_fraction(&tri, f), 1 - (1 - f) * (1 - f), 1e-12);
    /* Hexagon: trapezoid up to the widest chord (f = 1/2), symmetric above. */
    double hx = f <= 0.5 ? trapezoid_fraction(6, f) : 1 - trapezoid_fraction(6, 1 - f);
    CHECK_NEAR(tm_fill_mass_fraction(&hex, f), hx, 1e-12);
    /* Pentagon: trapezoid up to the upper pair of vertices, at height
     * R (cos 36 + sin 18) over R (1 + cos 36): f = 0.618. */
    if (f < 0.6) CHECK_NEAR(tm_fill_mass_fraction(&pent, f), trapezoid_fraction(5, f), 1e-12);
  }
  CHECK_NEAR(tm_fill_mass_fraction(&circ, 1), 1, 1e-12);
  CHECK_NEAR(tm_fill_mass_fraction(&tri, 1), 1, 1e-12);
  CHECK_NEAR(tm_fill_mass_fraction(&hex, 0), 0, 1e-12);

  /* tm_fill_level inverts the map to 1e-9 for every shape, including a
   * polygon given by vertices. */
  tm_vec2 kite[4] = {{0, -1}, {0.6, 0.2}, {0, 0.5}, {-0.4, 0.1}};
  tm_shape k;
  CHECK(tm_shape_polygon(&k, kite, 4));
  const tm_shape *shapes[] = {&circ, &tri, &sq, &pent, &hex, &k};
  for (int s = 0; s < 6; s++)
    for (int i = 1; i < 40; i++) {
      double f = i / 40.0;
      double m = tm_fill_mass_fraction(shapes[s], f);
      CHECK_NEAR(tm_fill_level(shapes[s], m), f, 1e-9);
    }
  /* Monotone. */
  double prev = 0;
  for (int i = 1; i <= 100; i++) {
    double m = tm_fill_mass_fraction(&pent, i / 100.0);
    CHECK(m > prev);
    prev = m;
  }
}

static void test_polygon_check(void) {
  const char *why = NULL;
  tm_vec2 ccw[3] = {{0, 0}, {1, 0}, {0, 1}};
  CHECK(tm_polygon_check(ccw, 3, &why) == -1);
  tm_vec2 cw[4] = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  CHECK(tm_polygon_check(cw, 4, &why) == 0);
  CHECK_HAS(why, "clockwise");
  tm_vec2 rep[4] = {{0, 0}, {1, 0}, {1, 0}, {0, 1}};
  CHECK(tm_polygon_check(rep, 4, &why) == 2);
  CHECK_HAS(why, "repeats the previous vertex");
  tm_vec2 wrap[4] = {{0, 0}, {1, 0}, {0, 1}, {0, 0}}; /* last repeats the first */
  CHECK(tm_polygon_check(wrap, 4, &why) == 0);
  CHECK_HAS(why, "repeats");
  tm_vec2 bowtie[4] = {{0, 0}, {1, 1}, {1, 0}, {0, 1}};
  CHECK(tm_polygon_check(bowtie, 4, &why) >= 0);
  CHECK_HAS(why, "crosses");
  /* An arrow head: the reflex corner is vertex 3, (1, 1). */
  tm_vec2 arrow[5] = {{0, 0}, {2, 0}, {2, 2}, {1, 1}, {0, 2}};
  CHECK(tm_polygon_check(arrow, 5, &why) == 3);
  CHECK_HAS(why, "non-convex");
  tm_vec2 flat[3] = {{0, 0}, {1, 0}, {2, 0}};
  CHECK(tm_polygon_check(flat, 3, &why) == 0);
  CHECK_HAS(why, "zero area");
  CHECK(tm_polygon_check(ccw, 2, &why) >= 0);
  CHECK_HAS(why, "at least 3");
  tm_vec2 nan[3] = {{0, 0}, {NAN, 0}, {0, 1}};
  CHECK(tm_polygon_check(nan, 3, &why) == 1);
  CHECK_HAS(why, "finite");
  tm_shape s;
  CHECK(!tm_shape_polygon(&s, arrow, 5));
  CHECK(!tm_shape_polygon(&s, cw, 4));
  CHECK(!tm_shape_circle(&s, 0));
  CHECK(!tm_shape_circle(&s, NAN));
  CHECK(!tm_shape_regular(&s, 2, 1));

  /* tm_shape_polygon re-centres on the centroid: triangle (0,0),(3,0),(0,3)
   * has its centroid at (1,1) and area 4.5. */
  tm_vec2 t[3] = {{0, 0}, {3, 0}, {0, 3}};
  CHECK(tm_shape_polygon(&s, t, 3));
  tm_vec2 c;
  CHECK_NEAR(tm_polygon_area(s.v, s.n, &c), 4.5, 1e-12);
  CHECK_NEAR(c.x, 0, 1e-12);
  CHECK_NEAR(c.y, 0, 1e-12);
  CHECK_NEAR(s.v[0].x, -1, 1e-12);
  CHECK_NEAR(s.ymin, -1, 1e-12);
  CHECK_NEAR(s.ymax, 2, 1e-12);
  CHECK_NEAR(s.radius, hypot(2, 1), 1e-12);
  CHECK(tm_shape_contains(&s, (tm_vec2){0, 0}));
  CHECK(!tm_shape_contains(&s, (tm_vec2){1.1, 1.1}));
}

static void test_clipping(void) {
  /* Regular polygons: area (n/2) R^2 sin(2 pi/n), flat bottom edge. */
  for (int n = 3; n <= 12; n++) {
    tm_shape s;
    CHECK(tm_shape_regular(&s, n, 0.1));
    CHECK_NEAR(s.area, 0.5 * n * 0.01 * sin(2 * M_PI / n), 1e-15);
    CHECK(s.v[0].y == s.v[1].y && s.v[0].y == s.ymin);
    CHECK_NEAR(s.ymin, -0.1 * cos(M_PI / n), 1e-15);
  }
  /* The square [-1, 1]^2 (circumradius sqrt 2) cut by x + y = sqrt(2) c:
   * the corner triangle beyond has legs 2 - sqrt(2) c. */
  tm_shape sq;
  CHECK(tm_shape_regular(&sq, 4, sqrt(2)));
  CHECK_NEAR(sq.xmin, -1, 1e-15);
  for (int i = 0; i <= 10; i++) {
    double c = sqrt(2) * i / 10.0;
    double cut = 2 - sqrt(2) * c;
    CHECK_NEAR(tm_shape_area_below(&sq, M_PI / 4, c), 4 - 0.5 * cut * cut, 1e-12);
    /* By symmetry the opposite side holds the complement. */
    CHECK_NEAR(tm_shape_area_below(&sq, M_PI / 4 + M_PI, -c), 0.5 * cut * cut, 1e-12);
  }
  CHECK_NEAR(tm_shape_area_below(&sq, 0.3, 10), 4, 1e-12);
  CHECK_NEAR(tm_shape_area_below(&sq, 0.3, -10), 0, 0);
  /* Clip output: a horizontal cut through the middle keeps 4 vertices. */
  tm_vec2 out[TM_POLY_MAX + 1];
  int m = tm_polygon_clip(sq.v, sq.n, (tm_vec2){0, 1}, 0.25, out);
  CHECK(m == 4);
  CHECK_NEAR(tm_polygon_area(out, m, NULL), 2 * 1.25, 1e-12);
  CHECK(tm_polygon_clip(sq.v, sq.n, (tm_vec2){0, 1}, -2, out) == 0);

  /* Circle: the segment formula holds at every orientation. */
  tm_shape circ;
  CHECK(tm_shape_circle(&circ, 0.2));
  double R = 0.2;
  for (int i = -9; i <= 9; i++) {
    double c = R * i / 10.0;
    double below = M_PI * R * R - (R * R * acos(c / R) - c * sqrt(R * R - c * c));
    CHECK_NEAR(tm_shape_area_below(&circ, 0.7 * i, c), below, 1e-15);
  }
  /* cut_for_area inverts area_below (1e-13 relative promised). */
  tm_shape tri;
  CHECK(tm_shape_regular(&tri, 3, 1));
  for (int i = 1; i < 10; i++) {
    double a = tri.area * i / 10.0;
    double phi = 0.37 * i;
    double c = tm_shape_cut_for_area(&tri, phi, a);
    CHECK_NEAR(tm_shape_area_below(&tri, phi, c), a, 1e-12 * tri.area);
    double lo, hi;
    tm_shape_support(&tri, phi, &lo, &hi);
    CHECK(c > lo && c < hi);
  }
  double lo, hi;
  tm_shape_support(&sq, 0, &lo, &hi);
  CHECK_NEAR(lo, -1, 1e-15);
  CHECK_NEAR(hi, 1, 1e-15);
  CHECK_NEAR(tm_shape_cut_for_area(&sq, 0, 0), -1, 1e-15);
  CHECK_NEAR(tm_shape_cut_for_area(&sq, 0, 4), 1, 1e-15);
}

/* The additions of the geometric and drum3d engines: the geometric core and
 * areas inside a convex polygon. */
static void test_core_and_convex(void) {
  tm_shape circ, sq, tri, hex;
  CHECK(tm_shape_circle(&circ, 1));
  CHECK(tm_shape_regular(&sq, 4, sqrt(2))); /* [-1, 1]^2 */
  CHECK(tm_shape_regular(&tri, 3, 1));
  CHECK(tm_shape_regular(&hex, 6, 1));
  /* Circle at level f > 1/2: the core is the disk of radius R (2f - 1)
   * (MODEL.md), shrunk by a boundary layer `offset`. */
  for (int i = 11; i < 20; i++) {
    double f = i / 20.0, m = tm_fill_mass_fraction(&circ, f);
    CHECK_NEAR(tm_shape_core_area(&circ, m, 0, 64, NULL, 0, NULL),
               M_PI * (2 * f - 1) * (2 * f - 1), 1e-9);
    double r = fmax(0, 2 * f - 1 - 0.1);
    CHECK_NEAR(tm_shape_core_area(&circ, m, 0.1, 64, NULL, 0, NULL), M_PI * r * r, 1e-9);
  }
  CHECK(tm_shape_core_area(&circ, 0.5, 0, 64, NULL, 0, NULL) == 0);
  CHECK(tm_shape_core_area(&tri, 0.5, 0, 360, NULL, 0, NULL) == 0);
  /* Core onset (paper Table 1, MODEL.md): mass fraction 1/2 for the
   * centrally symmetric square and hexagon; 5/9 for the triangle, at level
   * 1/3. Polygons are clipped at 720 orientations: ~1e-5 in area. */
  double level;
  CHECK_NEAR(tm_shape_core_onset(&sq, 0, 720, 1e-6, &level), 0.5, 1e-3);
  CHECK_NEAR(level, 0.5, 1e-3);
  CHECK_NEAR(tm_shape_core_onset(&hex, 0, 720, 1e-6, &level), 0.5, 1e-3);
  CHECK_NEAR(tm_shape_core_onset(&tri, 0, 720, 1e-6, &level), 5.0 / 9.0, 1e-3);
  CHECK_NEAR(level, 1.0 / 3.0, 1e-3);
  /* A boundary layer delays the onset. */
  CHECK(tm_shape_core_onset(&tri, 0.02, 720, 1e-6, NULL) > 5.0 / 9.0 + 1e-3);
  /* Square at mass fraction 3/4: the cuts at 0 and 90 degrees alone leave
   * |x|, |y| <= 1/2, so the core is non-empty and at most that square; the
   * returned polygon has the returned area. */
  int np = 0;
  tm_vec2 poly[1024];
  double a = tm_shape_core_area(&sq, 0.75, 0, 720, poly, 1024, &np);
  CHECK(a > 0 && a <= 1.0 + 1e-9);
  CHECK(np >= 3);
  CHECK_NEAR(tm_polygon_area(poly, np, NULL), a, 1e-12);

  /* tm_shape_area_in_convex against closed forms. */
  tm_vec2 big[4] = {{-2, -2}, {2, -2}, {2, 2}, {-2, 2}};
  tm_vec2 small[4] = {{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}};
  tm_vec2 right[4] = {{0, -2}, {2, -2}, {2, 2}, {0, 2}};
  tm_vec2 quad[4] = {{0, 0}, {2, 0}, {2, 2}, {0, 2}};
  CHECK_NEAR(tm_shape_area_in_convex(&circ, big, 4), M_PI, 1e-12);
  CHECK_NEAR(tm_shape_area_in_convex(&circ, small, 4), 1, 1e-12);
  CHECK_NEAR(tm_shape_area_in_convex(&circ, right, 4), M_PI / 2, 1e-12);
  CHECK_NEAR(tm_shape_area_in_convex(&circ, quad, 4), M_PI / 4, 1e-12);
  for (int i = -9; i <= 9; i++) { /* below the chord y = c: the segment formula */
    double c = i / 10.0;
    tm_vec2 below[4] = {{-5, -5}, {5, -5}, {5, c}, {-5, c}};
    double seg = M_PI - (acos(c) - c * sqrt(1 - c * c));
    CHECK_NEAR(tm_shape_area_in_convex(&circ, below, 4), seg, 1e-12);
  }
  tm_vec2 t1[3] = {{0, 0}, {2, 0}, {0, 2}};
  tm_vec2 t2[3] = {{-1, -1}, {1, -1}, {-1, 1}};
  CHECK_NEAR(tm_shape_area_in_convex(&sq, t1, 3), 1, 1e-12);
  CHECK_NEAR(tm_shape_area_in_convex(&sq, t2, 3), 2, 1e-12);
  CHECK_NEAR(tm_shape_area_in_convex(&sq, big, 4), 4, 1e-12);
  tm_vec2 far[3] = {{10, 10}, {11, 10}, {10, 11}};
  CHECK(tm_shape_area_in_convex(&sq, far, 3) == 0);
  CHECK(tm_shape_area_in_convex(&circ, far, 3) == 0);
  CHECK(tm_shape_area_in_convex(&sq, t1, 2) == 0);
  tm_vec2 out[64];
  CHECK(tm_shape_outline(&sq, 0, out) == 4);
  CHECK(tm_shape_outline(&circ, 64, out) == 64);
  CHECK_NEAR(hypot(out[17].x, out[17].y), 1, 1e-15);
  CHECK_NEAR(tm_polygon_area(out, 64, NULL), 32 * sin(2 * M_PI / 64), 1e-12);
}

int main(void) {
  test_fill_fractions();
  test_polygon_check();
  test_clipping();
  test_core_and_convex();
  return check_report("unit_geometry");
}
