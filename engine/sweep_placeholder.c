/* Placeholder until the sweep driver lands. */
#include "tumbler/sweep.h"
#include "tumbler/json.h"
bool tm_sweep_present(const cJSON *scene) { return tm_json_has(scene, "/sweep"); }
tm_status tm_sweep_check(const tm_engine_ops *eng, const cJSON *scene, tm_estimate *est, tm_errors *errs) {
  (void)eng; (void)scene; (void)est; return tm_errors_add(errs, "/sweep", "sweeps are not available yet"); }
cJSON *tm_sweep_point_scene(const cJSON *scene, double value) { (void)scene; (void)value; return NULL; }
tm_status tm_sweep_run(const tm_engine_ops *eng, const cJSON *scene, const tm_run_opts *opts, tm_result *out, tm_errors *errs) {
  (void)eng; (void)scene; (void)opts; (void)out; return tm_errors_add(errs, "/sweep", "sweeps are not available yet"); }
