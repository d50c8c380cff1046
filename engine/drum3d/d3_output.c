/* drum3d outputs computed on request only: axial concentration profiles,
 * the radial interfacial length of every slice (particles binned on a grid of
 * about one particle per cell), and PNG snapshots (an axial section through
 * the axis and three cross-sections, in the lab frame). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "d3_engine.h"
#include "tumbler/image.h"

cJSON *d3_profile(const d3_state *st, double rev) {
  int nb = st->cfg.prof_bins;
  double *cnt = calloc(2 * (size_t)nb + 1, sizeof *cnt);
  if (!cnt)
    return NULL;
  double *mk = cnt + nb, *zc = cnt;
  for (size_t i = 0; i < st->n; i++) {
    int b = st->z ? d3_slice_of(st->z[i], st->L / nb, nb) : 0;
    cnt[b] += 1;
    if (st->sp[i])
      mk[b] += 1;
  }
  cJSON *o = cJSON_CreateObject();
  if (!o) {
    free(cnt);
    return NULL;
  }
  cJSON_AddNumberToObject(o, "revolutions", rev);
  cJSON_AddNumberToObject(o, "at_revolutions", st->clock);
  cJSON_AddItemToObject(o, "particles", cJSON_CreateDoubleArray(cnt, nb));
  for (int b = 0; b < nb; b++)
    mk[b] = cnt[b] > 0 ? mk[b] / cnt[b] : 0;
  cJSON_AddItemToObject(o, "marker_fraction", cJSON_CreateDoubleArray(mk, nb));
  for (int b = 0; b < nb; b++)
    zc[b] = (b + 0.5) / nb;
  cJSON_AddItemToObject(o, "z", cJSON_CreateDoubleArray(zc, nb));
  free(cnt);
  return o;
}

/* Particle indices grouped by slice (counting sort, stable: index order). */
static size_t *group_by_slice(const d3_state *st, size_t *start) {
  size_t *idx = malloc(st->n * sizeof *idx);
  if (!idx)
    return NULL;
  memset(start, 0, ((size_t)st->ns + 1) * sizeof *start);
  for (size_t i = 0; i < st->n; i++)
    start[(st->z ? d3_slice_of(st->z[i], st->dz, st->ns) : 0) + 1]++;
  for (int s = 0; s < st->ns; s++)
    start[s + 1] += start[s];
  size_t *fill = malloc(((size_t)st->ns + 1) * sizeof *fill);
  if (!fill) {
    free(idx);
    return NULL;
  }
  memcpy(fill, start, ((size_t)st->ns + 1) * sizeof *fill);
  for (size_t i = 0; i < st->n; i++)
    idx[fill[st->z ? d3_slice_of(st->z[i], st->dz, st->ns) : 0]++] = i;
  free(fill);
  return idx;
}

tm_status d3_interface(const d3_state *st, double *per_slice, double *mean) {
  size_t *start = malloc(((size_t)st->ns + 1) * sizeof *start);
  if (!start)
    return TM_ENOMEM;
  size_t *idx = group_by_slice(st, start);
  if (!idx) {
    free(start);
    return TM_ENOMEM;
  }
  double *pairs = calloc(2 * (size_t)st->ns, sizeof *pairs);
  if (!pairs) {
    free(idx);
    free(start);
    return TM_ENOMEM;
  }
  double *score = pairs + st->ns;
  int bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad) if (st->ns > 1 && st->n > 50000)
  for (int s = 0; s < st->ns; s++) {
    size_t m = start[s + 1] - start[s];
    per_slice[s] = 0;
    if (m < 2 || !(st->a_bed[s] > 0))
      continue;
    const d3_section *q = &st->sec[s];
    /* About one particle per cell, so that a random mixture scores 1: each
     * cell shows one particle (the lowest index) and only occupied
     * neighbours count. */
    double hcell = sqrt(st->a_bed[s] / (double)m);
    int gx = (int)ceil((q->xmax - q->xmin) / hcell) + 1;
    int gy = (int)ceil((q->ymax - q->ymin) / hcell) + 1;
    if (gx > 4096)
      gx = 4096;
    if (gy > 4096)
      gy = 4096;
    double hx = (q->xmax - q->xmin) / (gx - 1),
           hy = (q->ymax - q->ymin) / (gy - 1);
    signed char *g = malloc((size_t)gx * gy);
    if (!g) {
      bad++;
      continue;
    }
    memset(g, -1, (size_t)gx * gy);
    for (size_t k = start[s]; k < start[s + 1]; k++) {
      size_t i = idx[k];
      int cx = (int)((st->x[i] - q->xmin) / hx),
          cy = (int)((st->y[i] - q->ymin) / hy);
      if (cx < 0 || cy < 0 || cx >= gx || cy >= gy)
        continue;
      signed char *cell = &g[(size_t)cy * gx + cx];
      if (*cell < 0)
        *cell = (signed char)st->sp[i];
    }
    double np = 0, unlike = 0, occ = 0, mk = 0;
    for (int y = 0; y < gy; y++)
      for (int x = 0; x < gx; x++) {
        signed char a = g[(size_t)y * gx + x];
        if (a < 0)
          continue;
        occ++;
        mk += a;
        if (x + 1 < gx) {
          signed char b = g[(size_t)y * gx + x + 1];
          if (b >= 0) {
            np++;
            unlike += a != b;
          }
        }
        if (y + 1 < gy) {
          signed char b = g[(size_t)(y + 1) * gx + x];
          if (b >= 0) {
            np++;
            unlike += a != b;
          }
        }
      }
    free(g);
    double p = occ > 0 ? mk / occ : 0;
    if (np > 0 && p > 0 && p < 1)
      per_slice[s] = unlike / (2 * p * (1 - p) * np);
    pairs[s] = np;
    score[s] = per_slice[s] * np;
  }
  double sp = 0, ss = 0;
  for (int s = 0; s < st->ns; s++) {
    sp += pairs[s];
    ss += score[s];
  }
  *mean = sp > 0 ? ss / sp : 0;
  free(pairs);
  free(idx);
  free(start);
  return bad ? TM_ENOMEM : TM_OK;
}

/* Rotation from the container frame to the lab frame (gravity -y). */
static double lab_angle(const d3_state *st) {
  if (st->n_rot == 0)
    return 0;
  double lab_normal = M_PI / 2 - st->sgn * st->cfg.theta_s * M_PI / 180;
  return lab_normal - st->phi;
}

static void put(uint8_t *img, int w, int h, int px, int py, int k,
                const uint8_t col[3]) {
  for (int dy = 0; dy < k; dy++)
    for (int dx = 0; dx < k; dx++) {
      int x = px + dx, y = py + dy;
      if (x < 0 || y < 0 || x >= w || y >= h)
        continue;
      memcpy(&img[3 * ((size_t)y * w + x)], col, 3);
    }
}

/* Container mask of a painted background: 1 where the engine painted the
 * inside grey (before any particle is drawn). */
static uint8_t *inside_mask(const uint8_t *img, int w, int h) {
  uint8_t *in = malloc((size_t)w * h);
  if (in)
    for (size_t i = 0; i < (size_t)w * h; i++)
      in[i] = img[3 * i] != 255;
  return in;
}

/* A readable picture (engine/image.c): the field cropped to the container,
 * its outline from the mask `in` (taken over), the axis for the axial
 * section, the colours and a caption. */
static tm_status add_png(const d3_state *st, tm_result *res, const char *name,
                         const uint8_t *img, uint8_t *in, int w, int h,
                         double rev, const char *where, const double *axis) {
  static const char *const shapes[] = {"cylinder", "double cone", "V-blender",
                                       "sphere", "polygonal drum"};
  if (!in)
    return TM_ENOMEM;
  int x0 = w, x1 = -1, y0 = h, y1 = -1;
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++)
      if (in[(size_t)y * w + x]) {
        x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1;
        y0 = y < y0 ? y : y0, y1 = y > y1 ? y : y1;
      }
  if (x1 < 0)
    x0 = y0 = 0, x1 = w - 1, y1 = h - 1;
  /* a few pixels of margin around the container */
  int m = 3;
  x0 = x0 - m < 0 ? 0 : x0 - m, y0 = y0 - m < 0 ? 0 : y0 - m;
  x1 = x1 + m >= w ? w - 1 : x1 + m, y1 = y1 + m >= h ? h - 1 : y1 + m;
  int cw = x1 - x0 + 1, ch = y1 - y0 + 1;
  uint8_t *cimg = malloc(3 * (size_t)cw * ch), *cin = malloc((size_t)cw * ch);
  if (!cimg || !cin) {
    free(cimg);
    free(cin);
    free(in);
    return TM_ENOMEM;
  }
  for (int y = 0; y < ch; y++) {
    memcpy(cimg + 3 * (size_t)y * cw, img + 3 * ((size_t)(y + y0) * w + x0), 3 * (size_t)cw);
    memcpy(cin + (size_t)y * cw, in + (size_t)(y + y0) * w + x0, (size_t)cw);
  }
  free(in);
  double ax[4];
  if (axis) {
    ax[0] = axis[0] - x0, ax[1] = axis[1] - y0;
    ax[2] = axis[2] - x0, ax[3] = axis[3] - y0;
  }
  char caption[256];
  int sh = st->cfg.shape >= 0 && st->cfg.shape <= 4 ? st->cfg.shape : 0;
  snprintf(caption, sizeof caption,
           "drum3d \xc2\xb7 %s \xc2\xb7 fill level %.3g (volume %.3g) "
           "\xc2\xb7 revolution %g \xc2\xb7 %s",
           shapes[sh], st->level, st->mass_fraction, rev, where);
  tm_legend_item leg[3] = {{"species 0", {0}}, {"species 1 (marker)", {0}},
                           {"empty", {225, 225, 225}}};
  tm_palette_species(0, leg[0].rgb);
  tm_palette_species(1, leg[1].rgb);
  tm_picture pic = {.min_width = 384, .inside = cin, .axis = axis ? ax : NULL,
                    .axis_label = axis ? "axis" : NULL, .legend = leg,
                    .n_legend = 3, .caption = caption};
  unsigned char *png = NULL;
  size_t size = 0;
  tm_status s = tm_picture_png(cimg, cw, ch, &pic, &png, &size);
  free(cimg);
  free(cin);
  if (s != TM_OK)
    return s;
  return tm_result_add_artifact(res, name, "image/png", png, size);
}

/* Paints the container (light grey inside, white outside), then particles. */
static tm_status section_png(const d3_state *st, int s, double rho,
                             const size_t *idx, size_t i0, size_t i1,
                             const char *name, double rev, double zf,
                             tm_result *res) {
  int P = st->cfg.pixels;
  uint8_t *img = malloc(3 * (size_t)P * P);
  if (!img)
    return TM_ENOMEM;
  double R = st->rmax * 1.02, hp = 2 * R / P;
  for (int py = 0; py < P; py++)
    for (int px = 0; px < P; px++) {
      tm_vec2 lab = {-R + (px + 0.5) * hp, R - (py + 0.5) * hp};
      tm_vec2 c = tm_vec2_rot(lab, -rho);
      uint8_t v = d3_section_contains(&st->sec[s], c) ? 225 : 255;
      memset(&img[3 * ((size_t)py * P + px)], v, 3);
    }
  uint8_t *in = inside_mask(img, P, P);
  size_t m = i1 - i0;
  double bedpx = st->a_bed[s] / (hp * hp);
  int k = m > 0 ? (int)ceil(sqrt(bedpx / (double)m)) : 1;
  if (k < 1)
    k = 1;
  /* Paint in reverse index order so that the lowest index shows on top. */
  for (size_t q = i1; q > i0; q--) {
    size_t i = idx[q - 1];
    tm_vec2 lab = tm_vec2_rot((tm_vec2){st->x[i], st->y[i]}, rho);
    int px = (int)((lab.x + R) / hp) - k / 2,
        py = (int)((R - lab.y) / hp) - k / 2;
    uint8_t col[3];
    tm_palette_species(st->sp[i] ? 1 : 0, col);
    put(img, P, P, px, py, k, col);
  }
  char where[64];
  if (st->z)
    snprintf(where, sizeof where, "cross-section at z = %.2g L", zf);
  else
    snprintf(where, sizeof where, "cross-section");
  tm_status r = add_png(st, res, name, img, in, P, P, rev, where, NULL);
  free(img);
  return r;
}

tm_status d3_snapshot(const d3_state *st, double rev, tm_result *res) {
  double rho = lab_angle(st);
  size_t *start = malloc(((size_t)st->ns + 1) * sizeof *start);
  if (!start)
    return TM_ENOMEM;
  size_t *idx = group_by_slice(st, start);
  if (!idx) {
    free(start);
    return TM_ENOMEM;
  }
  tm_status r = TM_OK;
  char name[96];
  /* Cross-sections at a quarter, the middle and three quarters. */
  const double at[3] = {0.25, 0.5, 0.75};
  int nsec = st->z ? 3 : 1;
  for (int j = 0; j < nsec && r == TM_OK; j++) {
    double f = st->z ? at[j] : 0.5;
    int s = st->z ? d3_slice_of(f * st->L, st->dz, st->ns) : 0;
    snprintf(name, sizeof name, "section-z%02d-rev%g.png", (int)lround(100 * f),
             rev);
    r = section_png(st, s, rho, idx, start[s], start[s + 1], name, rev, f, res);
  }
  if (r == TM_OK && st->z) {
    /* Axial section: the vertical plane through the axis, z across. */
    int W = st->cfg.pixels;
    double R = st->rmax * 1.02;
    int H = (int)lround(W * 2 * R / st->L);
    if (H < 16)
      H = 16;
    if (H > 4 * W)
      H = 4 * W;
    double hz = st->L / W, hy = 2 * R / H;
    uint8_t *img = malloc(3 * (size_t)W * H);
    if (!img)
      r = TM_ENOMEM;
    if (img) {
      for (int py = 0; py < H; py++)
        for (int px = 0; px < W; px++) {
          int s = d3_slice_of((px + 0.5) * hz, st->dz, st->ns);
          tm_vec2 lab = {0, R - (py + 0.5) * hy};
          uint8_t v = d3_section_contains(&st->sec[s], tm_vec2_rot(lab, -rho))
                          ? 225
                          : 255;
          memset(&img[3 * ((size_t)py * W + px)], v, 3);
        }
      uint8_t *in = inside_mask(img, W, H);
      /* A slab |x_lab| < t holding about three particles per pixel. */
      double vol = 0;
      for (int s = 0; s < st->ns; s++)
        vol += st->a_bed[s] * st->dz;
      double t = 1.5 * vol / ((double)st->n * hz * hy);
      if (t > 0.25 * R)
        t = 0.25 * R;
      for (size_t i = st->n; i > 0; i--) {
        tm_vec2 lab = tm_vec2_rot((tm_vec2){st->x[i - 1], st->y[i - 1]}, rho);
        if (fabs(lab.x) > t)
          continue;
        uint8_t col[3];
        tm_palette_species(st->sp[i - 1] ? 1 : 0, col);
        put(img, W, H, (int)(st->z[i - 1] / hz), (int)((R - lab.y) / hy), 1,
            col);
      }
      snprintf(name, sizeof name, "axial-rev%g.png", rev);
      /* the rotation axis: lab y = 0, along z */
      const double axis[4] = {0, R / hy, W, R / hy};
      r = add_png(st, res, name, img, in, W, H, rev,
                  "axial section through the axis (z across)", axis);
      free(img);
    }
  }
  free(idx);
  free(start);
  return r;
}
