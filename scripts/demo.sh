#!/usr/bin/env bash
# The main job, from a clean clone on Debian 12: installs what is missing, builds the
# closed-loop simulator in Release, runs the paper's experiments for every controller and
# preset, and writes figures and a comparison table (their location is printed at the end).
# Usage: scripts/demo.sh [OUTPUT_DIR]   (default: out/demo)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/demo}

bash scripts/deps.sh core plot
cmake -S . -B build/demo -DCMAKE_BUILD_TYPE=Release \
  -DQUADFTC_BUILD_TESTS=OFF -DQUADFTC_BUILD_BENCHMARKS=OFF -DQUADFTC_BUILD_EXAMPLES=ON >/dev/null

cmake --build build/demo --target quadftc-sim -j "${QUADFTC_JOBS:-2}"
# Debian's python3 carries python3-matplotlib; another python3 on PATH may not.
/usr/bin/python3 scripts/reproduce.py build/demo/tools/sim/quadftc-sim "$out"
