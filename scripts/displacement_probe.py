#!/usr/bin/python3
"""How much the simulated IMU tells about the 1 s displacement, without a network: a ridge
regression on per-window features (40-bin channel means, log FFT magnitudes 1-59 Hz, channel
sigma) of the heading-frame network input, trained on OUT/export and scored on OUT/export_test
(the layout of apps/train/make_training_data.sh). Optionally scores a trained checkpoint per
scenario on the test split. docs/learning.md §12.

    /usr/bin/python3 scripts/displacement_probe.py out/train_data [out/model_w16/best.pt]
"""
import glob
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "apps", "train"))
import dataset as D  # noqa: E402


def features(x):
    B = x.shape[0]
    f = [x.reshape(B, 6, 40, 10).mean(-1).reshape(B, -1)]
    X = np.abs(np.fft.rfft(x - x.mean(-1, keepdims=True), axis=-1))[:, :, 1:60]
    f.append(np.log(X + 1e-3).reshape(B, -1))
    f.append(x.std(-1))
    return np.concatenate(f, 1)


def load(paths, stride):
    ws = D.WindowSet([D.load_sequence(p) for p in paths], stride=stride)
    xs, ds = [], []
    for i in range(0, len(ws), 512):
        x, d = ws.batch(np.arange(i, min(len(ws), i + 512)))
        xs.append(features(x.astype(np.float64)))
        ds.append(d)
    return np.concatenate(xs), np.concatenate(ds)


def main():
    root = sys.argv[1]
    train = sorted(glob.glob(os.path.join(root, "export", "*", "")))
    test = sorted(glob.glob(os.path.join(root, "export_test", "*", "")))
    Xtr, dtr = load(train, 40)
    Xte, dte = load(test, 40)
    mu, sd = Xtr.mean(0), Xtr.std(0) + 1e-9
    A = np.hstack([(Xtr - mu) / sd, np.ones((len(Xtr), 1))])
    At = np.hstack([(Xte - mu) / sd, np.ones((len(Xte), 1))])
    W = np.linalg.solve(A.T @ A + 10.0 * np.eye(A.shape[1]), A.T @ dtr)
    rmse = lambda e: np.sqrt((e ** 2).mean(0)).round(4)  # noqa: E731
    print("ridge      test rmse x/y/z", rmse(At @ W - dte))
    print("const mean test rmse x/y/z", rmse(dte - dtr.mean(0)))
    print("zero       test rmse x/y/z", rmse(dte))
    if len(sys.argv) > 2:
        import torch
        from model import ResNet1D
        torch.set_num_threads(1)
        ck = torch.load(sys.argv[2])
        m = ResNet1D(width=ck["width"])
        m.load_state_dict(ck["state_dict"])
        m.eval()
        for sc in D.SCENARIOS:
            ps = [p for p in test if os.path.basename(p.rstrip("/")).startswith(sc)]
            if not ps:
                continue
            ws = D.WindowSet([D.load_sequence(p) for p in ps], 400, 20)
            e = []
            for i in range(0, len(ws), 512):
                x, d = ws.batch(np.arange(i, min(len(ws), i + 512)))
                with torch.no_grad():
                    dh, _ = m(torch.from_numpy(x))
                e.append(dh.numpy() - d)
            print(f"{sc:9s}  network rmse x/y/z", rmse(np.concatenate(e)))


if __name__ == "__main__":
    main()
