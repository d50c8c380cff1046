/* drum3d engine state: the scene as read (d3_cfg) and the run (d3_state):
 * slices of the container along the axis, the particles (structure of
 * arrays, in fixed blocks each with its own GSL generator) and the recorded
 * observations. Private to engine/drum3d/. */
#ifndef TUMBLER_D3_ENGINE_H
#define TUMBLER_D3_ENGINE_H

#include <cjson/cJSON.h>

#include "d3_internal.h"

enum { D3_CYL, D3_CONE, D3_VEE, D3_SPHERE, D3_PRISM };
enum { D3_AXIAL_HALVES, D3_SIDE_BY_SIDE, D3_TOP_BOTTOM };
enum {
  D3_OUT_CENTROID,
  D3_OUT_VARIANCE,
  D3_OUT_PROFILES,
  D3_OUT_INTERFACE,
  D3_OUT_DIFFUSIVITY,
  D3_OUT_SNAPSHOTS,
  D3_OUT_COUNT
};
extern const char *const d3_output_names[D3_OUT_COUNT + 1];

#define D3_MAX_TIMES 1000
#define D3_BLOCK 16384 /* particles per generator block (fixed: determinism)   \
                        */

typedef struct {
  int shape;
  double radius, length, end_radius, angle; /* m, m, m, rad */
  int sides;                                /* regular_polygon (prism) */
  double L;                                 /* axial extent, m */
  bool by_level;
  double level, mass_fraction;
  int direction; /* 0 cw, 1 ccw */
  double revolutions, rpm;
  bool has_rpm;
  double wobble_ratio, wobble_amplitude; /* -, rad */
  bool wobble_swing; /* false: every wobble reverses the tilt; true: the
                        wobbles after one rotational avalanche make one swing */
  double theta_d, theta_s, delta_spread; /* deg */
  double axial_step;                     /* m */
  bool has_diffusivity;
  double axial_diffusivity; /* m^2/s */
  int layout;
  long particles;
  int slices;
  unsigned long seed;
  bool want[D3_OUT_COUNT];
  double *prof_t, *snap_t; /* sorted times, revolutions */
  int nprof, nsnap, prof_bins, pixels;
  bool axial; /* false: a 2-D drum, no axial state is allocated */
} d3_cfg;

tm_status d3_cfg_read(const cJSON *scene, d3_cfg *c, tm_errors *errs);
void d3_cfg_free(d3_cfg *c);

typedef struct {
  d3_cfg cfg;
  int ns;
  double dz, L;
  d3_section *sec;       /* ns cross-sections */
  bool *same_prev;       /* ns: section identical to the previous slice's */
  double *a_ref;         /* ns: bed area at rest (the fill), m^2 */
  double *a_bed;         /* ns: current bed area, m^2 */
  double *c;             /* ns: current surface offsets */
  d3_region *reg;        /* ns scratch: bed regions at rest */
  double *tmp_a, *tmp_b; /* ns scratch (wobble planning) */
  /* A batch of planned events. The geometry of every avalanche depends only
   * on the bed's surfaces, never on where the particles are, so a batch of
   * events is planned serially and then applied block by block in one
   * parallel sweep (one barrier per batch, and each block stays in cache). */
  int batch, nev;    /* capacity, events planned */
  /* A planned batch is applied over several steps when it is large: blocks
   * [0, b_next) have had every event of it (issue #12: a step's work is
   * bounded by particle moves, so cancellation is checked within ~0.1 s at
   * any particle count). clock0 is the clock before the batch. */
  size_t b_next;
  double clock0;
  uint8_t *ev_kind;  /* batch: 0 rotational, 1 wobbling */
  tm_vec2 *ev_n;     /* batch: new surface normal (rotational) or normal */
  double *ev_t;      /* batch: clock after the event, revolutions */
  double *ev_c;      /* batch x ns: new offsets, or c_to (wobbling) */
  double *ev_w;      /* batch x ns: upper-wedge areas, or gained cdf */
  d3_region *ev_reg; /* batch x ns: lower wedges, or gained layers */
  double level, mass_fraction;
  double phi;      /* current surface normal angle, container frame */
  int sgn;         /* +1: phi grows at each avalanche (cw), -1 (ccw) */
  double delta;    /* mean avalanche step, rad */
  double sigma;    /* axial step, m */
  double rps;      /* revolutions per second (0 without rpm) */
  double wedge_p0; /* wedge fraction of the first avalanche */
  /* particles */
  size_t n;
  double *x, *y, *z; /* z == NULL in a 2-D run */
  uint8_t *sp;       /* 1 = marker */
  size_t nb;
  gsl_rng **rng; /* nb block generators */
  gsl_rng *grng; /* avalanche-level draws (delta spread) */
  d3_acc *acc;   /* nb x batch */
  size_t nmark;
  double msum, msum2; /* marker sum z, sum z^2 */
  double asum, asum0; /* every particle: sum z, and at the start */
  /* clock and protocol */
  double clock;      /* revolutions (time in revolution periods) */
  double next_delta; /* the step of the next rotational avalanche, rad */
  long n_rot, n_wob, moves, fails;
  double wob_credit;
  int wob_pending, wob_sign;
  int wob_group, wob_index; /* swing: wobbles in this group, done so far */
  double var_added;         /* sum over rotational avalanches of p sigma^2 */
  double *w_sum; /* ns: upper-wedge area summed over rotational avalanches */
  double p_sum;
  /* records (every event) */
  double *rec_t, *rec_c, *rec_v;
  double *rec_f; /* marker centroid less the bed's own centroid shift (the
                    wobble tilts the fill profile); what D is fitted to */
  size_t nrec, caprec;
  long rec_stride, rec_skip; /* thinning of the records (see record()) */
  int prof_done, snap_done;
  double next_iface;
  cJSON *profiles;    /* array, built as times pass */
  cJSON *iface;       /* series points [rev, mean interface] */
  double *iface_last; /* ns, last per-slice interface */
  tm_result *snaps;   /* artifacts are kept here until finish */
  double rmax;        /* radius of the container about its axis, m */
  /* V-blender only (NULL otherwise): each leg of a slice holds its own pile
   * while the surface misses the junction (index 2s + k, leg k). */
  double *vm;          /* 2ns: pile areas, m^2 (vm[2s] + vm[2s+1] = a_bed[s]) */
  double *vc;          /* 2ns: pile surface offsets */
  double *vtmp;        /* 4ns scratch (planning) */
  uint8_t *vsplit;     /* ns: 1 while the slice holds two separate piles */
  tm_vec2 *vjoin;      /* 2ns: ends of the junction segment of each slice */
  d3_vee_plan *ev_vee; /* batch x ns: the V-blender's event plans */
  /* rotational avalanches per slice with a bed; of those, with two separate
   * non-empty piles after it, and with a spill; wobbles with a pool per leg */
  long vee_slice_events, vee_split_events, vee_spills, vee_leg_wobbles;
} d3_state;

/* Outputs (d3_output.c). */
cJSON *d3_profile(const d3_state *st, double rev);
tm_status d3_interface(const d3_state *st, double *per_slice, double *mean);
tm_status d3_snapshot(const d3_state *st, double rev, tm_result *res);

#endif
