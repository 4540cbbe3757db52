# Runs CMD (a ;-list) and passes when it exits non-zero AND its stderr matches REGEX.
execute_process(COMMAND ${CMD} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "expected a failure, the command succeeded:\n${out}")
endif()
if(NOT err MATCHES "${REGEX}")
  message(FATAL_ERROR "exit ${rc}, but stderr does not match '${REGEX}':\n${err}")
endif()
message(STATUS "failed as expected (exit ${rc}): ${err}")
