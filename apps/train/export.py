"""ONNX export of the displacement network and its model.yaml (docs/learning.md §8).

    imu           [N, 6, samples] float32   input (dynamic batch N)
    displacement  [N, 3] float32            d_hat in the heading frame H_i [m]
    log_sigma     [N, 3] float32            u_hat [log m], unclamped (clamp range in model.yaml)
With K = model.modes > 1 (a mixture, docs/learning.md §3): displacement and log_sigma are
[N, 3K] (mode k in columns 3k..3k+2) and a third output mode_logit [N, K] gives the modes'
weights (softmax); model.yaml then says `modes: K`.

Exported in eval mode: BatchNorm uses its running statistics and torch folds it into the
preceding convolutions. Opset 11 with the native 1D operators (Conv, MaxPool,
GlobalAveragePool, Gemm): OpenCV 4.6's dnn module imports these (checked by the C++ tests).

CLI: python3 export.py --checkpoint OUT/best.pt --out data/models/displacement.onnx
     (re-exports a checkpoint written by train.py, with its recorded model.yaml fields).
"""

import argparse
import os

import torch
import yaml

from model import ResNet1D, count_parameters

OPSET = 11
FRAME = "heading (gravity-aligned, yaw of window start)"
CHANNELS = ["wx", "wy", "wz", "ax", "ay", "az"]
LOG_SIGMA_CLAMP = [-6.0, 1.0]


def model_yaml(model, samples=400, window_s=1.0, onnx_name="displacement.onnx", extra=None,
               context_s=0.0):
    """The model.yaml dict; `extra` (training record, metrics) is appended. `context_s`: IMU
    history before the window in the input (written only when > 0)."""
    rate_hz = samples / window_s
    columns = samples + int(round(context_s * rate_hz))
    k = getattr(model, "modes", 1)
    outputs = {"displacement": ["N", 3 * k], "log_sigma": ["N", 3 * k]}
    if k > 1:
        outputs["mode_logit"] = ["N", k]
    doc = {
        "format": "vikd-displacement-model",
        "version": 1,
        "onnx": onnx_name,
        "input": {"name": "imu", "shape": ["N", 6, columns], "dtype": "float32"},
        "outputs": outputs,
        "window_s": float(window_s),
        "rate_hz": float(rate_hz),
        "samples": int(samples),
        "frame": FRAME,
        "channels": list(CHANNELS),
        "units": {"gyro": "rad/s (bias compensated)",
                  "accel": "m/s^2, specific force, gravity NOT subtracted (bias compensated)",
                  "displacement": "m, in H_i = Rz(yaw(R_W_I(t_i)))",
                  "log_sigma": "log(m); covariance diag(exp(2 log_sigma))"},
        **({"context_s": float(context_s)} if context_s > 0 else {}),
        "window": ("samples at t_j - (samples-1-k)*window_s/samples, k = 0..samples-1"
                   if context_s <= 0 else
                   "samples at t_j - (columns-1-k)*window_s/samples, k = 0..columns-1, "
                   "columns = samples + context_s*rate_hz, aligned with H_i of t_i = t_j - window_s"),
        "log_sigma_clamp": list(LOG_SIGMA_CLAMP),
        "architecture": {"name": "resnet18_1d", "width": int(model.width),
                         "blocks": list(model.blocks),
                         "channels": [model.width * 2 ** k for k in range(len(model.blocks))],
                         "stem": "conv k7 s2 + BN + ReLU + maxpool k3 s2",
                         "heads": ("global average pool -> Linear(3) displacement, Linear(3) "
                                   "log_sigma") if k == 1 else
                                  (f"global average pool -> Linear({3 * k}) displacement, "
                                   f"Linear({3 * k}) log_sigma, Linear({k}) mode_logit"),
                         "parameters": int(count_parameters(model))},
        "onnx_opset": OPSET,
        **({"modes": int(k)} if k > 1 else {}),
        "torch_version": str(torch.__version__),
    }
    if extra:
        doc.update(extra)
    return doc


def export_onnx(model, onnx_path, samples=400, window_s=1.0, extra=None, yaml_path=None,
                context_s=0.0):
    """Writes `onnx_path` and model.yaml beside it (or `yaml_path`). Returns the yaml path."""
    model = model.cpu().eval()
    dummy = torch.zeros(1, 6, samples + int(round(context_s * samples / window_s)))
    os.makedirs(os.path.dirname(os.path.abspath(onnx_path)), exist_ok=True)
    names = ["displacement", "log_sigma"] + (["mode_logit"] if getattr(model, "modes", 1) > 1
                                             else [])
    with torch.no_grad():
        torch.onnx.export(model, dummy, onnx_path, input_names=["imu"], output_names=names,
                          dynamic_axes={"imu": {0: "N"}, **{n: {0: "N"} for n in names}},
                          opset_version=OPSET, do_constant_folding=True)
    if yaml_path is None:
        yaml_path = os.path.join(os.path.dirname(os.path.abspath(onnx_path)), "model.yaml")
    doc = model_yaml(model, samples, window_s, os.path.basename(onnx_path), extra, context_s)
    with open(yaml_path, "w") as f:
        f.write("# Learned displacement model for vikd (docs/learning.md). Written by "
                "apps/train/export.py.\n")
        yaml.safe_dump(doc, f, sort_keys=False, default_flow_style=None, width=100)
    return yaml_path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True, help="best.pt written by train.py")
    ap.add_argument("--out", required=True, help="output .onnx path (model.yaml beside it)")
    args = ap.parse_args(argv)
    ckpt = torch.load(args.checkpoint, map_location="cpu")
    model = ResNet1D(width=ckpt["width"], blocks=ckpt["blocks"], modes=ckpt.get("modes", 1))
    model.load_state_dict(ckpt["state_dict"])
    path = export_onnx(model, args.out, ckpt["samples"], ckpt["window_s"], ckpt.get("record"),
                       context_s=ckpt.get("context_s", 0.0))
    print(f"wrote {args.out} and {path}")


if __name__ == "__main__":
    main()
