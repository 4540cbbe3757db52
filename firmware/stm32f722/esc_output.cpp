#include "esc_output.hpp"

#include <type_traits>

#include "board.hpp"
#include "quadftc/presets.hpp"
#include "registers.hpp"

namespace esc_output {

using stm32::reg;

namespace {

const quadftc::VehicleParams<float> vehicle = quadftc::presets::paper_testbed<float>();

// The speed at full throttle of the linear calibrations (docs/integration.md, "ESC
// protocols"): the vehicle's top rotor speed. Multishot uses the paper's measured eq. (35).
template <quadftc::EscProtocol P>
Esc make_esc() noexcept {
  if constexpr (P == quadftc::EscProtocol::pwm) {
    return Esc(quadftc::esc_presets::pwm<float>(vehicle.rotor_speed_max));
  } else if constexpr (P == quadftc::EscProtocol::oneshot125) {
    return Esc(quadftc::esc_presets::oneshot125<float>(vehicle.rotor_speed_max));
  } else if constexpr (P == quadftc::EscProtocol::multishot) {
    return Esc(quadftc::esc_presets::multishot<float>(quadftc::presets::paper_pwm<float>()));
  } else {
    return Esc(quadftc::esc_presets::dshot<float>(P, static_cast<float>(board::apb1_timer_hz),
                                                  vehicle.rotor_speed_max));
  }
}

const Esc encoder = make_esc<protocol>();

constexpr stm32::Address t3 = stm32::tim::tim3;

void set_alternate(stm32::Address port, unsigned pin, std::uint32_t af) noexcept {
  const std::uint32_t shift = 2u * pin;
  reg(port + stm32::gpio::moder) = (reg(port + stm32::gpio::moder) & ~(3u << shift)) |
                                   (static_cast<std::uint32_t>(stm32::gpio::Mode::alternate) << shift);
  const stm32::Address afr = port + (pin < 8 ? stm32::gpio::afrl : stm32::gpio::afrh);
  const std::uint32_t af_shift = 4u * (pin % 8u);
  reg(afr) = (reg(afr) & ~(0xFu << af_shift)) | (af << af_shift);
}

// TIM3 PWM mode 1 on CH1-4 with preloaded compares at `compare`, counting at
// 108 MHz / (prescaler + 1) with `period` counts per frame.
void timer_init(std::uint32_t prescaler, std::uint32_t period, std::uint32_t compare) noexcept {
  reg(stm32::rcc::ahb1enr) = reg(stm32::rcc::ahb1enr) | stm32::rcc::gpioa_en | stm32::rcc::gpiob_en;
  reg(stm32::rcc::apb1enr) = reg(stm32::rcc::apb1enr) | stm32::rcc::tim3_en;
  stm32::read_back(stm32::rcc::apb1enr);
  constexpr std::uint32_t af2_tim3 = 2u;
  set_alternate(stm32::gpio::port_a, 6, af2_tim3);
  set_alternate(stm32::gpio::port_a, 7, af2_tim3);
  set_alternate(stm32::gpio::port_b, 0, af2_tim3);
  set_alternate(stm32::gpio::port_b, 1, af2_tim3);

  reg(t3 + stm32::tim::psc) = prescaler;
  reg(t3 + stm32::tim::arr) = period - 1u;
  reg(t3 + stm32::tim::ccmr1) = stm32::tim::pwm1_preload_low | stm32::tim::pwm1_preload_high;
  reg(t3 + stm32::tim::ccmr2) = stm32::tim::pwm1_preload_low | stm32::tim::pwm1_preload_high;
  for (unsigned ch = 0; ch < 4; ++ch) reg(t3 + stm32::tim::ccr1 + 4u * ch) = compare;
  reg(t3 + stm32::tim::ccer) = stm32::bit(0) | stm32::bit(4) | stm32::bit(8) | stm32::bit(12);  // CCxE
  reg(t3 + stm32::tim::cr1) = stm32::tim::auto_reload_preload;
  reg(t3 + stm32::tim::egr) = stm32::tim::update_generation;  // load PSC, ARR and CCRx
}

void start_counter() noexcept {
  reg(t3 + stm32::tim::cr1) = stm32::tim::auto_reload_preload | stm32::tim::counter_enable;
}

// DShot: the DMA buffer lives in SRAM1 (.dma_bss, 32-byte aligned: whole D-cache lines), so
// each frame cleans its lines to memory before the DMA reads them.
struct alignas(32) DmaBuffer {
  quadftc::DshotDmaBuffer<4> b;
};
[[gnu::section(".dma_bss"), maybe_unused]] DmaBuffer dma_buffer;
constexpr unsigned stream = stm32::dma1::tim3_up_stream;
constexpr std::uint32_t stream_config = (stm32::dma1::tim3_up_channel << stm32::dma1::channel_shift) |
                                        stm32::dma1::priority_high | stm32::dma1::mem_32bit |
                                        stm32::dma1::periph_32bit | stm32::dma1::mem_increment |
                                        stm32::dma1::mem_to_periph;

[[maybe_unused]] void dma_init() noexcept {
  reg(stm32::rcc::ahb1enr) = reg(stm32::rcc::ahb1enr) | stm32::rcc::dma1_en;
  stm32::read_back(stm32::rcc::ahb1enr);
  reg(stm32::dma1::stream_cr(stream)) = 0u;
  while ((reg(stm32::dma1::stream_cr(stream)) & stm32::dma1::enable) != 0u) {
  }
  reg(stm32::dma1::stream_par(stream)) = static_cast<std::uint32_t>(t3 + stm32::tim::dmar);
  reg(stm32::dma1::stream_cr(stream)) = stream_config;
  // Burst of 4 transfers per update into CCR1..CCR4, requested by the update event.
  reg(t3 + stm32::tim::dcr) = stm32::tim::dcr_base_ccr1 | (3u << stm32::tim::dcr_length_shift);
  reg(t3 + stm32::tim::dier) = stm32::tim::update_dma;
}

[[maybe_unused]] void clean_dcache(const void* start, std::uint32_t bytes) noexcept {
  const auto first = reinterpret_cast<std::uintptr_t>(start);
  stm32::data_sync();
  for (std::uintptr_t a = first; a < first + bytes; a += stm32::scb::dcache_line_bytes) {
    reg(stm32::scb::dccmvac) = static_cast<std::uint32_t>(a);
  }
  stm32::data_sync();
}

template <class E>
bool init_stage(const E& e) noexcept {
  if constexpr (std::is_same<E, quadftc::DshotEsc<float>>::value) {
    timer_init(0u, e.bit_ticks(), 0u);  // line low until the first frame
    dma_init();
  } else {
    // The preset's counter clock must divide the 108 MHz timer clock exactly.
    const auto clock = static_cast<std::uint32_t>(e.params().timer_clock_hz);
    if (clock == 0u || board::apb1_timer_hz % clock != 0u) {
      timer_init(0u, 1000u, 0u);
      start_counter();
      return false;
    }
    timer_init(board::apb1_timer_hz / clock - 1u, e.period_ticks(), e.stop());
  }
  start_counter();
  return true;
}

template <class E>
[[gnu::always_inline]] inline bool write_stage(const E& e, const Words& words) noexcept {
  if constexpr (std::is_same<E, quadftc::DshotEsc<float>>::value) {
    const stm32::Address cr = stm32::dma1::stream_cr(stream);
    if ((reg(cr) & stm32::dma1::enable) != 0u) return false;  // previous frame still going
    e.fill(words, dma_buffer.b);
    clean_dcache(&dma_buffer, sizeof dma_buffer);
    reg(stm32::dma1::lifcr) = stm32::dma1::stream2_flags;
    reg(stm32::dma1::stream_m0ar(stream)) =
        static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&dma_buffer.b.duty[0]));
    reg(stm32::dma1::stream_ndtr(stream)) = static_cast<std::uint32_t>(dma_buffer.b.duty.size());
    reg(cr) = stream_config | stm32::dma1::enable;
  } else {
    static_cast<void>(e);
    for (unsigned ch = 0; ch < 4; ++ch) reg(t3 + stm32::tim::ccr1 + 4u * ch) = words[ch];
  }
  return true;
}

}  // namespace

const Esc& esc() noexcept { return encoder; }

const char* name() noexcept {
  switch (protocol) {
    case quadftc::EscProtocol::pwm: return "pwm";
    case quadftc::EscProtocol::oneshot125: return "oneshot125";
    case quadftc::EscProtocol::multishot: return "multishot";
    case quadftc::EscProtocol::dshot300: return "dshot300";
    case quadftc::EscProtocol::dshot600: return "dshot600";
  }
  return "?";
}

bool init() noexcept {
  if (encoder.config_error() != quadftc::EscConfigError::none) {
    timer_init(0u, 1000u, 0u);  // compare 0: the lines stay low, no pulse
    start_counter();
    return false;
  }
  return init_stage(encoder);
}

[[gnu::section(".itcm_text.esc_output_write")]] bool write(const Words& words) noexcept {
  return write_stage(encoder, words);
}

void emergency_stop() noexcept {
  // Outputs low first (force inactive level), then nothing may restart them.
  reg(t3 + stm32::tim::ccmr1) = stm32::tim::force_low_low | stm32::tim::force_low_high;
  reg(t3 + stm32::tim::ccmr2) = stm32::tim::force_low_low | stm32::tim::force_low_high;
  for (unsigned ch = 0; ch < 4; ++ch) reg(t3 + stm32::tim::ccr1 + 4u * ch) = 0u;
  reg(t3 + stm32::tim::dier) = 0u;
  reg(stm32::dma1::stream_cr(stream)) = 0u;
  reg(t3 + stm32::tim::cr1) = 0u;
  reg(stm32::tim::tim6 + stm32::tim::cr1) = 0u;
  reg(stm32::nvic::icer0) = stm32::bit(stm32::nvic::exti4_irq);
  reg(stm32::nvic::icer0 + 4u * (stm32::nvic::tim6_dac_irq / 32u)) = stm32::bit(stm32::nvic::tim6_dac_irq % 32u);
  stm32::data_sync();
}

}  // namespace esc_output
