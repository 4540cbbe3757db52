# quadftc-identify: thrust-stand identification of rho, kappa and the PWM map (docs/identification.md).
add_executable(quadftc-identify main.cpp)
target_link_libraries(quadftc-identify PRIVATE quadftc::tools)
quadftc_strict_warnings(quadftc-identify)

if(QUADFTC_BUILD_TESTS)
  # Runs the tool on the shared RCbenchmark log; SKIPPED (not passed) when the log is absent.
  add_test(NAME quadftc_identify_shared_log
    COMMAND ${CMAKE_COMMAND}
      -DTOOL=$<TARGET_FILE:quadftc-identify>
      -DLOG=${QUADFTC_SHARED_DIR}/data/thrust_stand/StepsTest_2020-05-22_102946.csv
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_identify.cmake)
  set_tests_properties(quadftc_identify_shared_log PROPERTIES
    SKIP_REGULAR_EXPRESSION "SKIPPED: shared thrust-stand log not found")
  # A missing log is an error with a non-zero exit.
  add_test(NAME quadftc_identify_missing_log
    COMMAND quadftc-identify ${CMAKE_CURRENT_BINARY_DIR}/no_such_log.csv --pole-pairs 1)
  set_tests_properties(quadftc_identify_missing_log PROPERTIES WILL_FAIL TRUE)
endif()
