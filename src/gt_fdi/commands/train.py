"""``gt-fdi train [--quick] [--out DIR] [--seed N]``: regenerate the shipped models.

Runs :func:`gt_fdi.training.train` (data from ``scenarios/ident``, NNARX MLP + ARX banks,
thresholds, prediction-mode decision, classifier) with one progress line per step and a
summary table at the end. ``--data-only --out DIR`` only generates the identification data
and writes it to DIR for inspection (``<split>.npz`` + ``dataset.json``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command; returns the exit status."""
    from gt_fdi.dataset import (
        TRAINING_SPLITS,
        TestScenarioError,
        generate,
        load_split_scenarios,
    )
    from gt_fdi.scenario import ScenarioError
    from gt_fdi.training import Progress, TrainConfig, format_summary, train

    say = Progress(quiet=args.quiet)
    try:
        # the test split (suite ident-test) is never loaded for training
        scen = (load_split_scenarios(args.scenarios, splits=TRAINING_SPLITS)
                if args.scenarios else None)
        if args.data_only:
            out = Path(args.out or "ident_data")
            data = generate(scen, purpose="training", max_duration=args.max_duration)
            path = data.save(out)
            summ = data.summary()
            for split, v in summ["splits"].items():
                say(f"{split:10s} {len(v['runs']):2d} runs {v['samples']:6d} samples  av "
                    f"{v['av_range_rad'][0]:.3f}-{v['av_range_rad'][1]:.3f} rad  coverage "
                    f"{v['av_coverage']:.2f}")
            say(f"hash {data.hash}")
            say(f"wrote {path} and the split archives to {out}")
            return 0
        if args.isolator_only:
            from gt_fdi.training.isolator import train_isolator
            out = Path(args.out) if args.out else None
            kw = {} if args.noise_gains is None else {"noise_gains": args.noise_gains}
            rec = train_isolator(out or _models(), model_dir=out or "models", seed=args.seed,
                                 progress=say, **kw)
            say(f"wrote {rec['file']} (default {rec['comparison']['default']})")
            return 0
        cfg = TrainConfig.quick_run(args.seed) if args.quick else TrainConfig.full(args.seed)
        changes = {}
        if args.beta is not None:
            changes["beta"] = args.beta
        if args.mode != "auto":
            changes["mode"] = args.mode
        if args.no_classifier:
            changes["classifier"] = False
        if args.max_duration is not None:
            changes["max_duration"] = args.max_duration
        cfg = dataclasses.replace(cfg, **changes)
        say(f"gt-fdi train ({'quick' if args.quick else 'full'}, seed {args.seed}) -> "
            f"{args.out or 'models/'}")
        rep = train(cfg, scenarios=scen, out_dir=args.out, progress=say)
    except (TestScenarioError, ScenarioError, ValueError, FileNotFoundError) as exc:
        print(f"gt-fdi train: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(format_summary(rep))
    if args.report:
        Path(args.report).write_text(json.dumps(dataclasses.asdict(rep), indent=1,
                                                default=str) + "\n")
    return 0


def _models() -> Path:
    from gt_fdi.paths import models_dir
    return models_dir()


def _gain(text: str) -> float:
    """A noise gain from the command line: a number above 0."""
    try:
        g = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a noise gain must be a number, got {text!r}") from None
    if not g > 0:
        raise argparse.ArgumentTypeError(f"a noise gain must be > 0, got {text}")
    return g


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``train`` parser."""
    p = subparsers.add_parser(
        "train",
        help="regenerate the residual banks, thresholds and classifier in models/",
        description="Generate the identification data (scenarios/ident), train the NNARX MLP "
        "bank (Levenberg-Marquardt, neuron sweep 1-15) and the ARX baseline, set the "
        "thresholds mu +- beta*sigma on unseen fault-free runs, choose the prediction mode on "
        "validation fault runs, train the fault classifier, and write models/ (see "
        "docs/method.md). Scenarios with role 'test' are refused. Exit status: 0 ok, 2 bad "
        "input.",
    )
    p.add_argument("--quick", action="store_true",
                   help="the paper's neuron counts instead of the sweep, short classifier run "
                   "(under a minute)")
    p.add_argument("--out", default=None,
                   help="output directory (default: the project's models/; with --data-only: "
                   "ident_data/)")
    p.add_argument("--seed", type=int, default=0, help="seed of the weight initialisation")
    p.add_argument("--data-only", action="store_true",
                   help="only generate the identification data and write it to --out")
    p.add_argument("--scenarios", default=None,
                   help="directory of identification scenario files (default scenarios/ident)")
    p.add_argument("--beta", type=float, default=None, help="default beta stored (default 2)")
    p.add_argument("--mode", choices=("auto", "one_step", "free_run"), default="auto",
                   help="default prediction mode (auto: decide on the validation fault runs)")
    p.add_argument("--no-classifier", action="store_true", help="skip the classifier")
    p.add_argument("--isolator-only", action="store_true",
                   help="only the default isolator (models/isolator.json) on the bank already in "
                   "--out (default models/), from scenarios/isolation/ train and validation")
    p.add_argument("--noise-gains", type=_gain, nargs="+", default=None, metavar="GAIN",
                   help="with --isolator-only: the noise gains training fits at, the first by "
                   "the episode rule on validation kept (default 1; docs/isolation.md, "
                   "'Noise widening')")
    p.add_argument("--max-duration", type=int, default=None,
                   help="cap every scenario at this many samples (smoke tests)")
    p.add_argument("--report", default=None, help="also write the full report as JSON here")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)
