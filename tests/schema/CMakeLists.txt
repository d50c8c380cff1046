# Schema checks with real validators from the npm registry (Ajv 2020-12,
# ajv-formats, @seriousme/openapi-schema-validator, swagger-parser): installs
# the locked packages with `npm ci` when node_modules is missing, then runs
# check.mjs over schema/.
find_program(TUMBLER_NODE node)
find_program(TUMBLER_NPM npm)
set(_dir ${CMAKE_CURRENT_SOURCE_DIR})
if(TUMBLER_NODE AND TUMBLER_NPM)
  add_test(NAME schema_openapi_and_examples
    COMMAND sh -c "cd '${_dir}' && { test -d node_modules/ajv || '${TUMBLER_NPM}' ci --no-audit --no-fund --loglevel=error; } && '${TUMBLER_NODE}' check.mjs '${CMAKE_SOURCE_DIR}/schema'")
else()
  add_test(NAME schema_openapi_and_examples
    COMMAND sh -c "echo 'schema tests need node and npm (apt-get install -y nodejs npm; deploy/test.sh installs them)'; exit 1")
endif()
set_tests_properties(schema_openapi_and_examples PROPERTIES LABELS schema TIMEOUT 180)
