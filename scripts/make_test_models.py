#!/usr/bin/env python3
"""Generate the tiny ONNX graphs the backend tests run (tests/models/*.onnx).

Each graph has the input/output contract of a real export (names, layout, value range) but
weights chosen so that its output can be computed by hand:

- tiny_segformer_cityscapes.onnx: `pixel_values` f32 [1,3,32,64] (ImageNet-normalised RGB)
  -> `logits` f32 [1,19,8,16]. A 1x1 convolution, then 4x4 average pooling (SegFormer's
  stride). Logit of road (0) = R, sidewalk (1) = G, building (2) = B, car (13) = -(R+G+B),
  every other class -10: pure red is road, green sidewalk, blue (and grey, once normalised)
  building, black car.
- tiny_segformer_ade20k.onnx: the same, 150 ADE20K classes, road = 6, sidewalk = 11,
  building = 1, car = 20.
- tiny_depth_metric.onnx: `pixel_values` f32 [1,3,32,32] -> `predicted_depth` f32 [1,32,32],
  depth = 20 + 10 * R (metres, R normalised).
- tiny_lama.onnx: `image` f32 [1,3,64,64] in [0,1] and `mask` f32 [1,1,64,64] (1 = hole) ->
  `output` f32 [1,3,64,64] in [0,255]: the image outside the hole, mid-grey inside.

- tiny_suncompass.onnx: `pixel_values` f32 [N,3,224,224] (ImageNet-normalised RGB) -> `sun`
  f32 [N,2]: (forward, left) = each crop's mean normalised R and G.

Run: python3 scripts/make_test_models.py  (needs `pip install onnx`; the outputs are committed).
"""
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OUT = Path(__file__).resolve().parent.parent / "tests" / "models"
OPSET = [helper.make_opsetid("", 13)]


def save(graph, name):
    model = helper.make_model(graph, opset_imports=OPSET, producer_name="streetlife-tests")
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, OUT / name)
    print(f"wrote {OUT / name} ({(OUT / name).stat().st_size} bytes)")


def segformer(name, classes, road, sidewalk, building, car, h=32, w=64):
    weight = np.zeros((classes, 3, 1, 1), np.float32)
    bias = np.full((classes,), -10.0, np.float32)
    for cls, row in ((road, [1, 0, 0]), (sidewalk, [0, 1, 0]), (building, [0, 0, 1]),
                     (car, [-1, -1, -1])):
        weight[cls, :, 0, 0] = row
        bias[cls] = 0.0
    graph = helper.make_graph(
        [
            helper.make_node("Conv", ["pixel_values", "W", "B"], ["per_pixel"]),
            helper.make_node("AveragePool", ["per_pixel"], ["logits"], kernel_shape=[4, 4],
                             strides=[4, 4]),
        ],
        name.removesuffix(".onnx"),
        [helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, [1, 3, h, w])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT,
                                       [1, classes, h // 4, w // 4])],
        [numpy_helper.from_array(weight, "W"), numpy_helper.from_array(bias, "B")],
    )
    save(graph, name)


def depth(name="tiny_depth_metric.onnx", n=32):
    weight = np.array([10.0, 0.0, 0.0], np.float32).reshape(1, 3, 1, 1)
    bias = np.array([20.0], np.float32)
    graph = helper.make_graph(
        [
            helper.make_node("Conv", ["pixel_values", "W", "B"], ["d"]),
            helper.make_node("Squeeze", ["d", "axis"], ["predicted_depth"]),
        ],
        "tiny_depth_metric",
        [helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, [1, 3, n, n])],
        [helper.make_tensor_value_info("predicted_depth", TensorProto.FLOAT, [1, n, n])],
        [numpy_helper.from_array(weight, "W"), numpy_helper.from_array(bias, "B"),
         numpy_helper.from_array(np.array([1], np.int64), "axis")],
    )
    save(graph, name)


def lama(name="tiny_lama.onnx", n=64):
    # output = 255 * (image * (1 - mask) + 0.5 * mask)
    graph = helper.make_graph(
        [
            helper.make_node("Sub", ["one", "mask"], ["keep"]),
            helper.make_node("Mul", ["image", "keep"], ["kept"]),
            helper.make_node("Mul", ["mask", "half"], ["grey"]),
            helper.make_node("Add", ["kept", "grey"], ["unit"]),
            helper.make_node("Mul", ["unit", "scale"], ["output"]),
        ],
        "tiny_lama",
        [
            helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, n, n]),
            helper.make_tensor_value_info("mask", TensorProto.FLOAT, [1, 1, n, n]),
        ],
        [helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, 3, n, n])],
        [numpy_helper.from_array(np.array(v, np.float32), k)
         for k, v in (("one", 1.0), ("half", 0.5), ("scale", 255.0))],
    )
    save(graph, name)


def suncompass(name="tiny_suncompass.onnx"):
    pick = np.array([[1, 0], [0, 1], [0, 0]], np.float32)
    graph = helper.make_graph(
        [
            helper.make_node("GlobalAveragePool", ["pixel_values"], ["mean"]),
            helper.make_node("Flatten", ["mean"], ["rgb"]),
            helper.make_node("MatMul", ["rgb", "pick"], ["sun"]),
        ],
        "tiny_suncompass",
        [helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, ["N", 3, 224, 224])],
        [helper.make_tensor_value_info("sun", TensorProto.FLOAT, ["N", 2])],
        [numpy_helper.from_array(pick, "pick")],
    )
    save(graph, name)


if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    segformer("tiny_segformer_cityscapes.onnx", 19, road=0, sidewalk=1, building=2, car=13)
    segformer("tiny_segformer_ade20k.onnx", 150, road=6, sidewalk=11, building=1, car=20)
    depth()
    lama()
    suncompass()
