#!/usr/bin/env bash
# libFuzzer targets of tests/fuzz (clang++, -fsanitize=fuzzer,address,undefined).
#
# Usage: scripts/fuzz.sh            workflow ci-fuzz: build and run the short fixed-seed ctests
#        scripts/fuzz.sh --long [SECONDS] [--workers N] [--only NAME[,NAME...]]
#                                   then fuzz each target (or the named ones) for SECONDS
#                                   (default 600) at nice 19, one target at a time, N workers
#                                   (default 1; -fork=N with -ignore_crashes=1, so a crash is
#                                   recorded and fuzzing goes on), corpus and crash files under
#                                   build/fuzz/long/; prints the executed-input count of each
#                                   target, the crash files this run added, and the totals.
# Installs nothing; exits non-zero when a tool is missing, a ctest fails, or the long run
# found a crash.
set -euo pipefail

cd "$(dirname "$0")/.."

usage() { sed -n '2,13p' "$0"; }
long=0
seconds=600
workers=1
only=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --long)
      long=1
      if [[ "${2:-}" =~ ^[0-9]+$ ]]; then seconds="$2"; shift; fi
      ;;
    --workers) workers="$2"; shift ;;
    --only) IFS=, read -r -a only <<<"$2"; shift ;;
    -h|--help) usage; exit 0 ;;
    *) usage; exit 2 ;;
  esac
  shift
done

missing=()
for tool in cmake ctest clang++; do command -v "$tool" >/dev/null || missing+=("$tool"); done
if [[ ${#missing[@]} -gt 0 ]]; then
  echo "fuzz.sh: missing: ${missing[*]} (libFuzzer ships with clang; Debian: clang, libclang-rt-dev)" >&2
  exit 3
fi

ctest_failed=0
CMAKE_BUILD_PARALLEL_LEVEL=${CMAKE_BUILD_PARALLEL_LEVEL:-2} cmake --workflow --preset ci-fuzz || ctest_failed=1

if [[ $long -eq 0 ]]; then
  exit $ctest_failed
fi

out="build/fuzz/long"
mkdir -p "$out"
total=0
crashes=0
stamp="$out/.run-start"
for exe in build/fuzz/tests/fuzz/fuzz_*; do
  [[ -x "$exe" && -f "$exe" ]] || continue
  name="$(basename "$exe")"
  if [[ ${#only[@]} -gt 0 && ! " ${only[*]} " =~ " $name " ]]; then continue; fi
  mkdir -p "$out/$name/corpus" "$out/$name/crashes"
  log="$out/$name.log"
  touch "$stamp"
  echo "== $name for ${seconds} s, $workers worker(s)"
  nice -n 19 "$exe" "$out/$name/corpus" -seed=1 -max_len=4096 -max_total_time="$seconds" \
    -fork="$workers" -ignore_crashes=1 -artifact_prefix="$out/$name/crashes/" >"$log" 2>&1 || true
  # Fork mode prints "#<execs>: cov: ..." lines; the last one is the executed-input count.
  execs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#' || true)
  execs=${execs:-0}
  n_crash=$(find "$out/$name/crashes" -type f -newer "$stamp" | wc -l)
  n_old=$(find "$out/$name/crashes" -type f ! -newer "$stamp" | wc -l)
  echo "$name: $execs inputs, $n_crash new crash file(s) ($n_old from earlier runs)"
  total=$((total + execs))
  crashes=$((crashes + n_crash))
done
echo "fuzz.sh: $total inputs in total, $crashes new crash file(s) (under $out/*/crashes)"
[[ $crashes -eq 0 && $ctest_failed -eq 0 ]]
