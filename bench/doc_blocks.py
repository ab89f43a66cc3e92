"""The generated figure blocks of docs/robustness.md, rendered from the JSON the benchmarks
write into bench/results/ (no ROS here: tests check the document against the JSON).

A block sits between ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->``; :func:`update`
replaces its content, :func:`block` reads it back.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "robustness.md"
RESULTS = ROOT / "bench" / "results"


def _mb(kb: float | None) -> str:
    return "-" if kb is None else f"{kb / 1024:.1f}"


def node_rate_block(r: dict) -> str:
    """Sustainable rate of each FDI node from ``bench_residual_node.py --json``."""
    rows = ["| node | cost per message | bare relay | ratio | sustainable rate |",
            "|---|---|---|---|---|"]
    for node, v in r["nodes"].items():
        rows.append(f"| fdi_{node}_node | {v['us_per_message']:.0f} µs | "
                    f"{v['relay_us_per_message']:.0f} µs | {v['ratio']:.2f} | "
                    f"{v['rate_hz']:.0f} messages/s ({v['rate_hz'] / 12.5:.0f}× real time) |")
    return "\n".join([
        f"Measured by `{_command(r)}` ({r['messages']} messages per pass, median of "
        f"{r['repeats']} passes, each node alternated with the relay in one executor):", "",
        *rows])


def _command(r: dict) -> str:
    return r["command"].replace(str(ROOT) + "/", "")


def soak_block(r: dict) -> str:
    """Figures of one soak run (``bench/soak.py --publish``)."""
    la = r.get("load_average", {})
    lines = [f"Run: `{_command(r)}` — {r['samples']:,} samples = {r['plant_hours']:g} h of "
             f"plant time at {r['speed']:g}× real time ({r['message_rate_hz']:.0f} samples/s) "
             f"in {r['wall_s'] / 60:.0f} min of wall time"
             + (f", load average {la['start'][0]:.1f} at the start and {la['end'][0]:.1f} at the "
                "end on 2 cores." if la else ".")]
    if r.get("probes"):
        probes = ", ".join(f"{p['speed']:g}× lost {p['lost_total']} of {3 * p['samples']}"
                           for p in r["probes"])
        lines += ["", f"Speed probe ({r['probes'][0]['samples']:,} samples each, three hops): "
                  f"{probes}; the soak ran at the fastest lossless one."]
    lines += ["", "| topic | messages out | messages in | lost |", "|---|---|---|---|"]
    for t, v in r["topics"].items():
        lines.append(f"| `{t}` | {v['out']:,} | {v['in']:,} | {v['lost']:,} |")
    lines += ["", "| node | RSS first | RSS last | RSS peak | slope (after the first 10 %) |",
              "|---|---|---|---|---|"]
    for k, m in r["memory"].items():
        s = m["slope_kb_per_plant_hour"]
        lines.append(f"| {k} | {_mb(m['first_kb'])} MB | {_mb(m['last_kb'])} MB | "
                     f"{_mb(m['peak_kb'])} MB | "
                     + ("-" if s is None else f"{s:+.1f} kB per plant hour") + " |")
    codes = ", ".join(f"{k} {v}" for k, v in r["exit_codes"].items())
    own = ", ".join(f"{k} {c['lost']:,} (in {c['gaps']:,} jumps)"
                    for k, c in r["node_counts"].items())
    lines += ["", f"Lost as the nodes counted it themselves (`lost` on `/diagnostics`): {own}."]
    lines += ["", f"Lost in total: {r['lost_total']:,} of "
              f"{sum(v['out'] for v in r['topics'].values()):,} messages. Exit status after "
              f"SIGINT at the end: {codes}; tracebacks: {len(r['tracebacks'])}."]
    return "\n".join(lines)


def probe_block(r: dict) -> str:
    """Loss against speed from ``bench/soak.py --probe-only``."""
    la = r.get("load_average_probe_start")
    lines = [f"Run: `{_command(r)}` ({r['probes'][0]['samples']:,} samples per speed, load "
             f"average {la[0]:.1f} at the start on 2 cores):" if la else f"Run: `{_command(r)}`:",
             "", "| speed | samples/s reached | messages lost (of three hops) |", "|---|---|---|"]
    for p in r["probes"]:
        lines.append(f"| {p['speed']:g}× | {p['message_rate_hz']:.0f} | {p['lost_total']:,} of "
                     f"{3 * p['samples']:,} |")
    fastest = r.get("fastest_lossless_probe")
    lines += ["", f"Fastest lossless speed in this probe: {fastest:g}×." if fastest
              else "No probed speed was lossless."]
    return "\n".join(lines)


RENDER = {"node-rate": (node_rate_block, "node_rate.json"), "soak": (soak_block, "soak.json"),
          "soak-probe": (probe_block, "soak_probe.json")}


def render(name: str) -> str:
    fn, file = RENDER[name]
    return fn(json.loads((RESULTS / file).read_text()))


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- {name}:begin -->)\n(.*?)\n?(<!-- {name}:end -->)", re.S)


def block(name: str, doc: Path = DOC) -> str:
    m = _pattern(name).search(doc.read_text())
    if not m:
        raise ValueError(f"{doc} has no block {name}")
    return m.group(2)


def publish(name: str, result: dict, doc: Path = DOC) -> None:
    """Write ``result`` to bench/results/ and regenerate the block ``name`` of the doc."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / RENDER[name][1]).write_text(json.dumps(result, indent=1) + "\n")
    text = doc.read_text()
    new, n = _pattern(name).subn(lambda m: f"{m.group(1)}\n{render(name)}\n{m.group(3)}", text)
    if n != 1:
        raise ValueError(f"{doc} has no block {name}")
    doc.write_text(new)
