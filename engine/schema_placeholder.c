/* Placeholder until the embedded-schema validator lands. */
#include "tumbler/schema.h"
tm_status tm_schema_validate(const cJSON *scene, tm_errors *errs) { (void)scene; (void)errs; return TM_OK; }
const char *tm_schema_scene_text(void) { return "{}"; }
