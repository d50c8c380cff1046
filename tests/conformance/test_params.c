/* The parameter tables against the schemas (issue #12 item 1). For every
 * registered engine with a table (engine/param.h), each row is checked
 * against schema/engines/NAME.schema.json: type, bounds (open or closed),
 * default (a row without one: the schema states none) and choices; every
 * scalar leaf of the schema must have a row; and the engine's own validate
 * (no schema in front of it) refuses a value beyond each row's bounds at the
 * row's pointer, with the bound in its message. An engine without a table
 * yet is listed, not failed.
 *
 * Arrays: a row's "*" segment (the species' fields) is checked against the
 * array's `items` schema, and the schema's leaves are walked into items that
 * are objects (lists of numbers - vertices, angles, times - are read as
 * lists, not rows); the reader is exercised at item 0. Conditional fields (a
 * bent_star's arms, baffles, a radius distribution's kind, the paper's kd):
 * the schema check is the same (the field's own schema, found by its pointer
 * through properties, items and $ref), and the row's `when` fields are
 * merged into the table's minimal scene before its bounds are exercised, so
 * the reader does read it. An engine whose set has a base (hybrid: dem) is
 * checked with the base's rows as well, against its own schema. */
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
/* Engine schemas referred to by another ("dem.schema.json#/properties/species"). */
static cJSON *g_docs[8];
static char g_doc_names[8][64];

static const cJSON *doc_named(const char *ref, size_t len) {
  if (len >= 17 && strncmp(ref + len - 17, "scene.schema.json", 17) == 0) return g_scene;
  char name[64];
  snprintf(name, sizeof name, "%.*s", (int)len, ref);
  int i = 0;
  for (; i < 8 && g_docs[i]; i++)
    if (strcmp(g_doc_names[i], name) == 0) return g_docs[i];
  if (i == 8) return NULL;
  char path[96];
  snprintf(path, sizeof path, "engines/%s", name);
  const char *text = tm_schema_text(path);
  g_docs[i] = text ? cJSON_Parse(text) : NULL;
  snprintf(g_doc_names[i], sizeof g_doc_names[i], "%s", name);
  return g_docs[i];
}

/* Follows $ref (within a document, into the scene schema or into a sibling
 * engine schema) to the schema itself; *doc becomes the document it lives in. */
static const cJSON *deref(const cJSON *s, const cJSON **doc) {
  for (int hops = 0; s && hops < 8; hops++) {
    const char *ref = tm_json_str(s, "/$ref", NULL, NULL);
    if (!ref) return s;
    const char *hash = strchr(ref, '#');
    if (hash != ref) *doc = doc_named(ref, hash ? (size_t)(hash - ref) : strlen(ref));
    s = hash && *doc ? tm_json_at(*doc, hash + 1) : NULL;
  }
  return s;
}

/* The schema of the property at a scene pointer: properties all the way. */
static const cJSON *prop_schema(const cJSON *root, const char *pointer) {
  const cJSON *s = root, *doc = root;
  char buf[160];
  snprintf(buf, sizeof buf, "%s", pointer);
  for (char *tok = strtok(buf, "/"); tok && s; tok = strtok(NULL, "/")) {
    const cJSON *at = deref(s, &doc);
    s = deref(strcmp(tok, "*") == 0
                  ? cJSON_GetObjectItemCaseSensitive(at, "items")
                  : cJSON_GetObjectItemCaseSensitive(
                        cJSON_GetObjectItemCaseSensitive(at, "properties"), tok),
              &doc);
  }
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
    CHECK_STR(tm_json_str(s, "/default", "(none)", NULL),
              p->def_choice ? p->def_choice : "(none)");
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
    /* into the items of an array of objects (the species) */
    const cJSON *idoc = cdoc, *items = deref(cJSON_GetObjectItemCaseSensitive(c, "items"), &idoc);
    if (cJSON_GetObjectItemCaseSensitive(items, "properties")) {
      snprintf(ptr, sizeof ptr, "%s/%s/*", path, c0->string);
      check_leaves(eng, idoc, items, ptr, t, n);
    }
  }
}

/* Merges object `add` into `into` (objects field by field, anything else
 * replaced). */
static void merge(cJSON *into, const cJSON *add) {
  const cJSON *a;
  cJSON_ArrayForEach(a, add) {
    cJSON *old = cJSON_GetObjectItemCaseSensitive(into, a->string);
    if (cJSON_IsObject(old) && cJSON_IsObject(a)) merge(old, a);
    else if (old) cJSON_ReplaceItemInObjectCaseSensitive(into, a->string, cJSON_Duplicate(a, 1));
    else cJSON_AddItemToObject(into, a->string, cJSON_Duplicate(a, 1));
  }
}

/* tm_json_put, and through arrays that exist ("/species/0/density"). */
static void put(cJSON *sc, const char *ptr, const cJSON *v) {
  char parent[160];
  const char *slash = strrchr(ptr, '/');
  snprintf(parent, sizeof parent, "%.*s", (int)(slash - ptr), ptr);
  cJSON *at = (cJSON *)tm_json_at(sc, parent);
  if (strstr(ptr, "/0/") && cJSON_IsObject(at)) {
    cJSON_DeleteItemFromObjectCaseSensitive(at, slash + 1);
    cJSON_AddItemToObject(at, slash + 1, cJSON_Duplicate(v, 1));
  } else {
    tm_json_put(sc, ptr, v);
  }
}

/* The engine's own validate refuses a value beyond each bound, at the row. */
static void check_reader(const tm_engine_ops *e, const cJSON *base, const tm_param *p) {
  char ptr[160]; /* the row's pointer at item 0 */
  const char *star = strstr(p->pointer, "/*");
  if (star) snprintf(ptr, sizeof ptr, "%.*s/0%s", (int)(star - p->pointer), p->pointer, star + 2);
  else snprintf(ptr, sizeof ptr, "%s", p->pointer);
  for (int side = 0; side < 2; side++) {
    cJSON *v = NULL;
    char bound[40] = "\""; /* what the message must state: the bound, or a choice */
    if (p->type == TM_PARAM_ENUM) {
      if (side) break;
      v = cJSON_CreateString("nonesuch");
      snprintf(bound, sizeof bound, "\"%s\"", p->choices[0]);
    } else {
      double b = side ? p->hi : p->lo;
      if (!isfinite(b)) continue;
      if (p->type == TM_PARAM_INT) snprintf(bound, sizeof bound, "%ld", (long)b);
      else snprintf(bound, sizeof bound, "%g", b);
      bool open = side ? p->hi_open : p->lo_open;
      double out = side ? (open ? b : b + 1) : (open ? b : b - 1);
      v = cJSON_CreateNumber(out);
    }
    cJSON *sc = cJSON_Duplicate(base, 1);
    if (p->when) {
      cJSON *w = cJSON_Parse(p->when);
      CHECK(cJSON_IsObject(w), "%s %s: `when` is not a JSON object", e->name, p->pointer);
      if (w) merge(sc, w);
      cJSON_Delete(w);
    }
    put(sc, ptr, v);
    tm_errors errs = { 0 };
    e->validate(sc, &errs);
    bool at = false;
    for (size_t i = 0; i < errs.count; i++)
      at |= strcmp(errs.items[i].pointer, ptr) == 0 && strstr(errs.items[i].detail, bound);
    CHECK(at, "%s %s = %s: the reader does not refuse it there stating %s", e->name, ptr,
          cJSON_IsString(v) ? v->valuestring
          : side            ? "beyond the upper bound"
                            : "below the lower bound",
          bound);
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
    const tm_param_set *set = tm_param_set_of(all[k]->name);
    cJSON *base = set->minimal ? cJSON_Parse(set->minimal) : cJSON_CreateObject();
    CHECK(cJSON_IsObject(base), "%s: the minimal scene is not a JSON object", all[k]->name);
    if (!cJSON_IsObject(base)) continue;
    cJSON_AddStringToObject(base, "engine", all[k]->name);
    /* its own rows, then those of the engine whose scene it reads as well */
    const tm_param_set *shared = set->base ? tm_param_set_of(set->base) : NULL;
    CHECK(!set->base || shared, "%s: its base %s has no table", all[k]->name,
          set->base ? set->base : "");
    int m = n + (shared ? shared->count : 0);
    tm_param *rows = malloc((size_t)m * sizeof *rows);
    memcpy(rows, t, (size_t)n * sizeof *rows);
    if (shared) memcpy(rows + n, shared->rows, (size_t)shared->count * sizeof *rows);
    for (int i = 0; i < m; i++) {
      check_row(all[k]->name, root, &rows[i]);
      check_reader(all[k], base, &rows[i]);
    }
    check_leaves(all[k]->name, root, root, "", rows, m);
    if (shared)
      printf("%s: %d own parameters and %d of %s checked against %s\n", all[k]->name, n,
             shared->count, set->base, path);
    else
      printf("%s: %d parameters checked against %s\n", all[k]->name, n, path);
    free(rows);
    cJSON_Delete(base);
    cJSON_Delete(root);
  }
  CHECK(tables > 0, "no engine has a parameter table");
  cJSON_Delete(g_scene);
  for (int i = 0; i < 8; i++) cJSON_Delete(g_docs[i]);
  return check_report("conformance_params");
}
