/* Private interface between the study core (study.c) and the kinds (one file
 * each: sweep in engine/sweep.c, optimum.c, ...). A kind proposes children
 * with study_add() from its next() and reads the kept results with
 * study_doc(). */
#ifndef TM_STUDY_IMPL_H
#define TM_STUDY_IMPL_H

#include "tumbler/json.h"
#include "tumbler/study.h"

typedef struct {
  const char *name;
  /* Checks the body's own options (not the scene); *max_children gets the
   * most children it can run and *proto a scene typical of them (malloc'd,
   * used for the cost estimate; NULL: the base scene). */
  tm_status (*check)(const cJSON *body, int *max_children, cJSON **proto,
                     tm_errors *errs);
  /* Reads the options into *data. */
  tm_status (*create)(tm_study *s, void **data, tm_errors *errs);
  /* Proposes the next batch with study_add (none: the study is done). Called
   * only when every child issued so far is back and none failed. */
  tm_status (*next)(tm_study *s, void *data);
  /* The analysis. */
  tm_status (*finish)(tm_study *s, void *data, tm_result *out, tm_errors *errs);
  /* Children expected in all (for progress). */
  int (*expected)(const tm_study *s, const void *data);
  void (*destroy)(void *data);
  /* A series the kind reads (kept with the child's result; NULL: none). */
  const char *keep_series;
} study_kind;

extern const study_kind tm_study_kind_sweep;
extern const study_kind tm_study_kind_optimum;
extern const study_kind tm_study_kind_boundary_layer;
extern const study_kind tm_study_kind_work_precision;
extern const study_kind tm_study_kind_precession;

/* The body (the study's own copy) and its base scene. */
const cJSON *study_body(const tm_study *s);
const cJSON *study_base(const tm_study *s);
/* Adds a child (ownership of scene taken, also on failure). */
tm_status study_add(tm_study *s, cJSON *scene);
/* The kept result of child i (summary, fill, error, cost, outputs, status,
 * study: everything but series, except the kind's keep_series), NULL if not
 * back or failed. */
const cJSON *study_doc(const tm_study *s, int i);
tm_status study_status(const tm_study *s, int i);
const char *study_message(const tm_study *s, int i);

/* "fill.level" -> "/fill/level"; false on an empty or malformed path. */
bool study_dotted_to_pointer(const char *dotted, char *out, size_t n);
/* A copy of base without "sweep", with the number at pointer set to value,
 * and seed + seed_offset when seed_offset > 0 (base seed 1 when absent).
 * NULL on allocation failure or a path that cannot be set. */
cJSON *study_scene_at(const cJSON *base, const char *pointer, double value,
                      int seed_offset);
/* The seed of replicate 0: the scene's own, else 1. */
double study_base_seed(const cJSON *scene);
/* Sums every numeric member of the children's cost into cost (their total
 * work), their cpu_seconds into points_cpu_seconds (wall times overlap),
 * and each member's largest value into cost.max; marks
 * the children's outputs as computed. */
void study_total_cost(const tm_study *s, tm_result *out);
/* Snaps v to 12 significant digits (0.05 + 2 * 0.05 prints as 0.15). */
double study_snap(double v);

#endif
