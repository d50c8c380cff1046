/* drum3d V-blender: two piles and wobbling (issue #10).
 * - tm_polygon_pools (engine/geometry.c) against hand-computed pools of a U
 *   and an arch, and against the half-plane clip's area on a V outline;
 * - with the apex up every slice of a V-blender holds two piles, each with
 *   its own surface in its own leg: checked against the pools of the slice's
 *   outline polygon (built here from the scene's numbers, independently of
 *   the engine's two-part sections), slice areas kept, every particle below
 *   its leg's surface, particles per leg in proportion to the piles;
 * - with the apex down again the legs are one pool under one surface;
 * - wobbling is accepted for the V-blender, moves material along the axis,
 *   keeps every slice's particle count with its piles (also while the legs
 *   are apart), and a V-blender run is byte-identical at 1 and 2 threads and
 *   after a checkpoint taken while the legs are apart. */
#include <gsl/gsl_rng.h>

#include "d3_test.h"
#include "drum3d/d3_engine.h"
#include "tumbler/geometry.h"

extern const tm_engine_ops tm_engine_drum3d;

static void pools_unit(void) {
  /* A U (open at the top between x = 1 and 2, down to y = 1) and the same
   * turned over (an arch): areas by hand. */
  tm_vec2 u[8] = {{0, 0}, {3, 0}, {3, 2}, {2, 2}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  tm_vec2 arch[8] = {{0, 0}, {1, 0}, {1, 1}, {2, 1}, {2, 0}, {3, 0}, {3, 2}, {0, 2}};
  tm_vec2 up = {0, 1};
  double a[4];
  int n = tm_polygon_pools(u, 8, up, 1.5, a, 4);
  CHECK(n == 1 && fabs(a[0] - 4) < 1e-12, "U below y = 1.5: one pool of 4 (%d, %g)", n, a[0]);
  n = tm_polygon_pools(arch, 8, up, 0.5, a, 4);
  CHECK(n == 2 && fabs(a[0] - 0.5) < 1e-12 && fabs(a[1] - 0.5) < 1e-12,
        "arch below y = 0.5: two pools of 0.5 (%d, %g, %g)", n, a[0], n > 1 ? a[1] : NAN);
  n = tm_polygon_pools(arch, 8, up, 1.5, a, 4);
  CHECK(n == 1 && fabs(a[0] - 3.5) < 1e-12, "arch below y = 1.5: one pool of 3.5 (%d, %g)", n, a[0]);
  tm_vec2 down = {0, -1}; /* material above y = 1.5 in the U: its two prongs */
  n = tm_polygon_pools(u, 8, down, -1.5, a, 4);
  CHECK(n == 2 && fabs(a[0] + a[1] - 1) < 1e-12, "U above y = 1.5: two pools of 0.5 (%d)", n);
  CHECK(tm_polygon_pools(u, 8, up, -1, a, 4) == 0 && tm_polygon_pools(u, 8, up, 3, a, 4) == 1 &&
            fabs(a[0] - 5) < 1e-12,
        "U: nothing below y = -1, all of it (5) below y = 3");
}

/* The outline of a V-blender slice (arms of width w and length len at
 * +-h from the vertical, junction at the origin), counter-clockwise, as the
 * scene describes it: each arm a rectangle, the two cut at x = 0. */
static int vee_outline(double w, double len, double h, tm_vec2 *v) {
  double c = cos(h), s = sin(h);
  tm_vec2 dA = {s, c};
  tm_vec2 ob = {0.5 * w * c, -0.5 * w * s}, ib = {-0.5 * w * c, 0.5 * w * s};
  tm_vec2 ot = {ob.x + len * dA.x, ob.y + len * dA.y}, it = {ib.x + len * dA.x, ib.y + len * dA.y};
  int k = 0;
  v[k++] = ob;
  v[k++] = ot;
  v[k++] = it;
  v[k++] = (tm_vec2){0, 0.5 * w / s}; /* the crotch */
  v[k++] = (tm_vec2){-it.x, it.y};
  v[k++] = (tm_vec2){-ot.x, ot.y};
  v[k++] = (tm_vec2){-ob.x, ob.y};
  v[k++] = (tm_vec2){0, 0}; /* the notch under the junction */
  return k;
}

static void pools_vs_clip(void) {
  tm_vec2 v[8], cl[16];
  int n = vee_outline(0.1, 0.25, 37.5 * M_PI / 180, v);
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  double worst = 0;
  int twos = 0, bad = 0;
  for (int t = 0; t < 400; t++) {
    double phi = 2 * M_PI * gsl_rng_uniform(r), c = -0.3 + 0.6 * gsl_rng_uniform(r);
    tm_vec2 nrm = {cos(phi), sin(phi)};
    double a[4];
    int k = tm_polygon_pools(v, n, nrm, c, a, 4);
    int m = tm_polygon_clip(v, n, nrm, c, cl);
    double ref = m >= 3 ? tm_polygon_area(cl, m, NULL) : 0, sum = 0;
    for (int i = 0; i < k && i < 4; i++)
      sum += a[i];
    if (k < 0 || k > 2)
      bad++;
    twos += k == 2;
    worst = fmax(worst, fabs(sum - ref));
  }
  gsl_rng_free(r);
  CHECK(bad == 0 && worst < 1e-14 && twos > 10,
        "V outline, 400 random cuts: pools sum to the clip's area (worst %.2g m^2), "
        "0-2 pools (%d cuts hold two), %d refused",
        worst, twos, bad);
}

/* Runs a scene through the engine's ops and keeps the state (the test reads
 * the piles). Returns NULL after printing on failure. */
static d3_state *run_state(const char *text) {
  size_t off = 0;
  cJSON *scene = tm_scene_parse(text, strlen(text), &off);
  tm_errors errs = {0};
  tm_limits lim = tm_limits_default();
  void *p = NULL;
  if (!scene || tm_scene_check(scene, &lim, NULL, &errs) != TM_OK ||
      tm_engine_drum3d.init(scene, &p, &errs) != TM_OK) {
    printf("scene refused or init failed: %s\n",
           errs.count ? errs.items[0].detail : "parse");
    tm_errors_free(&errs);
    cJSON_Delete(scene);
    tm_engine_drum3d.destroy(p);
    return NULL;
  }
  cJSON_Delete(scene);
  bool done = false;
  double prog = 0;
  while (!done)
    if (tm_engine_drum3d.step(p, &prog, &done, &errs) != TM_OK) {
      tm_errors_free(&errs);
      tm_engine_drum3d.destroy(p);
      return NULL;
    }
  return p;
}

/* Apex up: every slice holds two piles with their own surfaces, each inside
 * its leg, the slice's area kept; the particles follow the piles. */
static void apex_up(const d3_state *st, const char *what) {
  const double R = st->cfg.radius, len = st->cfg.length, h = 0.5 * st->cfg.angle;
  tm_vec2 n = {cos(st->phi), sin(st->phi)};
  int nsplit = 0, bed = 0, pools_ok = 0, differ = 0;
  double worst_area = 0, worst_pool = 0, worst_above = -INFINITY;
  double first_order = 0;
  for (int s = 0; s < st->ns; s++) {
    if (!(st->a_bed[s] > 0))
      continue;
    bed++;
    nsplit += st->vsplit[s] && st->vm[2 * s] > 0 && st->vm[2 * s + 1] > 0;
    const double *m = st->vm + 2 * s, *c = st->vc + 2 * s;
    worst_area = fmax(worst_area, fabs(m[0] + m[1] - st->a_ref[s]) / st->a_ref[s]);
    differ += fabs(c[0] - c[1]) > 0.01 * R;
    /* The slice's outline from the scene's numbers; the engine's section
     * must have its area. */
    double q = (s + 0.5) * st->dz - R, w = 2 * sqrt(R * R - q * q);
    tm_vec2 v[8];
    int nv = vee_outline(w, len, h, v);
    double aout = tm_polygon_area(v, nv, NULL);
    worst_area = fmax(worst_area, fabs(aout - st->sec[s].area) / aout);
    /* Below each leg's surface the outline holds two pools, one of which is
     * that leg's pile. */
    int ok = 1;
    for (int k = 0; k < 2; k++) {
      double a[4];
      /* Just below the surface: a pile that has spilled lies exactly at the
       * junction's lowest corner, where the outline touches the line. */
      int np = tm_polygon_pools(v, nv, n, c[k] - 1e-9 * R, a, 4);
      double best = INFINITY;
      for (int i = 0; i < np && i < 4; i++)
        best = fmin(best, fabs(a[i] - m[k]) / st->a_ref[s]);
      ok = ok && np == 2;
      worst_pool = fmax(worst_pool, best);
    }
    pools_ok += ok;
    /* The first-order model's single surface would give the legs other areas. */
    double cs = d3_section_cut(&st->sec[s], st->phi, st->a_bed[s]);
    first_order = fmax(first_order,
                       fabs(d3_part_area_below(&st->sec[s], 0, st->phi, cs) - m[0]) /
                           st->a_bed[s]);
  }
  /* Particles: below their own leg's surface, and as many per leg as its
   * piles hold. */
  double cnt[2] = {0, 0}, vol[2] = {0, 0};
  for (size_t i = 0; i < st->n; i++) {
    int s = d3_slice_of(st->z[i], st->dz, st->ns), k = d3_leg_of(st->x[i]);
    worst_above = fmax(worst_above, n.x * st->x[i] + n.y * st->y[i] - st->vc[2 * s + k]);
    cnt[k]++;
  }
  for (int s = 0; s < st->ns; s++)
    for (int k = 0; k < 2; k++)
      vol[k] += st->vm[2 * s + k];
  double p0 = vol[0] / (vol[0] + vol[1]), e0 = p0 * st->n;
  double zsc = (cnt[0] - e0) / sqrt(st->n * p0 * (1 - p0));
  CHECK(nsplit == bed && bed > 0, "%s: %d of %d slices hold two piles", what, nsplit, bed);
  CHECK(pools_ok == bed, "%s: each leg's surface leaves two pools of the slice's outline (%d/%d)",
        what, pools_ok, bed);
  CHECK(worst_pool < 1e-7, "%s: each pile is a pool of the outline (worst %.2g of the slice area)",
        what, worst_pool);
  CHECK(differ == bed, "%s: the two surfaces differ (by > 1%% of R) in %d/%d slices", what,
        differ, bed);
  CHECK(worst_area < 1e-12, "%s: piles sum to the slice's bed, outline area = section (worst %.2g)",
        what, worst_area);
  CHECK(worst_above < 1e-12 * R, "%s: every particle below its leg's surface (max %.2g m above)",
        what, worst_above);
  CHECK(fabs(zsc) < 4, "%s: particles per leg follow the piles (%.0f/%.0f, leg 0 expected %.0f, z = %.2f)",
        what, cnt[0], cnt[1], e0, zsc);
  printf("  (%s: the first-order single surface would misplace up to %.1f%% of a slice's bed)\n",
         what, 100 * first_order);
}

/* Particles per (slice, leg) against the piles: chi^2 per degree of
 * freedom (the wobble and the avalanches move particles and piles
 * separately, so this fails if they disagree). */
static double leg_chi2(const d3_state *st) {
  int ns = st->ns;
  double *cnt = calloc(2 * (size_t)ns, sizeof *cnt), vol = 0, chi = 0;
  for (size_t i = 0; i < st->n; i++)
    cnt[2 * d3_slice_of(st->z[i], st->dz, ns) + d3_leg_of(st->x[i])]++;
  for (int j = 0; j < 2 * ns; j++)
    vol += st->vm[j];
  int dof = 0;
  for (int j = 0; j < 2 * ns; j++) {
    double e = st->n * st->vm[j] / vol;
    if (e > 20) {
      chi += (cnt[j] - e) * (cnt[j] - e) / e;
      dof++;
    }
  }
  free(cnt);
  return dof ? chi / dof : INFINITY;
}


/* Finishes a run's state into a result document without `cost`, printed. */
static char *finish_text(void *p) {
  tm_result res;
  tm_errors errs = {0};
  tm_result_init(&res);
  char *t = NULL;
  if (tm_engine_drum3d.finish(p, &res, &errs) == TM_OK) {
    cJSON_DeleteItemFromObject(res.doc, "cost");
    t = cJSON_PrintUnformatted(res.doc);
  }
  tm_errors_free(&errs);
  tm_result_free(&res);
  return t;
}

/* A checkpoint taken while the legs hold separate piles, restored into a
 * fresh state, ends in the same document as the run never stopped (the
 * piles' areas, surfaces and separation are part of the saved state). */
static void checkpoint_round_trip(void) {
  const char *text =
      "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"v_blender\",\"radius\":0.05,"
      "\"length\":0.25,\"angle\":75},\"fill\":{\"mass_fraction\":0.3},\"rotation\":{"
      "\"revolutions\":1.5,\"wobble\":{\"ratio\":0.5}},\"material\":{\"axial_step\":0.005},"
      "\"initial\":{\"layout\":\"axial_halves\"},\"outputs\":[\"centroid\",\"profiles\"],"
      "\"profiles\":{\"revolutions\":[0.6,1.5]},"
      "\"resolution\":{\"particles\":20000,\"slices\":8},\"seed\":11}";
  size_t off = 0;
  cJSON *scene = tm_scene_parse(text, strlen(text), &off);
  tm_errors errs = {0};
  void *a = NULL, *b = NULL, *c = NULL;
  unsigned char *ck = NULL;
  size_t len = 0;
  bool done = false, ok = scene != NULL;
  double prog = 0;
  ok = ok && tm_engine_drum3d.init(scene, &a, &errs) == TM_OK;
  /* Stop where the legs are apart (about 0.6 revolution: a step's batch of
   * avalanches ends where a profile is due). */
  while (ok && !done && ((d3_state *)a)->clock < 0.5)
    ok = tm_engine_drum3d.step(a, &prog, &done, &errs) == TM_OK;
  int apart = 0;
  if (ok)
    for (int s = 0; s < ((d3_state *)a)->ns; s++)
      apart += ((d3_state *)a)->vsplit[s];
  ok = ok && tm_engine_drum3d.save(a, &ck, &len) == TM_OK;
  ok = ok && tm_engine_drum3d.init(scene, &b, &errs) == TM_OK &&
       tm_engine_drum3d.restore(b, ck, len) == TM_OK;
  done = false;
  while (ok && !done)
    ok = tm_engine_drum3d.step(b, &prog, &done, &errs) == TM_OK;
  ok = ok && tm_engine_drum3d.init(scene, &c, &errs) == TM_OK;
  done = false;
  while (ok && !done)
    ok = tm_engine_drum3d.step(c, &prog, &done, &errs) == TM_OK;
  char *tb = ok ? finish_text(b) : NULL, *tc = ok ? finish_text(c) : NULL;
  CHECK(ok && apart > 0 && tb && tc && strcmp(tb, tc) == 0,
        "checkpoint at %.3f rev (%d of 8 slices with the legs apart), restored: same document as "
        "the uninterrupted run (%zu bytes saved)",
        a ? ((d3_state *)a)->clock : NAN, apart, len);
  free(tb);
  free(tc);
  free(ck);
  tm_errors_free(&errs);
  tm_engine_drum3d.destroy(a);
  tm_engine_drum3d.destroy(b);
  tm_engine_drum3d.destroy(c);
  cJSON_Delete(scene);
}

#define VEE "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"v_blender\",\"radius\":0.05," \
            "\"length\":0.25,\"angle\":75},\"fill\":{\"mass_fraction\":0.5},"
#define VEE30 "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"v_blender\",\"radius\":0.05," \
              "\"length\":0.25,\"angle\":75},\"fill\":{\"mass_fraction\":0.3},"

int main(void) {
  gsl_set_error_handler_off();
  pools_unit();
  pools_vs_clip();

  /* The apex up against the bed's surface: the container has turned 180
   * degrees plus about the static angle (52), 0.62 revolution. (At 180
   * degrees alone the V turning in its own plane has poured its bed into the
   * leading arm, and the other arm is still empty.) */
  d3_state *st = run_state(VEE "\"rotation\":{\"revolutions\":0.62},\"material\":{\"axial_step\":0.005},"
                               "\"initial\":{\"layout\":\"axial_halves\"},\"outputs\":[\"centroid\"],"
                               "\"resolution\":{\"particles\":40000,\"slices\":8},\"seed\":3}");
  CHECK(st != NULL, "V-blender runs to apex up");
  if (st) {
    double turned = st->cfg.theta_s + st->n_rot * st->delta * 180 / M_PI;
    printf("  container turned %.1f deg (%ld avalanches)\n", turned, st->n_rot);
    apex_up(st, "apex up");
    printf("  spills %ld, slice-avalanches in two piles %ld of %ld\n", st->vee_spills,
           st->vee_split_events, st->vee_slice_events);
    CHECK(st->vee_spills > 0, "piles spilled over the junction on the way (%ld)", st->vee_spills);
    tm_engine_drum3d.destroy(st);
  }
  /* Apex down again (turned 360 + 52 degrees): one pool. */
  st = run_state(VEE "\"rotation\":{\"revolutions\":1.15},\"material\":{\"axial_step\":0.005},"
                     "\"initial\":{\"layout\":\"axial_halves\"},\"outputs\":[\"centroid\"],"
                     "\"resolution\":{\"particles\":20000,\"slices\":8},\"seed\":3}");
  CHECK(st != NULL, "V-blender runs one revolution");
  if (st) {
    int joined = 0, same = 0;
    for (int s = 0; s < st->ns; s++) {
      joined += !st->vsplit[s];
      same += st->vc[2 * s] == st->vc[2 * s + 1];
    }
    CHECK(joined == st->ns && same == st->ns,
          "apex down again: %d/%d slices one pool under one surface", joined,
          st->ns);
    tm_engine_drum3d.destroy(st);
  }

  /* Wobbling is accepted and moves material along the axis: with no axial
   * step nothing else moves the marker's centroid from its start (0.28 of L:
   * the slices across the arms' thickness are narrower at the ends). */
  const char *wob = VEE "\"rotation\":{\"revolutions\":3,\"wobble\":{\"ratio\":0.5}},"
                        "\"material\":{\"axial_step\":0},\"initial\":{\"layout\":\"axial_halves\"},"
                        "\"outputs\":[\"centroid\"],\"resolution\":{\"particles\":20000,\"slices\":8},"
                        "\"seed\":5}";
  tm_errors e = {0};
  CHECK(d3_check_errors(wob, &e) == 0, "a wobbling V-blender is a valid scene%s%s",
        e.count ? ": " : "", e.count ? e.items[0].detail : "");
  tm_errors_free(&e);
  cJSON *d = d3_run(wob, 0, NULL);
  CHECK(d != NULL, "wobbling V-blender runs");
  if (d) {
    double cf = d3_num(d, "/summary/centroid_final"), nw = d3_num(d, "/summary/wobbling_avalanches");
    double c0 = d3_num(d, "/series/centroid/points/0/1");
    CHECK(nw > 30 && cf > c0 + 0.1, "wobbles (%g) carry the marker along the axis: centroid %.4f -> %.4f",
          nw, c0, cf);
    CHECK(d3_num(d, "/summary/slice_fill_max_z") < 5,
          "slices keep their fill while wobbling (max |z| %.2f)", d3_num(d, "/summary/slice_fill_max_z"));
    cJSON_Delete(d);
  }
  const char *still = VEE "\"rotation\":{\"revolutions\":3},\"material\":{\"axial_step\":0},"
                          "\"initial\":{\"layout\":\"axial_halves\"},\"outputs\":[\"centroid\"],"
                          "\"resolution\":{\"particles\":20000,\"slices\":8},\"seed\":5}";
  d = d3_run(still, 0, NULL);
  if (d) {
    CHECK(d3_num(d, "/summary/centroid_final") == d3_num(d, "/series/centroid/points/0/1"),
          "control without wobbling: centroid stays at %.4f", d3_num(d, "/summary/centroid_final"));
    cJSON_Delete(d);
  }
  /* Wobbling while the legs are apart (f = 0.3 from about 110 to 350 degrees
   * turned, both legs holding material from about 250): each leg's pile
   * tilts on its own; particles still follow the piles slice by slice and
   * leg by leg. */
  st = run_state(VEE30 "\"rotation\":{\"revolutions\":0.75,\"wobble\":{\"ratio\":2}},"
                     "\"material\":{\"axial_step\":0.005},\"initial\":{\"layout\":\"axial_halves\"},"
                     "\"outputs\":[\"centroid\"],\"resolution\":{\"particles\":40000,\"slices\":8},"
                     "\"seed\":7}");
  CHECK(st != NULL, "wobbling V-blender runs to apex up");
  if (st) {
    double v = 0, vref = 0;
    for (int s = 0; s < st->ns; s++) {
      v += st->vm[2 * s] + st->vm[2 * s + 1];
      vref += st->a_ref[s];
    }
    double chi = leg_chi2(st);
    CHECK(fabs(v - vref) < 1e-9 * vref, "wobbling keeps the bed's volume (rel. %.2g)",
          fabs(v - vref) / vref);
    CHECK(st->vee_leg_wobbles >= 3 && chi < 2.5,
          "apex up while wobbling: %ld wobbles tilted each leg's pile on its own; particles per "
          "slice and leg follow the piles (chi2/dof %.2f)",
          st->vee_leg_wobbles, chi);
    CHECK(st->fails == 0, "no placement failures (%ld)", st->fails);
    tm_engine_drum3d.destroy(st);
  }
  checkpoint_round_trip();
  /* Thread-count invariance for the new kernels (9 blocks of particles). */
  const char *big = VEE "\"rotation\":{\"revolutions\":1,\"wobble\":{\"ratio\":0.5}},"
                        "\"material\":{\"axial_step\":0.005},\"initial\":{\"layout\":\"side_by_side\"},"
                        "\"outputs\":[\"interface\",\"profiles\"],\"resolution\":{\"particles\":140000,"
                        "\"slices\":8},\"seed\":9}";
  cJSON *d1 = d3_run(big, 1, NULL), *d2 = d3_run(big, 2, NULL);
  if (d1 && d2) {
    cJSON_DeleteItemFromObject(d1, "cost");
    cJSON_DeleteItemFromObject(d2, "cost");
    char *a = cJSON_PrintUnformatted(d1), *b = cJSON_PrintUnformatted(d2);
    CHECK(a && b && strcmp(a, b) == 0, "V-blender with wobbling: same document at 1 and 2 threads");
    free(a);
    free(b);
  } else {
    CHECK(0, "V-blender runs at 1 and 2 threads");
  }
  cJSON_Delete(d1);
  cJSON_Delete(d2);
  printf("%s\n", check_failures ? "FAILED" : "all passed");
  return check_failures ? 1 : 0;
}
