/* dem checkpoints (engine/dem/checkpoint.c, the engine's save/restore ops):
 * a run saved after k units of work, destroyed, and restored into a state
 * freshly init'ed from the same scene continues bit for bit: the result
 * (summary, fill, series, error, the VTK files of every particle's position
 * at 17 significant digits) equals the uninterrupted run's, outside cost.
 * k falls in the settling, at its end and while the drum turns, on a
 * bidisperse bed (contact and wall histories, neighbour rebuilds). Bytes of
 * a scene of another count, damaged or truncated bytes are refused
 * (TM_EINVAL) and leave the state able to run on (the driver's checkpoint
 * also checks the scene's fingerprint). */
#include <gsl/gsl_errno.h>
#include <stdlib.h>

#include "dem_test.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

extern const tm_engine_ops tm_engine_dem;

static const char *SCENE =
    "{\"engine\":\"dem\",\"species\":["
    "{\"radius\":0.0008,\"density\":7500,\"youngs_modulus\":1e6,\"mass_fraction\":0.5},"
    "{\"radius\":0.0016,\"density\":2500,\"youngs_modulus\":1e6,\"mass_fraction\":0.5}],"
    "\"container\":{\"shape\":\"slab\",\"radius\":0.02,\"length\":0.0064},"
    "\"fill\":{\"level\":0.4},\"rotation\":{\"rpm\":30,\"revolutions\":0.3},"
    "\"dem\":{\"settle\":{\"max_time\":0.08},\"contact_steps\":10,\"series_points\":6},"
    "\"outputs\":[\"kinetic_energy\",\"segregation\",\"vtk\"],"
    "\"snapshots\":{\"revolutions\":[0.1,0.3]},\"seed\":%d}";

/* Runs the scene; with k >= 0 the state is saved after k steps, destroyed
 * and restored into a fresh one. Returns the units run (-1 on a failure). */
static long run(const cJSON *scene, long k, tm_result *res, size_t *ckpt_bytes) {
  const tm_engine_ops *e = &tm_engine_dem;
  tm_errors errs = {0};
  void *st = NULL;
  long units = 0;
  tm_result_init(res);
  tm_status r = e->init(scene, &st, &errs);
  for (bool done = false; r == TM_OK && !done;) {
    if (units == k) {
      unsigned char *b = NULL;
      size_t n = 0;
      r = e->save(st, &b, &n);
      if (r != TM_OK) break;
      *ckpt_bytes = n;
      e->destroy(st);
      st = NULL;
      r = e->init(scene, &st, &errs);
      if (r == TM_OK) r = e->restore(st, b, n);
      free(b);
      if (r != TM_OK) break;
    }
    double pr;
    r = e->step(st, &pr, &done, &errs);
    if (r == TM_OK) r = e->observe(st, res);
    units++;
  }
  if (r == TM_OK) r = e->finish(st, res, &errs);
  e->destroy(st);
  for (size_t i = 0; i < errs.count; i++) printf("  %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
  tm_errors_free(&errs);
  return r == TM_OK ? units : -1;
}

static int same(const tm_result *a, const tm_result *b) {
  cJSON *x = cJSON_Duplicate(a->doc, 1), *y = cJSON_Duplicate(b->doc, 1);
  cJSON_DeleteItemFromObject(x, "cost");
  cJSON_DeleteItemFromObject(y, "cost");
  int eq = cJSON_Compare(x, y, 1);
  if (!eq) {
    for (cJSON *k = x->child; k; k = k->next) {
      cJSON *o = cJSON_GetObjectItem(y, k->string);
      if (!o || !cJSON_Compare(k, o, 1)) printf("  differs: %s\n", k->string);
    }
  }
  cJSON_Delete(x);
  cJSON_Delete(y);
  eq = eq && a->n_artifacts == b->n_artifacts;
  for (size_t i = 0; eq && i < a->n_artifacts; i++) {
    eq = a->artifacts[i].size == b->artifacts[i].size &&
         memcmp(a->artifacts[i].data, b->artifacts[i].data, a->artifacts[i].size) == 0;
    if (!eq) printf("  artifact %s differs\n", a->artifacts[i].name);
  }
  return eq;
}

int main(void) {
  gsl_set_error_handler_off();
  char text[2048];
  snprintf(text, sizeof text, SCENE, 5);
  cJSON *scene = cJSON_Parse(text);
  tm_result ref;
  size_t nb = 0;
  long units = run(scene, -1, &ref, &nb);
  printf("uninterrupted: %ld units, %g particles, %g neighbour rebuilds, %zu artifacts\n", units,
         cJSON_GetNumberValue(tm_json_at(ref.doc, "/summary/particles")),
         cJSON_GetNumberValue(tm_json_at(ref.doc, "/summary/neighbor_rebuilds")), ref.n_artifacts);
  CHECK(units > 6 && ref.n_artifacts == 2, "the reference run (%ld units)", units);
  long ks[] = {1, 3, units / 3, units / 2, units - 2};
  for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++) {
    tm_result res;
    long u = run(scene, ks[i], &res, &nb);
    int eq = u == units && same(&ref, &res);
    printf("saved after unit %ld (%zu bytes), restored: %s\n", ks[i], nb,
           eq ? "identical" : "DIFFERENT");
    CHECK(eq, "restored after unit %ld: the result differs from the uninterrupted run", ks[i]);
    tm_result_free(&res);
  }

  /* refused bytes: another scene's, damaged, truncated */
  const tm_engine_ops *e = &tm_engine_dem;
  tm_errors errs = {0};
  void *a = NULL, *b = NULL;
  snprintf(text, sizeof text, SCENE, 6);
  char *lv = strstr(text, "\"level\":0.4");
  if (lv) memcpy(lv, "\"level\":0.5", 11); /* another particle count */
  cJSON *other = cJSON_Parse(text);
  CHECK(e->init(scene, &a, &errs) == TM_OK && e->init(other, &b, &errs) == TM_OK, "init");
  double pr;
  bool done = false;
  e->step(b, &pr, &done, &errs);
  unsigned char *d = NULL;
  size_t n = 0;
  CHECK(e->save(b, &d, &n) == TM_OK, "save");
  CHECK(e->restore(a, d, n) == TM_EINVAL, "bytes of another scene (another count) are refused");
  CHECK(e->restore(a, d, n / 2) == TM_EINVAL, "truncated bytes are refused");
  unsigned char *bad = malloc(n);
  memcpy(bad, d, n);
  memset(bad + n / 3, 0xff, n - n / 3); /* tags, starts and partners out of range */
  CHECK(e->restore(b, bad, n) == TM_EINVAL, "damaged bytes are refused");
  free(bad);
  CHECK(e->step(a, &pr, &done, &errs) == TM_OK && e->step(b, &pr, &done, &errs) == TM_OK,
        "a state that refused bytes runs on");
  free(d);
  e->destroy(a);
  e->destroy(b);
  tm_errors_free(&errs);
  cJSON_Delete(other);
  tm_result_free(&ref);
  cJSON_Delete(scene);
  printf("%s (%d failures)\n", check_failures ? "FAILED" : "passed", check_failures);
  return check_failures ? 1 : 0;
}
