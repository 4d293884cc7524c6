# Sourced by the scripts that run PyTorch (train_segmentation.sh, convert_suncompass.sh): sets
# $cache and $venv, the virtual environment of its own ($STREETLIFE_CACHE/train-venv, default
# ~/.cache/streetlife/train-venv) with PyTorch CPU, ONNX, ONNX Runtime and Pillow, made once.
cache="${STREETLIFE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/streetlife}"
venv="$cache/train-venv"
if ! "$venv/bin/python" -c "import torch, onnx, onnxruntime, PIL" 2>/dev/null; then
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet torch==2.5.1 "numpy<2.2" pillow onnx==1.17.0 onnxruntime || {
    rm -rf "$venv"
    echo "error: pip could not install PyTorch (no network to PyPI?)" >&2
    exit 1
  }
fi
