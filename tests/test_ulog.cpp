// Tests of tools/ulog.hpp and tools/rotor_loss_replay.hpp on byte buffers written here by
// hand from the PX4 "ULog File Format" layout (header, definitions, data; packed
// little-endian), and of the detector on synthetic flights whose angular acceleration is
// computed here from the X450's geometry. The shared RflyMAD logs are read when present.

#include "quadftc/tools/ulog.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "quadftc/presets.hpp"
#include "quadftc/tools/rotor_loss_replay.hpp"
#include "test_support.hpp"

namespace {

namespace ulog = quadftc::tools::ulog;
namespace replay = quadftc::tools::replay;

// Writes a ULog byte stream.
class Writer {
 public:
  // The magic as the vector's initial value: GCC 12 at -O3 misreads an insert into the empty
  // vector as an overflow (-Wstringop-overflow).
  explicit Writer(std::uint8_t version = 1, std::uint64_t start_us = 1234)
      : bytes{0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35, version} {
    u64(bytes, start_us);
  }
  static void u16(std::vector<std::uint8_t>& b, std::uint16_t v) {
    b.push_back(static_cast<std::uint8_t>(v & 0xFFu));
    b.push_back(static_cast<std::uint8_t>(v >> 8));
  }
  static void u32(std::vector<std::uint8_t>& b, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu));
  }
  static void u64(std::vector<std::uint8_t>& b, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) b.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu));
  }
  static void f32(std::vector<std::uint8_t>& b, float v) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &v, 4);
    u32(b, bits);
  }
  static void str(std::vector<std::uint8_t>& b, const std::string& s) { b.insert(b.end(), s.begin(), s.end()); }
  void message(char type, const std::vector<std::uint8_t>& payload) {
    u16(bytes, static_cast<std::uint16_t>(payload.size()));
    bytes.push_back(static_cast<std::uint8_t>(type));
    bytes.insert(bytes.end(), payload.begin(), payload.end());
  }
  void format(const std::string& text) {
    std::vector<std::uint8_t> p;
    str(p, text);
    message('F', p);
  }
  void add(std::uint8_t multi, std::uint16_t id, const std::string& name) {
    std::vector<std::uint8_t> p{multi};
    u16(p, id);
    str(p, name);
    message('A', p);
  }
  void key_value(char type, const std::string& key, const std::vector<std::uint8_t>& value, int prefix = -1) {
    std::vector<std::uint8_t> p;
    if (prefix >= 0) p.push_back(static_cast<std::uint8_t>(prefix));
    p.push_back(static_cast<std::uint8_t>(key.size()));
    str(p, key);
    p.insert(p.end(), value.begin(), value.end());
    message(type, p);
  }
  std::vector<std::uint8_t> bytes;
};

// A small log: a nested type, trailing padding, info, parameters, logging, sync, dropout
// and an unknown message type; two data records of "imu".
Writer small_log() {
  Writer w;
  std::vector<std::uint8_t> flags(40, 0);
  w.message('B', flags);
  w.format("vec:float x;float y;");
  w.format("imu:uint64_t timestamp;vec[2] pair;int16_t[3] raw;uint8_t flag;uint8_t[3] _padding0;");
  std::vector<std::uint8_t> v;
  Writer::str(v, "PX4");
  w.key_value('I', "char[3] sys_name", v);
  std::vector<std::uint8_t> pf;
  Writer::f32(pf, 0.25f);
  w.key_value('P', "float MC_ROLL_P", pf);
  std::vector<std::uint8_t> pi;
  Writer::u32(pi, static_cast<std::uint32_t>(-7));
  w.key_value('P', "int32_t SYS_X", pi);
  std::vector<std::uint8_t> m1, m2;
  Writer::str(m1, "ab");
  Writer::str(m2, "cd");
  w.key_value('M', "char[2] perf", m1, 0);
  w.key_value('M', "char[2] perf", m2, 1);
  w.add(0, 7, "imu");
  for (int r = 0; r < 2; ++r) {
    std::vector<std::uint8_t> d;
    Writer::u16(d, 7);
    Writer::u64(d, 1000000u + static_cast<std::uint64_t>(r) * 5000u);
    for (int i = 0; i < 4; ++i) Writer::f32(d, static_cast<float>(r * 10 + i) + 0.5f);
    Writer::u16(d, static_cast<std::uint16_t>(-300 + r));
    Writer::u16(d, 2);
    Writer::u16(d, 40000);
    d.push_back(static_cast<std::uint8_t>(r + 1));
    if (r == 1) d.insert(d.end(), 3, 0);  // trailing padding logged in one record only
    w.message('D', d);
  }
  std::vector<std::uint8_t> l{6};
  Writer::u64(l, 999);
  Writer::str(l, "hello");
  w.message('L', l);
  w.message('S', {0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12});
  std::vector<std::uint8_t> o;
  Writer::u16(o, 42);
  w.message('O', o);
  w.message('Z', {1, 2, 3});  // unknown: skipped
  return w;
}

TEST(Ulog, ParsesHeaderDefinitionsAndData) {
  ulog::Log log;
  ASSERT_TRUE(log.parse(small_log().bytes)) << log.error();
  EXPECT_FALSE(log.truncated());
  EXPECT_EQ(log.version(), 1u);
  EXPECT_EQ(log.start_time_us(), 1234u);
  EXPECT_EQ(log.info().at("sys_name"), "PX4");
  EXPECT_EQ(log.info().at("perf"), "abcd");
  EXPECT_DOUBLE_EQ(log.parameters().at("MC_ROLL_P"), 0.25);
  EXPECT_DOUBLE_EQ(log.parameters().at("SYS_X"), -7.0);
  ASSERT_EQ(log.log_lines().size(), 1u);
  EXPECT_EQ(log.log_lines()[0].text, "hello");
  EXPECT_EQ(log.log_lines()[0].timestamp_us, 999u);
  EXPECT_EQ(log.dropouts(), 1u);
  EXPECT_EQ(log.dropout_ms(), 42u);

  const ulog::Subscription* s = log.find("imu");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->size, 8u + 16u + 6u + 1u + 3u);
  EXPECT_EQ(s->required_size, 31u);
  ASSERT_EQ(s->records.size(), 2u);
  // Flattened paths and offsets: timestamp 0, pair[0].x 8, pair[0].y 12, pair[1].x 16, ...
  const long px1 = ulog::Log::field_index(*s, "pair[1].x");
  const long raw = ulog::Log::field_index(*s, "raw");
  const long flag = ulog::Log::field_index(*s, "flag");
  ASSERT_GE(px1, 0);
  ASSERT_GE(raw, 0);
  ASSERT_GE(flag, 0);
  EXPECT_EQ(s->layout[static_cast<std::size_t>(px1)].offset, 16u);
  EXPECT_EQ(s->layout[static_cast<std::size_t>(raw)].offset, 24u);
  for (std::size_t r = 0; r < 2; ++r) {
    std::uint64_t t = 0;
    ASSERT_TRUE(log.timestamp_us(*s, r, t));
    EXPECT_EQ(t, 1000000u + r * 5000u);
    double v = 0.0;
    ASSERT_TRUE(log.value(*s, r, static_cast<std::size_t>(px1), 0, v));
    EXPECT_DOUBLE_EQ(v, static_cast<double>(r * 10 + 2) + 0.5);
    ASSERT_TRUE(log.value(*s, r, static_cast<std::size_t>(raw), 0, v));
    EXPECT_DOUBLE_EQ(v, -300.0 + static_cast<double>(r));
    ASSERT_TRUE(log.value(*s, r, static_cast<std::size_t>(raw), 2, v));
    EXPECT_DOUBLE_EQ(v, -25536.0);  // 40000 as int16
    ASSERT_TRUE(log.value(*s, r, static_cast<std::size_t>(flag), 0, v));
    EXPECT_DOUBLE_EQ(v, static_cast<double>(r + 1));
    EXPECT_FALSE(log.value(*s, r, static_cast<std::size_t>(raw), 3, v));  // past the array
  }
}

TEST(Ulog, EveryTruncationIsAnError) {
  const std::vector<std::uint8_t> full = small_log().bytes;
  // Cut at every byte: the parser must stop with an error (never read past the end) unless
  // the cut falls on a message boundary.
  std::size_t errors = 0, boundaries = 0;
  for (std::size_t n = 0; n < full.size(); ++n) {
    ulog::Log log;
    const bool ok = log.parse(std::vector<std::uint8_t>(full.begin(), full.begin() + static_cast<long>(n)));
    if (ok) {
      ++boundaries;
    } else {
      ++errors;
      EXPECT_FALSE(log.error().empty());
      EXPECT_TRUE(log.truncated() || n >= 16u) << "cut at " << n << ": " << log.error();
    }
  }
  EXPECT_GT(errors, boundaries);
  ulog::Log log;
  EXPECT_FALSE(log.parse(std::vector<std::uint8_t>(full.begin(), full.begin() + 10)));
  EXPECT_TRUE(log.truncated());
  EXPECT_NE(log.error().find("header"), std::string::npos);
}

TEST(Ulog, MalformedInputsAreRefusedWithAReason) {
  {
    std::vector<std::uint8_t> b = small_log().bytes;
    b[0] = 'X';
    ulog::Log log;
    EXPECT_FALSE(log.parse(b));
    EXPECT_NE(log.error().find("magic"), std::string::npos);
  }
  {  // recursive nested formats
    Writer w;
    w.format("a:b inner;");
    w.format("b:a inner;");
    w.add(0, 1, "a");
    ulog::Log log;
    EXPECT_FALSE(log.parse(w.bytes));
    EXPECT_NE(log.error().find("nested"), std::string::npos) << log.error();
  }
  {  // add-logged for an undefined format
    Writer w;
    w.add(0, 1, "nothing");
    ulog::Log log;
    EXPECT_FALSE(log.parse(w.bytes));
    EXPECT_NE(log.error().find("not defined"), std::string::npos);
  }
  {  // data for an id never added
    Writer w;
    w.message('D', {9, 0, 1, 2});
    ulog::Log log;
    EXPECT_FALSE(log.parse(w.bytes));
    EXPECT_NE(log.error().find("never added"), std::string::npos);
  }
  {  // data shorter than its format
    Writer w;
    w.format("t:uint64_t timestamp;float x;");
    w.add(0, 3, "t");
    w.message('D', {3, 0, 1, 2, 3, 4, 5, 6, 7, 8});
    ulog::Log log;
    EXPECT_FALSE(log.parse(w.bytes));
    EXPECT_NE(log.error().find("bytes"), std::string::npos);
  }
  for (const char* bad : {"nocolon", "x:float", "x:float[0] a;", "x:float[abc] a;", "x:fl$at a;", "x:"}) {
    Writer w;
    w.format(bad);
    ulog::Log log;
    EXPECT_FALSE(log.parse(w.bytes)) << bad;
  }
  {  // an unknown incompatible flag
    Writer w;
    std::vector<std::uint8_t> flags(40, 0);
    flags[8] = 2;
    w.message('B', flags);
    ulog::Log log;
    EXPECT_FALSE(log.parse(w.bytes));
    EXPECT_NE(log.error().find("incompatible"), std::string::npos);
  }
  {  // a wrong sync magic
    Writer w;
    w.message('S', {1, 2, 3, 4, 5, 6, 7, 8});
    ulog::Log log;
    EXPECT_FALSE(log.parse(w.bytes));
  }
}

// Synthetic hover on the X450: gyro integrates the angular acceleration a complete loss of
// rotor `lost` produces (torque column of that rotor removed, computed here from the
// geometry), starting at t_fault; outputs logged at hover PWM.
replay::ReplayData synthetic_loss(int lost, double t_fault) {
  const auto v = quadftc::presets::rflysim_x450<double>();
  const double hover = std::sqrt(v.mass_kg * v.gravity_mps2 / (4.0 * v.thrust_coeff));
  const double pwm = 1000.0 + 1000.0 * (hover - 238.2) / 1197.53;
  const double a = 0.225 / std::sqrt(2.0);
  const double x[4] = {a, -a, a, -a}, y[4] = {a, -a, -a, a}, spin[4] = {1, 1, -1, -1};
  const double t = v.thrust_coeff * hover * hover, q = v.torque_coeff * hover * hover;
  // Torque lost with rotor s: (-y T, x T, spin Q); the body gets minus that.
  const quadftc::Vec3<double> alpha(y[lost] * t / v.inertia_kgm2[0], -x[lost] * t / v.inertia_kgm2[1],
                                    -spin[lost] * q / v.inertia_kgm2[2]);
  replay::ReplayData d;
  quadftc::Vec3<double> gyro = quadftc::Vec3<double>::Zero();
  for (int k = 0; k < 4000; ++k) {
    const double time = 10.0 + k * 0.004;
    // Thrust speeds lag 20 ms: the torque builds up as 1 - exp(-t/tau) (squared speed ~ linear).
    if (time > t_fault) {
      const double s = time - t_fault;
      gyro += alpha * 0.004 * (1.0 - std::exp(-s / 0.02));
    }
    replay::ImuSample i;
    i.time_s = time;
    i.gyro_rad_s = gyro + quadftc::Vec3<double>(0.002 * std::sin(k * 1.3), 0.002 * std::cos(k * 0.7), 0.001 * std::sin(k));
    d.imu.push_back(i);
    if (k % 25 == 0) {
      replay::OutputSample o;
      o.time_s = time;
      o.pwm_us = quadftc::Vec4<double>::Constant(pwm);
      d.outputs.push_back(o);
    }
  }
  return d;
}

TEST(RotorLossReplay, DetectsEachRotorAfterTheFaultOnly) {
  const auto v = quadftc::presets::rflysim_x450<double>();
  const auto pwm = quadftc::presets::rflysim_x450_pwm<double>();
  for (int lost = 0; lost < 4; ++lost) {
    const double t_fault = 20.0;
    const replay::Detection d = replay::run(synthetic_loss(lost, t_fault), v, pwm, replay::DetectorConfig{});
    ASSERT_TRUE(d.detected) << "rotor " << lost + 1;
    EXPECT_EQ(d.rotor, lost);
    EXPECT_GE(d.time_s, t_fault);
    EXPECT_LE(d.time_s, t_fault + 0.1);
  }
  // No fault: nothing reported over 16 s of hover with sensor noise.
  const replay::Detection none = replay::run(synthetic_loss(0, 1e9), v, pwm, replay::DetectorConfig{});
  EXPECT_FALSE(none.detected);
  EXPECT_GT(none.active_samples, 3000u);
}

// The library's FaultEstimator on the same synthetic flights (replay::run_estimator): the
// accelerometer reads the hover specific force (0, 0, -g) FRD; the lost rotor and no other,
// after the fault only, and nothing without a fault.
replay::ReplayData with_hover_accel(replay::ReplayData d) {
  const auto v = quadftc::presets::rflysim_x450<double>();
  for (auto& i : d.imu) i.accel_mps2 = quadftc::Vec3<double>(0.0, 0.0, -v.gravity_mps2);
  return d;
}

TEST(RotorLossReplay, FaultEstimatorFindsTheLostRotorAfterTheFaultOnly) {
  const auto v = quadftc::presets::rflysim_x450<double>();
  const auto pwm = quadftc::presets::rflysim_x450_pwm<double>();
  for (int lost = 0; lost < 4; ++lost) {
    const double t_fault = 20.0;
    const replay::EstimatorDetection e =
        replay::run_estimator(with_hover_accel(synthetic_loss(lost, t_fault)), v, pwm, replay::DetectorConfig{});
    ASSERT_TRUE(e.detected) << "rotor " << lost + 1;
    EXPECT_EQ(e.rotor, lost);
    EXPECT_EQ(e.report.detected, 1u << lost);
    EXPECT_GE(e.time_s, t_fault);
    EXPECT_LE(e.time_s, t_fault + 0.1);
  }
  const replay::EstimatorDetection none =
      replay::run_estimator(with_hover_accel(synthetic_loss(0, 1e9)), v, pwm, replay::DetectorConfig{});
  EXPECT_FALSE(none.detected);
  EXPECT_LE(none.report.theta.maxCoeff(), 0.03);
}

TEST(RotorLossReplay, NotAirborneMeansNoDetection) {
  // Outputs at idle (below the weight): the detector stays inactive whatever the gyro does.
  replay::ReplayData d = synthetic_loss(2, 12.0);
  for (auto& o : d.outputs) o.pwm_us = quadftc::Vec4<double>::Constant(1100.0);
  const replay::Detection r = replay::run(d, quadftc::presets::rflysim_x450<double>(),
                                          quadftc::presets::rflysim_x450_pwm<double>(), replay::DetectorConfig{});
  EXPECT_FALSE(r.detected);
  EXPECT_EQ(r.active_samples, 0u);
}

TEST(RotorLossReplay, SharedRflymadLogs) {
  const auto v = quadftc::presets::rflysim_x450<double>();
  const auto pwm = quadftc::presets::rflysim_x450_pwm<double>();
  for (const char* name : {"TestCase_4_1000000003.ulg", "TestCase_4_2000000003.ulg"}) {
    const std::string path = quadftc::test::shared_path(std::string("data/rflymad/") + name);
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (f == nullptr) GTEST_SKIP() << "shared RflyMAD log not found: " << path;
    std::fclose(f);
    ulog::Log log;
    ASSERT_TRUE(log.parse_file(path)) << log.error();
    replay::ReplayData data;
    std::string error;
    ASSERT_TRUE(replay::extract(log, data, error)) << error;
    ASSERT_TRUE(data.has_injection);
    const replay::Detection d = replay::run(data, v, pwm, replay::DetectorConfig{});
    ASSERT_TRUE(d.detected) << name;
    EXPECT_EQ(d.rotor, 0) << name;  // PX4 motor 1
    EXPECT_GE(d.time_s, data.injection_time_s) << name;
    EXPECT_LE(d.time_s, data.injection_time_s + 0.1) << name;
  }
}

}  // namespace
