# With the m7 toolchain (cmake --preset m7) this directory hands over to the Cortex-M7
# images; on the host it builds the Google Benchmark suite:
#   build/<preset>/benchmarks/host/quadftc_bench_host [--benchmark_filter=...]
if(QUADFTC_CORTEX_M7)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../m7 ${CMAKE_BINARY_DIR}/benchmarks/m7)
  return()
endif()

find_package(benchmark REQUIRED)

add_executable(quadftc_bench_host bench_kernels.cpp)
target_include_directories(quadftc_bench_host PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../m7)  # bench_settings.hpp
target_link_libraries(quadftc_bench_host PRIVATE quadftc::quadftc benchmark::benchmark)
quadftc_strict_warnings(quadftc_bench_host)

# The closed-loop exp1 run in float on the host, printed in the format of the M7 image so
# scripts/m7.sh can compare the two.
add_executable(quadftc_exp1_host exp1_host.cpp)
target_include_directories(quadftc_exp1_host PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../m7)
target_link_libraries(quadftc_exp1_host PRIVATE quadftc::sim)
quadftc_strict_warnings(quadftc_exp1_host)
