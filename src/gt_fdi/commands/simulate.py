"""``gt-fdi simulate SCENARIO --out FILE``: run one scenario through the plant simulator and
write every signal, the internal state and the fault truth per sample (CSV, or ``.npz``)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gt_fdi.scenario import Scenario, ScenarioError, builtin_dir, load_scenario


def _resolve(name: str) -> Path:
    path = Path(name)
    if path.exists() or path.suffix:
        return path
    builtin = builtin_dir() / f"{name}.toml"
    return builtin if builtin.exists() else path


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command; returns the exit status."""
    from gt_fdi.plant import PlantEnvelopeError, Simulator

    try:
        scenario = load_scenario(_resolve(args.scenario))
        if args.duration is not None:
            scenario = Scenario.from_dict({**scenario.to_dict(), "duration": args.duration},
                                          source=scenario.source)
    except ScenarioError as exc:
        print(f"gt-fdi simulate: {exc}", file=sys.stderr)
        return 2
    if args.twin:
        scenario = scenario.twin()
    t0 = time.perf_counter()
    status = 0
    try:
        sim = Simulator(scenario, noise=not args.no_noise)
    except PlantEnvelopeError as exc:
        print(f"gt-fdi simulate: {exc}", file=sys.stderr)
        return 3
    try:
        result = sim.run()
    except PlantEnvelopeError as exc:
        print(f"gt-fdi simulate: {exc}", file=sys.stderr)
        result, status = exc.result, 3
    wall = time.perf_counter() - t0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if result is not None:
        result.save(out)
    if not args.quiet:
        n = 0 if result is None else len(result)
        print(f"{scenario.name}: {n} samples ({n * sim.params.ts:.1f} s simulated) in "
              f"{wall * 1e3:.1f} ms -> {out}")
    return status


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` parser."""
    p = subparsers.add_parser(
        "simulate",
        help="run a scenario through the plant simulator",
        description="Run a scenario file (or the name of a built-in one, e.g. f1_nominal) and "
        "write all signals, internal state and fault truth per sample. Units are in the CSV "
        "header (name[unit]); see docs/plant.md. Exit status: 0 ok, 2 bad scenario, 3 plant "
        "left its envelope (the valid samples before it are written).",
    )
    p.add_argument("scenario", help="scenario TOML file or built-in scenario name")
    p.add_argument("--out", required=True, help="output file: .csv (default) or .npz")
    p.add_argument("--no-noise", action="store_true", help="switch sensor noise off")
    p.add_argument("--twin", action="store_true",
                   help="run the fault-free, noise-free twin of the scenario instead")
    p.add_argument("--duration", type=int, default=None, help="override duration (samples)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)
