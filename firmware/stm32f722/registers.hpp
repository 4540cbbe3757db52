#pragma once
// The few STM32F72x and Cortex-M7 registers this example touches, by address, with the
// bits it uses. Addresses and bit positions are from RM0431 (STM32F72xxx/73xxx reference
// manual) and the Armv7-M Architecture Reference Manual (SCB, NVIC, DWT, MPU). Each block
// names the RM0431 chapter and register section it comes from (by title: the chapter
// numbers move between revisions); the peripheral base addresses are all from the
// "Memory map" section of the "Memory and bus architecture" chapter. No vendor header is
// needed.

#include <cstdint>

namespace stm32 {

using Address = std::uintptr_t;

// A memory-mapped register is an integer address made a pointer: that is the point here, so
// clang-tidy's performance-no-int-to-ptr (which guards ordinary code) is silenced on the two
// casts.
/// A memory-mapped 32-bit register.
[[nodiscard]] inline volatile std::uint32_t& reg(Address address) noexcept {
  return *reinterpret_cast<volatile std::uint32_t*>(address);  // NOLINT(performance-no-int-to-ptr)
}
/// The same register accessed as one byte (the SPI data register needs 8-bit access,
/// otherwise its FIFO packs two frames).
[[nodiscard]] inline volatile std::uint8_t& reg8(Address address) noexcept {
  return *reinterpret_cast<volatile std::uint8_t*>(address);  // NOLINT(performance-no-int-to-ptr)
}

constexpr std::uint32_t bit(unsigned n) noexcept { return 1u << n; }

/// Reads a register once and discards the value: after an RCC clock enable this makes the
/// enable take effect before the peripheral is touched (RM0431, RCC: "delay after an RCC
/// peripheral clock enabling").
inline void read_back(Address address) noexcept {
  const std::uint32_t value = reg(address);
  static_cast<void>(value);
}

// RM0431, "Reset and clock control (RCC)", "RCC registers": RCC_CR, RCC_PLLCFGR, RCC_CFGR,
// RCC_AHB1ENR, RCC_APB1ENR, RCC_APB2ENR.
namespace rcc {
constexpr Address base = 0x40023800u;
constexpr Address cr = base + 0x00u;
constexpr Address pllcfgr = base + 0x04u;
constexpr Address cfgr = base + 0x08u;
constexpr Address ahb1enr = base + 0x30u;
constexpr Address apb1enr = base + 0x40u;
constexpr Address apb2enr = base + 0x44u;
// CR
constexpr std::uint32_t hse_on = bit(16), hse_ready = bit(17), pll_on = bit(24), pll_ready = bit(25);
// AHB1ENR / APB1ENR / APB2ENR
constexpr std::uint32_t gpioa_en = bit(0), gpiob_en = bit(1), gpioc_en = bit(2), dma1_en = bit(21);
constexpr std::uint32_t tim3_en = bit(1), tim6_en = bit(4), pwr_en = bit(28);
constexpr std::uint32_t usart1_en = bit(4), spi1_en = bit(12), syscfg_en = bit(14);
}  // namespace rcc

// RM0431, "Power controller (PWR)", "PWR registers": PWR_CR1, PWR_CSR1.
namespace pwr {
constexpr Address base = 0x40007000u;
constexpr Address cr1 = base + 0x00u;
constexpr Address csr1 = base + 0x04u;
constexpr std::uint32_t vos_scale1 = 3u << 14, over_drive_on = bit(16), over_drive_switch = bit(17);
constexpr std::uint32_t over_drive_ready = bit(16), over_drive_switch_ready = bit(17);
}  // namespace pwr

// RM0431, "Embedded Flash memory (FLASH)", "FLASH registers": FLASH_ACR.
namespace flash {
constexpr Address acr = 0x40023C00u;
constexpr std::uint32_t prefetch_en = bit(8), art_en = bit(9), art_reset = bit(11);
constexpr std::uint32_t latency_mask = 0xFu;
}  // namespace flash

// RM0431, "General-purpose I/Os (GPIO)", "GPIO registers": GPIOx_MODER, _OSPEEDR, _PUPDR,
// _IDR, _BSRR, _AFRL, _AFRH.
namespace gpio {
constexpr Address port_a = 0x40020000u;
constexpr Address port_b = 0x40020400u;
constexpr Address port_c = 0x40020800u;
constexpr Address moder = 0x00u, ospeedr = 0x08u, pupdr = 0x0Cu, idr = 0x10u, bsrr = 0x18u, afrl = 0x20u,
                  afrh = 0x24u;
constexpr std::uint32_t pull_down = 2u;
enum class Mode : std::uint32_t { input = 0u, output = 1u, alternate = 2u, analog = 3u };
}  // namespace gpio

// RM0431, "Serial peripheral interface / integrated interchip sound (SPI/I2S)", "SPI
// registers": SPI_CR1, SPI_CR2, SPI_SR, SPI_DR.
namespace spi1 {
constexpr Address base = 0x40013000u;
constexpr Address cr1 = base + 0x00u, cr2 = base + 0x04u, sr = base + 0x08u, dr = base + 0x0Cu;
// CR1: CPHA, CPOL (mode 3), master, baud-rate divider field, enable, internal slave select
constexpr std::uint32_t cpha = bit(0), cpol = bit(1), master = bit(2), enable = bit(6);
constexpr std::uint32_t ssi = bit(8), ssm = bit(9);
constexpr unsigned baud_shift = 3;
// CR2: 8-bit frames (DS = 0111) and RXNE at one byte in the FIFO
constexpr std::uint32_t data_8bit = 7u << 8, rx_threshold_8bit = bit(12);
// SR
constexpr std::uint32_t rx_not_empty = bit(0), tx_empty = bit(1), busy = bit(7);
}  // namespace spi1

// RM0431, "Universal synchronous/asynchronous receiver transmitter (USART/UART)", "USART
// registers": USART_CR1, USART_BRR, USART_ISR, USART_ICR, USART_RDR, USART_TDR.
namespace usart1 {
constexpr Address base = 0x40011000u;
constexpr Address cr1 = base + 0x00u, brr = base + 0x0Cu, isr = base + 0x1Cu, icr = base + 0x20u,
                  rdr = base + 0x24u, tdr = base + 0x28u;
constexpr std::uint32_t enable = bit(0), rx_enable = bit(2), tx_enable = bit(3);
constexpr std::uint32_t overrun = bit(3), rx_not_empty = bit(5), tx_empty = bit(7);
constexpr std::uint32_t clear_errors = bit(0) | bit(1) | bit(2) | bit(3);  // ICR: PECF, FECF, NCF, ORECF
}  // namespace usart1

// RM0431, "General-purpose timers (TIM2/TIM3/TIM4/TIM5)", "TIM2/TIM3/TIM4/TIM5 registers"
// (TIM3: TIMx_CR1, _DIER, _SR, _EGR, _CCMR1/2, _CCER, _PSC, _ARR, _CCR1-4, _DCR, _DMAR) and
// "Basic timers (TIM6/TIM7)", "TIM6/TIM7 registers" (the same offsets for CR1 .. ARR).
namespace tim {
constexpr Address tim3 = 0x40000400u;
constexpr Address tim6 = 0x40001000u;
constexpr Address cr1 = 0x00u, dier = 0x0Cu, sr = 0x10u, egr = 0x14u, ccmr1 = 0x18u, ccmr2 = 0x1Cu,
                  ccer = 0x20u, psc = 0x28u, arr = 0x2Cu, ccr1 = 0x34u, dcr = 0x48u, dmar = 0x4Cu;
constexpr std::uint32_t counter_enable = bit(0), auto_reload_preload = bit(7);
constexpr std::uint32_t update_interrupt = bit(0), update_dma = bit(8), update_flag = bit(0),
                        update_generation = bit(0);
// CCMRx: PWM mode 1 (OCxM = 110) with preload, for the low and high channel of the pair
constexpr std::uint32_t pwm1_preload_low = (6u << 4) | bit(3);
constexpr std::uint32_t pwm1_preload_high = pwm1_preload_low << 8;
// CCMRx: "force inactive level" (OCxM = 100): the output goes low at once, whatever CCRx
constexpr std::uint32_t force_low_low = 4u << 4;
constexpr std::uint32_t force_low_high = force_low_low << 8;
// DCR: DMA burst base DBA [4:0] (register offset / 4) and length DBL [12:8] (transfers - 1)
constexpr std::uint32_t dcr_base_ccr1 = ccr1 / 4u;
constexpr unsigned dcr_length_shift = 8;
}  // namespace tim

// RM0431, "Direct memory access controller (DMA)", "DMA registers": DMA_LISR, DMA_LIFCR,
// DMA_SxCR, _SxNDTR, _SxPAR, _SxM0AR, _SxFCR; the request of TIM3_UP is DMA1 stream 2
// channel 5 ("DMA1 request mapping" table of the same chapter).
namespace dma1 {
constexpr Address base = 0x40026000u;
constexpr Address lisr = base + 0x00u, lifcr = base + 0x08u;
constexpr Address stream_cr(unsigned s) { return base + 0x10u + 0x18u * Address{s}; }
constexpr Address stream_ndtr(unsigned s) { return stream_cr(s) + 0x04u; }
constexpr Address stream_par(unsigned s) { return stream_cr(s) + 0x08u; }
constexpr Address stream_m0ar(unsigned s) { return stream_cr(s) + 0x0Cu; }
constexpr unsigned tim3_up_stream = 2, tim3_up_channel = 5;
// SxCR: EN, DIR = memory to peripheral (01), MINC, PSIZE = MSIZE = 32 bit (10), PL high, CHSEL
constexpr std::uint32_t enable = bit(0), mem_to_periph = 1u << 6, mem_increment = bit(10);
constexpr std::uint32_t periph_32bit = 2u << 11, mem_32bit = 2u << 13, priority_high = 2u << 16;
constexpr unsigned channel_shift = 25;
// LISR / LIFCR flags of stream 2: FEIF2 (16), DMEIF2 (18), TEIF2 (19), HTIF2 (20), TCIF2 (21)
constexpr std::uint32_t stream2_flags = 0x3Du << 16;
}  // namespace dma1

// RM0431, "Independent watchdog (IWDG)", "IWDG registers": IWDG_KR, _PR, _RLR, _SR. The IWDG
// counts the LSI (32 kHz typical; the data sheet gives its spread), independent of the PLL.
namespace iwdg {
constexpr Address base = 0x40003000u;
constexpr Address kr = base + 0x00u, pr = base + 0x04u, rlr = base + 0x08u, sr = base + 0x0Cu;
constexpr std::uint32_t key_start = 0xCCCCu, key_access = 0x5555u, key_reload = 0xAAAAu;
constexpr std::uint32_t sr_busy = bit(0) | bit(1) | bit(2);  // PVU, RVU, WVU
}  // namespace iwdg

// RM0431, "Debug support (DBG)", "DBGMCU APB1 freeze register (DBGMCU_APB1_FZ)": the timer
// counters and the IWDG stop while the core is halted by a debugger. No APB2 timer is used,
// so DBGMCU_APB2_FZ stays at its reset value.
namespace dbgmcu {
constexpr Address apb1_fz = 0xE0042008u;
constexpr std::uint32_t tim3_stop = bit(1), tim6_stop = bit(4), iwdg_stop = bit(12);
}  // namespace dbgmcu

// RM0431, "System configuration controller (SYSCFG)", "SYSCFG external interrupt
// configuration register 2 (SYSCFG_EXTICR2)": EXTI4 [3:0] selects the port (2 = PC).
namespace syscfg {
constexpr Address base = 0x40013800u;
constexpr Address exticr2 = base + 0x0Cu;
}  // namespace syscfg

// RM0431, "Extended interrupts and events controller (EXTI)", "EXTI registers": EXTI_IMR,
// EXTI_RTSR, EXTI_PR (write 1 to clear).
namespace exti {
constexpr Address base = 0x40013C00u;
constexpr Address imr = base + 0x00u, rtsr = base + 0x08u, pr = base + 0x14u;
}  // namespace exti

// Armv7-M ARM, "System Control Block" and "Cache and branch predictor maintenance
// operations": VTOR, CCR, CCSIDR, CSSELR, CPACR, ICIALLU, DCCMVAC, DCISW.
namespace scb {
constexpr Address vtor = 0xE000ED08u;
constexpr Address ccr = 0xE000ED14u;
constexpr Address ccsidr = 0xE000ED80u, csselr = 0xE000ED84u, cpacr = 0xE000ED88u;
constexpr Address iciallu = 0xE000EF50u, dccmvac = 0xE000EF68u, dcisw = 0xE000EF60u;
constexpr std::uint32_t dcache_en = bit(16), icache_en = bit(17);
constexpr std::uint32_t dcache_line_bytes = 32u;
}  // namespace scb

// Armv7-M ARM, "Nested Vectored Interrupt Controller": NVIC_ISER, NVIC_ICER, NVIC_IPR; the
// interrupt positions from RM0431, "Nested vectored interrupt controller (NVIC)", the
// "STM32F72xxx and STM32F73xxx vector table".
namespace nvic {
constexpr Address iser0 = 0xE000E100u;
constexpr Address icer0 = 0xE000E180u;
constexpr Address ipr0 = 0xE000E400u;
constexpr unsigned exti4_irq = 10;
constexpr unsigned tim6_dac_irq = 54;
}  // namespace nvic

// Armv7-M ARM, "Debug Exception and Monitor Control Register" and "The Data Watchpoint and
// Trace unit": DEMCR, DWT_CTRL, DWT_CYCCNT; LAR from the Cortex-M7 TRM.
namespace dwt {
constexpr Address demcr = 0xE000EDFCu;
constexpr Address ctrl = 0xE0001000u, cyccnt = 0xE0001004u, lar = 0xE0001FB0u;
constexpr std::uint32_t trace_enable = bit(24), cycle_counter_enable = bit(0);
constexpr std::uint32_t unlock_key = 0xC5ACCE55u;
}  // namespace dwt

inline void data_sync() noexcept { __asm volatile("dsb 0xF" ::: "memory"); }
inline void instruction_sync() noexcept { __asm volatile("isb 0xF" ::: "memory"); }

}  // namespace stm32
