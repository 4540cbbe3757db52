// Rotor-loss study (docs/rotor_loss.md, docs/capture.md): the X450 at 10 m hover loses each
// rotor in turn at t = 5 s (20 ms motor lag, MPU-9250 noise, measured-speed detection,
// switching law with the capture from hover), and prints the metrics of
// sim/spinning_flight.hpp; --csv ROTOR writes that run's trace to stdout for
// scripts/plot_rotor_loss.py. Options: --noise SCALE (IMU noise), --duration S (default 15),
// --manoeuvre DEG (roll setpoint from 4 s to 6 s: the loss during the manoeuvre),
// --translate M (target M metres north from t = 20 s at 0.5 m/s, while spinning),
// --seed N.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "quadftc/sim/spinning_flight.hpp"

int main(int argc, char** argv) {
  using quadftc::sim::SpinningFlight;
  int csv_rotor = -1;
  double noise = 1.0, duration = 15.0, manoeuvre_deg = 0.0, translate_m = 0.0;
  unsigned long seed = 1;
  const auto usage = [] {
    std::fprintf(stderr,
                 "usage: rotor_loss_study [--csv ROTOR(1-4)] [--noise SCALE>=0] [--duration S>0] [--manoeuvre DEG]"
                 " [--translate M] [--seed N]\n");
    return 2;
  };
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    char* end = nullptr;
    if (std::strcmp(argv[i], "--csv") == 0 && has_value) {
      const long rotor = std::strtol(argv[++i], &end, 10);
      if (*end != '\0' || rotor < 1 || rotor > 4) return usage();
      csv_rotor = static_cast<int>(rotor) - 1;
    } else if (std::strcmp(argv[i], "--noise") == 0 && has_value) {
      noise = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(noise >= 0.0) || !std::isfinite(noise)) return usage();
    } else if (std::strcmp(argv[i], "--duration") == 0 && has_value) {
      duration = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(duration > 0.0) || !std::isfinite(duration)) return usage();
    } else if (std::strcmp(argv[i], "--manoeuvre") == 0 && has_value) {
      manoeuvre_deg = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(std::abs(manoeuvre_deg) <= 45.0)) return usage();
    } else if (std::strcmp(argv[i], "--translate") == 0 && has_value) {
      translate_m = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(std::abs(translate_m) <= 100.0)) return usage();
    } else if (std::strcmp(argv[i], "--seed") == 0 && has_value) {
      seed = std::strtoul(argv[++i], &end, 10);
      if (*end != '\0') return usage();
    } else {
      return usage();
    }
  }
  const double rad2deg = 180.0 / 3.14159265358979323846;
  for (int rotor = 0; rotor < 4; ++rotor) {
    if (csv_rotor >= 0 && rotor != csv_rotor) continue;
    auto c = quadftc::sim::x450_rotor_loss_config<double>(rotor, 5.0, duration, seed);
    c.imu_noise_scale = noise;
    c.manoeuvre_rad = manoeuvre_deg / rad2deg;
    c.manoeuvre_t0_s = 4.0;
    c.manoeuvre_t1_s = 6.0;
    c.target_north_m = translate_m;
    c.target_start_s = 20.0;
    SpinningFlight<double> f(c);
    if (csv_rotor >= 0) {
      std::printf("t_s,north_m,east_m,height_m,p_rad_s,q_rad_s,r_rad_s,axis_n,axis_e,axis_d,des_n,des_e,des_d,"
                  "w1,w2,w3,w4,axis_error_deg,reduced\n");
    }
    for (long k = 0; k < f.step_count(); ++k) {
      const auto r = f.step();
      if (csv_rotor >= 0 && k % 5 == 0) {
        std::printf("%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.1f,%.1f,%.1f,%.1f,%.3f,%d\n",
                    r.t_s, r.position_m.x(), r.position_m.y(), -r.position_m.z(), r.body_rate_rad_s.x(),
                    r.body_rate_rad_s.y(), r.body_rate_rad_s.z(), r.thrust_axis_world.x(), r.thrust_axis_world.y(),
                    r.thrust_axis_world.z(), r.desired_axis_world.x(), r.desired_axis_world.y(),
                    r.desired_axis_world.z(), r.rotor_speed(0), r.rotor_speed(1), r.rotor_speed(2), r.rotor_speed(3),
                    r.axis_error_rad * rad2deg, r.reduced_active ? 1 : 0);
      }
      if (f.metrics().touched_ground || !f.metrics().finite) break;
    }
    f.finish();
    const auto& m = f.metrics();
    if (csv_rotor < 0) {
      std::printf("rotor %d: detected %d at %.3f s, crashed %d, touched ground %d (%.2f m/s, t = %.2f s), altitude loss %.2f m, "
                  "back within 0.5 m after %.2f s, thrust-axis rms %.2f deg, mean yaw rate %.1f rad/s, max drift %.2f m, final position error %.2f m, final speeds %.0f %.0f %.0f %.0f\n",
                  rotor + 1, m.detected_rotor + 1, m.detect_time_s, m.crashed ? 1 : 0, m.touched_ground ? 1 : 0,
                  m.touchdown_speed_mps, f.plant().time_s(), m.altitude_loss_m, m.recovery_time_s,
                  m.axis_error_rms_rad * rad2deg, m.yaw_rate_mean_rad_s, m.horizontal_drift_max_m,
                  m.final_position_error_m, f.plant().rotors().speed()(0), f.plant().rotors().speed()(1),
                  f.plant().rotors().speed()(2), f.plant().rotors().speed()(3));
    }
  }
  return 0;
}
