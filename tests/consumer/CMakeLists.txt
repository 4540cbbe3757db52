# A downstream project that uses quadftc in one of three ways (QUADFTC_CONSUME):
#   find_package    — an installed quadftc (CMAKE_PREFIX_PATH points at the prefix)
#   add_subdirectory — the source tree (QUADFTC_SOURCE)
#   fetchcontent    — FetchContent from a local git repository (QUADFTC_SOURCE)
# Two executables: `consumer` links the flight target only and fails to compile if a sim or
# tools header is reachable from it; `consumer_sim` links quadftc::sim.
cmake_minimum_required(VERSION 3.20)
project(quadftc_consumer LANGUAGES CXX)

set(QUADFTC_CONSUME "find_package" CACHE STRING "find_package | add_subdirectory | fetchcontent")

if(QUADFTC_CONSUME STREQUAL "find_package")
  find_package(quadftc 0.1 CONFIG REQUIRED COMPONENTS sim tools)
elseif(QUADFTC_CONSUME STREQUAL "add_subdirectory")
  add_subdirectory(${QUADFTC_SOURCE} quadftc)
elseif(QUADFTC_CONSUME STREQUAL "fetchcontent")
  include(FetchContent)
  FetchContent_Declare(quadftc GIT_REPOSITORY ${QUADFTC_SOURCE} GIT_TAG HEAD)
  FetchContent_MakeAvailable(quadftc)
else()
  message(FATAL_ERROR "unknown QUADFTC_CONSUME=${QUADFTC_CONSUME}")
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE quadftc::quadftc)

add_executable(consumer_sim sim_main.cpp)
target_link_libraries(consumer_sim PRIVATE quadftc::sim)
