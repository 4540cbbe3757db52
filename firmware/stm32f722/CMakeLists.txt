# STM32F722RET6 firmware example, cross-compiled with the m7 toolchain (cmake --preset m7;
# the host build skips this directory). One image per ESC protocol, each an .elf (+ .bin
# and .map) in build/m7/firmware/stm32f722/, with arm-none-eabi-size printed after the link.
# The protocol images fly the paper's pipeline (PaperAdaptiveFtc: no FaultEstimator, the
# fault fields of the log line stay healthy), which keeps the control code within 32 KiB:
#   quadftc_stm32f722_pwm         1-2 ms PWM at 400 Hz
#   quadftc_stm32f722_oneshot125  OneShot125 at 2 kHz
#   quadftc_stm32f722_multishot   Multishot at 4 kHz, the paper's eq. (35) calibration
#   quadftc_stm32f722_dshot300    DShot300 by timer DMA
#   quadftc_stm32f722_dshot600    DShot600 by timer DMA
# and one image with the FaultEstimator (AdaptiveFtc<float>: per-rotor fault report on the
# log line; its control code is larger than 32 KiB, README.md gives the sizes):
#   quadftc_stm32f722             Multishot, with the fault estimator
# Flash the .bin at 0x08000000 or the .elf by address (README.md: OpenOCD, st-flash,
# STM32CubeProgrammer).

# Everything that depends neither on the protocol nor on the controller, compiled once.
add_library(quadftc_stm32f722_common OBJECT
  startup.cpp board.cpp peripherals.cpp mpu9250.cpp log_line.cpp)
target_link_libraries(quadftc_stm32f722_common PUBLIC quadftc::quadftc)
quadftc_strict_warnings(quadftc_stm32f722_common)
# The control step: without the FaultEstimator (the protocol images) and with it.
add_library(quadftc_stm32f722_control OBJECT flight_control.cpp)
target_link_libraries(quadftc_stm32f722_control PUBLIC quadftc::quadftc)
quadftc_strict_warnings(quadftc_stm32f722_control)
add_library(quadftc_stm32f722_control_paper OBJECT flight_control.cpp)
target_compile_definitions(quadftc_stm32f722_control_paper PRIVATE FW_FAULT_ESTIMATOR=0)
target_link_libraries(quadftc_stm32f722_control_paper PUBLIC quadftc::quadftc)
quadftc_strict_warnings(quadftc_stm32f722_control_paper)

function(quadftc_stm32f722_image name protocol control)
  add_executable(${name} main.cpp esc_output.cpp $<TARGET_OBJECTS:quadftc_stm32f722_common>
    $<TARGET_OBJECTS:${control}>)
  target_compile_definitions(${name} PRIVATE FW_ESC_PROTOCOL=${protocol})
  set_target_properties(${name} PROPERTIES SUFFIX ".elf"
    LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stm32f722.ld)
  target_link_libraries(${name} PRIVATE quadftc::quadftc)
  target_link_options(${name} PRIVATE
    -T${CMAKE_CURRENT_SOURCE_DIR}/stm32f722.ld
    -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map)
  quadftc_strict_warnings(${name})
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:${name}> $<TARGET_FILE_DIR:${name}>/${name}.bin
    COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${name}>
    VERBATIM)
endfunction()

foreach(protocol pwm oneshot125 multishot dshot300 dshot600)
  quadftc_stm32f722_image(quadftc_stm32f722_${protocol} ${protocol} quadftc_stm32f722_control_paper)
endforeach()
quadftc_stm32f722_image(quadftc_stm32f722 multishot quadftc_stm32f722_control)

# Builds every image at once: cmake --build --preset m7 --target quadftc_stm32f722_all
add_custom_target(quadftc_stm32f722_all DEPENDS
  quadftc_stm32f722_pwm quadftc_stm32f722_oneshot125 quadftc_stm32f722_multishot
  quadftc_stm32f722_dshot300 quadftc_stm32f722_dshot600 quadftc_stm32f722)

# The one-call variant of the control step (loop.step(), whole-step timing) must keep
# compiling too.
add_library(quadftc_stm32f722_one_call OBJECT flight_control.cpp)
target_compile_definitions(quadftc_stm32f722_one_call PRIVATE FLIGHT_CONTROL_ONE_CALL)
target_link_libraries(quadftc_stm32f722_one_call PRIVATE quadftc::quadftc)
quadftc_strict_warnings(quadftc_stm32f722_one_call)
