/* engine/schema.c: the JSON Schema 2020-12 subset interpreter. A table of
 * (schema, document) pairs covers every keyword, each bad document with the
 * exact JSON pointer expected and the words that say what would be accepted;
 * then the embedded scene schema's common fields, the lint of every embedded
 * schema, the examples in schema/examples/, the guards against hostile
 * documents, and concurrent use. */
#include <dirent.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdlib.h>
#include <time.h>

#include "tumbler/engine.h"
#include "schema_lint.h"
#include "tumbler/schema.h"
#include "../check.h"

typedef struct {
  const char *schema;   /* JSON text, or "ref:NAME" for an embedded schema */
  const char *doc;      /* JSON text */
  const char *pointer;  /* of the first error; NULL if the document is valid */
  const char *says;     /* substring of the first error's detail */
  int count;            /* expected number of errors (0: do not check) */
} vcase;

#define SHAPES                                                                                \
  "{\"oneOf\": [{\"properties\": {\"shape\": {\"const\": \"circle\"}, \"radius\": "            \
  "{\"type\": \"number\"}}, \"required\": [\"shape\"], \"additionalProperties\": false},"       \
  "{\"properties\": {\"shape\": {\"const\": \"regular_polygon\"}, \"sides\": {\"type\": "       \
  "\"integer\", \"minimum\": 3, \"maximum\": 12}, \"radius\": {\"type\": \"number\"}},"          \
  "\"required\": [\"shape\", \"sides\"], \"additionalProperties\": false}]}"
#define DT "{\"anyOf\": [{\"type\": \"number\", \"exclusiveMinimum\": 0}, {\"const\": \"auto\"}]}"
#define IFTHEN                                                                                \
  "{\"if\": {\"properties\": {\"kind\": {\"const\": \"a\"}}, \"required\": [\"kind\"]},"       \
  "\"then\": {\"required\": [\"x\"]}, \"else\": {\"required\": [\"y\"]}}"
#define PROPS "{\"properties\": {\"radius\": {}, \"sides\": {}}, \"additionalProperties\": false}"

/* A result in the shape of DESIGN.md "Result", with fields an engine added. */
#define RESULT_OK                                                                             \
  "{\"job\": \"j1\", \"engine\": \"geometric\", \"status\": \"successful\", \"label\": \"t\","    \
  "\"fill\": {\"level\": 0.25, \"mass_fraction\": 0.1955}, \"summary\": {\"efficiency\": 0.63,"     \
  "\"rate_per_rev\": null, \"core_fraction\": 0, \"fit\": {\"r2\": 0.998, \"model\": \"exp\","       \
  "\"k\": 3.1}, \"wedges\": {\"count\": 45}}, \"series\": {\"interface\": {\"x\": \"revolutions\","   \
  "\"y\": \"interface\", \"points\": [[0, 0.02], [1, null]]}}, \"sweep\": {\"parameter\":"          \
  "\"fill.level\", \"metric\": \"efficiency\", \"points\": [{\"value\": 0.25, \"summary\":"       \
  "{\"efficiency\": 0.63}, \"fill\": {\"level\": 0.25, \"mass_fraction\": 0.1955}}],"             \
  "\"optimum\": {\"value\": 0.25, \"efficiency\": 0.63}, \"maxima\": [0.25], \"minima\": [],"     \
  "\"core_onset\": null}, \"cost\": {\"wall_seconds\": 0.8, \"cpu_seconds\": 1.5, \"cells\": 65536,"\
  "\"steps\": 360, \"grid\": \"256x256\"}, \"error\": {\"estimate\": 0.01, \"method\": \"seeds\"},"  \
  "\"outputs\": [\"interface\"], \"artifacts\": [{\"name\": \"snapshot-rev2.png\", \"type\":"     \
  "\"image/png\", \"size\": 1234, \"href\": \"/jobs/j1/artifacts/snapshot-rev2.png\"}],"          \
  "\"extra\": [1, \"engines add fields\"]}"
#define RESULT_WITH(field) "{\"engine\": \"dem\", \"status\": \"failed\", " field "}"

static const vcase cases[] = {
    /* type */
    {"{\"type\": \"number\"}", "1.5", NULL, NULL, 0},
    {"{\"type\": \"number\"}", "\"x\"", "", "is \"x\"; must be a number", 1},
    {"{\"type\": \"integer\"}", "2.5", "", "is 2.5; must be an integer", 1},
    {"{\"type\": \"integer\"}", "4.0", NULL, NULL, 0},
    {"{\"type\": \"integer\", \"minimum\": 3, \"maximum\": 12}", "13", "",
     "is 13; must be an integer in [3, 12]", 1},
    {"{\"type\": \"integer\", \"minimum\": 3}", "\"a\"", "", "must be an integer >= 3", 1},
    {"{\"type\": [\"number\", \"null\"]}", "null", NULL, NULL, 0},
    {"{\"type\": [\"number\", \"null\"]}", "true", "", "is true; must be a number or null", 1},
    {"{\"type\": [\"number\", \"null\"], \"minimum\": 0}", "\"x\"", "", "is \"x\"; must be a number >= 0 or null", 1},
    {"{\"type\": [\"number\", \"null\"], \"minimum\": 0}", "-2", "", "is -2; must be a number >= 0", 1},
    {"{\"type\": \"boolean\"}", "0", "", "is 0; must be true or false", 1},
    {"{\"type\": \"object\"}", "[]", "", "is an array; must be an object", 1},
    {"{\"type\": \"number\"}", "1e999", "", "is not a finite number", 1},
    /* numeric bounds (ignored for non-numbers) */
    {"{\"exclusiveMinimum\": 0, \"maximum\": 1}", "0", "", "is 0; must be a number in (0, 1]", 1},
    {"{\"exclusiveMinimum\": 0, \"maximum\": 1}", "1", NULL, NULL, 0},
    {"{\"exclusiveMaximum\": 90}", "90", "", "is 90; must be a number < 90", 1},
    {"{\"minimum\": 0}", "-1", "", "is -1; must be a number >= 0", 1},
    {"{\"minimum\": 0}", "\"str\"", NULL, NULL, 0},
    /* strings: lengths in code points */
    {"{\"type\": \"string\", \"maxLength\": 3}", "\"abcd\"", "",
     "has 4 characters; must be a string of at most 3 characters", 1},
    {"{\"minLength\": 2}", "\"\xc3\xa9\"", "", "has 1 characters; must be a string of at least 2", 1},
    {"{\"maxLength\": 2}", "\"\xc3\xa9\xc3\xa9\"", NULL, NULL, 0},
    /* enum and const (JSON equality) */
    {"{\"enum\": [\"cw\", \"ccw\"]}", "\"cwx\"", "", "is \"cwx\"; must be one of \"cw\", \"ccw\"", 1},
    {"{\"const\": \"geometric\"}", "\"dem\"", "", "is \"dem\"; must be \"geometric\"", 1},
    {"{\"enum\": [1, \"a\", null]}", "null", NULL, NULL, 0},
    {"{\"enum\": [1, \"a\", null]}", "1.0", NULL, NULL, 0},
    {"{\"const\": {\"a\": [1, 2]}}", "{\"a\": [1, 2]}", NULL, NULL, 0},
    {"{\"const\": {\"a\": [1, 2]}}", "{\"a\": [2, 1]}", "", "must be an object", 1},
    /* objects */
    {"{\"type\": \"object\", \"required\": [\"radius\"], \"properties\": {\"radius\": {\"type\": "
     "\"number\", \"exclusiveMinimum\": 0}}}",
     "{}", "/radius", "required field missing; must be a number > 0", 1},
    {PROPS, "{\"radus\": 1}", "/radus",
     "unknown field; did you mean \"radius\"? accepted fields are: radius, sides", 1},
    {PROPS, "{\"zzz\": 1}", "/zzz", "unknown field; accepted fields are: radius, sides", 1},
    {PROPS, "{\"sides\": 1, \"radius\": 2}", NULL, NULL, 0},
    {"{\"additionalProperties\": {\"type\": \"number\"}}", "{\"a\": 1, \"b\": \"x\"}", "/b",
     "must be a number", 1},
    {"{\"properties\": {\"a/b\": {\"type\": \"number\"}}}", "{\"a/b\": \"x\"}", "/a~1b",
     "must be a number", 1},
    {"{\"properties\": {\"m~n\": {\"type\": \"number\"}}}", "{\"m~n\": \"x\"}", "/m~0n",
     "must be a number", 1},
    {"{\"type\": \"object\"}", "{\"seed\": 1, \"seed\": 2}", "/seed", "more than once", 1},
    {"{\"properties\": {\"x\": false}}", "{\"x\": 1}", "/x", "not allowed", 1},
    {"{\"properties\": {\"container\": {\"properties\": {\"vertices\": {\"type\": \"array\", "
     "\"items\": {\"type\": \"array\", \"items\": {\"type\": \"number\"}, \"minItems\": 2, "
     "\"maxItems\": 2}}}}}}",
     "{\"container\": {\"vertices\": [[0, 0], [1, \"x\"], [1]]}}", "/container/vertices/1/1",
     "is \"x\"; must be a number", 2},
    /* arrays */
    {"{\"minItems\": 3}", "[1]", "", "has 1 item; must be an array of at least 3 items", 1},
    {"{\"maxItems\": 2}", "[1, 2, 3]", "", "has 3 items; must be an array of at most 2 items", 1},
    {"{\"minItems\": 2, \"maxItems\": 2}", "[1]", "", "of exactly 2 items", 1},
    {"{\"uniqueItems\": true}", "[\"a\", \"b\", \"a\"]", "/2", "repeats item 0 (\"a\")", 1},
    {"{\"uniqueItems\": true}", "[1, 1.0]", "/1", "repeats item 0", 1},
    {"{\"uniqueItems\": true}", "[{\"a\": 1}, {\"a\": 2}, {\"a\": 1}]", "/2", "repeats item 0", 1},
    {"{\"uniqueItems\": true}", "[1, \"1\", true, null, [1], {\"1\": 1}]", NULL, NULL, 0},
    {"{\"prefixItems\": [{\"type\": \"number\"}, {\"type\": \"string\"}], \"items\": false}",
     "[1, \"a\", 3]", "/2", "unexpected item; the array takes at most 2 items", 1},
    {"{\"prefixItems\": [{\"type\": \"number\"}, {\"type\": \"string\"}]}", "[1, 2]", "/1",
     "must be a string", 1},
    {"{\"prefixItems\": [{\"type\": \"string\"}], \"items\": {\"type\": \"number\"}}",
     "[\"a\", 1, \"b\"]", "/2", "must be a number", 1},
    /* anyOf / oneOf: one combined message for scalars, else the best branch */
    {DT, "\"fast\"", "", "is \"fast\"; must be a number > 0 or \"auto\"", 1},
    {DT, "-1", "", "is -1; must be a number > 0 or \"auto\"", 1},
    {DT, "\"auto\"", NULL, NULL, 0},
    {"{\"anyOf\": [{\"type\": \"object\", \"properties\": {\"a\": {}}}, {\"type\": \"object\"}]}",
     "3", "", "is 3; must be an object", 1}, /* the same phrase once */
    {"{\"anyOf\": [{\"type\": \"number\", \"minimum\": 0}, {\"type\": \"number\"}]}", "\"x\"", "",
     "is \"x\"; must be a number >= 0 or a number", 1},
    {DT, "0.5", NULL, NULL, 0},
    {SHAPES, "{\"shape\": \"regular_polygon\", \"sides\": 20}", "/sides",
     "is 20; must be an integer in [3, 12]", 1},
    {SHAPES, "{\"shape\": \"regular_polygon\"}", "/sides", "required field missing", 1},
    {SHAPES, "{\"shape\": \"circle\", \"radius\": \"x\"}", "/radius", "must be a number", 1},
    {SHAPES, "{\"shape\": \"circle\", \"sides\": 4}", "/sides", "unknown field", 1},
    {SHAPES, "{\"shape\": \"circle\", \"radius\": 0.1}", NULL, NULL, 0},
    {"{\"oneOf\": [{\"type\": \"number\"}, {\"type\": \"integer\"}]}", "3", "",
     "must match exactly one alternative, but matches both a number and an integer", 1},
    /* not */
    {"{\"not\": {\"const\": \"x\"}}", "\"x\"", "", "must not be \"x\"", 1},
    {"{\"not\": {\"required\": [\"a\", \"b\"]}}", "{\"a\": 1, \"b\": 1}", "",
     "must not have both \"a\" and \"b\"; give only one of them", 1},
    {"{\"not\": {\"required\": [\"a\", \"b\"]}}", "{\"a\": 1}", NULL, NULL, 0},
    {"{\"not\": {\"properties\": {\"a\": {\"const\": 1}}, \"required\": [\"a\"]}}", "{\"a\": 1}", "",
     "matches a form that is excluded here", 1},
    {"{\"not\": {\"required\": [\"a\", \"b\", \"c\"]}}", "{\"a\": 1, \"b\": 1, \"c\": 1}", "",
     "must not have all of the fields \"a\", \"b\", \"c\"", 1},
    /* if / then / else: the branch's errors are reported directly */
    {IFTHEN, "{\"kind\": \"a\"}", "/x", "required field missing", 1},
    /* a "required" in a branch names what the enclosing "properties" accept */
    {"{\"properties\": {\"shape\": {}, \"sides\": {\"type\": \"integer\", \"minimum\": 3}},"
     "\"if\": {\"properties\": {\"shape\": {\"const\": \"p\"}}, \"required\": [\"shape\"]},"
     "\"then\": {\"required\": [\"sides\"]}}",
     "{\"shape\": \"p\"}", "/sides", "required field missing; must be an integer >= 3", 1},
    {IFTHEN, "{\"kind\": \"b\"}", "/y", "required field missing", 1},
    {IFTHEN, "{}", "/y", "required field missing", 1},
    {IFTHEN, "{\"kind\": \"a\", \"x\": 1}", NULL, NULL, 0},
    {"{\"allOf\": [{\"minimum\": 0}, {\"maximum\": 1}]}", "2", "", "is 2; must be a number <= 1", 1},
    /* $ref: local, relative into the embedded files, absolute, broken */
    {"{\"$defs\": {\"pos\": {\"type\": \"number\", \"exclusiveMinimum\": 0}}, \"properties\": "
     "{\"r\": {\"$ref\": \"#/$defs/pos\"}}}",
     "{\"r\": -1}", "/r", "is -1; must be a number > 0", 1},
    {"{\"properties\": {\"f\": {\"$ref\": \"scene.schema.json#/$defs/fill_level\"}}}",
     "{\"f\": 2}", "/f", "is 2; must be a number in (0, 1]", 1},
    {"{\"$ref\": \"engines/../scene.schema.json#/$defs/direction\"}", "\"up\"", "",
     "is \"up\"; must be one of \"cw\", \"ccw\"", 1},
    {"{\"$ref\": \"https://tumbler.example/schema/scene.schema.json#/$defs/rpm\"}", "0", "",
     "is 0; must be a number in (0, 10000]", 1},
    {"{\"$ref\": \"#/$defs/nope\"}", "1", "", "does not resolve", 1},
    {"false", "1", "", "not allowed", 1},
    {"true", "{\"anything\": [1]}", NULL, NULL, 0},
    /* the shared definitions of scene.schema.json */
    {"ref:scene.schema.json#/$defs/fill", "{\"level\": 0.2, \"mass_fraction\": 0.1}", "",
     "must not have both \"level\" and \"mass_fraction\"; give only one of them", 1},
    {"ref:scene.schema.json#/$defs/fill", "{\"level\": 0}", "/level",
     "is 0; must be a number in (0, 1]", 1},
    {"ref:scene.schema.json#/$defs/fill", "{\"levle\": 0.2}", "/levle", "did you mean \"level\"", 1},
    {"ref:scene.schema.json#/$defs/fill", "{\"mass_fraction\": 0.5}", NULL, NULL, 0},
    {"ref:scene.schema.json#/$defs/fill", "{}", NULL, NULL, 0},
    {"ref:scene.schema.json#/$defs/sweep", "{\"parameter\": \"fill.level\", \"from\": 0.1, \"to\": 0.5}",
     "/step", "required field missing; must be a number > 0", 1},
    {"ref:scene.schema.json#/$defs/sweep",
     "{\"parameter\": \"fill.level\", \"values\": [0.1], \"from\": 0}", "/from",
     "unknown field; accepted fields are: parameter, metric, values", 1},
    {"ref:scene.schema.json#/$defs/sweep", "{\"parameter\": \"fill.level\", \"values\": []}",
     "/values", "has 0 items; must be an array of 1 to 1000 items", 1},
    {"ref:scene.schema.json#/$defs/sweep", "{\"parameter\": \"fill.level\", \"values\": [0.1, 0.2]}",
     NULL, NULL, 0},
    {"ref:scene.schema.json#/$defs/sweep",
     "{\"parameter\": \"fill.level\", \"from\": 0.1, \"to\": 0.5, \"step\": 0.1, \"metric\": \"rate_per_rev\"}",
     NULL, NULL, 0},
    {"ref:scene.schema.json#/$defs/polygon", "[[0, 0], [1, 0], [0]]", "/2",
     "has 1 item; must be an array of exactly 2 items", 1},
    /* result.schema.json: strict on the contract keys, open to additions */
    {"ref:result.schema.json", RESULT_OK, NULL, NULL, 0},
    {"ref:result.schema.json", "{\"engine\": \"geometric\"}", "/status", "required field missing", 1},
    {"ref:result.schema.json", "{\"engine\": \"geometric\", \"status\": \"done\"}", "/status",
     "is \"done\"; must be one of \"accepted\", \"running\", \"successful\", \"failed\", \"dismissed\"", 1},
    {"ref:result.schema.json", RESULT_WITH("\"summary\": {\"efficiency\": \"high\"}"),
     "/summary/efficiency", "is \"high\"; must be a number or null", 1},
    {"ref:result.schema.json", RESULT_WITH("\"summary\": {\"regime\": \"rolling\", \"fit\": 1}"),
     "/summary/fit", "is 1; must be an object", 1},
    {"ref:result.schema.json", RESULT_WITH("\"fill\": {\"level\": 1.5}"), "/fill/level",
     "is 1.5; must be a number in [0, 1]", 1},
    {"ref:result.schema.json", RESULT_WITH("\"series\": {\"interface\": {\"points\": [[0, 1], [2]]}}"),
     "/series/interface/points/1", "of exactly 2 items", 1},
    {"ref:result.schema.json", RESULT_WITH("\"series\": {\"interface\": {\"x\": \"rev\"}}"),
     "/series/interface/points", "required field missing", 1},
    {"ref:result.schema.json", RESULT_WITH("\"artifacts\": [{\"type\": \"image/png\"}]"),
     "/artifacts/0/name", "required field missing", 1},
    {"ref:result.schema.json", RESULT_WITH("\"cost\": {\"wall_seconds\": -1}"), "/cost/wall_seconds",
     "must be a number >= 0 or null", 1},
    {"ref:result.schema.json", RESULT_WITH("\"sweep\": {\"parameter\": \"fill.level\", \"points\": [{\"summary\": {}}]}"),
     "/sweep/points/0/value", "required field missing; must be a number", 1},
    {"ref:result.schema.json", RESULT_WITH("\"outputs\": [\"core\", \"core\"]"), "/outputs/1",
     "repeats item 0", 1},
};

static tm_status run_case(const vcase *c, tm_errors *e) {
  cJSON *doc = cJSON_Parse(c->doc);
  tm_status st;
  if (!doc) return tm_errors_add(e, "", "test document does not parse: %s", c->doc);
  if (strncmp(c->schema, "ref:", 4) == 0) {
    st = tm_schema_validate_ref(c->schema + 4, doc, e);
  } else {
    cJSON *s = cJSON_Parse(c->schema);
    if (!s) {
      cJSON_Delete(doc);
      return tm_errors_add(e, "", "test schema does not parse: %s", c->schema);
    }
    st = tm_schema_validate_with(s, doc, e);
    cJSON_Delete(s);
  }
  cJSON_Delete(doc);
  return st;
}

static void dump(const char *what, const tm_errors *e) {
  fprintf(stderr, "  %s: %zu error(s)\n", what, e->count);
  for (size_t i = 0; i < e->count; i++)
    fprintf(stderr, "    \"%s\": %s\n", e->items[i].pointer, e->items[i].detail);
}

static void test_table(void) {
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    const vcase *c = &cases[i];
    tm_errors e = {0};
    tm_status st = run_case(c, &e);
    int before = check_failures;
    if (!c->pointer) {
      CHECK(st == TM_OK);
      CHECK(e.count == 0);
    } else {
      CHECK(st == TM_EINVAL);
      CHECK(e.count >= 1);
      if (e.count >= 1) {
        CHECK_STR(e.items[0].pointer, c->pointer);
        CHECK_HAS(e.items[0].detail, c->says);
      }
      if (c->count) CHECK((int)e.count == c->count);
    }
    if (check_failures != before) {
      fprintf(stderr, "  case %zu: schema %s\n  document %s\n", i, c->schema, c->doc);
      dump("got", &e);
    }
    tm_errors_free(&e);
  }
}

static const char *find_error(const tm_errors *e, const char *pointer) {
  for (size_t i = 0; i < e->count; i++)
    if (strcmp(e->items[i].pointer, pointer) == 0) return e->items[i].detail;
  return NULL;
}

/* The common top-level fields of scene.schema.json. With an unknown engine no
 * engine schema applies, so these isolate the common part. */
typedef struct {
  const char *doc, *pointer, *says;
} scase;
static const scase scene_cases[] = {
    {"{}", "/engine", "required field missing; must be one of \"geometric\", \"drum3d\", \"dem\""},
    {"{\"engine\": \"nonesuch\"}", "/engine",
     "is \"nonesuch\"; must be one of \"geometric\", \"drum3d\", \"dem\""},
    {"{\"engine\": 3}", "/engine", "is 3; must be one of"},
    {"{\"engine\": \"x\", \"seed\": -1}", "/seed", "is -1; must be an integer in [0, 4294967295]"},
    {"{\"engine\": \"x\", \"seed\": 1.5}", "/seed", "must be an integer"},
    {"{\"engine\": \"x\", \"outputs\": [\"core\", \"core\"]}", "/outputs/1", "repeats item 0"},
    {"{\"engine\": \"x\", \"outputs\": \"core\"}", "/outputs", "must be an array"},
    {"{\"engine\": \"x\", \"outputs\": [\"\"]}", "/outputs/0", "has 0 characters; must be a string of 1 to 64 characters"},
    {"{\"engine\": \"x\", \"label\": 5}", "/label", "must be a string"},
    {"{\"engine\": \"x\", \"sweep\": {\"parameter\": \"fill.level\", \"from\": 0, \"to\": 1}}",
     "/sweep/step", "required field missing"},
    {"{\"engine\": \"x\", \"sweep\": {\"parameter\": \"fill.level\", \"values\": [0.1, \"a\"]}}",
     "/sweep/values/1", "must be a number"},
    {"{\"engine\": \"x\", \"sweep\": [1]}", "/sweep", "must be an object"},
};

static void test_scene_common(void) {
  for (size_t i = 0; i < sizeof scene_cases / sizeof scene_cases[0]; i++) {
    cJSON *d = cJSON_Parse(scene_cases[i].doc);
    tm_errors e = {0};
    CHECK(d && tm_schema_validate(d, &e) == TM_EINVAL);
    const char *detail = find_error(&e, scene_cases[i].pointer);
    CHECK(detail != NULL);
    if (detail) CHECK_HAS(detail, scene_cases[i].says);
    if (!detail) {
      fprintf(stderr, "  scene %s: no error at %s\n", scene_cases[i].doc, scene_cases[i].pointer);
      dump("got", &e);
    }
    tm_errors_free(&e);
    cJSON_Delete(d);
  }
  CHECK(strstr(tm_schema_scene_text(), "\"$id\": \"https://tumbler.example/schema/scene.schema.json\""));
  CHECK(tm_schema_text("scene.schema.json") == tm_schema_scene_text());
  CHECK(tm_schema_text("nonesuch.json") == NULL);
  tm_errors e = {0};
  cJSON *one = cJSON_CreateNumber(1);
  CHECK(tm_schema_validate_ref("nonesuch.schema.json", one, &e) == TM_EINVAL);
  CHECK_HAS(e.items[0].detail, "unknown schema");
  cJSON_Delete(one);
  tm_errors_free(&e);
}

/* Every embedded schema is in the subset, its refs resolve, its fields are
 * described. */
static void test_lint(void) {
  tm_errors e = {0};
  tm_status st = tm_schema_lint(&e);
  CHECK(st == TM_OK);
  if (st != TM_OK) dump("lint", &e);
  tm_errors_free(&e);
  /* ... and it can fail: a schema outside the subset, with a broken ref, an
   * undescribed field and a required field that cannot be given. */
  cJSON *bad = cJSON_Parse(
      "{\"type\": \"object\", \"properties\": {\"a\": {\"type\": \"string\", \"pattern\": \"x\","
      "\"description\": \"d\"}, \"b\": {\"type\": \"nmber\"}, \"c\": {\"$ref\": \"#/$defs/none\"}},"
      "\"required\": [\"z\"], \"additionalProperties\": false, \"minItems\": -1,"
      "\"$defs\": {\"n\": {\"type\": \"integer\", \"minimum\": 4, \"default\": 2, \"examples\": [5]},"
      "\"m\": {\"type\": \"string\", \"examples\": [\"ok\", 3]}},"
      "\"if\": {\"properties\": {\"a\": {\"const\": 1}}}}");
  CHECK(tm_schema_lint_with(bad, &e) == TM_EINVAL);
  const char *expect[][2] = {
      {"(inline)#/properties/a/pattern", "outside the subset"},
      {"(inline)#/properties/b", "no \"description\""},
      {"(inline)#/properties/b/type", "wrong type"},
      {"(inline)#/properties/c/$ref", "does not resolve"},
      {"(inline)#/minItems", "wrong type"},
      {"(inline)#", "required field \"z\" is not among the properties"},
      {"(inline)#/$defs/n", "default 2 is refused by its own schema: is 2; must be an integer >= 4"},
      {"(inline)#/$defs/m", "example 3 is refused by its own schema: is 3; must be a string"},
  };
  for (size_t i = 0; i < sizeof expect / sizeof expect[0]; i++) {
    const char *d = find_error(&e, expect[i][0]);
    CHECK(d != NULL);
    if (d) CHECK_HAS(d, expect[i][1]);
    if (!d) fprintf(stderr, "  no lint error at %s\n", expect[i][0]);
  }
  CHECK(e.count == sizeof expect / sizeof expect[0]); /* no description needed inside if */
  if (e.count != sizeof expect / sizeof expect[0]) dump("lint", &e);
  cJSON_Delete(bad);
  tm_errors_free(&e);
}

static char *read_text(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *t = malloc((size_t)n + 1);
  if (t && fread(t, 1, (size_t)n, f) != (size_t)n) {
    free(t);
    t = NULL;
  }
  if (t) t[n] = 0;
  fclose(f);
  return t;
}

/* schema/examples/NAME.json are ready-to-submit scenes; schema/examples/results/
 * holds result documents. Each must pass its schema; each file in
 * schema/examples/invalid/ must be refused (want_valid false). */
static int check_examples(const char *dir, const char *ref, bool want_valid) {
  DIR *d = opendir(dir);
  int n = 0;
  if (!d) return 0;
  struct dirent *ent;
  while ((ent = readdir(d))) {
    size_t len = strlen(ent->d_name);
    if (len < 6 || strcmp(ent->d_name + len - 5, ".json") != 0) continue;
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, ent->d_name);
    char *text = read_text(path);
    cJSON *doc = text ? cJSON_Parse(text) : NULL;
    CHECK(doc != NULL);
    tm_errors e = {0};
    tm_status st = ref ? tm_schema_validate_ref(ref, doc, &e) : tm_schema_validate(doc, &e);
    CHECK((st == TM_OK) == want_valid);
    if (!want_valid) {
      if (st == TM_OK) fprintf(stderr, "  invalid example %s was accepted\n", path);
      n++;
      cJSON_Delete(doc);
      free(text);
      tm_errors_free(&e);
      continue;
    }
    /* Cost of one validation (reported for tests/bench/README.md). */
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int r = 0; r < 200; r++) {
      tm_errors tmp = {0};
      if (ref)
        tm_schema_validate_ref(ref, doc, &tmp);
      else
        tm_schema_validate(doc, &tmp);
      tm_errors_free(&tmp);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("  %-40s %7.1f us per validation\n", ent->d_name,
           ((double)(t1.tv_sec - t0.tv_sec) * 1e6 + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-3) / 200);
    if (st != TM_OK) {
      fprintf(stderr, "  example %s\n", path);
      dump("errors", &e);
    }
    n++;
    tm_errors_free(&e);
    cJSON_Delete(doc);
    free(text);
  }
  closedir(d);
  return n;
}

static void test_examples(void) {
  int scenes = check_examples(TUMBLER_SOURCE_DIR "/schema/examples", NULL, true);
  int results = check_examples(TUMBLER_SOURCE_DIR "/schema/examples/results", "result.schema.json", true);
  int invalid = check_examples(TUMBLER_SOURCE_DIR "/schema/examples/invalid", NULL, false);
  printf("examples: %d scenes, %d results validated, %d invalid scenes refused\n", scenes, results,
         invalid);
}

/* Every object of an engine schema is closed, so that a misspelt field is
 * refused (if/not tests excepted: they only test). Writes offenders. */
static int open_objects(const cJSON *s, char *path, size_t cap, bool in_test, bool report) {
  if (!cJSON_IsObject(s)) return 0;
  int bad = 0;
  const cJSON *addl = cJSON_GetObjectItemCaseSensitive(s, "additionalProperties");
  if (!in_test && cJSON_GetObjectItemCaseSensitive(s, "properties") && !cJSON_IsFalse(addl)) {
    if (report)
      fprintf(stderr, "  open object (no \"additionalProperties\": false) at %s\n", path);
    bad++;
  }
  size_t n = strlen(path);
  const cJSON *k;
  cJSON_ArrayForEach(k, s) {
    bool test = in_test || strcmp(k->string, "if") == 0 || strcmp(k->string, "not") == 0;
    if (strcmp(k->string, "properties") == 0 || strcmp(k->string, "$defs") == 0) {
      const cJSON *m;
      cJSON_ArrayForEach(m, k) {
        snprintf(path + n, cap - n, "/%s/%s", k->string, m->string);
        bad += open_objects(m, path, cap, test, report);
      }
    } else if (cJSON_IsArray(k) && (strcmp(k->string, "oneOf") == 0 || strcmp(k->string, "anyOf") == 0 ||
                                    strcmp(k->string, "allOf") == 0 || strcmp(k->string, "prefixItems") == 0)) {
      int i = 0;
      const cJSON *m;
      cJSON_ArrayForEach(m, k) {
        snprintf(path + n, cap - n, "/%s/%d", k->string, i++);
        bad += open_objects(m, path, cap, test, report);
      }
    } else if (cJSON_IsObject(k)) {
      snprintf(path + n, cap - n, "/%s", k->string);
      bad += open_objects(k, path, cap, test, report);
    }
    path[n] = 0;
  }
  return bad;
}

/* The rules every engine schema follows (the brief of the engine schemas):
 * one file per registered engine, closed objects, the common top-level
 * fields listed, outputs restricted to the engine's names. */
static void test_engine_schemas(void) {
  /* The checker itself finds open objects: the result schema is open on
   * purpose (engines add fields). */
  cJSON *res = cJSON_Parse(tm_schema_text("result.schema.json"));
  char rpath[512] = "result.schema.json#";
  CHECK(open_objects(res, rpath, sizeof rpath, false, false) > 5);
  cJSON_Delete(res);
  for (const tm_engine_ops *const *p = tm_engines(); *p; p++) {
    char name[128];
    snprintf(name, sizeof name, "engines/%s.schema.json", (*p)->name);
    const char *text = tm_schema_text(name);
    CHECK(text != NULL);
    if (!text) {
      fprintf(stderr, "  no %s embedded\n", name);
      continue;
    }
    cJSON *s = cJSON_Parse(text);
    CHECK(s != NULL);
    char path[512];
    snprintf(path, sizeof path, "%s#", name);
    CHECK(open_objects(s, path, sizeof path, false, true) == 0);
    const cJSON *props = cJSON_GetObjectItemCaseSensitive(s, "properties");
    const char *common[] = {"engine", "label", "seed", "outputs", "sweep"};
    for (size_t i = 0; i < 5; i++) CHECK(cJSON_GetObjectItemCaseSensitive(props, common[i]) != NULL);
    const cJSON *outs = cJSON_GetObjectItemCaseSensitive(props, "outputs");
    const cJSON *items = cJSON_GetObjectItemCaseSensitive(outs, "items");
    CHECK(cJSON_IsArray(cJSON_GetObjectItemCaseSensitive(items, "enum")));
    /* A misspelt field at the top level and an output the engine does not
     * have are refused by name. */
    char doc[256];
    snprintf(doc, sizeof doc, "{\"engine\": \"%s\", \"sed\": 2, \"outputs\": [\"nonesuch\"]}", (*p)->name);
    cJSON *d = cJSON_Parse(doc);
    tm_errors e = {0};
    CHECK(tm_schema_validate(d, &e) == TM_EINVAL);
    const char *sed = find_error(&e, "/sed");
    CHECK(sed != NULL);
    if (sed) CHECK_HAS(sed, "unknown field; did you mean \"seed\"?");
    const char *out = find_error(&e, "/outputs/0");
    CHECK(out != NULL);
    if (out) CHECK_HAS(out, "must be one of");
    if (!sed || !out) dump(name, &e);
    /* The bare engine is refused only for fields that have no default and
     * say so (dem: species); everything else has a default. */
    tm_errors_clear(&e);
    snprintf(doc, sizeof doc, "{\"engine\": \"%s\"}", (*p)->name);
    cJSON *bare = cJSON_Parse(doc);
    tm_schema_validate(bare, &e);
    for (size_t i = 0; i < e.count; i++) CHECK_HAS(e.items[i].detail, "required field missing");
    tm_errors_free(&e);
    cJSON_Delete(bare);
    cJSON_Delete(d);
    cJSON_Delete(s);
  }
}

/* Hostile documents: deep nesting, reference cycles, large arrays. */
static void test_guards(void) {
  tm_errors e = {0};
  cJSON *rec = cJSON_Parse("{\"items\": {\"$ref\": \"#\"}}");
  cJSON *deep = cJSON_CreateArray(), *cur = deep;
  for (int i = 0; i < 500; i++) {
    cJSON *a = cJSON_CreateArray();
    cJSON_AddItemToArray(cur, a);
    cur = a;
  }
  CHECK(tm_schema_validate_with(rec, deep, &e) == TM_EINVAL);
  CHECK(e.count == 1);
  CHECK_HAS(e.items[0].detail, "nested too deeply");
  tm_errors_clear(&e);
  cJSON *cycle = cJSON_Parse("{\"$ref\": \"#\"}");
  CHECK(tm_schema_validate_with(cycle, deep, &e) == TM_EINVAL);
  CHECK(e.count == 1);
  CHECK_STR(e.items[0].pointer, "");
  tm_errors_clear(&e);

  /* A guard that trips inside an if test (evaluated quietly) still fails
   * the document. */
  cJSON *quiet = cJSON_Parse("{\"$defs\": {\"r\": {\"items\": {\"$ref\": \"#/$defs/r\"}}},"
                             "\"if\": {\"$ref\": \"#/$defs/r\"}, \"then\": true, \"else\": true}");
  CHECK(tm_schema_validate_with(quiet, deep, &e) == TM_EINVAL);
  CHECK(e.count == 1);
  CHECK_HAS(e.items[0].detail, "nested too deeply");
  tm_errors_clear(&e);
  cJSON_Delete(quiet);

  /* 200 000 numbers: uniqueness by sorting, the duplicate named. */
  cJSON *uniq = cJSON_Parse("{\"uniqueItems\": true, \"items\": {\"type\": \"number\"}}");
  cJSON *big = cJSON_CreateArray();
  for (int i = 0; i < 200000; i++) cJSON_AddItemToArray(big, cJSON_CreateNumber(i * 0.5));
  clock_t t0 = clock();
  CHECK(tm_schema_validate_with(uniq, big, &e) == TM_OK);
  cJSON_AddItemToArray(big, cJSON_CreateNumber(17.5));
  CHECK(tm_schema_validate_with(uniq, big, &e) == TM_EINVAL);
  double secs = (double)(clock() - t0) / CLOCKS_PER_SEC;
  CHECK(secs < 5);
  CHECK(e.count == 1);
  CHECK_STR(e.items[0].pointer, "/200000");
  CHECK_HAS(e.items[0].detail, "repeats item 35");
  tm_errors_clear(&e);
  /* A flood of bad items is capped, not stored. */
  cJSON *strs = cJSON_Parse("{\"items\": {\"type\": \"string\"}}");
  CHECK(tm_schema_validate_with(strs, big, &e) == TM_EINVAL);
  CHECK(e.count == TM_ERRORS_MAX);
  CHECK(e.dropped == 200001 - TM_ERRORS_MAX);
  tm_errors_clear(&e);
  /* Structured items beyond the pairwise budget are refused clearly. */
  cJSON *objs = cJSON_CreateArray();
  for (int i = 0; i < 5000; i++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "i", i);
    cJSON_AddItemToArray(objs, o);
  }
  cJSON *uniq_only = cJSON_Parse("{\"uniqueItems\": true}");
  CHECK(tm_schema_validate_with(uniq_only, objs, &e) == TM_EINVAL);
  CHECK(e.count == 1);
  CHECK(e.count >= 1);
  CHECK_HAS(e.items[e.count - 1].detail, "uniqueness can be checked for at most");
  /* 50 000 copies of one string (a hostile `outputs` list, 650 kB of JSON,
   * within max-body): every copy is reported against item 0 in linear time
   * (walking back to the run's start for each copy took ~14 s). */
  tm_errors_clear(&e);
  cJSON *same = cJSON_CreateArray();
  for (int i = 0; i < 50000; i++) cJSON_AddItemToArray(same, cJSON_CreateString("interface"));
  clock_t t1 = clock();
  CHECK(tm_schema_validate_with(uniq_only, same, &e) == TM_EINVAL);
  double secs_same = (double)(clock() - t1) / CLOCKS_PER_SEC;
  CHECK(secs_same < 2);
  CHECK(e.count == TM_ERRORS_MAX);
  CHECK(e.dropped == 49999 - TM_ERRORS_MAX);
  CHECK_STR(e.items[0].pointer, "/1");
  CHECK_HAS(e.items[TM_ERRORS_MAX - 1].detail, "repeats item 0 ");
  tm_errors_clear(&e);
  cJSON_Delete(same);
  printf("guards: 200001-number uniqueness check in %.3f s, 50000 equal strings in %.3f s\n",
         secs, secs_same);
  tm_errors_free(&e);
  cJSON_Delete(rec);
  cJSON_Delete(deep);
  cJSON_Delete(cycle);
  cJSON_Delete(uniq);
  cJSON_Delete(big);
  cJSON_Delete(strs);
  cJSON_Delete(objs);
  cJSON_Delete(uniq_only);
}

/* Concurrent validation gives the same errors as a single thread. */
static void *validate_worker(void *arg) {
  (void)arg;
  long wrong = 0;
  cJSON *d = cJSON_Parse("{\"engine\": \"x\", \"seed\": -1, \"outputs\": [\"a\", \"a\"]}");
  for (int i = 0; i < 2000; i++) {
    tm_errors e = {0};
    tm_schema_validate(d, &e);
    if (e.count != 3 || !find_error(&e, "/seed") || !find_error(&e, "/outputs/1")) wrong++;
    tm_errors_free(&e);
  }
  cJSON_Delete(d);
  return (void *)wrong;
}

static void test_threads(void) {
  pthread_t t[4];
  for (int i = 0; i < 4; i++) pthread_create(&t[i], NULL, validate_worker, NULL);
  long wrong = 0;
  for (int i = 0; i < 4; i++) {
    void *r;
    pthread_join(t[i], &r);
    wrong += (long)r;
  }
  CHECK(wrong == 0);
}

int main(void) {
  test_threads(); /* first, so the pthread_once initialisation races too */
  test_table();
  test_scene_common();
  test_lint();
  test_examples();
  test_engine_schemas();
  test_guards();
  return check_report("unit_schema");
}
