#include "board.hpp"

#include "registers.hpp"

namespace board {

using stm32::reg;

namespace {

void wait_until_set(stm32::Address address, std::uint32_t mask) noexcept {
  while ((reg(address) & mask) != mask) {
  }
}

// PLLCFGR fields (RM0431): PLLM [5:0], PLLN [14:6], PLLP [17:16] (0 = /2), PLLSRC [22],
// PLLQ [27:24].
constexpr std::uint32_t pll_m = hse_hz / 1000000u;
constexpr std::uint32_t pll_n = 432u;
constexpr std::uint32_t pll_p_div2 = 0u;
constexpr std::uint32_t pll_q = 9u;
constexpr std::uint32_t pll_source_hse = stm32::bit(22);
static_assert(hse_hz / pll_m * pll_n / 2u == sysclk_hz, "PLL does not give 216 MHz");

// CFGR fields: SW [1:0], SWS [3:2], HPRE [7:4], PPRE1 [12:10], PPRE2 [15:13].
constexpr std::uint32_t ahb_div1 = 0u << 4;
constexpr std::uint32_t apb1_div4 = 5u << 10;
constexpr std::uint32_t apb2_div2 = 4u << 13;
constexpr std::uint32_t sysclk_pll = 2u;
constexpr std::uint32_t sysclk_status_mask = 3u << 2;
constexpr std::uint32_t sysclk_status_pll = 2u << 2;

constexpr std::uint32_t flash_wait_states_216mhz = 7u;

}  // namespace

void clock_init() noexcept {
  reg(stm32::rcc::apb1enr) = reg(stm32::rcc::apb1enr) | stm32::rcc::pwr_en;
  stm32::read_back(stm32::rcc::apb1enr);  // read back: the enable takes effect first
  reg(stm32::pwr::cr1) = reg(stm32::pwr::cr1) | stm32::pwr::vos_scale1;

  reg(stm32::rcc::cr) = reg(stm32::rcc::cr) | stm32::rcc::hse_on;
  wait_until_set(stm32::rcc::cr, stm32::rcc::hse_ready);

  reg(stm32::rcc::pllcfgr) = pll_m | (pll_n << 6) | (pll_p_div2 << 16) | pll_source_hse | (pll_q << 24);
  reg(stm32::rcc::cr) = reg(stm32::rcc::cr) | stm32::rcc::pll_on;

  // Over-drive (needed above 180 MHz): enable, then switch, each acknowledged by PWR.
  reg(stm32::pwr::cr1) = reg(stm32::pwr::cr1) | stm32::pwr::over_drive_on;
  wait_until_set(stm32::pwr::csr1, stm32::pwr::over_drive_ready);
  reg(stm32::pwr::cr1) = reg(stm32::pwr::cr1) | stm32::pwr::over_drive_switch;
  wait_until_set(stm32::pwr::csr1, stm32::pwr::over_drive_switch_ready);
  wait_until_set(stm32::rcc::cr, stm32::rcc::pll_ready);

  // Wait states before the clock goes up; the new latency must read back first.
  reg(stm32::flash::acr) = stm32::flash::art_reset;
  reg(stm32::flash::acr) = flash_wait_states_216mhz | stm32::flash::prefetch_en | stm32::flash::art_en;
  while ((reg(stm32::flash::acr) & stm32::flash::latency_mask) != flash_wait_states_216mhz) {
  }

  reg(stm32::rcc::cfgr) = ahb_div1 | apb1_div4 | apb2_div2;
  reg(stm32::rcc::cfgr) = ahb_div1 | apb1_div4 | apb2_div2 | sysclk_pll;
  while ((reg(stm32::rcc::cfgr) & sysclk_status_mask) != sysclk_status_pll) {
  }
}

void caches_enable() noexcept {
  stm32::data_sync();
  stm32::instruction_sync();
  reg(stm32::scb::iciallu) = 0u;
  stm32::data_sync();
  stm32::instruction_sync();
  reg(stm32::scb::ccr) = reg(stm32::scb::ccr) | stm32::scb::icache_en;
  stm32::data_sync();
  stm32::instruction_sync();

  // Invalidate the data cache by set and way, from its geometry in CCSIDR.
  reg(stm32::scb::csselr) = 0u;  // level 1 data cache
  stm32::data_sync();
  const std::uint32_t ccsidr = reg(stm32::scb::ccsidr);
  const std::uint32_t sets = ((ccsidr >> 13) & 0x7FFFu) + 1u;
  const std::uint32_t ways = ((ccsidr >> 3) & 0x3FFu) + 1u;
  const std::uint32_t line_shift = (ccsidr & 0x7u) + 4u;
  const auto way_shift = ways > 1u ? static_cast<std::uint32_t>(__builtin_clz(ways - 1u)) : 0u;
  for (std::uint32_t set = 0; set < sets; ++set) {
    for (std::uint32_t way = 0; way < ways; ++way) {
      reg(stm32::scb::dcisw) = (set << line_shift) | (way << way_shift);
    }
  }
  stm32::data_sync();
  reg(stm32::scb::ccr) = reg(stm32::scb::ccr) | stm32::scb::dcache_en;
  stm32::data_sync();
  stm32::instruction_sync();
}

void cycle_counter_init() noexcept {
  reg(stm32::dwt::demcr) = reg(stm32::dwt::demcr) | stm32::dwt::trace_enable;
  reg(stm32::dwt::lar) = stm32::dwt::unlock_key;  // the M7's DWT is locked after reset
  reg(stm32::dwt::cyccnt) = 0u;
  reg(stm32::dwt::ctrl) = reg(stm32::dwt::ctrl) | stm32::dwt::cycle_counter_enable;
}

void debug_freeze_timers() noexcept {
  reg(stm32::dbgmcu::apb1_fz) =
      reg(stm32::dbgmcu::apb1_fz) | stm32::dbgmcu::tim3_stop | stm32::dbgmcu::tim6_stop | stm32::dbgmcu::iwdg_stop;
}

}  // namespace board
