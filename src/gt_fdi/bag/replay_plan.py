"""The ROS-free decisions of the record and replay tools: which topics, which QoS, which time
window, when each message is due.

The nodes (``gt_fdi_ros.record``, ``gt_fdi_ros.replay``) only wire these choices to rclpy.

QoS (profiles are the dicts of :func:`gt_fdi.bag.qos_profile`):

- recording subscribes ``reliable``/``keep_last 100``/``volatile`` (:func:`recording_qos`):
  reliable so a slow disk or executor never loses a message on the wire, depth 100 (8 s of
  12.5 Hz data) to ride out a stalled callback. If any publisher offers ``best_effort`` the
  subscription is ``best_effort`` (a reliable reader would not match it); if every publisher
  offers ``transient_local`` the subscription is too, so latched messages are recorded.
- replay offers the recorded reliability and durability (:func:`replay_qos`), ``keep_last``
  with the recorded depth (at least 100; the graph never reports a publisher's depth, so a
  ``ros2 bag``/gt-fdi recording stores ``unknown``/0). In lossless mode (rate 0) it is always
  ``reliable``/``keep_all``: see :func:`lossless_window` for the pacing rule.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from gt_fdi.bag.qos import normalize_qos, qos_profile
from gt_fdi.bag.reader import TopicInfo

__all__ = [
    "CLOCK_TOPIC",
    "RECORD_DEPTH",
    "Pacer",
    "PlannedTopic",
    "ReplayPlan",
    "default_output",
    "lossless_window",
    "parse_remaps",
    "plan_replay",
    "recording_qos",
    "replay_qos",
]

CLOCK_TOPIC = "/clock"
#: Depth of the recorder's subscriptions (messages kept while a callback is stalled).
RECORD_DEPTH = 100
#: Minimum keep_last depth of a replay publisher.
REPLAY_DEPTH = 100


def _absolute(name: str) -> str:
    name = name.strip()
    return name if name.startswith("/") else "/" + name


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    """``["from:=to", ...]`` -> ``{from: to}``. ``from`` is a recorded topic (a missing leading
    ``/`` is added); ``to`` is kept as given (a relative name is resolved by the node in its
    namespace). Raises ``ValueError`` on a malformed or repeated entry."""
    out: dict[str, str] = {}
    for raw in items:
        src, sep, dst = str(raw).partition(":=")
        src, dst = src.strip(), dst.strip()
        if not sep or not src or not dst or ":=" in dst:
            raise ValueError(f"remap {raw!r} is not of the form 'from:=to'")
        src = _absolute(src)
        if src in out:
            raise ValueError(f"topic {src} is remapped twice ({out[src]!r} and {dst!r})")
        out[src] = dst
    return out


@dataclass(frozen=True)
class PlannedTopic:
    """One topic to replay: recorded name, name to publish on, type, publisher QoS."""

    source: str
    target: str
    type_name: str
    qos: dict[str, Any]
    message_count: int


@dataclass(frozen=True)
class ReplayPlan:
    """What to replay: topics, log-time window ``[start_ns, end_ns)`` and pacing origin."""

    topics: tuple[PlannedTopic, ...]
    bag_start_ns: int
    start_ns: int
    end_ns: int
    dropped: tuple[str, ...] = ()  # recorded topics left out on purpose (e.g. /clock)

    @property
    def sources(self) -> list[str]:
        return [t.source for t in self.topics]


def plan_replay(
    topics: Sequence[TopicInfo],
    time_range_ns: tuple[int, int] | None,
    *,
    select: Iterable[str] = (),
    remaps: Mapping[str, str] | None = None,
    start_s: float = 0.0,
    end_s: float | None = None,
    lossless: bool = False,
    publish_clock: bool = True,
    resolve: Any = None,
) -> ReplayPlan:
    """Choose topics, targets, QoS and the time window of a replay; ``ValueError`` names the
    first problem.

    ``select``: recorded topic names (``/`` added when missing; empty = all). ``start_s`` /
    ``end_s``: offsets in seconds from the bag's first log time (``end_s`` None or negative =
    to the end). ``resolve(name)`` turns a relative remap target into an absolute name (the
    node's namespace); default: prefix ``/``. With ``publish_clock`` a recorded ``/clock`` is
    not replayed (the tool publishes its own from the log times).
    """
    by_name = {t.name: t for t in topics}
    known = ", ".join(by_name) or "none"
    wanted = [_absolute(s) for s in select if str(s).strip()]
    for name in wanted:
        if name not in by_name:
            raise ValueError(f"topic {name} is not in the bag (recorded topics: {known})")
    remaps = dict(remaps or {})
    for src in remaps:
        if src not in by_name:
            raise ValueError(f"remap of {src}: no such topic in the bag (recorded topics: "
                             f"{known})")
    resolve = resolve or _absolute
    chosen = [by_name[n] for n in dict.fromkeys(wanted)] if wanted else list(topics)
    dropped = []
    if publish_clock:
        dropped = [t.name for t in chosen if t.name == CLOCK_TOPIC]
        chosen = [t for t in chosen if t.name != CLOCK_TOPIC]
    planned, seen = [], {}
    for t in chosen:
        target = resolve(remaps[t.name]) if t.name in remaps else t.name
        if publish_clock and target == CLOCK_TOPIC:
            raise ValueError(f"{t.name} is remapped onto {CLOCK_TOPIC}, which replay publishes "
                             "itself (turn the clock off to do this)")
        if target in seen and seen[target] != t.type_name:
            raise ValueError(f"remapping puts {t.type_name} and {seen[target]} on one topic "
                             f"{target}")
        seen[target] = t.type_name
        planned.append(PlannedTopic(t.name, target, t.type_name,
                                    replay_qos(t.qos_profiles, lossless), t.message_count))
    if not planned:
        raise ValueError("nothing to replay: no topic selected")

    if start_s is None or not math.isfinite(start_s) or start_s < 0:
        raise ValueError(f"start must be a finite offset >= 0 s, got {start_s}")
    if end_s is not None and not math.isfinite(end_s):
        raise ValueError(f"end must be finite, got {end_s}")
    if time_range_ns is None:
        raise ValueError("the bag holds no readable message")
    first, last = time_range_ns
    start_ns = first + round(start_s * 1e9)
    end_ns = last + 1 if end_s is None or end_s < 0 else first + round(end_s * 1e9)
    if start_ns > last:
        raise ValueError(f"start {start_s:g} s is after the end of the bag "
                         f"({(last - first) / 1e9:.3f} s)")
    if end_ns <= start_ns:
        raise ValueError(f"empty time window: start {start_s:g} s, end {end_s:g} s (the bag "
                         f"lasts {(last - first) / 1e9:.3f} s)")
    return ReplayPlan(tuple(planned), first, start_ns, end_ns, tuple(dropped))


def _offered(profiles: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for p in profiles:
        try:
            out.append(normalize_qos(p))
        except ValueError:
            continue
    return out


def recording_qos(offered: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Subscription QoS of the recorder for a topic whose publishers offer ``offered``."""
    offers = _offered(offered)
    best_effort = any(p["reliability"] == "best_effort" for p in offers)
    latched = bool(offers) and all(p["durability"] == "transient_local" for p in offers)
    return qos_profile(history="keep_last", depth=RECORD_DEPTH,
                       reliability="best_effort" if best_effort else "reliable",
                       durability="transient_local" if latched else "volatile")


def replay_qos(offered: Iterable[Mapping[str, Any]], lossless: bool = False) -> dict[str, Any]:
    """Publisher QoS of replay for a topic recorded with ``offered`` profiles."""
    offers = _offered(offered)
    latched = bool(offers) and all(p["durability"] == "transient_local" for p in offers)
    durability = "transient_local" if latched else "volatile"
    if lossless:
        return qos_profile(history="keep_all", depth=0, reliability="reliable",
                           durability=durability)
    best_effort = bool(offers) and all(p["reliability"] == "best_effort" for p in offers)
    depth = max([REPLAY_DEPTH] + [p["depth"] for p in offers if p["history"] == "keep_last"])
    return qos_profile(history="keep_last", depth=depth,
                       reliability="best_effort" if best_effort else "reliable",
                       durability=durability)


def lossless_window(requested: int, remaining: int) -> int:
    """Messages to publish before waiting for every subscriber's acknowledgement (rate 0,
    parameter ``window`` > 0; the default 0 waits only at the end).

    The lossless rule at rate 0: replay waits until each topic has ``wait_for_subscribers``
    subscribers, publishes on reliable keep_all publishers and, when a reliable keep_all
    subscriber cannot keep up (the DDS writer is full and refuses the sample), waits and
    retries instead of dropping; before exiting it waits for every acknowledgement. A
    reliable keep_all subscriber therefore gets every message. A keep_last subscriber of depth
    N only does if it keeps up (DDS acknowledges a sample once it is in the reader's queue,
    not when it is taken); a ``window`` <= N bounds the burst it must absorb, at the price of
    one acknowledgement round trip per window (with Fast DDS up to its heartbeat period,
    ~seconds). For such subscribers a finite rate is the better choice.
    """
    if requested < 1:
        raise ValueError(f"window must be >= 1, got {requested}")
    return max(1, min(int(requested), int(remaining)))


class Pacer:
    """Wall-clock schedule of a replay: log time ``t`` is due at ``wall0 + (t - log0) / rate``.

    ``rate`` 0 means as fast as possible (every message is due at once). ``clock`` is a
    monotonic clock in seconds (injectable for tests).
    """

    def __init__(self, rate: float, log0_ns: int, clock: Any = time.monotonic) -> None:
        if not math.isfinite(rate) or rate < 0:
            raise ValueError(f"rate must be a finite number >= 0, got {rate}")
        self.rate = float(rate)
        self.log0_ns = int(log0_ns)
        self._clock = clock
        self.wall0 = clock()

    def restart(self, log0_ns: int | None = None) -> None:
        """Start the schedule again now (for ``loop``)."""
        if log0_ns is not None:
            self.log0_ns = int(log0_ns)
        self.wall0 = self._clock()

    def due_s(self, log_ns: int) -> float:
        """Wall time (clock seconds) at which the message logged at ``log_ns`` is due."""
        if self.rate == 0:
            return self.wall0
        return self.wall0 + (log_ns - self.log0_ns) / 1e9 / self.rate

    def delay_s(self, log_ns: int) -> float:
        """Seconds to wait before publishing the message logged at ``log_ns`` (>= 0)."""
        return max(0.0, self.due_s(log_ns) - self._clock())


def default_output(directory: bool = False, now: datetime | None = None,
                   root: str | Path = "runs") -> Path:
    """``runs/<YYYYmmdd-HHMMSS>.mcap`` (a bare file), or ``runs/<timestamp>`` for a rosbag2
    directory; local time, like ``ros2 bag record``'s ``rosbag2_<date>`` names."""
    stamp = (now or datetime.now()).strftime("%Y%m%d-%H%M%S")
    return Path(root) / (stamp if directory else f"{stamp}.mcap")
