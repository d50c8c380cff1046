# Integration tests: each executable starts the REAL `tumbler serve` on a free
# loopback port with a temporary SQLite file and talks HTTP through libcurl.
# The daemon binary comes in as argv[1] (TUMBLER_BIN generator expression).
add_library(tumbler_it_harness STATIC harness.c)
target_link_libraries(tumbler_it_harness PUBLIC PkgConfig::CURL PkgConfig::CJSON Threads::Threads)

# The long scene used by the cancel, crash and full-queue tests: 4000
# revolutions at 256 cells ran 5.8 s on this machine; tune here if the engine
# gets faster or slower (it must run for seconds, not milliseconds).
if(NOT DEFINED TUMBLER_TEST_LONG_REVS)
  set(TUMBLER_TEST_LONG_REVS 4000)
endif()
if(NOT DEFINED TUMBLER_TEST_LONG_CELLS)
  set(TUMBLER_TEST_LONG_CELLS 256)
endif()

# name           timeout(s)  lock (tests that load both cores with long jobs
#                            do not overlap each other)
set(tumbler_it_tests
  "lifecycle|60|"
  "errors|60|tumbler_long_jobs"
  "cancel|60|tumbler_long_jobs"
  "cancel_large|90|tumbler_long_jobs"
  "concurrency|90|"
  "idempotency|40|"
  "paging|60|"
  "crash|150|tumbler_long_jobs"
  "auth|40|"
  "config|30|"
  "hybrid|150|tumbler_long_jobs"
  "strict|60|"
  "storage|90|"
  "diskfull|90|tumbler_long_jobs"
  "scopes|40|"
  "chaos|180|tumbler_long_jobs"
  "poison|90|tumbler_long_jobs"
  "isolation|90|tumbler_long_jobs"
  "checkpoint|150|tumbler_long_jobs"
  "studies|300|tumbler_long_jobs")
foreach(entry ${tumbler_it_tests})
  string(REPLACE "|" ";" parts "${entry}")
  list(GET parts 0 name)
  list(GET parts 1 timeout)
  list(LENGTH parts np)
  add_executable(it_${name} test_${name}.c)
  target_link_libraries(it_${name} PRIVATE tumbler_it_harness)
  add_dependencies(it_${name} tumbler)
  add_test(NAME integration_${name} COMMAND it_${name} ${TUMBLER_BIN} ${CMAKE_SOURCE_DIR})
  set_tests_properties(integration_${name} PROPERTIES
    LABELS integration TIMEOUT ${timeout}
    ENVIRONMENT "TUMBLER_TEST_LONG_REVS=${TUMBLER_TEST_LONG_REVS};TUMBLER_TEST_LONG_CELLS=${TUMBLER_TEST_LONG_CELLS}")
  if(np GREATER 2)
    list(GET parts 2 lock)
    if(lock)
      set_tests_properties(integration_${name} PROPERTIES RESOURCE_LOCK ${lock})
    endif()
  endif()
endforeach()

# Storage tests read the database file directly (integrity_check, damage).
target_link_libraries(it_storage PRIVATE PkgConfig::SQLITE)
target_link_libraries(it_diskfull PRIVATE PkgConfig::SQLITE)
# Mounting its tmpfs needs root; elsewhere it is skipped with the reason.
set_tests_properties(integration_diskfull PROPERTIES SKIP_RETURN_CODE 77)

# deploy/: scripts parse, the systemd unit verifies and is sandboxed, the Slurm
# script runs a scene.
add_test(NAME integration_deploy
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy_check.sh ${CMAKE_SOURCE_DIR} ${TUMBLER_BIN})
set_tests_properties(integration_deploy PROPERTIES LABELS integration TIMEOUT 60)
