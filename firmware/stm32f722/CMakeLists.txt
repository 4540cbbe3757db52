# STM32F722RET6 firmware example, cross-compiled with the m7 toolchain (cmake --preset m7;
# the host build skips this directory). Produces quadftc_stm32f722.elf and .bin and prints
# arm-none-eabi-size. Flash the .bin at 0x08000000 (st-flash, STM32CubeProgrammer, ...).

add_executable(quadftc_stm32f722
  startup.cpp board.cpp peripherals.cpp mpu9250.cpp flight_control.cpp log_line.cpp main.cpp)
set_target_properties(quadftc_stm32f722 PROPERTIES SUFFIX ".elf"
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stm32f722.ld)
target_link_libraries(quadftc_stm32f722 PRIVATE quadftc::quadftc)
target_link_options(quadftc_stm32f722 PRIVATE
  -T${CMAKE_CURRENT_SOURCE_DIR}/stm32f722.ld
  -Wl,-Map=$<TARGET_FILE_DIR:quadftc_stm32f722>/quadftc_stm32f722.map)
quadftc_strict_warnings(quadftc_stm32f722)
add_custom_command(TARGET quadftc_stm32f722 POST_BUILD
  COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:quadftc_stm32f722>
          $<TARGET_FILE_DIR:quadftc_stm32f722>/quadftc_stm32f722.bin
  COMMAND ${CMAKE_SIZE} $<TARGET_FILE:quadftc_stm32f722>
  VERBATIM)

# The one-call variant of the control step (loop.step(), whole-step timing) must keep
# compiling too.
add_library(quadftc_stm32f722_one_call OBJECT flight_control.cpp)
target_compile_definitions(quadftc_stm32f722_one_call PRIVATE FLIGHT_CONTROL_ONE_CALL)
target_link_libraries(quadftc_stm32f722_one_call PRIVATE quadftc::quadftc)
quadftc_strict_warnings(quadftc_stm32f722_one_call)
