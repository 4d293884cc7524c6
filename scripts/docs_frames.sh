#!/usr/bin/env bash
# Regenerate the side-by-side frames of docs/agents.md from the built-in demo street (which the
# project generates, so the pictures are the project's own): each refinement off and on.
#
#   scripts/docs_frames.sh            (needs ffmpeg; scripts/setup.sh installs it)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
out=docs/img
mkdir -p "$out"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cargo build --release --quiet
bin="${CARGO_TARGET_DIR:-target}/release/streetlife"
frame=000024
record() { # name, extra options...
  local name=$1
  shift
  "$bin" record --seconds 2.5 --fps 10 --size 960x540 --pedestrians 16 --cars 4 \
    --spawn-rate 100 --car-rate 100 --seed 3 --no-mp4 -o "$tmp/$name" "$@" >/dev/null 2>&1
}
record_cars() { # name, extra options... (a van passing near the camera at 6.6 s)
  local name=$1
  shift
  "$bin" record --seconds 7 --fps 5 --size 960x540 --pedestrians 4 --cars 6 \
    --car-rate 100 --seed 3 --no-mp4 -o "$tmp/$name" "$@" >/dev/null 2>&1
}
pair() { # left, right, output, [crop w:h:x:y]
  local filter="hstack"
  if [ -n "${4:-}" ]; then
    filter="[0:v]crop=$4,scale=iw*2:ih*2:flags=neighbor[a];[1:v]crop=$4,scale=iw*2:ih*2:flags=neighbor[b];[a][b]hstack"
  fi
  local f="${FRAME:-$frame}"
  ffmpeg -loglevel error -y -i "$tmp/$1/frame_$f.png" -i "$tmp/$2/frame_$f.png" \
    -filter_complex "$filter" -q:v 3 "$out/$3"
}
record full
record boxes --pedestrian assets/pedestrian.glb
record no_contact --no-contact-shadows
record no_aa --aa off
record msaa --aa msaa
record_cars cars
record_cars cars_no_reflections --no-reflections
pair boxes full people.jpg
pair no_contact full contact_shadows.jpg
pair no_aa full aa.jpg 240:135:560:250
pair msaa full msaa.jpg 240:135:560:250
FRAME=000033 pair cars_no_reflections cars reflections.jpg 420:236:0:250
echo "wrote $out/people.jpg, contact_shadows.jpg, aa.jpg, msaa.jpg, reflections.jpg"
