"""Fault signature table from data (the paper's Table 5).

Rule: for each fault and residual, pool the signed symptoms ``s_i`` (post-filtered normalised
changes ``(r_i - mu_i) / sigma_i``, :mod:`.symptoms`) of every sample of that fault's runs at
or after inception where the fault was detected, and take their mean ``m``. Relative to the
threshold band ``mu +- beta*sigma`` (Eq. 3, in these units ``+-beta``):

* ``m > beta``  -> ``+`` (the residual increases beyond the upper threshold),
* ``m < -beta`` -> ``−`` (it decreases below the lower threshold),
* otherwise     -> ``0`` (it stays close to its normal value).

The table also keeps the mean dynamic energy ``e_i`` (post-filtered RMS change minus 1) of
the same samples; a ``0`` entry whose mean energy exceeds ``dynamic_threshold`` is rendered
``0~``: no mean shift but larger dynamic residuals (the fuel actuator fault).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gt_fdi import FAULT_LABELS, OUTPUTS
from gt_fdi.isolate.codes import short_label
from gt_fdi.isolate.patterns import LabelledRun

__all__ = ["PLUS", "MINUS", "ZERO", "SignatureTable", "signature_table"]

PLUS, MINUS, ZERO = "+", "\u2212", "0"


@dataclass
class SignatureTable:
    """Signs per fault (rows) and residual (columns), with the underlying means."""

    faults: tuple[int, ...]
    outputs: tuple[str, ...]
    signs: dict[int, tuple[str, ...]]  #: fault -> sign per residual
    mean_change: np.ndarray  #: (n_faults, n_residuals) mean signed symptom, in sigmas
    mean_energy: np.ndarray  #: (n_faults, n_residuals) mean dynamic energy (NaN if absent)
    n_samples: np.ndarray  #: (n_faults,) pooled samples per fault
    beta: float
    dynamic_threshold: float

    def sign(self, fault: int, output: str) -> str:
        return self.signs[fault][self.outputs.index(output)]

    def dynamic(self, fault: int, output: str) -> bool:
        """True if the entry is ``0`` but the residual's dynamic energy is raised."""
        i, j = self.faults.index(fault), self.outputs.index(output)
        e = self.mean_energy[i, j]
        return self.signs[fault][j] == ZERO and bool(np.isfinite(e) and e > self.dynamic_threshold)

    def isolable(self) -> bool:
        """All faults have distinct signatures (counting the ``0~`` marks)."""
        rows = [tuple(s + ("~" if self.dynamic(f, o) else "") for s, o in
                      zip(self.signs[f], self.outputs, strict=True)) for f in self.faults]
        return len(set(rows)) == len(rows)

    def markdown(self, values: bool = False) -> str:
        """Markdown table; ``values=True`` appends the mean change in sigmas to each sign."""
        head = "| fault | " + " | ".join(f"R({o})" for o in self.outputs) + " | samples |"
        rows = [head, "|---" * (len(self.outputs) + 2) + "|"]
        for i, f in enumerate(self.faults):
            cells = []
            for j, o in enumerate(self.outputs):
                c = self.signs[f][j] + ("~" if self.dynamic(f, o) else "")
                if values:
                    c += f" ({self.mean_change[i, j]:+.1f})"
                cells.append(c)
            name = f"{short_label(f)} {FAULT_LABELS.get(f, '')}".strip()
            rows.append(f"| {name} | " + " | ".join(cells) + f" | {int(self.n_samples[i])} |")
        rows.append("")
        rows.append(f"+ / {MINUS}: mean post-filtered normalised change above +{self.beta:g} / "
                    f"below -{self.beta:g} sigma; 0: inside the band; 0~: no mean shift but "
                    f"dynamic RMS change > {self.dynamic_threshold:g} sigma.")
        return "\n".join(rows)

    def __str__(self) -> str:
        return self.markdown()


def signature_table(
    runs: Sequence[LabelledRun],
    faults: Sequence[int] = (1, 2, 3, 4),
    beta: float = 2.0,
    *,
    outputs: tuple[str, ...] = OUTPUTS,
    require_detected: bool = True,
    dynamic_threshold: float = 0.5,
) -> SignatureTable:
    """Signature table of ``faults`` from labelled runs (rule in the module docstring).

    Args:
        runs: labelled runs with symptoms from :func:`gt_fdi.isolate.compute_symptoms`.
        faults: fault codes (rows).
        beta: threshold band half-width in sigmas (the paper uses 2).
        outputs: residual names; the first ``len(outputs)`` symptom columns are the signed
            changes and the next ``len(outputs)`` (if present) the dynamic energies.
        require_detected: pool only detected samples (if the runs carry a detector output).
        dynamic_threshold: mean energy above which a ``0`` entry is marked dynamic.

    Raises:
        ValueError: a fault has no sample to pool.
    """
    n = len(outputs)
    mc = np.full((len(faults), n), np.nan)
    me = np.full((len(faults), n), np.nan)
    ns = np.zeros(len(faults), dtype=np.int64)
    signs: dict[int, tuple[str, ...]] = {}
    for i, f in enumerate(faults):
        blocks = []
        for run in runs:
            ok = (run.truth == f) & np.all(np.isfinite(run.symptoms), axis=1)
            if require_detected:
                ok &= run.detected_mask()
            blocks.append(run.symptoms[ok])
        S = np.concatenate(blocks) if blocks else np.zeros((0, n))
        if S.shape[0] == 0:
            raise ValueError(f"no sample of fault {f} to build its signature")
        if S.shape[1] < n:
            raise ValueError(f"symptoms have {S.shape[1]} columns, need at least {n}")
        ns[i] = S.shape[0]
        mc[i] = S[:, :n].mean(axis=0)
        if S.shape[1] >= 2 * n:
            me[i] = S[:, n : 2 * n].mean(axis=0)
        signs[int(f)] = tuple(PLUS if m > beta else MINUS if m < -beta else ZERO for m in mc[i])
    return SignatureTable(faults=tuple(int(f) for f in faults), outputs=tuple(outputs),
                          signs=signs, mean_change=mc, mean_energy=me, n_samples=ns,
                          beta=float(beta), dynamic_threshold=float(dynamic_threshold))
