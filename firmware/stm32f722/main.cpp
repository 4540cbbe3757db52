// quadftc on the STM32F722RET6 flight controller of the paper's Section 5.1, register level.
//
//   216 MHz, caches on -> MPU-9250 on SPI1 -> TIM6 at 1 kHz runs flight_control::step()
//   -> TIM3 CH1-4 pulses (eq. 35) -> USART1 log at 10 Hz from the main loop.
//
// The interrupt does all the flight work; the main loop only formats the log, so a slow
// UART can never delay a control step. DWT cycle counts of each stage are logged, with the
// worst case since the last line. Test with the propellers off.

#include <cstdint>

#include "board.hpp"
#include "flight_control.hpp"
#include "log_line.hpp"
#include "mpu9250.hpp"
#include "peripherals.hpp"
#include "quadftc/quaternion.hpp"
#include "registers.hpp"

extern "C" void control_timer_handler();

namespace {

constexpr std::uint32_t log_every_steps = flight_control::rate_hz / 10u;
constexpr std::uint32_t control_irq_priority = 1u;
constexpr std::uint32_t cycles_per_step = board::sysclk_hz / flight_control::rate_hz;

struct Telemetry {
  std::uint32_t steps;
  std::uint32_t imu_read_cycles;
  std::uint32_t pwm_write_cycles;
  std::uint32_t isr_cycles;
  std::uint32_t isr_cycles_worst;  ///< since the main loop last reset it
  std::uint32_t overruns;          ///< steps longer than the control period
  flight_control::Output last;
};

// Written by the interrupt; the main loop copies it with interrupts off.
Telemetry telemetry;

Telemetry take_telemetry() noexcept {
  board::interrupts_off();
  const Telemetry copy = telemetry;
  telemetry.isr_cycles_worst = 0u;
  board::interrupts_on();
  return copy;
}

void log_telemetry(const Telemetry& t) noexcept {
  const flight_control::StageCycles& c = t.last.cycles;
  LogLine line;
  line.text("step ").u32(t.steps);
  // Euler angles for people, computed here rather than in the interrupt.
  const quadftc::Vec3<float> rpy =
      quadftc::to_euler_zyx<float>(t.last.attitude) * quadftc::Constants<float>::rad_to_deg();
  line.text(" rpy ").tenths(rpy.x()).text(" ").tenths(rpy.y()).text(" ").tenths(rpy.z());
  line.text(" cyc imu ").u32(t.imu_read_cycles).text(" filt ").u32(c.filter).text(" law ").u32(c.law);
  line.text(" alloc ").u32(c.allocation).text(" adapt ").u32(c.adaptation).text(" out ").u32(c.output);
  line.text(" pwm ").u32(t.pwm_write_cycles).text(" isr ").u32(t.isr_cycles).text(" worst ").u32(t.isr_cycles_worst);
  line.text(" of ").u32(cycles_per_step).text(" overruns ").u32(t.overruns);
  line.text(" ticks ").u32(t.last.compare_ticks[0]).text(" ").u32(t.last.compare_ticks[1]).text(" ");
  line.u32(t.last.compare_ticks[2]).text(" ").u32(t.last.compare_ticks[3]);
  line.text(" status ").hex(t.last.status).text("\r\n");
  uart::write(line.c_str());
}

}  // namespace

// TIM6 update, 1 kHz. In ITCM RAM, with everything it calls from quadftc.
extern "C" [[gnu::section(".itcm_text.control_timer_handler")]] void control_timer_handler() {
  control_timer::acknowledge();
  const std::uint32_t t0 = board::cycles();
  const mpu9250::RawSample raw = mpu9250::read();
  const std::uint32_t t1 = board::cycles();
  const flight_control::Output out = flight_control::step(raw);
  const std::uint32_t t2 = board::cycles();
  pwm::write(out.compare_ticks);
  const std::uint32_t t3 = board::cycles();

  Telemetry& t = telemetry;
  ++t.steps;
  t.imu_read_cycles = t1 - t0;
  t.pwm_write_cycles = t3 - t2;
  t.isr_cycles = t3 - t0;
  if (t.isr_cycles > t.isr_cycles_worst) t.isr_cycles_worst = t.isr_cycles;
  if (t.isr_cycles > cycles_per_step) ++t.overruns;
  t.last = out;
}

[[noreturn]] void firmware_main() {
  stm32::reg(stm32::scb::vtor) = 0x08000000u;  // the vector table at the start of flash
  board::clock_init();
  board::caches_enable();
  board::cycle_counter_init();
  uart::init();
  uart::write("\r\nquadftc stm32f722: 216 MHz, attitude loop at 1 kHz\r\n");

  flight_control::init();
  pwm::init(flight_control::idle_ticks());
  if (!mpu9250::init()) {
    uart::write("MPU-9250 not found (WHO_AM_I != 0x71): outputs held at idle\r\n");
    for (;;) {
    }
  }
  control_timer::init(flight_control::rate_hz, control_irq_priority);

  std::uint32_t next_log = log_every_steps;
  for (;;) {
    if (static_cast<std::int32_t>(telemetry.steps - next_log) >= 0) {
      next_log += log_every_steps;
      log_telemetry(take_telemetry());
    }
    __asm volatile("wfi");
  }
}
