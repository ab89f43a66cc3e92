"""fleet_sim_node: simulate every turbine of a fleet's sites; one measurement array per site per
sample on ``<site>/gt/measurement_array`` and the injected faults on
``<site>/gt/fault_truth_array``.

A thin adapter over :class:`gt_fdi.fleet.simulator.FleetSimulator` (one per site). At ``speed``
1 a sample of every site goes out every 0.08 s of wall time (12.5 Hz); at ``speed`` N, N times
faster, with ``/clock`` (simulated time; also at speed 1 with ``publish_clock``). Topics are
relative to the node's namespace and prefixed by the site's name, so in the root namespace site
``north`` publishes ``/north/gt/measurement_array``, where that site's ``fleet_fdi_node`` (in
namespace ``/north``) listens. A turbine whose run has ended or whose plant left its envelope
is no longer listed; the node stops publishing a site once all its turbines have ended.

Sites are sampled at instants spread evenly over the sample period (``stagger_sites``, the
default): site j of K publishes sample k stamped ``k * Ts + j * Ts / K``, as sites with their
own data-acquisition clocks would, so the sites' FDI processes are not all woken by the same
instant. ``stagger_sites:=false`` samples every site at ``k * Ts`` (lockstep).
"""

from __future__ import annotations

import time

import numpy as np
from gt_fdi_msgs.msg import FaultTruthArray, GasTurbineMeasurementArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from gt_fdi import SAMPLE_TIME
from gt_fdi.fleet.simulator import FleetSimulator
from gt_fdi.fleet.spec import load_fleet
from gt_fdi_ros.diagnostics import OK, WARN, Diagnostics
from gt_fdi_ros.params import Param, declare_parameters
from gt_fdi_ros.runner import run_node, shutdown_after_last_sample
from gt_fdi_ros.topics import data_publisher
from gt_fleet.convert import measurement_array, truth_array
from gt_fleet.fleet_param import FLEET, SITES, fleet_path, site_list

MEASUREMENT_ARRAY = "gt/measurement_array"
TRUTH_ARRAY = "gt/fault_truth_array"

PARAMS = {
    "fleet": FLEET,
    "sites": SITES,
    "speed": Param(1.0, "rate factor: 1 = 12.5 Hz wall time; other values publish /clock",
                   0.01, 1000.0, read_only=True),
    "publish_clock": Param(False, "publish /clock even at speed 1", read_only=True),
    "block": Param(125, "samples each turbine is simulated ahead per plant call", 1, 10_000,
                   read_only=True),
    "stagger_sites": Param(True, "spread the sites' sample instants evenly over the sample "
                           "period (site j of K at j/K of it); false: every site at once",
                           read_only=True),
    "exit_on_end": Param(False, "shut down when every turbine's run has ended"),
    "wait_for_subscribers": Param(0, "hold the first sample until every site's measurement "
                                  "array has this many subscribers (at most 30 s)", 0, 100,
                                  read_only=True),
}
WAIT_TIMEOUT_S = 30.0


class FleetSimNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("fleet_sim_node", **kwargs)
        self.p = declare_parameters(self, PARAMS)
        self.fleet = load_fleet(fleet_path(self.p["fleet"]))  # FleetError: refuse to start
        names = site_list(self.p["sites"]) or [s.name for s in self.fleet.sites]
        try:
            self.sites = [self.fleet.site(n) for n in dict.fromkeys(names)]
        except KeyError as exc:
            raise ValueError(f"invalid parameter sites: {exc.args[0]}") from None
        self.sims = {s.name: FleetSimulator(s.turbines, self.p["block"]) for s in self.sites}
        self.ids = {s.name: np.array(s.ids, dtype=object) for s in self.sites}
        self.diag = Diagnostics(self, self._status, hardware_id=self.fleet.name)
        self.pubs = {s.name: (
            data_publisher(self, GasTurbineMeasurementArray, f"{s.name}/{MEASUREMENT_ARRAY}",
                           self.diag),
            data_publisher(self, FaultTruthArray, f"{s.name}/{TRUTH_ARRAY}", self.diag))
            for s in self.sites}
        self.max_burst = max(1, next(iter(self.pubs.values()))[0].qos_profile.depth // 2)
        speed = self.p["speed"]
        self.pub_clock = (self.create_publisher(Clock, "/clock", 10)
                          if speed != 1.0 or self.p["publish_clock"] else None)
        self.running = {s.name: True for s in self.sites}
        self.failed_reported: set[str] = set()
        #: sites sampled per instant: one (staggered) or all (lockstep); a slot is one instant
        self.groups = ([[s] for s in self.sites] if self.p["stagger_sites"]
                       else [list(self.sites)])
        self.slot = 0  #: next slot: sample slot // len(groups), group slot % len(groups)
        self.published = 0  #: turbine-samples published
        self.state = "waiting" if self.p["wait_for_subscribers"] else "running"
        self.origin_ns = time.time_ns()
        self.t0 = time.monotonic()
        self.slot_time = SAMPLE_TIME / len(self.groups)  #: plant time between slots [s]
        self.timer = self.create_timer(max(self.slot_time / speed, 0.004), self._tick)
        n = sum(len(s.turbines) for s in self.sites)
        self.get_logger().info(
            f"fleet '{self.fleet.name}': {n} turbines on sites "
            f"{', '.join(s.name for s in self.sites)}, speed {speed:g}x")

    def _tick(self) -> None:
        if self.state == "waiting":
            want = self.p["wait_for_subscribers"]
            n = min(m.get_subscription_count() for m, _ in self.pubs.values())
            waited = time.monotonic() - self.t0
            if n < want and waited < WAIT_TIMEOUT_S:
                return
            if n < want:
                self.get_logger().warning(f"starting with {n} subscriber(s) after {waited:.0f} s")
            self.state, self.t0 = "running", time.monotonic()
        if self.state != "running":
            return
        due = int((time.monotonic() - self.t0) / self.slot_time * self.p["speed"]) + 1
        for _ in range(min(due - self.slot, self.max_burst * len(self.groups))):
            if not any(self.running.values()):
                self._finish()
                return
            self._step()

    @property
    def sample(self) -> int:
        """Samples published for every site."""
        return self.slot // len(self.groups)

    def _step(self) -> None:
        """Publish the sample of the running sites of slot ``self.slot`` (and /clock)."""
        slot = self.slot
        self.slot += 1
        k, g = divmod(slot, len(self.groups))
        stamp = self._stamp(slot)
        out = []
        for site in self.groups[g]:
            if not self.running[site.name]:
                continue
            sim = self.sims[site.name]
            s = sim.step()
            self._report_failures(sim, k)
            if not s.present.any():  # runs all start at 0: none present now, none later
                self.running[site.name] = False
                self.get_logger().info(f"site {site.name}: every run ended at sample {k}")
                continue
            ids = self.ids[site.name][s.present].tolist()
            samples = np.full(len(ids), s.sample, np.uint64)
            m = measurement_array(ids, samples, s.values[s.present])
            t = truth_array(ids, samples, s.fault[s.present], s.fault_size[s.present])
            m.header.stamp, m.header.frame_id = stamp, site.name
            t.header = m.header
            out.append((site.name, m, t))
        if not out:
            return
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp))
        for name, m, t in out:
            pm, pt = self.pubs[name]
            pm.publish(m)
            pt.publish(t)
            self.published += len(m.ids)

    def _report_failures(self, sim: FleetSimulator, k: int) -> None:
        for tid, exc in sim.errors.items():
            if tid not in self.failed_reported:
                self.failed_reported.add(tid)
                self.get_logger().error(f"turbine {tid}: run stopped at sample {k}: "
                                        f"{exc}")

    def _stamp(self, slot: int):
        ns = self.origin_ns + int(round(slot * self.slot_time * 1e9))
        msg = Clock().clock
        msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)
        return msg

    def _finish(self) -> None:
        self.state = "finished"
        self.timer.cancel()
        self.get_logger().info(f"fleet finished after {self.sample} samples")
        self.diag.publish()
        if self.p["exit_on_end"]:
            shutdown_after_last_sample(self)

    def _status(self):
        failed = sorted(self.failed_reported)
        values = {"sample": self.sample, "speed": self.p["speed"], "state": self.state,
                  "sites": ",".join(s.name for s in self.sites),
                  "turbines": sum(len(s.turbines) for s in self.sites),
                  "turbine_samples_published": self.published,
                  "sites_running": sum(self.running.values())}
        if failed:
            values["stopped_turbines"] = ",".join(failed)
            return WARN, (f"{len(failed)} turbine run(s) stopped (plant envelope): "
                          f"{', '.join(failed[:5])}"), values
        return OK, f"{self.state}, sample {self.sample}", values


def main(args=None) -> int:
    return run_node(FleetSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
