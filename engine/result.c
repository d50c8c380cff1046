/* Result documents: series, artifacts and the list of computed outputs. */
#include <stdlib.h>
#include <string.h>
#include <stdio.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

tm_status tm_result_init(tm_result *r) {
  memset(r, 0, sizeof *r);
  r->doc = cJSON_CreateObject();
  return r->doc ? TM_OK : TM_ENOMEM;
}

void tm_result_free(tm_result *r) {
  if (!r) return;
  cJSON_Delete(r->doc);
  for (size_t i = 0; i < r->n_artifacts; i++) free(r->artifacts[i].data);
  free(r->artifacts);
  memset(r, 0, sizeof *r);
}

cJSON *tm_result_series(tm_result *r, const char *name, const char *x_label,
                        const char *y_label) {
  cJSON *series = tm_json_obj(r->doc, "series");
  if (!series) return NULL;
  cJSON *s = cJSON_GetObjectItemCaseSensitive(series, name);
  if (!s) {
    s = cJSON_AddObjectToObject(series, name);
    if (!s) return NULL;
    cJSON_AddStringToObject(s, "x", x_label);
    cJSON_AddStringToObject(s, "y", y_label);
    cJSON_AddArrayToObject(s, "points");
  }
  return cJSON_GetObjectItemCaseSensitive(s, "points");
}

void tm_series_add(cJSON *points, double x, double y) {
  if (!points) return;
  double xy[2] = {x, y};
  cJSON *pt = cJSON_CreateDoubleArray(xy, 2);
  if (pt) cJSON_AddItemToArray(points, pt);
}

tm_status tm_result_add_artifact(tm_result *r, const char *name,
                                 const char *type, unsigned char *data,
                                 size_t size) {
  if (r->n_artifacts == r->cap_artifacts) {
    size_t cap = r->cap_artifacts ? r->cap_artifacts * 2 : 4;
    tm_artifact *a = realloc(r->artifacts, cap * sizeof *a);
    if (!a) {
      free(data);
      return TM_ENOMEM;
    }
    r->artifacts = a;
    r->cap_artifacts = cap;
  }
  tm_artifact *a = &r->artifacts[r->n_artifacts++];
  memset(a, 0, sizeof *a);
  snprintf(a->name, sizeof a->name, "%s", name);
  snprintf(a->type, sizeof a->type, "%s", type);
  a->data = data;
  a->size = size;
  return TM_OK;
}

void tm_result_mark_output(tm_result *r, const char *name) {
  cJSON *outs = cJSON_GetObjectItemCaseSensitive(r->doc, "outputs");
  if (!outs) outs = cJSON_AddArrayToObject(r->doc, "outputs");
  cJSON *o;
  cJSON_ArrayForEach(o, outs) {
    if (cJSON_IsString(o) && strcmp(o->valuestring, name) == 0) return;
  }
  /* On a failed allocation the item is freed, not leaked. */
  cJSON *item = outs ? cJSON_CreateString(name) : NULL;
  if (item && !cJSON_AddItemToArray(outs, item)) cJSON_Delete(item);
}
