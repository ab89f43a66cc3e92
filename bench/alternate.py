"""Alternating rounds for same-run comparisons on a noisy host (imported by bench scripts)."""

from __future__ import annotations

from collections.abc import Callable, Mapping


def alternating(timed: Mapping[str, Callable[[], float]], rounds: int) -> dict[str, list[float]]:
    """Call each of ``timed`` once per round, in reverse order every other round, so a drift
    of the host's load hits each alike; per name, its values in round order."""
    names = list(timed)
    out: dict[str, list[float]] = {k: [] for k in names}
    for i in range(rounds):
        for k in names if i % 2 == 0 else names[::-1]:
            out[k].append(timed[k]())
    return out
