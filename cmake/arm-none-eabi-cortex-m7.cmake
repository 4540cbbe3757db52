# Cortex-M7 with the single-precision FPU (STM32F722 class), bare metal, GNU Arm toolchain
# (Debian 12: gcc-arm-none-eabi 12.2, libnewlib-arm-none-eabi, libstdc++-arm-none-eabi-newlib).
#
#   cmake --preset m7                       # or
#   cmake -S . -B build/m7 --toolchain cmake/arm-none-eabi-cortex-m7.cmake
#
# Flags and why:
# - -mcpu=cortex-m7 -mthumb -mfpu=fpv5-sp-d16 -mfloat-abi=hard: the F722's FPU is single
#   precision only; float arguments travel in s-registers. Any double arithmetic would become
#   a call to a soft-float __aeabi_d* helper, which scripts/m7.sh rejects.
# - -fno-exceptions -fno-rtti: quadftc never throws and has no virtual dispatch; this keeps
#   the unwinder and type-info out of the image.
# - EIGEN_DONT_VECTORIZE: the M7 has no SIMD unit Eigen knows; it keeps Eigen on its scalar
#   paths instead of probing for packet types.
# - EIGEN_MAX_ALIGN_BYTES=0: fixed-size Eigen members then need no 16-byte alignment, so
#   objects holding Vec4/Mat4 can live in any static, stack slot or struct the firmware
#   chooses (the stack is 8-byte aligned by the AAPCS), and Eigen never asks for aligned
#   operator new. It also keeps struct sizes honest for the RAM budget.
# - NDEBUG: Eigen's eigen_assert and quadftc's QUADFTC_ASSERT compile out, so no assert
#   machinery (and its printf/abort path) is linked.
# - -ffunction-sections -fdata-sections with --gc-sections: unused code is dropped.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(QUADFTC_CORTEX_M7 ON)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_OBJCOPY arm-none-eabi-objcopy CACHE FILEPATH "objcopy for the target")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "size for the target")
set(CMAKE_NM arm-none-eabi-nm CACHE FILEPATH "nm for the target")
set(CMAKE_OBJDUMP arm-none-eabi-objdump CACHE FILEPATH "objdump for the target")

# Compiler checks cannot link a bare-metal executable without a startup file.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(QUADFTC_M7_ARCH_FLAGS "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-sp-d16 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${QUADFTC_M7_ARCH_FLAGS} -ffunction-sections -fdata-sections -DNDEBUG")
set(CMAKE_CXX_FLAGS_INIT
    "${QUADFTC_M7_ARCH_FLAGS} -fno-exceptions -fno-rtti -fno-threadsafe-statics \
-ffunction-sections -fdata-sections -DEIGEN_DONT_VECTORIZE -DEIGEN_MAX_ALIGN_BYTES=0 -DNDEBUG -DQUADFTC_ARM_FPV5")
set(CMAKE_ASM_FLAGS_INIT "${QUADFTC_M7_ARCH_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${QUADFTC_M7_ARCH_FLAGS} -specs=nano.specs -nostartfiles -Wl,--gc-sections")

# -O2 is the measured configuration; MinSizeRel (-Os) and the m7-o3 preset are reported too.
# Set as cache entries, not *_INIT: CMake appends its own "-O3 -DNDEBUG" to an _INIT value,
# and the last -O wins.
set(CMAKE_C_FLAGS_RELEASE "-O2" CACHE STRING "C flags for Release builds (Cortex-M7)")
set(CMAKE_CXX_FLAGS_RELEASE "-O2" CACHE STRING "C++ flags for Release builds (Cortex-M7)")
set(CMAKE_C_FLAGS_MINSIZEREL "-Os" CACHE STRING "C flags for MinSizeRel builds (Cortex-M7)")
set(CMAKE_CXX_FLAGS_MINSIZEREL "-Os" CACHE STRING "C++ flags for MinSizeRel builds (Cortex-M7)")

# Programs run on the host; libraries come from the target. Eigen is header-only and
# architecture-independent, so its package and headers are found wherever they are.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
