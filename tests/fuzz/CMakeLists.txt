# libFuzzer targets (clang only): each fuzz_*.cpp is one fuzzer, built with
# -fsanitize=fuzzer,address,undefined and no recovery, so any sanitizer report or failed
# property is a crash. Each is also a ctest: a short run from an empty corpus with a fixed
# seed (-seed=1 -runs=QUADFTC_FUZZ_RUNS). scripts/fuzz.sh --long runs them for longer.

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "QUADFTC_BUILD_FUZZERS needs clang++ (libFuzzer); CMAKE_CXX_COMPILER is ${CMAKE_CXX_COMPILER_ID}")
endif()

set(QUADFTC_FUZZ_RUNS 50000 CACHE STRING "Inputs each fuzzer's ctest executes")

file(GLOB quadftc_fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src IN LISTS quadftc_fuzz_sources)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE quadftc::quadftc quadftc::sim quadftc::tools)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # Contract asserts stay on whatever the build type: a failed QUADFTC_ASSERT is a bug.
  target_compile_definitions(${name} PRIVATE QUADFTC_ENABLE_ASSERTS)
  target_compile_options(${name} PRIVATE -O1 -g -fno-omit-frame-pointer
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
  quadftc_strict_warnings(${name})
  add_test(NAME ${name} COMMAND ${name} -seed=1 -runs=${QUADFTC_FUZZ_RUNS} -max_len=4096 -print_final_stats=1
    -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/${name}-)
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 300
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endforeach()
