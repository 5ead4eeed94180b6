"""Losses of the displacement network (paper §4.1, docs/learning.md).

MSE (first `mse_epochs` epochs):  L = mean_k ||d_k - d_hat_k||^2.

Robust Gaussian negative log-likelihood (afterwards), per window k, Sigma = diag(exp(2u)):
    L_k = 1/2 log det Sigma + sum_axes h(e / sigma)          (+ const, dropped)
        = sum_axes [ u + h(e / sigma) ],   e = d - d_hat,  sigma = exp(u)
    h(z) = 1/2 z^2                  if |z| < delta
           delta |z| - 1/2 delta^2   otherwise,            delta = 1.35
The paper's eq. (5) writes the case split on |e| but the quadratic branch as e^2 / (2 sigma^2);
we read it as the Huber kernel applied to the *whitened* error z = e / sigma (so h is continuous
and, for |z| < delta, L is exactly the Gaussian NLL). This is documented in docs/learning.md.

Mixture of K modes (model modes > 1, docs/learning.md §4): the MSE phase is winner-takes-all
(relaxed: the nearest mode gets weight 1 - eps, the others eps / (K - 1)), so that the modes
spread instead of all learning the conditional mean; the NLL phase is
    L_k = -log sum_m exp(log w_m - sum_axes [u_m + h(e_m / sigma_m)]),  w = softmax(mode_logit)
which for K = 1 is the robust NLL above.
"""

import torch

HUBER_DELTA = 1.35


def mse_loss(d_hat, d):
    return ((d - d_hat) ** 2).sum(dim=1).mean()


def huber(z, delta=HUBER_DELTA):
    a = z.abs()
    return torch.where(a < delta, 0.5 * z * z, delta * a - 0.5 * delta * delta)


def robust_gaussian_nll(d_hat, log_sigma, d, delta=HUBER_DELTA):
    z = (d - d_hat) * torch.exp(-log_sigma)
    return (log_sigma + huber(z, delta)).sum(dim=1).mean()


WTA_EPSILON = 0.05


def split_modes(output):
    """(d_hat [N, K, 3], log_sigma [N, K, 3], log_weight [N, K]) of a model output tuple."""
    if len(output) == 2:
        d_hat, u = output
        return d_hat[:, None, :], u[:, None, :], torch.zeros_like(d_hat[:, :1])
    d_hat, u, logit = output
    n, k = logit.shape
    return d_hat.reshape(n, k, 3), u.reshape(n, k, 3), torch.log_softmax(logit, dim=1)


def mixture_mse_loss(d_hat, d, epsilon=WTA_EPSILON):
    """Relaxed winner-takes-all MSE over modes; d_hat [N, K, 3]."""
    sq = ((d[:, None, :] - d_hat) ** 2).sum(dim=2)
    k = sq.shape[1]
    if k == 1:
        return sq[:, 0].mean()
    best = sq.argmin(dim=1, keepdim=True)
    w = torch.full_like(sq, epsilon / (k - 1)).scatter_(1, best, 1.0 - epsilon)
    return (w * sq).sum(dim=1).mean()


def mixture_robust_nll(d_hat, log_sigma, log_weight, d, delta=HUBER_DELTA):
    """Mixture of robust Gaussians; d_hat, log_sigma [N, K, 3], log_weight [N, K]."""
    z = (d[:, None, :] - d_hat) * torch.exp(-log_sigma)
    per_mode = (log_sigma + huber(z, delta)).sum(dim=2)
    return -torch.logsumexp(log_weight - per_mode, dim=1).mean()


def loss(phase, output, d, delta=HUBER_DELTA):
    """The training loss of a model output tuple: the plain losses for one mode (as always),
    the mixture losses for several."""
    if len(output) == 2:
        d_hat, u = output
        return mse_loss(d_hat, d) if phase == "mse" else robust_gaussian_nll(d_hat, u, d, delta)
    d_hat, u, log_w = split_modes(output)
    if phase == "mse":
        return mixture_mse_loss(d_hat, d)
    return mixture_robust_nll(d_hat, u, log_w, d, delta)
