"""``gt-fdi evaluate SCENARIO... [--json OUT]``: score the trained scheme on scenario files.

Each scenario is simulated, its residuals computed as the residual node computes them and
isolated as the classifier node isolates them (no ROS), and the paper's per-sample metrics and
the operator's figures are printed for the MLP bank and the baselines (ARX bank, raw
thresholds, dynamic PCA T2 and SPE, oracle residuals), with each method's ratio to its oracle
reference. Definitions: ``docs/evaluation.md``. Exit status: 0 ok, 1 some run failed (the
others were still evaluated), 2 bad input (nothing evaluated).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command; returns the exit status."""
    from gt_fdi.detect import DetectionRule
    from gt_fdi.evaluate import (
        SWEEP_BETAS,
        EvaluationError,
        evaluate,
        format_isolator_table,
        format_operator_table,
        format_sequential_table,
        format_table,
        load_models,
        load_scenarios,
        resolve_scenarios,
        train_method_classifiers,
    )

    t0 = time.perf_counter()
    say = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr))
    try:
        if args.beta is not None and not args.beta > 0:
            raise EvaluationError(f"--beta must be positive, got {args.beta}")
        rule = DetectionRule(k=args.persistence[0], n=args.persistence[1]) \
            if args.persistence else None
        scenarios = load_scenarios(resolve_scenarios(args.scenarios))
        validation = (() if args.no_calibration else
                      load_scenarios(resolve_scenarios(args.validation)) if args.validation
                      else None)
        if not args.no_baselines and not args.no_calibration:
            say("calibrating on the fault-free validation runs"
                + (f" ({len(validation)} given)" if validation else " (scenarios/validation)"))
        models = load_models(args.models, bank=args.bank,
                             mode=None if args.mode == "default" else args.mode,
                             beta=2.0 if args.beta is None else args.beta, rule=rule,
                             baselines=not args.no_baselines, validation=validation)
    except (EvaluationError, ValueError) as exc:
        print(f"gt-fdi evaluate: {exc}", file=sys.stderr)
        return 2
    if args.baseline_classifiers and not args.no_baselines:
        say("training the baselines' own classifiers (ARX bank, oracle residuals)")
        train_method_classifiers(models, progress=say)
    say(f"evaluating {len(scenarios)} scenario(s) with {models.model_dir} "
        f"({models.scheme.bank}, {models.scheme.mode}, beta {models.beta:g})")
    res = evaluate(models, scenarios, progress=say,
                   sweep_betas=None if args.no_sweep else SWEEP_BETAS, keep_signals=False)
    if not args.quiet:
        print(format_table(res))
        print()
        print(format_operator_table(res))
        print()
        print(format_sequential_table(res))
        print()
        print(format_isolator_table(res))
    if args.json:
        out = Path(args.json)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res.to_json(), indent=1) + "\n")
        say(f"wrote {out}")
    for fl in res.failed:
        print(f"gt-fdi evaluate: scenario '{fl['scenario']}' ({fl['source']}) failed: "
              f"{fl['reason']}", file=sys.stderr)
    say(f"{len(res.runs)} evaluated, {len(res.failed)} failed in "
        f"{time.perf_counter() - t0:.1f} s")
    return 1 if res.failed else 0


def _persistence(text: str) -> tuple[int, int]:
    try:
        k, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected K/N, e.g. 3/5, got {text!r}") from None
    return k, n


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``evaluate`` parser."""
    p = subparsers.add_parser(
        "evaluate",
        help="score the trained scheme and the baselines on scenario files (no ROS)",
        description="Simulate each scenario, compute residuals (residual node's computation), "
        "detect and isolate (classifier node's decisions), and print FAR, TDR, detection "
        "delay, confirmed delay and isolation accuracy per scenario and per fault, and the "
        "operator's figures (false-alarm episodes per hour, time to detection with missed k "
        "of n, isolation on detected-fault samples, false-alarm class mix, class changes per "
        "episode, ratio to the oracle reference) for the MLP bank, the ARX baseline, raw "
        "thresholds, dynamic PCA (T2, SPE) and the oracle residuals; see docs/evaluation.md. "
        "Arguments are scenario files, directories of them, or names in scenarios/ or "
        "scenarios/test/. Every file is validated before any run starts. Exit status: 0 ok, "
        "1 a run failed (reported; the others were evaluated), 2 bad input.",
    )
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                   help="scenario file, directory or built-in name")
    p.add_argument("--json", default=None, help="write every number as JSON here")
    p.add_argument("--models", default=None, help="model directory (default: models/)")
    p.add_argument("--beta", type=float, default=None, help="threshold width (default 2)")
    p.add_argument("--bank", choices=("mlp", "arx"), default="mlp",
                   help="primary residual bank (the other is scored as a baseline)")
    p.add_argument("--mode", choices=("default", "one_step", "free_run"), default="default",
                   help="prediction mode (default: the one stored with the models)")
    p.add_argument("--persistence", type=_persistence, default=None, metavar="K/N",
                   help="detection rule: K alarms among the last N samples (default 1/1, "
                   "the paper's)")
    p.add_argument("--no-baselines", action="store_true",
                   help="score only the primary bank (no ARX, raw, DPCA, oracle)")
    p.add_argument("--validation", nargs="+", default=None, metavar="SCENARIO",
                   help="fault-free, non-test validation runs to calibrate the oracle "
                   "reference and the matched-FAR betas on (default: the validation-fault-free "
                   "suite of scenarios/validation)")
    p.add_argument("--no-calibration", action="store_true",
                   help="skip the validation calibration (no oracle reference, no matched FAR)")
    p.add_argument("--baseline-classifiers", action="store_true",
                   help="give the ARX bank and the oracle residuals their own classifiers, "
                   "trained like the shipped one on the classifier runs (~10 s; default: the "
                   "shipped "
                   "classifier isolates for every method)")
    p.add_argument("--no-sweep", action="store_true", help="skip the beta sweep data")
    p.add_argument("--quiet", action="store_true", help="no table, no progress")
    p.set_defaults(func=run)
