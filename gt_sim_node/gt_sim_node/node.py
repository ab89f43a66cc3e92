"""gt_sim_node: publish the simulated gas turbine on ``gt/measurements`` and ``gt/fault_truth``.

At ``speed`` 1 one sample goes out every 0.08 s of wall time (12.5 Hz). At ``speed`` N the node
publishes N times faster and also ``/clock`` (simulated time), so ``use_sim_time`` graphs follow.
Faults can be injected or cleared on the running node by setting ``fault``/``size``/
``inception``/``ramp``; the change shows in ``gt/fault_truth``.
"""

from __future__ import annotations

import time

from gt_fdi_msgs.msg import FaultTruth, GasTurbineMeasurement
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from gt_fdi import FAULT_LABELS, NONE, SAMPLE_TIME
from gt_fdi.plant import PlantEnvelopeError, Simulator
from gt_fdi.plant.faults import fault_code
from gt_fdi.scenario import PROFILE_DEFAULTS, Scenario, ScenarioError, builtin_dir, load_scenario
from gt_fdi_ros.diagnostics import ERROR, OK, Diagnostics
from gt_fdi_ros.params import Param, declare_parameters
from gt_fdi_ros.runner import run_node, shutdown_after_last_sample
from gt_fdi_ros.topics import FAULT_TRUTH, MEASUREMENTS, data_publisher


def _fault_ok(v: str) -> str | None:
    if v == "":
        return None
    try:
        fault_code(v)
    except (KeyError, ValueError):
        return f"fault must be '', none, f1..f4 or a fault name; got {v!r}"
    return None


DEFAULT_SCENARIO = "demo_f1.toml"

PARAMS = {
    "scenario": Param("", "scenario file (TOML); empty = the built-in demo scenario",
                      read_only=True),
    "seed": Param(-1, "random seed; -1 = as in the scenario", -1, 2**62, read_only=True),
    "profile": Param("", "valve-angle profile kind; empty = as in the scenario",
                     choices=("", *PROFILE_DEFAULTS), read_only=True),
    "fault": Param("", "injected fault: none, f1..f4 or a name; empty = as in the scenario",
                   check=_fault_ok, allowed="'', none, f1..f4 or a fault name"),
    "size": Param(-1.0, "fault size, x nominal; -1 = as in the scenario", -1.0, 10.0),
    "inception": Param(-1, "inception sample; -1 = scenario (at start) or now (live)", -1, 10**9),
    "ramp": Param(-1, "ramp from inception to full size [samples]; -1 = scenario", -1, 10**7),
    "speed": Param(1.0, "rate factor: 1 = 12.5 Hz wall time; >1 publishes /clock", 0.01, 1000.0,
                   read_only=True),
    "publish_clock": Param(False, "publish /clock even at speed 1", read_only=True),
    "frame_id": Param("gt", "header frame_id (turbine name)", read_only=True),
    "exit_on_end": Param(False, "shut down when the scenario's duration is reached"),
    "wait_for_subscribers": Param(0, "hold the first sample until gt/measurements has this many "
                                  "subscribers (at most 30 s)", 0, 100, read_only=True),
}
WAIT_TIMEOUT_S = 30.0


class GtSimNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("gt_sim_node", **kwargs)
        self.p = declare_parameters(self, PARAMS, self._on_change)
        self.scenario = self._scenario()
        self.sim = Simulator(self.scenario)
        self.diag = Diagnostics(self, self._status, hardware_id=self.p["frame_id"])
        self.pub_meas = data_publisher(self, GasTurbineMeasurement, MEASUREMENTS, self.diag)
        self.pub_truth = data_publisher(self, FaultTruth, FAULT_TRUTH, self.diag)
        # at most this many samples per tick: a burst must fit the subscribers' keep_last queues
        self.max_burst = max(1, self.pub_meas.qos_profile.depth // 2)
        speed = self.p["speed"]
        self.pub_clock = (self.create_publisher(Clock, "/clock", 10)
                          if speed != 1.0 or self.p["publish_clock"] else None)
        self.state, self.error = ("waiting" if self.p["wait_for_subscribers"] else "running"), ""
        self.origin_ns = time.time_ns()
        self.t0 = time.monotonic()
        self.timer = self.create_timer(max(SAMPLE_TIME / speed, 0.004), self._tick)
        self.get_logger().info(
            f"scenario '{self.scenario.name}' ({self.scenario.duration} samples, seed "
            f"{self.scenario.seed}, faults {'+'.join(self.scenario.fault_labels) or 'none'}), "
            f"speed {speed:g}x")

    def _scenario(self) -> Scenario:
        p = self.p
        try:
            sc = load_scenario(p["scenario"] or builtin_dir() / DEFAULT_SCENARIO)
            d = sc.to_dict()
            if p["seed"] >= 0:
                d["seed"] = p["seed"]
            if p["profile"] and p["profile"] != d["profile"].get("type"):
                d["profile"] = {"type": p["profile"]}
            f = d.setdefault("fault", {})
            for key in ("size", "inception", "ramp"):
                if p[key] >= 0:
                    f[key] = p[key]
            if p["fault"]:
                f["type"] = p["fault"]
            return Scenario.from_dict(d, source=sc.source)
        except (OSError, ScenarioError) as exc:
            raise ValueError(f"scenario {p['scenario'] or DEFAULT_SCENARIO}: {exc}") from exc

    def _on_change(self, new: dict) -> str | None:
        keys = {"fault", "size", "inception", "ramp"} & set(new)
        if not keys:
            return None
        p = dict(self.p, **new)
        spec = self.scenario.fault
        code = fault_code(p["fault"]) if p["fault"] else spec.code
        if code == NONE:
            self.sim.clear_fault()
        else:
            inception = p["inception"] if p["inception"] >= 0 else self.sim.sample
            self.sim.set_fault(code, p["size"] if p["size"] >= 0 else spec.size, inception,
                               p["ramp"] if p["ramp"] >= 0 else spec.ramp)
        self.p.update(new)
        self.get_logger().info(f"fault set to {FAULT_LABELS[code]} at sample {self.sim.sample}")
        return None

    def _tick(self) -> None:
        if self.state == "waiting":
            n = self.pub_meas.get_subscription_count()
            waited = time.monotonic() - self.t0
            if n < self.p["wait_for_subscribers"] and waited < WAIT_TIMEOUT_S:
                return
            if n < self.p["wait_for_subscribers"]:
                self.get_logger().warning(f"starting with {n} subscriber(s) after {waited:.0f} s")
            self.state, self.t0 = "running", time.monotonic()
        if self.state != "running":
            return
        due = int((time.monotonic() - self.t0) / SAMPLE_TIME * self.p["speed"]) + 1
        for _ in range(min(due - self.sim.sample, self.max_burst)):
            if self.sim.sample >= self.scenario.duration:
                self._finish("finished", "")
                return
            try:
                s = self.sim.step()
            except PlantEnvelopeError as exc:
                self._finish("stopped", str(exc))
                return
            self._publish(s)

    def _publish(self, s) -> None:
        k = int(s["sample"])
        stamp = self._stamp(k)
        m = GasTurbineMeasurement(sample=k, av=float(s["av"]), ff=float(s["ff"]),
                                  qoc=float(s["qoc"]), toc=float(s["toc"]),
                                  pocc=float(s["pocc"]), pccb=float(s["pccb"]),
                                  tamb=float(s["tamb"]), pamb=float(s["pamb"]))
        m.header.stamp, m.header.frame_id = stamp, self.p["frame_id"]
        t = FaultTruth(sample=k, **self.sim.truth(s))
        t.header = m.header
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp))
        self.pub_meas.publish(m)
        self.pub_truth.publish(t)

    def _stamp(self, k: int):
        ns = self.origin_ns + int(round(k * SAMPLE_TIME * 1e9))
        msg = Clock().clock
        msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)
        return msg

    def _finish(self, state: str, error: str) -> None:
        self.state, self.error = state, error
        self.timer.cancel()
        if error:
            self.get_logger().error(f"run stopped at sample {self.sim.sample}: {error}")
        else:
            self.get_logger().info(f"scenario finished after {self.sim.sample} samples")
        self.diag.publish()
        if self.p["exit_on_end"]:
            shutdown_after_last_sample(self)

    def _status(self):
        f = self.sim.schedule
        values = {"sample": self.sim.sample, "duration": self.scenario.duration,
                  "speed": self.p["speed"], "fault": FAULT_LABELS[f.code], "state": self.state}
        if self.state == "stopped":
            return ERROR, self.error, values
        return OK, f"{self.state}, sample {self.sim.sample}/{self.scenario.duration}", values


def main(args=None) -> int:
    return run_node(GtSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
