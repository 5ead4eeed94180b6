"""Training windows for the displacement network (docs/learning.md).

Input data: one directory per sequence in the *training-sequence* format written by
`vikd_export_windows` (or by synthetic.py):

    meta.yaml     format: vikd-training-sequence, name, tags, t0_ns, columns, ...
    samples.npy   float64 [M, 20], one row per IMU sample:
                  t_rel_ns, wx, wy, wz, ax, ay, az,            raw IMU in I (rad/s, m/s^2)
                  px, py, pz, qx, qy, qz, qw,                  ground-truth p_W_I, q_W_I
                  bgx, bgy, bgz, bax, bay, baz                 ground-truth biases

Each sequence is resampled onto a uniform grid t = m * dt, dt = window_s / samples (2.5 ms),
starting at its first IMU sample: linear interpolation of the IMU, biases and position, slerp of
the orientation -- the same interpolation the C++ ImuWindowBuffer uses, so that at a 400 Hz IMU
the grid *is* the IMU samples. A window ends at a grid point t_j (20 Hz stride), starts at
t_i = t_j - window_s, and holds the `samples` grid points after t_i up to t_j:

    x[:, k] = [H_i^T R_W_I(t_k)(w_k - b_g), H_i^T R_W_I(t_k)(a_k - b_a)],  H_i = Rz(yaw(R_W_I(t_i)))
    d       = H_i^T (p_W_I(t_j) - p_W_I(t_i))

Augmentation (training only), per window:
  * biases: the true biases are removed and random constant biases re-injected,
    b ~ U(-gyro_bias, gyro_bias) (rad/s), U(-accel_bias, accel_bias) (m/s^2) per axis;
  * gravity tilt: all orientations of the window are pre-multiplied by R_delta = Exp(theta a),
    a a random horizontal axis, theta ~ U(0, tilt) -- the estimator's roll/pitch error. The
    heading H_i is taken from the perturbed R_W_I(t_i), for the input and for the target
    (the factor uses the estimator's heading too);
  * yaw: input and target are rotated about z by alpha ~ U(-yaw, yaw).
"""

import os

import numpy as np
import yaml

COLUMNS = ["t_rel_ns", "wx", "wy", "wz", "ax", "ay", "az", "px", "py", "pz",
           "qx", "qy", "qz", "qw", "bgx", "bgy", "bgz", "bax", "bay", "baz"]
FORMAT = "vikd-training-sequence"
# Tags that name a terrain scenario (vikd_simulate --scenario); used to stratify the split.
SCENARIOS = ("flat", "slippery", "soft", "obstacle", "mine")


# ---------------------------------------------------------------------------------------------
# Rotation helpers (quaternions in Eigen's stored order x, y, z, w).

def quat_to_matrix(q):
    """[..., 4] (x, y, z, w), normalised first -> [..., 3, 3]."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def slerp(q0, q1, alpha):
    """Shortest-path slerp of [..., 4] quaternions, alpha [...]; as Eigen's Quaternion::slerp."""
    d = np.sum(q0 * q1, axis=-1)
    abs_d = np.abs(d)
    theta = np.arccos(np.clip(abs_d, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = abs_d >= 1.0 - 1e-12
    safe = np.where(near, 1.0, sin_theta)
    s0 = np.where(near, 1.0 - alpha, np.sin((1.0 - alpha) * theta) / safe)
    s1 = np.where(near, alpha, np.sin(alpha * theta) / safe)
    s1 = np.where(d < 0, -s1, s1)
    return s0[..., None] * q0 + s1[..., None] * q1


def rot_z(angle):
    """[...] -> [..., 3, 3]."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(np.shape(angle) + (3, 3))
    R[..., 0, 0] = c
    R[..., 0, 1] = -s
    R[..., 1, 0] = s
    R[..., 1, 1] = c
    R[..., 2, 2] = 1.0
    return R


def exp_so3(phi):
    """Rodrigues, [..., 3] -> [..., 3, 3]."""
    theta = np.linalg.norm(phi, axis=-1)
    small = theta < 1e-12
    safe = np.where(small, 1.0, theta)
    k = phi / safe[..., None]
    K = np.zeros(phi.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    s = np.where(small, 0.0, np.sin(theta))[..., None, None]
    c = np.where(small, 0.0, 1.0 - np.cos(theta))[..., None, None]
    return np.eye(3) + s * K + c * (K @ K)


def yaw_of(R):
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


# ---------------------------------------------------------------------------------------------
# Sequences.

class SequenceData:
    """One sequence resampled onto the uniform grid; biases already removed from the IMU."""

    def __init__(self, name, tags, gyro, accel, R, p, valid, source=""):
        self.name = name
        self.tags = list(tags)
        self.gyro = gyro      # [M, 3] float64, w - b_g (true) in I
        self.accel = accel    # [M, 3] float64, a - b_a (true) in I
        self.R = R            # [M, 3, 3] R_W_I
        self.p = p            # [M, 3] p_W_I
        self.valid = valid    # [M] bool: the interval ending at grid point m has no long gap
        self.source = source

    @property
    def length(self):
        return self.gyro.shape[0]

    @property
    def tag(self):
        """The stratification key: the first tag naming a scenario, else the first tag."""
        for t in self.tags:
            if t in SCENARIOS:
                return t
        return self.tags[0] if self.tags else "untagged"


def is_sequence_dir(path):
    return os.path.isfile(os.path.join(path, "meta.yaml")) and \
        os.path.isfile(os.path.join(path, "samples.npy"))


def find_sequence_dirs(paths):
    """Each path is a training-sequence directory or a folder holding such directories."""
    found = []
    for path in paths:
        if is_sequence_dir(path):
            found.append(path)
            continue
        if not os.path.isdir(path):
            raise FileNotFoundError(f"{path}: not a directory")
        children = sorted(os.path.join(path, c) for c in os.listdir(path))
        seqs = [c for c in children if is_sequence_dir(c)]
        if not seqs:
            raise FileNotFoundError(
                f"{path}: no training sequences (meta.yaml + samples.npy) in it or below it")
        found.extend(seqs)
    return found


def write_training_sequence(out_dir, name, tags, t0_ns, t_rel_ns, gyro, accel, p_W_I, q_W_I,
                            b_g, b_a, source="", rate_hz=400.0):
    """Writes the format vikd_export_windows writes (used by synthetic.py and the tests)."""
    os.makedirs(out_dir, exist_ok=True)
    samples = np.concatenate([np.asarray(t_rel_ns, np.float64)[:, None], gyro, accel, p_W_I,
                              q_W_I, b_g, b_a], axis=1).astype(np.float64)
    np.save(os.path.join(out_dir, "samples.npy"), samples)
    meta = {"format": FORMAT, "version": 1, "name": name, "tags": list(tags),
            "source": source, "t0_ns": int(t0_ns), "imu_rate_hz": float(rate_hz),
            "samples": int(samples.shape[0]), "has_biases": True, "columns": COLUMNS}
    with open(os.path.join(out_dir, "meta.yaml"), "w") as f:
        yaml.safe_dump(meta, f, sort_keys=False)


def load_sequence(path, window_s=1.0, samples=400, max_gap_s=0.025):
    with open(os.path.join(path, "meta.yaml")) as f:
        meta = yaml.safe_load(f)
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}/meta.yaml: format is {meta.get('format')!r}, expected {FORMAT}")
    if list(meta.get("columns", [])) != COLUMNS:
        raise ValueError(f"{path}/meta.yaml: unexpected columns {meta.get('columns')}")
    data = np.load(os.path.join(path, "samples.npy"))
    if data.ndim != 2 or data.shape[1] != len(COLUMNS) or data.shape[0] < 2:
        raise ValueError(f"{path}/samples.npy: expected [M>=2, {len(COLUMNS)}], got {data.shape}")
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{path}/samples.npy: non-finite values")
    t = data[:, 0]
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"{path}/samples.npy: timestamps not strictly increasing")

    window_ns = int(round(window_s * 1e9))
    dt_ns = window_ns / samples
    t_rel = t - t[0]
    m = np.arange(int(np.floor(t_rel[-1] / dt_ns)) + 1)
    grid = m * dt_ns
    # Bracketing IMU samples of each grid point (a grid point on a sample uses that sample).
    hi = np.searchsorted(t_rel, grid, side="right")
    lo = np.clip(hi - 1, 0, len(t_rel) - 1)
    hi = np.clip(hi, 0, len(t_rel) - 1)
    span = t_rel[hi] - t_rel[lo]
    alpha = np.where(span > 0, (grid - t_rel[lo]) / np.where(span > 0, span, 1.0), 0.0)

    def lerp(cols):
        v = data[:, cols]
        return (1.0 - alpha)[:, None] * v[lo] + alpha[:, None] * v[hi]

    gyro = lerp(slice(1, 4)) - lerp(slice(14, 17))
    accel = lerp(slice(4, 7)) - lerp(slice(17, 20))
    p = lerp(slice(7, 10))
    q = data[:, 10:14] / np.linalg.norm(data[:, 10:14], axis=1, keepdims=True)
    R = quat_to_matrix(slerp(q[lo], q[hi], alpha))
    # gap_ok[s]: the interval between IMU samples s-1 and s is not longer than max_gap_s.
    gap_ok = np.diff(t_rel, prepend=t_rel[0]) <= max_gap_s * 1e9
    # Grid point m is usable if the IMU interval it falls into (lo, hi] has no long gap.
    valid = gap_ok[hi]
    return SequenceData(meta.get("name", os.path.basename(path)), meta.get("tags") or [],
                        gyro, accel, R, p, valid, source=path)


def split_by_sequence(sequences, val_fraction, test_fraction, seed):
    """Splits sequence indices into train/val/test, stratified by scenario (SequenceData.tag).

    Within each tag the sequences are shuffled with `seed`; round(n * fraction) of them (at
    least one when the tag has >= 3 sequences and the fraction is > 0) go to test, then val.
    """
    rng = np.random.default_rng(seed)
    by_tag = {}
    for i, s in enumerate(sequences):
        by_tag.setdefault(s.tag, []).append(i)
    train, val, test = [], [], []
    for tag in sorted(by_tag):
        idx = sorted(by_tag[tag], key=lambda i: sequences[i].name)
        idx = [idx[k] for k in rng.permutation(len(idx))]
        n = len(idx)

        def count(fraction):
            c = int(round(n * fraction))
            if fraction > 0 and c == 0 and n >= 3:
                c = 1
            return c
        n_test, n_val = count(test_fraction), count(val_fraction)
        if n_test + n_val >= n:
            n_test, n_val = min(n_test, max(n - 1, 0)), max(0, min(n_val, n - 1 - n_test))
        test += idx[:n_test]
        val += idx[n_test:n_test + n_val]
        train += idx[n_test + n_val:]
    return sorted(train), sorted(val), sorted(test)


# ---------------------------------------------------------------------------------------------
# Windows.

class Augmentation:
    def __init__(self, gyro_bias=0.01, accel_bias=0.1, tilt_deg=2.0, yaw_deg=10.0):
        self.gyro_bias = gyro_bias  # rad/s, half-width of the uniform range
        self.accel_bias = accel_bias  # m/s^2
        self.tilt = np.deg2rad(tilt_deg)
        self.yaw = np.deg2rad(yaw_deg)

    def as_dict(self):
        return {"gyro_bias_rad_s": self.gyro_bias, "accel_bias_m_s2": self.accel_bias,
                "tilt_deg": float(np.rad2deg(self.tilt)), "yaw_deg": float(np.rad2deg(self.yaw))}


class WindowSet:
    """All windows of a list of sequences at a fixed stride, assembled in batches."""

    def __init__(self, sequences, samples=400, stride=20, context=0, min_history=0):
        """context: grid points of input before t_i (the network sees [t_i - context, t_j], the
        target stays p_j - p_i in H_i); min_history: no window ends before samples + min_history
        grid points, so sets with different contexts can hold the same windows."""
        self.samples = samples
        self.context = context
        self.names = [s.name for s in sequences]
        self.gyro = np.concatenate([s.gyro for s in sequences]) if sequences else np.zeros((0, 3))
        self.accel = np.concatenate([s.accel for s in sequences]) if sequences else \
            np.zeros((0, 3))
        self.R = np.concatenate([s.R for s in sequences]) if sequences else np.zeros((0, 3, 3))
        self.p = np.concatenate([s.p for s in sequences]) if sequences else np.zeros((0, 3))
        ends = []
        offset = 0
        for s in sequences:
            bad = np.concatenate([[0], np.cumsum(~s.valid)])
            n_in = samples + context
            e = np.arange(samples + max(context, min_history), s.length, stride)
            # All grid intervals of the input must be gap free: points e - n_in + 1 .. e.
            ok = (bad[e + 1] - bad[e - n_in + 1]) == 0
            ends.append(e[ok] + offset)
            offset += s.length
        self.ends = np.concatenate(ends).astype(np.int64) if ends else np.zeros(0, np.int64)

    def __len__(self):
        return len(self.ends)

    def batch(self, which, augmentation=None, rng=None):
        """Windows `which` (indices into this set) -> (x [B, 6, N] float32, d [B, 3] float32),
        N = samples + context."""
        ends = self.ends[np.asarray(which)]
        B, N = len(ends), self.samples + self.context
        k = ends[:, None] - (N - 1) + np.arange(N)[None, :]
        starts = ends - self.samples
        R_k = self.R[k]                      # [B, N, 3, 3]
        R_i = self.R[starts]                 # [B, 3, 3]
        gyro = self.gyro[k]
        accel = self.accel[k]
        M = np.broadcast_to(np.eye(3), (B, 3, 3)).copy()
        yaw_aug = None
        if augmentation is not None:
            gyro = gyro + rng.uniform(-augmentation.gyro_bias, augmentation.gyro_bias, (B, 1, 3))
            accel = accel + rng.uniform(-augmentation.accel_bias, augmentation.accel_bias,
                                        (B, 1, 3))
            if augmentation.tilt > 0:
                phi = rng.uniform(0, 2 * np.pi, B)
                axis = np.stack([np.cos(phi), np.sin(phi), np.zeros(B)], axis=1)
                theta = rng.uniform(0, augmentation.tilt, B)
                M = exp_so3(axis * theta[:, None])
            if augmentation.yaw > 0:
                yaw_aug = rng.uniform(-augmentation.yaw, augmentation.yaw, B)
        R_i_used = M @ R_i
        M = rot_z(-yaw_of(R_i_used)) @ M     # H_i^T R_delta
        dp = self.p[ends] - self.p[starts]
        d = np.einsum("bij,bj->bi", rot_z(-yaw_of(R_i_used)), dp)
        if yaw_aug is not None:
            Rz = rot_z(yaw_aug)
            M = Rz @ M
            d = np.einsum("bij,bj->bi", Rz, d)
        w_world = np.einsum("bnij,bnj->bni", R_k, gyro)
        a_world = np.einsum("bnij,bnj->bni", R_k, accel)
        x = np.concatenate([np.einsum("bij,bnj->bin", M, w_world),
                            np.einsum("bij,bnj->bin", M, a_world)], axis=1)
        return x.astype(np.float32), d.astype(np.float32)

    def targets(self):
        """Un-augmented targets of all windows [W, 3] (float64)."""
        starts = self.ends - self.samples
        dp = self.p[self.ends] - self.p[starts]
        return np.einsum("bij,bj->bi", rot_z(-yaw_of(self.R[starts])), dp)
