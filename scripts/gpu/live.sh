#!/usr/bin/env bash
# Live latency on a GPU machine: a simulated OS1-64 2048×10 field scan
# (6 donuts) replayed over loopback at 4× into `oramg live --motor imu`,
# three times per backend (cpu, cuda in device memory); prints each run's
# latency_ms (last packet of the last donut → mesh in memory, → on disk)
# and checks that the CUDA scans equal the CPU's byte for byte.
# Usage: scripts/gpu/live.sh [DEST]   (DEST holds the CUDA-enabled oramg)
set -euo pipefail
dest="${1:-.gpu}"
o="$dest/oramg"
t=$(mktemp -d)
"$o" simulate --beams 64 --columns 2048 --seed 3 --pcap "$t/s.pcap" --metadata "$t/s.json" >/dev/null
fail=0
for backend in cpu cuda; do
  for run in 1 2 3; do
    out="$t/$backend-$run"
    "$o" live --metadata "$t/s.json" --listen 127.0.0.1 -o "$out" --motor imu --scans 1 \
      --idle-s 10 --backend "$backend" --gpu-memory device --ready-file "$t/ready" >"$out.json" 2>"$out.err" &
    pid=$!
    "$o" replay --pcap "$t/s.pcap" --to 127.0.0.1 --rate 4 --wait-for "$t/ready" >/dev/null || true
    wait $pid || { echo "live failed: $(cat "$out.err")"; fail=1; continue; }
    echo "live $backend run $run: $(grep -o '"latency_ms":{[^}]*}' "$out.json") $(grep -o '"backend":"[a-z]*"' "$out.json")"
    cmp "$t/cpu-1/scan-0001.ply" "$out/scan-0001.ply" || { echo "live $backend run $run: the scan differs from the CPU's"; fail=1; }
  done
done
exit $fail
