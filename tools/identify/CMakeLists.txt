# quadftc-identify: thrust-stand identification of rho, kappa and the PWM map (docs/identification.md).
add_executable(quadftc-identify main.cpp)
target_include_directories(quadftc-identify PRIVATE ${PROJECT_SOURCE_DIR}/tools/common)
target_link_libraries(quadftc-identify PRIVATE quadftc::tools CLI11::CLI11 nlohmann_json::nlohmann_json)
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

if(QUADFTC_BUILD_TESTS)
  # --json on a log built from known coefficients (testdata/README.md): every field against
  # the values the log was made from, in rpm and rad/s, optical and electrical speed; and
  # exit status 2 for bad options.
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  add_test(NAME quadftc_identify_json
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_json.py
            $<TARGET_FILE:quadftc-identify> ${CMAKE_CURRENT_SOURCE_DIR}/testdata/exact_steps.csv
            ${CMAKE_CURRENT_BINARY_DIR}/json_out)
endif()
