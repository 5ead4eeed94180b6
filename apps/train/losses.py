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
