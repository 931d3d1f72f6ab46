#!/usr/bin/env bash
# Regenerates the README's pictures under docs/img/ with oramg's own
# headless renderer (deterministic: the same build gives the same bytes).
# Usage: scripts/pictures.sh   (from the repository root; ORAMG=path/to/oramg
# uses that binary instead of building the release one)
set -euo pipefail
if [ -z "${ORAMG:-}" ]; then
  cargo build -q --release --bin oramg
  ORAMG=target/release/oramg
fi
work=target/pictures
img=docs/img
mkdir -p "$work" "$img"

# The demo gallery, coloured by donut, its roof cut away above 1 m.
"$ORAMG" demo --color donut -o "$work/gallery.ply" >/dev/null
"$ORAMG" render "$work/gallery.ply" --view iso --cut-above 1.0 --size 800x450 \
  -o "$img/gallery-donuts.png" >/dev/null
# The same mesh coloured by its distance to the simulator's true surface.
"$ORAMG" render "$work/gallery.ply" --color error --view top --cut-above 1.0 --size 800x360 \
  -o "$img/gallery-error.png" >/dev/null

# The thesis sphere: its seams, whole and in a close-up with the edges.
"$ORAMG" sphere -o "$work/sphere.ply" >/dev/null
"$ORAMG" render "$work/sphere.ply" --color seam --size 450x450 -o "$img/sphere-seams.png" >/dev/null
"$ORAMG" render "$work/sphere.ply" --color seam --edges --zoom 12 --center 0.657,-0.497,0.577 \
  --size 700x450 -o "$img/sphere-seam-closeup.png" >/dev/null

# A section plot of the gallery: the watertight model cut every 0.5 m
# (SVG, as `oramg section` writes it): the station 2 m from the middle.
"$ORAMG" demo --watertight -o "$work/gallery-closed.ply" >/dev/null
rm -rf "$work/sections"
"$ORAMG" section "$work/gallery-closed.ply" --every 0.5 -o "$work/sections" >/dev/null
cp "$work/sections/station_0028_+2.000m.svg" "$img/gallery-section.svg"

ls -l "$img"
