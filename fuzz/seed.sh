#!/usr/bin/env bash
# Seeds fuzz/corpus/<target>/ from ../tests/data/ouster (the real recordings and
# metadata) and from files the repository's tools write; nothing is copied
# into the repository. Usage: fuzz/seed.sh [OUSTER_DATA_DIR]
set -euo pipefail
cd "$(dirname "$0")"
data="${1:-../tests/data/ouster}"
[ -d "$data" ] || { echo "seed.sh: $data is absent"; exit 1; }
mkdir -p corpus/{packets,metadata,pcap,ply,plan_frame,c_api,live,mesh_import,survey,traverse}
for j in "$data"/*.json; do cp "$j" corpus/metadata/; done
# Small recordings whole; the first 256 KiB of large ones (a reader must
# take a cut file too).
for p in "$data"/*.pcap; do
  head -c 262144 "$p" > "corpus/pcap/$(basename "$p")"
done
# Lidar packets: UDP payloads of the recordings, prefixed with a format
# choice byte the target reads (see fuzz_targets/packets.rs).
python3 - "$data" corpus/packets <<'PY'
import struct, sys, pathlib
data, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
for pcap in sorted(data.glob("*.pcap")):
    raw = pcap.read_bytes()[:4 << 20]
    if raw[:4] != b"\xd4\xc3\xb2\xa1":
        continue
    at, payloads = 24, []
    while at + 16 <= len(raw) and len(payloads) < 8:
        incl = struct.unpack_from("<I", raw, at + 8)[0]
        rec = raw[at + 16: at + 16 + incl]
        at += 16 + incl
        # Ethernet + IPv4 (unfragmented, first fragment) + UDP
        if len(rec) > 42 and rec[12:14] == b"\x08\x00" and rec[23] == 17:
            frag = struct.unpack_from(">H", rec, 20)[0]
            if frag & 0x3FFF == 0:
                payloads.append(rec[42:])
    for k, p in enumerate(payloads):
        for choice in (0x00, 0x10, 0x20, 0x30, 0x01, 0x11, 0x21, 0x31):
            (out / f"{pcap.stem}-{k}-{choice:02x}").write_bytes(bytes([choice, 2, 0, 0]) + p)
PY
cargo run -q --release --manifest-path ../Cargo.toml -- sphere --beams 16 --columns 256 -o corpus/ply/sphere.ply >/dev/null 2>&1 || true
cargo run -q --release --manifest-path ../Cargo.toml -- sphere --beams 16 --columns 256 --ascii -o corpus/ply/sphere-ascii.ply >/dev/null 2>&1 || true
# mesh_import: a small sphere in each format, prefixed with the format
# byte the target reads (0 PLY, 1 STL, 2 OBJ, 3 DXF, 4 GLB).
k=0
for ext in ply stl obj dxf glb; do
  if cargo run -q --release --manifest-path ../Cargo.toml -- sphere --beams 8 --columns 256 --donuts 2 \
      -o "corpus/mesh_import/sphere.$ext" >/dev/null 2>&1; then
    { printf "\\x0$k"; cat "corpus/mesh_import/sphere.$ext"; } > "corpus/mesh_import/$ext"
    rm "corpus/mesh_import/sphere.$ext"
  fi
  k=$((k + 1))
done
# survey: step 0.25, from -1, to 1 (f64, little-endian), axis x, then the
# sphere's PLY.
if [ -f corpus/mesh_import/ply ]; then
  python3 - corpus/mesh_import/ply corpus/survey/sphere <<'PY'
import struct, sys
ply = open(sys.argv[1], "rb").read()[1:]
open(sys.argv[2], "wb").write(struct.pack("<ddd", 0.25, -1.0, 1.0) + b"\x00" + ply)
PY
fi
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nproperty uchar seam\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 1\n' > corpus/ply/tiny.ply
printf '\x01\x00\x00\x1f\x2c\x0d' > corpus/plan_frame/thesis16
printf '\x01\x01\x01\x00\x1a\x0d\x00\x00' > corpus/c_api/thesis16
# The live target: a simulated 16 × 512 scan's datagrams in order (lidar
# on 7502, IMU on 7503), each as tag, length, payload (see
# fuzz_targets/live.rs), cut to its first 256 KiB.
sim=$(mktemp -d)
if cargo run -q --release --manifest-path ../Cargo.toml -- simulate --beams 16 --columns 512 --donuts 3 \
    --pcap "$sim/scan.pcap" --metadata "$sim/scan.json" >/dev/null 2>&1; then
python3 - "$sim/scan.pcap" corpus/live/scan <<'PY'
import struct, sys
raw, out, at = open(sys.argv[1], "rb").read(), bytearray(), 24
swap = "<" if raw[:4] in (b"\xd4\xc3\xb2\xa1", b"\x4d\x3c\xb2\xa1") else ">"
while at + 16 <= len(raw) and len(out) < 262144:
    incl = struct.unpack_from(swap + "I", raw, at + 8)[0]
    rec = raw[at + 16: at + 16 + incl]
    at += 16 + incl
    if len(rec) > 42 and rec[12:14] == b"\x08\x00" and rec[23] == 17:
        if struct.unpack_from(">H", rec, 20)[0] & 0x3FFF:
            continue  # fragments: the target takes whole datagrams
        port = struct.unpack_from(">H", rec, 36)[0]
        payload = rec[42:]
        tag = {7502: 0, 7503: 2}.get(port, 3)
        out += bytes([tag]) + struct.pack("<H", len(payload)) + payload
out += b"\xff\x00\x00settled 0 0.0\nmoving\nsettled 1 33.537\n"
open(sys.argv[2], "wb").write(out)
PY
fi
rm -rf "$sim"
echo "seeded: $(for t in corpus/*; do printf '%s %s  ' "$(basename "$t")" "$(ls "$t" | wc -l)"; done)"
# traverse: spacing 10, step 0.5, σ 0.003 (f64, little-endian), the
# positions text's length (u16), two positions 10 m apart, then a closed
# 20 × 4 × 3 m box gallery as an ASCII PLY (used for both stations).
python3 - corpus/traverse/box <<'PY'
import struct, sys
positions = b"x,y,z\n0,0,0\n10,0,0\n"
lo, hi = (-10.0, -2.0, 0.0), (10.0, 2.0, 3.0)
v = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
         (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
ply = "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
ply += "element face 12\nproperty list uchar int vertex_indices\nend_header\n"
ply += "".join(f"{x} {y} {z}\n" for x, y, z in v) + "".join(f"3 {a} {b} {c}\n" for a, b, c in faces)
head = struct.pack("<dddH", 10.0, 0.5, 0.003, len(positions))
open(sys.argv[1], "wb").write(head + positions + ply.encode())
PY
