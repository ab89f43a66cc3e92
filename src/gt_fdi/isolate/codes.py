"""Binary class codes of the fault classifier and nearest-code decoding (the paper's Eq. 5).

Each fault class is represented by a binary word; the classifier's sigmoid outputs are trained
towards these words and its real-valued output is mapped back to the class whose word is the
nearest in Euclidean distance. The default is the paper's scheme: the four faults, two output
bits, applied only to samples where a fault has been detected:

    ====  ========================  ====
    code  fault                     word
    ====  ========================  ====
    f1    compressor contamination  00
    f2    thermocouple drift        01
    f3    turbine seal damage       10
    f4    fuel actuator friction    11
    ====  ========================  ====

:meth:`CodeTable.binary` builds the same counting scheme for any class list with the fewest
bits, e.g. ``CodeTable.binary((NONE, 1, 2, 3, 4))`` adds a no-fault class with three bits
(000, 001, 010, 011, 100) so the classifier can also overrule false alarms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gt_fdi import (
    COMPRESSOR_CONTAMINATION,
    FAULT_LABELS,
    FUEL_ACTUATOR_FRICTION,
    NONE,
    THERMOCOUPLE_DRIFT,
    TURBINE_SEAL_DAMAGE,
    UNKNOWN,
)

__all__ = ["CodeTable", "PAPER_CODES", "decode", "short_label"]


def short_label(fault: int) -> str:
    """``f1`` .. ``f4`` for the faults, ``none`` / ``unknown`` / ``c<code>`` otherwise."""
    if fault in (COMPRESSOR_CONTAMINATION, THERMOCOUPLE_DRIFT, TURBINE_SEAL_DAMAGE,
                 FUEL_ACTUATOR_FRICTION):
        return f"f{fault}"
    if fault == NONE:
        return "none"
    if fault == UNKNOWN:
        return "unknown"
    return f"c{fault}"


@dataclass(frozen=True, eq=False)
class CodeTable:
    """Fault codes (``gt_fdi`` constants) and their binary words ``(n_classes, n_bits)``."""

    faults: tuple[int, ...]
    words: np.ndarray

    def __post_init__(self) -> None:
        faults = tuple(int(f) for f in self.faults)
        w = np.array(self.words, dtype=np.float64)
        object.__setattr__(self, "faults", faults)
        object.__setattr__(self, "words", w)
        w.setflags(write=False)
        if len(faults) < 2:
            raise ValueError("a code table needs at least two classes")
        if len(set(faults)) != len(faults):
            raise ValueError(f"fault codes must be unique, got {faults}")
        if UNKNOWN in faults:
            raise ValueError("UNKNOWN is not a trainable class")
        if w.ndim != 2 or w.shape[0] != len(faults) or w.shape[1] < 1:
            raise ValueError(f"words must be ({len(faults)}, n_bits), got {w.shape}")
        if not np.all(np.isin(w, (0.0, 1.0))):
            raise ValueError("code words must be binary (0/1)")
        if len({tuple(r) for r in w}) != len(faults):
            raise ValueError("code words must be distinct")

    @classmethod
    def binary(cls, faults: tuple[int, ...]) -> CodeTable:
        """Counting binary words with the fewest bits, in the order of ``faults``."""
        n_bits = max(1, int(np.ceil(np.log2(len(faults)))))
        words = [[(i >> (n_bits - 1 - b)) & 1 for b in range(n_bits)] for i in range(len(faults))]
        return cls(tuple(faults), np.array(words, dtype=np.float64))

    @property
    def n_bits(self) -> int:
        return int(self.words.shape[1])

    @property
    def n_classes(self) -> int:
        return len(self.faults)

    def index(self, fault: int) -> int:
        try:
            return self.faults.index(int(fault))
        except ValueError:
            raise ValueError(f"fault {fault} is not a class of this code table "
                             f"{self.faults}") from None

    def targets(self, faults: np.ndarray) -> np.ndarray:
        """Code words ``(N, n_bits)`` of the fault codes ``(N,)``."""
        idx = np.array([self.index(f) for f in np.asarray(faults).reshape(-1)], dtype=int)
        return self.words[idx]

    def word_string(self, fault: int) -> str:
        return "".join(str(int(b)) for b in self.words[self.index(fault)])

    def to_dict(self) -> dict[str, Any]:
        return {
            "faults": list(self.faults),
            "labels": [FAULT_LABELS.get(f, short_label(f)) for f in self.faults],
            "words": self.words.astype(int).tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CodeTable:
        return cls(tuple(d["faults"]), np.array(d["words"], dtype=np.float64))

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, CodeTable) and self.faults == other.faults
                and np.array_equal(self.words, other.words))

    def __hash__(self) -> int:
        return hash((self.faults, self.words.tobytes()))

    def markdown(self) -> str:
        rows = ["| class | fault | code |", "|---|---|---|"]
        for f in self.faults:
            label = FAULT_LABELS.get(f, "?")
            rows.append(f"| {short_label(f)} | {label} | {self.word_string(f)} |")
        return "\n".join(rows)


#: The paper's scheme: f1=00, f2=01, f3=10, f4=11.
PAPER_CODES = CodeTable.binary(
    (COMPRESSOR_CONTAMINATION, THERMOCOUPLE_DRIFT, TURBINE_SEAL_DAMAGE, FUEL_ACTUATOR_FRICTION)
)


def decode(outputs: np.ndarray, codes: CodeTable = PAPER_CODES) -> tuple[np.ndarray, np.ndarray]:
    """Nearest code word by Euclidean distance (the paper's Eq. 5).

    Args:
        outputs: classifier outputs ``(N, n_bits)`` (or ``(n_bits,)``).
        codes: the code table.

    Returns:
        ``(faults (N,) int, distances (N,))``; ties go to the earlier class of the table.
        Rows with a non-finite output give ``UNKNOWN`` and distance NaN.
    """
    Y = np.asarray(outputs, dtype=np.float64)
    one = Y.ndim == 1
    Y = np.atleast_2d(Y)
    if Y.shape[1] != codes.n_bits:
        raise ValueError(f"outputs must have {codes.n_bits} columns, got {Y.shape}")
    d = np.sqrt(((Y[:, None, :] - codes.words[None, :, :]) ** 2).sum(axis=2))
    bad = ~np.all(np.isfinite(Y), axis=1)
    d[bad] = 0.0
    i = np.argmin(d, axis=1)
    faults = np.asarray(codes.faults, dtype=np.int64)[i]
    dist = d[np.arange(len(i)), i]
    faults[bad] = UNKNOWN
    dist[bad] = np.nan
    if one:
        return faults[:1], dist[:1]
    return faults, dist
