# Caps of the server's growable buffers (#12 item 5): srv_buf refuses to
# grow past its limit, and past SRV_BUF_MAX when none is given.
add_executable(caps_buf ${CMAKE_CURRENT_SOURCE_DIR}/test_caps.c ${CMAKE_SOURCE_DIR}/server/util.c)
target_include_directories(caps_buf PRIVATE ${CMAKE_SOURCE_DIR}/server)
add_test(NAME caps_buf COMMAND caps_buf)
set_tests_properties(caps_buf PROPERTIES LABELS unit TIMEOUT 60)
