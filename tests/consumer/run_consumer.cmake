# cmake -DMODE=<mode> -DSOURCE=<quadftc source> -DWORK=<scratch dir> -P run_consumer.cmake
# Configures, builds and runs the consumer project (flight-only and sim executables) for one
# consumption mode. For find_package it first configures and installs quadftc itself into
# WORK/prefix.
foreach(var MODE SOURCE WORK)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "run_consumer.cmake needs -D${var}=...")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGV}")
  endif()
endfunction()

file(REMOVE_RECURSE ${WORK})
set(extra)
if(MODE STREQUAL "find_package")
  run(${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/quadftc-build
      -DQUADFTC_BUILD_TESTS=OFF -DQUADFTC_BUILD_BENCHMARKS=OFF -DQUADFTC_BUILD_EXAMPLES=OFF
      -DQUADFTC_BUILD_TOOLS=OFF
      -DQUADFTC_INSTALL=ON -DCMAKE_INSTALL_PREFIX=${WORK}/prefix)
  run(${CMAKE_COMMAND} --install ${WORK}/quadftc-build)
  if(NOT EXISTS ${WORK}/prefix/share/cmake/quadftc/quadftcConfigVersion.cmake)
    message(FATAL_ERROR "install did not write quadftcConfigVersion.cmake")
  endif()
  set(extra -DCMAKE_PREFIX_PATH=${WORK}/prefix)
endif()
run(${CMAKE_COMMAND} -S ${CMAKE_CURRENT_LIST_DIR} -B ${WORK}/consumer-build
    -DQUADFTC_CONSUME=${MODE} -DQUADFTC_SOURCE=${SOURCE} ${extra})
run(${CMAKE_COMMAND} --build ${WORK}/consumer-build)
run(${WORK}/consumer-build/consumer)
run(${WORK}/consumer-build/consumer_sim)
