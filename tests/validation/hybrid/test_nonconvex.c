/* The hybrid in non-convex containers (issues #9, #10): its geometry in
 * baffled and bent-star outlines against references that do not clip
 * polygons (Monte Carlo counts with the crossing-number point test, lattice
 * beds below known surfaces), then a short hybrid run in a baffled slab whose
 * particles must end inside the outline, pockets included.
 *  - area kept: the surface of a given inclination leaves the asked area of
 *    the outline below it (pockets below the line count), by Monte Carlo;
 *  - the mobile region (wedge + boundary layer) of a non-convex outline: its
 *    area against Monte Carlo and the classifier's lattice count (the clip of
 *    a non-convex outline gains vertices: this also runs the largest outline
 *    the dem reader makes);
 *  - classification: a pocket's contents carried above the surface are
 *    mobile; a particle deep in a submerged pocket is bulk;
 *  - the free surface of a bed whose pockets are full above the surface or
 *    empty below it: the non-convex measure (column tops, outliers dropped)
 *    finds the straight surface within 1 degree. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/engine.h"
#include "tumbler/hybrid.h"
#include "tumbler/json.h"

static int failures;
#define CHECK(c, ...)                                  \
  do {                                                 \
    if (!(c)) {                                        \
      failures++;                                      \
      printf("FAIL %s:%d: ", __FILE__, __LINE__);      \
      printf(__VA_ARGS__);                             \
      printf("\n");                                    \
    }                                                  \
  } while (0)

#define R0 0.05

typedef struct {
  const char *name;
  tm_shape s;
  tm_vec2 base; /* the base circle's centre in the shape frame (baffles) */
  double rb;    /* and its radius */
  int pockets;  /* outward pockets: outside the base circle */
} nc_case;

/* Baffles on a circle as the dem reader builds them (120 circle points),
 * re-centred on the outline's centroid. */
static int baffled(nc_case *k, const char *name, int count, int inward, double width) {
  tm_baffles b;
  memset(&b, 0, sizeof b);
  b.count = count, b.depth = 0.25 * R0, b.width = width * R0, b.inward = inward;
  b.circle_points = 120;
  tm_vec2 v[TM_POLY_MAX];
  int bad = -1;
  const char *why = "";
  int n = tm_baffle_outline(0, R0, &b, v, TM_POLY_MAX, &bad, &why);
  if (n < 3 || !tm_shape_outline_polygon(&k->s, v, n)) return 0;
  tm_vec2 c;
  tm_polygon_area(v, n, &c);
  k->name = name, k->base.x = -c.x, k->base.y = -c.y, k->rb = R0, k->pockets = !inward;
  return 1;
}

static int star(nc_case *k, const char *name, double bend) {
  tm_vec2 v[TM_POLY_MAX];
  const char *why = "";
  int n = tm_bent_star_outline(5, R0, 0.6 * R0, bend, v, 2 * TM_POLY_MAX / 3, &why);
  if (n < 3 || !tm_shape_outline_polygon(&k->s, v, n)) return 0;
  k->name = name, k->pockets = 0;
  return 1;
}

static unsigned long long lcg = 12345;
static double urand(void) {
  lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
  return (double)(lcg >> 11) / 9007199254740992.0;
}

static int in_pocket(const nc_case *k, double x, double y) {
  return k->pockets && hypot(x - k->base.x, y - k->base.y) > k->rb;
}

int main(void) {
  static nc_case cases[4];
  int nk = 0;
  nk += baffled(&cases[nk], "3 out", 3, 0, 0.2);
  nk += baffled(&cases[nk], "4 out", 4, 0, 0.2);
  nk += baffled(&cases[nk], "4 in", 4, 1, 0.1);
  nk += star(&cases[nk], "bent star", 30);
  CHECK(nk == 4, "built %d of 4 outlines", nk);
  /* convex shapes take the convex path */
  tm_shape c0, h6;
  tm_shape_circle(&c0, R0);
  tm_shape_regular(&h6, 6, R0);
  CHECK(!tm_hybrid_shape_reflex(&c0) && !tm_hybrid_shape_reflex(&h6), "circle/hexagon reflex");
  int cap = 400000;
  double *xr = malloc(sizeof(double) * 4 * cap);
  uint8_t *cls = malloc(cap);
  double worst_fit = 0, worst_centroid = 0;
  for (int q = 0; q < nk; q++) {
    const nc_case *k = &cases[q];
    const tm_shape *s = &k->s;
    CHECK(tm_hybrid_shape_reflex(s), "%s: a reflex corner", k->name);
    for (int it = 0; it < 8; it++) {
      int sense = it % 2 ? 1 : -1;
      double theta = 0.8 * it + 0.3, incl = 27 * M_PI / 180, A = 0.6 * s->area;
      tm_hybrid_line l = tm_hybrid_surface_line(s, theta, sense, incl, A);
      tm_hybrid_line ls = tm_hybrid_surface_line(s, theta, sense, 21 * M_PI / 180, A);
      double depth = 0.006, reach = 0.0015;
      double cd = cos(l.phi), sd = sin(l.phi), cs = cos(ls.phi), ss = sin(ls.phi);
      /* Monte Carlo, 4e5 points in the bounding square: the area below the
       * surface (standard error ~0.3 % of it) and the mobile region (~0.7 %) */
      long below = 0, mob = 0, tot = 400000;
      double Rb = s->radius;
      for (long t = 0; t < tot; t++) {
        tm_vec2 p = {Rb * (2 * urand() - 1), Rb * (2 * urand() - 1)};
        if (!tm_shape_contains(s, p)) continue;
        double hd = cd * p.x + sd * p.y - l.c, hs = cs * p.x + ss * p.y - ls.c;
        if (hd > 0) continue;
        below++;
        if ((hd > hs ? hd : hs) > -depth) mob++;
      }
      double box = 4 * Rb * Rb, mc = box * below / tot, mcm = box * mob / tot;
      /* tolerance: 4 binomial standard errors of the count */
      double se = box * sqrt((double)below / tot * (1 - (double)below / tot) / tot);
      double sem = box * sqrt((double)mob / tot * (1 - (double)mob / tot) / tot);
      CHECK(fabs(mc - A) < 4 * se, "%s theta %.1f: area below %.5g, Monte Carlo %.5g +- %.2g",
            k->name, theta, A, mc, se);
      double am = tm_hybrid_mobile_area(s, &l, &ls, depth);
      CHECK(fabs(am - mcm) < 4 * sem, "%s theta %.1f: mobile area %.5g, Monte Carlo %.5g +- %.2g",
            k->name, theta, am, mcm, sem);
      /* lattice beds (spacing 2r, container frame) below the surface; the
       * pockets above it full (carried up) or below it empty (voids) */
      double r = 2.5e-4;
      for (int variant = 0; variant < 3; variant++) {
        int n = 0, lifted = 0;
        for (double y = -Rb; y <= Rb; y += 2 * r)
          for (double x = -Rb; x <= Rb; x += 2 * r) {
            tm_vec2 p = {x, y};
            if (!tm_shape_contains(s, p) || n >= cap) continue;
            int up = cd * x + sd * y > l.c, pk = in_pocket(k, x, y);
            if (up && !(variant == 1 && pk)) continue;
            if (!up && variant == 2 && pk) continue;
            lifted += up;
            xr[4 * n] = x, xr[4 * n + 1] = y, xr[4 * n + 2] = 0, xr[4 * n + 3] = r;
            n++;
          }
        int nsh = 0, nm = tm_hybrid_classify(n, xr, &l, &ls, depth, reach, cls, &nsh);
        if (variant == 0) {
          double cell = 4 * r * r;
          CHECK(fabs(nm * cell - am) < 0.03 * am, "%s theta %.1f: mobile %d x cell = %.4g, region %.4g",
                k->name, theta, nm, nm * cell, am);
        }
        int bad = 0, deep_bulk = 0, deep = 0;
        for (int i = 0; i < n; i++) {
          const double *p = xr + 4 * i;
          double hd = cd * p[0] + sd * p[1] - l.c, hs = cs * p[0] + ss * p[1] - ls.c;
          if (hd > 0 && cls[i] != TM_HYBRID_MOBILE) bad++;
          if (in_pocket(k, p[0], p[1]) && (hd > hs ? hd : hs) < -depth - reach)
            deep++, deep_bulk += cls[i] == TM_HYBRID_BULK;
        }
        CHECK(bad == 0, "%s theta %.1f: %d particles above the surface not mobile", k->name, theta, bad);
        CHECK(deep_bulk == deep, "%s theta %.1f: %d of %d deep pocket particles bulk", k->name,
              theta, deep_bulk, deep);
        /* the surface (tops: half a cell above the line on average) */
        double cw = 8 * r;
        double f = tm_hybrid_surface_fit_robust(n, xr, theta, sense, cw, 1.5 * cw, NULL);
        double e = fabs(f - incl) * 180 / M_PI;
        if (e > worst_fit) worst_fit = e;
        CHECK(e < 1.0, "%s theta %.1f sense %d variant %d (%d lifted): surface %.2f deg, want 27",
              k->name, theta, sense, variant, lifted, f * 180 / M_PI);
        if (variant > 0 && lifted + (variant == 2)) {
          double b = tm_hybrid_surface_centroid(s, A, n, xr, theta, sense);
          double ec = fabs(b - incl) * 180 / M_PI;
          if (ec > worst_centroid) worst_centroid = ec;
        }
      }
    }
  }
  printf("hybrid_nonconvex: surface error at most %.2f deg (the convex path's centroid measure "
         "on the same beds: up to %.2f deg)\n", worst_fit, worst_centroid);
  free(xr);
  free(cls);

  /* describe() lists the non-convex containers it takes */
  const tm_engine_ops *ops = tm_engine_find("hybrid");
  cJSON *d = ops && ops->describe ? ops->describe() : NULL;
  const cJSON *cs = cJSON_GetObjectItem(d, "containers"), *it;
  int has_poly = 0, has_star = 0;
  cJSON_ArrayForEach(it, cs) {
    has_poly |= cJSON_IsString(it) && !strcmp(it->valuestring, "polygon");
    has_star |= cJSON_IsString(it) && !strcmp(it->valuestring, "bent_star");
  }
  CHECK(has_poly && has_star && cJSON_IsTrue(cJSON_GetObjectItem(d, "baffles")),
        "describe: containers polygon %d, bent_star %d, baffles", has_poly, has_star);
  cJSON_Delete(d);

  /* A short hybrid run in a baffled slab: 3 outward baffles (3 diameters wide
   * and deep), R/d = 10, one layer; the pockets hold particles and no particle leaves the outline. */
  const char *scene =
      "{\"engine\": \"hybrid\","
      " \"species\": [{\"name\": \"a\", \"radius\": 0.00075, \"density\": 2500,"
      "  \"youngs_modulus\": 1e6, \"restitution\": 0.5, \"friction\": 0.5, \"mass_fraction\": 1}],"
      " \"container\": {\"shape\": \"slab\", \"radius\": 0.015, \"length\": 0.0032,"
      "  \"baffles\": {\"count\": 3, \"depth\": 0.3, \"width\": 0.3}},"
      " \"fill\": {\"mass_fraction\": 0.6}, \"rotation\": {\"rpm\": 2, \"revolutions\": 0.25},"
      " \"material\": {\"dynamic_angle\": 29, \"static_angle\": 24},"
      " \"dem\": {\"settle\": {\"max_time\": 0.2}},"
      " \"outputs\": [\"core\", \"repose_angle\", \"vtk\"], \"seed\": 2}";
  cJSON *sc = cJSON_Parse(scene);
  tm_errors e = {0};
  tm_run_opts o = {0};
  o.threads = 1;
  o.limits = tm_limits_default();
  tm_result res;
  tm_result_init(&res);
  tm_status st = tm_run(sc, &o, &res, &e);
  CHECK(st == TM_OK, "baffled slab run: %s %s", e.count ? e.items[0].pointer : "",
        e.count ? e.items[0].detail : "");
  if (st == TM_OK) {
    const cJSON *av = tm_json_at(res.doc, "/summary/hybrid/avalanches");
    const cJSON *fr = tm_json_at(res.doc, "/summary/hybrid/dem_fraction_mean");
    const cJSON *core = tm_json_at(res.doc, "/summary/core_bed_fraction");
    const cJSON *np = tm_json_at(res.doc, "/cost/particles");
    int navs = av ? (int)av->valuedouble : 0;
    /* 0.25 revolution at delta = 5 deg is about 18 avalanches if every one
     * flowed back to the static angle; fewer when they flow further */
    CHECK(navs >= 4 && navs <= 40, "avalanches %d", navs);
    CHECK(fr && fr->valuedouble > 0 && fr->valuedouble < 1, "dem_fraction_mean %g",
          fr ? fr->valuedouble : NAN);
    CHECK(core && core->valuedouble >= 0 && core->valuedouble <= 1, "core_bed_fraction %g",
          core ? core->valuedouble : NAN);
    /* the measured surface stays near the material's angles (the repose
     * series is the column-top fit, so a few degrees of noise) */
    const cJSON *pts = tm_json_at(res.doc, "/series/repose_angle/points"), *p;
    int nrep = 0, off = 0;
    /* the settled bed starts flat: from the first avalanche on */
    const cJSON *fa = cJSON_GetArrayItem(tm_json_at(res.doc, "/series/dem_fraction/points"), 0);
    double rev0 = fa ? cJSON_GetArrayItem(fa, 0)->valuedouble : 0;
    cJSON_ArrayForEach(p, pts) {
      double a = cJSON_GetArrayItem(p, 1)->valuedouble;
      if (cJSON_GetArrayItem(p, 0)->valuedouble <= rev0) continue;
      nrep++;
      if (!(a > 10 && a < 40)) {
        off++;
        printf("repose angle %.2f deg at revolution %.4f\n", a, cJSON_GetArrayItem(p, 0)->valuedouble);
      }
    }
    CHECK(nrep > 5 && off == 0, "repose angle: %d of %d samples outside 10-40 deg", off, nrep);
    /* the final bed from the VTK (lab frame at the final container angle) */
    nc_case k;
    memset(&k, 0, sizeof k);
    tm_baffles b;
    memset(&b, 0, sizeof b);
    b.count = 3, b.depth = 0.3 * 0.015, b.width = 0.3 * 0.015, b.circle_points = 120;
    tm_vec2 v[TM_POLY_MAX];
    int bad = -1;
    const char *why = "";
    int nv = tm_baffle_outline(0, 0.015, &b, v, TM_POLY_MAX, &bad, &why);
    tm_vec2 cen;
    tm_polygon_area(v, nv, &cen);
    tm_shape_outline_polygon(&k.s, v, nv);
    k.base.x = -cen.x, k.base.y = -cen.y, k.rb = 0.015, k.pockets = 1;
    const tm_artifact *vt = NULL;
    for (size_t i = 0; i < res.n_artifacts; i++)
      if (strstr(res.artifacts[i].name, ".vtk")) vt = &res.artifacts[i];
    CHECK(vt != NULL, "a VTK artifact");
    if (vt) {
      char *txt = malloc(vt->size + 1);
      memcpy(txt, vt->data, vt->size);
      txt[vt->size] = 0;
      char *q = strstr(txt, "POINTS ");
      int n = q ? atoi(q + 7) : 0;
      CHECK(np && n == (int)np->valuedouble, "VTK holds %d particles of %g", n,
            np ? np->valuedouble : NAN);
      double ang = -2 * M_PI * 0.25; /* cw: the container turned by -0.25 rev */
      double ca = cos(-ang), sa = sin(-ang);
      q = q ? strchr(q, '\n') + 1 : txt;
      int outside = 0, pocket = 0;
      for (int i = 0; i < n; i++) {
        double x = strtod(q, &q), y = strtod(q, &q);
        strtod(q, &q);
        /* back into the container frame */
        tm_vec2 pc = {ca * x - sa * y, sa * x + ca * y};
        if (!tm_shape_contains(&k.s, pc)) outside++;
        if (in_pocket(&k, pc.x, pc.y)) pocket++;
      }
      CHECK(outside == 0, "%d particles outside the baffled outline", outside);
      /* three pockets of 0.3 R x 0.3 R (3 diameters square) hold ~9
       * particles each when full: at least one pocket's worth is in them */
      CHECK(pocket >= 5, "%d particles in the pockets", pocket);
      printf("hybrid_nonconvex: baffled slab: %d particles, %d avalanches, %d in the pockets, "
             "core %.3f\n", n, navs, pocket, core ? core->valuedouble : NAN);
      free(txt);
    }
  }
  tm_result_free(&res);
  tm_errors_free(&e);
  cJSON_Delete(sc);
  printf("hybrid_nonconvex: %d failures\n", failures);
  return failures ? 1 : 0;
}
