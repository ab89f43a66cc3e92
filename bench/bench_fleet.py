"""Fleet live on this host: turbines monitored, lost samples, latency, memory, in one run.

Three parts, one after the other in the same run (the same machine load):

(a) bare: a bare rclpy publisher process and a bare subscriber process exchange
    ``GasTurbineMeasurement`` messages (the nodes' data QoS: reliable, keep_last 200) at rising
    rates for ``--rate-seconds`` each; the highest rate with every message received is the bare
    subscriber's lossless rate across processes.
(c) baseline: the single-turbine graph (gt_sim_node, fdi_residual_node, fdi_classifier_node as
    processes, planned from ``gt_fdi.graph.GRAPH``) at 12.5 Hz for ``--baseline-seconds``.
(b) fleet: ``gt_fdi.fleet_graph.FLEET_GRAPH`` on ``--fleet`` (default the 1,000-turbine
    fleet, one FDI process per site) at 12.5 Hz for ``--minutes``. Every turbine-sample of every
    site's measurement array and fault array is counted (lost = measured - decided); the
    resident memory of every process is sampled every ``--sample-every`` s. The simulator
    samples the sites at instants spread over the sample period (its default); ``--lockstep``
    samples every site at once instead.
(d) with ``--lockstep-minutes M``, after (b): the same fleet for M minutes with every site
    sampled at once, for comparison (counts and latency).

Latency, in both (b) and (c), is measured in this process the same way: the middleware's
receive timestamp of the decision for sample k minus that of measurement k (the probe
subscribes to both topics; the timestamps are taken by the middleware's receive thread, so the
probe's own Python pauses do not enter; the latency between the probe's callbacks is kept as
``latency_callback``). The fleet's latency is also split into stages (:data:`STAGES`) from the
messages' source timestamps. Fleet ingest = decided turbine-samples per second, compared with
the bare lossless rate (messages per second). Writes ``bench/results/fleet.json`` (``--out``)
and, with ``--publish``, its block in docs/fleet.md.

Usage: nice -n 10 ./gt run python bench/bench_fleet.py [--minutes 10] [--publish]
       quick: ./gt run python bench/bench_fleet.py --minutes 1 --baseline-seconds 20
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import struct
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
RATES = (1250, 2500, 3750, 5000, 6250, 7500)


# ---------------------------------------------------------------------------- (a) bare rate
def role_pub(topic: str, rate: float, seconds: float) -> int:
    """Publish ``rate * seconds`` measurements on ``topic`` once a subscriber is matched."""
    import rclpy
    from gt_fdi_msgs.msg import GasTurbineMeasurement

    from gt_fdi_ros.topics import DATA_QOS

    rclpy.init()
    node = rclpy.create_node("bare_pub")
    pub = node.create_publisher(GasTurbineMeasurement, topic, DATA_QOS)
    deadline = time.monotonic() + 60
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(1.0)  # the subscriber's side of the match
    n = int(rate * seconds)
    msg = GasTurbineMeasurement(av=1.1, ff=0.5, qoc=10.0, toc=700.0, pocc=1.0e6, pccb=1.0e6)
    t0 = time.monotonic()
    for k in range(n):
        due = t0 + k / rate
        while (now := time.monotonic()) < due:
            time.sleep(min(due - now, 0.002))
        msg.sample = k
        pub.publish(msg)
    elapsed = time.monotonic() - t0
    time.sleep(2.0)  # reliable: let the last ones be acknowledged
    print(json.dumps({"sent": n, "elapsed_s": elapsed}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def role_sub(topic: str, idle: float) -> int:
    """Count distinct samples on ``topic`` until ``idle`` s pass without one (after the first)."""
    import rclpy
    from gt_fdi_msgs.msg import GasTurbineMeasurement

    from gt_fdi_ros.topics import DATA_QOS

    rclpy.init()
    node = rclpy.create_node("bare_sub")
    seen: set[int] = set()
    last = [time.monotonic() + 120.0]  # waiting for the first message at most 2 min

    def on_msg(m) -> None:
        seen.add(int(m.sample))
        last[0] = time.monotonic()

    node.create_subscription(GasTurbineMeasurement, topic, on_msg, DATA_QOS)
    while time.monotonic() - last[0] < idle:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"received": len(seen)}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _self(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, __file__, *args], stdout=subprocess.PIPE,
                            text=True, start_new_session=True)


def _last_json(p: subprocess.Popen, timeout: float) -> dict:
    try:
        out, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        out, _ = p.communicate()
    lines = [ln for ln in out.splitlines() if ln.startswith("{")]
    return json.loads(lines[-1]) if lines else {}


def bare_rates(rates, seconds: float) -> dict:
    """(a): loss of a bare subscriber process at each publishing rate."""
    rows = []
    for rate in rates:
        topic = f"/bare_{uuid.uuid4().hex[:8]}/m"
        sub = _self("--role", "sub", "--topic", topic)
        pub = _self("--role", "pub", "--topic", topic, "--rate", str(rate),
                    "--seconds", str(seconds))
        sent = _last_json(pub, seconds * 3 + 90)
        got = _last_json(sub, 30)
        row = {"rate_hz": rate, "sent": sent.get("sent", 0), "received": got.get("received", 0),
               "achieved_hz": (sent["sent"] / sent["elapsed_s"]) if sent.get("elapsed_s")
               else 0.0}
        row["lost"] = row["sent"] - row["received"]
        row["loss"] = row["lost"] / row["sent"] if row["sent"] else None
        rows.append(row)
        print(f"  bare {rate:6d}/s: sent {row['sent']}, received {row['received']}, "
              f"loss {100 * (row['loss'] or 0):.2f} % (publisher reached "
              f"{row['achieved_hz']:.0f}/s)", flush=True)
    lossless = 0
    for r in rows:  # the highest rate below which every rate lost nothing
        if r["sent"] and r["lost"] == 0:
            lossless = r["rate_hz"]
        else:
            break
    ceiling = max((r["received"] / seconds for r in rows), default=0.0)
    return {"seconds_per_rate": seconds, "rates": rows, "lossless_hz": lossless,
            "received_max_per_s": ceiling}


# ---------------------------------------------------------------------------- probes
def cdr_head(raw: bytes) -> tuple[int, int]:
    """(header stamp [ns], number of ids) of a serialized site array (measurement, fault or
    truth array: ``std_msgs/Header header`` then ``string[] ids``), read from its CDR bytes
    without deserializing the rest. The fleet probe takes its arrays raw so that it spends
    almost no processor time beside the processes it measures."""
    if len(raw) < 20 or raw[1] not in (0, 1):
        raise ValueError(f"not a CDR message ({len(raw)} bytes)")
    e = "<" if raw[1] == 1 else ">"
    sec, nsec, n = struct.unpack_from(e + "iII", raw, 4)
    off = 16 + n  # the frame_id's bytes, its NUL included; then 4-byte alignment of the body
    off = 4 + ((off - 4 + 3) & ~3)
    (count,) = struct.unpack_from(e + "I", raw, off)
    return sec * 1_000_000_000 + nsec, count


def listen_types(sites: list[str]) -> dict:
    """The fleet's other outputs by topic: the probe subscribes to them too."""
    from diagnostic_msgs.msg import DiagnosticArray
    from gt_fdi_msgs.msg import FleetStatus, ResidualsArray

    return {**{f"/{s}/fdi/residual_array": ResidualsArray for s in sites},
            **{f"/{s}/fleet/status": FleetStatus for s in sites},
            "/diagnostics": DiagnosticArray}


def listen_qos(topic: str):
    from gt_fdi_ros.topics import DATA_QOS

    return 100 if topic == "/diagnostics" else DATA_QOS


def counter(counts: dict[str, int], topic: str):
    def cb(_raw, _info) -> None:
        counts[topic] += 1
    return cb


def _percentiles(lat: list[float]) -> dict:
    a = np.asarray(lat, float) * 1e3
    if not a.size:
        return {"count": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
    return {"count": int(a.size), **_pct(a)}


class Probe:
    """A node in this process recording receive times of measurements and decisions."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, args=[])
        self.node = rclpy.create_node("bench_fleet_probe", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.02)

    def freeze(self) -> None:
        """Exempt this process's objects so far from garbage collection (no probe pauses)."""
        gc.collect()
        gc.freeze()

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def _rss_all(g, mem: dict[str, list]) -> None:
    from soak import rss_kb

    for name, p in g.procs.items():
        mem.setdefault(name, []).append(rss_kb(p.popen.pid))


def _memory(t: list[float], mem: dict[str, list]) -> dict:
    from soak import memory_summary

    out = {}
    for name, kb in mem.items():
        pts = [(a, b) for a, b in zip(t, kb, strict=True) if b is not None]
        s = memory_summary([p[0] / 3600 for p in pts], [p[1] for p in pts])
        out[name] = {"first_kb": s["first_kb"], "last_kb": s["last_kb"], "peak_kb": s["peak_kb"],
                     "slope_kb_per_hour": s["slope_kb_per_plant_hour"]}
    return out


# ---------------------------------------------------------------------------- (c) baseline
def baseline(seconds: float, out: Path) -> dict:
    """(c): the single-turbine graph's measurement-to-decision latency at 12.5 Hz."""
    from gt_fdi_msgs.msg import FaultIsolation, GasTurbineMeasurement
    from soak import write_scenario

    from gt_fdi.graph import GRAPH
    from gt_fdi.launch import Graph
    from gt_fdi_ros.topics import DATA_QOS

    ns = "/bench_single_" + uuid.uuid4().hex[:6]
    scen, n = write_scenario(out, (seconds + 60) / 3600, 7)
    plan = {p.spec.name: p for p in GRAPH.plan({"namespace": ns, "scenario": str(scen)})}
    probe = Probe()
    t_meas: dict[int, tuple[int, int]] = {}  # sample: (receive, callback) time [ns]
    t_dec: dict[int, tuple[int, int]] = {}

    def recorder(times: dict):
        def cb(m, info) -> None:
            times.setdefault(m.sample, (info["received_timestamp"], time.time_ns()))
        return cb

    probe.node.create_subscription(GasTurbineMeasurement, f"{ns}/gt/measurements",
                                   recorder(t_meas), DATA_QOS)
    probe.node.create_subscription(FaultIsolation, f"{ns}/fdi/fault", recorder(t_dec),
                                   DATA_QOS)
    probe.freeze()
    try:
        with Graph(ns, log_dir=out / "single") as g:
            g.launch(plan["fdi_classifier_node"])
            g.launch(plan["fdi_residual_node"])
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and not (
                    probe.node.count_publishers(f"{ns}/fdi/fault")
                    and probe.node.count_subscribers(f"{ns}/gt/measurements") >= 2):
                probe.spin_for(0.2)
            probe.spin_for(2.0)
            g.launch(plan["gt_sim_node"], {"wait_for_subscribers": 2})
            probe.spin_for(seconds)
            g.stop("gt_sim_node")
            probe.spin_for(2.0)
    finally:
        probe.close()
    both = sorted(set(t_meas) & set(t_dec))
    return {"seconds": seconds, "measurements": len(t_meas), "decisions": len(t_dec),
            "latency": _percentiles([(t_dec[k][0] - t_meas[k][0]) * 1e-9 for k in both]),
            "latency_callback": _percentiles([(t_dec[k][1] - t_meas[k][1]) * 1e-9
                                              for k in both])}


#: Stages of a site-sample's way, from the probe's view (message-info timestamps, system clock):
#: simulator lateness (publish time minus stamp, less its median), simulator publish to the FDI's
#: publication of the decision (transport in, queue, compute), decision
#: transport to the probe, the probe's own queue; and the measurement's way to the probe.
STAGES = ("sim_late", "sim_to_decision", "decision_to_probe", "probe_decision_queue",
          "measurement_to_probe", "probe_measurement_queue")


def stage_breakdown(keys, st_meas: dict, st_dec: dict) -> dict:
    """Percentiles of each stage in :data:`STAGES` [ms] over ``keys``, and each stage's mean
    over the samples whose latency is at or above its p99 (where the tail comes from)."""
    rows = [(*st_meas[k], *st_dec[k]) for k in keys if k in st_meas and k in st_dec]
    if not rows:
        return {}
    a = np.asarray(rows, np.int64)
    stamp, m_src, m_rx, m_cb, d_src, d_rx, d_cb = a.T
    lag = m_src - stamp
    parts = {"sim_late": lag - np.median(lag), "sim_to_decision": d_src - m_src,
             "decision_to_probe": d_rx - d_src, "probe_decision_queue": d_cb - d_rx,
             "measurement_to_probe": m_rx - m_src, "probe_measurement_queue": m_cb - m_rx}
    total = (d_rx - m_rx) * 1e-6  # the latency (probe receive times)
    tail = total >= np.percentile(total, 99)
    out = {"count": int(len(a)), "total": _pct(total), "tail_count": int(tail.sum())}
    for name in STAGES:
        v = parts[name] * 1e-6
        out[name] = {**_pct(v), "tail_mean_ms": float(v[tail].mean())}
    return out


def _pct(v: np.ndarray) -> dict:
    return {"p50_ms": float(np.percentile(v, 50)), "p99_ms": float(np.percentile(v, 99)),
            "max_ms": float(v.max())}


def print_stages(st: dict) -> None:
    if not st:
        return
    print(f"  stages over {st['count']:,} site-samples (ms; tail = the {st['tail_count']} at or "
          f"above the p99 of {st['total']['p99_ms']:.1f} ms):", flush=True)
    for name in STAGES:
        v = st[name]
        print(f"    {name:24s} p50 {v['p50_ms']:7.2f}  p99 {v['p99_ms']:7.2f}  max "
              f"{v['max_ms']:7.1f}  tail mean {v['tail_mean_ms']:7.2f}", flush=True)


# ---------------------------------------------------------------------------- (b) fleet
def fleet(fleet_file: Path, minutes: float, sample_every: float, warmup: float,
          out: Path, block: int = 0, lockstep: bool = False) -> dict:
    """(b): the fleet graph live at 12.5 Hz; counts, latency (samples measured after
    ``warmup`` s) and memory; after the run, the decisions still due are waited for."""
    from gt_fdi_msgs.msg import FaultIsolationArray, GasTurbineMeasurementArray

    from gt_fdi.fleet.spec import load_fleet
    from gt_fdi.fleet_graph import FLEET_GRAPH
    from gt_fdi.launch import Graph
    from gt_fdi_ros.topics import DATA_QOS

    spec = load_fleet(fleet_file)
    sites = [s.name for s in spec.sites]
    n_turbines = sum(len(s.turbines) for s in spec.sites)
    plan = FLEET_GRAPH.plan({"fleet": str(fleet_file)})
    probe = Probe()
    t_meas: dict[tuple[str, int], float] = {}
    counts = {s: {"measured": 0, "decided": 0, "arrays_in": 0, "arrays_out": 0} for s in sites}

    #: per site-sample, system-clock ns: stamp, source and probe-receive timestamps, callback
    st_meas: dict[tuple[str, int], tuple[int, int, int, int]] = {}
    st_dec: dict[tuple[str, int], tuple[int, int, int]] = {}

    # A site-sample is known by its stamp: the decision array carries its measurement's header.
    # The arrays arrive raw (cdr_head); the first few of each topic are also deserialized to
    # check what cdr_head reads.
    checked: dict[str, int] = {}

    def head(topic: str, cls, raw: bytes) -> tuple[int, int]:
        stamp, n = cdr_head(raw)
        if checked.get(topic, 0) < 3:
            from rclpy.serialization import deserialize_message

            m = deserialize_message(raw, cls)
            want = (m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, len(m.ids))
            if (stamp, n) != want:
                raise RuntimeError(f"{topic}: cdr_head read {(stamp, n)}, message has {want}")
            checked[topic] = checked.get(topic, 0) + 1
        return stamp, n

    def on_meas(site: str, raw: bytes, info) -> None:  # every listed turbine has a sample
        t, wall = time.monotonic(), time.time_ns()
        stamp, n = head(f"/{site}/gt/measurement_array", GasTurbineMeasurementArray, raw)
        if n and (k := (site, stamp)) not in t_meas:
            t_meas[k] = t
            st_meas[k] = (stamp, info["source_timestamp"], info["received_timestamp"], wall)
        counts[site]["arrays_in"] += 1
        counts[site]["measured"] += n

    last_dec = [0.0]

    def on_dec(site: str, raw: bytes, info) -> None:  # one decision per listed turbine
        last_dec[0], wall = time.monotonic(), time.time_ns()
        stamp, n = head(f"/{site}/fdi/fault_array", FaultIsolationArray, raw)
        if n and (k := (site, stamp)) not in st_dec:
            st_dec[k] = (info["source_timestamp"], info["received_timestamp"], wall)
        counts[site]["arrays_out"] += 1
        counts[site]["decided"] += n

    def subscriber(fn, site: str):
        def cb(m, info) -> None:
            fn(site, m, info)
        return cb

    for s in sites:
        probe.node.create_subscription(GasTurbineMeasurementArray, f"/{s}/gt/measurement_array",
                                       subscriber(on_meas, s), DATA_QOS, raw=True)
        probe.node.create_subscription(FaultIsolationArray, f"/{s}/fdi/fault_array",
                                       subscriber(on_dec, s), DATA_QOS, raw=True)
    # The FDI nodes build an output only for a subscriber: the probe also takes the residual
    # arrays, the operator status and /diagnostics (raw, counted), so every site process does
    # all the work a deployment with an operator view and a diagnostics aggregator asks of it.
    listen = listen_types(sites)
    listened = dict.fromkeys(listen, 0)
    for topic, cls in listen.items():
        probe.node.create_subscription(cls, topic, counter(listened, topic), listen_qos(topic),
                                       raw=True)
    mem: dict[str, list] = {}
    t_mem: list[float] = []
    probe.freeze()
    try:
        with Graph("", log_dir=out / "fleet") as g:
            for node in plan[:-1]:
                s = node.spec
                g.start(s.name, s.package, s.executable, node.parameters, node.params_files,
                        node.namespace)
            deadline = time.monotonic() + 180
            while time.monotonic() < deadline and not all(
                    probe.node.count_publishers(f"/{s}/fdi/fault_array")
                    and probe.node.count_subscribers(f"/{s}/gt/measurement_array") >= 2
                    for s in sites):
                probe.spin_for(0.5)
            probe.spin_for(2.0)
            sim = plan[-1]
            g.start(sim.spec.name, sim.spec.package, sim.spec.executable,
                    {**sim.parameters, "wait_for_subscribers": 2,
                     **({"block": block} if block else {}),
                     **({"stagger_sites": False} if lockstep else {})}, sim.params_files)
            # the run starts with the first measurement array (the simulator first loads the
            # fleet and simulates its first block)
            deadline = time.monotonic() + 300
            while not t_meas and time.monotonic() < deadline and not g.dead():
                probe.spin_for(0.2)
            t0 = time.monotonic()
            next_mem = t0
            while time.monotonic() - t0 < minutes * 60 and not g.dead():
                probe.spin_for(0.5)
                if time.monotonic() >= next_mem:
                    next_mem += sample_every
                    t_mem.append(time.monotonic() - t0)
                    _rss_all(g, mem)
                    done = sum(c["decided"] for c in counts.values())
                    print(f"  {t_mem[-1]:6.0f} s  decided {done:>10,}  RSS MB "
                          + " ".join(f"{(v[-1] or 0) / 1024:.0f}" for v in mem.values()),
                          flush=True)
            wall = time.monotonic() - t0
            dead = [p.name for p in g.dead()]
            at_stop = {k: sum(c[k] for c in counts.values()) for k in ("measured", "decided")}
            g.stop("fleet_sim_node")
            t_stop, last, still = time.monotonic(), None, 0
            while still < 10 and time.monotonic() - t_stop < 300:  # drain: 5 s without news
                probe.spin_for(0.5)
                now = sum(c["decided"] for c in counts.values())
                still, last = (still + 1 if now == last else 0), now
            drain = max(0.0, last_dec[0] - t_stop)  # the last decision after the stop
    finally:
        probe.close()
    # samples measured after the warm-up and before the run's end (the probe stops spinning
    # while the simulator is stopped)
    steady = [k for k in t_meas if t0 + warmup <= t_meas[k] < t0 + wall and k in st_dec]
    lat = [(st_dec[k][1] - st_meas[k][2]) * 1e-9 for k in steady]  # probe receive times
    lat_cb = [(st_dec[k][2] - st_meas[k][3]) * 1e-9 for k in steady]  # probe callbacks
    stages = stage_breakdown(steady, st_meas, st_dec)
    np.savez(out / "fleet" / "latency.npz", site=[k[0] for k in steady],
             stamp_ns=[k[1] for k in steady], latency_s=lat,  # for a look at the spikes
             meas_ns=[st_meas[k] for k in steady], dec_ns=[st_dec[k] for k in steady])
    measured = sum(c["measured"] for c in counts.values())
    decided = sum(c["decided"] for c in counts.values())
    memory = _memory(t_mem, mem)
    fdi_last = sum(m["last_kb"] or 0 for k, m in memory.items() if "fleet_fdi_node" in k)
    return {"fleet": str(fleet_file.relative_to(ROOT) if fleet_file.is_relative_to(ROOT)
                         else fleet_file),
            "sites": len(sites), "turbines": n_turbines, "minutes": minutes,
            "wall_s": round(wall, 1), "per_site": counts, "measured": measured,
            "decided": decided, "lost": measured - decided, "at_stop": at_stop,
            "drain_s": round(drain, 1),
            "measured_per_s": at_stop["measured"] / wall if wall else 0.0,
            "ingest_per_s": at_stop["decided"] / wall if wall else 0.0,
            "warmup_s": warmup, "sim_block": block or None,
            "sites_sampled": "at once" if lockstep else "staggered", "latency": _percentiles(lat),
            "latency_callback": _percentiles(lat_cb), "stages": stages, "memory": memory,
            "fdi_kb_per_turbine": fdi_last / n_turbines, "dead": dead, "listened": listened,
            "memory_trace": {"t_s": t_mem, **mem}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--role", choices=("pub", "sub"), help=argparse.SUPPRESS)
    ap.add_argument("--topic", help=argparse.SUPPRESS)
    ap.add_argument("--rate", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--minutes", type=float, default=10.0, help="fleet run length (default 10)")
    ap.add_argument("--fleet", default=str(ROOT / "fleets" / "fleet_1000.toml"))
    ap.add_argument("--rates", default=",".join(map(str, RATES)),
                    help="bare publisher rates [msg/s], ascending")
    ap.add_argument("--rate-seconds", type=float, default=10.0)
    ap.add_argument("--baseline-seconds", type=float, default=60.0)
    ap.add_argument("--warmup", type=float, default=30.0,
                    help="fleet latency: skip the samples of the first WARMUP s (default 30)")
    ap.add_argument("--sim-block", type=int, default=0,
                    help="fleet_sim_node's block parameter (0 = its default)")
    ap.add_argument("--lockstep", action="store_true",
                    help="sample every site at the same instant (fleet_sim_node stagger_sites "
                         "false) instead of spread over the sample period")
    ap.add_argument("--lockstep-minutes", type=float, default=0.0,
                    help="after the fleet run, run the fleet this long with every site sampled "
                         "at once, for comparison (default 0: not run)")
    ap.add_argument("--sample-every", type=float, default=10.0, help="RSS sampling period [s]")
    ap.add_argument("--skip", default="", help="parts to skip: bare, baseline, fleet")
    ap.add_argument("--out", default=str(HERE / "results" / "fleet.json"))
    ap.add_argument("--logs", default=str(ROOT / "runs" / "bench_fleet"))
    ap.add_argument("--publish", action="store_true", help="write the block of docs/fleet.md")
    a = ap.parse_args()
    if a.role == "pub":
        return role_pub(a.topic, a.rate, a.seconds)
    if a.role == "sub":
        return role_sub(a.topic, 3.0)
    logs = Path(a.logs)
    logs.mkdir(parents=True, exist_ok=True)
    skip = set(filter(None, a.skip.split(",")))
    result: dict = {"command": "bench/bench_fleet.py " + " ".join(sys.argv[1:]),
                    "load_average": {"start": list(os.getloadavg())}, "cpus": os.cpu_count()}
    if "bare" not in skip:
        print("(a) bare subscriber across processes", flush=True)
        result["bare"] = bare_rates([int(r) for r in a.rates.split(",")], a.rate_seconds)
    if "baseline" not in skip:
        print("(c) single-turbine graph at 12.5 Hz", flush=True)
        result["baseline"] = baseline(a.baseline_seconds, logs)
        print(f"  p50 {result['baseline']['latency']['p50_ms']:.1f} ms, p99 "
              f"{result['baseline']['latency']['p99_ms']:.1f} ms", flush=True)
    if "fleet" not in skip:
        print(f"(b) fleet {a.fleet} at 12.5 Hz for {a.minutes:g} min", flush=True)
        result["fleet"] = fleet(Path(a.fleet).resolve(), a.minutes, a.sample_every, a.warmup,
                                logs, a.sim_block, a.lockstep)
        print_stages(result["fleet"]["stages"])
    if a.lockstep_minutes > 0 and not a.lockstep:
        print(f"(d) fleet with every site sampled at once for {a.lockstep_minutes:g} min",
              flush=True)
        lock = fleet(Path(a.fleet).resolve(), a.lockstep_minutes, a.sample_every, a.warmup,
                     logs / "lockstep", a.sim_block, lockstep=True)
        print_stages(lock["stages"])
        result["fleet_lockstep"] = {k: lock[k] for k in (
            "turbines", "sites", "wall_s", "measured", "decided", "lost", "warmup_s",
            "sites_sampled", "latency", "stages")}
    result["load_average"]["end"] = list(os.getloadavg())
    from fleet_doc import summary

    result["summary"] = summary(result)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["summary"], indent=1))
    print(f"wrote {out}")
    if a.publish:
        from fleet_doc import update

        update(result)
        print("updated docs/fleet.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
