# quadftc-replay: offline rotor-loss detection on a PX4 ULog (docs/replay.md).
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
add_executable(quadftc-replay main.cpp)
target_include_directories(quadftc-replay PRIVATE ${PROJECT_SOURCE_DIR}/tools/common)
target_link_libraries(quadftc-replay PRIVATE quadftc::tools CLI11::CLI11 nlohmann_json::nlohmann_json)
quadftc_strict_warnings(quadftc-replay)

if(QUADFTC_BUILD_TESTS)
  # The two RflyMAD logs: motor 1 within 100 ms of the injection, nothing before it.
  # SKIPPED (not passed) when the shared logs are absent.
  add_test(NAME quadftc_replay_rflymad
    COMMAND ${CMAKE_COMMAND}
      -DTOOL=$<TARGET_FILE:quadftc-replay>
      -DDIR=${QUADFTC_SHARED_DIR}/data/rflymad
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_replay.cmake)
  set_tests_properties(quadftc_replay_rflymad PROPERTIES
    SKIP_REGULAR_EXPRESSION "SKIPPED: shared RflyMAD logs not found")
  add_test(NAME quadftc_replay_missing_log
    COMMAND quadftc-replay ${CMAKE_CURRENT_BINARY_DIR}/no_such_log.ulg)
  set_tests_properties(quadftc_replay_missing_log PROPERTIES WILL_FAIL TRUE)
  add_test(NAME quadftc_replay_not_a_ulog
    COMMAND quadftc-replay ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  set_tests_properties(quadftc_replay_not_a_ulog PROPERTIES WILL_FAIL TRUE)
endif()
