/* Determinism: the same scene and seed give byte-identical results (all but
 * the timings) at 1 and at 2 threads, for a single run with every output
 * (including the PNG snapshots, compared byte for byte) and for a sweep whose
 * points run in parallel; a different seed gives a different result. */
#include <gsl/gsl_errno.h>

#include "geo_test.h"

static const char *k_single =
    "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":5},"
    "\"fill\":{\"level\":0.3},\"rotation\":{\"revolutions\":3},"
    "\"material\":{\"dynamic_angle\":60,\"static_angle\":52,\"delta_spread\":2},"
    "\"boundary_layer\":{\"depth\":6,\"particle_diameter\":0.001},"
    "\"resolution\":{\"cells\":96},\"snapshots\":{\"revolutions\":[0,1,3]},"
    "\"outputs\":[\"interface\",\"efficiency\",\"core\",\"snapshots\",\"wedges\"],\"seed\":%d}";

static const char *k_sweep =
    "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\"},"
    "\"rotation\":{\"revolutions\":3},\"resolution\":{\"cells\":64},"
    "\"outputs\":[\"efficiency\",\"core\"],"
    "\"sweep\":{\"parameter\":\"fill.level\",\"from\":0.1,\"to\":0.9,\"step\":0.1}}";

static int g_calls = 0;
/* Cancels after 40 checks; called from the sweep's worker threads. */
static int cancel_after(void *user) {
  (void)user;
  int n;
#pragma omp atomic capture
  n = ++g_calls;
  return n > 40;
}

static void check_cancel(const char *text, const char *what) {
  cJSON *sc = cJSON_Parse(text);
  tm_result r;
  tm_result_init(&r);
  tm_errors e = {0};
  tm_run_opts o = {0};
  o.threads = 2;
  o.cancelled = cancel_after;
  g_calls = 0;
  tm_status st = tm_run(sc, &o, &r, &e);
  CHECK(st == TM_ECANCELED, "%s: cancelled run returns TM_ECANCELED (got %d)", what, st);
  const cJSON *status = tm_json_at(r.doc, "/status");
  CHECK(cJSON_IsString(status) && strcmp(status->valuestring, "dismissed") == 0,
        "%s: status dismissed", what);
  tm_result_free(&r);
  tm_errors_free(&e);
  cJSON_Delete(sc);
}

int main(void) {
  gsl_set_error_handler_off();
  char scene[1024];
  char *text[3] = {0};
  tm_result r[3];
  for (int k = 0; k < 3; k++) {
    snprintf(scene, sizeof scene, k_single, k == 2 ? 2 : 1);
    tm_errors e = {0};
    tm_status st = geo_run_text(scene, k == 1 ? 2 : 1, &r[k], &e);
    CHECK(st == TM_OK, "single run %d", k);
    geo_print_errors(&e);
    tm_errors_free(&e);
    text[k] = geo_text_without_timing(&r[k]);
  }
  CHECK(strcmp(text[0], text[1]) == 0, "1 and 2 threads differ (single run)");
  CHECK(strcmp(text[0], text[2]) != 0, "seed 1 and seed 2 gave the same result");
  CHECK(r[0].n_artifacts == 3 && r[1].n_artifacts == 3, "3 snapshots (got %zu)",
        r[0].n_artifacts);
  for (size_t i = 0; i < r[0].n_artifacts && i < r[1].n_artifacts; i++)
    CHECK(r[0].artifacts[i].size == r[1].artifacts[i].size &&
              memcmp(r[0].artifacts[i].data, r[1].artifacts[i].data,
                     r[0].artifacts[i].size) == 0,
          "snapshot %s differs between thread counts", r[0].artifacts[i].name);
  for (int k = 0; k < 3; k++) {
    free(text[k]);
    tm_result_free(&r[k]);
  }
  char *st1 = NULL, *st2 = NULL;
  for (int k = 0; k < 2; k++) {
    tm_result rr;
    tm_errors e = {0};
    tm_status st = geo_run_text(k_sweep, k + 1, &rr, &e);
    CHECK(st == TM_OK, "sweep at %d thread(s)", k + 1);
    geo_print_errors(&e);
    CHECK(cJSON_GetArraySize(tm_json_at(rr.doc, "/sweep/points")) == 9, "9 sweep points");
    if (k == 0) st1 = geo_text_without_timing(&rr);
    else st2 = geo_text_without_timing(&rr);
    tm_result_free(&rr);
    tm_errors_free(&e);
  }
  CHECK(st1 && st2 && strcmp(st1, st2) == 0, "sweep differs between 1 and 2 threads");
  free(st1);
  free(st2);
  /* Any numeric parameter can be swept: the dynamic angle sets each point's
   * avalanche step (dynamic - static). */
  {
    tm_result rr;
    tm_errors e = {0};
    tm_status st = geo_run_text(
        "{\"engine\":\"geometric\",\"resolution\":{\"cells\":48},\"rotation\":"
        "{\"revolutions\":1},\"material\":{\"static_angle\":50},\"sweep\":{\"parameter\":"
        "\"material.dynamic_angle\",\"from\":54,\"to\":62,\"step\":4}}",
        2, &rr, &e);
    CHECK(st == TM_OK, "sweep over material.dynamic_angle");
    geo_print_errors(&e);
    const cJSON *pts = tm_json_at(rr.doc, "/sweep/points");
    CHECK(cJSON_GetArraySize(pts) == 3, "3 points (54, 58, 62)");
    const cJSON *p;
    cJSON_ArrayForEach(p, pts) {
      double v = tm_json_at(p, "/value")->valuedouble;
      const cJSON *d = tm_json_at(p, "/summary/delta_mean_deg");
      CHECK(d && fabs(d->valuedouble - (v - 50)) < 1e-12, "point %g: delta %g", v,
            d ? d->valuedouble : NAN);
    }
    tm_result_free(&rr);
    tm_errors_free(&e);
  }
  /* Cancellation is honoured between avalanches, also inside sweep points. */
  snprintf(scene, sizeof scene, k_single, 1);
  check_cancel(scene, "single run");
  check_cancel(k_sweep, "sweep");
  printf("%s: %d failure(s)\n", __FILE__, check_failures);
  return check_failures ? 1 : 0;
}
