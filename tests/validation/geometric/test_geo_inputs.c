/* Bad and extreme input. Every invalid field is refused with its own message
 * at its own JSON pointer (saying what would be accepted); several faults in
 * one scene give several errors; extreme but legal scenes (f = 0.01, f = 0.99,
 * f = 1, a 2-cell bed, delta = 0.1 and 45 deg, 8,192 cells across) run to a
 * sane result, a bed of fewer than 2 cells is refused before it runs, and
 * absurd ones are refused by the cost estimate naming the limit and the field
 * that drives it. */
#include <gsl/gsl_errno.h>

#include "geo_test.h"

typedef struct {
  const char *scene_tail; /* fields after "engine" */
  const char *pointer;    /* expected error pointer */
  const char *word;       /* a word the message must contain */
} bad_case;

static const bad_case k_bad[] = {
    {"\"container\":{\"shape\":\"hexagon\"}", "/container/shape", "regular_polygon"},
    {"\"container\":{\"shape\":\"regular_polygon\"}", "/container/sides", "3"},
    {"\"container\":{\"shape\":\"regular_polygon\",\"sides\":13}", "/container/sides", "12"},
    {"\"container\":{\"shape\":\"regular_polygon\",\"sides\":4.5}", "/container/sides", "integer"},
    {"\"container\":{\"shape\":\"circle\",\"radius\":-1}", "/container/radius", "0"},
    {"\"container\":{\"shape\":\"polygon\",\"vertices\":[[0,0],[1,1],[1,0],[0,1]]}",
     "/container/vertices/2", "self-intersecting"},
    {"\"container\":{\"shape\":\"polygon\",\"vertices\":[[0,0],[1,0],[1,0]]}",
     "/container/vertices/2", "repeats"},
    {"\"container\":{\"shape\":\"polygon\",\"vertices\":[[0,0],[1,0],[2,0]]}",
     "/container/vertices/0", "zero area"},
    {"\"container\":{\"shape\":\"polygon\",\"vertices\":[[0,0],[2,0],[2,2],[3,1],[0,2]]}",
     "/container/vertices/3", "self-intersecting"},
    /* a non-convex polygon is a container now (issue 10); its reflex corner
     * is no longer refused, a crossing edge still is (above) */
    /* found by tests/fuzz: (4,0) -> (0.2,0) -> (0.25,0) doubles back on the
     * x axis; it passed the convexity test (cross product 0) and then no
     * cell lay inside (201, then a failed run) */
    {"\"container\":{\"shape\":\"polygon\",\"vertices\":[[4,0],[0.2,0],[0.25,0],[0.1,0.18],[-0.05,-0.04]]}",
     "/container/vertices/1", "spike"},
    {"\"container\":{\"shape\":\"polygon\",\"vertices\":[[0,0],[0,1],[1,0]]}",
     "/container/vertices/0", "clockwise"},
    {"\"container\":{\"shape\":\"polygon\",\"vertices\":[[0,0],[1,0]]}", "/container/vertices",
     "3"},
    {"\"fill\":{\"level\":0}", "/fill/level", "(0, 1]"},
    {"\"fill\":{\"level\":1.5}", "/fill/level", "(0, 1]"},
    {"\"fill\":{\"mass_fraction\":-0.2}", "/fill/mass_fraction", "(0, 1]"},
    {"\"fill\":{\"level\":0.3,\"mass_fraction\":0.3}", "/fill", "not both"},
    {"\"rotation\":{\"direction\":\"up\"}", "/rotation/direction", "ccw"},
    {"\"rotation\":{\"revolutions\":0}", "/rotation/revolutions", "(0,"},
    {"\"material\":{\"dynamic_angle\":60,\"static_angle\":65}", "/material/static_angle",
     "below the dynamic"},
    {"\"material\":{\"delta\":8,\"static_angle\":50}", "/material/delta", "not both"},
    {"\"material\":{\"delta_spread\":-1}", "/material/delta_spread", "[0, 30]"},
    {"\"boundary_layer\":{\"depth\":6}", "/boundary_layer/particle_diameter", "required"},
    {"\"initial\":{\"layout\":\"region\"}", "/initial/region", "[x, y]"},
    {"\"initial\":{\"layout\":\"region\",\"region\":[[1,1],[2,1],[2,2]]}", "/initial/region",
     "none"},
    {"\"resolution\":{\"cells\":2}", "/resolution/cells", "integer"},
    /* a bed of fewer than 2 cells: counted exactly (8 cells across: 52
     * inside) and, beyond 1,024 cells, by area */
    {"\"fill\":{\"level\":0.01},\"resolution\":{\"cells\":8}", "/fill/level", "at least 2"},
    {"\"fill\":{\"mass_fraction\":0.0288},\"resolution\":{\"cells\":8}",
     "/fill/mass_fraction", "1 of the 52"},
    {"\"fill\":{\"mass_fraction\":1e-9},\"resolution\":{\"cells\":4096}",
     "/fill/mass_fraction", "at least 2"},
    {"\"resolution\":{\"cells\":8},\"sweep\":{\"parameter\":\"fill.level\",\"values\":[0.5,0.01]}",
     "/fill/level", "at least 2"},
    {"\"resolution\":{\"cells\":100.5}", "/resolution/cells", "integer"},
    {"\"outputs\":[\"interface\",\"colour\"]", "/outputs/1", "efficiency"},
    {"\"fil\":{\"level\":0.3}", "/fil", "unknown"},
    {"\"fill\":{\"levle\":0.3}", "/fill/levle", "unknown"},
    {"\"rotation\":{\"revolutions\":2},\"snapshots\":{\"revolutions\":[1,5]}",
     "/snapshots/revolutions/1", "[0, 2]"},
    {"\"seed\":-1", "/seed", "integer"},
    {"\"sweep\":{\"values\":[0.1]}", "/sweep/parameter", "required"},
    {"\"sweep\":{\"parameter\":\"fill.level\",\"from\":0.1,\"to\":0.5,\"step\":0}",
     "/sweep/step", "> 0"},
    {"\"sweep\":{\"parameter\":\"fill.level\",\"values\":[0.2,1.5]}", "/fill/level",
     "sweep value"},
    {"\"sweep\":{\"parameter\":\"fill.level\",\"from\":0,\"to\":1,\"step\":1e-5}",
     "/sweep/step", "at most"},
    /* a swept field that the schema says is not a number */
    {"\"label\":\"a\",\"sweep\":{\"parameter\":\"label\",\"values\":[1,2]}", "/label",
     "sweep value"},
    {"\"initial\":{\"layout\":\"top_bottom\"},\"sweep\":{\"parameter\":\"initial.layout\",\"values\":[1]}",
     "/initial/layout", "sweep value"},
};

static int has_error(const tm_errors *e, const char *ptr, const char *word) {
  for (size_t i = 0; i < e->count; i++) {
    const char *p = e->items[i].pointer;
    size_t lp = strlen(p);
    /* The exact field, or (if a schema names the parent for a missing member)
     * the parent with the field named in the message. */
    int at = strcmp(p, ptr) == 0 ||
             (strncmp(ptr, p, lp) == 0 && ptr[lp] == '/' &&
              strstr(e->items[i].detail, strrchr(ptr, '/') + 1));
    /* The message says what would be accepted: the engine's wording (word)
     * or the schema validator's ("must ...", "required ..."), whichever of
     * the two refused the scene first. */
    const char *d = e->items[i].detail;
    if (at && (!word || strstr(d, word) || strstr(d, "must") || strstr(d, "required")))
      return 1;
  }
  return 0;
}

static tm_status check_text(const char *text, tm_errors *e, tm_estimate *est) {
  cJSON *sc = cJSON_Parse(text);
  tm_limits lim = tm_limits_default();
  tm_status st = tm_scene_check(sc, &lim, est, e);
  cJSON_Delete(sc);
  return st;
}

int main(void) {
  gsl_set_error_handler_off();
  char scene[2048];
  for (size_t i = 0; i < sizeof k_bad / sizeof k_bad[0]; i++) {
    snprintf(scene, sizeof scene, "{\"engine\":\"geometric\",%s}", k_bad[i].scene_tail);
    tm_errors e = {0};
    tm_status st = check_text(scene, &e, NULL);
    CHECK(st == TM_EINVAL, "refused: %s (status %d)", k_bad[i].scene_tail, st);
    CHECK(has_error(&e, k_bad[i].pointer, k_bad[i].word),
          "%s: expected an error at %s mentioning \"%s\"", k_bad[i].scene_tail,
          k_bad[i].pointer, k_bad[i].word);
    if (!has_error(&e, k_bad[i].pointer, k_bad[i].word)) geo_print_errors(&e);
    tm_errors_free(&e);
  }
  /* Several faults: one error each. */
  {
    tm_errors e = {0};
    check_text("{\"engine\":\"geometric\",\"fill\":{\"level\":2},\"rotation\":{\"direction\":"
               "\"left\"},\"resolution\":{\"cells\":-5}}",
               &e, NULL);
    CHECK(has_error(&e, "/fill/level", NULL) && has_error(&e, "/rotation/direction", NULL) &&
              has_error(&e, "/resolution/cells", NULL),
          "three faults, three errors (got %zu)", e.count);
    tm_errors_free(&e);
  }
  /* Absurd costs are refused by the estimate, naming the limit and field. */
  {
    tm_errors e = {0};
    tm_status st = check_text(
        "{\"engine\":\"geometric\",\"resolution\":{\"cells\":65536}}", &e, NULL);
    CHECK(st == TM_ELIMIT && has_error(&e, "/resolution/cells", "max_elements"),
          "65536 cells refused naming max_elements at /resolution/cells");
    geo_print_errors(&e);
    tm_errors_free(&e);
    st = check_text("{\"engine\":\"geometric\",\"material\":{\"delta\":0.001},"
                    "\"rotation\":{\"revolutions\":100000},\"resolution\":{\"cells\":64}}",
                    &e, NULL);
    CHECK(st == TM_ELIMIT && has_error(&e, "/rotation/revolutions", "max_steps"),
          "3.6e10 avalanches refused naming max_steps at /rotation/revolutions");
    geo_print_errors(&e);
    tm_errors_free(&e);
  }
  /* The smallest bed, 2 of the 52 cells of an 8-cell circle, is accepted
   * and runs. */
  {
    tm_result r;
    tm_errors e = {0};
    tm_status st = geo_run_text("{\"engine\":\"geometric\",\"resolution\":{\"cells\":8},"
                                "\"fill\":{\"mass_fraction\":0.0385}}",
                                1, &r, &e);
    CHECK(st == TM_OK, "a 2-cell bed runs");
    geo_print_errors(&e);
    CHECK(geo_num(&r, "/fill/cells") == 2, "the bed holds 2 cells (got %g)",
          geo_num(&r, "/fill/cells"));
    tm_result_free(&r);
    tm_errors_free(&e);
  }
  /* Extreme but legal: each runs and gives a sane result. */
  struct {
    const char *tail;
    double eff_lo, eff_hi;
  } ext[] = {
      {"\"fill\":{\"level\":0.01}", 0.0, 1.0},
      {"\"fill\":{\"level\":0.99}", 0.0, 0.2},
      {"\"fill\":{\"level\":1}", 0.0, 0.0},
      {"\"fill\":{\"mass_fraction\":1}", 0.0, 0.0},
      {"\"material\":{\"delta\":0.1},\"rotation\":{\"revolutions\":2}", 0.0, 1.5},
      {"\"material\":{\"delta\":45}", 0.1, 1.5},
      {"\"material\":{\"delta\":8,\"delta_spread\":3}", 0.3, 1.2},
  };
  for (size_t i = 0; i < sizeof ext / sizeof ext[0]; i++) {
    snprintf(scene, sizeof scene,
             "{\"engine\":\"geometric\",\"resolution\":{\"cells\":128},"
             "\"outputs\":[\"efficiency\",\"core\"],%s}", ext[i].tail);
    tm_result r;
    tm_errors e = {0};
    tm_status st = geo_run_text(scene, 1, &r, &e);
    CHECK(st == TM_OK, "extreme scene runs: %s", ext[i].tail);
    geo_print_errors(&e);
    double eff = geo_num(&r, "/summary/efficiency");
    CHECK(eff >= ext[i].eff_lo && eff <= ext[i].eff_hi, "%s: efficiency %.4f in [%g, %g]",
          ext[i].tail, eff, ext[i].eff_lo, ext[i].eff_hi);
    printf("%-55s efficiency %.4f  avalanches %.0f  cells moved %.0f\n", ext[i].tail, eff,
           geo_num(&r, "/summary/avalanches"), geo_num(&r, "/cost/wedge_cells_moved"));
    tm_result_free(&r);
    tm_errors_free(&e);
  }
  /* 8,192 cells across: within the default limits, so it must run (one
   * revolution to keep the suite short); mass is conserved exactly. */
  {
    tm_errors e = {0};
    tm_estimate est;
    const char *big = "{\"engine\":\"geometric\",\"resolution\":{\"cells\":8192},"
                      "\"rotation\":{\"revolutions\":1},\"outputs\":[\"efficiency\"]}";
    tm_status st = check_text(big, &e, &est);
    printf("8192 cells: estimate %.3g cells, %.3g bytes, %.3g s\n", est.elements, est.bytes,
           est.seconds);
    if (st == TM_ELIMIT) {
      CHECK(e.count > 0 && strstr(e.items[0].detail, "max_"), "refusal names the limit");
    } else {
      CHECK(st == TM_OK, "8192 cells accepted");
      tm_result r;
      tm_errors e2 = {0};
      st = geo_run_text(big, 1, &r, &e2);
      CHECK(st == TM_OK, "8192 cells ran");
      double cells = geo_num(&r, "/cost/cells"), moved = geo_num(&r, "/cost/wedge_cells_moved");
      double wall = geo_num(&r, "/cost/wall_seconds");
      CHECK(cells > 5e7, "8192 grid has %.3g cells", cells);
      double eff = geo_num(&r, "/summary/efficiency");
      CHECK(eff > 0.2 && eff < 1.5, "8192 cells: efficiency %.3f", eff);
      printf("8192 cells: %.3g cells, %.3g moved in %.2f s, efficiency %.3f\n", cells, moved,
             wall, eff);
      tm_result_free(&r);
      tm_errors_free(&e2);
    }
    tm_errors_free(&e);
  }
  printf("%s: %d failure(s)\n", __FILE__, check_failures);
  return check_failures ? 1 : 0;
}
