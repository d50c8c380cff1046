cmake_minimum_required(VERSION 3.20)
project(tumbler VERSION 0.1.0 LANGUAGES C)

# One build: libtumbler (engine/, include/tumbler/) and the `tumbler` binary
# (server/: `tumbler serve`, `tumbler run`). Dependencies are Debian packages.
option(TUMBLER_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TUMBLER_TESTS "Build the test suite" ON)
option(TUMBLER_BENCH "Build the benchmarks in tests/bench" ON)
option(TUMBLER_FUZZ "Build libFuzzer targets (needs clang)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -g")
add_compile_definitions(_GNU_SOURCE)
add_compile_options(-Wall -Wextra)
if(TUMBLER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TUMBLER_FUZZ)
  # libFuzzer instrumentation for everything; tests/fuzz links the driver.
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TUMBLER_FUZZ needs clang: cmake -DCMAKE_C_COMPILER=clang ...")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(SQLITE REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
# The daemon's PNG plots: its SVG rendered by librsvg onto a cairo surface.
pkg_check_modules(RSVG REQUIRED IMPORTED_TARGET librsvg-2.0)
# Readable snapshots (engine/image.c: outline, legend, caption) draw with cairo.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(OpenMP REQUIRED)
find_package(Threads REQUIRED)

# Data files embedded in the library (the scene schema is the one source of
# truth for generic validation).
set(TUMBLER_GENERATED ${CMAKE_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${TUMBLER_GENERATED})
function(tumbler_embed in symbol out_var)
  set(out ${TUMBLER_GENERATED}/${symbol}.c)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DIN=${in} -DOUT=${out} -DSYMBOL=${symbol}
            -P ${CMAKE_SOURCE_DIR}/cmake/embed.cmake
    DEPENDS ${in} ${CMAKE_SOURCE_DIR}/cmake/embed.cmake VERBATIM)
  set(${out_var} ${out} PARENT_SCOPE)
endfunction()
# tumbler_embed_set(INDEX BASE FILES...) embeds each file and writes an index
#   const tm_embedded_file INDEX[] = {{"rel/path", text, len}, ..., {0}};
# (struct in include/tumbler/embedded.h; declare INDEX where it is read), sorted
# by path; OUT_VAR gets the sources.
function(tumbler_embed_set out_var index base)
  set(srcs)
  set(decls "")
  set(rows "")
  set(files ${ARGN})
  list(SORT files)
  foreach(f ${files})
    file(RELATIVE_PATH rel ${base} ${f})
    string(MAKE_C_IDENTIFIER "${index}_${rel}" sym)
    tumbler_embed(${f} ${sym} src)
    list(APPEND srcs ${src})
    string(APPEND decls "extern const char ${sym}[];\nextern const size_t ${sym}_len;\n")
    string(APPEND rows "  {\"${rel}\", ${sym}, 0},\n")
  endforeach()
  set(idx ${TUMBLER_GENERATED}/${index}.c)
  file(WRITE ${idx}.in "/* Generated index of embedded files; do not edit. */\n#include \"tumbler/embedded.h\"\n${decls}const tm_embedded_file ${index}[] = {\n${rows}  {0, 0, 0}};\n")
  configure_file(${idx}.in ${idx} COPYONLY)
  list(APPEND srcs ${idx})
  set(${out_var} ${srcs} PARENT_SCOPE)
endfunction()

# The scene/result schemas (schema/*.schema.json, schema/engines/*.json) go into
# libtumbler as tm_schema_files; the SQLite migrations (schema/db/*.sql) into the
# binary as tm_migration_files. Re-run cmake after adding a file.
file(GLOB TUMBLER_SCHEMA_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/schema/*.schema.json
     ${CMAKE_SOURCE_DIR}/schema/engines/*.json)
tumbler_embed_set(TUMBLER_EMBEDDED tm_schema_files ${CMAKE_SOURCE_DIR}/schema ${TUMBLER_SCHEMA_FILES})
file(GLOB TUMBLER_MIGRATION_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/schema/db/*.sql)
tumbler_embed_set(TUMBLER_MIGRATIONS tm_migration_files ${CMAKE_SOURCE_DIR}/schema/db ${TUMBLER_MIGRATION_FILES})
# The web page (server/web/: index.html, app.js, client.js, style.css) goes
# into the binary as tm_web_files; nothing is read or fetched at run time.
file(GLOB TUMBLER_WEB_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/server/web/*)
tumbler_embed_set(TUMBLER_WEB tm_web_files ${CMAKE_SOURCE_DIR}/server/web ${TUMBLER_WEB_FILES})
file(GLOB TUMBLER_EXAMPLE_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/schema/examples/*.json)
tumbler_embed_set(TUMBLER_EXAMPLES tm_example_files ${CMAKE_SOURCE_DIR}/schema/examples ${TUMBLER_EXAMPLE_FILES})

# libtumbler: every .c under engine/ (one folder per engine).
file(GLOB_RECURSE TUMBLER_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/*.c)
add_library(tumbler_lib STATIC ${TUMBLER_ENGINE_SOURCES} ${TUMBLER_EMBEDDED})
set_target_properties(tumbler_lib PROPERTIES OUTPUT_NAME tumbler)
target_include_directories(tumbler_lib PUBLIC ${CMAKE_SOURCE_DIR}/include
                                       PRIVATE ${CMAKE_SOURCE_DIR}/engine)
target_link_libraries(tumbler_lib PUBLIC PkgConfig::CJSON PkgConfig::GSL PkgConfig::PNG PkgConfig::CAIRO
                                         OpenMP::OpenMP_C Threads::Threads m)

# The `tumbler` binary: daemon, CLI, store (the only place HTTP and SQLite live).
file(GLOB TUMBLER_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/server/*.c)
add_executable(tumbler ${TUMBLER_SERVER_SOURCES} ${TUMBLER_MIGRATIONS} ${TUMBLER_WEB}
               ${TUMBLER_EXAMPLES})
target_include_directories(tumbler PRIVATE ${CMAKE_SOURCE_DIR}/server)
target_link_libraries(tumbler PRIVATE tumbler_lib PkgConfig::MHD PkgConfig::SQLITE PkgConfig::RSVG)
target_compile_definitions(tumbler PRIVATE
  TUMBLER_SCHEMA_DIR="${CMAKE_SOURCE_DIR}/schema")

if(TUMBLER_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
