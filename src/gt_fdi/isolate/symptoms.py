"""Analytical symptoms from residuals (the paper's Sec. III-B and Sec. IV, actuator fault).

The paper obtains symptoms as the changes of the residuals with respect to their fault-free
("normal") values, and for the fuel actuator fault, whose effect the governor hides in steady
state, it takes absolute values of the residuals and post-filters them. This module builds one
symptom vector that serves all four faults:

Definition
----------
With the fault-free residual statistics of the threshold stage (mean ``mu``, standard
deviation ``sigma``, the same numbers as the band ``mu +- beta*sigma`` of the paper's Eq. 3),
each residual ``r_i(k)`` is first normalised to its change from the normal value,

    z_i(k) = (r_i(k) - mu_i) / sigma_i                      (dimensionless, in sigmas)

and two features per residual are formed, both by first-order low-pass post-filters
``x(k) = x(k-1) + a (u(k) - x(k-1))`` with ``a = 1 - exp(-Ts / tau)``:

* **signed change** ``s_i(k) = LPF_tau_s[z_i](k)`` -- keeps the sign, so it carries the
  ``+ / - / 0`` fault signature (Table 5); default ``tau_s = 2.0 s`` (25 samples,
  ``a = 0.0392``), which cuts white residual noise to 0.14 sigma;
* **dynamic energy** ``e_i(k) = sqrt(LPF_tau_e[z_i**2](k)) - 1`` -- the post-filtered RMS of
  the normalised change minus its fault-free value 1 (``E z**2 = 1`` by definition of
  ``sigma``, so ``e ~ 0`` without a fault, with no assumption on the residual distribution).
  It is the paper's "absolute value + post-filter" in RMS form: a fault that shows only in the
  dynamics (f4, fuel actuator friction: no steady offset, larger transient residuals) raises
  ``e`` while ``s`` stays near 0, whereas an offset fault raises both (``e ~ |s|``). Default
  ``tau_e = 5.0 s`` (62.5 samples, ``a = 0.0159``): longer, because friction shows in bursts
  at operating-point changes and the evidence must be held between them.

With ``energy_about="signed"`` the energy is measured about the signed change instead,
``e_i(k) = sqrt(LPF_tau_e[(z_i - s_i)**2](k)) - 1``: an offset the signed change follows no
longer raises it, so it holds a change of variance and not of mean (a noisy sensor against a
drifting one). Its fault-free value is a little below 0 (``s`` follows part of the noise).
The shipped models use the default, about normal; ``bench/symptom_filters.py`` compares both.

With ``variance_share=True`` (the default isolator's), ``n`` more columns follow the energies:
the energy about the signed change ``w_i(k) = sqrt(LPF_tau_e[(z_i - s_i)**2](k)) - 1``, from
the same filters. They are not symptoms of the signature: :func:`variance_share` forms from
them and the energies the share of a channel's excess mean square that is a change of
variance rather than of mean (about 1 for added sensor noise, about 0 for an offset), which
the direction isolator checks against each class's (``docs/isolation.md``).

With ``lag_correlation=True`` as well (the default isolator's), ``n`` more columns follow:
the post-filtered lag-1 product about the signed change ``c_i(k) = LPF_tau_e[d_i(k)
d_i(k-1)](k)``, ``d = z - s``, from 0 (``d(-1) = 0`` after a reset). :func:`lag_correlation`
divides it by the mean square about the signed change: the lag-1 correlation of the part of
the residual the signed change does not follow, near ``-a/2`` (:func:`white_lag_correlation`)
for white noise at any size and high for a deviation that wanders slowly (friction's slips).

The symptom vector is ``[s_qoc, s_toc, s_pocc, s_pccb, e_qoc, e_toc, e_pocc, e_pccb]``
(:data:`SYMPTOM_NAMES`); ``energy=False`` keeps only the four signed changes, and
``variance_share=True`` appends ``[w_qoc, ..., w_pccb]`` and ``lag_correlation=True`` then
``[c_qoc, ..., c_pccb]``.

Filter state and gaps
---------------------
Both filters start in the fault-free state (``s = 0``, ``LPF[z**2] = 1``), at the start of a run
and after every reset. A non-finite residual row (or a row marked invalid) resets the state and
yields a NaN symptom row; the next valid sample starts again from the fault-free state. The
batch function :func:`compute_symptoms` and the streaming :class:`SymptomFilter` implement the
same recursion and agree to rounding.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.signal import lfilter

from gt_fdi import OUTPUTS, SAMPLE_TIME

__all__ = [
    "SymptomConfig",
    "SymptomFilter",
    "check_statistics",
    "compute_symptoms",
    "lag_correlation",
    "symptom_names",
    "variance_share",
    "white_lag_correlation",
    "white_share",
    "SYMPTOM_NAMES",
]

SYMPTOM_NAMES = tuple(f"s_{o}" for o in OUTPUTS) + tuple(f"e_{o}" for o in OUTPUTS)
#: references of the dynamic energy (``SymptomConfig.energy_about``)
ENERGY_ABOUT = ("normal", "signed")


@dataclass(frozen=True)
class SymptomConfig:
    """Post-filter settings of the symptoms (see the module docstring).

    Attributes:
        tau_signed: time constant of the signed-change low-pass filter, s.
        tau_energy: time constant of the mean-square low-pass filter, s.
        sample_time: residual sample time, s (0.08 s at 12.5 Hz).
        energy: include the dynamic-energy features (8 symptoms instead of 4).
        energy_about: what the dynamic energy is measured about: ``"normal"`` (the
            fault-free value 0, the paper's, so an offset raises it too) or ``"signed"`` (the
            signed change ``s``, so it holds only the part of the change that ``s`` does
            not follow: a change of variance, not of mean; see :data:`ENERGY_ABOUT`).
        variance_share: append the energies about the signed change (``n`` more columns,
            needs the energies about normal) for :func:`variance_share`.
        lag_correlation: append the lag-1 products about the signed change (``n`` more
            columns, needs ``variance_share``) for :func:`lag_correlation`.
    """

    tau_signed: float = 2.0
    tau_energy: float = 5.0
    sample_time: float = SAMPLE_TIME
    energy: bool = True
    energy_about: str = "normal"
    variance_share: bool = False
    lag_correlation: bool = False

    def __post_init__(self) -> None:
        for name in ("tau_signed", "tau_energy", "sample_time"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SymptomConfig.{name} must be a positive number, got {v!r}")
        if self.energy_about not in ENERGY_ABOUT:
            raise ValueError(f"SymptomConfig.energy_about must be one of {ENERGY_ABOUT}, "
                             f"got {self.energy_about!r}")
        if self.variance_share and not (self.energy and self.energy_about == "normal"):
            raise ValueError("SymptomConfig.variance_share needs the energies about normal "
                             "(energy=True, energy_about='normal')")
        if self.lag_correlation and not self.variance_share:
            raise ValueError("SymptomConfig.lag_correlation needs variance_share=True (it is "
                             "divided by the energies about the signed change)")

    @property
    def alpha_signed(self) -> float:
        """Filter gain ``a = 1 - exp(-Ts/tau_signed)`` of the signed change."""
        return 1.0 - math.exp(-self.sample_time / self.tau_signed)

    @property
    def alpha_energy(self) -> float:
        """Filter gain ``a = 1 - exp(-Ts/tau_energy)`` of the mean square."""
        return 1.0 - math.exp(-self.sample_time / self.tau_energy)

    def n_features(self, n_residuals: int = len(OUTPUTS)) -> int:
        """Columns of the signature: signed changes, and energies with ``energy``."""
        return 2 * n_residuals if self.energy else n_residuals

    def n_symptoms(self, n_residuals: int = len(OUTPUTS)) -> int:
        """All columns: the signature's, the energies about the signed change with
        ``variance_share`` and the lag-1 products with ``lag_correlation``."""
        return self.n_features(n_residuals) + n_residuals * (int(self.variance_share)
                                                             + int(self.lag_correlation))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SymptomConfig:
        # files written before energy_about (variance_share, lag_correlation) existed
        # measured the energy about normal (had no variance share, no lag products)
        return cls(**{k: d[k] for k in ("tau_signed", "tau_energy", "sample_time", "energy")},
                   energy_about=d.get("energy_about", "normal"),
                   variance_share=bool(d.get("variance_share", False)),
                   lag_correlation=bool(d.get("lag_correlation", False)))


def symptom_names(config: SymptomConfig, outputs: tuple[str, ...] = OUTPUTS) -> tuple[str, ...]:
    """Names of the symptom columns for ``config``."""
    names = tuple(f"s_{o}" for o in outputs)
    if config.energy:
        names += tuple(f"e_{o}" for o in outputs)
    if config.variance_share:
        names += tuple(f"w_{o}" for o in outputs)
    return names + tuple(f"c_{o}" for o in outputs) if config.lag_correlation else names


def white_share(config: SymptomConfig) -> float:
    """The fault-free mean square about the signed change of a white unit residual,
    ``Var(z - s) = 2 (1 - a)^2 / (2 - a)`` of the signed-change filter gain ``a`` (0.942 at
    the default 2 s, 0.923 at the default isolator's 1.5 s): the signed change follows part
    of the noise."""
    a = config.alpha_signed
    return 2.0 * (1.0 - a) ** 2 / (2.0 - a)


def variance_share(symptoms: np.ndarray, config: SymptomConfig, n_residuals: int) -> np.ndarray:
    """Per sample, the variance share of the channel with the largest excess mean square.

    From symptoms ``(N, 3n)`` (``(N, 4n)`` with ``lag_correlation``) of a ``variance_share``
    config: with ``m = (e + 1)**2`` the post-filtered mean square about normal (fault-free 1)
    and ``m_d = (w + 1)**2`` the one about the signed change (fault-free ``w0``,
    :func:`white_share`), the share of channel ``i`` is ``(m_d,i - w0) / (w0 (m_i - 1))``, for
    the channel of largest ``m_i - 1``. A residual whose variance alone grows by ``x`` gives
    ``w0 x / (w0 x) = 1`` at any size; an offset or a drift, which the signed change follows,
    gives about 0. The first seconds of an abrupt offset read near 1 too, until the signed
    change has caught up. The filter of ``m_d`` starts, as the energies' do, at 1, a little
    above ``w0``, so for some seconds after a reset the share of weak evidence reads high. NaN
    for rows with a non-finite symptom.
    """
    return check_statistics(symptoms, config, n_residuals, "variance share")[0]


def white_lag_correlation(config: SymptomConfig) -> float:
    """The lag-1 correlation about the signed change of a white unit residual: with
    ``d(k) = (1 - a) (z(k) - s(k-1))``, ``E[d(k) d(k-1)] = -(1 - a)^2 a / (2 - a)`` over
    :func:`white_share`, ``-a/2`` (-0.020 at the default 2 s, -0.026 at 1.5 s)."""
    return -0.5 * config.alpha_signed


def lag_correlation(symptoms: np.ndarray, config: SymptomConfig,
                    n_residuals: int) -> np.ndarray:
    """Per sample, the lag-1 correlation about the signed change of the channel with the
    largest excess mean square (the channel :func:`variance_share` takes).

    From symptoms ``(N, 4n)`` of a ``lag_correlation`` config: ``c_i / m_d,i`` with ``c`` the
    post-filtered lag-1 product and ``m_d = (w + 1)**2`` the mean square about the signed
    change. White noise of any size gives about :func:`white_lag_correlation`; a deviation
    that wanders slowly against the sample time gives nearly 1. NaN for rows with a
    non-finite symptom.
    """
    if not config.lag_correlation:
        raise ValueError("lag correlation needs the symptoms of a lag_correlation config")
    return check_statistics(symptoms, config, n_residuals, "lag correlation")[1]


def check_statistics(symptoms: np.ndarray, config: SymptomConfig, n_residuals: int,
                     what: str = "the sample checks", finite: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`variance_share` and :func:`lag_correlation` (None without ``lag_correlation``)
    of the same rows at once, on the channel of largest excess mean square: what the
    direction isolator's two sample checks read. ``what`` names the caller in errors;
    ``finite``: the rows whose symptoms are all finite, if the caller has already found them."""
    S = np.atleast_2d(np.asarray(symptoms, dtype=np.float64))
    n = int(n_residuals)
    if not config.variance_share:
        raise ValueError(f"{what} needs the symptoms of a variance_share config")
    if S.shape[1] != config.n_symptoms(n):
        raise ValueError(f"{what} needs {config.n_symptoms(n)} symptom columns, got "
                         f"{S.shape[1]}")
    share = np.full(S.shape[0], np.nan)
    corr = share.copy() if config.lag_correlation else None
    ok = np.all(np.isfinite(S), axis=1) if finite is None else finite
    if ok.any():
        excess = (S[ok, n:2 * n] + 1.0) ** 2 - 1.0
        j = np.argmax(excess, axis=1)
        i = np.arange(j.size)
        about = (S[ok, 2 * n:3 * n][i, j] + 1.0) ** 2
        w0 = white_share(config)
        share[ok] = (about - w0) / (w0 * np.maximum(excess[i, j], 1e-12))
        if corr is not None:
            corr[ok] = S[ok, 3 * n:4 * n][i, j] / np.maximum(about, 1e-12)
    return share, corr


def _check_stats(mu: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mu = np.asarray(mu, dtype=np.float64).reshape(-1)
    sigma = np.asarray(sigma, dtype=np.float64).reshape(-1)
    if mu.shape != sigma.shape:
        raise ValueError(f"mu {mu.shape} and sigma {sigma.shape} differ in shape")
    if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(sigma)) and np.all(sigma > 0)):
        raise ValueError("mu must be finite and sigma finite and > 0")
    return mu, sigma


def _lowpass(u: np.ndarray, alpha: float, x0: float) -> np.ndarray:
    """First-order low-pass along axis 0 from initial state ``x0`` (per column)."""
    zi = np.full((1, u.shape[1]), (1.0 - alpha) * x0)
    y, _ = lfilter([alpha], [1.0, alpha - 1.0], u, axis=0, zi=zi)
    return y


def compute_symptoms(
    residuals: np.ndarray,
    mu: np.ndarray,
    sigma: np.ndarray,
    config: SymptomConfig | None = None,
    valid: np.ndarray | None = None,
) -> np.ndarray:
    """Symptoms of one run (batch form of :class:`SymptomFilter`).

    Args:
        residuals: ``(N, n)`` residuals ``r = y - yhat`` in physical units, columns in the order
            of :data:`gt_fdi.OUTPUTS`.
        mu, sigma: ``(n,)`` fault-free residual mean and standard deviation (threshold stage,
            the paper's Eq. 3).
        config: filter settings; defaults to ``SymptomConfig()``.
        valid: optional ``(N,)`` bool; ``False`` rows (like non-finite rows) reset the filters
            and give NaN symptoms.

    Returns:
        ``(N, 2n)`` symptoms ``[signed changes, dynamic energies]`` (``(N, n)`` without energy,
        ``(N, 3n)`` with the energies about the signed change of ``variance_share``, ``(N, 4n)``
        with the lag-1 products of ``lag_correlation`` too).
    """
    cfg = config or SymptomConfig()
    mu, sigma = _check_stats(mu, sigma)
    R = np.asarray(residuals, dtype=np.float64)
    if R.ndim != 2 or R.shape[1] != mu.size:
        raise ValueError(f"residuals must be (N, {mu.size}), got {R.shape}")
    ok = np.all(np.isfinite(R), axis=1)
    if valid is not None:
        v = np.asarray(valid, dtype=bool).reshape(-1)
        if v.shape != (R.shape[0],):
            raise ValueError(f"valid must be ({R.shape[0]},), got {v.shape}")
        ok &= v
    out = np.full((R.shape[0], cfg.n_symptoms(mu.size)), np.nan)
    n = mu.size
    # contiguous valid segments each start from the fault-free state
    edges = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        z = (R[a:b] - mu) / sigma
        s = _lowpass(z, cfg.alpha_signed, 0.0)
        out[a:b, :n] = s
        if cfg.energy:
            d = z - s if cfg.energy_about == "signed" else z
            ms = _lowpass(d * d, cfg.alpha_energy, 1.0)
            out[a:b, n:2 * n] = np.sqrt(np.maximum(ms, 0.0)) - 1.0
        if cfg.variance_share:
            d = z - s
            ms = _lowpass(d * d, cfg.alpha_energy, 1.0)
            out[a:b, 2 * n:3 * n] = np.sqrt(np.maximum(ms, 0.0)) - 1.0
        if cfg.lag_correlation:
            lag = d * np.concatenate([np.zeros((1, n)), d[:-1]])
            out[a:b, 3 * n:] = _lowpass(lag, cfg.alpha_energy, 0.0)
    return out


class SymptomFilter:
    """Streaming symptoms: ``push(r)`` per residual sample, same recursion as the batch form.

    Args:
        mu, sigma: ``(n,)`` fault-free residual mean and standard deviation.
        config: filter settings; defaults to ``SymptomConfig()``.
    """

    def __init__(
        self, mu: np.ndarray, sigma: np.ndarray, config: SymptomConfig | None = None
    ) -> None:
        self.config = config or SymptomConfig()
        self.mu, self.sigma = _check_stats(mu, sigma)
        self._a_s = self.config.alpha_signed
        self._a_e = self.config.alpha_energy
        self._about_signed = self.config.energy_about == "signed"  # decided once, not per push
        self._share = self.config.variance_share
        self._lag = self.config.lag_correlation
        self.n_samples = 0  #: valid samples since the last reset
        self.reset()

    @property
    def n_symptoms(self) -> int:
        return self.config.n_symptoms(self.mu.size)

    def reset(self) -> None:
        """Back to the fault-free state (start of a run, after a gap)."""
        self._s = np.zeros(self.mu.size)
        self._ms = np.ones(self.mu.size)
        self._msd = np.ones(self.mu.size)
        self._d = np.zeros(self.mu.size)  # the last d = z - s (0 after a reset)
        self._c = np.zeros(self.mu.size)
        self.n_samples = 0

    def push(self, residual: np.ndarray) -> np.ndarray:
        """Filter one residual sample ``(n,)``; returns the symptom vector.

        A non-finite residual resets the filters and returns a NaN vector.
        """
        r = np.asarray(residual, dtype=np.float64).reshape(-1)
        if r.shape != self.mu.shape:
            raise ValueError(f"residual must have shape {self.mu.shape}, got {r.shape}")
        if not np.all(np.isfinite(r)):
            self.reset()
            return np.full(self.n_symptoms, np.nan)
        z = (r - self.mu) / self.sigma
        self._s = self._s + self._a_s * (z - self._s)
        self.n_samples += 1
        if not self.config.energy:
            return self._s.copy()
        d = z - self._s if self._about_signed else z
        self._ms = self._ms + self._a_e * (d * d - self._ms)
        if not self._share:
            return np.concatenate([self._s, np.sqrt(np.maximum(self._ms, 0.0)) - 1.0])
        d = z - self._s
        self._msd = self._msd + self._a_e * (d * d - self._msd)
        parts = [self._s, np.sqrt(np.maximum(self._ms, 0.0)) - 1.0,
                 np.sqrt(np.maximum(self._msd, 0.0)) - 1.0]
        if self._lag:
            self._c = self._c + self._a_e * (d * self._d - self._c)
            self._d = d
            parts.append(self._c.copy())
        return np.concatenate(parts)
