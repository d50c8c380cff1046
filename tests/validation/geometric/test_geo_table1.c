/* Paper Table 1 (as MODEL.md states it): fill sweeps 0.05..0.95 (step 0.01)
 * for circle, hexagon, pentagon, square and triangle, all with ONE delta and
 * ONE grid (delta = 60 - 52 = 8 deg, the paper's salt; 256 cells across; 10
 * revolutions; seeds 1..REPS as sweep.replicates, the extrema judged against
 * the replicate standard errors), no per-shape tuning. Checks: optimum fill within
 * +/-0.05 (the parabolic vertex through the best sweep point and its
 * neighbours), core-onset fill within +/-0.03, the number of maxima, a
 * minimum at core onset, the triangle's best efficiency above the circle's,
 * and the best efficiencies within 25 % of the table. The pentagon's third
 * maximum is small (a converged 0.002 bump at f ~ 0.80, tests/bench/README.md
 * "Pentagon maxima"): it needs the fine fill step and 16 seeds to stand 3
 * standard errors clear, and is also checked at 1024 cells. Also: the
 * replicate statistics of the sweep driver (standard errors against single
 * runs, refusals, byte-identical at 1 and 2 threads). */
#include <gsl/gsl_errno.h>

#include "geo_test.h"

typedef struct {
  const char *name, *container;
  double opt_f, max_eff, onset_f;
  int maxima;
} row;

static const row k_table[] = {
    {"circle", "{\"shape\":\"circle\",\"radius\":0.1}", 0.25, 0.72, 0.50, 2},
    {"hexagon", "{\"shape\":\"regular_polygon\",\"sides\":6,\"radius\":0.1}", 0.25, 0.71, 0.50, 2},
    {"pentagon", "{\"shape\":\"regular_polygon\",\"sides\":5,\"radius\":0.1}", 0.25, 0.73, 0.45, 3},
    {"square", "{\"shape\":\"regular_polygon\",\"sides\":4,\"radius\":0.1}", 0.25, 0.73, 0.50, 2},
    {"triangle", "{\"shape\":\"regular_polygon\",\"sides\":3,\"radius\":0.1}", 0.15, 0.88, 0.33, 3},
};

/* Replicates per point and fill step: 16 seeds at steps of 0.01 (7,280 runs,
 * ~150 cpu s) resolve the pentagon's 0.002 third maximum at >= 3 standard
 * errors; coarser steps do not sample it (0.75 -> 0.80 -> 0.85 is monotone). */
#define REPS 16
#define FILL_STEP "0.01"

/* sweep.replicates: refusals name the field; the point summary carries
 * <key>_stderr equal to the sample standard deviation of the separate runs
 * over sqrt(R) (recomputed here from single runs with the same seeds); the
 * result is byte-identical at 1 and 2 threads. */
static void check_replicates(void) {
  const char *bad[] = {"0", "65", "2.5", "\"4\""};
  for (int i = 0; i < 4; i++) {
    char sc[512];
    snprintf(sc, sizeof sc,
             "{\"engine\":\"geometric\",\"resolution\":{\"cells\":32},"
             "\"sweep\":{\"parameter\":\"fill.level\",\"values\":[0.3],\"replicates\":%s}}",
             bad[i]);
    cJSON *j = cJSON_Parse(sc);
    tm_limits lim = tm_limits_default();
    tm_errors e = {0};
    tm_status st = tm_scene_check(j, &lim, NULL, &e);
    int named = 0;
    for (size_t k = 0; k < e.count; k++)
      named |= strcmp(e.items[k].pointer, "/sweep/replicates") == 0;
    CHECK(st == TM_EINVAL && named, "replicates %s refused at /sweep/replicates", bad[i]);
    tm_errors_free(&e);
    cJSON_Delete(j);
  }
  const char *rep =
      "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":5,"
      "\"radius\":0.1},\"rotation\":{\"revolutions\":4},\"resolution\":{\"cells\":64},"
      "\"outputs\":[\"efficiency\"],\"seed\":7,\"sweep\":{\"parameter\":\"fill.level\","
      "\"values\":[0.3,0.7],\"replicates\":5}}";
  tm_result r1, r2;
  tm_errors e1 = {0}, e2 = {0};
  CHECK(geo_run_text(rep, 1, &r1, &e1) == TM_OK, "replicated sweep ran (1 thread)");
  CHECK(geo_run_text(rep, 2, &r2, &e2) == TM_OK, "replicated sweep ran (2 threads)");
  char *t1 = geo_text_without_timing(&r1), *t2 = geo_text_without_timing(&r2);
  CHECK(t1 && t2 && strcmp(t1, t2) == 0, "replicated sweep byte-identical at 1 and 2 threads");
  free(t1);
  free(t2);
  CHECK(geo_num(&r1, "/sweep/replicates") == 5, "sweep.replicates reported");
  for (int i = 0; i < 2; i++) {
    double f = i ? 0.7 : 0.3, y[5], sum = 0, sq = 0;
    for (int s = 0; s < 5; s++) {
      char sc[512];
      snprintf(sc, sizeof sc,
               "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\","
               "\"sides\":5,\"radius\":0.1},\"rotation\":{\"revolutions\":4},"
               "\"resolution\":{\"cells\":64},\"outputs\":[\"efficiency\"],\"seed\":%d,"
               "\"fill\":{\"level\":%g}}", 7 + s, f);
      tm_result r;
      tm_errors e = {0};
      geo_run_text(sc, 1, &r, &e);
      y[s] = geo_num(&r, "/summary/efficiency");
      sum += y[s];
      tm_result_free(&r);
      tm_errors_free(&e);
    }
    double mean = sum / 5;
    for (int s = 0; s < 5; s++) sq += (y[s] - mean) * (y[s] - mean);
    double se = sqrt(sq / 4 / 5);
    char p[96];
    snprintf(p, sizeof p, "/sweep/points/%d/summary/efficiency", i);
    CLOSE(geo_num(&r1, p), mean, 1e-12, "replicate mean = mean of single runs, seeds 7..11");
    snprintf(p, sizeof p, "/sweep/points/%d/summary/efficiency_stderr", i);
    CLOSE(geo_num(&r1, p), se, 1e-12, "efficiency_stderr = sd/sqrt(5) of single runs");
    CHECK(se > 0, "replicates differ (seeds are applied): stderr %g", se);
    snprintf(p, sizeof p, "/sweep/points/%d/error/estimate", i);
    CLOSE(geo_num(&r1, p), se, 1e-12, "point error.estimate is the replicate stderr");
  }
  tm_result_free(&r1);
  tm_result_free(&r2);
  tm_errors_free(&e1);
  tm_errors_free(&e2);
}

/* The pentagon's third maximum as this model has it (tests/bench/README.md
 * "Pentagon maxima"): at 1024 cells, steps of 0.01, 8 seeds, a local maximum
 * at f = 0.80-0.82 stands >= 3 standard errors above its col at ~0.79
 * (measured 0.0018, 9 sigma with 16 seeds), yet below 1 % of the efficiency's
 * Table 1 range (~0.7): a real feature of the model, converged in the grid. */
static void check_pentagon_bump(void) {
  const char *sc =
      "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":5,"
      "\"radius\":0.1},\"material\":{\"dynamic_angle\":60,\"static_angle\":52},"
      "\"rotation\":{\"revolutions\":10},\"resolution\":{\"cells\":1024},"
      "\"outputs\":[\"efficiency\",\"core\"],\"seed\":1,\"sweep\":{\"parameter\":"
      "\"fill.level\",\"from\":0.77,\"to\":0.83,\"step\":0.01,\"replicates\":8}}";
  tm_result r;
  tm_errors e = {0};
  CHECK(geo_run_text(sc, 0, &r, &e) == TM_OK, "pentagon high-fill sweep ran");
  geo_print_errors(&e);
  int found = 0;
  const cJSON *t;
  cJSON_ArrayForEach(t, tm_json_at(r.doc, "/sweep/turning_points")) {
    const char *kind = cJSON_GetStringValue(cJSON_GetObjectItem(t, "kind"));
    double f = cJSON_GetObjectItem(t, "value")->valuedouble;
    double prom = cJSON_GetObjectItem(t, "prominence")->valuedouble;
    const cJSON *sg = cJSON_GetObjectItem(t, "sigmas");
    if (kind && strcmp(kind, "maximum") == 0 && f > 0.795 && f < 0.825) {
      printf("pentagon third maximum (1024 cells, 8 seeds): f=%.2f prominence %.4f = %.1f "
             "standard errors\n", f, prom, cJSON_IsNumber(sg) ? sg->valuedouble : 0);
      found = cJSON_IsNumber(sg) && sg->valuedouble >= 3 && prom < 0.007;
    }
  }
  CHECK(found, "pentagon: a >= 3 sigma local maximum of prominence < 0.007 at f = 0.80-0.82");
  tm_result_free(&r);
  tm_errors_free(&e);
}

int main(void) {
  gsl_set_error_handler_off();
  check_replicates();
  check_pentagon_bump();
  double best[5] = {0};
  /* The table goes under the build tree, never into whatever the cwd is. */
  FILE *csv = fopen(GEO_OUTPUT_DIR "/geometric-table1.csv", "w");
  if (csv) fprintf(csv, "shape,level,mass_fraction,efficiency,rate_per_rev,core_fraction\n");
  for (int s = 0; s < 5; s++) {
    const row *t = &k_table[s];
    char scene[1024];
    snprintf(scene, sizeof scene,
             "{\"engine\":\"geometric\",\"container\":%s,"
             "\"material\":{\"dynamic_angle\":60,\"static_angle\":52},"
             "\"rotation\":{\"revolutions\":10},\"resolution\":{\"cells\":256},"
             "\"outputs\":[\"efficiency\",\"core\"],\"seed\":1,"
             "\"sweep\":{\"parameter\":\"fill.level\",\"from\":0.05,\"to\":0.95,\"step\":" FILL_STEP ","
             "\"replicates\":%d}}",
             t->container, REPS);
    tm_result r;
    tm_errors e = {0};
    tm_status st = geo_run_text(scene, 0, &r, &e);
    CHECK(st == TM_OK, "%s sweep ran", t->name);
    geo_print_errors(&e);
    double opt = geo_num(&r, "/sweep/optimum/interpolated");
    if (!isfinite(opt)) opt = geo_num(&r, "/sweep/optimum/value");
    double eff = geo_num(&r, "/sweep/optimum/efficiency");
    double onset = geo_num(&r, "/sweep/core_onset");
    const cJSON *mx = tm_json_at(r.doc, "/sweep/maxima");
    const cJSON *mn = tm_json_at(r.doc, "/sweep/minima");
    int nmax = cJSON_GetArraySize(mx);
    best[s] = eff;
    printf("%-8s optimum f=%.3f (table %.2f)  best eff=%.3f (table %.2f, %+.0f %%)  "
           "core onset f=%.3f (table %.2f)  maxima %d (table %d):",
           t->name, opt, t->opt_f, eff, t->max_eff, 100 * (eff / t->max_eff - 1), onset,
           t->onset_f, nmax, t->maxima);
    const cJSON *v;
    cJSON_ArrayForEach(v, mx) printf(" %.2f", v->valuedouble);
    printf("  minima:");
    cJSON_ArrayForEach(v, mn) printf(" %.2f", v->valuedouble);
    printf("\n");
    char w[96];
    snprintf(w, sizeof w, "%s optimum fill", t->name);
    CLOSE(opt, t->opt_f, 0.05, w);
    snprintf(w, sizeof w, "%s core onset fill", t->name);
    CLOSE(onset, t->onset_f, 0.03, w);
    snprintf(w, sizeof w, "%s best efficiency (25 %%)", t->name);
    CLOSE(eff, t->max_eff, 0.25 * t->max_eff, w);
    CHECK(nmax == t->maxima, "%s: %d maxima, table %d", t->name, nmax, t->maxima);
    /* A minimum sits at core onset (within one sweep step and the tolerance). */
    int at_onset = 0;
    cJSON_ArrayForEach(v, mn) if (fabs(v->valuedouble - t->onset_f) <= 0.05 + 1e-9) at_onset = 1;
    CHECK(at_onset, "%s: a minimum of the efficiency at core onset %.2f", t->name, t->onset_f);
    const cJSON *p;
    cJSON_ArrayForEach(p, tm_json_at(r.doc, "/sweep/points")) {
      if (csv)
        fprintf(csv, "%s,%.4f,%.6f,%.6f,%.6f,%.6f\n", t->name,
                cJSON_GetObjectItem(p, "value")->valuedouble,
                tm_json_at(p, "/fill/mass_fraction")->valuedouble,
                tm_json_at(p, "/summary/efficiency")->valuedouble,
                tm_json_at(p, "/summary/rate_per_rev")->valuedouble,
                tm_json_at(p, "/summary/core_fraction")->valuedouble);
    }
    tm_result_free(&r);
    tm_errors_free(&e);
  }
  CHECK(best[4] > best[0], "triangle best %.3f above circle best %.3f", best[4], best[0]);
  if (csv) fclose(csv);
  printf("%s: %d failure(s)\n", __FILE__, check_failures);
  return check_failures ? 1 : 0;
}
