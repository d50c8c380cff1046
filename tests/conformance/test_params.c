/* The parameter tables against the schemas (issue #12 item 1). For every
 * registered engine with a table (engine/param.h), each row is checked
 * against schema/engines/NAME.schema.json: type, bounds (open or closed),
 * default (a row without one: the schema states none) and choices; every
 * scalar leaf of the schema must have a row; and the engine's own validate
 * (no schema in front of it) refuses a value beyond each row's bounds at the
 * row's pointer. An engine without a table yet is listed, not failed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "param.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"
#include "tumbler/schema.h"

/* The scene schema, which engine schemas refer to ("../scene.schema.json#/$defs/fill"). */
static cJSON *g_scene;

/* Follows $ref (within a document or into the scene schema) to the schema
 * itself; *doc becomes the document it lives in. */
static const cJSON *deref(const cJSON *s, const cJSON **doc) {
  for (int hops = 0; s && hops < 8; hops++) {
    const char *ref = tm_json_str(s, "/$ref", NULL, NULL);
    if (!ref) return s;
    const char *hash = strchr(ref, '#');
    if (hash != ref) *doc = g_scene; /* the only other file referred to */
    s = hash && *doc ? tm_json_at(*doc, hash + 1) : NULL;
  }
  return s;
}

/* The schema of the property at a scene pointer: properties all the way. */
static const cJSON *prop_schema(const cJSON *root, const char *pointer) {
  const cJSON *s = root, *doc = root;
  char buf[160];
  snprintf(buf, sizeof buf, "%s", pointer);
  for (char *tok = strtok(buf, "/"); tok && s; tok = strtok(NULL, "/"))
    s = deref(cJSON_GetObjectItemCaseSensitive(
                  cJSON_GetObjectItemCaseSensitive(deref(s, &doc), "properties"), tok),
              &doc);
  return s;
}

static bool num_is(const cJSON *s, const char *key, double v) {
  const cJSON *n = cJSON_GetObjectItemCaseSensitive(s, key);
  return cJSON_IsNumber(n) && n->valuedouble == v;
}

static void check_row(const char *eng, const cJSON *root, const tm_param *p) {
  const cJSON *s = prop_schema(root, p->pointer);
  if (!CHECK(s != NULL, "%s %s: not in the schema", eng, p->pointer)) return;
  const char *type = tm_json_str(s, "/type", "", NULL);
  if (p->type == TM_PARAM_ENUM) {
    const cJSON *en = cJSON_GetObjectItemCaseSensitive(s, "enum");
    int n = 0;
    while (p->choices[n]) n++;
    bool same = cJSON_IsArray(en) && cJSON_GetArraySize(en) == n;
    for (int i = 0; same && i < n; i++) {
      const cJSON *v = cJSON_GetArrayItem(en, i);
      same = cJSON_IsString(v) && strcmp(v->valuestring, p->choices[i]) == 0;
    }
    CHECK(same, "%s %s: choices differ from the schema's enum (same order)", eng, p->pointer);
    CHECK_STR(tm_json_str(s, "/default", "(none)", NULL), p->def_choice);
    return;
  }
  CHECK(strcmp(type, p->type == TM_PARAM_INT ? "integer" : "number") == 0,
        "%s %s: type %s in the schema", eng, p->pointer, type);
  if (isfinite(p->lo))
    CHECK(num_is(s, p->lo_open ? "exclusiveMinimum" : "minimum", p->lo) &&
              !tm_json_at(s, p->lo_open ? "/minimum" : "/exclusiveMinimum"),
          "%s %s: lower bound %s%g differs from the schema", eng, p->pointer,
          p->lo_open ? "(" : "[", p->lo);
  else
    CHECK(!tm_json_at(s, "/minimum") && !tm_json_at(s, "/exclusiveMinimum"),
          "%s %s: the schema has a lower bound the reader lacks", eng, p->pointer);
  if (isfinite(p->hi))
    CHECK(num_is(s, p->hi_open ? "exclusiveMaximum" : "maximum", p->hi) &&
              !tm_json_at(s, p->hi_open ? "/maximum" : "/exclusiveMaximum"),
          "%s %s: upper bound %g%s differs from the schema", eng, p->pointer, p->hi,
          p->hi_open ? ")" : "]");
  else
    CHECK(!tm_json_at(s, "/maximum") && !tm_json_at(s, "/exclusiveMaximum"),
          "%s %s: the schema has an upper bound the reader lacks", eng, p->pointer);
  if (isnan(p->def))
    CHECK(!tm_json_at(s, "/default"), "%s %s: the schema states a default, the table none", eng,
          p->pointer);
  else
    CHECK(num_is(s, "default", p->def), "%s %s: default %g differs from the schema's", eng,
          p->pointer, p->def);
}

/* Every scalar leaf (number, integer, enum) of the schema has a row. */
static void check_leaves(const char *eng, const cJSON *doc, const cJSON *node, const char *path,
                         const tm_param *t, int n) {
  const cJSON *props = cJSON_GetObjectItemCaseSensitive(node, "properties");
  const cJSON *c0;
  cJSON_ArrayForEach(c0, props) {
    const cJSON *cdoc = doc, *c = deref(c0, &cdoc);
    if (!c) continue;
    char ptr[160];
    snprintf(ptr, sizeof ptr, "%s/%s", path, c0->string);
    const char *type = tm_json_str(c, "/type", "", NULL);
    bool leaf = !strcmp(type, "number") || !strcmp(type, "integer") ||
                cJSON_IsArray(cJSON_GetObjectItemCaseSensitive(c, "enum"));
    if (leaf && path[0]) { /* top-level scalars (engine, seed) are the driver's */
      bool found = false;
      for (int i = 0; i < n; i++) found |= strcmp(t[i].pointer, ptr) == 0;
      CHECK(found, "%s %s: in the schema but not in the parameter table", eng, ptr);
    }
    check_leaves(eng, cdoc, c, ptr, t, n);
  }
}

/* The engine's own validate refuses a value beyond each bound, at the row. */
static void check_reader(const tm_engine_ops *e, const cJSON *base, const tm_param *p) {
  for (int side = 0; side < 2; side++) {
    cJSON *v = NULL;
    if (p->type == TM_PARAM_ENUM) {
      if (side) break;
      v = cJSON_CreateString("nonesuch");
    } else {
      double b = side ? p->hi : p->lo;
      if (!isfinite(b)) continue;
      bool open = side ? p->hi_open : p->lo_open;
      double out = side ? (open ? b : b + 1) : (open ? b : b - 1);
      v = cJSON_CreateNumber(out);
    }
    cJSON *sc = cJSON_Duplicate(base, 1);
    tm_json_put(sc, p->pointer, v);
    tm_errors errs = { 0 };
    e->validate(sc, &errs);
    bool at = false;
    for (size_t i = 0; i < errs.count; i++) at |= strcmp(errs.items[i].pointer, p->pointer) == 0;
    CHECK(at, "%s %s = %s: the reader does not refuse it there", e->name, p->pointer,
          cJSON_IsString(v) ? v->valuestring
          : side            ? "beyond the upper bound"
                            : "below the lower bound");
    tm_errors_free(&errs);
    cJSON_Delete(v);
    cJSON_Delete(sc);
  }
}

int main(void) {
  g_scene = cJSON_Parse(tm_schema_text("scene.schema.json"));
  CHECK(g_scene != NULL, "no embedded scene.schema.json");
  const tm_engine_ops *const *all = tm_engines();
  int tables = 0;
  for (int k = 0; all[k]; k++) {
    int n = 0;
    const tm_param *t = tm_param_table(all[k]->name, &n);
    if (!t) {
      printf("%s: no parameter table yet (its reader's defaults and bounds are not checked)\n",
             all[k]->name);
      continue;
    }
    tables++;
    char path[96];
    snprintf(path, sizeof path, "engines/%s.schema.json", all[k]->name);
    cJSON *root = cJSON_Parse(tm_schema_text(path));
    if (!CHECK(root != NULL, "%s: no embedded %s", all[k]->name, path)) continue;
    cJSON *base = cJSON_CreateObject();
    cJSON_AddStringToObject(base, "engine", all[k]->name);
    for (int i = 0; i < n; i++) {
      check_row(all[k]->name, root, &t[i]);
      check_reader(all[k], base, &t[i]);
    }
    check_leaves(all[k]->name, root, root, "", t, n);
    printf("%s: %d parameters checked against %s\n", all[k]->name, n, path);
    cJSON_Delete(base);
    cJSON_Delete(root);
  }
  CHECK(tables > 0, "no engine has a parameter table");
  cJSON_Delete(g_scene);
  return check_report("conformance_params");
}
