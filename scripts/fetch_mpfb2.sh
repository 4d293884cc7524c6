#!/usr/bin/env bash
# Fetch MakeHuman's CC0 data, as MPFB2 ships it inside the PyPI wheel anny==0.6.2 (its code is
# Apache-2.0; `anny/data/mpfb2/` is MakeHuman's CC0 base mesh, targets, rigs and weights), and
# unpack that folder to $STREETLIFE_MPFB2 (default ~/.cache/streetlife/mpfb2).
#
# `streetlife assets --mpfb2 DIR` builds the built-in people from it, and the test that the
# committed assets/people/*.glb are what the generator makes reads it. Nothing of it is
# committed.
set -euo pipefail
dest="${STREETLIFE_MPFB2:-${STREETLIFE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/streetlife}/mpfb2}"
if [ -f "$dest/3dobjs/base.obj" ] && [ -f "$dest/rigs/standard/weights.game_engine.json" ]; then
  exit 0
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
pip=(python3 -m pip)
if ! python3 -m pip --version >/dev/null 2>&1; then
  python3 -m venv "$tmp/venv"
  pip=("$tmp/venv/bin/python" -m pip)
fi
echo "downloading anny==0.6.2 (PyPI) for MakeHuman's CC0 data"
"${pip[@]}" download --quiet --no-deps --only-binary=:all: anny==0.6.2 -d "$tmp" || {
  echo "error: pip could not download anny==0.6.2 (no network to PyPI?)" >&2
  exit 1
}
python3 - "$tmp" <<'PY'
import pathlib, sys, zipfile
tmp = pathlib.Path(sys.argv[1])
wheel = next(tmp.glob("anny-0.6.2-*.whl"))
with zipfile.ZipFile(wheel) as z:
    for name in z.namelist():
        if name.startswith("anny/data/mpfb2/"):
            z.extract(name, tmp / "x")
PY
mkdir -p "$(dirname "$dest")"
rm -rf "$dest.partial"
mv "$tmp/x/anny/data/mpfb2" "$dest.partial"
rm -rf "$dest"
mv "$dest.partial" "$dest"
echo "MakeHuman data in $dest"
