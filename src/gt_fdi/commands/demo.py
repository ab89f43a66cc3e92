"""``gt-fdi demo``: the main job. Runs the live graph (simulator, residual and classifier
nodes, recorder) on a fault scenario with the shipped models, faster than real time with
/clock, then prints a summary of the run and writes a plot. The graph is
:data:`gt_fdi.graph.GRAPH`, started with the arguments ``ros2 launch gt_fdi_bringup
gt_fdi.launch.py use_sim_time:=true scenario:=... speed:=...`` would give it.

Everything the run produced goes to one folder (default ``runs/demo-<time>/``): the MCAP bag,
``summary.json``, ``plot.png`` and one log per node.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from pathlib import Path
from urllib.parse import quote

from gt_fdi import FAULT_LABELS
from gt_fdi.ament import AmentLookupError
from gt_fdi.graph import GRAPH
from gt_fdi.launch import DRAIN_TIMEOUT_S, REACH_TIMEOUT_S, Graph, run_recorded
from gt_fdi.metrics import detection_metrics, isolation_metrics
from gt_fdi.runlog import RunLog, load_run
from gt_fdi.scenario import ScenarioError, builtin_dir, load_scenario

DEFAULT_SCENARIO = "demo_f1.toml"


def summarize(log: RunLog) -> dict:
    """Fault injected, when it was detected and isolated, and whether correctly."""
    r, f = log["residuals"], log["faults"]
    k0, truth = log.inception, log.fault
    out = {"bag": str(log.path), "fault_injected": FAULT_LABELS[truth], "inception": k0,
           "measurements": log.count("measurements"), "residuals": log.count("residuals"),
           "isolations": log.count("faults")}
    if log.count("residuals"):
        det = r["detected"] & r["ready"]  # runlog arrays are sorted by sample
        base = int(r["sample"][0])
        m = detection_metrics(det, None if k0 is None else k0 - base, r["ready"])
        out.update({"far": m["far"], "tdr": m["tdr"],
                    "detected_at": None if m["delay"] is None else k0 + m["delay"],
                    "confirmed_at": (None if m["confirmed_delay"] is None
                                     else k0 + m["confirmed_delay"])})
    if log.count("faults"):
        base = int(f["sample"][0])
        iso = isolation_metrics(f["fault"], truth, f["detected"],
                                None if k0 is None else k0 - base)
        out.update({"isolated_fault": FAULT_LABELS.get(iso["isolated_fault"], "unknown"),
                    "isolation_accuracy": iso["isolation_accuracy"],
                    "isolated_correctly_from": (None if iso["correct_from"] is None
                                                else base + iso["correct_from"]),
                    "correct": iso["isolated_fault"] == truth})
    return out


def _print_summary(s: dict) -> None:
    def fmt(v):
        return "-" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v))

    print("\nrun summary")
    for key in ("fault_injected", "inception", "detected_at", "confirmed_at", "far", "tdr",
                "isolated_fault", "isolated_correctly_from", "isolation_accuracy", "correct",
                "measurements", "residuals", "isolations"):
        if key in s:
            print(f"  {key.replace('_', ' '):<24} {fmt(s[key])}")


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the live graph on a fault scenario and summarise it",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", help=f"scenario file (default: scenarios/{DEFAULT_SCENARIO})")
    p.add_argument("--speed", type=float, default=10.0,
                   help="rate factor over real time (default 10; 1 = 12.5 Hz)")
    p.add_argument("--models", default=None, help="model directory (default: shipped models)")
    p.add_argument("--out", help="output folder (default runs/demo-<time>)")
    p.add_argument("--live", action="store_true",
                   help="also serve the run to the Foxglove app (gt_fdi_ros foxglove_bridge, "
                        "namespace /gt_fdi as docs/foxglove/operator-layout.json expects) and "
                        "print the URL; --speed 1 shows it at plant rate")
    p.add_argument("--port", type=int, default=8765, help="--live WebSocket port (default 8765)")
    p.set_defaults(func=main)


def main(args) -> int:
    try:
        scen_path = Path(args.scenario) if args.scenario else builtin_dir() / DEFAULT_SCENARIO
        scen = load_scenario(scen_path)
    except ScenarioError as exc:
        print(f"gt-fdi demo: {exc}")
        return 2
    if not 0.01 <= args.speed <= 1000:
        print("gt-fdi demo: --speed must be in [0.01, 1000]")
        return 2
    root = Path(os.environ.get("GT_FDI_ROOT", "."))
    out = Path(args.out or root / "runs" / time.strftime("demo-%Y%m%d-%H%M%S"))
    out.mkdir(parents=True, exist_ok=True)
    bag = out / "run.mcap"
    ns = "/gt_fdi" if args.live else "/demo_" + uuid.uuid4().hex[:6]
    models = {"model_dir": str(Path(args.models).resolve())} if args.models else {}
    print(f"scenario {scen.name}: {scen.fault.label} at sample {scen.fault.inception}, "
          f"{scen.duration} samples ({scen.duration * 0.08:.0f} s plant time) at {args.speed:g}x")
    plan = GRAPH.plan({"namespace": ns, "use_sim_time": "true", "simulator": "true",
                       "scenario": str(scen_path.resolve()), "speed": repr(args.speed)})
    try:
        with Graph(ns, log_dir=out) as g:
            if args.live:
                g.start("foxglove_bridge", "gt_fdi_ros", "foxglove_bridge",
                        {"port": args.port, "use_sim_time": True})
                ws = f"ws://127.0.0.1:{args.port}"
                print(f"live: open https://app.foxglove.dev/?ds=foxglove-websocket&ds.url="
                      f"{quote(ws, safe='')} (or in Foxglove: Open connection, Foxglove "
                      f"WebSocket, {ws}); layout: docs/foxglove/operator-layout.json")
            run = run_recorded(g, plan, {"output": str(bag)}, duration=scen.duration,
                               speed=args.speed, fdi_params=models,
                               sim_params={"wait_for_subscribers": 3 if args.live else 2},
                               extra_subscribers=int(args.live))  # the viewer takes every topic
    except AmentLookupError as exc:
        print(f"gt-fdi demo: {exc}")
        return 2
    for p in run.dead:
        print(f"gt-fdi demo: {p.name} exited with {p.popen.returncode}:\n{p.tail()}")
    if not run.up:
        print(f"gt-fdi demo: the FDI nodes did not come up within 90 s; see the logs in {out}")
        return 1
    if not run.reached:
        rec_log = out / "recorder.log"
        print("gt-fdi demo: the FDI outputs did not report matching all their subscribers "
              f"(the recorder; the classifier on the residuals) within {REACH_TIMEOUT_S:g} s of "
              f"the recorder's subscribing; the bag may miss their first messages (see {rec_log})")
    if run.sim_status != 0:
        print(f"gt-fdi demo: the simulator did not finish cleanly (status {run.sim_status}); "
              f"see {out / 'gt_sim_node.log'}")
        return 1
    if not run.drained:
        print(f"gt-fdi demo: the recorder did not hold all {scen.duration} residuals and "
              f"decisions within {DRAIN_TIMEOUT_S:g} s of the simulator's end; the bag misses "
              f"the last of them (see the logs in {out})")
    from gt_fdi.plots import plot_run

    log = load_run(bag)
    summary = summarize(log)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    png = plot_run(log, out / "plot.png", title=f"{scen.name}: {scen.fault.label}")
    _print_summary(summary)
    print(f"\nbag      {bag}\nsummary  {out / 'summary.json'}\nplot     {png}\nlogs     {out}")
    return 0 if not run.dead else 1
