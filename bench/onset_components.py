"""Onset Gaussians in the default isolator against one Gaussian per class (validation runs
only).

    python bench/onset_components.py [--json bench/results/onset_components.json]

An abrupt fault shows first as a transient whose symptom direction is not the one it settles
to: on the validation runs an abrupt turbine efficiency loss (f3) lies farther than the
maximum distance from its own signature for its first tens of detected samples, so those are
rejected and published UNKNOWN (docs/isolation.md, "How early a name can come"). The default
isolator fits a second Gaussian per class on the first detected samples of the abrupt faults
of ``scenarios/isolation/train2`` (``ONSET_SAMPLES``).

This script refits the whole default isolator (``fit_isolator``: every fit and choice of
``gt-fdi train --isolator-only``) on the same simulated runs: on the first training suite
alone with one Gaussian per class (the design shipped before), on both training suites with
one Gaussian per class (the abrupt runs only add patterns), on both with the onset Gaussians
of the shipped length and of :data:`OTHER_ONSETS`, and on both with onset Gaussians of the
shipped length fitted on the first detected samples of every training fault, the ramped ones
too (``onset_gradual``: a ramped fault's early evidence can be unlike every class as well).
About 30 min on 2 cores. Each prints what its fit chose and its figures on the validation
runs (``parity_channel.fit``). No test run is read and the shipped model is not changed.
"""

from __future__ import annotations

import argparse
import sys

from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.isolator import (
    ONSET_SAMPLES,
    gate_scheme,
    residual_stats,
)

ROOT = project_root()
sys.path.insert(0, str(ROOT / "bench"))
from parity_channel import (  # noqa: E402 - bench/ on sys.path
    fit,
    keep,
    simulated,
    variants_block,
)

RESULT = ROOT / "bench" / "results" / "onset_components.json"
#: onset lengths tried beside the shipped one
OTHER_ONSETS = (100, 200)
#: (name, training suites, onset samples, onsets of ramped faults too) of the fits
VARIANTS = (("one Gaussian per class, first training suite (before)", ("train",), None, False),
            ("one Gaussian per class, both training suites", ("train", "train2"), None, False),
            *((f"onset Gaussians ({n} samples), both training suites"
               + (" (shipped)" if n == ONSET_SAMPLES else ""), ("train", "train2"), n, False)
              for n in sorted({ONSET_SAMPLES, *OTHER_ONSETS})),
            (f"onset Gaussians ({ONSET_SAMPLES} samples) of every training fault, ramped ones "
             "too", ("train", "train2"), ONSET_SAMPLES, True))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    scheme = gate_scheme(models_dir())
    prepared, res = simulated(scheme)
    mu, sd = residual_stats(scheme)
    for name, suites, onset, gradual in VARIANTS:
        train = [r for r in prepared["train"]
                 if r.run.scenario.suite in {f"isolation-{s}" for s in suites}]
        v = fit(scheme, {**prepared, "train": train}, mu, sd, onset_samples=onset,
                onset_gradual=gradual)
        keep(res, name, {"training_suites": list(suites), "training_runs": len(train),
                         "onset_samples": onset, "onset_gradual": gradual}, v, args.json)
    return 0


def onset_block(res: dict) -> str:
    """The docs/isolation.md block of this script's JSON."""
    return variants_block(res, "python bench/onset_components.py", "isolator")


if __name__ == "__main__":
    raise SystemExit(main())
