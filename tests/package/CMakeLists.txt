# Each example under examples/ builds against a fresh install of this build and passes its own
# tests, so a change that breaks the package (a public header that includes kernel/src, a missing
# dependency in uavwarpConfig.cmake) fails here rather than for the first outside user.
foreach(example mm1)
  add_test(NAME package.example.${example}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/build_example.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR} ${example} ${CMAKE_CURRENT_BINARY_DIR}/${example})
  # Alone: it compiles, and two cores shared with the timing-sensitive browser test slowed that.
  set_tests_properties(package.example.${example} PROPERTIES LABELS package TIMEOUT 900 RUN_SERIAL TRUE)
endforeach()
