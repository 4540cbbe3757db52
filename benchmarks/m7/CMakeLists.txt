# Cortex-M7 images for QEMU's mps2-an500, built only through the m7 toolchain
# (cmake --preset m7; scripts/m7.sh builds them and runs the tests of tests/m7):
#   quadftc_m7_bench.elf   instructions per call and code size of every kernel (SysTick)
#   quadftc_m7_trace.elf   each kernel once, for the executed-instruction trace (cycle estimate)
#   quadftc_m7_exp1.elf    the closed-loop exp1 run (plant + AttitudeLoop), recovery metrics
# plus quadftc_m7_headers: every public header compiled alone with the M7 flags.

find_program(QUADFTC_QEMU_ARM qemu-system-arm)

add_library(quadftc_m7_harness OBJECT startup_mps2.cpp)
target_include_directories(quadftc_m7_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
quadftc_strict_warnings(quadftc_m7_harness)

function(quadftc_m7_image name)
  add_executable(${name} ${ARGN} $<TARGET_OBJECTS:quadftc_m7_harness>)
  set_target_properties(${name} PROPERTIES SUFFIX ".elf")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE quadftc::quadftc)
  target_link_options(${name} PRIVATE
    -T${CMAKE_CURRENT_SOURCE_DIR}/mps2_an500.ld
    -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map)
  set_target_properties(${name} PROPERTIES LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an500.ld)
  quadftc_strict_warnings(${name})
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${name}>
    VERBATIM)
endfunction()

quadftc_m7_image(quadftc_m7_bench bench_main.cpp kernels.cpp)
quadftc_m7_image(quadftc_m7_trace trace_main.cpp kernels.cpp)
quadftc_m7_image(quadftc_m7_exp1 exp1_main.cpp)
target_link_libraries(quadftc_m7_exp1 PRIVATE quadftc::sim)

# Every public header compiles alone for the M7, strict warnings included. A header that
# is desktop-only by design says so with the marker `quadftc: host-only` in its first lines.
file(GLOB_RECURSE m7_headers CONFIGURE_DEPENDS
  RELATIVE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/include/quadftc/*.hpp)
set(m7_header_sources)
set(m7_host_only_headers)
foreach(header IN LISTS m7_headers)
  file(STRINGS ${PROJECT_SOURCE_DIR}/include/${header} marker LIMIT_COUNT 1 REGEX "quadftc: host-only")
  if(marker)
    list(APPEND m7_host_only_headers ${header})
    continue()
  endif()
  string(MAKE_C_IDENTIFIER ${header} id)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/headers/${id}.cpp)
  file(CONFIGURE OUTPUT ${out} CONTENT "#include <${header}>\n#include <${header}>\n")
  list(APPEND m7_header_sources ${out})
endforeach()
if(m7_host_only_headers)
  message(STATUS "quadftc m7: host-only headers not compiled for the M7: ${m7_host_only_headers}")
endif()
add_library(quadftc_m7_headers OBJECT ${m7_header_sources})
target_link_libraries(quadftc_m7_headers PRIVATE quadftc::quadftc)
quadftc_strict_warnings(quadftc_m7_headers)


# The checks of these images (proofs, regression gate, closed-loop equivalence) are ctest
# tests in tests/m7; this directory only builds what is measured.
enable_testing()
add_subdirectory(${PROJECT_SOURCE_DIR}/tests/m7 ${CMAKE_BINARY_DIR}/tests/m7)
