/* Placeholder for the dem engine until it lands: refuses every scene. */
#include "tumbler/engine.h"

static tm_status v(const cJSON *scene, tm_errors *errs) {
  (void)scene;
  return tm_errors_add(errs, "/engine", "the dem engine is not available yet");
}
static tm_status est(const cJSON *s, tm_estimate *e) { (void)s; (void)e; return TM_EINVAL; }
static tm_status ini(const cJSON *s, void **st, tm_errors *e) { (void)s; (void)st; return v(s, e); }
static int stp(void *st, double *p, tm_errors *e) { (void)st; (void)p; (void)e; return -TM_EINTERNAL; }
static tm_status fin(void *st, tm_result *r, tm_errors *e) { (void)st; (void)r; (void)e; return TM_EINTERNAL; }
static void des(void *st) { (void)st; }

const tm_engine_ops tm_engine_dem = {
    .name = "dem", .title = "dem (not available yet)", .validate = v, .estimate = est,
    .init = ini, .step = stp, .finish = fin, .destroy = des};
