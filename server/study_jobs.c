/* See study_jobs.h. */
#include "study_jobs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "problem.h"
#include "status.h"
#include "tumbler/json.h"

static int refuse(cJSON **problem, const char *pointer, const char *detail) {
  tm_errors e = {0};
  tm_errors_add(&e, pointer, "%s", detail);
  *problem = srv_problem_from_check(TM_EINVAL, &e);
  tm_errors_free(&e);
  return -1;
}

int srv_study_resolve(srv_store *store, const char *body, size_t len, char **out,
                      cJSON **problem) {
  *out = NULL;
  *problem = NULL;
  cJSON *doc = cJSON_ParseWithLength(body, len);
  const cJSON *kind = doc ? cJSON_GetObjectItemCaseSensitive(doc, "study") : NULL;
  const cJSON *jobs = doc ? cJSON_GetObjectItemCaseSensitive(doc, "jobs") : NULL;
  if (!cJSON_IsString(kind) || strcmp(kind->valuestring, "boundary_layer_fit") != 0 || !jobs) {
    cJSON_Delete(doc);
    return 0; /* nothing to resolve (or not JSON: the caller's parser says so) */
  }
  int rc = -1;
  char ptr[64], msg[300];
  if (cJSON_GetObjectItemCaseSensitive(doc, "data")) {
    rc = refuse(problem, "/jobs", "give either data or jobs, not both");
    goto done;
  }
  int n = cJSON_IsArray(jobs) ? cJSON_GetArraySize(jobs) : -1;
  if (n < 2 || n > 64) {
    rc = refuse(problem, "/jobs", "must be an array of 2 to 64 ids of successful jobs whose "
                "results have fill.level and summary.core_fraction");
    goto done;
  }
  cJSON *data = cJSON_CreateArray();
  cJSON *ids = cJSON_CreateArray();
  for (int k = 0; k < n; k++) {
    const cJSON *id = cJSON_GetArrayItem(jobs, k);
    snprintf(ptr, sizeof ptr, "/jobs/%d", k);
    int64_t seq = 0;
    char state[16] = "";
    cJSON *info = cJSON_IsString(id) ? srv_job_status(store, id->valuestring, &seq, state)
                                     : NULL;
    cJSON_Delete(info);
    cJSON *res = info && strcmp(state, "successful") == 0 ? srv_store_result(store, seq, NULL)
                                                          : NULL;
    double f = tm_json_num(res, "/fill/level", -1, NULL);
    double c = tm_json_num(res, "/summary/core_fraction", -1, NULL);
    if (!res || f <= 0 || c < 0) {
      snprintf(msg, sizeof msg, "%s",
               !cJSON_IsString(id) ? "must be a job id"
               : !info             ? "there is no such job"
               : !res              ? "the job has not succeeded"
                                   : "the job's result has no fill.level and "
                                     "summary.core_fraction (run it with the core output)");
      cJSON_Delete(res);
      cJSON_Delete(data);
      cJSON_Delete(ids);
      rc = refuse(problem, ptr, msg);
      goto done;
    }
    cJSON *p = cJSON_CreateObject();
    cJSON_AddNumberToObject(p, "fill", f);
    cJSON_AddNumberToObject(p, "core_fraction", c);
    cJSON_AddItemToArray(data, p);
    cJSON_AddItemToArray(ids, cJSON_CreateString(id->valuestring));
    cJSON_Delete(res);
  }
  cJSON_DeleteItemFromObjectCaseSensitive(doc, "jobs");
  cJSON_AddItemToObject(doc, "data", data);
  cJSON_AddItemToObject(doc, "source_jobs", ids);
  *out = cJSON_PrintUnformatted(doc);
  rc = *out ? 0 : -1;
  if (!*out) *problem = srv_problem_new(500, "internal", "Internal error", "out of memory");
done:
  cJSON_Delete(doc);
  return rc;
}
