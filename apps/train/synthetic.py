"""Synthetic legged-like sequences from an analytic trajectory (for tests and smoke runs).

The base B follows a closed-form path: forward motion with speed v0 plus sinusoidal speed and
lateral variations, heading = direction of the horizontal velocity, a trot-like vertical bounce
at gait frequency f whose amplitude grows with v0 (so that speed is observable from the IMU, as
it is for a real gait), and small roll/pitch oscillations. The IMU sits at T_B_I (rotation and
lever arm). The IMU signals are exact derivatives of the trajectory (the lever-arm term by
central differences of the analytic rotation, error ~1e-9), plus constant biases and white noise.

Writes either a vikd sequence directory (imu.csv, groundtruth.csv of B, calibration.yaml with
imu.T_B_I, sequence.yaml; docs/formats.md) for vikd_export_windows, or the training-sequence format
directly (dataset.write_training_sequence).
"""

import os

import numpy as np

import dataset

G = 9.81


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(np.shape(a) + (3, 3))
    R[..., 0, 0] = 1
    R[..., 1, 1], R[..., 1, 2], R[..., 2, 1], R[..., 2, 2] = c, -s, s, c
    return R


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(np.shape(a) + (3, 3))
    R[..., 1, 1] = 1
    R[..., 0, 0], R[..., 0, 2], R[..., 2, 0], R[..., 2, 2] = c, s, -s, c
    return R


def matrix_to_quat(R):
    """[..., 3, 3] -> [..., 4] (x, y, z, w), w >= 0."""
    R = np.asarray(R)
    q = np.empty(R.shape[:-2] + (4,))
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    w = np.sqrt(np.maximum(0.0, 1 + tr)) / 2
    x = np.sqrt(np.maximum(0.0, 1 + R[..., 0, 0] - R[..., 1, 1] - R[..., 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1 - R[..., 0, 0] + R[..., 1, 1] - R[..., 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1 - R[..., 0, 0] - R[..., 1, 1] + R[..., 2, 2])) / 2
    x = np.copysign(x, R[..., 2, 1] - R[..., 1, 2])
    y = np.copysign(y, R[..., 0, 2] - R[..., 2, 0])
    z = np.copysign(z, R[..., 1, 0] - R[..., 0, 1])
    q[..., 0], q[..., 1], q[..., 2], q[..., 3] = x, y, z, w
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


class Trajectory:
    """Closed-form base trajectory; all quantities of B in W."""

    def __init__(self, rng):
        self.v0 = rng.uniform(0.15, 0.8)           # mean forward speed [m/s]
        self.ax, self.wx = rng.uniform(0.0, 0.5) * self.v0 / 1.0, rng.uniform(0.3, 1.0)
        self.ay, self.wy = rng.uniform(0.1, 1.0), rng.uniform(0.1, 0.4)
        self.phy = rng.uniform(0, 2 * np.pi)
        self.f = rng.uniform(1.6, 2.4)              # gait frequency [Hz]
        self.h = 0.006 + 0.03 * self.v0             # bounce amplitude [m]
        self.roll_a, self.pitch_a = rng.uniform(0.01, 0.05), rng.uniform(0.01, 0.04)
        self.psi0 = rng.uniform(-np.pi, np.pi)
        self.origin = rng.normal(0, 2.0, 3)

    # Position and its first two derivatives before the constant yaw rotation psi0.
    def _local(self, t):
        w = 2 * np.pi * self.f
        x = self.v0 * t + self.ax / self.wx * np.sin(self.wx * t)
        dx = self.v0 + self.ax * np.cos(self.wx * t)
        ddx = -self.ax * self.wx * np.sin(self.wx * t)
        y = self.ay * np.sin(self.wy * t + self.phy)
        dy = self.ay * self.wy * np.cos(self.wy * t + self.phy)
        ddy = -self.ay * self.wy ** 2 * np.sin(self.wy * t + self.phy)
        z = 0.45 + self.h * np.sin(w * t)
        dz = self.h * w * np.cos(w * t)
        ddz = -self.h * w * w * np.sin(w * t)
        return (np.stack([x, y, z], -1), np.stack([dx, dy, dz], -1), np.stack([ddx, ddy, ddz], -1))

    def position(self, t):
        p, dp, ddp = self._local(t)
        Rz = dataset.rot_z(np.full(np.shape(t), self.psi0))
        rot = lambda v: np.einsum("...ij,...j->...i", Rz, v)  # noqa: E731
        return rot(p) + self.origin, rot(dp), rot(ddp)

    def euler(self, t):
        """(roll, pitch, yaw) and their rates."""
        w = 2 * np.pi * self.f
        roll = self.roll_a * np.sin(0.5 * w * t)
        droll = self.roll_a * 0.5 * w * np.cos(0.5 * w * t)
        pitch = self.pitch_a * np.sin(w * t + 0.7)
        dpitch = self.pitch_a * w * np.cos(w * t + 0.7)
        _, dp, ddp = self._local(t)
        yaw = self.psi0 + np.arctan2(dp[..., 1], dp[..., 0])
        dyaw = (dp[..., 0] * ddp[..., 1] - dp[..., 1] * ddp[..., 0]) / \
            (dp[..., 0] ** 2 + dp[..., 1] ** 2)
        return (roll, pitch, yaw), (droll, dpitch, dyaw)

    def rotation(self, t):
        (r, p, y), _ = self.euler(t)
        return dataset.rot_z(y) @ _rot_y(p) @ _rot_x(r)

    def body_rate(self, t):
        (r, p, _), (dr, dp, dy) = self.euler(t)
        return np.stack([dr - dy * np.sin(p),
                         dp * np.cos(r) + dy * np.sin(r) * np.cos(p),
                         -dp * np.sin(r) + dy * np.cos(r) * np.cos(p)], -1)


def default_T_B_I():
    """A non-trivial extrinsic: IMU rotated 180 deg about x plus a small tilt, with a lever arm."""
    R = _rot_x(np.pi) @ _rot_y(0.05)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [0.1, -0.05, 0.08]
    return T


def simulate(seed, duration_s=12.0, rate_hz=400.0, T_B_I=None, gyro_noise=2e-4 * 20,
             accel_noise=1.2e-3 * 20, bias_scale=1.0):
    """Returns a dict with t_ns, IMU (in I) and ground truth of B and of I."""
    rng = np.random.default_rng(seed)
    traj = Trajectory(rng)
    T_B_I = default_T_B_I() if T_B_I is None else T_B_I
    R_B_I, t_B_I = T_B_I[:3, :3], T_B_I[:3, 3]
    n = int(round(duration_s * rate_hz)) + 1
    t_ns = (np.arange(n) * (1e9 / rate_hz)).round().astype(np.int64) + 1_000_000_000
    t = (t_ns - t_ns[0]) * 1e-9
    p_B, v_B, a_B = traj.position(t)
    R_W_B = traj.rotation(t)
    # Lever arm: p_I = p_B + R_W_B t_B_I; its acceleration by central differences.
    h = 1e-4
    lever = lambda tt: np.einsum("nij,j->ni", traj.rotation(tt), t_B_I)  # noqa: E731
    a_lever = (lever(t + h) - 2 * lever(t) + lever(t - h)) / (h * h)
    v_lever = (lever(t + h) - lever(t - h)) / (2 * h)
    p_I = p_B + lever(t)
    v_I = v_B + v_lever
    a_I = a_B + a_lever
    R_W_I = R_W_B @ R_B_I
    g_W = np.array([0.0, 0.0, -G])
    omega_B = traj.body_rate(t)
    omega_I = np.einsum("ij,nj->ni", R_B_I.T, omega_B)
    f_I = np.einsum("nji,nj->ni", R_W_I, a_I - g_W)
    b_g = rng.uniform(-0.01, 0.01, 3) * bias_scale
    b_a = rng.uniform(-0.1, 0.1, 3) * bias_scale
    gyro = omega_I + b_g + rng.normal(0, gyro_noise, omega_I.shape)
    accel = f_I + b_a + rng.normal(0, accel_noise, f_I.shape)
    return {"t_ns": t_ns, "gyro": gyro, "accel": accel, "omega_I": omega_I, "f_I": f_I,
            "p_B": p_B, "v_B": v_B, "q_W_B": matrix_to_quat(R_W_B), "R_W_B": R_W_B,
            "p_I": p_I, "v_I": v_I, "R_W_I": R_W_I, "q_W_I": matrix_to_quat(R_W_I),
            "b_g": np.tile(b_g, (n, 1)), "b_a": np.tile(b_a, (n, 1)), "T_B_I": T_B_I,
            "rate_hz": rate_hz, "trajectory": traj}


def write_training_format(sim, out_dir, name, tags=("synthetic",)):
    t_rel = sim["t_ns"] - sim["t_ns"][0]
    dataset.write_training_sequence(out_dir, name, tags, sim["t_ns"][0], t_rel, sim["gyro"],
                                    sim["accel"], sim["p_I"], sim["q_W_I"], sim["b_g"],
                                    sim["b_a"], source="synthetic", rate_hz=sim["rate_hz"])


def write_sequence_dir(sim, out_dir, name, tags=("synthetic",)):
    """A vikd sequence directory (docs/formats.md) with ground truth of the base."""
    os.makedirs(out_dir, exist_ok=True)
    t_ns = sim["t_ns"]
    with open(os.path.join(out_dir, "imu.csv"), "w") as f:
        f.write("#t_ns,wx,wy,wz,ax,ay,az\n")
        for k in range(len(t_ns)):
            g, a = sim["gyro"][k], sim["accel"][k]
            f.write(f"{t_ns[k]},{g[0]:.17g},{g[1]:.17g},{g[2]:.17g},"
                    f"{a[0]:.17g},{a[1]:.17g},{a[2]:.17g}\n")
    with open(os.path.join(out_dir, "groundtruth.csv"), "w") as f:
        f.write("#t_ns,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bgx,bgy,bgz,bax,bay,baz\n")
        for k in range(len(t_ns)):
            p, q, v = sim["p_B"][k], sim["q_W_B"][k], sim["v_B"][k]
            bg, ba = sim["b_g"][k], sim["b_a"][k]
            vals = [p[0], p[1], p[2], q[3], q[0], q[1], q[2], v[0], v[1], v[2],
                    bg[0], bg[1], bg[2], ba[0], ba[1], ba[2]]
            f.write(f"{t_ns[k]}," + ",".join(f"{x:.17g}" for x in vals) + "\n")
    T = sim["T_B_I"]
    numbers = ", ".join(f"{x:.17g}" for x in T.reshape(-1))
    with open(os.path.join(out_dir, "calibration.yaml"), "w") as f:
        f.write("imu:\n"
                f"  T_B_I: [{numbers}]\n"
                f"  rate_hz: {sim['rate_hz']}\n"
                "  gyroscope_noise_density: 2.0e-4\n"
                "  gyroscope_random_walk: 4.0e-6\n"
                "  accelerometer_noise_density: 1.2e-3\n"
                "  accelerometer_random_walk: 1.0e-4\n"
                "groundtruth: {frame: base}\n")
    duration = (t_ns[-1] - t_ns[0]) * 1e-9
    with open(os.path.join(out_dir, "sequence.yaml"), "w") as f:
        f.write(f"name: {name}\n"
                "description: synthetic analytic trajectory (apps/train/synthetic.py)\n"
                f"duration_s: {duration}\n"
                f"tags: [{', '.join(tags)}]\n"
                "calibration: calibration.yaml\n")
