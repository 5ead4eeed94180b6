"""Trains the learned-displacement network (docs/learning.md).

    /usr/bin/python3 apps/train/train.py --data out/train_data --out out/model \
        --epochs 40 --width 16 --threads 1

Data: training-sequence directories written by vikd_export_windows (see dataset.py). The
sequences are split BY SEQUENCE into train/val/test (stratified by the first tag, i.e. the
scenario), unless --val_data / --test_data give held-out sequences explicitly.

Loss: MSE for the first --mse_epochs epochs, then the robust Gaussian NLL with a per-axis Huber
kernel on the whitened error (losses.py). The model with the lowest validation loss is kept; the
validation loss is that of the current phase, and the best model is reset when the NLL phase
starts (an MSE-phase model has an untrained uncertainty head). Adam, lr 1e-4, constant or
(--lr_schedule cosine) annealed over --epochs.

Outputs in --out: best.pt (checkpoint), history.json (per-epoch losses and timing),
evaluation.json, displacement.onnx + model.yaml (export.py), train.log (stdout copy).
With a fixed --seed and --threads the run is reproducible.

Progress: on a terminal (--progress auto) one line on stderr is redrawn in place with the
epoch, its percent, the running loss and the ETA of the whole run; otherwise the output is
the plain log (and, unless --quiet, ten lines per epoch).

Several processes (PyTorch DistributedDataParallel, docs/scaling.md): started by torchrun,
which sets WORLD_SIZE > 1, each process trains on its shard of the windows
(DistributedSampler) with --batch windows per step, gradients averaged (an effective batch of
WORLD_SIZE x --batch); rank 0 validates, logs and writes every file.

    torchrun --standalone --nproc_per_node=4 apps/train/train.py --data ... --out ...
"""

import argparse
import copy
import datetime
import gc
import json
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import dataset  # noqa: E402
import export  # noqa: E402
import losses  # noqa: E402
import progress  # noqa: E402
from model import ResNet1D, count_parameters  # noqa: E402


def learning_rate(epoch, args):
    """Adam's learning rate for the 0-based epoch. The cosine schedule spans --epochs, so a run
    stopped early by --max_minutes ends above --lr_min: size --epochs to the budget."""
    if args.lr_schedule == "constant":
        return args.lr
    progress_fraction = epoch / max(1, args.epochs - 1)
    return args.lr_min + 0.5 * (args.lr - args.lr_min) * (1.0 + np.cos(np.pi * progress_fraction))


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", nargs="+", required=True,
                    help="training-sequence dirs, or folders holding them")
    ap.add_argument("--val_data", nargs="*", default=None,
                    help="explicit validation sequences (default: split from --data)")
    ap.add_argument("--test_data", nargs="*", default=None,
                    help="explicit held-out test sequences (default: split from --data)")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--epochs", type=int, default=100)
    ap.add_argument("--mse_epochs", type=int, default=10,
                    help="epochs of MSE before the robust NLL (paper: 10)")
    ap.add_argument("--width", type=int, default=64,
                    help="channels of the first stage (64 = ResNet-18 64/128/256/512)")
    ap.add_argument("--modes", type=int, default=1,
                    help="mixture components of the output (1: one Gaussian, the paper's head; "
                         "docs/learning.md §3 \"Modes\")")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=1e-4, help="Adam learning rate")
    ap.add_argument("--context_s", type=float, default=0.0,
                    help="IMU history before the window the network also sees (the target "
                         "stays the window's displacement); written to model.yaml as context_s")
    ap.add_argument("--min_history_s", type=float, default=0.0,
                    help="drop windows that end before window_s + this after a sequence's "
                         "start, so that runs with different --context_s hold the same windows")
    ap.add_argument("--lr_schedule", choices=("constant", "cosine"), default="constant",
                    help="constant: --lr throughout; cosine: from --lr at the first epoch down "
                         "to --lr_min at the last of --epochs (half a cosine, per epoch)")
    ap.add_argument("--lr_min", type=float, default=0.0,
                    help="final learning rate of --lr_schedule cosine")
    ap.add_argument("--threads", type=int, default=1, help="torch.set_num_threads")
    ap.add_argument("--window_s", type=float, default=1.0)
    ap.add_argument("--samples", type=int, default=400, help="samples per window (400 Hz)")
    ap.add_argument("--stride_hz", type=float, default=20.0, help="window rate")
    ap.add_argument("--val_stride_hz", type=float, default=0.0,
                    help="window rate of the per-epoch validation (0: --stride_hz); the final "
                         "val/test metrics always use --stride_hz")
    ap.add_argument("--windows_per_epoch", type=int, default=0,
                    help="random subset of training windows per epoch (0: all)")
    ap.add_argument("--backward_oversample", type=float, default=1.0,
                    help="draw training windows that walk backwards (true d_x < "
                         "--backward_threshold_m) K times more often in each epoch's random "
                         "sample (with replacement); 1 = off (uniform permutation)")
    ap.add_argument("--backward_threshold_m", type=float, default=-0.05,
                    help="d_x below which a window counts as backward for "
                         "--backward_oversample")
    ap.add_argument("--val_fraction", type=float, default=0.2)
    ap.add_argument("--test_fraction", type=float, default=0.1)
    ap.add_argument("--huber_delta", type=float, default=losses.HUBER_DELTA)
    ap.add_argument("--gyro_bias_aug", type=float, default=0.01, help="rad/s, uniform +-")
    ap.add_argument("--accel_bias_aug", type=float, default=0.1, help="m/s^2, uniform +-")
    ap.add_argument("--tilt_aug_deg", type=float, default=2.0, help="max gravity tilt")
    ap.add_argument("--yaw_aug_deg", type=float, default=10.0,
                    help="max random yaw (180 = TLIO full range; see docs/learning.md)")
    ap.add_argument("--max_minutes", type=float, default=0.0,
                    help="stop after the epoch that exceeds this wall time (0: no limit)")
    ap.add_argument("--no_export", action="store_true", help="do not write the ONNX model")
    ap.add_argument("--no_sigma_calibration", action="store_true",
                    help="do not fit the per-axis sigma_scale on the validation windows")
    ap.add_argument("--quiet", action="store_true", help="no progress lines within an epoch")
    ap.add_argument("--progress", choices=("auto", "on", "off"), default="auto",
                    help="in-place progress line with ETA on stderr; auto: when stderr is a "
                         "terminal and not --quiet")
    ap.add_argument("--device", default="cpu",
                    help="cpu or cuda (with torchrun: cuda:LOCAL_RANK per process)")
    ap.add_argument("--dist_timeout_s", type=float, default=1800.0,
                    help="with several processes: how long a rendezvous or collective may "
                         "wait for the others before the run fails")
    args = ap.parse_args(argv)
    if args.context_s < 0 or args.min_history_s < 0:
        ap.error("--context_s and --min_history_s must be >= 0")
    return args


class Distributed:
    """The processes of a torchrun launch (WORLD_SIZE, RANK, LOCAL_RANK); one process when
    WORLD_SIZE is unset or 1, and then nothing here touches torch.distributed."""

    def __init__(self, device_flag, timeout_s=1800.0):
        self.world = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = 0
        self.local_rank = int(os.environ.get("LOCAL_RANK", "0"))
        self.dist = None
        cuda = device_flag.startswith("cuda")
        if cuda:
            # Deterministic cuBLAS (torch.use_deterministic_algorithms) needs a fixed workspace.
            os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
        if cuda and self.world > 1:
            self.device = torch.device("cuda", self.local_rank)
            torch.cuda.set_device(self.device)
        else:
            self.device = torch.device(device_flag)
        if self.world > 1:
            import torch.distributed as dist
            dist.init_process_group("nccl" if cuda else "gloo",
                                    timeout=datetime.timedelta(seconds=timeout_s))
            self.dist = dist
            self.rank = dist.get_rank()

    @property
    def enabled(self):
        return self.dist is not None

    @property
    def is_main(self):
        return self.rank == 0

    def sum(self, values):
        """Element-wise sum over the processes (values as given with one process)."""
        if not self.enabled:
            return list(values)
        t = torch.tensor(values, dtype=torch.float64, device=self.device)
        self.dist.all_reduce(t)
        return t.tolist()

    def broadcast_flag(self, flag):
        """Rank 0's flag on every process (a decision all must take together)."""
        if not self.enabled:
            return flag
        t = torch.tensor([1 if flag else 0], dtype=torch.int64, device=self.device)
        self.dist.broadcast(t, 0)
        return bool(t.item())

    def close(self):
        if self.enabled:
            self.dist.destroy_process_group()


class Tee:
    """Prints a line and appends it to train.log; with a progress line, erases it first."""

    def __init__(self, path, line=None):
        self.file = open(path, "w")
        self.line = line

    def __call__(self, *args):
        line = " ".join(str(a) for a in args)
        if self.line is not None:
            self.line.clear()
        print(line, flush=True)
        self.file.write(line + "\n")
        self.file.flush()

    def close(self):
        self.file.close()


class NoLog:
    """The log of a process other than rank 0: nothing printed or written."""

    def __call__(self, *args):
        pass

    def close(self):
        pass


def predict_modes(model, windows, batch=256):
    """All modes: d_hat, log_sigma [M, K, 3] and log weights [M, K] (K = 1: zeros)."""
    model.eval()
    device = next(model.parameters()).device
    parts = [[], [], []]
    with torch.no_grad():
        for s in range(0, len(windows), batch):
            x, _ = windows.batch(np.arange(s, min(s + batch, len(windows))))
            for part, v in zip(parts, losses.split_modes(model(torch.from_numpy(x).to(device)))):
                part.append(v.cpu().numpy())
    k = getattr(model, "modes", 1)
    if not parts[0]:
        return np.zeros((0, k, 3)), np.zeros((0, k, 3)), np.zeros((0, k))
    return tuple(np.concatenate(p).astype(np.float64) for p in parts)


# Prior σ of the reference a mode is selected against: the estimator selects with its own
# prediction of the displacement, which is this close to the truth (the gate's
# displacement_gate_prediction_sigma_m, docs/estimation.md).
SELECTION_REFERENCE_SIGMA_M = 0.05


def select_modes(d_hat, u, log_w, reference, reference_sigma=SELECTION_REFERENCE_SIGMA_M):
    """Index per window of the mode most likely to have produced `reference` [M, 3]:
    argmax_k log w_k + log N(reference; d_k, diag(sigma_k^2 + reference_sigma^2)); the same
    rule as the C++ SelectDisplacementMode."""
    var = np.exp(2 * u) + reference_sigma ** 2
    score = log_w - 0.5 * np.sum(np.log(var) + (reference[:, None, :] - d_hat) ** 2 / var,
                                 axis=2)
    return np.argmax(score, axis=1)


def one_mode(d_hat, u, log_w, windows, reference=None):
    """d_hat, log_sigma [M, 3] of one mode per window: the mode selected against `reference`
    (the true displacements by default), or with reference=False the most probable one (what
    the network alone would say); the only one for a one-mode model."""
    if reference is False:
        k = np.argmax(log_w, axis=1)
    else:
        k = select_modes(d_hat, u, log_w, windows.targets() if reference is None else reference)
    rows = np.arange(len(k))
    return d_hat[rows, k], u[rows, k]


def predict(model, windows, batch=256, reference=None):
    """The network on `windows`, one mode per window (one_mode)."""
    return one_mode(*predict_modes(model, windows, batch), windows, reference)


def rmse(e):
    return np.sqrt(np.mean(e ** 2, axis=0)) if len(e) else np.full(3, np.nan)


def sigma_calibration(d, d_hat, u, clamp):
    """Per-axis scale s with P(|e| <= s*sigma) = 68.27 % on these windows (docs/learning.md §7).

    sigma = exp(clamp(u)) as at inference; the C++ side applies log(s) before its clamp, which
    is the same wherever the clamp is not active."""
    z = np.abs(d - d_hat) * np.exp(-np.clip(u, clamp[0], clamp[1]))
    return np.quantile(z, 0.6827, axis=0)


def metrics(d, d_hat, u, train_mean, delta, clamp, sigma_scale=None):
    """Displacement error statistics of one split (no augmentation)."""
    if len(d) == 0:
        return {"windows": 0}
    e = d - d_hat
    if sigma_scale is not None:
        u = u + np.log(np.asarray(sigma_scale))
    u_c = np.clip(u, clamp[0], clamp[1])
    z = e * np.exp(-u_c)
    hub = np.where(np.abs(z) < delta, 0.5 * z * z, delta * np.abs(z) - 0.5 * delta ** 2)
    axes = lambda v: {k: float(x) for k, x in zip("xyz", v)}  # noqa: E731
    norm = lambda v: float(np.sqrt(np.mean(np.sum(v ** 2, axis=1))))  # noqa: E731
    return {
        "windows": int(len(d)),
        "rmse_m": axes(rmse(e)), "rmse_norm_m": norm(e),
        "zero_motion_rmse_m": axes(rmse(d)), "zero_motion_rmse_norm_m": norm(d),
        "constant_mean_rmse_m": axes(rmse(d - train_mean)),
        "constant_mean_rmse_norm_m": norm(d - train_mean),
        "robust_nll": float(np.mean(np.sum(u_c + hub, axis=1))),
        "mse": float(np.mean(np.sum(e ** 2, axis=1))),
        "within_1sigma": axes(np.mean(np.abs(z) < 1.0, axis=0)),
        "median_sigma_m": axes(np.median(np.exp(u_c), axis=0)),
    }


def evaluate_loss(model, windows, phase, delta, batch=256):
    """Validation loss; d_hat, log_sigma of the selected mode (predict)."""
    modes = predict_modes(model, windows, batch)
    d_hat, u = one_mode(*modes, windows)
    d = torch.from_numpy(windows.targets())
    if modes[0].shape[1] == 1:  # the plain losses, as train.py always computed them
        dh, uu = torch.from_numpy(d_hat), torch.from_numpy(u)
        value = losses.mse_loss(dh, d) if phase == "mse" else \
            losses.robust_gaussian_nll(dh, uu, d, delta)
    else:
        dh, uu, lw = (torch.from_numpy(v) for v in modes)
        value = losses.mixture_mse_loss(dh, d) if phase == "mse" else \
            losses.mixture_robust_nll(dh, uu, lw, d, delta)
    return float(value), d_hat, u


def history(args):
    """(context, min_history) of the WindowSets in grid points."""
    def points(t):
        return int(round(t * args.samples / args.window_s))
    return points(args.context_s), points(args.min_history_s)


def load_all(paths, args):
    return [dataset.load_sequence(p, args.window_s, args.samples)
            for p in dataset.find_sequence_dirs(paths)]


def load_splits(args, log):
    """Train / val / test sequences (split by sequence unless given) and their windows."""
    t_start = time.time()
    sequences = load_all(args.data, args)
    val_seqs = load_all(args.val_data, args) if args.val_data else None
    test_seqs = load_all(args.test_data, args) if args.test_data else None
    if val_seqs is None or test_seqs is None:
        tr, va, te = dataset.split_by_sequence(
            sequences, 0.0 if val_seqs is not None else args.val_fraction,
            0.0 if test_seqs is not None else args.test_fraction, args.seed)
        train_seqs = [sequences[i] for i in tr]
        val_seqs = val_seqs if val_seqs is not None else [sequences[i] for i in va]
        test_seqs = test_seqs if test_seqs is not None else [sequences[i] for i in te]
    else:
        train_seqs = sequences
    if not train_seqs or not val_seqs:
        raise SystemExit("need at least one training and one validation sequence")
    stride = max(1, int(round(args.samples / args.window_s / args.stride_hz)))
    context = history(args)
    train_w = dataset.WindowSet(train_seqs, args.samples, stride, *context)
    val_w = dataset.WindowSet(val_seqs, args.samples, stride, *context)
    val_stride = stride if args.val_stride_hz <= 0 else \
        max(1, int(round(args.samples / args.window_s / args.val_stride_hz)))
    val_epoch_w = val_w if val_stride == stride else \
        dataset.WindowSet(val_seqs, args.samples, val_stride, *context)
    test_w = dataset.WindowSet(test_seqs, args.samples, stride, *context)
    log(f"data: {len(train_seqs)} train / {len(val_seqs)} val / {len(test_seqs)} test sequences,"
        f" {len(train_w)} / {len(val_w)} / {len(test_w)} windows "
        f"(load {time.time() - t_start:.1f} s)")
    if len(train_w) == 0 or len(val_w) == 0:
        raise SystemExit("no windows: sequences shorter than one window?")
    return (train_seqs, val_seqs, test_seqs), (train_w, val_w, val_epoch_w, test_w)


def backward_weights(targets, oversample, threshold_m=-0.05):
    """Sampling probabilities of the training windows for --backward_oversample: windows with
    d_x < threshold_m get `oversample` times the weight of the others. None when off (1)."""
    if oversample == 1.0:
        return None
    if oversample <= 0.0:
        raise SystemExit("--backward_oversample must be > 0")
    w = np.where(np.asarray(targets)[:, 0] < threshold_m, oversample, 1.0)
    return w / w.sum()


class EpochRunner:
    """One epoch of training: the windows of this process in batches, the optimizer steps,
    the in-place progress line. With one process the window order is rng's permutation, as it
    always was; with several, DistributedSampler's shard (same length on every process, so
    that every process takes the same number of steps)."""

    def __init__(self, args, model, opt, train_w, aug, rng, dist, line):
        self.args, self.model, self.opt, self.train_w = args, model, opt, train_w
        self.aug, self.rng, self.dist, self.line = aug, rng, dist, line
        self.per_epoch = len(train_w) if args.windows_per_epoch <= 0 else \
            min(args.windows_per_epoch, len(train_w))
        self.sampler = None
        if dist.enabled:
            self.sampler = torch.utils.data.DistributedSampler(
                range(len(train_w)), num_replicas=dist.world, rank=dist.rank, shuffle=True,
                seed=args.seed)
        self.t_first = None  # start of the first epoch, for the ETA
        self.weights = None if args.backward_oversample == 1.0 else backward_weights(
            train_w.targets(), args.backward_oversample, args.backward_threshold_m)
        if self.weights is not None and dist.enabled:
            raise SystemExit("--backward_oversample needs a single process")

    def order(self, epoch):
        if self.sampler is None:
            if self.weights is not None:
                return self.rng.choice(len(self.train_w), self.per_epoch, replace=True,
                                       p=self.weights)
            return self.rng.permutation(len(self.train_w))[:self.per_epoch]
        self.sampler.set_epoch(epoch)
        per_rank = -(-self.per_epoch // self.dist.world)
        return np.fromiter(iter(self.sampler), dtype=np.int64)[:per_rank]

    def eta(self, epoch, epoch_fraction, t_start):
        """Seconds left in the run, capped by --max_minutes."""
        left = progress.eta(time.time() - self.t_first,
                            (epoch + epoch_fraction) / self.args.epochs)
        if self.args.max_minutes > 0:
            cap = max(0.0, 60 * self.args.max_minutes - (time.time() - t_start))
            left = cap if left is None else min(left, cap)
        return left

    def run(self, epoch, phase, t_start):
        """Trains one epoch; returns (mean loss, windows, seconds) over all processes."""
        args = self.args
        self.model.train()
        t0 = time.time()
        if self.t_first is None:
            self.t_first = t0
        order = self.order(epoch)
        total, count = 0.0, 0
        n_batches = (len(order) + args.batch - 1) // args.batch
        for b in range(n_batches):
            which = order[b * args.batch:(b + 1) * args.batch]
            x, d = self.train_w.batch(which, self.aug, self.rng)
            x = torch.from_numpy(x).to(self.dist.device)
            d = torch.from_numpy(d).to(self.dist.device)
            loss = losses.loss(phase, self.model(x), d, args.huber_delta)
            self.opt.zero_grad()
            loss.backward()
            self.opt.step()
            total += float(loss) * len(which)
            count += len(which)
            rate = count * self.dist.world / max(time.time() - t0, 1e-9)
            if self.line.enabled:
                self.line.draw(progress.render_epoch_line(
                    epoch + 1, args.epochs, phase, (b + 1) / n_batches, total / count, rate,
                    self.eta(epoch, (b + 1) / n_batches, t_start)))
            elif not args.quiet and n_batches >= 20 and (b + 1) % (n_batches // 10) == 0 \
                    and self.dist.is_main:
                print(f"  epoch {epoch + 1} {100 * (b + 1) // n_batches:3d}%  loss "
                      f"{total / count:.5f}  {count / (time.time() - t0):.0f} windows/s",
                      flush=True)
        total, count = self.dist.sum([total, count])
        return total / count, int(count), time.time() - t0


def main(argv=None):
    args = parse_args(argv if argv is not None else sys.argv[1:])
    dist = Distributed(args.device, args.dist_timeout_s)
    line = progress.ProgressLine(dist.is_main and progress.resolve(
        "off" if args.quiet and args.progress == "auto" else args.progress))
    if dist.is_main:
        os.makedirs(args.out, exist_ok=True)
        log = Tee(os.path.join(args.out, "train.log"), line)
    else:
        log = NoLog()
    torch.set_num_threads(max(1, args.threads))
    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    # One process: the seed's stream, as before; several: one stream per process, for the
    # augmentation of its own shard.
    rng = np.random.default_rng(args.seed if not dist.enabled else [args.seed, dist.rank])
    t_start = time.time()

    (train_seqs, val_seqs, test_seqs), (train_w, val_w, val_epoch_w, test_w) = \
        load_splits(args, log)
    train_mean = train_w.targets().mean(axis=0)

    if args.modes < 1:
        raise SystemExit("--modes must be >= 1")
    model = ResNet1D(width=args.width, modes=args.modes).to(dist.device)
    n_params = count_parameters(model)
    log(f"model: resnet18_1d width {args.width}"
        + (f", {args.modes} modes" if args.modes > 1 else "") + f", {n_params:,d} parameters; torch "
        f"{torch.__version__}, {torch.get_num_threads()} thread(s), seed {args.seed}"
        + (f", {dist.world} processes" if dist.enabled else ""))
    trained = model
    if dist.enabled:
        # The MSE phase leaves the uncertainty head without gradients; DDP must not wait for
        # them (they stay None, as in a single process, so Adam starts them at the NLL phase).
        trained = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[dist.device.index] if dist.device.type == "cuda" else None,
            find_unused_parameters=args.mse_epochs > 0)
    opt = torch.optim.Adam(trained.parameters(), lr=args.lr)
    aug = dataset.Augmentation(args.gyro_bias_aug, args.accel_bias_aug, args.tilt_aug_deg,
                               args.yaw_aug_deg)
    epochs = EpochRunner(args, trained, opt, train_w, aug, rng, dist, line)
    per_epoch = epochs.per_epoch
    history = []
    best = {"loss": np.inf, "epoch": -1, "phase": None, "state": None}
    for epoch in range(args.epochs):
        phase = "mse" if epoch < args.mse_epochs else "nll"
        if phase != best["phase"]:
            best.update(loss=np.inf, epoch=-1, phase=phase, state=None)
        lr = learning_rate(epoch, args)
        for group in opt.param_groups:
            group["lr"] = lr
        t0 = time.time()
        train_loss, count, t_train = epochs.run(epoch, phase, t_start)
        stop = False
        if dist.is_main:
            val_loss, d_hat, u = evaluate_loss(model, val_epoch_w, phase, args.huber_delta)
            val_rmse = rmse(val_epoch_w.targets() - d_hat)
            improved = val_loss < best["loss"]
            if improved:
                best.update(loss=val_loss, epoch=epoch + 1,
                            state=copy.deepcopy(model.state_dict()))
            t_epoch = time.time() - t0
            history.append({"epoch": epoch + 1, "phase": phase, "train_loss": train_loss,
                            "val_loss": val_loss, "val_rmse_m": val_rmse.tolist(), "lr": lr,
                            "train_s": t_train, "epoch_s": t_epoch,
                            "windows_per_s": count / t_train})
            log(f"epoch {epoch + 1:3d}/{args.epochs} [{phase}] train {train_loss:.5f} "
                f"val {val_loss:.5f}{' *' if improved else '  '} val rmse xyz "
                f"{val_rmse[0]:.4f} {val_rmse[1]:.4f} {val_rmse[2]:.4f} m  "
                f"{t_epoch:.1f} s ({count / t_train:.0f} windows/s)")
            if args.max_minutes > 0 and time.time() - t_start > 60 * args.max_minutes:
                log(f"stopping: --max_minutes {args.max_minutes} reached after epoch "
                    f"{epoch + 1}")
                stop = True
            if not stop and epoch + 1 < args.epochs:
                line.draw(f"epoch {epoch + 1}/{args.epochs} done  ETA "
                          f"{progress.format_duration(epochs.eta(epoch + 1, 0.0, t_start))}",
                          force=True)
        if dist.broadcast_flag(stop):
            break
    line.clear()
    # Free the DDP wrapper (and its reducer) before the process group is destroyed: freed
    # afterwards, when main() returns, its destructor could wait forever on a gloo worker thread
    # (rank 1 hung after training in about 1 of 8 runs on a loaded machine).
    del epochs, opt, trained
    gc.collect()
    if not dist.is_main:
        dist.close()
        return None
    model = model.cpu()  # evaluation and export on the CPU, as in a single-process run

    model.load_state_dict(best["state"])
    clamp = export.LOG_SIGMA_CLAMP
    evaluation = {}
    predictions = {name: predict(model, w) for name, w in (("val", val_w), ("test", test_w))}
    sigma_scale = np.ones(3)
    if not args.no_sigma_calibration and len(val_w):
        sigma_scale = sigma_calibration(val_w.targets(), *predictions["val"], clamp)
        log("sigma calibration on validation: scale x %.3f y %.3f z %.3f" % tuple(sigma_scale))
    for name, w in (("val", val_w), ("test", test_w)):
        d_hat, u = predictions[name]
        evaluation[name] = metrics(w.targets(), d_hat, u, train_mean, args.huber_delta, clamp,
                                   sigma_scale)
        evaluation[name]["within_1sigma_uncalibrated"] = metrics(
            w.targets(), d_hat, u, train_mean, args.huber_delta, clamp).get("within_1sigma")
        if args.modes > 1 and len(w):
            # What the network alone would say: its most probable mode.
            d_top, u_top = predict(model, w, reference=False)
            evaluation[name]["most_probable_mode"] = metrics(
                w.targets(), d_top, u_top, train_mean, args.huber_delta, clamp, sigma_scale)
    duration = time.time() - t_start
    record = {
        "training": {
            "command": "apps/train/train.py " + " ".join(argv if argv is not None
                                                         else sys.argv[1:]),
            "seed": args.seed, "epochs_run": len(history), "epochs": args.epochs,
            "mse_epochs": args.mse_epochs, "modes": args.modes, "best_epoch": best["epoch"],
            "best_phase": best["phase"], "best_val_loss": float(best["loss"]),
            "optimizer": f"Adam lr {args.lr}" + (
                f", cosine to {args.lr_min} over {args.epochs} epochs"
                if args.lr_schedule == "cosine" else ""), "batch": args.batch,
            "windows_per_epoch": per_epoch, "stride_hz": args.stride_hz,
            "val_windows_per_epoch": len(val_epoch_w),
            "loss": f"MSE for {args.mse_epochs} epochs, then sum_axes(u + huber(e/sigma, "
                    f"delta={args.huber_delta}))",
            "augmentation": aug.as_dict(), "threads": torch.get_num_threads(),
            "duration_s": round(duration, 1),
            "sequences": {"train": [s.name for s in train_seqs],
                          "val": [s.name for s in val_seqs],
                          "test": [s.name for s in test_seqs]},
            "windows": {"train": len(train_w), "val": len(val_w), "test": len(test_w)},
            "train_mean_displacement_m": [float(v) for v in train_mean],
        },
        "metrics": evaluation,
        "sigma_scale": [float(v) for v in sigma_scale],
    }
    if dist.enabled:
        record["training"]["processes"] = dist.world
    if args.backward_oversample != 1.0:
        record["training"]["backward_oversample"] = args.backward_oversample
        record["training"]["backward_threshold_m"] = args.backward_threshold_m
    torch.save({"state_dict": model.state_dict(), "width": args.width, "blocks": model.blocks,
                "modes": args.modes,
                "samples": args.samples, "window_s": args.window_s, "record": record,
                "context_s": args.context_s},
               os.path.join(args.out, "best.pt"))
    with open(os.path.join(args.out, "history.json"), "w") as f:
        json.dump(history, f, indent=1)
    with open(os.path.join(args.out, "evaluation.json"), "w") as f:
        json.dump(record, f, indent=1)
    for name in ("val", "test"):
        m = evaluation[name]
        if m["windows"]:
            r, z, c = m["rmse_m"], m["zero_motion_rmse_m"], m["constant_mean_rmse_m"]
            log(f"{name}: {m['windows']} windows, rmse xyz {r['x']:.4f} {r['y']:.4f} {r['z']:.4f}"
                f" m (zero-motion {z['x']:.4f} {z['y']:.4f} {z['z']:.4f}, constant-mean "
                f"{c['x']:.4f} {c['y']:.4f} {c['z']:.4f}); within 1 sigma "
                f"{m['within_1sigma']['x']:.2f} {m['within_1sigma']['y']:.2f} "
                f"{m['within_1sigma']['z']:.2f}")
    if not args.no_export:
        onnx_path = os.path.join(args.out, "displacement.onnx")
        yaml_path = export.export_onnx(model, onnx_path, args.samples, args.window_s, record,
                                       context_s=args.context_s)
        log(f"exported {onnx_path} and {yaml_path}")
    log(f"best epoch {best['epoch']} ({best['phase']}), total {duration:.1f} s")
    log.close()
    dist.close()
    return {"history": history, "evaluation": evaluation, "best_epoch": best["epoch"]}


if __name__ == "__main__":
    main()
