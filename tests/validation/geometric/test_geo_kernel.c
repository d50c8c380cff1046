/* The wedge-exchange kernel (engine/geometric/grid.c) on its own: species
 * counts and the occupied count unchanged over 1,000 avalanches with random
 * steps, the incrementally kept interface counters equal to a full recount
 * after every avalanche, the occupied set always the M lowest cells along the
 * current normal (rank invariant), and a random species field scoring 1.00
 * +/- 0.02 on the interface measure. The grid-free inside-cell count used by
 * validate equals the built grid's for five shapes at 4 to 300 cells and for
 * 400 random convex polygons at 4 to 64 cells. */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_rng.h>

#include "geo_test.h"
#include "geometric/geo.h"

static void counts(const geo_grid *g, long *occ, long *one) {
  *occ = *one = 0;
  for (long k = 0; k < (long)g->nx * g->ny; k++) {
    if (g->cell[k] >= 0) (*occ)++;
    if (g->cell[k] == 1) (*one)++;
  }
}

/* Every occupied cell ranks at or below every free one along (co, so). */
static int rank_ok(const geo_grid *g) {
  double omax = -INFINITY, fmin_ = INFINITY;
  int32_t oi = -1, fi = -1;
  for (int j = 0; j < g->ny; j++)
    for (int i = 0; i < g->nx; i++) {
      int32_t id = j * g->nx + i;
      int8_t s = g->cell[id];
      if (s == GEO_WALL) continue;
      double k = g->co * i + g->so * j;
      if (s >= 0 && (k > omax || (k == omax && id > oi))) omax = k, oi = id;
      if (s == GEO_FREE && (k < fmin_ || (k == fmin_ && id < fi))) fmin_ = k, fi = id;
    }
  if (fi < 0) return 1;
  return omax < fmin_ || (omax == fmin_ && oi < fi);
}

static void run_shape(const char *name, const tm_shape *s, double level, double bl,
                      int cells) {
  geo_config cfg;
  memset(&cfg, 0, sizeof cfg);
  cfg.shape = *s;
  cfg.level = level;
  cfg.mass_fraction = tm_fill_mass_fraction(s, level);
  cfg.cells = cells;
  cfg.layout = GEO_LAYOUT_SIDE;
  geo_grid g;
  tm_errors e = {0};
  CHECK(geo_grid_build(&g, s, cells) == TM_OK, "%s: grid", name);
  CHECK(geo_grid_fill(&g, &cfg, &e) == TM_OK, "%s: fill", name);
  long occ0, one0;
  counts(&g, &occ0, &one0);
  CHECK(occ0 == g.occupied, "%s: occupied count %ld vs M %ld", name, occ0, g.occupied);
  CHECK(rank_ok(&g), "%s: initial set is the M lowest", name);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 7);
  double area = (double)g.occupied / (double)g.inside * s->area;
  int bad_count = 0, bad_iface = 0, bad_rank = 0;
  double phi = g.phi;
  for (int a = 0; a < 1000; a++) {
    /* steps from 0.1 to 45 degrees, both senses */
    double d = (0.1 + 44.9 * gsl_rng_uniform(rng)) * M_PI / 180;
    phi += (a % 7 == 3 ? -1 : 1) * d;
    double c = tm_shape_cut_for_area(s, phi, area);
    if (geo_grid_avalanche(&g, phi, bl, c, rng) != TM_OK) {
      CHECK(0, "%s: avalanche failed", name);
      break;
    }
    long occ, one, p, u;
    counts(&g, &occ, &one);
    if (occ != occ0 || one != one0) bad_count++;
    geo_grid_count(&g, &p, &u);
    if (p != g.pairs || u != g.unlike) bad_iface++;
    if (a % 50 == 0 && !rank_ok(&g)) bad_rank++;
  }
  CHECK(bad_count == 0, "%s: species/occupied counts changed in %d of 1000 avalanches",
        name, bad_count);
  CHECK(bad_iface == 0, "%s: incremental interface differs from a recount %d times", name,
        bad_iface);
  CHECK(bad_rank == 0, "%s: rank invariant broken %d times", name, bad_rank);
  /* After 1000 random avalanches (no core at this fill) the bed is mixed. */
  if (level < 0.45 && bl == 0)
    CLOSE(geo_grid_interface(&g), 1.0, 0.05, "mixed bed interface");
  printf("%s f=%.2f bl=%.1f: M=%ld, interface %.4f, cells moved %.0f\n", name, level, bl,
         g.occupied, geo_grid_interface(&g), g.wedge_cells);
  gsl_rng_free(rng);
  geo_grid_free(&g);
  tm_errors_free(&e);
}

int main(void) {
  gsl_set_error_handler_off();
  tm_shape c, tri, hex, poly;
  tm_shape_circle(&c, 0.1);
  tm_shape_regular(&tri, 3, 0.1);
  tm_shape_regular(&hex, 6, 0.1);
  tm_vec2 v[5] = {{0, 0}, {0.2, 0}, {0.25, 0.1}, {0.1, 0.18}, {-0.05, 0.08}};
  CHECK(tm_shape_polygon(&poly, v, 5), "irregular pentagon");
  /* validate's grid-free count of the inside cells (one chord per row) must
   * equal what building the grid counts, at every size from 4 cells up */
  {
    tm_shape sq;
    tm_shape_regular(&sq, 4, 0.1);
    const tm_shape *all[] = {&c, &tri, &sq, &hex, &poly};
    int wrong = 0, tried = 0;
    for (int k = 0; k < 5; k++)
      for (int cells = 4; cells <= 300; cells += (cells < 40 ? 1 : 37)) {
        geo_grid g;
        geo_grid_build(&g, all[k], cells);
        long direct = geo_grid_inside(all[k], cells);
        tried++;
        if (direct != g.inside) {
          if (wrong++ < 5)
            printf("shape %d, %d cells: chord count %ld, grid %ld\n", k, cells, direct, g.inside);
        }
        geo_grid_free(&g);
      }
    /* random convex polygons (points at sorted angles on random ellipses) and
     * grid-aligned corners, where a row's chord can be narrower than a
     * column (the case a review found: the triangle (0,0),(1,0),(0,1)) */
    gsl_rng *pr = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(pr, 5);
    for (int k = 0; k < 400; k++) {
      tm_vec2 pv[8];
      int nv = 3 + (int)gsl_rng_uniform_int(pr, 6);
      if (k == 0) {
        nv = 3;
        pv[0] = (tm_vec2){0, 0}, pv[1] = (tm_vec2){1, 0}, pv[2] = (tm_vec2){0, 1};
      } else {
        double ang[8], ax = 0.2 + gsl_rng_uniform(pr), ay = 0.2 + gsl_rng_uniform(pr);
        for (int q = 0; q < nv; q++) ang[q] = 2 * M_PI * gsl_rng_uniform(pr);
        for (int a = 1; a < nv; a++) /* insertion sort: counter-clockwise */
          for (int b = a; b > 0 && ang[b] < ang[b - 1]; b--) {
            double t = ang[b];
            ang[b] = ang[b - 1], ang[b - 1] = t;
          }
        for (int q = 0; q < nv; q++) pv[q] = (tm_vec2){ax * cos(ang[q]), ay * sin(ang[q])};
      }
      tm_shape ps;
      if (tm_polygon_check(pv, nv, NULL) >= 0 || !tm_shape_polygon(&ps, pv, nv)) continue;
      for (int cells = 4; cells <= 64; cells += 3) {
        geo_grid g;
        if (geo_grid_build(&g, &ps, cells) != TM_OK) {
          geo_grid_free(&g);
          continue;
        }
        long direct = geo_grid_inside(&ps, cells);
        tried++;
        if (direct != g.inside && wrong++ < 5)
          printf("random polygon %d, %d cells: chord count %ld, grid %ld\n", k, cells, direct,
                 g.inside);
        geo_grid_free(&g);
      }
    }
    gsl_rng_free(pr);
    CHECK(wrong == 0, "chord count differs from the grid in %d of %d cases", wrong, tried);
    printf("inside-cell count without the grid: %d cases, %d differ\n", tried, wrong);
  }
  run_shape("circle", &c, 0.3, 0, 96);
  run_shape("circle", &c, 0.8, 0, 96);
  run_shape("triangle", &tri, 0.15, 0, 96);
  run_shape("hexagon", &hex, 0.6, 3.0, 96);
  run_shape("polygon", &poly, 0.4, 0, 80);

  /* Layouts: top_bottom puts half the bed (by count) at the bottom; region
   * marks exactly the cells whose centres lie in the polygon. */
  for (int lay = 1; lay <= 2; lay++) {
    geo_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.shape = c;
    cfg.mass_fraction = 0.5;
    cfg.level = 0.5;
    cfg.cells = 100;
    cfg.layout = lay;
    tm_vec2 reg[4] = {{-0.05, -0.1}, {0.05, -0.1}, {0.05, -0.02}, {-0.05, -0.02}};
    memcpy(cfg.region, reg, sizeof reg);
    cfg.n_region = 4;
    geo_grid g;
    tm_errors e = {0};
    geo_grid_build(&g, &c, 100);
    CHECK(geo_grid_fill(&g, &cfg, &e) == TM_OK, "layout %d fill", lay);
    long want = 0, lowest_blue_row = g.ny, highest_blue_row = -1, top_red_row = -1;
    for (int j = 0; j < g.ny; j++)
      for (int i = 0; i < g.nx; i++) {
        int8_t st = g.cell[j * g.nx + i];
        if (st < 0) continue;
        tm_vec2 p = {g.x0 + i * g.h, g.y0 + j * g.h};
        if (lay == 2) want += geo_point_in_polygon(reg, 4, p);
        if (st == 1) {
          if (j < lowest_blue_row) lowest_blue_row = j;
          if (j > highest_blue_row) highest_blue_row = j;
        } else if (j > top_red_row) {
          top_red_row = j;
        }
      }
    if (lay == 1) {
      CHECK(g.count1 == g.occupied / 2, "top_bottom: half blue (%ld of %ld)", g.count1, g.occupied);
      CHECK(highest_blue_row <= top_red_row, "top_bottom: blue below red");
    } else {
      CHECK(g.count1 == want && want > 0, "region: %ld blue cells, %ld centres inside", g.count1, want);
    }
    geo_grid_free(&g);
    tm_errors_free(&e);
  }

  /* A random field scores 1.00 +/- 0.02: fill a circle, then give every
   * occupied cell a random species (p = 1/2 and p = 0.2). */
  for (int t = 0; t < 2; t++) {
    double p1 = t == 0 ? 0.5 : 0.2;
    geo_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.shape = c;
    cfg.mass_fraction = 0.6;
    cfg.cells = 400;
    geo_grid g;
    tm_errors e = {0};
    geo_grid_build(&g, &c, 400);
    geo_grid_fill(&g, &cfg, &e);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 11 + t);
    long one = 0;
    for (long k = 0; k < (long)g.nx * g.ny; k++)
      if (g.cell[k] >= 0) {
        g.cell[k] = gsl_rng_uniform(rng) < p1;
        one += g.cell[k];
      }
    g.count1 = one;
    geo_grid_count(&g, &g.pairs, &g.unlike);
    char w[64];
    snprintf(w, sizeof w, "random field interface (p=%.1f)", p1);
    CLOSE(geo_grid_interface(&g), 1.0, 0.02, w);
    printf("random field p=%.1f: interface %.4f over %ld pairs\n", p1,
           geo_grid_interface(&g), g.pairs);
    gsl_rng_free(rng);
    geo_grid_free(&g);
    tm_errors_free(&e);
  }
  printf("%s: %d failure(s)\n", __FILE__, check_failures);
  return check_failures ? 1 : 0;
}
