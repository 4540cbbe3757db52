# Correctness checks and the regression gate of the Cortex-M7 images, as ctest tests of the
# m7 presets (added by benchmarks/m7/CMakeLists.txt after the images; run by scripts/m7.sh
# or `ctest --preset m7`). benchmarks/m7 only builds what is measured; every check is here,
# in m7_check.py (Python standard library).
#
#   m7_proof_symbols     no heap, exceptions, double helpers or printf in any image (canary first)
#   m7_proof_headers     every public header compiles alone for the M7
#   m7_proof_strict      every M7 unit built with one -O level and -Wdouble-promotion -Werror
#   m7_bench             instruction counts, code and state bytes of every kernel (QEMU -icount)
#   m7_gate              those against benchmarks/m7/baseline.json (+3 %) and budgets.json
#   m7_trace             one traced call per kernel: the cycle estimate of docs/benchmarks.md
#   m7_exp1, m7_host_exp1_build, m7_host_exp1, m7_exp1_equivalence
#                        closed-loop exp1 on the emulated M7 and on the host agree
#   m7_firmware_image    the STM32F722 image and .bin exist (sizes printed)
# Results: ${CMAKE_BINARY_DIR}/m7-results/ (bench.jsonl, cycles.jsonl, exp1 JSON).

find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(check ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/m7_check.py)
set(results ${CMAKE_BINARY_DIR}/m7-results)
file(MAKE_DIRECTORY ${results})
set(m7_bench_dir ${PROJECT_SOURCE_DIR}/benchmarks/m7)

string(TOUPPER "${CMAKE_BUILD_TYPE}" config)
string(REGEX MATCHALL "-O[0-9sgz]*" opt_flags "${CMAKE_CXX_FLAGS_${config}}")
list(GET opt_flags -1 expected_opt)

# Every firmware image: one per ESC protocol (firmware/stm32f722/CMakeLists.txt).
set(firmware_images quadftc_stm32f722 quadftc_stm32f722_pwm quadftc_stm32f722_oneshot125
    quadftc_stm32f722_multishot quadftc_stm32f722_dshot300 quadftc_stm32f722_dshot600)
set(images $<TARGET_FILE:quadftc_m7_bench> $<TARGET_FILE:quadftc_m7_trace> $<TARGET_FILE:quadftc_m7_exp1>)
foreach(fw IN LISTS firmware_images)
  list(APPEND images $<TARGET_FILE:${fw}>)
endforeach()
add_test(NAME m7_proof_symbols
  COMMAND ${check} symbols --nm ${CMAKE_NM} --objdump ${CMAKE_OBJDUMP} --cxx ${CMAKE_CXX_COMPILER} ${images})
add_test(NAME m7_proof_headers
  COMMAND ${check} headers --include-dir ${PROJECT_SOURCE_DIR}/include $<TARGET_OBJECTS:quadftc_m7_headers>
  COMMAND_EXPAND_LISTS)
add_test(NAME m7_proof_strict
  COMMAND ${check} strict --compile-commands ${CMAKE_BINARY_DIR}/compile_commands.json --opt=${expected_opt})

if(NOT QUADFTC_QEMU_ARM)
  message(STATUS "quadftc m7: qemu-system-arm not found: QEMU tests (bench, gate, trace, exp1) not added")
  return()
endif()
set(qemu ${QUADFTC_QEMU_ARM} -M mps2-an500 -nographic -monitor none -serial none
    -semihosting-config enable=on,target=native)

add_test(NAME m7_bench
  COMMAND ${check} run --out ${results}/bench.jsonl -- ${qemu} -icount shift=0 -kernel $<TARGET_FILE:quadftc_m7_bench>)
set_tests_properties(m7_bench PROPERTIES TIMEOUT 300 FIXTURES_SETUP m7_bench_json)
add_test(NAME m7_gate
  COMMAND ${check} gate --bench ${results}/bench.jsonl --baseline ${m7_bench_dir}/baseline.json
          --budgets ${m7_bench_dir}/budgets.json)
set_tests_properties(m7_gate PROPERTIES FIXTURES_REQUIRED m7_bench_json)
# The baseline and budgets are for the measured configuration (-O2) only.
if(NOT expected_opt STREQUAL "-O2")
  set_tests_properties(m7_gate PROPERTIES DISABLED TRUE)
endif()

add_test(NAME m7_trace
  COMMAND ${check} trace --elf $<TARGET_FILE:quadftc_m7_trace> --nm ${CMAKE_NM}
          --awk ${m7_bench_dir}/trace_cycles.awk --out ${results}/cycles.jsonl -- ${qemu})
set_tests_properties(m7_trace PROPERTIES TIMEOUT 600)

if(TARGET quadftc_m7_exp1)
  add_test(NAME m7_exp1 COMMAND ${check} run --out ${results}/m7-exp1.json -- ${qemu} -kernel $<TARGET_FILE:quadftc_m7_exp1>)
  set_tests_properties(m7_exp1 PROPERTIES TIMEOUT 600 PASS_REGULAR_EXPRESSION "\"diverged\": false"
                                          FIXTURES_SETUP m7_exp1_json)
  # The same run in float on the host: a host build of quadftc_exp1_host next to this one.
  add_test(NAME m7_host_exp1_build
    COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_BINARY_DIR}/host-exp1
            -P ${CMAKE_CURRENT_SOURCE_DIR}/build_host_exp1.cmake)
  set_tests_properties(m7_host_exp1_build PROPERTIES TIMEOUT 900 FIXTURES_SETUP host_exp1)
  add_test(NAME m7_host_exp1
    COMMAND ${check} run --out ${results}/host-exp1.json -- ${CMAKE_BINARY_DIR}/host-exp1/benchmarks/host/quadftc_exp1_host)
  set_tests_properties(m7_host_exp1 PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED host_exp1 FIXTURES_SETUP host_exp1_json)
  add_test(NAME m7_exp1_equivalence COMMAND ${check} exp1 ${results}/m7-exp1.json ${results}/host-exp1.json)
  set_tests_properties(m7_exp1_equivalence PROPERTIES FIXTURES_REQUIRED "m7_exp1_json;host_exp1_json")
endif()

# Flash of every image, whole and its control code (m7_check.py control_code_bytes); the
# control code of every protocol image (the paper's pipeline) must fit 32 KiB; the image with
# the fault estimator is printed (docs/benchmarks.md gives all of them).
foreach(fw IN LISTS firmware_images)
  set(limit --max-control-flash 32768)
  if(fw STREQUAL "quadftc_stm32f722")
    set(limit)
  endif()
  add_test(NAME m7_firmware_${fw} COMMAND ${check} firmware --size ${CMAKE_SIZE} --nm ${CMAKE_NM} ${limit} $<TARGET_FILE:${fw}>)
endforeach()
