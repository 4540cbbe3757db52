// The closed-loop exp1 run on the emulated Cortex-M7 (QEMU mps2-an500), float: plant,
// IMU model, Madgwick, controller, allocation, adaptation, all of it on the target. Prints
// the recovery metrics of docs/reproduction.md as one JSON line; scripts/m7.sh compares them with the
// same run on the host (quadftc_exp1_host). Also reports the instructions per control step
// of the whole simulation loop (plant included) when run with -icount shift=0.

#include <cstdint>

#include "exp1_run.hpp"
#include "instruction_counter.hpp"
#include "semihosting.hpp"
#include "text_line.hpp"

int image_main() {
  static TextLine line;
  const exp1::Result r = exp1::run();
  exp1::format(r, "cortex-m7", line);
  semihosting::write(line.c_str());
  return r.diverged ? 1 : 0;
}
