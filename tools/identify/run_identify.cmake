# ctest driver: cmake -DTOOL=<quadftc-identify> -DLOG=<csv> -P run_identify.cmake
# Prints "SKIPPED: ..." (matched by SKIP_REGULAR_EXPRESSION) when the shared log is absent.
if(NOT EXISTS "${LOG}")
  message("SKIPPED: shared thrust-stand log not found at ${LOG} (set QUADFTC_SHARED_DIR)")
  return()
endif()

# Pole pairs 1: see docs/identification.md for why the log's speed column is read as shaft speed.
foreach(args "--pole-pairs;1" "--pole-pairs;1;--units;rad/s" "--pole-pairs;1;--emit-header")
  execute_process(COMMAND "${TOOL}" "${LOG}" ${args}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message("${out}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "quadftc-identify ${args} failed (${rc}): ${err}")
  endif()
  if(NOT out MATCHES "rho += [0-9]\\.[0-9]+e-[0-9]+" OR NOT out MATCHES "kappa = [0-9]\\.[0-9]+e-[0-9]+")
    message(FATAL_ERROR "quadftc-identify ${args}: rho/kappa not in scientific notation")
  endif()
endforeach()

# The all-zero optical column must be refused with a line/column error and exit 1.
execute_process(COMMAND "${TOOL}" "${LOG}" --speed-column optical
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "line 2, column 'Motor Optical Speed \\(RPM\\)'")
  message(FATAL_ERROR "expected the all-zero optical column to be refused, got ${rc}: ${err}")
endif()
