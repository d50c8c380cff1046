/* Observations of a dem run, computed only when the scene asks for them: the
 * Lacey index over cubic sample cells, a radial segregation index, the dynamic
 * angle of repose of the free surface, end-view PNG snapshots coloured by
 * species, and legacy VTK particle files (ParaView opens them). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem_internal.h"
#include "tumbler/dem_observe.h"
#include "tumbler/image.h"

static double vol(double r) { return r * r * r; } /* 4/3 pi cancels out */

double tm_dem_lacey_cell(int n, const double *xr) {
  /* 3 volume-weighted mean diameters: a sample then holds a few of the large
   * particles of a 3:1 bed, not a fraction of one (the number mean is set
   * by the small ones, 27 per large one at equal volume) */
  double sv = 0, svd = 0;
  for (int i = 0; i < n; i++) {
    double r = xr[4 * i + 3], v = vol(r);
    sv += v;
    svd += v * 2 * r;
  }
  return sv > 0 ? 3 * svd / sv : NAN;
}

/* The Lacey index M = (s0^2 - s^2) / (s0^2 - sR^2) of the volume fraction x of
 * species a in the sample cells, each cell weighted by the solid volume V_q it
 * holds (x is a volume fraction, so its natural weight is the volume):
 *   p     = sum V_q x_q / sum V_q                (mean over the sampled cells)
 *   s^2   = sum V_q (x_q - p)^2 / sum V_q
 *   s0^2  = p (1 - p)                            (fully segregated)
 *   sR^2  = p (1 - p) (p w_b + (1 - p) w_a) / Vbar   (random mixture)
 * with w_k = <v^2> / <v> the volume-weighted mean particle volume of
 * component k (a: species a, b: the others) and Vbar the mean solid volume
 * of a sampled cell. sR^2 is the random-mixture variance for unequal sizes
 * of Stange (Chem.-Ing.-Tech. 26, 331, 1954) and Poole, Taylor & Walker
 * (Trans. Instn Chem. Engrs 42, T305, 1964), written with volumes in place of
 * masses: for independent (Poisson) counts N_k = V x_k / <v_k> the linearised
 * fraction dx = ((1-p) dV_a - p dV_b) / V has exactly this variance; for
 * equal sizes it reduces to Lacey's p(1-p)/n with n particles per sample.
 * Cells holding less than a quarter of the fullest cell's solid volume (the
 * free surface, the wall) are not sampled. */
double tm_dem_lacey_index(int n, const double *xr, const int32_t *species, int a,
                          double cell, const double lo[3], const double hi[3],
                          tm_dem_lacey_info *info) {
  if (info) memset(info, 0, sizeof *info);
  if (n < 2 || !(cell > 0)) return NAN;
  double ext[3];
  int nc[3];
  for (int k = 0; k < 3; k++) {
    ext[k] = hi[k] - lo[k];
    if (!(ext[k] > 0)) return NAN;
    nc[k] = (int)ceil(ext[k] / cell);
    if (nc[k] < 1) nc[k] = 1;
  }
  /* a thin slab (less than two cells deep) is sampled through its depth */
  if (ext[2] < 2 * cell) nc[2] = 1;
  size_t ncell = (size_t)nc[0] * nc[1] * nc[2];
  if (ncell > 50000000) return NAN;
  double *acc = calloc(ncell * 2, sizeof(double));
  if (!acc) return NAN;
  double m1[2] = {0, 0}, m2[2] = {0, 0}; /* sum v, sum v^2 of a and b */
  for (int i = 0; i < n; i++) {
    const double *p = xr + 4 * i;
    int ix = (int)floor((p[0] - lo[0]) / cell), iy = (int)floor((p[1] - lo[1]) / cell);
    int iz = nc[2] == 1 ? 0 : (int)floor((p[2] - lo[2]) / cell);
    if (ix < 0 || ix >= nc[0] || iy < 0 || iy >= nc[1] || iz < 0 || iz >= nc[2]) continue;
    size_t q = ((size_t)iz * nc[1] + iy) * nc[0] + ix;
    double v = vol(p[3]);
    int isa = species[i] == a;
    acc[2 * q] += v;
    if (isa) acc[2 * q + 1] += v;
    m1[!isa] += v;
    m2[!isa] += v * v;
  }
  double vmax = 0;
  for (size_t q = 0; q < ncell; q++)
    if (acc[2 * q] > vmax) vmax = acc[2 * q];
  double sv = 0, sva = 0;
  int cells = 0;
  for (size_t q = 0; q < ncell; q++) {
    if (acc[2 * q] <= 0 || acc[2 * q] < 0.25 * vmax) continue;
    sv += acc[2 * q];
    sva += acc[2 * q + 1];
    cells++;
  }
  double pm = sv > 0 ? sva / sv : NAN, var = 0;
  for (size_t q = 0; q < ncell; q++) {
    if (acc[2 * q] <= 0 || acc[2 * q] < 0.25 * vmax) continue;
    double x = acc[2 * q + 1] / acc[2 * q];
    var += acc[2 * q] * (x - pm) * (x - pm);
  }
  free(acc);
  if (cells < 2 || !(m1[0] > 0) || !(m1[1] > 0) || !(pm > 0 && pm < 1)) return NAN;
  var /= sv;
  double vbar = sv / cells, wa = m2[0] / m1[0], wb = m2[1] / m1[1];
  double s0 = pm * (1 - pm), sr = s0 * (pm * wb + (1 - pm) * wa) / vbar;
  double M = (s0 - var) / (s0 - sr);
  if (info) {
    info->cells = cells;
    info->mean = pm;
    info->variance = var;
    info->variance_segregated = s0;
    info->variance_random = sr;
    info->cell = cell;
  }
  return M;
}

double tm_dem_segregation_index(int n, const double *xr, const int32_t *species, int small) {
  if (n < 2) return NAN;
  double cx = 0, cy = 0;
  for (int i = 0; i < n; i++) cx += xr[4 * i], cy += xr[4 * i + 1];
  cx /= n;
  cy /= n;
  double ds = 0, dl = 0, da = 0;
  long ns = 0, nl = 0;
  for (int i = 0; i < n; i++) {
    double d = hypot(xr[4 * i] - cx, xr[4 * i + 1] - cy);
    da += d;
    if (species[i] == small) ds += d, ns++;
    else dl += d, nl++;
  }
  if (!ns || !nl || da <= 0) return NAN;
  da /= n;
  return (dl / nl - ds / ns) / da;
}

double tm_dem_scene_lacey(const tm_dem_scene *c, const tm_dem_system *s) {
  dem_sync((tm_dem_system *)s);
  if (s->n < 2 || c->nspecies < 2) return NAN;
  double R = c->radius, lo[3] = {-R, -R, 0}, hi[3] = {R, R, c->length};
  return tm_dem_lacey_index(s->n, s->xr, s->species, 0, tm_dem_lacey_cell(s->n, s->xr), lo, hi,
                            NULL);
}

double tm_dem_scene_segregation(const tm_dem_scene *c, const tm_dem_system *s) {
  dem_sync((tm_dem_system *)s);
  if (s->n < 2 || c->nspecies < 2) return NAN;
  /* the small species (smallest mean radius; species 0 on a tie) */
  int small = 0;
  for (int k = 1; k < c->nspecies; k++)
    if (c->sp[k].radius < c->sp[small].radius) small = k;
  return tm_dem_segregation_index(s->n, s->xr, s->species, small);
}

double tm_dem_scene_repose_deg(const tm_dem_scene *c, const tm_dem_system *s) {
  (void)c;
  dem_sync((tm_dem_system *)s);
  return tm_dem_bed_repose_deg(s->n, s->xr);
}

double tm_dem_bed_repose_deg(int n, const double *xr) {
  if (n < 10) return NAN;
  double dm = 0, xmin = INFINITY, xmax = -INFINITY;
  for (int i = 0; i < n; i++) {
    const double *p = xr + 4 * i;
    dm += 2 * p[3];
    if (p[0] < xmin) xmin = p[0];
    if (p[0] > xmax) xmax = p[0];
  }
  dm /= n;
  double w = 2 * dm;
  int nb = (int)ceil((xmax - xmin) / w);
  if (nb < 5) return NAN;
  double *top = malloc(sizeof(double) * (size_t)nb);
  if (!top) return NAN;
  for (int b = 0; b < nb; b++) top[b] = -INFINITY;
  for (int i = 0; i < n; i++) {
    const double *p = xr + 4 * i;
    int b = (int)floor((p[0] - xmin) / w);
    if (b >= nb) b = nb - 1;
    if (p[1] + p[3] > top[b]) top[b] = p[1] + p[3];
  }
  /* fit the central 60 % of the surface (the ends meet the wall) */
  int b0 = (int)(0.2 * nb), b1 = (int)ceil(0.8 * nb);
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int k = 0;
  for (int b = b0; b < b1; b++) {
    if (!isfinite(top[b])) continue;
    double x = xmin + (b + 0.5) * w, y = top[b];
    sx += x, sy += y, sxx += x * x, sxy += x * y;
    k++;
  }
  free(top);
  if (k < 3) return NAN;
  double den = k * sxx - sx * sx;
  if (den <= 0) return NAN;
  double slope = (k * sxy - sx * sy) / den;
  return atan(fabs(slope)) * 180 / M_PI;
}

static int cmp_z(const void *a, const void *b, void *ctx) {
  const double *xr = ctx;
  double za = xr[4 * *(const int *)a + 2], zb = xr[4 * *(const int *)b + 2];
  return za < zb ? -1 : za > zb;
}

tm_status tm_dem_scene_snapshot_png(const tm_dem_scene *c, const tm_dem_system *s,
                                    double angle, const char *engine, unsigned char **png,
                                    size_t *size) {
  dem_sync((tm_dem_system *)s);
  tm_dem_bed b = {.n = s->n, .xr = s->xr, .species = s->species, .id = s->tag, .v = s->vm,
                  .angle = angle};
  return tm_dem_bed_snapshot_png(c, &b, engine, png, size);
}

tm_status tm_dem_bed_snapshot_png(const tm_dem_scene *c, const tm_dem_bed *s, const char *engine,
                                  unsigned char **png, size_t *size) {
  double angle = s->angle;
  int W = c->pixels;
  uint8_t *img = malloc((size_t)W * W * 3);
  int *order = malloc(sizeof(int) * (size_t)(s->n ? s->n : 1));
  if (!img || !order) {
    free(img);
    free(order);
    return TM_ENOMEM;
  }
  memset(img, 255, (size_t)W * W * 3);
  double R = c->radius, scale = W / (2.1 * R);
  /* container outline (lab frame: turned by the container angle), in field
   * pixels, drawn over the particles by tm_picture_png */
  int poly = c->shape == TM_DEM_POLYGON || c->shape == TM_DEM_OUTLINE;
  int nv = poly ? c->cross.n : 360;
  double *xy = malloc(sizeof(double) * 2 * (size_t)nv);
  if (!xy) {
    free(img);
    free(order);
    return TM_ENOMEM;
  }
  for (int k = 0; k < nv; k++) {
    tm_vec2 a;
    if (poly) {
      a = tm_vec2_rot(c->cross.v[k], angle);
    } else {
      a.x = R * cos(2 * M_PI * k / nv), a.y = R * sin(2 * M_PI * k / nv);
    }
    xy[2 * k] = (a.x + 1.05 * R) * scale;
    xy[2 * k + 1] = (1.05 * R - a.y) * scale;
  }
  for (int i = 0; i < s->n; i++) order[i] = i;
  qsort_r(order, (size_t)s->n, sizeof(int), cmp_z, (void *)s->xr);
  for (int q = 0; q < s->n; q++) {
    int i = order[q];
    const double *p = s->xr + 4 * i;
    uint8_t rgb[3];
    tm_palette_species(s->species[i], rgb);
    double cx = (p[0] + 1.05 * R) * scale, cy = (1.05 * R - p[1]) * scale, rr = p[3] * scale;
    if (rr < 0.7) rr = 0.7;
    int x0 = (int)floor(cx - rr), x1 = (int)ceil(cx + rr);
    int y0 = (int)floor(cy - rr), y1 = (int)ceil(cy + rr);
    for (int y = y0; y <= y1; y++) {
      if (y < 0 || y >= W) continue;
      for (int x = x0; x <= x1; x++) {
        if (x < 0 || x >= W) continue;
        double dx = x + 0.5 - cx, dy = y + 0.5 - cy, d2 = dx * dx + dy * dy;
        if (d2 > rr * rr) continue;
        /* darker rim so touching particles stay distinguishable */
        double shade = d2 > 0.6 * rr * rr ? 0.7 : 1.0;
        uint8_t *px = img + 3 * ((size_t)y * W + x);
        px[0] = (uint8_t)(rgb[0] * shade);
        px[1] = (uint8_t)(rgb[1] * shade);
        px[2] = (uint8_t)(rgb[2] * shade);
      }
    }
  }
  /* legend: one entry per species (its name, or "species k"), caption: the
   * engine, the container, the fill asked for and the revolution */
  tm_legend_item leg[TM_DEM_MAX_SPECIES];
  char names[TM_DEM_MAX_SPECIES][96];
  int nl = c->nspecies < TM_DEM_MAX_SPECIES ? c->nspecies : TM_DEM_MAX_SPECIES;
  for (int k = 0; k < nl; k++) {
    if (c->sp[k].name[0])
      snprintf(names[k], sizeof names[k], "%s (r %.3g mm)", c->sp[k].name, 1e3 * c->sp[k].radius);
    else
      snprintf(names[k], sizeof names[k], "species %d (r %.3g mm)", k, 1e3 * c->sp[k].radius);
    leg[k].label = names[k];
    tm_palette_species(k, leg[k].rgb);
  }
  const char *shape = c->shape == TM_DEM_CYLINDER ? "cylinder"
                      : c->shape == TM_DEM_SLAB   ? "slab"
                      : c->shape == TM_DEM_POLYGON ? "regular prism"
                                                   : "polygon prism";
  char caption[256];
  snprintf(caption, sizeof caption, "%s \xc2\xb7 %s, radius %.3g m \xc2\xb7 fill %s %.3g \xc2\xb7 %ld particles \xc2\xb7 revolution %.3g",
           engine ? engine : "dem", shape, R,
           c->fill_kind == TM_DEM_FILL_MASS ? "mass fraction" : "level", c->fill_value, (long)s->n,
           fabs(angle) / (2 * M_PI));
  tm_picture pic = {.min_width = 384, .outline = xy, .n_outline = nv, .legend = leg,
                    .n_legend = nl, .caption = caption};
  tm_status st = tm_picture_png(img, W, W, &pic, png, size);
  free(xy);
  free(img);
  free(order);
  return st;
}

/* A growable text buffer for the VTK writer. */
typedef struct {
  char *p;
  size_t n, cap;
  int bad;
} tbuf;

static void tb_printf(tbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void tb_printf(tbuf *b, const char *fmt, ...) {
  if (b->bad) return;
  for (;;) {
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(b->p + b->n, b->cap - b->n, fmt, ap);
    va_end(ap);
    if (k < 0) {
      b->bad = 1;
      return;
    }
    if ((size_t)k < b->cap - b->n) {
      b->n += (size_t)k;
      return;
    }
    size_t cap = 2 * b->cap + (size_t)k + 1024;
    char *q = realloc(b->p, cap);
    if (!q) {
      b->bad = 1;
      return;
    }
    b->p = q;
    b->cap = cap;
  }
}

tm_status tm_dem_vtk(const tm_dem_system *s, unsigned char **out, size_t *size) {
  dem_sync((tm_dem_system *)s);
  tm_dem_bed bed = {.n = s->n, .xr = s->xr, .species = s->species, .id = s->tag, .v = s->vm};
  return tm_dem_bed_vtk(&bed, out, size);
}

/* Without ids the index is the id, without velocities they are zero (the
 * hybrid's bed between avalanches, turning with the container). */
tm_status tm_dem_bed_vtk(const tm_dem_bed *s, unsigned char **out, size_t *size) {
  tbuf b = {malloc(4096), 0, 4096, 0};
  if (!b.p) return TM_ENOMEM;
  int n = s->n;
  tb_printf(&b, "# vtk DataFile Version 3.0\nTumbler dem particles\nASCII\nDATASET POLYDATA\n");
  tb_printf(&b, "POINTS %d double\n", n);
  for (int i = 0; i < n; i++)
    tb_printf(&b, "%.9g %.9g %.9g\n", s->xr[4 * i], s->xr[4 * i + 1], s->xr[4 * i + 2]);
  tb_printf(&b, "VERTICES %d %d\n", n, 2 * n);
  for (int i = 0; i < n; i++) tb_printf(&b, "1 %d\n", i);
  tb_printf(&b, "POINT_DATA %d\nSCALARS radius double 1\nLOOKUP_TABLE default\n", n);
  for (int i = 0; i < n; i++) tb_printf(&b, "%.9g\n", s->xr[4 * i + 3]);
  tb_printf(&b, "SCALARS species int 1\nLOOKUP_TABLE default\n");
  for (int i = 0; i < n; i++) tb_printf(&b, "%d\n", s->species[i]);
  tb_printf(&b, "SCALARS id int 1\nLOOKUP_TABLE default\n");
  for (int i = 0; i < n; i++) tb_printf(&b, "%d\n", s->id ? s->id[i] : i);
  tb_printf(&b, "VECTORS velocity double\n");
  for (int i = 0; i < n; i++) {
    const double *v = s->v ? s->v + 4 * i : (const double[3]){0, 0, 0};
    tb_printf(&b, "%.6g %.6g %.6g\n", v[0], v[1], v[2]);
  }
  if (b.bad) {
    free(b.p);
    return TM_ENOMEM;
  }
  *out = (unsigned char *)b.p;
  *size = b.n;
  return TM_OK;
}
