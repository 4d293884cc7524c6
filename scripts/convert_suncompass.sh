#!/usr/bin/env bash
# Convert SunCompass's sun-direction network to models/suncompass_resnet18.onnx
# (scripts/convert_suncompass.py) in the training's virtual environment (PyTorch CPU, ONNX,
# ONNX Runtime; $STREETLIFE_CACHE/train-venv), downloading the wheel if none is given:
#
#   scripts/convert_suncompass.sh [suncompass-0.0.1-py3-none-any.whl] [--out FILE]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/train_venv.sh
wheel="${1:-}"
if [ -z "$wheel" ] || [ "${wheel#--}" != "$wheel" ]; then
  mkdir -p "$cache/suncompass"
  "$venv/bin/pip" download --quiet --no-deps suncompass==0.0.1 -d "$cache/suncompass"
  wheel="$cache/suncompass/suncompass-0.0.1-py3-none-any.whl"
else
  shift
fi
exec "$venv/bin/python" scripts/convert_suncompass.py "$wheel" "$@"
