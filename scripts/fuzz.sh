#!/usr/bin/env bash
# Runs the libFuzzer targets of the readers (fuzz/) longer than the test suite does:
# SECONDS each (default 600), one after another, in the sanitized build with the fuzz
# targets (build-sanitize/, as scripts/run_tests.sh makes it). Each keeps the inputs it
# finds in build-sanitize/fuzz/NAME/corpus and a crashing input as
# build-sanitize/fuzz/NAME/crash-*; prints a line per target.
# Usage: scripts/fuzz.sh [SECONDS [TARGET...]], TARGET as in fuzz/CMakeLists.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
SUSPCAL_SETUP_PACKAGES="clang libclang-rt-14-dev" scripts/setup.sh build-sanitize \
  -DSUSPCAL_SANITIZE=ON -DSUSPCAL_FUZZ=ON -DSUSPCAL_BUILD_BENCHMARKS=OFF \
  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_CXX_FLAGS_RELEASE=-O1
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(recording_csv recording_mat vehicle layout baseline calibration monitor_reference)
fi
printf '%-18s %10s %8s %6s %7s %8s %s\n' target runs "exec/s" cov features corpus findings
status=0
for t in "${targets[@]}"; do
  work=build-sanitize/fuzz/$t
  log=$work/fuzz.log
  mkdir -p "$work/corpus"
  set +e
  ASAN_OPTIONS=allocator_may_return_null=1:max_allocation_size_mb=2048 \
    "build-sanitize/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=25 -rss_limit_mb=2560 \
    -print_final_stats=1 -artifact_prefix="$work/" "$work/corpus" "fuzz/corpus/$t" \
    >"$log" 2>&1
  set -e
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
  corp=$(sed -n 's/.* corp: \([0-9]*\/[0-9]*[a-zA-Z]*\).*/\1/p' <<<"$last")
  findings=$(find "$work" -maxdepth 1 \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
    -o -name 'oom-*' \) | wc -l)
  [ "$findings" -gt 0 ] && status=1
  printf '%-18s %10s %8s %6s %7s %8s %s\n' "$t" "${runs:-?}" "${rate:-?}" "${cov:-?}" \
    "${ft:-?}" "${corp:-?}" "$findings"
done
exit $status
