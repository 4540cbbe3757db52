// quadftc on the STM32F722RET6 flight controller of the paper's Section 5.1, register level.
//
//   MPU-9250 data ready (INT -> PC4 -> EXTI4, 1 kHz on the sensor's clock)
//     -> SPI burst read with timeout -> IMU failsafe checks (quadftc/failsafe.hpp)
//     -> flight_control::step() (the attitude loop) unless the failsafe says hold/land/disarm
//     -> arming state machine (quadftc/arming.hpp) -> ESC words (quadftc/esc_protocol.hpp)
//     -> TIM3 CH1-4 (pulses, or DShot frames by DMA) -> IWDG refresh.
//   TIM6 at 1 kHz: the data-ready deadline; a missed one is a bad sample for the failsafe,
//   and the outputs are driven from it (hold, land ramp, disarm) while samples are missing.
//   Main loop: the log at 10 Hz and event lines on USART1, the arm / disarm letters.
//
// EXTI4 and TIM6 run at the same NVIC priority, so neither preempts the other and the
// control state below is only ever touched by one of them at a time. The main loop reads
// the telemetry with interrupts off. Test with the propellers off.

#include <array>
#include <atomic>
#include <cstdint>

#include "board.hpp"
#include "esc_output.hpp"
#include "flight_control.hpp"
#include "log_line.hpp"
#include "mpu9250.hpp"
#include "peripherals.hpp"
#include "quadftc/arming.hpp"
#include "quadftc/failsafe.hpp"
#include "quadftc/quaternion.hpp"
#include "registers.hpp"

extern "C" void imu_data_ready_handler();
extern "C" void imu_deadline_handler();

namespace {

using quadftc::ArmRefusal;
using quadftc::ArmState;
using quadftc::DisarmCause;
using quadftc::FailsafeAction;
using quadftc::ImuFault;

constexpr std::uint32_t log_every_steps = flight_control::rate_hz / 10u;
constexpr std::uint32_t control_irq_priority = 1u;
constexpr std::uint32_t cycles_per_step = board::sysclk_hz / flight_control::rate_hz;
// No data-ready for 3 periods: every TIM6 tick after that is one bad sample.
constexpr std::uint32_t deadline_cycles = 3u * cycles_per_step;
// A sample arriving more than 1.5 periods after the previous one: the ones between were missed.
constexpr std::uint32_t late_cycles = cycles_per_step + cycles_per_step / 2u;
constexpr std::uint32_t identity_every_samples = 1000u;  // WHO_AM_I once a second
constexpr std::uint32_t watchdog_timeout_ms = 5u;        // nominal; 5 control periods
constexpr float seconds_per_cycle = 1.0f / static_cast<float>(board::sysclk_hz);

// --- State of the control path (EXTI4 and TIM6 only) -------------------------------------

quadftc::ArmingStateMachine<float> arming{};
quadftc::ImuFailsafe<float> failsafe{};

struct Control {
  std::uint32_t last_sample_cycles = 0u;
  std::uint32_t samples = 0u;
  std::array<float, 4> last_good_speed_rpm{};  // the last step's speeds: held / ramped down
  std::uint32_t last_step_status = 0u;
  float tilt_cos = 1.0f;
  std::uint16_t previous_words[7] = {};
};
Control control;

// --- Telemetry: written by the control path, copied by the main loop with interrupts off --

struct Telemetry {
  std::uint32_t steps;               ///< control updates (samples and missed deadlines)
  std::uint32_t samples;             ///< data-ready interrupts served
  std::uint32_t missed_samples;      ///< samples the sensor produced that were never read
  std::uint32_t duplicated_samples;  ///< reads that returned the previous sample's words
  std::uint32_t deadline_misses;     ///< TIM6 ticks without a sample past the deadline
  std::uint32_t skipped_frames;      ///< DShot frames not sent (previous DMA still running)
  std::uint32_t imu_read_cycles;     ///< SPI burst read, chip select to chip select
  std::uint32_t esc_write_cycles;    ///< ESC words written (DShot: buffer, cache clean, DMA start)
  std::uint32_t isr_cycles;          ///< the whole data-ready handler
  std::uint32_t isr_cycles_worst;    ///< since the main loop last reset it
  std::uint32_t overruns;            ///< handlers longer than the control period
  std::uint32_t faults;              ///< ImuFault bits, OR-ed since the main loop last reset them
  std::uint32_t esc_status;          ///< quadftc::Status bits of the ESC stage, last update
  std::uint32_t esc_words[4];
  ArmState state;
  ArmRefusal refusal;
  DisarmCause last_disarm;
  std::uint32_t disarms;
  FailsafeAction failsafe;
  flight_control::Output last;
};
Telemetry telemetry;
// The one word the main loop polls outside the critical section.
std::atomic<std::uint32_t> published_steps{0u};

// Commands from the UART ('a' arm, 'd' disarm), read by the control path.
std::atomic<bool> arm_switch{false};
std::atomic<bool> disarm_switch{false};

// The arming inputs, the ESC words and their write, for one control update.
[[gnu::section(".itcm_text.drive_outputs")]] void drive_outputs(FailsafeAction action, float dt_s,
                                                                 Telemetry& t) noexcept {
  quadftc::ArmingInputs<float> in;
  in.arm_request = arm_switch.load(std::memory_order_relaxed);
  in.disarm_request = disarm_switch.load(std::memory_order_relaxed);
  // Any rejected configuration on the path blocks arming: the loop's, the ESC stage's and
  // the failsafe's (the log names which at boot).
  in.loop_config = static_cast<quadftc::Status>(flight_control::loop_status()) | esc_output::esc().status() |
                   failsafe.status();
  in.step_status = static_cast<quadftc::Status>(control.last_step_status);
  in.failsafe = action;
  in.tilt_cos = control.tilt_cos;
  in.dt_s = dt_s;
  const quadftc::ArmingOutput<float> a = arming.update(in);
  if (a.armed_now) flight_control::reset_controller();

  quadftc::Status s = quadftc::Status::ok;
  const esc_output::Words words = quadftc::esc_words(esc_output::esc(), a, control.last_good_speed_rpm,
                                                     flight_control::idle_speed_rpm(), &s);
  const std::uint32_t t0 = board::cycles();
  if (!esc_output::write(words)) ++t.skipped_frames;
  t.esc_write_cycles = board::cycles() - t0;

  ++t.steps;
  t.esc_status = quadftc::bits(s);
  for (unsigned i = 0; i < 4; ++i) t.esc_words[i] = words[i];
  t.state = a.state;
  t.refusal = a.refusal;
  t.failsafe = action;
  if (a.disarm != DisarmCause::none) {
    t.last_disarm = a.disarm;
    ++t.disarms;
  }
}

// --- Log ---------------------------------------------------------------------------------

const char* state_name(ArmState s) noexcept {
  switch (s) {
    case ArmState::esc_hold: return "esc_hold";
    case ArmState::disarmed: return "disarmed";
    case ArmState::ramp: return "ramp";
    case ArmState::armed: return "armed";
    case ArmState::landing: return "landing";
  }
  return "?";
}

const char* refusal_name(ArmRefusal r) noexcept {
  switch (r) {
    case ArmRefusal::none: return "none";
    case ArmRefusal::bad_config: return "bad_config (arming configuration rejected)";
    case ArmRefusal::esc_hold: return "esc_hold (ESC start-up hold not finished)";
    case ArmRefusal::request_not_released: return "request_not_released (send d, then a)";
    case ArmRefusal::disarm_requested: return "disarm_requested";
    case ArmRefusal::loop_config: return "loop_config (loop, ESC or failsafe configuration rejected)";
    case ArmRefusal::step_status: return "step_status (sensor or state bad on the last step)";
    case ArmRefusal::failsafe: return "failsafe (IMU failsafe active)";
    case ArmRefusal::not_level: return "not_level (tilt above the arming limit)";
  }
  return "?";
}

const char* disarm_name(DisarmCause d) noexcept {
  switch (d) {
    case DisarmCause::none: return "none";
    case DisarmCause::request: return "request";
    case DisarmCause::crash_tilt: return "crash_tilt";
    case DisarmCause::failsafe: return "failsafe";
    case DisarmCause::landed: return "landed (failsafe landing finished)";
  }
  return "?";
}

const char* failsafe_name(FailsafeAction a) noexcept {
  switch (a) {
    case FailsafeAction::none: return "none";
    case FailsafeAction::hold: return "hold";
    case FailsafeAction::land: return "land";
    case FailsafeAction::disarm: return "disarm";
  }
  return "?";
}

Telemetry take_telemetry(bool reset_worst) noexcept {
  board::interrupts_off();  // the asm has a memory clobber: the copy reads fresh values
  const Telemetry copy = telemetry;
  if (reset_worst) {
    telemetry.isr_cycles_worst = 0u;
    telemetry.faults = 0u;
  }
  board::interrupts_on();
  return copy;
}

// The estimator's fault report (fault_estimator.hpp): per-rotor loss of effectiveness and its
// confidence in percent (one decimal; 0 healthy, 100 lost), the detected and complete-loss
// masks (bit s = rotor s + 1) and whether the demand exceeded the remaining authority.
void log_fault_report(LogLine& line, const Telemetry& t) noexcept {
  const flight_control::Output& o = t.last;
  line.text(" fault");
  for (int s = 0; s < 4; ++s) line.text(" ").tenths(o.fault_theta[s] * 100.0f);
  line.text(" conf");
  for (int s = 0; s < 4; ++s) line.text(" ").tenths(o.fault_confidence[s] * 100.0f);
  line.text(" det ").hex(o.fault_detected).text(" lost ").hex(o.fault_complete_loss);
  line.text(o.authority_exceeded ? " authority-exceeded" : "");
}

void log_telemetry(const Telemetry& t) noexcept {
  const flight_control::StageCycles& c = t.last.cycles;
  LogLine line;
  line.text("step ").u32(t.steps).text(" ").text(state_name(t.state)).text(" fs ").text(failsafe_name(t.failsafe));
  // Euler angles for people, computed here rather than in the interrupt.
  const quadftc::Vec3<float> rpy =
      quadftc::to_euler_zyx<float>(t.last.attitude) * quadftc::Constants<float>::rad_to_deg();
  line.text(" rpy ").tenths(rpy.x()).text(" ").tenths(rpy.y()).text(" ").tenths(rpy.z());
  line.text(" cyc spi ").u32(t.imu_read_cycles).text(" filt ").u32(c.filter).text(" law ").u32(c.law);
  line.text(" alloc ").u32(c.allocation).text(" adapt ").u32(c.adaptation).text(" out ").u32(c.output);
  line.text(" esc ").u32(t.esc_write_cycles).text(" isr ").u32(t.isr_cycles).text(" worst ").u32(t.isr_cycles_worst);
  line.text(" of ").u32(cycles_per_step).text(" overruns ").u32(t.overruns);
  line.text(" imu missed ").u32(t.missed_samples).text(" dup ").u32(t.duplicated_samples);
  line.text(" late ").u32(t.deadline_misses).text(" faults ").hex(t.faults);
  if (esc_output::is_dshot) line.text(" skipped ").u32(t.skipped_frames);
  line.text(" esc ").u32(t.esc_words[0]).text(" ").u32(t.esc_words[1]).text(" ");
  line.u32(t.esc_words[2]).text(" ").u32(t.esc_words[3]);
  line.text(" status ").hex(t.last.status | t.esc_status);
  log_fault_report(line, t);
  line.text("\r\n");
  uart::write(line.c_str());
}

void log_events(const Telemetry& now, const Telemetry& before) noexcept {
  if (now.state != before.state) {
    LogLine line;
    line.text("state ").text(state_name(before.state)).text(" -> ").text(state_name(now.state)).text("\r\n");
    uart::write(line.c_str());
  }
  if (now.refusal != before.refusal && now.refusal != ArmRefusal::none) {
    LogLine line;
    line.text("arm refused: ").text(refusal_name(now.refusal));
    line.text(" loop 0x").hex(now.last.status).text("\r\n");
    uart::write(line.c_str());
  }
  if (now.disarms != before.disarms) {
    LogLine line;
    line.text("disarmed: ").text(disarm_name(now.last_disarm)).text("\r\n");
    uart::write(line.c_str());
  }
  if (now.failsafe != before.failsafe) {
    LogLine line;
    line.text("failsafe ").text(failsafe_name(before.failsafe)).text(" -> ").text(failsafe_name(now.failsafe));
    line.text(" faults ").hex(now.faults).text("\r\n");
    uart::write(line.c_str());
  }
}

void poll_commands() noexcept {
  const int c = uart::read();
  if (c == 'a') {
    disarm_switch.store(false, std::memory_order_relaxed);
    arm_switch.store(true, std::memory_order_relaxed);
  } else if (c == 'd') {
    arm_switch.store(false, std::memory_order_relaxed);
    disarm_switch.store(true, std::memory_order_relaxed);
  }
}

}  // namespace

// MPU-9250 data ready (EXTI4): one control step per sensor sample. In ITCM RAM, with
// everything it calls from quadftc.
extern "C" [[gnu::section(".itcm_text.imu_data_ready_handler")]] void imu_data_ready_handler() {
  mpu9250::data_ready_acknowledge();
  const std::uint32_t t0 = board::cycles();
  Telemetry& t = telemetry;
  const std::uint32_t interval = t0 - control.last_sample_cycles;
  if (control.samples > 0u && interval > late_cycles) {
    t.missed_samples += (interval + cycles_per_step / 2u) / cycles_per_step - 1u;
  }
  const float dt_s = control.samples > 0u ? static_cast<float>(interval) * seconds_per_cycle
                                          : 1.0f / static_cast<float>(flight_control::rate_hz);
  control.last_sample_cycles = t0;
  ++control.samples;

  mpu9250::RawSample raw{};
  const bool transfer_ok = mpu9250::read(raw);
  const std::uint32_t t1 = board::cycles();

  bool same = true;
  for (unsigned i = 0; i < 7; ++i) {
    same = same && raw.words[i] == control.previous_words[i];
    control.previous_words[i] = raw.words[i];
  }
  if (same) ++t.duplicated_samples;

  quadftc::ImuFailsafe<float>::RawWords words{};
  for (unsigned i = 0; i < 7; ++i) words[i] = raw.words[i];
  const float temperature_c =
      static_cast<float>(raw.temperature) / mpu9250::temperature_lsb_per_c + mpu9250::temperature_offset_c;
  quadftc::FailsafeVerdict v = failsafe.sample(words, temperature_c, transfer_ok);
  if (control.samples % identity_every_samples == 0u) {
    const quadftc::FailsafeVerdict id = failsafe.identity_check(mpu9250::identity_ok());
    v.faults |= id.faults;
    v.action = id.action;
  }
  t.faults |= static_cast<std::uint32_t>(v.faults);

  if (v.action == FailsafeAction::none) {
    const flight_control::Output out = flight_control::step(raw);
    for (unsigned i = 0; i < 4; ++i) control.last_good_speed_rpm[i] = out.speed_rpm[i];
    control.last_step_status = out.status;
    control.tilt_cos = out.tilt_cos;
    t.last = out;
  }
  drive_outputs(v.action, dt_s, t);
  watchdog::kick();

  const std::uint32_t t3 = board::cycles();
  ++t.samples;
  t.imu_read_cycles = t1 - t0;
  t.isr_cycles = t3 - t0;
  if (t.isr_cycles > t.isr_cycles_worst) t.isr_cycles_worst = t.isr_cycles;
  if (t.isr_cycles > cycles_per_step) ++t.overruns;
  published_steps.store(t.steps, std::memory_order_relaxed);
}

// TIM6 at 1 kHz: while data ready is missing past its deadline, each tick is a bad sample;
// the outputs follow the failsafe (hold the last words, ramp down, or stop).
extern "C" [[gnu::section(".itcm_text.imu_deadline_handler")]] void imu_deadline_handler() {
  control_timer::acknowledge();
  // Every tick: the watchdog then proves that the control interrupts run (a handler stuck
  // at this priority blocks both), even while the sensor is silent.
  watchdog::kick();
  if (board::cycles() - control.last_sample_cycles <= deadline_cycles) return;
  Telemetry& t = telemetry;
  const quadftc::FailsafeVerdict v = failsafe.missed_deadline();
  ++t.deadline_misses;
  t.faults |= static_cast<std::uint32_t>(v.faults);
  drive_outputs(v.action, 1.0f / static_cast<float>(flight_control::rate_hz), t);
  published_steps.store(t.steps, std::memory_order_relaxed);
}

[[noreturn]] void firmware_main() {
  stm32::reg(stm32::scb::vtor) = 0x08000000u;  // the vector table at the start of flash
  board::clock_init();
  board::caches_enable();
  board::cycle_counter_init();
  board::debug_freeze_timers();
  uart::init();
  {
    LogLine line;
    line.text("\r\nquadftc stm32f722: 216 MHz, IMU-synchronous attitude loop, ESC ").text(esc_output::name());
    line.text("\r\n");
    uart::write(line.c_str());
  }

  // The ESCs get their zero before anything else can fail.
  const bool esc_ok = esc_output::init();
  flight_control::init();
  {
    LogLine line;
    line.text("config: loop status ").hex(flight_control::loop_status());
    line.text(" esc error ").u32(static_cast<std::uint32_t>(esc_output::esc().config_error()));
    line.text(" failsafe error ").u32(static_cast<std::uint32_t>(failsafe.config_error()));
    line.text(" arming error ").u32(static_cast<std::uint32_t>(arming.config_error())).text("\r\n");
    uart::write(line.c_str());
  }
  if (!esc_ok) uart::write("ESC configuration rejected: outputs held low, arming refused\r\n");
  if (!mpu9250::init()) {
    uart::write("MPU-9250 not found (WHO_AM_I != 0x71): outputs at the ESC zero\r\n");
    for (;;) {
    }
  }
  uart::write("commands: a = arm, d = disarm (ESC hold 3 s after power-up)\r\n");

  // The watchdog from here on: the control path refreshes it every period.
  watchdog::start(watchdog_timeout_ms);
  control.last_sample_cycles = board::cycles();
  mpu9250::data_ready_interrupt_enable(control_irq_priority);
  control_timer::init(flight_control::rate_hz, control_irq_priority);

  std::uint32_t next_log = log_every_steps;
  Telemetry before = take_telemetry(false);
  for (;;) {
    poll_commands();
    const bool log_due = static_cast<std::int32_t>(published_steps.load(std::memory_order_relaxed) - next_log) >= 0;
    const Telemetry now = take_telemetry(log_due);
    log_events(now, before);
    if (log_due) {
      next_log += log_every_steps;
      log_telemetry(now);
    }
    before = now;
    __asm volatile("wfi" ::: "memory");
  }
}
