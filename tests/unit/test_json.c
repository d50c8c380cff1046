/* engine/json.c: RFC 6901 pointer access (escapes, array indices), defaults,
 * range and type errors that name the field by pointer and say what would be
 * accepted, and the writers used by results and the sweep driver. */
#include <math.h>
#include <stdlib.h>

#include "tumbler/json.h"
#include "../check.h"

static const char *doc_text =
    "{\"fill\": {\"level\": 0.25}, \"a/b\": 1, \"m~n\": 2, \"~1\": 3,"
    " \"\": {\"\": 4}, \"species\": [{\"radius\": 0.001}, {\"radius\": \"x\"}],"
    " \"outputs\": [\"interface\", 7, \"core\"], \"flag\": true, \"n\": 12,"
    " \"big\": 3.5, \"s\": \"cw\"}";

static void test_pointer(const cJSON *d) {
  CHECK(tm_json_at(d, "") == d);
  CHECK_NEAR(tm_json_at(d, "/fill/level")->valuedouble, 0.25, 0);
  /* ~1 decodes to '/', ~0 to '~'; "~1" as a key is written "~01". */
  CHECK_NEAR(tm_json_at(d, "/a~1b")->valuedouble, 1, 0);
  CHECK_NEAR(tm_json_at(d, "/m~0n")->valuedouble, 2, 0);
  CHECK_NEAR(tm_json_at(d, "/~01")->valuedouble, 3, 0);
  CHECK(tm_json_at(d, "/a/b") == NULL);
  /* The empty key is a valid token. */
  CHECK_NEAR(tm_json_at(d, "//")->valuedouble, 4, 0);
  CHECK_NEAR(tm_json_at(d, "/species/0/radius")->valuedouble, 0.001, 0);
  CHECK(tm_json_at(d, "/species/2") == NULL);
  CHECK(tm_json_at(d, "/species/-1") == NULL);
  CHECK(tm_json_at(d, "/species/x") == NULL);
  CHECK(tm_json_at(d, "/species/") == NULL);
  /* RFC 6901 indices are decimal digits without sign, space or leading zero,
   * and an index past INT_MAX must not wrap around onto item 0. */
  CHECK(tm_json_at(d, "/species/+1") == NULL);
  CHECK(tm_json_at(d, "/species/ 1") == NULL);
  CHECK(tm_json_at(d, "/species/01") == NULL);
  CHECK(tm_json_at(d, "/species/4294967296") == NULL);
  CHECK(tm_json_at(d, "/species/18446744073709551616") == NULL);
  CHECK(tm_json_at(d, "fill") == NULL); /* must start with '/' */
  /* A key longer than the token buffer must not match its truncation. */
  cJSON *keys = cJSON_CreateObject();
  char k127[128], p128[130];
  memset(k127, 'k', 127);
  k127[127] = 0;
  cJSON_AddNumberToObject(keys, k127, 1);
  p128[0] = '/';
  memset(p128 + 1, 'k', 128);
  p128[129] = 0;
  CHECK(tm_json_at(keys, p128) == NULL);
  p128[128] = 0; /* "/" + 127 k: the key itself */
  CHECK(tm_json_at(keys, p128) != NULL);
  cJSON_Delete(keys);
  CHECK(tm_json_at(d, "/fill/level/x") == NULL);
  CHECK(tm_json_at(NULL, "/fill") == NULL);
  CHECK(tm_json_has(d, "/flag"));
  CHECK(!tm_json_has(d, "/Flag")); /* case-sensitive */
}

static void test_readers(const cJSON *d) {
  tm_errors e = {0};
  CHECK_NEAR(tm_json_num(d, "/fill/level", 9, &e), 0.25, 0);
  CHECK_NEAR(tm_json_num(d, "/fill/mass_fraction", 0.5, &e), 0.5, 0);
  CHECK(e.count == 0);
  CHECK_NEAR(tm_json_num(d, "/s", 7, &e), 7, 0);
  CHECK(e.count == 1);
  CHECK_STR(e.items[0].pointer, "/s");
  CHECK_HAS(e.items[0].detail, "must be a number");
  tm_errors_clear(&e);

  /* Range errors name the pointer, the value and the accepted range. */
  CHECK_NEAR(tm_json_num_range(d, "/fill/level", 0.3, 0, true, 1, false, &e), 0.25, 0);
  CHECK(e.count == 0);
  CHECK_NEAR(tm_json_num_range(d, "/big", 0.3, 0, true, 1, false, &e), 0.3, 0);
  CHECK(e.count == 1);
  CHECK_STR(e.items[0].pointer, "/big");
  CHECK_STR(e.items[0].detail, "is 3.5; must be a number in (0, 1]");
  tm_json_num_range(d, "/big", 0, 5, false, INFINITY, false, &e);
  CHECK_STR(e.items[1].detail, "is 3.5; must be a number >= 5");
  tm_json_num_range(d, "/big", 0, -INFINITY, false, 3.5, true, &e);
  CHECK_STR(e.items[2].detail, "is 3.5; must be a number < 3.5");
  tm_json_num_range(d, "/species/1/radius", 0, 0, true, INFINITY, false, &e);
  CHECK_STR(e.items[3].pointer, "/species/1/radius");
  CHECK_STR(e.items[3].detail, "must be a number > 0");
  /* Absent: the default, unchecked. */
  CHECK_NEAR(tm_json_num_range(d, "/none", -1, 0, false, 1, false, &e), -1, 0);
  CHECK(e.count == 4);
  tm_errors_clear(&e);

  CHECK(tm_json_int_range(d, "/n", 0, 3, 12, &e) == 12);
  CHECK(tm_json_int_range(d, "/n", 5, 3, 11, &e) == 5);
  CHECK(tm_json_int_range(d, "/big", 5, 0, 100, &e) == 5);
  CHECK(e.count == 2);
  CHECK_STR(e.items[0].detail, "is 12; must be an integer in [3, 11]");
  CHECK_STR(e.items[1].pointer, "/big");
  CHECK_HAS(e.items[1].detail, "must be an integer in [0, 100]");
  tm_errors_clear(&e);
  /* A value next to an integer (or a bound) is shown as given, not rounded
   * by %g onto the integer the message says it is not. */
  cJSON *near = cJSON_Parse("{\"c\": 256.0000000000001, \"f\": 1.0000000000000002}");
  CHECK(tm_json_int_range(near, "/c", 7, 4, 65536, &e) == 7);
  CHECK(tm_json_num_range(near, "/f", 0.5, 0, true, 1, false, &e) == 0.5);
  CHECK(e.count == 2);
  CHECK_STR(e.items[0].detail, "is 256.00000000000011; must be an integer in [4, 65536]");
  CHECK_STR(e.items[1].detail, "is 1.0000000000000002; must be a number in (0, 1]");
  tm_errors_clear(&e);
  cJSON_Delete(near);

  CHECK_STR(tm_json_str(d, "/s", "x", &e), "cw");
  CHECK_STR(tm_json_str(d, "/none", "x", &e), "x");
  CHECK_STR(tm_json_str(d, "/n", "x", &e), "x");
  CHECK(e.count == 1 && strcmp(e.items[0].pointer, "/n") == 0);
  tm_errors_clear(&e);

  static const char *const dirs[] = {"cw", "ccw", NULL};
  static const char *const shapes[] = {"circle", "polygon", NULL};
  CHECK(tm_json_enum(d, "/s", "ccw", dirs, &e) == 0);
  CHECK(tm_json_enum(d, "/none", "ccw", dirs, &e) == 1);
  CHECK(e.count == 0);
  CHECK(tm_json_enum(d, "/s", "circle", shapes, &e) == -1);
  CHECK(tm_json_enum(d, "/n", "circle", shapes, &e) == -1);
  CHECK(e.count == 2);
  CHECK_STR(e.items[0].detail, "is \"cw\"; must be one of \"circle\", \"polygon\"");
  CHECK_STR(e.items[1].detail, "must be one of \"circle\", \"polygon\"");
  tm_errors_clear(&e);

  CHECK(tm_json_bool(d, "/flag", false, &e) == true);
  CHECK(tm_json_bool(d, "/none", true, &e) == true);
  CHECK(tm_json_bool(d, "/n", false, &e) == false);
  CHECK(e.count == 1);
  CHECK_HAS(e.items[0].detail, "true or false");

  CHECK(tm_scene_wants(d, "core"));
  CHECK(tm_scene_wants(d, "interface"));
  CHECK(!tm_scene_wants(d, "snapshots"));
  CHECK(!tm_scene_wants(tm_json_at(d, "/fill"), "core"));
  tm_errors_free(&e);
}

static void test_writers(void) {
  cJSON *r = cJSON_CreateObject();
  CHECK(tm_json_set_num(r, "summary.efficiency", 0.63) != NULL);
  CHECK(tm_json_set_num(r, "summary.efficiency", 0.64) != NULL); /* replaces */
  CHECK(tm_json_set_num(r, "summary.fit.r2", 0.998) != NULL);
  CHECK(tm_json_set_num(r, "cost.cells", NAN) != NULL);
  CHECK_NEAR(tm_json_at(r, "/summary/efficiency")->valuedouble, 0.64, 0);
  CHECK(cJSON_GetArraySize(tm_json_at(r, "/summary")) == 2);
  CHECK_NEAR(tm_json_at(r, "/summary/fit/r2")->valuedouble, 0.998, 0);
  CHECK(cJSON_IsNull(tm_json_at(r, "/cost/cells"))); /* JSON has no NaN */
  CHECK(tm_json_obj(r, "summary.fit") == tm_json_at(r, "/summary/fit"));

  /* tm_json_put: the sweep driver's instantiation of one point. */
  cJSON *v = cJSON_CreateNumber(0.4);
  CHECK(tm_json_put(r, "/fill/level", v));
  CHECK_NEAR(tm_json_at(r, "/fill/level")->valuedouble, 0.4, 0);
  cJSON_SetNumberValue(v, 0.5);
  CHECK(tm_json_put(r, "/fill/level", v)); /* replaces, copies */
  CHECK_NEAR(tm_json_at(r, "/fill/level")->valuedouble, 0.5, 0);
  CHECK(cJSON_GetArraySize(tm_json_at(r, "/fill")) == 1);
  CHECK(tm_json_put(r, "/a~1b", v));
  CHECK(tm_json_at(r, "/a~1b") != NULL);
  CHECK(!tm_json_put(r, "/summary/efficiency/x", v)); /* through a number */
  CHECK(!tm_json_put(r, "", v));
  cJSON_Delete(v);
  char *txt = cJSON_PrintUnformatted(r);
  cJSON *back = cJSON_Parse(txt);
  CHECK(back != NULL); /* the document stays valid JSON */
  cJSON_Delete(back);
  free(txt);
  cJSON_Delete(r);
}

int main(void) {
  cJSON *d = cJSON_Parse(doc_text);
  CHECK(d != NULL);
  if (!d) return check_report("unit_json");
  test_pointer(d);
  test_readers(d);
  test_writers();
  cJSON_Delete(d);
  return check_report("unit_json");
}
