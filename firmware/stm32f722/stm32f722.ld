/* STM32F722RET6 (RM0431, memory map): 512 KB flash on the AXIM bus at 0x08000000 (the
 * same flash appears on the ITCM bus at 0x00200000), 256 KB SRAM = 64 KB DTCM at
 * 0x20000000 + 176 KB SRAM1 + 16 KB SRAM2, and 16 KB ITCM RAM at 0x00000000.
 *
 * Placement:
 * - The 1 kHz control path runs from ITCM RAM: zero wait states and no dependence on the
 *   I-cache, so its cycle count does not change with what else ran before it. That is the
 *   timer ISR, the control step, the SPI read and PWM write (.itcm_text), every quadftc
 *   and Eigen function the compiler kept out of line except the fault estimator's (below),
 *   and libm's sqrtf (its errno path).
 *   quadftc's constructors, the singular-allocation fallback and the log's trigonometry
 *   stay in flash (.text_cold, .text).
 * - The stack, .data and .bss live in DTCM: the controller and filter state are accessed
 *   without wait states and never through the D-cache. The stack comes first, at the
 *   bottom of DTCM (0x20000000 up to __stack_top), and grows down towards 0x20000000: an
 *   overflow leaves DTCM for the reserved addresses below it and faults (bus error) instead
 *   of running into .data/.bss, where it would silently corrupt the controller state.
 * - The DShot DMA buffer is in SRAM1 (.dma_bss), whole 32-byte cache lines: the firmware
 *   cleans them from the D-cache before each transfer.
 * - Everything else (start-up, the UART log) runs from flash through the ART/I-cache. */

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 512K
  ITCM  (rwx) : ORIGIN = 0x00000000, LENGTH = 16K
  DTCM  (rw)  : ORIGIN = 0x20000000, LENGTH = 64K
  SRAM  (rw)  : ORIGIN = 0x20010000, LENGTH = 192K
}

ENTRY(reset_handler)

STACK_BYTES = 8K;

SECTIONS
{
  .vectors :
  {
    KEEP(*(.vectors))
  } > FLASH

  /* quadftc code that must not take ITCM space: constructors and validate() (run once), with
   * the Eigen 4 x 4 inverse of MixerInverse (M^-1, computed once in AdaptiveFtc's
   * constructor), the singular-allocation fallback with the 3 x 3 inverse of its damped
   * pseudo-inverse, and functions the compiler marked cold (the gyro-clip handling of
   * AttitudeLoop, the fault report's isolation: QUADFTC_COLD). Listed before .itcm_text, so
   * these are taken here first. */
  .text_cold :
  {
    *(.text._ZN7quadftc*C[12]E* .text._ZNK7quadftc*C[12]E*)
    *(.text._ZN5Eigen8internal21compute_inverse_size4I*)
    *(.text._ZN5Eigen8internal34compute_inverse_and_det_with_checkINS_6MatrixIfLi4ELi4E*)
    *(.text._ZN5Eigen8internal26call_dense_assignment_loopINS_6MatrixIfLi4ELi4ELi0ELi4ELi4EEENS_14CwiseNullaryOpINS0_18scalar_constant_opIfEES3_EENS0_13div_assign_op*)
    *(.text.*fallback_directions*)
    *(.text._ZN5Eigen8internal15compute_inverseINS_6MatrixIfLi3ELi3E*)
    *(.text._ZNK7quadftc*8validateEv*)
    *(.text.unlikely .text.unlikely.*)
  } > FLASH

  /* On the control path but too large for ITCM next to the rest, so run from flash through
   * the ART accelerator and the I-cache: the fault estimator (fault_estimator.hpp) with the
   * Eigen matrix-vector kernel of its covariance update, the allocator's saturation fit
   * path (taken only when a rotor saturates, with its pairwise gain bound detail::max_gain)
   * and its LU path allocate(B, w), which
   * AdaptiveFtc's rank-one allocation (eq. 15) falls back to only for a lost rotor or a
   * vanishing Sherman-Morrison denominator (docs/allocation.md "Rank-one solve"). Also the
   * gradient-law update of the estimator image's AdaptiveFtc, which that image never runs:
   * it flies the composite law (AdaptationMethod::automatic), whose update is adapt_general.
   * And the telemetry blend and lag identification the estimator calls (detail/speed_blend.hpp),
   * which run only with ESC telemetry, and the QP of the report's isolation
   * (detail::nearest_non_negative, called only from the cold FaultEstimator::isolate). */
  .text_flash_path :
  {
    *(.text._ZN7quadftc14FaultEstimator* .text._ZNK7quadftc14FaultEstimator*)
    *(.text._ZN7quadftc6detail10SpeedBlend* .text._ZNK7quadftc6detail10SpeedBlend*)
    *(.text._ZN7quadftc6detail9DelayLine*)
    *(.text._ZN7quadftc6detail20nearest_non_negative*)
    *(.text._ZN7quadftc11AdaptiveFtcIfLNS_10EstimationE1EE14adapt_gradient*)
    *(.text._ZN5Eigen8internal29general_matrix_vector_product*)
    *(.text._ZNK7quadftc9AllocatorIfE3fit* .text._ZNK7quadftc9AllocatorIfE18allocate_saturated*)
    *(.text._ZNK7quadftc9AllocatorIfE11closest_yaw* .text._ZNK7quadftc9AllocatorIfE11hold_thrust*)
    *(.text._ZNK7quadftc9AllocatorIfE12zero_yaw_fit* .text._ZN7quadftc6detail8max_gain*)
    *(.text._ZNK7quadftc9AllocatorIfE8allocateERKN5Eigen6MatrixIfLi4ELi4ELi0ELi4ELi4EEERKNS3_IfLi4ELi1ELi0ELi4ELi1EEENS_8YawTradeE)
  } > FLASH

  /* The control path; listed before .text so these sections are taken here first. */
  .itcm_text : ALIGN(8)
  {
    __itcm_start = .;
    *(.itcm_text .itcm_text.*)
    *(.text._ZN7quadftc* .text._ZNK7quadftc*)
    *(.text._ZN5Eigen* .text._ZNK5Eigen*)
    *libm.a:*sqrt*(.text .text.*)
    . = ALIGN(8);
    __itcm_end = .;
  } > ITCM AT > FLASH
  __itcm_load = LOADADDR(.itcm_text);

  .text :
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  /* First in DTCM: an overflow runs below 0x20000000, not into .data/.bss. */
  .stack (NOLOAD) : ALIGN(8)
  {
    __stack_bottom = .;
    . += STACK_BYTES;
    __stack_top = .;
  } > DTCM

  .data : ALIGN(4)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > DTCM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    __bss_start = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > DTCM

  .dma_bss (NOLOAD) : ALIGN(32)
  {
    *(.dma_bss .dma_bss.*)
    . = ALIGN(32);
  } > SRAM
}
