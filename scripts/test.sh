#!/usr/bin/env bash
# The whole test suite, from a clean clone on Debian 12 (docs/architecture.md, "Where the
# checks live"). Installs what is missing, then runs, stopping at the first broken stage:
#   1. cmake --workflow --preset ci-gcc     g++ Debug, warnings as errors, every ctest
#   2. scripts/m7.sh                        Cortex-M7 images and their checks
#   3. scripts/sanitize.sh                  clang++ -O1 ASan + UBSan, warnings as errors, every
#                                           ctest (the clang build of the suite); valgrind
#   4. scripts/lint.sh, fuzz.sh
# The clang++ Release workflow (ci-clang) is not run here: the sanitized clang build compiles
# the same code with clang's warnings as errors and runs every test (docs/architecture.md).
# QUADFTC_QUICK=1 runs stage 1 only; QUADFTC_JOBS (default 2) sets build and ctest jobs.
# The last line is always "quadftc: N passed, M failed", summed from the JUnit files the
# test presets write (build/<preset>/ctest-junit.xml); a broken stage that ran no failing
# test, or a run without any test result, counts as one failure.
set -euo pipefail
cd "$(dirname "$0")/.."

export CMAKE_BUILD_PARALLEL_LEVEL=${QUADFTC_JOBS:-2} CTEST_PARALLEL_LEVEL=${QUADFTC_JOBS:-2}
quick=${QUADFTC_QUICK:-0}
rm -f build/*/ctest-junit.xml

summary() {
  local rc=$?
  if ! python3 - "$rc" build/*/ctest-junit.xml <<'EOF'
import sys, xml.etree.ElementTree as ET
rc, passed, failed, skipped = int(sys.argv[1]), 0, 0, 0
for path in sys.argv[2:]:
    try:
        cases = ET.parse(path).getroot().iter("testcase")
    except (OSError, ET.ParseError):
        continue
    for case in cases:
        status = case.get("status")
        passed += status == "run"
        failed += status == "fail"
        skipped += status in ("notrun", "disabled")
if (rc != 0 or passed == 0) and failed == 0:
    failed = 1  # a broken stage, or no ctest result at all
print(f"\nctest: {skipped} skipped or disabled")
print(f"quadftc: {passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
EOF
  then
    [[ $rc -ne 0 ]] || rc=1
  fi
  exit "$rc"
}
trap summary EXIT

stage() { printf '\n==== %s (%d s into the run) ====\n' "$*" "$SECONDS"; }

groups=(core plot)
[[ $quick == 1 ]] || groups+=(m7 check)
bash scripts/deps.sh "${groups[@]}"

stage "1/4 g++ Debug (workflow ci-gcc)"
cmake --workflow --preset ci-gcc
[[ $quick == 1 ]] && exit 0

stage "2/4 Cortex-M7"
bash scripts/m7.sh

stage "3/4 clang++ with ASan + UBSan (workflow ci-asan), valgrind"
bash scripts/sanitize.sh

stage "4/4 static analysis and fuzzing"
bash scripts/lint.sh
bash scripts/fuzz.sh
