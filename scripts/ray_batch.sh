#!/usr/bin/env bash
# Run `streetlife batch` on a Ray cluster (scripts/ray_batch.py), in a virtual environment of
# its own ($STREETLIFE_CACHE/ray-venv, made by scripts/setup.sh where Ray installs, else here).
#
#   scripts/ray_batch.sh PHOTOS OUT --shards N [--address ADDR] [-- record options]
#
# On a cluster: `ray start --head` on one machine and `ray start --address HEAD:6379` on each
# of the others, each with the streetlife binary and models at the same paths and PHOTOS and
# OUT on a shared file system; then run this on any of them.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cache="${STREETLIFE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/streetlife}"
venv="$cache/ray-venv"
if ! "$venv/bin/python" -c "import ray" 2>/dev/null; then
  echo "installing Ray (pip) into $venv"
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "ray==2.61.0" || {
    rm -rf "$venv"
    echo "error: pip could not install Ray (no network to PyPI, or no wheel for this Python)" >&2
    exit 1
  }
fi
exec "$venv/bin/python" "$here/ray_batch.py" "$@"
