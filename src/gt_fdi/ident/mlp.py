"""One-hidden-layer MLP of the NNARX predictor (the paper's Fig. 4) and its Jacobian.

``yhat_n = w2 . tanh(W1 phi_n + b1) + b2``: tanh hidden layer, linear output, float64,
in normalised units. The flat parameter vector (used by Levenberg-Marquardt) is, in this
order, ``W1`` row-major (h*p), ``b1`` (h), ``w2`` (h), ``b2`` (1) -- the registration order
of the torch parameters, so ``parameters_to_vector`` agrees with :func:`unflatten`.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

__all__ = ["MLP", "n_params", "unflatten", "mlp_forward_jacobian", "nguyen_widrow_init"]

#: Nguyen-Widrow places each neuron's active region over this many standard deviations
#: either side of the (normalised, zero-mean) inputs.
NW_INPUT_SPAN = 2.0


def n_params(n_in: int, n_hidden: int) -> int:
    """Number of parameters of an ``n_in``-``n_hidden``-1 MLP."""
    return n_hidden * (n_in + 2) + 1


def unflatten(
    theta: torch.Tensor, n_in: int, n_hidden: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Split a flat vector into ``(W1 (h, p), b1 (h,), w2 (h,), b2 (1,))`` views."""
    h, p = n_hidden, n_in
    if theta.shape != (n_params(p, h),):
        raise ValueError(f"theta has shape {tuple(theta.shape)}, expected ({n_params(p, h)},)")
    i = h * p
    return theta[:i].view(h, p), theta[i : i + h], theta[i + h : i + 2 * h], theta[i + 2 * h :]


class MLP(nn.Module):
    """``n_in``-``n_hidden``-1 perceptron, tanh hidden layer, linear output, float64."""

    def __init__(self, n_in: int, n_hidden: int) -> None:
        super().__init__()
        if n_in < 1 or n_hidden < 1:
            raise ValueError(f"need n_in >= 1 and n_hidden >= 1, got {n_in}, {n_hidden}")
        self.n_in = n_in
        self.n_hidden = n_hidden
        self.hidden = nn.Linear(n_in, n_hidden, dtype=torch.float64)
        self.out = nn.Linear(n_hidden, 1, dtype=torch.float64)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(N, n_in) -> (N,)``."""
        return self.out(torch.tanh(self.hidden(x))).squeeze(-1)

    def get_flat(self) -> torch.Tensor:
        """Copy of all parameters as one vector (see module docstring for the order)."""
        return nn.utils.parameters_to_vector(self.parameters()).detach().clone()

    @torch.no_grad()
    def set_flat(self, theta: torch.Tensor) -> None:
        """Copy ``theta`` into the parameters (no aliasing: ``theta`` is never modified)."""
        if theta.shape != (n_params(self.n_in, self.n_hidden),):
            raise ValueError(f"theta has shape {tuple(theta.shape)}")
        i = 0
        for prm in self.parameters():
            prm.copy_(theta[i : i + prm.numel()].view_as(prm))
            i += prm.numel()

    def numpy_params(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``(W1, b1, w2, b2)`` as numpy float64 copies."""
        W1, b1, w2, b2 = unflatten(self.get_flat(), self.n_in, self.n_hidden)
        return W1.numpy().copy(), b1.numpy().copy(), w2.numpy().copy(), float(b2[0])


def mlp_forward_jacobian(
    theta: torch.Tensor, X: torch.Tensor, n_hidden: int, *, jacobian: bool = True
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Network output and its closed-form Jacobian with respect to the flat parameters.

    With ``a = tanh(W1 x + b1)`` and ``g = w2 * (1 - a**2)``::

        d yhat / d W1[i, j] = g_i x_j,   d yhat / d b1[i] = g_i,
        d yhat / d w2[i]    = a_i,       d yhat / d b2    = 1.

    Returns ``(yhat (N,), J (N, P))`` (``J`` is ``None`` when ``jacobian=False``).
    """
    N, p = X.shape
    W1, b1, w2, b2 = unflatten(theta, p, n_hidden)
    A = torch.tanh(torch.addmm(b1, X, W1.T))
    yhat = torch.mv(A, w2) + b2
    if not jacobian:
        return yhat, None
    G = (1.0 - A * A) * w2
    J = torch.empty((N, n_params(p, n_hidden)), dtype=X.dtype)
    hp = n_hidden * p
    torch.mul(G[:, :, None], X[:, None, :], out=J[:, :hp].view(N, n_hidden, p))
    J[:, hp : hp + n_hidden] = G
    J[:, hp + n_hidden : hp + 2 * n_hidden] = A
    J[:, -1] = 1.0
    return yhat, J


def nguyen_widrow_init(
    n_in: int, n_hidden: int, generator: torch.Generator
) -> torch.Tensor:
    """Deterministic Nguyen-Widrow initialisation, returned as a flat parameter vector.

    Hidden weight rows get random directions with norm ``0.7 * h**(1/p) / NW_INPUT_SPAN``
    and biases uniform in ``+-0.7 * h**(1/p)``, so the hidden units' active regions tile the
    normalised input range ``+-NW_INPUT_SPAN``. Output weights are uniform in
    ``+-1/sqrt(h)``, output bias 0.
    """
    h, p = n_hidden, n_in
    beta = 0.7 * h ** (1.0 / p)
    W1 = torch.rand((h, p), generator=generator, dtype=torch.float64) * 2.0 - 1.0
    W1 = W1 / W1.norm(dim=1, keepdim=True).clamp_min(1e-12) * (beta / NW_INPUT_SPAN)
    b1 = (torch.rand(h, generator=generator, dtype=torch.float64) * 2.0 - 1.0) * beta
    w2 = (torch.rand(h, generator=generator, dtype=torch.float64) * 2.0 - 1.0) / math.sqrt(h)
    b2 = torch.zeros(1, dtype=torch.float64)
    return torch.cat([W1.reshape(-1), b1, w2, b2])
