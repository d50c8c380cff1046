/* Problem documents and the tm_status -> HTTP status table. */
#include "problem.h"

#include <stdio.h>

static const struct {
  tm_status st;
  int http;
  const char *slug;
  const char *title;
} table[] = {
    {TM_OK, 200, "ok", "OK"},
    {TM_EINVAL, 422, "invalid-scene", "Invalid scene"},
    {TM_ELIMIT, 422, "limit-exceeded", "Scene exceeds a configured limit"},
    {TM_ENOMEM, 503, "out-of-memory", "Out of memory"},
    {TM_ECANCELED, 409, "cancelled", "Cancelled"},
    {TM_EUNSTABLE, 500, "unstable", "Numerical instability"},
    {TM_EIO, 500, "io-error", "Input/output error"},
    {TM_EINTERNAL, 500, "internal", "Internal error"},
};

static int row_of(tm_status st) {
  for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
    if (table[i].st == st) return (int)i;
  return (int)(sizeof table / sizeof table[0]) - 1;
}

int srv_http_status_of(tm_status st) { return table[row_of(st)].http; }

cJSON *srv_problem_new(int status, const char *slug, const char *title,
                       const char *detail) {
  cJSON *p = cJSON_CreateObject();
  if (!p) return NULL;
  char type[160];
  snprintf(type, sizeof type, "%s%s", SRV_PROBLEM_BASE, slug);
  cJSON_AddStringToObject(p, "type", type);
  cJSON_AddStringToObject(p, "title", title);
  cJSON_AddNumberToObject(p, "status", status);
  cJSON_AddStringToObject(p, "detail", detail ? detail : title);
  return p;
}

void srv_problem_add_errors(cJSON *p, const tm_errors *errs) {
  cJSON *arr = cJSON_AddArrayToObject(p, "errors");
  for (size_t i = 0; errs && i < errs->count; i++) {
    cJSON *e = cJSON_CreateObject();
    cJSON_AddStringToObject(e, "pointer", errs->items[i].pointer);
    cJSON_AddStringToObject(e, "detail", errs->items[i].detail);
    cJSON_AddItemToArray(arr, e);
  }
  if (errs && errs->dropped)
    cJSON_AddNumberToObject(p, "errors_dropped", (double)errs->dropped);
}

cJSON *srv_problem_from_check(tm_status st, const tm_errors *errs) {
  int r = row_of(st == TM_ELIMIT ? TM_ELIMIT : TM_EINVAL);
  char detail[512];
  size_t n = errs ? errs->count + errs->dropped : 0;
  if (n == 1)
    snprintf(detail, sizeof detail, "%s: %s",
             errs->items[0].pointer[0] ? errs->items[0].pointer : "(document)",
             errs->items[0].detail);
  else
    snprintf(detail, sizeof detail, "%zu fields are invalid; see errors", n);
  if (st == TM_ELIMIT && n != 1)
    snprintf(detail, sizeof detail, "the scene exceeds %zu configured limits; see errors", n);
  cJSON *p = srv_problem_new(table[r].http, table[r].slug, table[r].title, detail);
  if (p) srv_problem_add_errors(p, errs);
  return p;
}
