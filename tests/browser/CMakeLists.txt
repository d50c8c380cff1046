# The web page in a real browser: Debian's chromium, headless, driven by
# playwright-core from npm (which downloads no browser), against the real
# daemon on loopback. Screenshots go to ${CMAKE_BINARY_DIR}/browser-shots.
#  browser_npm_ci  installs the locked package (npm ci) when node_modules is missing
#  browser_ui      submit, watch, look, 422 at its field, compare, list by URL,
#                  second origin through CORS, embed; then the same with auth on
#  browser_http    without a browser: SVG plots (XML, points, labels, type),
#                  SSE count and order, 200 idle watchers against the p99 target
find_program(TUMBLER_NODE node)
find_program(TUMBLER_NPM npm)
find_program(TUMBLER_CHROMIUM chromium)
set(_dir ${CMAKE_CURRENT_SOURCE_DIR})
set(_shots ${CMAKE_BINARY_DIR}/browser-shots)
if(TUMBLER_NODE AND TUMBLER_NPM)
  add_test(NAME browser_npm_ci
    COMMAND sh -c "cd '${_dir}' && if test -f node_modules/playwright-core/package.json && test -f node_modules/.package-lock.json; then echo 'node_modules present'; else PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 '${TUMBLER_NPM}' ci --no-audit --no-fund --loglevel=error; fi")
  set_tests_properties(browser_npm_ci PROPERTIES LABELS browser TIMEOUT 300
    FIXTURES_SETUP tumbler_browser_npm)
  add_test(NAME browser_http COMMAND ${TUMBLER_NODE} ${_dir}/http.mjs ${TUMBLER_BIN})
  # Timing claims (200 watchers vs the p99 target): not beside other
  # CPU-heavy daemons, nor beside the browser.
  set_tests_properties(browser_http PROPERTIES LABELS "browser;integration" TIMEOUT 240
    FIXTURES_REQUIRED tumbler_browser_npm RESOURCE_LOCK tumbler_long_jobs)
  if(TUMBLER_CHROMIUM)
    add_test(NAME browser_ui
      COMMAND ${TUMBLER_NODE} ${_dir}/ui.mjs ${TUMBLER_BIN} ${TUMBLER_CHROMIUM} ${_shots})
  else()
    add_test(NAME browser_ui
      COMMAND sh -c "echo 'browser_ui needs chromium (deploy/test.sh installs it: apt-get install chromium)'; exit 1")
  endif()
  set_tests_properties(browser_ui PROPERTIES LABELS "browser;integration" TIMEOUT 300
    FIXTURES_REQUIRED tumbler_browser_npm RESOURCE_LOCK tumbler_long_jobs)
else()
  add_test(NAME browser_ui
    COMMAND sh -c "echo 'browser tests need node and npm (deploy/test.sh installs them)'; exit 1")
  set_tests_properties(browser_ui PROPERTIES LABELS browser TIMEOUT 10)
endif()
