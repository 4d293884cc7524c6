#!/usr/bin/env bash
# Convert SunCompass's sun-direction network to models/suncompass_resnet18.onnx
# (scripts/convert_suncompass.py) in the training's virtual environment (PyTorch CPU, ONNX,
# ONNX Runtime; $STREETLIFE_CACHE/train-venv), downloading the wheel if none is given:
#
#   scripts/convert_suncompass.sh [suncompass-0.0.1-py3-none-any.whl] [--out FILE]
set -euo pipefail
cd "$(dirname "$0")/.."
cache="${STREETLIFE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/streetlife}"
venv="$cache/train-venv"
if ! "$venv/bin/python" -c "import torch, onnx, onnxruntime" 2>/dev/null; then
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet torch==2.5.1 "numpy<2.2" pillow onnx==1.17.0 onnxruntime || {
    rm -rf "$venv"
    echo "error: pip could not install PyTorch (no network to PyPI?)" >&2
    exit 1
  }
fi
wheel="${1:-}"
if [ -z "$wheel" ] || [ "${wheel#--}" != "$wheel" ]; then
  mkdir -p "$cache/suncompass"
  "$venv/bin/pip" download --quiet --no-deps suncompass==0.0.1 -d "$cache/suncompass"
  wheel="$cache/suncompass/suncompass-0.0.1-py3-none-any.whl"
else
  shift
fi
exec "$venv/bin/python" scripts/convert_suncompass.py "$wheel" "$@"
