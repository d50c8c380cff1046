# Schema checks with real validators from the npm registry (Ajv 2020-12,
# ajv-formats, @seriousme/openapi-schema-validator, swagger-parser):
#  schema_npm_ci                installs the locked packages (npm ci) when
#                               node_modules is missing (a fixture of the others)
#  schema_openapi_and_examples  openapi.yaml is valid OpenAPI 3.1, the JSON
#                               Schemas compile, the examples validate
#  schema_openapi_live          the real daemon's answers match openapi.yaml
find_program(TUMBLER_NODE node)
find_program(TUMBLER_NPM npm)
set(_dir ${CMAKE_CURRENT_SOURCE_DIR})
if(TUMBLER_NODE AND TUMBLER_NPM)
  add_test(NAME schema_npm_ci
    COMMAND sh -c "cd '${_dir}' && if test -f node_modules/ajv/package.json && test -f node_modules/.package-lock.json; then echo 'node_modules present'; else '${TUMBLER_NPM}' ci --no-audit --no-fund --loglevel=error; fi")
  add_test(NAME schema_openapi_and_examples
    COMMAND ${TUMBLER_NODE} ${_dir}/check.mjs ${CMAKE_SOURCE_DIR}/schema)
  add_test(NAME schema_openapi_live
    COMMAND ${TUMBLER_NODE} ${_dir}/live.mjs ${TUMBLER_BIN} ${CMAKE_SOURCE_DIR}/schema)
  set_tests_properties(schema_npm_ci PROPERTIES LABELS schema TIMEOUT 300
    FIXTURES_SETUP tumbler_npm)
  set_tests_properties(schema_openapi_and_examples PROPERTIES LABELS schema TIMEOUT 120
    FIXTURES_REQUIRED tumbler_npm)
  set_tests_properties(schema_openapi_live PROPERTIES LABELS "schema;integration" TIMEOUT 120
    FIXTURES_REQUIRED tumbler_npm)
else()
  add_test(NAME schema_openapi_and_examples
    COMMAND sh -c "echo 'schema tests need node and npm (apt-get install -y nodejs npm; deploy/test.sh installs them)'; exit 1")
  set_tests_properties(schema_openapi_and_examples PROPERTIES LABELS schema TIMEOUT 10)
endif()
