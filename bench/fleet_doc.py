"""The figures of ``bench/bench_fleet.py`` (``bench/results/fleet.json``): the goal checks and
the block of docs/fleet.md between ``<!-- fleet-bench:begin -->`` and ``<!-- fleet-bench:end -->``
(no ROS here: a test compares the document with the JSON)."""

from __future__ import annotations

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "fleet.md"
RESULT = ROOT / "bench" / "results" / "fleet.json"
NAME = "fleet-bench"


def summary(r: dict) -> dict:
    """The goals' figures: lost samples, latency ratio to the single-turbine graph, ingest
    ratio to the bare subscriber's lossless rate, memory per turbine and its trend."""
    s: dict = {}
    bare = r.get("bare", {}).get("lossless_hz")
    base = r.get("baseline", {}).get("latency", {}).get("p99_ms")
    f = r.get("fleet")
    if bare is not None:
        s["bare_lossless_hz"] = bare
    if base is not None:
        s["single_p99_ms"] = base
    if f:
        s.update({"turbines": f["turbines"], "sites": f["sites"], "minutes": f["wall_s"] / 60,
                  "measured": f["measured"], "decided": f["decided"], "lost": f["lost"],
                  "fleet_p50_ms": f["latency"]["p50_ms"], "fleet_p99_ms": f["latency"]["p99_ms"],
                  "ingest_per_s": f["ingest_per_s"], "measured_per_s": f["measured_per_s"],
                  "behind_at_stop": f["at_stop"]["measured"] - f["at_stop"]["decided"],
                  "fdi_kb_per_turbine": f["fdi_kb_per_turbine"]})
        fdi = {k: m for k, m in f["memory"].items() if "fleet_fdi_node" in k}
        slopes = [m["slope_kb_per_hour"] for m in fdi.values()
                  if m["slope_kb_per_hour"] is not None]
        s["fdi_slope_kb_per_hour_per_turbine"] = (sum(slopes) / f["turbines"] if slopes
                                                  else None)
        trace = f["memory_trace"]
        fdi_trace = [[v for v in trace[k] if v is not None] for k in fdi]
        if all(len(v) >= 3 for v in fdi_trace) and fdi_trace:
            half = [(v[len(v) // 2] - v[0], v[-1] - v[len(v) // 2]) for v in fdi_trace]
            s["fdi_growth_kb_per_turbine"] = [sum(h[i] for h in half) / f["turbines"]
                                              for i in (0, 1)]
        if base and f["latency"]["p99_ms"] is not None:
            s["p99_ratio"] = f["latency"]["p99_ms"] / base
        if bare:
            s["ingest_ratio"] = f["ingest_per_s"] / bare
    lock = r.get("fleet_lockstep")
    if lock:
        s["lockstep_lost"] = lock["lost"]
        s["lockstep_p99_ms"] = lock["latency"]["p99_ms"]
        if base and lock["latency"]["p99_ms"] is not None:
            s["lockstep_p99_ratio"] = lock["latency"]["p99_ms"] / base
    return s


def _sampled(f: dict) -> str:
    """How the run's simulator sampled the sites (runs before the option: at once)."""
    if f.get("sites_sampled", "at once") == "at once":
        return "every site sampled at the same instant"
    return (f"the sites sampled at instants spread over the sample period (site j of "
            f"{f['sites']} at j/{f['sites']} of it)")


def _lockstep(r: dict) -> list[str]:
    """The comparison run with every site sampled at once (runs that made one)."""
    lock, s = r.get("fleet_lockstep"), r["summary"]
    if not lock:
        return []
    return [f"- The same fleet with every site sampled at the same instant "
            f"(`stagger_sites:=false`, {lock['wall_s'] / 60:.1f} min after the run above, "
            f"latency after its first {lock['warmup_s']:g} s, {lock['latency']['count']:,} site "
            f"arrays): {lock['decided']:,} of {lock['measured']:,} turbine-samples decided (lost "
            f"{lock['lost']:,}), latency p50 {_f(lock['latency']['p50_ms'])} ms, p99 "
            f"{_f(lock['latency']['p99_ms'])} ms = {_f(s.get('lockstep_p99_ratio'), '.2f')}× the "
            f"single-turbine graph's p99."]


def _f(v, fmt: str = ".1f") -> str:
    return "-" if v is None else format(v, fmt)


def _growth(s: dict, half: int) -> str:
    g = s.get("fdi_growth_kb_per_turbine")
    return "-" if g is None else f"{g[half]:.2f}"


def _goals(s: dict) -> str:
    def met(ok: bool) -> str:
        return "met" if ok else "not met"

    out = [f"no lost sample {met(s['lost'] == 0)} ({s['lost']:,} lost)"]
    if "p99_ratio" in s:
        out.append(f"p99 latency ≤ 2× the single-turbine graph's {met(s['p99_ratio'] <= 2)} "
                   f"({s['p99_ratio']:.2f}×)")
    if "ingest_ratio" in s:
        out.append(f"ingest ≥ 0.8× the bare lossless rate {met(s['ingest_ratio'] >= 0.8)} "
                   f"({s['ingest_ratio']:.2f}×)")
    return "; ".join(out)


#: the stages of bench_fleet.STAGES, as the block names them
STAGE_NAMES = {
    "sim_late": "simulator publishing late (publish time minus stamp, less its median)",
    "sim_to_decision": "simulator publish to the FDI's fault array publish (transport in, "
                       "queue, compute)",
    "decision_to_probe": "fault array publish to its receipt at the probe",
    "probe_decision_queue": "probe: fault array receipt to its callback",
    "measurement_to_probe": "simulator publish to the measurement's receipt at the probe",
    "probe_measurement_queue": "probe: measurement receipt to its callback",
}


def _callback(f: dict) -> str:
    cb = f.get("latency_callback")
    if not cb:
        return ""
    return (f" (between the probe's callbacks instead of the middleware's receive times: p50 "
            f"{_f(cb['p50_ms'])} ms, p99 {_f(cb['p99_ms'])} ms)")


def _stages(f: dict) -> list[str]:
    """The stage breakdown of the fleet's latency (runs that recorded it)."""
    st = f.get("stages")
    if not st:
        return []
    out = [f"- Where the latency goes ({st['count']:,} site arrays; the tail = the "
           f"{st['tail_count']:,} whose latency is at or above its p99, "
           f"{st['total']['p99_ms']:.1f} ms): time of each stage in ms.", "",
           "| stage | p50 | p99 | mean over the tail |", "|---|---|---|---|"]
    for key, name in STAGE_NAMES.items():
        v = st[key]
        out.append(f"| {name} | {v['p50_ms']:.1f} | {v['p99_ms']:.1f} | "
                   f"{v['tail_mean_ms']:.1f} |")
    return out


def render(r: dict) -> str:
    """The docs/fleet.md block for one run."""
    s = r["summary"]
    la = r.get("load_average", {})
    lines = [f"Run: `{r['command']}` on {r['cpus']} cores, load average "
             f"{la['start'][0]:.1f} at the start and {la['end'][0]:.1f} at the end.", ""]
    if "bare" in r:
        rates = ", ".join(f"{x['rate_hz']:,}/s lost {x['lost']:,} of {x['sent']:,}"
                          for x in r["bare"]["rates"])
        lines += [f"- Bare rclpy subscriber across processes ({r['bare']['seconds_per_rate']:g} s "
                  f"per rate): {rates}; lossless up to {s['bare_lossless_hz']:,} messages/s "
                  f"(at most {r['bare']['received_max_per_s']:,.0f} received per second at any "
                  f"rate).", ""]
    if "baseline" in r:
        b = r["baseline"]
        lines += [f"- Single-turbine graph (three processes, 12.5 Hz, {b['seconds']:g} s): "
                  f"{b['latency']['count']:,} of {b['measurements']:,} measurements decided, "
                  f"latency p50 {_f(b['latency']['p50_ms'])} ms, p99 "
                  f"{_f(b['latency']['p99_ms'])} ms.", ""]
    if "fleet" in r:
        f = r["fleet"]
        behind = f["at_stop"]["measured"] - f["at_stop"]["decided"]
        lines += [
            f"- Fleet `{f['fleet']}`: {f['turbines']:,} turbines in {f['sites']} site processes "
            f"for {f['wall_s'] / 60:.1f} min, {_sampled(f)}; the simulator published "
            f"{f['measured_per_s']:,.0f} turbine-samples/s (12.5 Hz × {f['turbines']:,} = "
            f"{12.5 * f['turbines']:,.0f}/s). {f['decided']:,} of {f['measured']:,} "
            f"turbine-samples measured were decided (lost {f['lost']:,}); when the simulator "
            f"stopped, {behind:,} were still to be decided (the last decision came "
            f"{f['drain_s']:g} s later).",
            f"- Latency (samples measured after the first {f['warmup_s']:g} s, "
            f"{f['latency']['count']:,} site arrays): p50 {_f(f['latency']['p50_ms'])} ms, p99 "
            f"{_f(f['latency']['p99_ms'])} ms = {_f(s.get('p99_ratio'), '.2f')}× the "
            f"single-turbine graph's p99{_callback(f)}. Ingest {f['ingest_per_s']:,.0f} decided "
            f"turbine-samples/s = {_f(s.get('ingest_ratio'), '.2f')}× the bare lossless "
            f"message rate.",
            f"- Memory: the FDI processes hold {f['fdi_kb_per_turbine']:.1f} kB per turbine at "
            f"the end (with each process's fixed cost: Python, rclpy, torch, models); they grew "
            f"by {_growth(s, 0)} kB per turbine over the first half of the run and "
            f"{_growth(s, 1)} kB per turbine over the second (least-squares trend after the "
            f"first 10 %: {_f(s.get('fdi_slope_kb_per_hour_per_turbine'), '.1f')} kB per "
            f"turbine per hour).",
            *_lockstep(r),
            *_stages(f),
            "", "Goals (issue): " + _goals(s) + ".",
            "", "| process | RSS first | RSS last | RSS peak | slope |", "|---|---|---|---|---|"]
        for k, m in f["memory"].items():
            lines.append(f"| {k} | {_f((m['first_kb'] or 0) / 1024)} MB | "
                         f"{_f((m['last_kb'] or 0) / 1024)} MB | {_f((m['peak_kb'] or 0) / 1024)} "
                         f"MB | {_f(m['slope_kb_per_hour'], '.0f')} kB/h |")
    return "\n".join(lines).rstrip() + "\n"


def _pattern() -> re.Pattern:
    return re.compile(rf"(<!-- {NAME}:begin -->\n)(.*?)(<!-- {NAME}:end -->)", re.S)


def block(text: str | None = None) -> str:
    """The block as it stands in docs/fleet.md."""
    m = _pattern().search(DOC.read_text() if text is None else text)
    if not m:
        raise LookupError(f"docs/fleet.md has no {NAME} block")
    return m.group(2)


def update(r: dict | None = None) -> None:
    """Rewrite the block from ``r`` (default: the committed bench/results/fleet.json)."""
    r = json.loads(RESULT.read_text()) if r is None else r
    text = DOC.read_text()
    block(text)
    DOC.write_text(_pattern().sub(lambda m: m.group(1) + render(r) + m.group(3), text))
