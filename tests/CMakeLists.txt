find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/test_*.cpp is one test executable (one GoogleTest file per header).
file(GLOB quadftc_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src IN LISTS quadftc_test_sources)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE quadftc::quadftc quadftc::sim quadftc::tools GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # Eigen's run-time allocation check: set_is_malloc_allowed(false) then traps any heap use.
  target_compile_definitions(${name} PRIVATE
    EIGEN_RUNTIME_NO_MALLOC
    QUADFTC_SHARED_DIR="${QUADFTC_SHARED_DIR}")
  quadftc_strict_warnings(${name})
  # ctest label: the part under test (docs/architecture.md, "Where the checks live"). One
  # label each: gtest_discover_tests flattens a list-valued property.
  if(name MATCHES "^test_sim_")
    set(label sim)
  elseif(name MATCHES "^test_(identification|lag_error)$")
    set(label tools)
  elseif(name MATCHES "^test_(campaign|adversarial)$")
    set(label closed_loop)
  else()
    set(label flight)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label})
endforeach()

# quadftc-campaign's est_lag_error (tools/common/lag_error.hpp).
if(TARGET test_lag_error)
  target_include_directories(test_lag_error PRIVATE ${PROJECT_SOURCE_DIR}/tools/common)
endif()

# The closed-loop campaigns fly minutes of simulated flight; with Eigen at -O0 that takes
# many minutes, so they are optimised in Debug too (asserts stay on).
foreach(heavy test_campaign test_adversarial test_sim_closed_loop test_indi test_sim_gyroscopic test_reduced_attitude
        test_fault_estimator test_fault_closed_loop test_sim_yaw_trade)
  if(TARGET ${heavy})
    target_compile_options(${heavy} PRIVATE $<$<CONFIG:Debug>:-O2>)
  endif()
endforeach()

# Each public header of the three parts compiles on its own (self-containment).
set(selfcontained_sources)
foreach(part include sim/include tools/include)
  file(GLOB_RECURSE part_headers CONFIGURE_DEPENDS
    RELATIVE ${PROJECT_SOURCE_DIR}/${part} ${PROJECT_SOURCE_DIR}/${part}/quadftc/*.hpp)
  foreach(header IN LISTS part_headers)
    string(MAKE_C_IDENTIFIER ${header} id)
    set(out ${CMAKE_CURRENT_BINARY_DIR}/selfcontained/${id}.cpp)
    file(CONFIGURE OUTPUT ${out} CONTENT "#include <${header}>\n#include <${header}>\n")
    list(APPEND selfcontained_sources ${out})
  endforeach()
endforeach()
add_library(quadftc_header_selfcontained OBJECT ${selfcontained_sources})
target_link_libraries(quadftc_header_selfcontained PRIVATE quadftc::quadftc quadftc::sim quadftc::tools)
quadftc_strict_warnings(quadftc_header_selfcontained)

# Downstream use: find_package of an installed tree, add_subdirectory, FetchContent.
foreach(mode find_package add_subdirectory)
  add_test(NAME consumer_${mode}
    COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DSOURCE=${PROJECT_SOURCE_DIR}
            -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_${mode}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
endforeach()
# FetchContent clones the committed tree, so it runs only in a git checkout.
if(EXISTS ${PROJECT_SOURCE_DIR}/.git)
  add_test(NAME consumer_fetchcontent
    COMMAND ${CMAKE_COMMAND} -DMODE=fetchcontent -DSOURCE=${PROJECT_SOURCE_DIR}
            -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_fetchcontent
            -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
endif()
set_tests_properties(consumer_find_package consumer_add_subdirectory PROPERTIES TIMEOUT 300)
set_tests_properties(consumer_find_package consumer_add_subdirectory PROPERTIES LABELS consumer)
if(TEST consumer_fetchcontent)
  set_tests_properties(consumer_fetchcontent PROPERTIES LABELS consumer)
endif()
