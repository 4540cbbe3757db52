# quadftc-sim: the closed-loop simulation CLI. Scenarios, plant and metrics live
# in sim/include/quadftc/sim/ (quadftc::sim); this target parses arguments (CLI11), reads
# scenario files (nlohmann-json, tools/common/scenario_file.hpp) and writes files.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(quadftc-sim main.cpp)
target_include_directories(quadftc-sim PRIVATE ${PROJECT_SOURCE_DIR}/tools/common)
target_link_libraries(quadftc-sim PRIVATE quadftc::sim CLI11::CLI11 nlohmann_json::nlohmann_json)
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
  # scripts/reproduce.py flies every controller this lists.
  add_test(NAME sim_cli_list_controllers COMMAND quadftc-sim --list-controllers)
  set_tests_properties(sim_cli_list_controllers PROPERTIES
    PASS_REGULAR_EXPRESSION "adaptive .*pid .*indi .*indi-adaptive ")
  add_test(NAME sim_cli_help COMMAND quadftc-sim --help)
  set_tests_properties(sim_cli_help PROPERTIES PASS_REGULAR_EXPRESSION "--scenario-file")
  add_test(NAME sim_cli_bad_scenario COMMAND quadftc-sim --scenario nope --controller adaptive
           --preset tuned --out ${sim_out}/bad)
  set_tests_properties(sim_cli_bad_scenario PROPERTIES WILL_FAIL TRUE)
  add_test(NAME sim_cli_bad_number COMMAND quadftc-sim --scenario exp1 --controller adaptive
           --preset tuned --out ${sim_out}/bad --duration 1x)
  set_tests_properties(sim_cli_bad_number PROPERTIES WILL_FAIL TRUE)
  add_test(NAME sim_cli_missing_out COMMAND quadftc-sim --scenario exp1 --controller pid --preset tuned)
  set_tests_properties(sim_cli_missing_out PROPERTIES WILL_FAIL TRUE)

  # Scenario files: the shipped exp1.json flies like --scenario exp1 (same metrics.json
  # numbers, checked by compare_metrics.py), and bad files fail with a message naming the
  # field. A failing command's exit status and its message are both checked by
  # expect_failure.cmake (ctest's WILL_FAIL inverts PASS_REGULAR_EXPRESSION's verdict, so
  # the two properties cannot be combined for this).
  add_test(NAME sim_cli_file_exp1
    COMMAND quadftc-sim --scenario-file ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/exp1.json --controller adaptive
            --preset tuned --out ${sim_out}/file_exp1 --seed 1 --log-every 1)
  # bad_scenarios/expected.txt: one line per bad file, "NAME REGEX" (the message it must print).
  file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/bad_scenarios/expected.txt expectations)
  foreach(line IN LISTS expectations)
    string(REGEX MATCH "^([^ ]+) (.*)$" _ "${line}")
    set(bad_name ${CMAKE_MATCH_1})
    set(bad_regex ${CMAKE_MATCH_2})
    add_test(NAME sim_cli_bad_file_${bad_name}
      COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:quadftc-sim>;--scenario-file;${CMAKE_CURRENT_SOURCE_DIR}/bad_scenarios/${bad_name}.json;--controller;pid;--preset;tuned;--out;${sim_out}/bad_file"
              "-DREGEX=${bad_regex}" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
  endforeach()

  # The shipped scenario files equal the built-in named scenarios (scenario.hpp).
  find_package(GTest)
  if(GTest_FOUND)
    add_executable(test_scenario_files test_scenario_files.cpp)
    target_include_directories(test_scenario_files PRIVATE ${PROJECT_SOURCE_DIR}/tools/common)
    target_link_libraries(test_scenario_files PRIVATE quadftc::sim nlohmann_json::nlohmann_json GTest::gtest_main)
    target_compile_definitions(test_scenario_files PRIVATE
      QUADFTC_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenarios"
      QUADFTC_BAD_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bad_scenarios")
    quadftc_strict_warnings(test_scenario_files)
    add_test(NAME test_scenario_files COMMAND test_scenario_files)
  endif()

  if(Python3_Interpreter_FOUND)
    # metrics.json recomputed from the CSV of the same run, and the exp1 acceptance checks.
    add_test(NAME sim_cli_metrics_match_csv
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_metrics.py
              ${sim_out}/exp1_adaptive --expect-stable)
    set_tests_properties(sim_cli_metrics_match_csv PROPERTIES DEPENDS sim_cli_exp1_adaptive)
    add_test(NAME sim_cli_file_exp1_matches_named
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/compare_metrics.py
              ${sim_out}/exp1_adaptive/metrics.json ${sim_out}/file_exp1/metrics.json)
    set_tests_properties(sim_cli_file_exp1_matches_named PROPERTIES DEPENDS "sim_cli_exp1_adaptive;sim_cli_file_exp1")
    add_test(NAME sim_cli_tilt20_nominal
      COMMAND quadftc-sim --scenario no-fault-tilt20 --controller nominal --preset tuned
              --out ${sim_out}/tilt20_nominal --seed 3 --log-every 1 --duration 6)
    add_test(NAME sim_cli_tilt20_metrics_match_csv
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_metrics.py ${sim_out}/tilt20_nominal)
    set_tests_properties(sim_cli_tilt20_metrics_match_csv PROPERTIES DEPENDS sim_cli_tilt20_nominal)
    # INDI (plain and adaptive) and the paper's gradient adaptive law on exp1 ("adaptive", the
    # composite law, is sim_cli_exp1_adaptive above): stable, metrics recomputed from the CSV,
    # estimates in Theta.
    foreach(indi indi indi-adaptive indi-estimator adaptive-gradient)
      add_test(NAME sim_cli_exp1_${indi}
        COMMAND quadftc-sim --scenario exp1 --controller ${indi} --preset tuned
                --out ${sim_out}/exp1_${indi} --seed 1 --log-every 1)
      add_test(NAME sim_cli_exp1_${indi}_metrics_match_csv
        COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_metrics.py ${sim_out}/exp1_${indi} --expect-stable)
      set_tests_properties(sim_cli_exp1_${indi}_metrics_match_csv PROPERTIES DEPENDS sim_cli_exp1_${indi})
    endforeach()

    # Yaw traded for thrust (the default) against --no-yaw-trade on speed-loss (attitude mode,
    # composite law): only the trade holds altitude (check_yaw_trade.py).
    foreach(trade trade no_trade)
      set(trade_flag "")
      if(trade STREQUAL "no_trade")
        set(trade_flag "--no-yaw-trade")
      endif()
      add_test(NAME sim_cli_speed_loss_${trade}
        COMMAND quadftc-sim --scenario speed-loss --controller adaptive --preset tuned ${trade_flag}
                --out ${sim_out}/speed_loss_${trade} --seed 1 --duration 12)
    endforeach()
    add_test(NAME sim_cli_yaw_trade_holds_altitude
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_yaw_trade.py
              ${sim_out}/speed_loss_trade ${sim_out}/speed_loss_no_trade)
    set_tests_properties(sim_cli_yaw_trade_holds_altitude PROPERTIES
      DEPENDS "sim_cli_speed_loss_trade;sim_cli_speed_loss_no_trade")

    # The setpoint's reference feed-forward (the default) against --no-feed-forward on the
    # campaign's roll manoeuvre: with it the law follows the moving q_d, and with
    # --aided-attitude the filter too (check_feed_forward.py).
    foreach(ff ff no_ff aided)
      set(ff_flag "")
      if(ff STREQUAL "no_ff")
        set(ff_flag "--no-feed-forward")
      elseif(ff STREQUAL "aided")
        set(ff_flag "--aided-attitude")
      endif()
      add_test(NAME sim_cli_roll_ramp_${ff}
        COMMAND quadftc-sim --scenario-file ${CMAKE_CURRENT_SOURCE_DIR}/manoeuvres/roll-ramp.json ${ff_flag}
                --out ${sim_out}/roll_ramp_${ff} --seed 1)
    endforeach()
    add_test(NAME sim_cli_feed_forward_follows_the_ramp
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_feed_forward.py
              ${sim_out}/roll_ramp_ff ${sim_out}/roll_ramp_no_ff ${sim_out}/roll_ramp_aided)
    set_tests_properties(sim_cli_feed_forward_follows_the_ramp PROPERTIES
      DEPENDS "sim_cli_roll_ramp_ff;sim_cli_roll_ramp_no_ff;sim_cli_roll_ramp_aided")

    # Rotor 1's motor reaches sqrt(0.8) of its commanded speed (--fault-site motor): with
    # --esc-telemetry the fault report names rotor 1 alone and its speed ratio shows the motor
    # (check_telemetry.py; docs/theory.md section 11.10).
    # The same with the replies as bidirectional DShot sends them: the DShot resolution, one
    # step late, 5 % lost (docs/simulation.md, "ESC telemetry as it arrives").
    foreach(tel telemetry model dshot)
      set(tel_flag "")
      if(tel STREQUAL "telemetry")
        set(tel_flag "--esc-telemetry")
      elseif(tel STREQUAL "dshot")
        set(tel_flag --esc-telemetry --telemetry-model dshot --telemetry-delay 1 --telemetry-drop 0.05)
      endif()
      add_test(NAME sim_cli_motor_fault_${tel}
        COMMAND quadftc-sim --scenario exp1 --controller adaptive --preset tuned --altitude --fault-rotor 1
                --fault-factor 0.8 --fault-site motor ${tel_flag} --out ${sim_out}/motor_fault_${tel} --seed 1
                --duration 10 --log-every 50)
    endforeach()
    add_test(NAME sim_cli_telemetry_names_the_faulted_rotor
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_telemetry.py
              ${sim_out}/motor_fault_telemetry ${sim_out}/motor_fault_model)
    set_tests_properties(sim_cli_telemetry_names_the_faulted_rotor PROPERTIES
      DEPENDS "sim_cli_motor_fault_telemetry;sim_cli_motor_fault_model")
    add_test(NAME sim_cli_dshot_telemetry_names_the_faulted_rotor
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_telemetry.py
              ${sim_out}/motor_fault_dshot ${sim_out}/motor_fault_model dshot)
    set_tests_properties(sim_cli_dshot_telemetry_names_the_faulted_rotor PROPERTIES
      DEPENDS "sim_cli_motor_fault_dshot;sim_cli_motor_fault_model")

    # The fault estimator corrected on every 4th step (--estimator-interval 4, docs/theory.md
    # section 11.11): a rotor fault is still reported on rotor 1 alone (check_interval.py).
    add_test(NAME sim_cli_estimator_interval_4
      COMMAND quadftc-sim --scenario exp1 --controller adaptive --preset tuned --altitude --fault-rotor 1
              --fault-factor 0.8 --estimator-interval 4 --out ${sim_out}/estimator_interval_4 --seed 1
              --duration 10 --log-every 50)
    add_test(NAME sim_cli_estimator_interval_names_the_faulted_rotor
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_interval.py ${sim_out}/estimator_interval_4 4)
    set_tests_properties(sim_cli_estimator_interval_names_the_faulted_rotor PROPERTIES
      DEPENDS sim_cli_estimator_interval_4)

    # The switching loop (sim/spinning_flight.hpp): metrics.json recomputed from the CSV.
    # X450: rotor 1 lost at 5 s is reported and the reduced law is on within 50 ms; exp1's
    # partial fault switches nothing and costs less than 0.5 m; the paper's testbed reports
    # its touchdown after a rotor loss (docs/rotor_loss.md).
    add_test(NAME sim_cli_x450_rotor_loss
      COMMAND quadftc-sim --vehicle rflysim-x450 --scenario rotor-loss --out ${sim_out}/x450_rotor_loss
              --seed 1 --log-every 1 --duration 10)
    add_test(NAME sim_cli_x450_rotor_loss_metrics
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_switching.py ${sim_out}/x450_rotor_loss
              --fault-time 5 --lost-rotor 1)
    set_tests_properties(sim_cli_x450_rotor_loss_metrics PROPERTIES DEPENDS sim_cli_x450_rotor_loss)
    add_test(NAME sim_cli_x450_exp1
      COMMAND quadftc-sim --vehicle rflysim-x450 --controller switching --scenario exp1
              --out ${sim_out}/x450_exp1 --seed 2 --log-every 1 --duration 10)
    add_test(NAME sim_cli_x450_exp1_metrics
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_switching.py ${sim_out}/x450_exp1
              --fault-time 5 --no-crash --max-altitude-loss 0.5)
    set_tests_properties(sim_cli_x450_exp1_metrics PROPERTIES DEPENDS sim_cli_x450_exp1)
    add_test(NAME sim_cli_paper_switching_rotor_loss
      COMMAND quadftc-sim --vehicle paper --controller switching --scenario rotor-loss
              --out ${sim_out}/paper_switching --seed 1 --log-every 1 --duration 12)
    add_test(NAME sim_cli_paper_switching_rotor_loss_metrics
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_switching.py ${sim_out}/paper_switching
              --fault-time 5 --lost-rotor 1)
    set_tests_properties(sim_cli_paper_switching_rotor_loss_metrics PROPERTIES DEPENDS sim_cli_paper_switching_rotor_loss)
  endif()
  # Only the switching loop has an X450 build; the others are refused, with a message.
  add_test(NAME sim_cli_x450_refuses_registry_controller
    COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:quadftc-sim>;--vehicle;rflysim-x450;--scenario;exp1;--controller;adaptive;--preset;tuned;--out;${sim_out}/bad_x450"
            "-DREGEX=flies --controller switching only" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
  add_test(NAME sim_cli_switching_refuses_initial_attitude
    COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:quadftc-sim>;--controller;switching;--scenario;no-fault-tilt20;--out;${sim_out}/bad_switching"
            "-DREGEX=does not fly an initial attitude" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
  add_test(NAME sim_cli_switching_refuses_aided_attitude
    COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:quadftc-sim>;--controller;switching;--scenario;rotor-loss;--aided-attitude;--out;${sim_out}/bad_switching_aided"
            "-DREGEX=does not fly --aided-attitude" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
  add_test(NAME sim_cli_switching_refuses_estimator_interval
    COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:quadftc-sim>;--controller;switching;--scenario;rotor-loss;--estimator-interval;4;--out;${sim_out}/bad_switching_interval"
            "-DREGEX=does not fly --estimator-interval" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
endif()
