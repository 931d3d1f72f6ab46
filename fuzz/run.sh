#!/usr/bin/env bash
# Runs every fuzz target (or those named) for SECONDS each (default 20) on
# the seeded corpora, with bounded memory and time per input; fails on the
# first crash, failed invariant, leak, timeout or out-of-memory (the input
# is left in fuzz/artifacts/TARGET/). Prints each target's executions and
# coverage. Usage: fuzz/run.sh [SECONDS] [TARGET…]. The mutation seed is
# fixed (ORAMG_FUZZ_SEED, default 1) so a CI run explores the same inputs
# each time; set another seed for longer exploratory runs.
set -uo pipefail
cd "$(dirname "$0")"
seconds="${1:-20}"; shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(packets metadata pcap ply plan_frame c_api live mesh_import survey traverse)
[ -d corpus/traverse ] || ./seed.sh || exit 1
cargo +nightly fuzz build -O || exit 1
mkdir -p logs
# libFuzzer runs on one core: ORAMG_FUZZ_JOBS targets (default: one per
# core) run side by side, each for the whole SECONDS, so a run takes
# SECONDS × ⌈targets / jobs⌉ and each target gets what it would alone.
jobs="${ORAMG_FUZZ_JOBS:-$(nproc)}"
run_one() {
  mkdir -p "corpus/$1"
  cargo +nightly fuzz run -O "$1" "corpus/$1" -- \
    -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 \
    -max_len=262144 -print_final_stats=1 -seed="${ORAMG_FUZZ_SEED:-1}" >"logs/$1.log" 2>&1
}
report() {
  local t=$1 rc=$2
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "logs/$t.log")
  cov=$(grep -oE '(DONE|pulse|REDUCE|NEW) +cov: [0-9]+ ft: [0-9]+' "logs/$t.log" | tail -1 | grep -oE 'cov: [0-9]+ ft: [0-9]+')
  echo "fuzz $t: ${seconds}s, ${execs:-?} executions, ${cov:-cov ?}, rc $rc"
  if [ "$rc" -ne 0 ]; then
    grep -E 'panicked|SUMMARY|ERROR|artifact' "logs/$t.log" | head -20
    echo "fuzz $t: a finding (see fuzz/logs/$t.log, fuzz/artifacts/$t/)"
    return 1
  fi
}
for ((i = 0; i < ${#targets[@]}; i += jobs)); do
  batch=("${targets[@]:i:jobs}")
  pids=()
  for t in "${batch[@]}"; do
    run_one "$t" &
    pids+=($!)
  done
  failed=0
  for k in "${!batch[@]}"; do
    wait "${pids[$k]}"
    report "${batch[$k]}" $? || failed=1
  done
  [ "$failed" -eq 0 ] || exit 1
done
