"""Writes the C++ test fixtures of test/learning/fixtures (random-weight models).

    /usr/bin/python3 apps/train/make_fixture.py --out test/learning/fixtures

tiny.onnx + tiny.yaml        width-4 ResNet1D, random weights and BatchNorm statistics (so the
                             BN folding of the export is exercised), seed 1234
inputs.bin                   float32 [3, 6, 400] fixed inputs (gyro ~ N(0, 0.5), accel with 9.81
                             on z), little endian, C order
expected_displacement.bin    float32 [3, 3] PyTorch outputs of tiny on inputs.bin
expected_log_sigma.bin       float32 [3, 3]
wrong_input.onnx + .yaml     same network exported with input [N, 6, 200] (yaml says 400)
wrong_output.onnx + .yaml    displacement output [N, 2]
wrong_name.onnx + .yaml      input named 'x' instead of 'imu'
tiny_modes.onnx + .yaml      width-4, two modes (a mixture, docs/learning.md §3), seed 4321
expected_modes_*.bin,        float32 [3, 6], [3, 6] and [3, 2]: its PyTorch outputs on inputs.bin
  expected_mode_logit.bin

The C++ test (test/learning/displacement_network_test.cc) requires OpenCV to reproduce the
PyTorch outputs to 1e-4.
"""

import argparse
import os
import sys

import numpy as np
import torch
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import export  # noqa: E402
from model import ResNet1D  # noqa: E402

WIDTH = 4


def random_model(seed, width=WIDTH, modes=1):
    torch.manual_seed(seed)
    model = ResNet1D(width=width, modes=modes)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, nn.BatchNorm1d):
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.2, 0.2)
                m.running_mean.uniform_(-0.5, 0.5)
                m.running_var.uniform_(0.5, 2.0)
            elif isinstance(m, nn.Linear):
                m.weight.normal_(0, 0.3)
                m.bias.uniform_(-0.5, 0.5)
    return model.eval()


def fixed_inputs(seed, n=3, samples=400):
    rng = np.random.default_rng(seed)
    x = np.empty((n, 6, samples), np.float32)
    x[:, 0:3] = rng.normal(0, 0.5, (n, 3, samples))
    x[:, 3:6] = rng.normal(0, 1.0, (n, 3, samples))
    x[:, 5] += 9.81
    return x


class DropAxis(nn.Module):
    """Wrong output shape: displacement [N, 2]."""

    def __init__(self, inner):
        super().__init__()
        self.inner = inner
        self.width, self.blocks, self.modes = inner.width, inner.blocks, inner.modes

    def forward(self, imu):
        d, u = self.inner(imu)
        return d[:, :2], u


def export_raw(model, path, samples, input_name="imu"):
    names = ["displacement", "log_sigma"] + (["mode_logit"] if model.modes > 1 else [])
    with torch.no_grad():
        torch.onnx.export(model, torch.zeros(1, 6, samples), path, input_names=[input_name],
                          output_names=names,
                          dynamic_axes={input_name: {0: "N"}, **{n: {0: "N"} for n in names}},
                          opset_version=export.OPSET, do_constant_folding=True)


def write_yaml(model, path, onnx_name):
    import yaml
    doc = export.model_yaml(model, 400, 1.0, onnx_name,
                            {"training": {"note": "random weights, test fixture "
                                                  "(apps/train/make_fixture.py)"}})
    with open(path, "w") as f:
        yaml.safe_dump(doc, f, sort_keys=False, default_flow_style=None, width=100)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    torch.set_num_threads(1)
    out = lambda name: os.path.join(args.out, name)  # noqa: E731

    model = random_model(1234)
    x = fixed_inputs(99)
    with torch.no_grad():
        d, u = model(torch.from_numpy(x))
    export_raw(model, out("tiny.onnx"), 400)
    write_yaml(model, out("tiny.yaml"), "tiny.onnx")
    x.astype("<f4").tofile(out("inputs.bin"))
    d.numpy().astype("<f4").tofile(out("expected_displacement.bin"))
    u.numpy().astype("<f4").tofile(out("expected_log_sigma.bin"))

    export_raw(model, out("wrong_input.onnx"), 200)
    write_yaml(model, out("wrong_input.yaml"), "wrong_input.onnx")
    export_raw(DropAxis(model).eval(), out("wrong_output.onnx"), 400)
    write_yaml(model, out("wrong_output.yaml"), "wrong_output.onnx")
    export_raw(model, out("wrong_name.onnx"), 400, input_name="x")
    write_yaml(model, out("wrong_name.yaml"), "wrong_name.onnx")

    # A two-mode mixture (docs/learning.md §3 "Modes"), with its reference outputs.
    mixture = random_model(4321, modes=2)
    with torch.no_grad():
        dm, um, lm = mixture(torch.from_numpy(x))
    export_raw(mixture, out("tiny_modes.onnx"), 400)
    write_yaml(mixture, out("tiny_modes.yaml"), "tiny_modes.onnx")
    dm.numpy().astype("<f4").tofile(out("expected_modes_displacement.bin"))
    um.numpy().astype("<f4").tofile(out("expected_modes_log_sigma.bin"))
    lm.numpy().astype("<f4").tofile(out("expected_mode_logit.bin"))
    print(f"wrote fixtures to {args.out}; displacement[0] = {d[0].tolist()}")


if __name__ == "__main__":
    main()
