#pragma once
// The ESC output stage of the example: TIM3 CH1-4 on PA6, PA7, PB0, PB1 (AF2) driving four
// ESCs with the protocol chosen at build time (-DFW_ESC_PROTOCOL=pwm, oneshot125,
// multishot, dshot300 or dshot600; one image per protocol, see CMakeLists.txt). The words
// come from quadftc/esc_protocol.hpp:
// - PWM / OneShot125 / Multishot: TIM3 in PWM mode 1 with preloaded compares; each word is
//   a compare value, taken at the next update (a frame never mixes two commands).
// - DShot300 / DShot600: TIM3 counts one bit time per period; DMA1 stream 2 (TIM3_UP
//   request, channel 5) writes CCR1..CCR4 at each update through the timer's DMA burst
//   register (TIMx_DCR / TIMx_DMAR), 16 bit slots then two low slots, one frame per step.

#include <array>
#include <cstdint>
#include <type_traits>

#include "quadftc/esc_protocol.hpp"

#ifndef FW_ESC_PROTOCOL
#define FW_ESC_PROTOCOL multishot  // the paper's ESC calibration (eq. 35)
#endif

namespace esc_output {

constexpr quadftc::EscProtocol protocol = quadftc::EscProtocol::FW_ESC_PROTOCOL;
constexpr bool is_dshot = protocol == quadftc::EscProtocol::dshot300 || protocol == quadftc::EscProtocol::dshot600;
using Esc = std::conditional_t<is_dshot, quadftc::DshotEsc<float>, quadftc::PulseEsc<float>>;
using Words = std::array<std::uint32_t, 4>;

/// The output stage's encoder (configuration checked at construction).
[[nodiscard]] const Esc& esc() noexcept;
/// "pwm", "oneshot125", "multishot", "dshot300" or "dshot600".
[[nodiscard]] const char* name() noexcept;

/// TIM3 (and for DShot DMA1 stream 2) set up with every output at the ESC's zero. False,
/// with the outputs left low, when the ESC configuration was rejected or the timer cannot
/// produce its clock (esc().config_error() says which).
[[nodiscard]] bool init() noexcept;

/// Four words for the next frame. DShot: false when the previous frame's DMA transfer had
/// not finished (the frame is skipped; counted in the telemetry).
bool write(const Words& words) noexcept;

/// For fault handlers: every output forced low at once, DMA and TIM3/TIM6 stopped, the
/// control interrupts disabled. Touches registers only (no state, no stack beyond a call).
void emergency_stop() noexcept;

}  // namespace esc_output
