# cmake -DSOURCE=<repo> -DWORK=<dir> -P build_host_exp1.cmake: configure a host Release build
# (the default host compiler, strict warnings as errors) and build quadftc_exp1_host, the
# float exp1 run the m7_exp1_equivalence test compares with the emulated M7's.
foreach(var SOURCE WORK)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "build_host_exp1.cmake: -D${var}=... missing")
  endif()
endforeach()
execute_process(
  COMMAND ${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK} -DCMAKE_BUILD_TYPE=Release -DQUADFTC_BUILD_TESTS=OFF
          -DQUADFTC_BUILD_EXAMPLES=OFF -DQUADFTC_BUILD_BENCHMARKS=ON -DQUADFTC_INSTALL=OFF
          -DQUADFTC_WARNINGS_AS_ERRORS=ON
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "host configure failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK} --target quadftc_exp1_host -j 2 RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "host build of quadftc_exp1_host failed (${rc})")
endif()
