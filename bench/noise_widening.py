"""The noise widening of the default isolator scaled up and down (validation runs only).

    python bench/noise_widening.py [--json bench/results/noise_widening.json]

Weak evidence has an uncertain direction, so each class covariance is widened per sample by
the fault-free symptom noise over the evidence length squared, ``C_c + N / |v|^2``
(docs/isolation.md, the model section). This script refits the whole default isolator
(``fit_isolator``: every fit and choice of ``gt-fdi train --isolator-only``) on the same
simulated runs with that noise ``N`` scaled by each of :data:`GAINS` (1 is the shipped
isolator) and without the widening, and prints what each fit chose and its figures on the
validation runs (``parity_channel.fit``). About 30 min on 2 cores. No test run is read and
the shipped model is not changed.
"""

from __future__ import annotations

import argparse
import sys

from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.isolator import gate_scheme, residual_stats

ROOT = project_root()
sys.path.insert(0, str(ROOT / "bench"))
from parity_channel import (  # noqa: E402 - bench/ on sys.path
    fit,
    keep,
    simulated,
    variants_block,
)

RESULT = ROOT / "bench" / "results" / "noise_widening.json"
#: scales of the fault-free noise covariance in the widening (1: the shipped isolator)
GAINS = (0.25, 0.5, 1.0, 2.0, 4.0)


def variants() -> list[tuple[str, dict]]:
    """(name, ``fit_isolator`` keyword arguments) of the refits, in table order."""
    return [("no widening", {"noise": False}),
            *((f"noise x{g:g}" + (" (shipped)" if g == 1.0 else ""), {"noise_gain": g})
              for g in GAINS)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    scheme = gate_scheme(models_dir())
    prepared, res = simulated(scheme)
    mu, sd = residual_stats(scheme)
    for name, kw in variants():
        v = fit(scheme, prepared, mu, sd, **kw)
        keep(res, name, {"noise_gain": kw.get("noise_gain")}, v, args.json)
    return 0


def widening_block(res: dict) -> str:
    """The docs/isolation.md block of this script's JSON."""
    return variants_block(res, "python bench/noise_widening.py", "noise widening")


if __name__ == "__main__":
    raise SystemExit(main())
