"""Convert SunCompass's sun-direction network (PyPI suncompass==0.0.1, MIT, Hugo Hadfield) to
ONNX for streetlife's `ort` runner: models/suncompass_resnet18.onnx.

The network is torchvision's ResNet-18 (ImageNet weights fine-tuned), then ReLU, a linear layer
1000 -> 2 and 2 * sigmoid - 1: the sun's direction on the ground relative to the camera as
(forward, left), from a 224x224 crop. SunCompass feeds it 300 px crops of the photo, each
resized to 224 and then, inside its forward, resized to 256 and centre-cropped to 224 (the
ImageNet preset) and normalised with ImageNet's mean and std; it takes the median over crops.
The exported graph starts after that preprocessing (streetlife does it: the crop's centre
262 px resized to 224, normalised) and ends at the (forward, left) pair.

The ResNet-18 is written out in scripts/resnet18.py (the standard architecture, matching the
checkpoint's parameter names), so no torchvision is needed. Weights are stored in half precision and cast
to float32 inside the graph (the committed file stays under 25 MB; ONNX Runtime's CPU kernels
compute in float32). The exported graph is checked against the network in float32.

    scripts/convert_suncompass.sh [SUNCOMPASS_WHEEL] [--out models/suncompass_resnet18.onnx]
"""

import argparse
import hashlib
import io
import sys
import zipfile
from pathlib import Path

import torch
import torch.nn as nn
import torch.nn.functional as F

from resnet18 import ResNet18, export_half

CHECKPOINT = "suncompass/3_224_224_resnet_baseline_5_all.pth"


class SunCompass(nn.Module):
    """(forward, left) of the sun on the ground, each in -1..1, from a normalised 224 crop."""

    def __init__(self):
        super().__init__()
        self.resnet = ResNet18()
        self.fc_end = nn.Linear(1000, 2)

    def forward(self, pixel_values):
        x = F.relu(self.resnet(pixel_values))
        return 2.0 * torch.sigmoid(self.fc_end(x)) - 1.0


def load_state(path: Path):
    if path.suffix == ".whl":
        with zipfile.ZipFile(path) as z:
            data = z.read(CHECKPOINT)
        return torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    return torch.load(path, map_location="cpu", weights_only=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("source", help="suncompass-0.0.1-py3-none-any.whl, or the .pth inside it")
    ap.add_argument("--out", default="models/suncompass_resnet18.onnx")
    args = ap.parse_args()
    src = Path(args.source)
    if not src.is_file():
        sys.exit(f"{src}: no such file (pip download --no-deps suncompass==0.0.1)")
    model = SunCompass()
    state = {k: v for k, v in load_state(src).items() if not k.endswith("num_batches_tracked")}
    model.load_state_dict(state, strict=True)
    model.eval()

    out = Path(args.out)
    err = export_half(model, out, "pixel_values", "sun", lambda x: model(x))
    digest = hashlib.sha256(out.read_bytes()).hexdigest()
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, sha256 {digest}); "
          f"largest difference from the float32 network {err:.4f}")


if __name__ == "__main__":
    main()
