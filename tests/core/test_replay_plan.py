"""Record/replay decisions without ROS: remap parsing, topic/time-window selection, QoS and
the pacing schedule (a fake clock, so rates are checked exactly and without timing)."""

from __future__ import annotations

from datetime import datetime

import pytest

from gt_fdi.bag import TopicInfo, qos_profile, render_qos_yaml
from gt_fdi.bag.replay_plan import (
    RECORD_DEPTH,
    Pacer,
    default_output,
    lossless_window,
    parse_remaps,
    plan_replay,
    recording_qos,
    replay_qos,
)

S = 1_000_000_000


def topic(name: str, type_name: str = "gt_fdi_msgs/msg/Residuals", n: int = 10,
          qos: list | None = None) -> TopicInfo:
    return TopicInfo(name, type_name, "", "ros2msg", n,
                     render_qos_yaml(qos if qos is not None else [qos_profile()]))


TOPICS = [topic("/a/gt/measurements", "gt_fdi_msgs/msg/GasTurbineMeasurement"),
          topic("/a/fdi/residuals"), topic("/clock", "rosgraph_msgs/msg/Clock")]
RANGE = (100 * S, 110 * S)


def test_parse_remaps_accepts_from_to_and_rejects_the_rest() -> None:
    assert parse_remaps(["/x:=/y", "a/b:=c"]) == {"/x": "/y", "/a/b": "c"}
    assert parse_remaps([]) == {}
    for bad in (["/x"], ["/x:="], [":=/y"], ["/x:=/y:=/z"]):
        with pytest.raises(ValueError, match="from:=to"):
            parse_remaps(bad)
    with pytest.raises(ValueError, match="twice"):
        parse_remaps(["/x:=/y", "x:=/z"])


def test_plan_selects_remaps_and_drops_recorded_clock() -> None:
    plan = plan_replay(TOPICS, RANGE, select=["a/gt/measurements", "/a/fdi/residuals"],
                       remaps={"/a/gt/measurements": "replayed"},
                       resolve=lambda n: "/ns/" + n)
    assert [(t.source, t.target) for t in plan.topics] == [
        ("/a/gt/measurements", "/ns/replayed"), ("/a/fdi/residuals", "/a/fdi/residuals")]
    everything = plan_replay(TOPICS, RANGE)
    assert everything.sources == ["/a/gt/measurements", "/a/fdi/residuals"]
    assert everything.dropped == ("/clock",)
    assert plan_replay(TOPICS, RANGE, publish_clock=False).sources[-1] == "/clock"


def test_plan_refuses_unknown_topics_and_clashes() -> None:
    with pytest.raises(ValueError, match="/nope is not in the bag.*recorded topics"):
        plan_replay(TOPICS, RANGE, select=["/nope"])
    with pytest.raises(ValueError, match="remap of /nope"):
        plan_replay(TOPICS, RANGE, remaps={"/nope": "/x"})
    with pytest.raises(ValueError, match="one topic"):
        plan_replay(TOPICS, RANGE, remaps={"/a/gt/measurements": "/a/fdi/residuals"})
    with pytest.raises(ValueError, match="/clock"):
        plan_replay(TOPICS, RANGE, remaps={"/a/fdi/residuals": "/clock"})
    with pytest.raises(ValueError, match="no readable message"):
        plan_replay(TOPICS, None)


def test_time_window_is_offsets_from_the_first_message() -> None:
    plan = plan_replay(TOPICS, RANGE, start_s=2.5, end_s=4.0)
    assert (plan.bag_start_ns, plan.start_ns, plan.end_ns) == (100 * S, 102_500_000_000,
                                                               104 * S)
    whole = plan_replay(TOPICS, RANGE, end_s=-1)
    assert (whole.start_ns, whole.end_ns) == (100 * S, 110 * S + 1)  # end inclusive
    with pytest.raises(ValueError, match="empty time window"):
        plan_replay(TOPICS, RANGE, start_s=3.0, end_s=3.0)
    with pytest.raises(ValueError, match="after the end"):
        plan_replay(TOPICS, RANGE, start_s=11.0)
    with pytest.raises(ValueError, match="start"):
        plan_replay(TOPICS, RANGE, start_s=-1.0)


def test_recording_qos_adapts_to_the_offers() -> None:
    plain = recording_qos([qos_profile(reliability="reliable"), qos_profile()])
    assert (plain["reliability"], plain["history"], plain["depth"], plain["durability"]) == (
        "reliable", "keep_last", RECORD_DEPTH, "volatile")
    assert recording_qos([qos_profile(), qos_profile(reliability="best_effort")])[
        "reliability"] == "best_effort"  # a reliable reader would not match that publisher
    assert recording_qos([qos_profile(durability="transient_local")])[
        "durability"] == "transient_local"
    assert recording_qos([])["reliability"] == "reliable"


def test_replay_qos_follows_recording_and_is_reliable_keep_all_when_lossless() -> None:
    offers = [qos_profile(history="keep_last", depth=500, reliability="best_effort")]
    q = replay_qos(offers)
    assert (q["reliability"], q["history"], q["depth"]) == ("best_effort", "keep_last", 500)
    unknown = replay_qos([qos_profile(history="unknown", depth=0)])
    assert unknown["history"] == "keep_last" and unknown["depth"] >= 100
    lossless = replay_qos(offers, lossless=True)
    assert (lossless["reliability"], lossless["history"]) == ("reliable", "keep_all")
    assert replay_qos([qos_profile(durability="transient_local")])[
        "durability"] == "transient_local"


def test_lossless_window() -> None:
    assert lossless_window(50, 1000) == 50
    assert lossless_window(50, 7) == 7
    with pytest.raises(ValueError):
        lossless_window(0, 10)


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


@pytest.mark.parametrize("rate", [0.5, 1.0, 10.0])
def test_pacer_scales_recorded_spacing_by_rate(rate: float) -> None:
    clock = FakeClock()
    pacer = Pacer(rate, 100 * S, clock)
    assert pacer.delay_s(100 * S) == 0.0
    assert pacer.delay_s(102 * S) == pytest.approx(2.0 / rate)
    clock.t += 1.0
    assert pacer.delay_s(102 * S) == pytest.approx(max(0.0, 2.0 / rate - 1.0))
    pacer.restart()  # loop: schedule starts again from now
    assert pacer.delay_s(102 * S) == pytest.approx(2.0 / rate)


def test_pacer_rate_zero_never_waits_and_bad_rates_fail() -> None:
    pacer = Pacer(0.0, 0, FakeClock())
    assert pacer.delay_s(10**15) == 0.0
    for bad in (-1.0, float("inf"), float("nan")):
        with pytest.raises(ValueError):
            Pacer(bad, 0)


def test_default_output_names() -> None:
    now = datetime(2025, 3, 4, 5, 6, 7)
    assert str(default_output(False, now)) == "runs/20250304-050607.mcap"
    assert str(default_output(True, now, root="x")) == "x/20250304-050607"
