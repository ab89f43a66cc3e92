"""``gt-fdi bags``: regenerate the recorded fault runs in ``bags/`` from the live graph.

One bag per built-in scenario (fault-free and f1-f4 at nominal size): the four installed
executables run as processes exactly as in ``gt-fdi demo`` (recorder, classifier, residual
node, simulator with /clock; ``use_sim_time`` on the others; the graph parameter file of
:data:`gt_fdi.graph.GRAPH`), in the fixed namespace
``/gt_fdi`` and a private ROS domain, recording every contract topic with zstd chunks. A run
is kept only if every data topic holds one message per sample, 0..N-1; otherwise it is
recorded again. The table in ``bags/README.md`` between the ``bags:begin``/``bags:end``
markers is then rewritten from the bags themselves (:mod:`gt_fdi.runlog`; the metrics of
``docs/evaluation.md``).
"""

from __future__ import annotations

import json
import os
import random
import re
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gt_fdi import FAULT_LABELS
from gt_fdi.ament import AmentLookupError
from gt_fdi.bag import BagReader, BagReadError
from gt_fdi.commands.demo import summarize
from gt_fdi.graph import GRAPH
from gt_fdi.launch import Graph, run_recorded
from gt_fdi.paths import bags_dir
from gt_fdi.runlog import load_run
from gt_fdi.scenario import Scenario, ScenarioError, builtin_dir, load_scenario

NAMESPACE = "/gt_fdi"
#: (bag stem, scenario file in scenarios/)
RUNS = (
    ("fault_free", "fault_free.toml"),
    ("f1_compressor_contamination", "f1_nominal.toml"),
    ("f2_thermocouple_drift", "f2_nominal.toml"),
    ("f3_turbine_seal_damage", "f3_nominal.toml"),
    ("f4_fuel_actuator_friction", "f4_nominal.toml"),
)
#: recorded topics, relative to NAMESPACE. gt/fault_truth comes before gt/measurements: the
#: recorder subscribes in this order and the simulator starts once gt/measurements has its
#: subscribers, so the truth subscription already exists when sample 0 goes out.
TOPICS = ("gt/fault_truth", "gt/measurements", "fdi/residuals", "fdi/fault", "/diagnostics")
DATA_TOPICS = ("gt/measurements", "gt/fault_truth", "fdi/residuals", "fdi/fault")
COLUMNS = ("gt/measurements", "gt/fault_truth", "fdi/residuals", "fdi/fault", "/diagnostics")
BEGIN, END = "<!-- bags:begin -->", "<!-- bags:end -->"
ATTEMPTS = 3


@dataclass
class Outcome:
    ok: bool
    reason: str = ""


# ------------------------------------------------------------------ scenario with a duration

def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def scenario_toml(scen: Scenario) -> str:
    """TOML text of a scenario (its canonical mapping: top-level keys, then one table each)."""
    d = scen.to_dict()
    lines = [f"{k} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()
                                       if vv is not None]
    return "\n".join(lines) + "\n"


def with_duration(scen: Scenario, duration: int) -> Scenario:
    d = scen.to_dict()
    d["duration"] = duration
    return Scenario.from_dict(d, source=scen.source)


# ------------------------------------------------------------------ one live run

def record_live(scen_path: Path, scen: Scenario, bag: Path, speed: float, log_dir: Path,
                env: dict[str, str]) -> Outcome:
    """Run the graph of ``gt-fdi demo`` (:func:`gt_fdi.launch.run_recorded`) on the scenario
    and record ``TOPICS`` to ``bag``."""
    plan = GRAPH.plan({"namespace": NAMESPACE, "use_sim_time": "true", "simulator": "true",
                       "scenario": str(scen_path.resolve()), "speed": repr(speed)}, env)
    with Graph(NAMESPACE, log_dir=log_dir, env=env) as g:
        run = run_recorded(g, plan, {"output": str(bag), "overwrite": True,
                                     "compression": "zstd", "topics": list(TOPICS)},
                           duration=scen.duration, speed=speed,
                           sim_params={"wait_for_subscribers": 2})
    if not run.up:
        return Outcome(False, "the FDI nodes did not come up within 90 s")
    if run.sim_status != 0:
        return Outcome(False, f"the simulator did not finish cleanly (status {run.sim_status})")
    if run.dead:
        return Outcome(False, ", ".join(f"{p.name} exited with {p.popen.returncode}"
                                        for p in run.dead))
    return Outcome(True)


def check_complete(bag: Path, duration: int) -> Outcome:
    """The bag reads strictly and every data topic holds samples 0..duration-1 once each,
    logged at plant (sim) time."""
    try:
        return _check_complete(bag, duration)
    except BagReadError as exc:
        return Outcome(False, f"the bag does not read back: {exc}")


def _check_complete(bag: Path, duration: int) -> Outcome:
    with BagReader(bag) as r:
        names = {t.name: t for t in r.topics}
        for rel in DATA_TOPICS:
            topic = f"{NAMESPACE}/{rel}"
            if topic not in names:
                return Outcome(False, f"{topic} was not recorded")
            if names[topic].message_count != duration:
                return Outcome(False, f"{topic}: {names[topic].message_count} of {duration} "
                                      "messages")
        late = [m.topic for m in r.messages(topics=[f"{NAMESPACE}/{t}" for t in DATA_TOPICS])
                if m.log_time_ns == 0]
        if late:
            return Outcome(False, f"{len(late)} data messages logged before the first /clock")
    log = load_run(bag)
    for kind in ("measurements", "truth", "residuals", "faults"):
        if log[kind]["sample"].tolist() != list(range(duration)):
            return Outcome(False, f"{kind}: samples are not 0..{duration - 1}")
    return Outcome(True)


# ------------------------------------------------------------------ README table

def describe(bag: Path, scen: Scenario) -> dict:
    """What the README says about one bag, all read from the bag except seed and ramp."""
    with BagReader(bag) as r:
        counts = {t.name.removeprefix(NAMESPACE + "/"): t.message_count for t in r.topics}
        lo, hi = r.time_range_ns() or (0, 0)
    log = load_run(bag)
    s = summarize(log)
    t, f = log["truth"], log["faults"]
    on = t["fault"] != 0 if len(t.get("fault", ())) else []
    size = float(t["size"][on][0]) if len(on) and on.any() else 0.0
    k0 = log.inception
    first_correct = None
    if k0 is not None and log.count("faults"):
        hit = np.flatnonzero((f["sample"] >= k0) & (f["fault"] == log.fault))
        first_correct = int(f["sample"][hit[0]]) if len(hit) else None
    # fault-free: the share of samples with a decision other than none (false isolations)
    false_iso = (float(np.mean(f["fault"] != 0)) if not log.fault and log.count("faults")
                 else None)
    return {"bag": bag.name, "scenario": scen.name, "seed": scen.seed,
            "fault": FAULT_LABELS[log.fault], "code": log.fault, "size": size,
            "ramp": scen.fault.ramp if log.fault else None, "inception": log.inception,
            "counts": counts, "bytes": bag.stat().st_size, "span_s": (hi - lo) / 1e9,
            "first_correct": first_correct, "false_isolations": false_iso,
            **{k: s.get(k) for k in ("detected_at", "confirmed_at", "far", "tdr",
                                     "isolated_fault", "isolated_correctly_from",
                                     "isolation_accuracy", "correct")}}


def _fmt(v, pct: bool = False) -> str:
    if v is None:
        return "–"
    if pct:
        return f"{100 * v:.1f} %"
    return str(v)


def render_table(rows: list[dict]) -> str:
    cols = " | ".join(f"`{c}`" for c in COLUMNS)
    out = ["Contents (message counts per topic, relative to the namespace `/gt_fdi`):", "",
           f"| bag | scenario | seed | fault | inception | {cols} | size |",
           "|---|---|---|---|---|" + "---:|" * len(COLUMNS) + "---:|"]
    for r in rows:
        fault = ("none" if not r["code"] else
                 f"f{r['code']} {r['fault']}, {r['size']:g}× nominal, ramp {r['ramp']}")
        counts = " | ".join(str(r["counts"].get(c, 0)) for c in COLUMNS)
        out.append(f"| `{r['bag']}` | {r['scenario']} | {r['seed']} | {fault} | "
                   f"{_fmt(r['inception'])} | {counts} | {r['bytes'] / 1024:.0f} KiB |")
    out += ["", "What happens when (sample numbers k from 0; metrics of `docs/evaluation.md` "
            "over the `ready` samples of the recorded `fdi/residuals` and `fdi/fault`; the "
            "isolated fault is the recorded `fdi/fault` decision):", "",
            "| bag | inception | first detection | confirmed detection (10 in a row) | FAR | TDR "
            "| first correct isolation | isolated correctly from (and to the end) | "
            "isolation accuracy (detected samples) | class held at the end |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        if r["code"]:
            iso = (f"{_fmt(r['first_correct'])} | {_fmt(r['isolated_correctly_from'])} | "
                   f"{_fmt(r['isolation_accuracy'], True)} | {_fmt(r['isolated_fault'])}")
        else:  # no fault to isolate: how often a false alarm produced a fault class
            iso = (f"– | – | – | none; another decision on "
                   f"{_fmt(r['false_isolations'], True)} of the samples (the false alarms)")
        out.append(f"| `{r['bag']}` | {_fmt(r['inception'])} | {_fmt(r['detected_at'])} | "
                   f"{_fmt(r['confirmed_at'])} | {_fmt(r['far'], True)} | "
                   f"{_fmt(r['tdr'], True)} | {iso} |")
    total = sum(r["bytes"] for r in rows)
    out += ["", f"{len(rows)} bags, {total / 1024:.0f} KiB in all; each covers "
            f"{max((r['span_s'] for r in rows), default=0):.0f} s of plant time."]
    return "\n".join(out)


def update_readme(readme: Path, table: str) -> None:
    text = readme.read_text() if readme.exists() else "# bags/\n"
    block = f"{BEGIN}\n{table}\n{END}"
    if BEGIN in text and END in text:
        text = re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda _: block, text,
                      flags=re.S)
    else:
        text = text.rstrip("\n") + f"\n\n## The recorded runs\n\n{block}\n"
    readme.write_text(text)


# ------------------------------------------------------------------ command

def register(sub) -> None:
    p = sub.add_parser("bags", help="regenerate the recorded fault runs in bags/",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--out", help="output folder (default: the project's bags/)")
    p.add_argument("--speed", type=float, default=10.0,
                   help="rate factor over real time (default 10; 1 = 12.5 Hz)")
    p.add_argument("--duration", type=int, default=None,
                   help="samples per run (default: the scenario's, 2000)")
    p.add_argument("--only", nargs="+", choices=[n for n, _ in RUNS], metavar="BAG",
                   help="re-record only these bags (the README table still lists all)")
    p.add_argument("--readme-only", action="store_true",
                   help="record nothing: rewrite the README table from the bags in --out")
    p.set_defaults(func=main)


def main(args) -> int:
    if not 0.01 <= args.speed <= 1000:
        print("gt-fdi bags: --speed must be in [0.01, 1000]")
        return 2
    out = Path(args.out) if args.out else bags_dir()
    out.mkdir(parents=True, exist_ok=True)
    scenarios: dict[str, tuple[Path, Scenario]] = {}
    work = Path(tempfile.mkdtemp(prefix="gt-fdi-bags-"))
    try:
        for name, file in RUNS:
            path = builtin_dir() / file
            scen = load_scenario(path)
            if args.duration is not None:
                scen = with_duration(scen, args.duration)
                path = work / file
                path.write_text(scenario_toml(scen))
                if load_scenario(path).to_dict() != scen.to_dict():
                    raise ScenarioError("<file>", f"could not write {path} faithfully")
            scenarios[name] = (path, scen)
    except ScenarioError as exc:
        print(f"gt-fdi bags: {exc}")
        return 2
    if args.readme_only:
        return _write_readme(out, scenarios, [])
    env = dict(os.environ)
    # a private domain unless the caller chose one: no foreign /diagnostics in the bags
    env.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 101)))
    logs = Path(os.environ.get("GT_FDI_ROOT", ".")) / "runs" / time.strftime(
        "bags-%Y%m%d-%H%M%S")
    print(f"recording into {out} (namespace {NAMESPACE}, ROS domain {env['ROS_DOMAIN_ID']}, "
          f"{args.speed:g}x; node logs in {logs})")
    failed = []
    for name, _ in RUNS:
        if args.only and name not in args.only:
            continue
        path, scen = scenarios[name]
        bag = out / f"{name}.mcap"
        raw = work / f"{name}.raw.mcap"
        for attempt in range(1, ATTEMPTS + 1):
            t0 = time.monotonic()
            try:
                res = record_live(path, scen, raw, args.speed, logs / f"{name}-{attempt}", env)
            except AmentLookupError as exc:
                print(f"gt-fdi bags: {exc}")
                return 2
            if res.ok:
                res = check_complete(raw, scen.duration)
            status = "ok" if res.ok else f"rejected: {res.reason}"
            print(f"  {name}: attempt {attempt}, {time.monotonic() - t0:.0f} s, {status}")
            if res.ok:
                break
        else:
            failed.append(name)
            continue
        shutil.move(raw, bag)  # the work folder may be on another file system
        print(f"  {name}: wrote {bag} ({bag.stat().st_size / 1024:.0f} KiB)")
    for f in work.iterdir():
        f.unlink()
    work.rmdir()
    return _write_readme(out, scenarios, failed, logs)


def _write_readme(out: Path, scenarios: dict[str, tuple[Path, Scenario]], failed: list[str],
                  logs: Path | None = None) -> int:
    rows = [describe(out / f"{n}.mcap", scenarios[n][1]) for n, _ in RUNS
            if (out / f"{n}.mcap").exists()]
    table = render_table(rows)
    update_readme(out / "README.md", table)
    print(f"\nupdated {out / 'README.md'}:\n\n{table}")
    if failed:
        print(f"\ngt-fdi bags: no complete recording of {', '.join(failed)} after "
              f"{ATTEMPTS} attempts; logs in {logs}")
        return 1
    return 0
