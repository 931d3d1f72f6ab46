#!/usr/bin/env bash
# Writes every export format with the release oramg and reads them back
# with Python readers (trimesh, ezdxf, laspy) in a venv under target/.
# Usage: scripts/check_exports.sh   (from the repository root; .ci/run runs it)
set -euo pipefail
cargo build -q --release --bin oramg
B=target/release/oramg
out=target/check-exports
rm -rf "$out" && mkdir -p "$out"
py=target/pyenv-exports
if [ ! -x "$py/bin/python" ]; then
  python3 -m venv "$py"
fi
"$py/bin/pip" install -q --disable-pip-version-check trimesh numpy ezdxf laspy 2>&1 | tail -3 || true
"$py/bin/python" -c "import trimesh, ezdxf, laspy, numpy"
for ext in ply stl obj dxf glb; do
  $B sphere -o "$out/sphere.$ext" >/dev/null
done
$B sphere --color donut -o "$out/sphere-donut.ply" >/dev/null
$B demo -o "$out/demo.ply" >/dev/null
$B points --demo -o "$out/demo.las" >/dev/null
"$py/bin/python" scripts/check_exports.py "$out"
