"""ResNet-18 written out (He et al. 2016; torchvision's parameter names), and the export of a
network to ONNX with half-precision weights cast to float32 in the graph: what
scripts/convert_suncompass.py and scripts/convert_places365.py share."""

from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False),
                                            nn.BatchNorm2d(cout))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class ResNet18(nn.Module):
    """`features` gives the pooled 512 features; `forward` the classifier's logits. Places365's
    "wide" variant has no max pool after the stem (`maxpool=False`)."""

    def __init__(self, classes=1000, maxpool=True):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.use_maxpool = maxpool
        cin = 64
        for i, w in enumerate([64, 128, 256, 512]):
            stride = 1 if i == 0 else 2
            setattr(self, f"layer{i + 1}", nn.Sequential(BasicBlock(cin, w, stride),
                                                         BasicBlock(w, w, 1)))
            cin = w
        self.fc = nn.Linear(512, classes)

    def features(self, x):
        x = F.relu(self.bn1(self.conv1(x)))
        if self.use_maxpool:
            x = F.max_pool2d(x, 3, 2, 1)
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return torch.flatten(F.adaptive_avg_pool2d(x, 1), 1)

    def forward(self, x):
        return self.fc(self.features(x))


def export_half(module, out: Path, input_name: str, output_name: str, reference) -> float:
    """Export `module` (224x224 input, any batch) to `out` with its large float32 weights
    stored as float16 and cast back in the graph; returns the largest difference of the graph's
    output from `reference(x)` on random inputs (the file is only written when it is small)."""
    import onnx
    import onnxruntime as ort
    from onnx import TensorProto, helper, numpy_helper

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name("." + out.name + ".tmp")
    dummy = torch.zeros(1, 3, 224, 224)
    torch.onnx.export(module, dummy, str(tmp), input_names=[input_name],
                      output_names=[output_name], opset_version=17, do_constant_folding=True,
                      dynamic_axes={input_name: {0: "crops"}, output_name: {0: "crops"}})
    g = onnx.load(str(tmp))
    casts, kept = [], []
    for init in g.graph.initializer:
        a = numpy_helper.to_array(init)
        if a.dtype == np.float32 and a.size >= 1024:
            half = numpy_helper.from_array(a.astype(np.float16), init.name + "_f16")
            kept.append(half)
            casts.append(helper.make_node("Cast", [half.name], [init.name], to=TensorProto.FLOAT))
        else:
            kept.append(init)
    del g.graph.initializer[:]
    g.graph.initializer.extend(kept)
    nodes = list(g.graph.node)
    del g.graph.node[:]
    g.graph.node.extend(casts + nodes)
    onnx.checker.check_model(g)
    onnx.save(g, str(tmp))
    sess = ort.InferenceSession(str(tmp), providers=["CPUExecutionProvider"])
    x = np.random.default_rng(0).standard_normal((4, 3, 224, 224)).astype(np.float32)
    with torch.no_grad():
        ref = reference(torch.from_numpy(x)).numpy()
    got = sess.run([output_name], {input_name: x})[0]
    err = float(np.abs(ref - got).max() / max(1.0, np.abs(ref).max()))
    if err > 2e-2:
        tmp.unlink()
        raise SystemExit(f"the half-precision graph differs from the network by {err}")
    tmp.replace(out)
    return err
