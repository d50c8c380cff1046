/* Non-convex containers (issue 10): the shared outlines (any simple polygon,
 * baffles, bent star) and their refusals by JSON pointer; the non-convex
 * avalanche kernel's invariants (mass conserved exactly, interface counters
 * exact, voids only where the rule puts them); and the paper's baffle claims
 * that the rule reproduces (README "Non-convex containers"), at mass fraction
 * 0.6 (just above core onset), 40 revolutions, delta 8 +- 2 deg, seed 1. */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "geo_test.h"
#include "geometric/geo.h"
#include "tumbler/geometry.h"

/* The pointer of the first error of a refused scene ("" if accepted). */
static const char *refusal(const char *text, char *buf, size_t cap) {
  cJSON *sc = cJSON_Parse(text);
  tm_limits lim = tm_limits_default();
  tm_errors e = {0};
  buf[0] = 0;
  if (tm_scene_check(sc, &lim, NULL, &e) != TM_OK && e.count > 0)
    snprintf(buf, cap, "%s", e.items[0].pointer);
  tm_errors_free(&e);
  cJSON_Delete(sc);
  return buf;
}

static void test_outlines(void) {
  char buf[128];
  /* an L: simple, non-convex; its area by the shoelace formula is 3 */
  tm_vec2 L[6] = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  tm_shape s;
  CHECK(tm_polygon_check_simple(L, 6, NULL) == -1, "L-shape is simple");
  CHECK(tm_polygon_check(L, 6, NULL) == 3, "L-shape is not convex at vertex 3");
  CHECK(tm_shape_outline_polygon(&s, L, 6) && s.nonconvex, "L-shape builds, non-convex");
  CLOSE(s.area, 3.0, 1e-12, "L-shape area");
  CHECK(tm_shape_contains(&s, (tm_vec2){-0.3, -0.3}) &&
            !tm_shape_contains(&s, (tm_vec2){0.5, 0.5}),
        "L-shape contains its body, not its notch (centroid (5/6, 5/6) subtracted)");
  /* half of the L below its centroid line y = 5/6 (resting frame): bottom
   * strip 2 x 5/6 */
  CLOSE(tm_shape_area_below(&s, M_PI / 2, 0.0), 2 * 5.0 / 6.0, 1e-12, "L cut at centroid");
  /* a convex list gives exactly tm_shape_polygon's shape */
  tm_vec2 sq[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  tm_shape a, b;
  CHECK(tm_shape_outline_polygon(&a, sq, 4) && tm_shape_polygon(&b, sq, 4) &&
            memcmp(&a, &b, sizeof a) == 0 && !a.nonconvex,
        "convex list: same shape as tm_shape_polygon");
  /* refusals name the field */
  CHECK(strcmp(refusal("{\"engine\":\"geometric\",\"container\":{\"shape\":\"polygon\","
                       "\"vertices\":[[0,0],[1,1],[1,0],[0,1]]}}",
                       buf, sizeof buf),
               "/container/vertices/2") == 0,
        "bow-tie refused at its crossing vertex (got '%s')", buf);
  CHECK(strcmp(refusal("{\"engine\":\"geometric\",\"container\":{\"shape\":\"polygon\","
                       "\"vertices\":[[0,0],[2,0],[2,1],[1,1],[1,2],[0,2]]}}",
                       buf, sizeof buf),
               "") == 0,
        "L-shaped container accepted (got '%s')", buf);
  CHECK(strcmp(refusal("{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\","
                       "\"baffles\":{\"count\":2,\"width\":0.3,\"angles\":[0,5]}}}",
                       buf, sizeof buf),
               "/container/baffles/angles/1") == 0,
        "overlapping baffles refused naming the second (got '%s')", buf);
  CHECK(strcmp(refusal("{\"engine\":\"geometric\",\"container\":{\"shape\":\"bent_star\","
                       "\"arms\":8,\"inner_radius\":0.09,\"bend\":170}}",
                       buf, sizeof buf),
               "/container/bend") == 0,
        "self-intersecting bent star refused at bend (got '%s')", buf);
  CHECK(strcmp(refusal("{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\","
                       "\"baffles\":{\"count\":3}},\"boundary_layer\":{\"depth\":6,"
                       "\"particle_diameter\":0.001}}",
                       buf, sizeof buf),
               "/boundary_layer/depth") == 0,
        "boundary layer refused in a non-convex container (got '%s')", buf);
  /* the dem engine reads the same outlines (a baffled slab, a bent star) */
  CHECK(strcmp(refusal("{\"engine\":\"dem\",\"species\":[{\"name\":\"a\",\"radius\":0.001,"
                       "\"density\":2500,\"youngs_modulus\":1e7,\"restitution\":0.5,"
                       "\"friction\":0.5,\"mass_fraction\":1}],\"container\":{\"shape\":\"slab\","
                       "\"radius\":0.02,\"baffles\":{\"count\":3,\"depth\":0.25,\"width\":0.2}},"
                       "\"fill\":{\"mass_fraction\":0.6},\"rotation\":{\"rpm\":20,"
                       "\"revolutions\":1}}",
                       buf, sizeof buf),
               "") == 0,
        "dem: baffled slab accepted (got '%s')", buf);
  CHECK(strcmp(refusal("{\"engine\":\"dem\",\"species\":[{\"name\":\"a\",\"radius\":0.001,"
                       "\"density\":2500,\"youngs_modulus\":1e7,\"restitution\":0.5,"
                       "\"friction\":0.5,\"mass_fraction\":1}],\"container\":{\"shape\":"
                       "\"bent_star\",\"radius\":0.02,\"arms\":8,\"inner_radius\":0.018,"
                       "\"bend\":170,\"length\":0.008},\"fill\":{\"mass_fraction\":0.6},"
                       "\"rotation\":{\"rpm\":20,\"revolutions\":1}}",
                       buf, sizeof buf),
               "/container/bend") == 0,
        "dem: self-intersecting bent star refused at bend (got '%s')", buf);
  /* outward baffles add count x width x depth to the (192-gon) circle, plus
   * the thin circular segments the slots cut off (< 1e-3 of the area here) */
  tm_baffles bf = {.count = 3, .depth = 0.025, .width = 0.02};
  tm_vec2 v[TM_POLY_MAX];
  int n = tm_baffle_outline(0, 0.1, &bf, v, TM_POLY_MAX, NULL, NULL);
  tm_shape circ, baf;
  tm_shape_circle(&circ, 0.1);
  CHECK(n > 0 && tm_shape_outline_polygon(&baf, v, n) && baf.nonconvex, "baffled circle");
  double slots = 3 * 0.02 * 0.025;
  CLOSE(baf.area / (circ.area + slots), 1.0, 1.5e-3, "baffled circle area");
  bf.inward = true;
  n = tm_baffle_outline(0, 0.1, &bf, v, TM_POLY_MAX, NULL, NULL);
  CHECK(n > 0 && tm_shape_outline_polygon(&baf, v, n), "inward baffles");
  CLOSE(baf.area / (circ.area - slots), 1.0, 1.5e-3, "inward baffled circle area");
  /* the bent star is chiral: bend +b is the mirror image of bend -b */
  tm_vec2 p[TM_POLY_MAX], q[TM_POLY_MAX];
  int np = tm_bent_star_outline(5, 0.1, 0.06, 30, p, TM_POLY_MAX, NULL);
  int nq = tm_bent_star_outline(5, 0.1, 0.06, -30, q, TM_POLY_MAX, NULL);
  CHECK(np == nq && np > 0, "bent stars build");
  double ap = tm_polygon_area(p, np, NULL), aq = tm_polygon_area(q, nq, NULL);
  CLOSE(ap / aq, 1.0, 1e-12, "mirror stars have equal areas");
}

/* The kernel: 300 avalanches in a baffled circle keep exactly M cells, the
 * incremental interface counters equal a full recount, and every void cell
 * lies in a baffle pocket or under the bed (never above the level). */
static void test_kernel(void) {
  tm_baffles bf = {.count = 3, .depth = 0.025, .width = 0.02};
  tm_vec2 v[TM_POLY_MAX];
  int n = tm_baffle_outline(0, 0.1, &bf, v, TM_POLY_MAX, NULL, NULL);
  geo_config cfg;
  memset(&cfg, 0, sizeof cfg);
  CHECK(tm_shape_outline_polygon(&cfg.shape, v, n), "shape");
  cfg.mass_fraction = 0.6;
  cfg.layout = GEO_LAYOUT_SIDE;
  geo_grid g;
  tm_errors e = {0};
  CHECK(geo_grid_build(&g, &cfg.shape, 120) == TM_OK && g.nc, "non-convex grid");
  CHECK(geo_grid_fill(&g, &cfg, &e) == TM_OK, "fill");
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_taus2);
  gsl_rng_set(rng, 7);
  double area = (double)g.occupied / (double)g.inside * cfg.shape.area;
  long bad_mass = 0, bad_pairs = 0, max_voids = 0, inner_voids = 0;
  double phi = M_PI / 2;
  for (int k = 0; k < 300; k++) {
    phi += (8 + gsl_ran_flat(rng, -2, 2)) * M_PI / 180;
    double c = tm_shape_cut_for_area(&cfg.shape, phi, area);
    if (geo_nc_avalanche(&g, phi, c, rng) != TM_OK) {
      CHECK(0, "avalanche %d failed", k);
      break;
    }
    long occ = 0, one = 0, voids = 0;
    for (long i = 0; i < (long)g.nx * g.ny; i++) {
      occ += g.cell[i] >= 0;
      one += g.cell[i] == 1;
      voids += g.cell[i] == GEO_VOID;
      /* a void lies in a pocket (beyond the circle, 2 cells for its
       * staircase): before dents settled, a collapse's dent under a grain's
       * corner sealed next to the core (~2600 cells in 40 revolutions of 4
       * pockets turned by 45 deg) */
      if (g.cell[i] == GEO_VOID) {
        double x = g.x0 + (double)(i % g.nx) * g.h, y = g.y0 + (double)(i / g.nx) * g.h;
        inner_voids += hypot(x, y) < 0.1 - 2 * g.h;
      }
    }
    bad_mass += occ != g.occupied || one != g.count1 || voids != g.void_cells;
    long p2, u2;
    geo_grid_count(&g, &p2, &u2);
    bad_pairs += p2 != g.pairs || u2 != g.unlike;
    max_voids = voids > max_voids ? voids : max_voids;
  }
  CHECK(bad_mass == 0, "mass (and species, voids) conserved exactly: %ld bad steps", bad_mass);
  CHECK(bad_pairs == 0, "interface counters exact: %ld bad steps", bad_pairs);
  CHECK(inner_voids == 0, "voids only in the pockets: %ld void cells inside the circle",
        inner_voids);
  CHECK(g.voids_formed > 0 && g.arches_collapsed > 0,
        "voids form and arches collapse in 3 outward baffles (%ld cells sealed, %ld collapses)",
        g.voids_formed, g.arches_collapsed);
  /* a pocket 0.25 R deep and 0.2 R wide holds ~1.3 % of the container; three
   * of them bound the void area */
  CHECK(max_voids <= 3 * 0.02 * 0.025 / cfg.shape.area * g.inside + 8,
        "voids stay within the pockets' size (%ld cells)", max_voids);
  gsl_rng_free(rng);
  geo_grid_free(&g);
  tm_errors_free(&e);
}

/* The share of the bed never in an avalanche at revolutions 2 and 40, and
 * the arches that collapsed. */
static void core_series(const char *container, const char *dir, double *c2, double *c40,
                        double *collapses) {
  char text[1024];
  snprintf(text, sizeof text,
           "{\"engine\":\"geometric\",\"container\":%s,\"fill\":{\"mass_fraction\":0.6},"
           "\"rotation\":{\"revolutions\":40,\"direction\":\"%s\"},"
           "\"material\":{\"delta\":8,\"delta_spread\":2},\"resolution\":{\"cells\":160},"
           "\"outputs\":[\"core\",\"voids\"],\"seed\":1}",
           container, dir);
  tm_result r;
  tm_errors e = {0};
  *c2 = *c40 = *collapses = NAN;
  if (geo_run_text(text, 1, &r, &e) != TM_OK) {
    geo_print_errors(&e);
    CHECK(0, "run %s", container);
  } else {
    *c2 = geo_num(&r, "/series/core/points/2/1");
    *c40 = geo_num(&r, "/series/core/points/40/1");
    *collapses = geo_num(&r, "/summary/voids/arches_collapsed");
    CLOSE(geo_num(&r, "/summary/core_bed_fraction"), *c40, 0, "summary is the last point");
  }
  tm_result_free(&r);
  tm_errors_free(&e);
}

#define CIRCLE "{\"shape\":\"circle\",\"radius\":0.1"

/* What the rule reproduces of the paper's claims (README "Non-convex
 * containers"). The plain circle's core never changes after the first
 * revolution (convex: exact), so every change in a baffled container is the
 * baffles' doing. Measured values are seeds 1, 2, 3 at 160 cells and seed 1
 * at 320 (bench_geo_nonconvex, NC_SEED); each threshold lies half-way
 * between them and "no effect" (ratio 1), so a rule that loses the effect
 * fails. Only claim 5 holds on both grids. Claims 1-4 are not asserted: at
 * 160 cells 3 and 5 outward and 3 non-uniform erode more than 4 outward
 * (core at 40 revolutions over 4 outward's: 0.82-0.83, 0.53-0.56,
 * 0.82-0.84), but at 320 cells 3 outward and 3 non-uniform erode less than
 * 4 outward (1.10, 1.13); 6 outward and 4 outward turned by 45 deg erode like
 * odd counts, inward plates erode (core at 40 over core at 2: 0.85-0.93),
 * and no case erodes steadily: erosion stops after 10-20 revolutions
 * (tests/bench/README.md). */
static void test_claims(void) {
  double p2, p40, pc, c2, c40, cc;
  core_series(CIRCLE "}", "cw", &p2, &p40, &pc);
  CHECK(p2 > 0.03 && p40 == p2 && pc == 0, "circle: core intact (%.4f -> %.4f)", p2, p40);
  /* voids form and collapse in outward pockets (3 outward: 545 collapses) */
  core_series(CIRCLE ",\"baffles\":{\"count\":3,\"depth\":0.25,\"width\":0.2}}", "cw", &c2,
              &c40, &cc);
  CHECK(cc > 100 && c40 < p40, "3 outward: arches collapse (%.0f), core %.4f < circle %.4f", cc,
        c40, p40);
  /* claim 5: the bent star erodes its core in one sense only. Core at 40
   * revolutions cw over ccw 0.32, 0.33, 0.32 (320 cells: 0.40); collapses cw
   * 6885, 6992, 6910 (320 cells: 10957) against none ccw, whose core holds
   * (40 over 2: 0.997, 0.997, 1.000; 320 cells: 0.992): the
   * arms open downslope one way, so the flow passes over them and leaves
   * voids, and open upslope the other way, where it fills them. */
  const char *star = "{\"shape\":\"bent_star\",\"radius\":0.1,\"arms\":5,\"inner_radius\":0.06,"
                     "\"bend\":30}";
  double s2, s40, sc;
  core_series(star, "cw", &c2, &c40, &cc);
  core_series(star, "ccw", &s2, &s40, &sc);
  CHECK(c40 < 0.66 * s40, "bent star: cw erodes (%.4f -> %.4f), ccw less (%.4f -> %.4f)", c2, c40,
        s2, s40);
  CHECK(s40 > 0.98 * s2, "bent star ccw: core holds (%.4f -> %.4f)", s2, s40);
  CHECK(cc > 100 * sc + 100, "bent star: arches collapse cw %.0f, ccw %.0f", cc, sc);
}

int main(void) {
  gsl_set_error_handler_off();
  test_outlines();
  test_kernel();
  test_claims();
  if (g_failures) printf("%d check(s) failed\n", g_failures);
  else printf("ok\n");
  return g_failures ? 1 : 0;
}
