# Sourced by scripts/test and scripts/demo: installs what streetlife needs at run time on a
# Debian or Ubuntu machine with only Rust and python3, and exports ORT_DYLIB_PATH where ONNX
# Runtime had to be installed into a virtual environment of its own.
#
# - System packages (none is needed to build): Mesa's CPU Vulkan driver (headless rendering),
#   the X11 client libraries winit opens, Xvfb and xdotool for the window tests (xdotool
#   drives the editor with real input events), ffmpeg for MP4 output.
#   Installed with apt-get when missing (as root, or with sudo).
# - ONNX Runtime for the learned estimators: the PyPI `onnxruntime` wheel ships the library.
#   Used from python3 when it already imports it, else installed into
#   $STREETLIFE_CACHE/ort-venv (default ~/.cache/streetlife/ort-venv), where the binary finds
#   it by itself (`streetlife models list` says which library it uses).
# - Ray, for batches run on a cluster (scripts/ray_batch.sh) and their test, into
#   $STREETLIFE_CACHE/ray-venv. Optional: where pip cannot install it, a note says so and the
#   Ray test says it did not run; STREETLIFE_NO_RAY=1 skips it (scripts/demo does).
#
# Run it (`bash scripts/setup.sh`) or source it (it then also exports ORT_DYLIB_PATH).

packages=(
  mesa-vulkan-drivers libvulkan1
  libx11-6 libx11-xcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0
  xvfb xauth xdotool ffmpeg
)

apt_install() {
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
      sudo=(sudo)
    else
      echo "error: these packages are missing and this user cannot install them: $*" >&2
      echo "       install them as root (apt-get install $*), then run the script again" >&2
      exit 1
    fi
  fi
  echo "installing (apt-get): $*"
  "${sudo[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "$@"
}

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Virtual environments: for ONNX Runtime where python3 lacks it, and for pip where it lacks pip.
if ! python3 -c "import ensurepip, venv" 2>/dev/null; then
  missing+=(python3-venv)
fi
if [ ${#missing[@]} -gt 0 ]; then
  apt_install "${missing[@]}"
fi

if [ -z "${ORT_DYLIB_PATH:-}" ] && ! python3 -c "import onnxruntime" 2>/dev/null; then
  venv="${STREETLIFE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/streetlife}/ort-venv"
  if ! "$venv/bin/python" -c "import onnxruntime" 2>/dev/null; then
    echo "installing onnxruntime (pip) into $venv"
    rm -rf "$venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet onnxruntime || {
      rm -rf "$venv"
      echo "error: pip could not install onnxruntime (no network to PyPI?)" >&2
      exit 1
    }
  fi
  lib="$(ls "$venv"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so* | head -n 1)"
  export ORT_DYLIB_PATH="$lib"
fi

ray_venv="${STREETLIFE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/streetlife}/ray-venv"
if [ -z "${STREETLIFE_NO_RAY:-}" ] && ! "$ray_venv/bin/python" -c "import ray" 2>/dev/null; then
  echo "installing Ray (pip) into $ray_venv"
  rm -rf "$ray_venv"
  if ! { python3 -m venv "$ray_venv" && "$ray_venv/bin/pip" install --quiet "ray==2.61.0"; }; then
    rm -rf "$ray_venv"
    echo "note: pip could not install Ray: batches run on one machine only, and the Ray test will say it did not run" >&2
  fi
fi
