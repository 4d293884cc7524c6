#!/usr/bin/env python3
"""Interpolate two exports of one segmentation graph, weight by weight (WiSE-FT, Wortsman et
al. 2022): OUT = (1 - ALPHA) * OLD + ALPHA * NEW for every floating-point initializer.

Both files must come from `scripts/train_segmentation.py` with the same architecture and the
same class weights divided out (their batch norms are folded the same way, so the folded
weights interpolate as the unfolded ones would, up to each channel's scale). Measure the result
with `cargo bench --bench segmentation -- --model DIR/streets_mnv2_fpn.onnx` (the file name
says which label contract it has).

Usage: interpolate_models.py OLD.onnx NEW.onnx ALPHA OUT.onnx   (needs the `onnx` package: the
training venv has it)
"""

import os
import sys

try:
    import onnx
    from onnx import numpy_helper
except ImportError:
    sys.exit("interpolate_models.py needs the onnx package: run it with the training venv's python "
             "(~/.cache/streetlife/train-venv/bin/python, made by scripts/train_venv.sh)")


def main() -> None:
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    old_path, new_path, alpha, out = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
    if not 0.0 <= alpha <= 1.0:
        sys.exit(f"ALPHA must be within 0..1, got {alpha}")
    old, new = onnx.load(old_path), onnx.load(new_path)
    weights = {i.name: numpy_helper.to_array(i) for i in new.graph.initializer}
    mine = {i.name for i in old.graph.initializer}
    if mine != set(weights):
        sys.exit(f"{old_path} and {new_path} are not the same graph: their weights' names differ")
    for i, init in enumerate(old.graph.initializer):
        w_old = numpy_helper.to_array(init)
        w_new = weights[init.name]
        if w_old.shape != w_new.shape:
            sys.exit(f"{init.name}: shape {w_old.shape} against {w_new.shape}: not the same graph")
        if w_old.dtype.kind != "f":
            continue
        w = (1.0 - alpha) * w_old + alpha * w_new
        old.graph.initializer[i].CopyFrom(numpy_helper.from_array(w.astype(w_old.dtype), init.name))
    tmp = out + ".part"
    onnx.save(old, tmp)
    os.replace(tmp, out)
    print(f"wrote {out} ({alpha:.2f} of {new_path})")


if __name__ == "__main__":
    main()
