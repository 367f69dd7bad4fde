# The viewer's browser test: node's test runner, playwright-core (tools/viewer/node_modules, put
# there by 'npm ci') and Debian's Chromium. Missing tools fail the configure step rather than
# skipping the test, so CI cannot pass without it.
if(NOT UAVWARP_BROWSER_TESTS)
  return()
endif()
find_program(UAVWARP_NODE node REQUIRED)
find_program(UAVWARP_CHROMIUM chromium PATHS /usr/bin REQUIRED)
if(NOT EXISTS ${PROJECT_SOURCE_DIR}/tools/viewer/node_modules/playwright-core/package.json)
  message(FATAL_ERROR "tools/viewer/node_modules is missing: run 'bash tools/dev.sh deps' (npm ci "
                      "in tools/viewer), or configure with -DUAVWARP_BROWSER_TESTS=OFF")
endif()
add_test(NAME viewer.browser
         COMMAND ${UAVWARP_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/viewer.test.mjs)
set_tests_properties(viewer.browser PROPERTIES
  TIMEOUT 300
  LABELS "viewer;browser"
  ENVIRONMENT "UAVWARP=$<TARGET_FILE:uavwarp>;UAVWARP_SOURCE=${PROJECT_SOURCE_DIR};UAVWARP_ARTIFACTS=${CMAKE_BINARY_DIR}/artifacts/viewer;CHROMIUM=${UAVWARP_CHROMIUM}")
