#!/usr/bin/env bash
# Runs the GPU checks on a machine with an NVIDIA GPU, from the repository
# root, with what scripts/gpu/build.sh put into DEST: `oramg verify` in
# both memory modes, the GPU tests (fault tests included), the firmware
# example's GPU passes (legacy and RNG19 packets), sphere/demo/mesh outputs
# compared byte for byte with the CPU's, and `oramg bench --backend cuda`.
# Writes checks.txt and bench.txt into OUT (default DEST); exits 1 if a
# check failed; ORAMG_GPU_RANDOM sets the random rigs verified (200).
# Usage: scripts/gpu/run.sh [DEST]   (or DEST/run.sh DEST)
set -uo pipefail
dest="${1:-.gpu}"
out="${OUT:-$dest}"
exec > >(tee -a "$out/checks.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv
built_in=$(cat "$dest/built-in")
if [ "$built_in" != "$PWD" ] && [ ! -e "$built_in" ]; then
  mkdir -p "$(dirname "$built_in")" && ln -s "$PWD" "$built_in"
fi
mkdir -p target/debug && cp "$dest/oramg-test-bin" target/debug/oramg
fail=0
check() {
  echo "=== $*"
  if timeout 150 "$@"; then echo "--- PASS: $*"; else echo "--- FAIL ($?): $*"; fail=1; fi
}
data=tests/data/ouster
rec="$data/OS-1-32-G_v2.1.1_1024x10"
check "$dest/oramg" verify --backend cuda --random "${ORAMG_GPU_RANDOM:-200}" --gpu-memory both --data "$data"
check "$dest/tests" gpu:: executors:: --test-threads 1
check "$dest/firmware-gpu" 3
check "$dest/firmware-gpu" 3 rng19
t=$(mktemp -d)
for backend in cpu device mapped; do
  if [ $backend = cpu ]; then b=(--backend cpu); else b=(--backend cuda --gpu-memory $backend); fi
  check "$dest/oramg" sphere "${b[@]}" -o "$t/sphere-$backend.ply"
  check "$dest/oramg" demo "${b[@]}" -o "$t/demo-$backend.ply"
  check "$dest/oramg" mesh --pcap "$rec.pcap" --metadata "$rec.json" "${b[@]}" -o "$t/mesh-$backend.ply"
done
for f in sphere demo mesh; do
  for mem in device mapped; do check cmp "$t/$f-cpu.ply" "$t/$f-$mem.ply"; done
done
check bash "$dest/live.sh" "$dest"
echo "=== bench"
timeout 420 "$dest/oramg" bench --backend cuda --runs 300 | tee "$out/bench.txt"
echo "overall: $([ $fail = 0 ] && echo PASS || echo FAIL)"
exit $fail
