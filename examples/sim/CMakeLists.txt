# quadftc-sim: the closed-loop simulation CLI (issue #4). Scenarios, plant and metrics live
# in include/quadftc/sim/; this target only parses arguments and writes files.
add_executable(quadftc-sim main.cpp)
target_link_libraries(quadftc-sim PRIVATE quadftc::quadftc)
quadftc_strict_warnings(quadftc-sim)

if(QUADFTC_BUILD_TESTS)
  find_package(Python3 COMPONENTS Interpreter)
  set(sim_out ${CMAKE_CURRENT_BINARY_DIR}/ctest_out)
  # An exp1 adaptive run on the tuned preset: exits 0 and reports a stable run with
  # bounded estimates (the checker reads metrics.json).
  add_test(NAME sim_cli_exp1_adaptive
    COMMAND quadftc-sim --scenario exp1 --controller adaptive --preset tuned
            --out ${sim_out}/exp1_adaptive --seed 1 --log-every 1)
  add_test(NAME sim_cli_list COMMAND quadftc-sim --list)
  add_test(NAME sim_cli_bad_scenario COMMAND quadftc-sim --scenario nope --controller adaptive
           --preset tuned --out ${sim_out}/bad)
  set_tests_properties(sim_cli_bad_scenario PROPERTIES WILL_FAIL TRUE)
  add_test(NAME sim_cli_bad_number COMMAND quadftc-sim --scenario exp1 --controller adaptive
           --preset tuned --out ${sim_out}/bad --duration 1x)
  set_tests_properties(sim_cli_bad_number PROPERTIES WILL_FAIL TRUE)
  add_test(NAME sim_cli_missing_out COMMAND quadftc-sim --scenario exp1 --controller pid --preset tuned)
  set_tests_properties(sim_cli_missing_out PROPERTIES WILL_FAIL TRUE)
  if(Python3_Interpreter_FOUND)
    # metrics.json recomputed from the CSV of the same run, and the exp1 acceptance checks.
    add_test(NAME sim_cli_metrics_match_csv
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_metrics.py
              ${sim_out}/exp1_adaptive --expect-stable)
    set_tests_properties(sim_cli_metrics_match_csv PROPERTIES DEPENDS sim_cli_exp1_adaptive)
    add_test(NAME sim_cli_tilt20_nominal
      COMMAND quadftc-sim --scenario no-fault-tilt20 --controller nominal --preset tuned
              --out ${sim_out}/tilt20_nominal --seed 3 --log-every 1 --duration 6)
    add_test(NAME sim_cli_tilt20_metrics_match_csv
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_metrics.py ${sim_out}/tilt20_nominal)
    set_tests_properties(sim_cli_tilt20_metrics_match_csv PROPERTIES DEPENDS sim_cli_tilt20_nominal)
    # INDI (plain and adaptive) on exp1: stable, metrics recomputed from the CSV, estimates in Theta.
    foreach(indi indi indi-adaptive)
      add_test(NAME sim_cli_exp1_${indi}
        COMMAND quadftc-sim --scenario exp1 --controller ${indi} --preset tuned
                --out ${sim_out}/exp1_${indi} --seed 1 --log-every 1)
      add_test(NAME sim_cli_exp1_${indi}_metrics_match_csv
        COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_metrics.py ${sim_out}/exp1_${indi} --expect-stable)
      set_tests_properties(sim_cli_exp1_${indi}_metrics_match_csv PROPERTIES DEPENDS sim_cli_exp1_${indi})
    endforeach()
  endif()
endif()
