#!/usr/bin/env bash
# Look at what streetlife makes of photos: each photo is reconstructed (with its debug
# overlays) and recorded with the defaults, at the photo's own aspect (960 px on its longer
# side, unless the record options give --size), and three of its frames (at 1 s, half-way and
# the end) are stacked into one sheet to open, OUT/NAME.png, beside OUT/NAME/ (scene, frames):
# one above the other for a landscape photo, side by side for a portrait one.
#
#   scripts/review_photos.sh OUT PHOTO... [-- record options]
#
# e.g. scripts/review_photos.sh /tmp/review ../shared/testdata/photos/* ../shared/testdata/shared_streets/*
# Needs ffmpeg (scripts/setup.sh installs it) and a release build.
set -euo pipefail
[ $# -ge 2 ] || {
  echo "usage: scripts/review_photos.sh OUT PHOTO... [-- record options]" >&2
  exit 2
}
out=$(realpath -m "$1")
shift
photos=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
  photos+=("$(realpath -m "$1")")
  shift
done
[ "${1:-}" = "--" ] && shift
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/release/streetlife"
[ -x "$bin" ] || {
  echo "error: no release build at $bin: run cargo build --release" >&2
  exit 1
}
mkdir -p "$out"
for photo in "${photos[@]}"; do
  name=$(basename "${photo%.*}")
  dir="$out/$name"
  if ! "$bin" reconstruct --force --debug -o "$dir/scene" "$photo" >"$dir.log" 2>&1; then
    echo "$name: reconstruct failed (see $dir.log)"
    continue
  fi
  # The scene's working size, so that nothing of the photo is cropped away.
  read -r w h < <(python3 -c 'import json, sys; i = json.load(open(sys.argv[1]))["image"]; print(i["width"], i["height"])' "$dir/scene/scene.json")
  size=()
  if [[ " $* " != *" --size "* ]]; then
    if [ "$w" -ge "$h" ]; then
      size=(--size "960x$((960 * h / w / 2 * 2))")
    else
      size=(--size "$((960 * w / h / 2 * 2))x960")
    fi
  fi
  if ! "$bin" record --seconds 10 --fps 2 "${size[@]}" --no-mp4 --force -o "$dir/frames" \
    "$@" "$dir/scene" >>"$dir.log" 2>&1; then
    echo "$name: record failed (see $dir.log)"
    continue
  fi
  frames=("$dir"/frames/frame_*.png)
  n=${#frames[@]}
  stack="vstack=inputs=3,scale=640:-2"
  [ "$w" -ge "$h" ] || stack="hstack=inputs=3,scale=1200:-2"
  ffmpeg -loglevel error -y -i "${frames[2]}" -i "${frames[n / 2]}" -i "${frames[n - 1]}" \
    -filter_complex "[0][1][2]$stack" "$out/$name.png"
  echo "$name: $(tail -n 1 "$dir.log" | cut -c1-160) -> $out/$name.png"
done
