"""The noise widening of the default isolator scaled up and down (validation runs only).

    python bench/noise_widening.py [--json bench/results/noise_widening.json]
        [--only NAME ... | --relabel]

Weak evidence has an uncertain direction, so each class covariance is widened per sample by
the fault-free symptom noise over the evidence length squared, ``C_c + N / |v|^2``
(docs/isolation.md, the model section). This script refits the whole default isolator
(``fit_isolator``: every fit and choice of ``gt-fdi train --isolator-only``) on the same
simulated runs with that noise ``N`` scaled by each of :data:`GAINS` and without the widening,
and prints what each fit chose and its figures on the validation runs (``parity_channel.fit``).
Training keeps the best of the gains it is given (``NOISE_GAINS``, by default 1 alone;
``choose_noise_gain``); the refit at the gain it chose is marked shipped. ``--only`` refits
the named rows alone and keeps the others of ``--json``; ``--relabel`` refits nothing and
marks the gain training chose. About 5 min per refit on 2 cores. No test run is read and
the shipped model is not changed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.isolator import gate_scheme, residual_stats, trained_noise_gain

ROOT = project_root()
sys.path.insert(0, str(ROOT / "bench"))
from parity_channel import (  # noqa: E402 - bench/ on sys.path
    fit,
    keep,
    simulated,
    variants_block,
)

RESULT = ROOT / "bench" / "results" / "noise_widening.json"
#: scales of the fault-free noise covariance in the widening (training's scan and beyond)
GAINS = (0.0625, 0.125, 0.25, 0.5, 1.0, 2.0, 4.0)


def variants(shipped: float) -> list[tuple[str, dict]]:
    """(name, ``fit_isolator`` keyword arguments) of the refits, in table order; the gain
    ``shipped`` (the one training chose) is marked."""
    return [("no widening", {"noise": False}),
            *((f"noise x{g:g}" + (" (shipped)" if g == shipped else ""), {"noise_gain": g})
              for g in GAINS)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    ap.add_argument("--only", nargs="+", metavar="NAME",
                    help="refit these rows alone (e.g. 'noise x0.125'), keeping the others")
    ap.add_argument("--relabel", action="store_true",
                    help="refit nothing: mark the gain training chose in --json's rows")
    args = ap.parse_args(argv)
    scheme = gate_scheme(models_dir())
    todo = variants(trained_noise_gain(models_dir()))
    if args.relabel:
        args.only = []
    prev = {"variants": {}}  # the rows kept as measured
    if args.only is not None:
        unknown = set(args.only) - {n.removesuffix(" (shipped)") for n, _ in todo}
        if unknown:
            ap.error(f"no such row: {', '.join(sorted(unknown))} (rows: "
                     f"{', '.join(n for n, _ in todo)})")
        if Path(args.json).exists():
            prev = json.loads(Path(args.json).read_text())
    old = {n.removesuffix(" (shipped)"): v for n, v in prev["variants"].items()}
    if args.relabel:
        res = {**prev, "variants": {}}
    else:
        prepared, res = simulated(scheme)
        mu, sd = residual_stats(scheme)
    for name, kw in todo:
        base = name.removesuffix(" (shipped)")
        if args.only is not None and base not in args.only:
            if base in old:  # kept as measured, marked as training chose
                res["variants"][name] = old[base]
            continue
        v = fit(scheme, prepared, mu, sd, **kw)
        keep(res, name, {"noise_gain": kw.get("noise_gain")}, v, args.json)
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


def widening_block(res: dict) -> str:
    """The docs/isolation.md block of this script's JSON."""
    return variants_block(res, "python bench/noise_widening.py", "noise widening",
                          gains=False)


if __name__ == "__main__":
    raise SystemExit(main())
