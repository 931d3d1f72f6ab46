#!/usr/bin/env bash
# Builds what the GPU checks run, on a machine without a GPU, into DEST
# (default .gpu, a folder git should ignore): the CUDA-enabled `oramg`
# (release), the C firmware example linked against the CUDA-enabled
# liboramg.a, the integration-test binary with the CUDA backend and the
# test-profile `oramg` it spawns. Needs nvcc 11.8 (see docs/ci.md).
# Usage: scripts/gpu/build.sh [DEST]
set -euo pipefail
cd "$(dirname "$0")/../.."
dest="${1:-.gpu}"
mkdir -p "$dest"
cuda_root="$PWD/target/cuda-root"
mkdir -p "$cuda_root/lib64"
ln -sfn /usr/include "$cuda_root/include"
ln -sfn /usr/lib/x86_64-linux-gnu/stubs/libcuda.so "$cuda_root/lib64/libcuda.so"
export CUDA_PATH="$cuda_root" CUDA_LIBRARY_PATH="$cuda_root"
cargo build -q --release --features cuda
cp target/release/oramg "$dest/oramg"
cargo build -q --release -p oramg-ffi --features cuda
cc -std=c11 -O2 -Iffi/include ffi/examples/firmware.c target/release/liboramg.a \
  -L"$cuda_root/lib64" -lcuda -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc -o "$dest/firmware-gpu"
tests=$(cargo test -q --features cuda --no-run --test tests --message-format=json 2>/dev/null |
  grep -o '"executable":"[^"]*"' | grep '/tests-' | tail -1 | cut -d'"' -f4)
cp "$tests" "$dest/tests"
cargo build -q --features cuda --bin oramg
cp target/debug/oramg "$dest/oramg-test-bin"
strip "$dest/oramg" "$dest/firmware-gpu" "$dest/tests" "$dest/oramg-test-bin"
# The test binary finds the repository (its recordings, the `oramg` it
# spawns) where it was built: the run recreates that path.
echo "$PWD" >"$dest/built-in"
cp scripts/gpu/run.sh scripts/gpu/live.sh "$dest/"
ls -l "$dest"
