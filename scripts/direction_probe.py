#!/usr/bin/python3
"""Is the walking direction in the simulated IMU, and does a longer window make it clearer?

Speed-matched probe: windows walking backwards (-0.45 < d_x/T < -0.15 m/s) against windows
walking forwards at the same speed (0.15 < d_x/T < 0.45 m/s), straight (|d_y|/T < 0.1 m/s),
T the window length. Features: the phase of each channel at the vertical bob frequency
(2-5 Hz) relative to the vertical acceleration, and the amplitudes (the braking/propulsion
signature of the gait is the only direction-dependent term of the simulated motion). Scored by
the AUC of one feature, sin(phase(a_x) - phase(a_z)), and of a logistic regression trained on
the training split and tested on the validation and test sequences. Splits as train.py's
(`--val_fraction 0.2 --seed 1`) plus OUT/export_test. docs/learning.md §13.

    /usr/bin/python3 scripts/direction_probe.py out/train_data [--window_s 1 2 3]
"""
import argparse
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "apps", "train"))
import dataset as D  # noqa: E402

RATE_HZ = 400.0
FREQS = np.arange(2.0, 5.01, 0.05)


def phase_features(x):
    """x [B, 6, N] (wx wy wz ax ay az) -> [B, 17]: real and imaginary parts of the first five
    channels at the bob frequency relative to a_z's phase, the six amplitudes, the frequency."""
    n = x.shape[2]
    t = np.arange(n) / RATE_HZ
    basis = np.exp(-2j * np.pi * FREQS[:, None] * t[None, :]) * np.hanning(n)[None, :]
    c = np.einsum("fn,bcn->bcf", basis, x - x.mean(2, keepdims=True))
    k = np.argmax(np.abs(c[:, 5]), axis=1)
    cp = c[np.arange(x.shape[0]), :, k]
    z = cp[:, 5] / (np.abs(cp[:, 5]) + 1e-9)
    rel = cp[:, :5] * np.conj(z)[:, None]
    return np.concatenate([rel.real, rel.imag, np.abs(cp), FREQS[k][:, None]], 1)


def auc(score, y):
    r = np.empty(len(score))
    r[np.argsort(score)] = np.arange(1, len(score) + 1)
    n1 = y.sum()
    return (r[y == 1].sum() - n1 * (n1 + 1) / 2) / (n1 * (len(y) - n1))


def logistic(x_train, y_train, epochs=300, l2=1e-3):
    torch.manual_seed(0)
    mu, sd = x_train.mean(0), x_train.std(0) + 1e-9
    x = torch.tensor((x_train - mu) / sd, dtype=torch.float32)
    y = torch.tensor(y_train, dtype=torch.float32)
    net = torch.nn.Linear(x.shape[1], 1)
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    pos_weight = torch.tensor((1 - y_train.mean()) / y_train.mean(), dtype=torch.float32)
    loss_f = torch.nn.BCEWithLogitsLoss(pos_weight=pos_weight)
    for _ in range(epochs):
        opt.zero_grad()
        loss = loss_f(net(x).squeeze(1), y) + l2 * (net.weight ** 2).sum()
        loss.backward()
        opt.step()
    def predict(xs):
        with torch.no_grad():
            return net(torch.tensor((xs - mu) / sd, dtype=torch.float32)).squeeze(1).numpy()
    return predict


def speed_matched(seqs, window_s, stride):
    ws = D.WindowSet(seqs, int(round(window_s * RATE_HZ)), stride)
    feats, disp = [], []
    for i in range(0, len(ws), 1024):
        x, d = ws.batch(np.arange(i, min(len(ws), i + 1024)))
        feats.append(phase_features(x.astype(np.float64)))
        disp.append(d)
    f, v = np.concatenate(feats), np.concatenate(disp) / window_s
    straight = np.abs(v[:, 1]) < 0.1
    back = (v[:, 0] < -0.15) & (v[:, 0] > -0.45) & straight
    fwd = (v[:, 0] > 0.15) & (v[:, 0] < 0.45) & straight
    m = back | fwd
    return f[m], back[m].astype(np.float64)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("data", help="directory with export/ and export_test/")
    ap.add_argument("--window_s", type=float, nargs="+", default=[1.0, 2.0, 3.0])
    ap.add_argument("--stride", type=int, default=40, help="samples between windows")
    a = ap.parse_args()
    torch.set_num_threads(1)
    seqs = [D.load_sequence(p) for p in D.find_sequence_dirs([os.path.join(a.data, "export")])]
    test = [D.load_sequence(p) for p in D.find_sequence_dirs([os.path.join(a.data, "export_test")])]
    tr, va, _ = D.split_by_sequence(seqs, 0.2, 0.0, 1)
    splits = {"train": [seqs[i] for i in tr], "held-out": [seqs[i] for i in va] + test}
    print("| window [s] | held-out backward / forward | AUC sin(phase a_x - a_z) | "
          "AUC logistic (train) | AUC logistic (held-out) |")
    print("|---|---|---|---|---|")
    for w in a.window_s:
        res = {k: speed_matched(s, w, a.stride) for k, s in splits.items()}
        predict = logistic(*res["train"])
        f, y = res["held-out"]
        single = f[:, 8] / (f[:, 13] + 1e-9)  # imag(a_x relative to a_z) / |a_x|
        print(f"| {w:g} | {int(y.sum())} / {int((1 - y).sum())} | {auc(single, y):.3f} | "
              f"{auc(predict(res['train'][0]), res['train'][1]):.3f} | {auc(predict(f), y):.3f} |",
              flush=True)


if __name__ == "__main__":
    main()
