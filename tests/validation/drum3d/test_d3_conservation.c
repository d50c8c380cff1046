/* drum3d conservation, consistency and contracts:
 * - particles and marker are conserved (every profile sums to N, marker too);
 * - slices of a double cone and a sphere keep their fill: particle counts per
 *   slice match the bed's share (circular-segment areas computed here) within
 *   counting noise after many revolutions with large axial steps;
 * - byte-identical results at 1 and 2 threads (document and PNG artifacts);
 * - a 2-D scene allocates no axial state and its interface grows toward 1;
 * - outputs appear only when asked; invalid scenes are refused naming the
 *   field; a cost limit names /resolution/particles. */
#include <glob.h>

#include "d3_test.h"
#include "tumbler/schema.h"

/* Area of the disk of radius r below the line y = h. */
static double seg_below(double r, double h) {
  if (h <= -r)
    return 0;
  if (h >= r)
    return M_PI * r * r;
  return r * r * acos(-h / r) + h * sqrt(r * r - h * h);
}

/* Checks the last profile's particle counts against the bed's share. */
static void fill_check(const char *name, const cJSON *doc,
                       double (*radius)(double), double h, long n) {
  const cJSON *profs = tm_json_at(doc, "/profiles");
  const cJSON *last = cJSON_GetArrayItem(profs, cJSON_GetArraySize(profs) - 1);
  const cJSON *cnt = cJSON_GetObjectItem(last, "particles");
  int nb = cJSON_GetArraySize(cnt);
  double *a = malloc((size_t)nb * sizeof *a), tot = 0;
  for (int b = 0; b < nb; b++) {
    a[b] = seg_below(radius((b + 0.5) / nb), h);
    tot += a[b];
  }
  double worst = 0, chi2 = 0;
  int dof = 0;
  for (int b = 0; b < nb; b++) {
    double e = n * a[b] / tot, c = cJSON_GetArrayItem(cnt, b)->valuedouble;
    if (e >= 20) {
      worst = fmax(worst, fabs(c - e) / sqrt(e));
      chi2 += (c - e) * (c - e) / e;
      dof++;
    } else if (e > 0) {
      /* A sliver of bed: counting noise plus one particle of rounding. */
      CHECK(fabs(c - e) <= 4 * sqrt(e) + 1,
            "%s: sliver slice %d holds %g particles (expected %.1f)", name, b,
            c, e);
    } else {
      CHECK(c == 0, "%s: empty slice %d holds no particle (%g)", name, b, c);
    }
  }
  CHECK(worst < 4.5 && chi2 / dof < 2.0,
        "%s: slice counts follow the bed (max |z| = %.2f, chi2/dof = %.2f over "
        "%d slices)",
        name, worst, chi2 / dof, dof);
  free(a);
}

static double cone_r(double u) { return 0.05 * (1 - fabs(2 * u - 1)); }
static double sphere_r(double u) {
  return 0.05 * sqrt(fmax(0, 1 - (2 * u - 1) * (2 * u - 1)));
}

static char *strip_cost(const cJSON *doc) {
  cJSON *c = cJSON_Duplicate(doc, 1);
  cJSON_DeleteItemFromObject(c, "cost");
  char *s = cJSON_PrintUnformatted(c);
  cJSON_Delete(c);
  return s;
}

int main(void) {
  gsl_set_error_handler_off();
  /* Varying sections: big steps (sigma = L/10) move particles between
   * slices of very different size every avalanche. Level 0.4: h = -0.01. */
  const char *cone =
      "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"double_cone\","
      "\"radius\":0.05,\"length\":0.2},\"fill\":{\"level\":0.4},\"rotation\":"
      "{\"revolutions\":15},\"material\":{\"axial_step\":0.02},\"resolution\":"
      "{\"particles\":60000,\"slices\":24},\"outputs\":[\"profiles\"],"
      "\"profiles\":{\"revolutions\":[0,15]},\"seed\":5}";
  cJSON *d = d3_run(cone, 0, NULL);
  CHECK(d != NULL, "double cone runs");
  if (d) {
    fill_check("double cone", d, cone_r, -0.01, 60000);
    const cJSON *profs = tm_json_at(d, "/profiles");
    double m0 = -1;
    const cJSON *p;
    cJSON_ArrayForEach(p, profs) {
      const cJSON *cnt = cJSON_GetObjectItem(p, "particles"),
                  *mf = cJSON_GetObjectItem(p, "marker_fraction");
      double n = 0, m = 0;
      for (int b = 0; b < cJSON_GetArraySize(cnt); b++) {
        double c = cJSON_GetArrayItem(cnt, b)->valuedouble;
        n += c;
        m += c * cJSON_GetArrayItem(mf, b)->valuedouble;
      }
      if (m0 < 0)
        m0 = m;
      CHECK(n == 60000 && fabs(m - m0) < 1e-6,
            "profile at %g rev: %g particles, %g marker",
            cJSON_GetObjectItem(p, "revolutions")->valuedouble, n, m);
    }
    CHECK(m0 > 29000 && m0 < 31000, "axial halves: half the bed is marker (%g)",
          m0);
    CHECK(tm_json_at(d, "/series") == NULL &&
              cJSON_GetArraySize(tm_json_at(d, "/artifacts")) == 0,
          "only profiles computed: no series, no artifacts");
    cJSON_Delete(d);
  }
  const char *sphere =
      "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"sphere\",\"radius\":"
      "0.05},\"fill\":{\"level\":0.4},\"rotation\":{\"revolutions\":15},"
      "\"material\":{\"axial_step\":0.01},\"resolution\":{\"particles\":60000,"
      "\"slices\":24},\"outputs\":[\"profiles\"],\"profiles\":{\"revolutions\":"
      "[15]},\"seed\":6}";
  d = d3_run(sphere, 0, NULL);
  CHECK(d != NULL, "sphere runs");
  if (d) {
    fill_check("sphere", d, sphere_r, -0.01, 60000);
    cJSON_Delete(d);
  }

  /* Determinism across thread counts, with every output and wobbling; 140k
   * particles are 9 generator blocks, enough for the engine to use both
   * threads (it gives each thread at least four blocks). */
  const char *all =
      "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"double_cone\","
      "\"radius\":0.05,\"length\":0.15,\"end_radius\":0.01},\"fill\":{"
      "\"level\":0.35},\"rotation\":{\"revolutions\":2,\"rpm\":10,\"wobble\":"
      "{\"ratio\":0.5,\"amplitude\":2}},\"material\":{\"axial_step\":0.005,"
      "\"delta_spread\":2},\"resolution\":{\"particles\":140000,\"slices\":16},"
      "\"outputs\":[\"centroid\",\"axial_variance\",\"profiles\",\"interface\","
      "\"axial_diffusivity\",\"snapshots\"],\"snapshots\":{\"revolutions\":[2],"
      "\"pixels\":64},\"seed\":9}";
  tm_result r1, r2;
  cJSON *d1 = d3_run(all, 1, &r1), *d2 = d3_run(all, 2, &r2);
  CHECK(d1 && d2, "all-outputs scene runs at 1 and 2 threads");
  if (d1 && d2) {
    char *s1 = strip_cost(d1), *s2 = strip_cost(d2);
    CHECK(strcmp(s1, s2) == 0,
          "result documents identical at 1 and 2 threads (%zu bytes)",
          strlen(s1));
    free(s1);
    free(s2);
    int same = r1.n_artifacts == r2.n_artifacts && r1.n_artifacts == 4;
    for (size_t i = 0; same && i < r1.n_artifacts; i++)
      same = r1.artifacts[i].size == r2.artifacts[i].size &&
             memcmp(r1.artifacts[i].data, r2.artifacts[i].data,
                    r1.artifacts[i].size) == 0 &&
             memcmp(r1.artifacts[i].data, "\x89PNG", 4) == 0;
    CHECK(
        same,
        "4 PNG snapshots (3 cross-sections, 1 axial section), identical bytes");
    CHECK(cJSON_GetArraySize(tm_json_at(d1, "/outputs")) == 6,
          "all six outputs reported");
    CHECK(d3_num(d1, "/cost/placement_failures") == 0, "no failed placements");
    tm_errors e = {0};
    CHECK(tm_schema_validate_ref("result.schema.json", d1, &e) == TM_OK,
          "the result validates against schema/result.schema.json (%s)",
          e.count ? e.items[0].detail : "no errors");
    tm_errors_free(&e);
    CHECK(d3_num(d1, "/summary/wobbling_avalanches") > 0,
          "wobbling avalanches ran (%g)",
          d3_num(d1, "/summary/wobbling_avalanches"));
  }
  cJSON_Delete(d1);
  cJSON_Delete(d2);
  tm_result_free(&r1);
  tm_result_free(&r2);

  /* A 2-D drum: no axial state, radial mixing only. */
  const char *flat =
      "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\",\"radius\":"
      "0.05},\"fill\":{\"level\":0.25},\"rotation\":{\"revolutions\":6},"
      "\"material\":{\"axial_step\":0},\"initial\":{\"layout\":\"side_by_"
      "side\"},"
      "\"resolution\":{\"particles\":20000},\"outputs\":[\"interface\"]}";
  d = d3_run(flat, 0, NULL);
  CHECK(d != NULL, "2-D scene runs");
  if (d) {
    CHECK(d3_num(d, "/cost/axial_state_bytes") == 0 &&
              d3_num(d, "/cost/slices") == 1,
          "2-D scene: no axial state, one slice");
    const cJSON *pts = tm_json_at(d, "/series/interface/points");
    int n = cJSON_GetArraySize(pts);
    double i0 = cJSON_GetArrayItem(cJSON_GetArrayItem(pts, 0), 1)->valuedouble;
    double i1 =
        cJSON_GetArrayItem(cJSON_GetArrayItem(pts, n - 1), 1)->valuedouble;
    CHECK(n == 7 && i0 < 0.1 && i1 > 0.7 && i1 < 1.15,
          "interface per revolution: %d points, %.3f at start -> %.3f after 6 "
          "rev (random = 1)",
          n, i0, i1);
    cJSON_Delete(d);
  }

  /* Refusals name the field. */
  struct {
    const char *scene, *ptr, *what;
  } bad[] = {
      {"{\"engine\":\"drum3d\",\"materail\":{}}", NULL,
       "misspelt top-level field"},
      {"{\"engine\":\"drum3d\",\"material\":{\"dynamic_angle\":40,\"static_"
       "angle\":45}}",
       "/material/static_angle", "static angle above dynamic"},
      {"{\"engine\":\"drum3d\",\"container\":{\"shape\":\"sphere\",\"length\":"
       "0.3}}",
       "/container/length", "sphere with a length"},
      {"{\"engine\":\"drum3d\",\"material\":{\"axial_diffusivity\":1e-4}}",
       "/material/axial_diffusivity", "diffusivity without rpm"},
      {"{\"engine\":\"drum3d\",\"initial\":{\"layout\":\"top_bottom\"},"
       "\"outputs\":[\"axial_diffusivity\"]}",
       "/outputs", "diffusivity fit without axial halves"},
      {"{\"engine\":\"drum3d\",\"rotation\":{\"revolutions\":2},\"outputs\":["
       "\"profiles\"],\"profiles\":{\"revolutions\":[1,3]}}",
       "/profiles/revolutions/1", "profile time after the end"},
      {"{\"engine\":\"drum3d\",\"container\":{\"shape\":\"double_cone\","
       "\"radius\":0.1,\"end_radius\":0.2}}",
       "/container/end_radius", "cone end wider than its middle"},
      {"{\"engine\":\"drum3d\",\"outputs\":[\"lacey\"]}", NULL,
       "unknown output"},
      {"{\"engine\":\"drum3d\",\"container\":{\"shape\":\"regular_polygon\"}}",
       "/container/sides", "prism without sides"},
      {"{\"engine\":\"drum3d\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":13}}",
       "/container/sides", "prism of 13 sides"},
      {"{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\",\"sides\":4}}",
       "/container/sides", "sides for a cylinder"},
  };
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    tm_errors e = {0};
    size_t n = d3_check_errors(bad[i].scene, &e);
    bool named = !bad[i].ptr || d3_has_error_at(&e, bad[i].ptr);
    CHECK(n > 0 && named, "refused: %s (%zu error(s), first at \"%s\": %s)",
          bad[i].what, n, n ? e.items[0].pointer : "",
          n ? e.items[0].detail : "");
    tm_errors_free(&e);
  }
  /* The shipped example scenes are valid. */
  {
    glob_t g;
    int n = 0;
    if (glob(D3_EXAMPLES_DIR "/drum3d-*.json", 0, NULL, &g) == 0) {
      for (size_t i = 0; i < g.gl_pathc; i++) {
        FILE *f = fopen(g.gl_pathv[i], "rb");
        static char buf[1 << 16];
        size_t len = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
        if (f)
          fclose(f);
        buf[len] = 0;
        tm_errors e = {0};
        size_t ne = d3_check_errors(buf, &e);
        CHECK(len > 0 && ne == 0, "example %s is a valid scene%s%s",
              g.gl_pathv[i], ne ? ": " : "", ne ? e.items[0].detail : "");
        tm_errors_free(&e);
        n++;
      }
      globfree(&g);
    }
    CHECK(n >= 5, "%d drum3d example scenes checked", n);
  }
  /* Cost limit. */
  {
    size_t off;
    const char *big =
        "{\"engine\":\"drum3d\",\"resolution\":{\"particles\":50000000},"
        "\"rotation\":{\"revolutions\":1000}}";
    cJSON *sc = tm_scene_parse(big, strlen(big), &off);
    tm_errors e = {0};
    tm_limits lim = tm_limits_default();
    tm_estimate est;
    tm_status st = tm_scene_check(sc, &lim, &est, &e);
    CHECK(st == TM_ELIMIT && d3_has_error_at(&e, "/resolution/particles"),
          "a 5e7-particle, 1000-revolution scene exceeds the default limits at "
          "/resolution/particles");
    tm_errors_free(&e);
    cJSON_Delete(sc);
  }
  printf("%s\n", check_failures ? "FAILED" : "all passed");
  return check_failures ? 1 : 0;
}
