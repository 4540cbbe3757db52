cmake_minimum_required(VERSION 3.20)

project(quadftc
  VERSION 0.1.0
  DESCRIPTION "Adaptive backstepping fault-tolerant quadrotor control (header-only C++17)"
  LANGUAGES CXX)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(QUADFTC_TOP_LEVEL ON)
else()
  set(QUADFTC_TOP_LEVEL OFF)
endif()

option(QUADFTC_BUILD_TESTS "Build the GoogleTest suite" ${QUADFTC_TOP_LEVEL})
option(QUADFTC_BUILD_BENCHMARKS "Build the Google Benchmark host benchmarks" ${QUADFTC_TOP_LEVEL})
option(QUADFTC_BUILD_EXAMPLES "Build the host examples (examples/)" ${QUADFTC_TOP_LEVEL})
option(QUADFTC_BUILD_TOOLS "Build the desktop command-line tools (tools/)" ${QUADFTC_TOP_LEVEL})
option(QUADFTC_INSTALL "Generate the install target" ${QUADFTC_TOP_LEVEL})
option(QUADFTC_WARNINGS_AS_ERRORS "Treat warnings as errors on quadftc's own targets" OFF)
option(QUADFTC_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (clang++ only)" OFF)

# Eigen 3.4: use the caller's target when it already exists (add_subdirectory / FetchContent
# consumers that vendor Eigen), otherwise find the installed package.
if(NOT TARGET Eigen3::Eigen)
  find_package(Eigen3 3.4 REQUIRED CONFIG)
endif()

include(GNUInstallDirs)

# The three parts (docs/architecture.md):
#   quadftc::quadftc  include/            the flight headers: what a firmware includes (Eigen only)
#   quadftc::sim      sim/include/        the closed-loop simulator (plant, IMU model, scenarios)
#   quadftc::tools    tools/include/      desktop-only code: identification, log readers, CSV
add_library(quadftc INTERFACE)
add_library(quadftc::quadftc ALIAS quadftc)
target_compile_features(quadftc INTERFACE cxx_std_17)
target_include_directories(quadftc INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(quadftc INTERFACE Eigen3::Eigen)

add_library(quadftc_sim INTERFACE)
add_library(quadftc::sim ALIAS quadftc_sim)
set_target_properties(quadftc_sim PROPERTIES EXPORT_NAME sim)
target_include_directories(quadftc_sim INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/sim/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/quadftc-sim>)
target_link_libraries(quadftc_sim INTERFACE quadftc)

add_library(quadftc_tools INTERFACE)
add_library(quadftc::tools ALIAS quadftc_tools)
set_target_properties(quadftc_tools PROPERTIES EXPORT_NAME tools)
target_include_directories(quadftc_tools INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/tools/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/quadftc-tools>)
target_link_libraries(quadftc_tools INTERFACE quadftc)

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(QuadftcWarnings)

# Where the shared reference data lives (tests read it at run time and skip when absent).
set(QUADFTC_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH
    "Folder holding data/madgwick_reference and data/thrust_stand")

# ctest at the top of the build tree sees every test, including the ones the examples,
# the Cortex-M7 benchmarks and the fuzzers add.
if(QUADFTC_BUILD_TESTS OR QUADFTC_BUILD_FUZZERS OR QUADFTC_CORTEX_M7)
  enable_testing()
endif()
if(QUADFTC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
# The STM32F722 firmware example: only with the Cortex-M7 toolchain (cmake --preset m7);
# before benchmarks/, whose M7 checks (tests/m7) prove its images.
if(QUADFTC_CORTEX_M7)
  add_subdirectory(firmware/stm32f722)
endif()
if(QUADFTC_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(QUADFTC_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(QUADFTC_BUILD_TOOLS AND NOT QUADFTC_CORTEX_M7)
  add_subdirectory(tools)
endif()
if(NOT QUADFTC_CORTEX_M7 AND QUADFTC_TOP_LEVEL)
  # Its hardware-independent sources (no register access) with host flags, never built
  # (EXCLUDE_FROM_ALL): they appear in compile_commands.json, so scripts/lint.sh analyses
  # them like the rest of the host code.
  add_library(quadftc_firmware_host_lint OBJECT EXCLUDE_FROM_ALL
    firmware/stm32f722/flight_control.cpp firmware/stm32f722/log_line.cpp)
  target_link_libraries(quadftc_firmware_host_lint PRIVATE quadftc::quadftc)
endif()
if(QUADFTC_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

if(QUADFTC_INSTALL)
  include(CMakePackageConfigHelpers)
  # Installed as in the source tree, each part under its own include directory, so a
  # consumer of quadftc::quadftc alone cannot reach the sim or tools headers
  # (tests/consumer checks it). find_package(quadftc COMPONENTS sim tools) names the parts.
  install(TARGETS quadftc quadftc_sim quadftc_tools EXPORT quadftcTargets)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY sim/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/quadftc-sim)
  install(DIRECTORY tools/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/quadftc-tools)
  install(EXPORT quadftcTargets
    NAMESPACE quadftc::
    DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/quadftc)
  configure_package_config_file(cmake/quadftcConfig.cmake.in
    ${PROJECT_BINARY_DIR}/quadftcConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/quadftc)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/quadftcConfigVersion.cmake
    COMPATIBILITY SameMajorVersion
    ARCH_INDEPENDENT)
  install(FILES
    ${PROJECT_BINARY_DIR}/quadftcConfig.cmake
    ${PROJECT_BINARY_DIR}/quadftcConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/quadftc)
endif()
