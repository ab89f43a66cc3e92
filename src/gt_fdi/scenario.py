"""Scenario files: what one simulated run is (seed, duration, noise, valve-angle profile,
faults, generator load, ambient conditions, sensor imperfections).

Format: TOML, documented in ``scenarios/README.md``.  ``load_scenario(path)`` reads and
validates a file; ``Scenario.from_dict`` validates a mapping; ``Scenario.to_dict`` gives the
canonical mapping back (every default filled in), so a scenario survives a round trip.  Any
missing, unknown or out-of-range field raises :class:`ScenarioError` naming the field and what
is allowed.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from gt_fdi import FAULT_LABELS, FUEL_ACTUATOR_FRICTION, NONE, UNKNOWN
from gt_fdi.paths import project_root

# valve travel (physical limits of the angle, rad) and the useful operating range
AV_TRAVEL = (0.0, math.pi / 2)
AV_USEFUL = (0.95, 1.50)
ROLES = ("train", "validation", "test", "demo", "any")
PROFILE_KINDS = ("constant", "steps", "ramps", "random", "table")
MAX_DURATION = 50_000_000
MAX_SIZE = 5.0

# fault names accepted in files (kept here so the scenario module does not import the plant)
_FAULT_KEYS = {"none": NONE, "f0": NONE, "f1": 1, "f2": 2, "f3": 3, "f4": 4}
_FAULT_KEYS.update({label: code for code, label in FAULT_LABELS.items() if code <= 4})


class ScenarioError(ValueError):
    """Invalid scenario; ``field`` is the dotted name of the offending field."""

    def __init__(self, field_name: str, message: str) -> None:
        super().__init__(f"scenario field '{field_name}': {message}")
        self.field = field_name


# ------------------------------------------------------------------ validation helpers


def _take(d: dict[str, Any], key: str, prefix: str, default: Any = ..., ) -> Any:
    if key in d:
        return d[key]
    if default is ...:
        raise ScenarioError(prefix + key, "missing (required)")
    return default


def _int(v: Any, name: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(name, f"must be an integer in [{lo}, {hi}], got {v!r}")
    if not lo <= v <= hi:
        raise ScenarioError(name, f"{v} out of range; allowed [{lo}, {hi}]")
    return int(v)


def _float(v: Any, name: str, lo: float, hi: float, lo_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ScenarioError(name, f"must be a number in [{lo}, {hi}], got {v!r}")
    if v < lo or v > hi or (lo_open and v == lo):
        br = "(" if lo_open else "["
        raise ScenarioError(name, f"{v} out of range; allowed {br}{lo}, {hi}]")
    return float(v)


def _angle(v: Any, name: str) -> float:
    return _float(v, name, AV_TRAVEL[0], round(AV_TRAVEL[1], 6))


def _str(v: Any, name: str) -> str:
    if not isinstance(v, str):
        raise ScenarioError(name, f"must be a string, got {v!r}")
    return v


def _unknown(d: dict[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
    for key in d:
        if key not in allowed:
            raise ScenarioError(prefix + key, f"unknown field; allowed {list(allowed)}")


def _table(v: Any, name: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise ScenarioError(name, f"must be a table, got {type(v).__name__}")
    return v


def _points(v: Any, name: str, duration: int) -> list[tuple[int, float]]:
    if not isinstance(v, list) or not v:
        raise ScenarioError(name, "must be a non-empty list of [sample, angle] pairs")
    out = []
    for i, pt in enumerate(v):
        if not isinstance(pt, list) or len(pt) != 2:
            raise ScenarioError(f"{name}[{i}]", f"must be a [sample, angle] pair, got {pt!r}")
        k = _int(pt[0], f"{name}[{i}][0]", 0, MAX_DURATION)
        a = _angle(pt[1], f"{name}[{i}][1]")
        if out and k <= out[-1][0]:
            raise ScenarioError(f"{name}[{i}][0]", f"samples must increase, got {k} after "
                                f"{out[-1][0]}")
        out.append((k, a))
    return out


def _bool(v: Any, name: str) -> bool:
    if not isinstance(v, bool):
        raise ScenarioError(name, f"must be true or false, got {v!r}")
    return v


def _rows(v: Any, name: str, lo: tuple[float, ...], hi: tuple[float, ...]) -> list[list[float]]:
    """Non-empty list of [sample, value, ...] rows with increasing samples and value ranges."""
    width = len(lo) + 1
    if not isinstance(v, list) or not v:
        raise ScenarioError(name, f"must be a non-empty list of {width}-element rows")
    out: list[list[float]] = []
    for i, row in enumerate(v):
        if not isinstance(row, list) or len(row) != width:
            raise ScenarioError(f"{name}[{i}]", f"must have {width} elements, got {row!r}")
        k = _int(row[0], f"{name}[{i}][0]", 0, MAX_DURATION)
        if out and k <= out[-1][0]:
            raise ScenarioError(f"{name}[{i}][0]", f"samples must increase, got {k} after "
                                f"{out[-1][0]}")
        vals = [_float(x, f"{name}[{i}][{j + 1}]", lo[j], hi[j]) for j, x in enumerate(row[1:])]
        out.append([k, *vals])
    return out


# ambient ranges accepted (K, Pa) and load range (per unit of the design electrical output)
TAMB_RANGE = (233.15, 323.15)
PAMB_RANGE = (85_000.0, 108_000.0)
LOAD_RANGE = (0.3, 1.1)
AMBIENT_KINDS = ("constant", "daily", "table")
LOAD_KINDS = ("constant", "steps", "table", "random")
AMBIENT_DEFAULTS: dict[str, dict[str, Any]] = {
    "constant": {"tamb": 288.15, "pamb": 101_325.0},
    "daily": {"tamb_mean": 288.15, "tamb_amplitude": 10.0, "pamb_mean": 101_325.0,
              "pamb_amplitude": 0.0, "period_h": 24.0, "start_hour": 0.0, "peak_hour": 15.0},
    "table": {"points": [[0, 288.15, 101_325.0]]},
}
LOAD_DEFAULTS: dict[str, dict[str, Any]] = {
    "constant": {"value": 1.0},
    "steps": {"initial": 1.0, "steps": []},
    "table": {"points": [[0, 1.0]]},
    "random": {
        "low": 0.4, "high": 1.0, "initial": None, "hold_min": 60, "hold_max": 250,
        "ramp_fraction": 0.6, "ramp_min": 25, "ramp_max": 150, "max_step": 0.05,
        "max_rate": 0.002,
    },
}
SENSOR_FIELDS = ("tolerance", "resolution", "lf_ratio", "lf_tau")


# ------------------------------------------------------------------ dataclasses


@dataclass(frozen=True)
class AmbientSpec:
    """Ambient temperature [K] and pressure [Pa] over the run (ISA sea level by default)."""

    kind: str = "constant"
    params: dict[str, Any] = field(default_factory=lambda: dict(AMBIENT_DEFAULTS["constant"]))

    @property
    def is_isa(self) -> bool:
        return self.kind == "constant" and self.params == AMBIENT_DEFAULTS["constant"]


@dataclass(frozen=True)
class LoadSpec:
    """Generator electrical load, per unit of the design electrical output (default: random
    levels and ramps over 0.4-1.0 p.u. from the seed's own load stream)."""

    kind: str = "random"
    params: dict[str, Any] = field(default_factory=lambda: dict(LOAD_DEFAULTS["random"]))


@dataclass(frozen=True)
class SensorSpec:
    """Which sensor imperfections are on, and per-channel overrides of their settings."""

    bias: bool = False
    quantise: bool = False
    low_frequency: bool = False
    channels: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def ideal(self) -> bool:
        return not (self.bias or self.quantise or self.low_frequency)


@dataclass(frozen=True)
class NoiseSpec:
    """Sensor noise: on/off and a scale on every sensor standard deviation."""

    enabled: bool = True
    scale: float = 1.0


@dataclass(frozen=True)
class ProfileSpec:
    """Valve-angle operating profile (rad).  ``kind`` and its parameters, see README."""

    kind: str = "random"
    params: dict[str, Any] = field(default_factory=dict)


# parameters and defaults of each profile kind
PROFILE_DEFAULTS: dict[str, dict[str, Any]] = {
    "constant": {"value": 1.0},
    "steps": {"initial": 1.0, "steps": []},
    "table": {"points": [[0, 1.0]]},
    "ramps": {"low": 1.0, "high": 1.3, "ramp": 200, "hold": 150, "start": "low"},
    "random": {
        "low": AV_USEFUL[0], "high": AV_USEFUL[1], "initial": None, "hold_min": 40,
        "hold_max": 200, "ramp_fraction": 0.4, "ramp_min": 20, "ramp_max": 150,
        "max_step": 0.05, "max_rate": 0.004,
    },
}
_REQUIRED = {"constant": ("value",), "steps": ("steps",), "table": ("points",),
             "ramps": (), "random": ()}


@dataclass(frozen=True)
class FaultSpec:
    """Injected fault: code (0 = none), inception sample, ramp duration, size (x nominal)."""

    code: int = NONE
    inception: int = 250
    ramp: int = 1000
    size: float = 1.0

    @property
    def label(self) -> str:
        return FAULT_LABELS[self.code]


@dataclass(frozen=True)
class FaultEntry:
    """One entry of ``[[faults]]``: a preset (``f1``..``f4``, size x nominal) or a library
    fault (``gt_fdi.plant.library.KINDS``, size in its own unit; ``channel`` for sensor
    kinds), with its inception sample and ramp."""

    kind: str
    size: float
    inception: int
    ramp: int
    channel: str = ""

    @property
    def preset(self) -> int:
        """Fault code 1..4 of a preset entry, 0 for a library fault."""
        return int(self.kind[1]) if self.kind in _PRESETS else NONE

    @property
    def label(self) -> str:
        """Ground-truth name: the preset's label or e.g. ``toc_bias``."""
        if self.preset:
            return FAULT_LABELS[self.preset]
        return f"{self.channel}_{self.kind}" if self.channel else self.kind

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"type": self.kind}
        if self.channel:
            d["channel"] = self.channel
        d.update(size=self.size, inception=self.inception, ramp=self.ramp)
        return d


_PRESETS = ("f1", "f2", "f3", "f4")
#: ``[[faults]]`` kinds acting on the fuel path (the actuator): :meth:`Scenario.fuel_path_twin`
#: leaves them out
FUEL_PATH_KINDS = ("f4", "actuator_friction", "actuator_deadband")


@dataclass(frozen=True)
class Scenario:
    """One simulated run.  Build with :meth:`from_dict` / :func:`load_scenario`."""

    name: str
    seed: int
    duration: int
    profile: ProfileSpec = ProfileSpec()
    fault: FaultSpec = FaultSpec()
    noise: NoiseSpec = NoiseSpec()
    role: str = "any"
    suite: str = ""
    description: str = ""
    plant: dict[str, float] = field(default_factory=dict)
    source: str = ""
    ambient: AmbientSpec = AmbientSpec()
    load: LoadSpec = LoadSpec()
    sensors: SensorSpec = SensorSpec()
    faults: tuple[FaultEntry, ...] = ()  # the [[faults]] entries, beside [fault]

    def twin(self) -> Scenario:
        """The fault-free, noise-free twin: same seed, duration and valve profile."""
        return replace(self, name=self.name + "_twin", fault=FaultSpec(), faults=(),
                       noise=NoiseSpec(enabled=False, scale=self.noise.scale))

    def fuel_path_twin(self) -> Scenario:
        """The noise-free twin that keeps every fault outside the fuel path: the fuel actuator's
        faults (``f4``, ``actuator_friction``, ``actuator_deadband``) and the ``ff`` meter's
        sensor faults are dropped, every other fault stays. Its ``ff`` is the fuel a healthy
        actuator and meter would deliver to this (possibly faulty) plant under the same load:
        the noise-free reference of the fuel-path residual, which watches the actuator and
        not the gas path (the governor's answer to a gas-path fault is not a fuel-path fault).
        The same as :meth:`twin` when every fault is in the fuel path."""
        keep = tuple(f for f in self.faults
                     if f.kind not in FUEL_PATH_KINDS and f.channel != "ff")
        fault = FaultSpec() if self.fault.code == FUEL_ACTUATOR_FRICTION else self.fault
        return replace(self, name=self.name + "_fuel_twin", fault=fault, faults=keep,
                       noise=NoiseSpec(enabled=False, scale=self.noise.scale))

    @property
    def fault_labels(self) -> tuple[str, ...]:
        """Names of every injected fault: ``[fault]`` first (if any), then ``[[faults]]``."""
        head = (self.fault.label,) if self.fault.code != NONE else ()
        return head + tuple(f.label for f in self.faults)

    @property
    def first_inception(self) -> int | None:
        """Earliest inception sample over every injected fault (None when fault-free)."""
        ks = [f.inception for f in self.faults]
        if self.fault.code != NONE:
            ks.append(self.fault.inception)
        return min(ks) if ks else None

    @property
    def first_fault(self) -> tuple[int, float | None]:
        """Code and size of the earliest injected fault: ``[fault]`` or a preset entry of
        ``[[faults]]`` give f1-f4 and the size x nominal, a library fault ``UNKNOWN`` and
        ``None`` (its size is in its own unit); ``(NONE, None)`` when fault-free. The code
        every score and training split uses, with :attr:`first_inception`."""
        first: tuple[int, int, float | None] | None = None
        if self.fault.code != NONE:
            first = (self.fault.inception, self.fault.code, self.fault.size)
        for f in self.faults:
            if first is None or f.inception < first[0]:
                first = (f.inception, f.preset or UNKNOWN, f.size if f.preset else None)
        return (NONE, None) if first is None else (first[1], first[2])

    def with_fault(self, fault: int | str, size: float = 1.0, inception: int = 250,
                   ramp: int = 1000) -> Scenario:
        """Copy with another fault (validated like a file)."""
        d = self.to_dict()
        d["fault"] = {"type": fault, "inception": inception, "ramp": ramp, "size": size}
        return Scenario.from_dict(d, source=self.source)

    # ---------------------------------------------------------------- (de)serialisation

    @classmethod
    def from_dict(cls, d: dict[str, Any], source: str = "") -> Scenario:
        """Validate a mapping (as read from TOML) into a Scenario."""
        d = _table(d, "<scenario>")
        top = ("name", "description", "seed", "duration", "role", "suite", "noise", "profile",
               "fault", "faults", "plant", "ambient", "load", "sensors")
        _unknown(d, top, "")
        name = _str(_take(d, "name", ""), "name")
        if not name.strip():
            raise ScenarioError("name", "must not be empty")
        seed = _int(_take(d, "seed", ""), "seed", 0, 2**63 - 1)
        duration = _int(_take(d, "duration", ""), "duration", 1, MAX_DURATION)
        role = _str(d.get("role", "any"), "role")
        if role not in ROLES:
            raise ScenarioError("role", f"{role!r} unknown; allowed {list(ROLES)}")
        suite = _str(d.get("suite", ""), "suite")
        description = _str(d.get("description", ""), "description")
        noise = cls._noise(_table(d.get("noise", {}), "noise"))
        profile = cls._profile(_table(_take(d, "profile", ""), "profile"), duration)
        fault = cls._fault(_table(d.get("fault", {"type": "none"}), "fault"), duration)
        from gt_fdi.scenario_faults import parse_faults
        faults = parse_faults(d.get("faults", []), duration, fault)
        plant = cls._plant(_table(d.get("plant", {}), "plant"))
        ambient = cls._ambient(_table(d.get("ambient", {"type": "constant"}), "ambient"))
        load = cls._load(_table(d.get("load", {"type": "random"}), "load"))
        sensors = cls._sensors(_table(d.get("sensors", {}), "sensors"))
        return cls(name=name, seed=seed, duration=duration, profile=profile, fault=fault,
                   noise=noise, role=role, suite=suite, description=description, plant=plant,
                   source=source, ambient=ambient, load=load, sensors=sensors, faults=faults)

    @staticmethod
    def _ambient(t: dict[str, Any]) -> AmbientSpec:
        kind = _take(t, "type", "ambient.")
        if kind not in AMBIENT_KINDS:
            raise ScenarioError("ambient.type", f"{kind!r} unknown; allowed "
                                f"{list(AMBIENT_KINDS)}")
        defaults = AMBIENT_DEFAULTS[kind]
        _unknown(t, ("type", *defaults), "ambient.")
        p = {**defaults, **{k: v for k, v in t.items() if k != "type"}}
        pre = "ambient."
        if kind == "constant":
            p["tamb"] = _float(p["tamb"], pre + "tamb", *TAMB_RANGE)
            p["pamb"] = _float(p["pamb"], pre + "pamb", *PAMB_RANGE)
        elif kind == "daily":
            p["tamb_mean"] = _float(p["tamb_mean"], pre + "tamb_mean", *TAMB_RANGE)
            p["tamb_amplitude"] = _float(p["tamb_amplitude"], pre + "tamb_amplitude", 0.0, 25.0)
            p["pamb_mean"] = _float(p["pamb_mean"], pre + "pamb_mean", *PAMB_RANGE)
            p["pamb_amplitude"] = _float(p["pamb_amplitude"], pre + "pamb_amplitude", 0.0,
                                         3000.0)
            p["period_h"] = _float(p["period_h"], pre + "period_h", 0.0, 1000.0, lo_open=True)
            p["start_hour"] = _float(p["start_hour"], pre + "start_hour", 0.0, 1000.0)
            p["peak_hour"] = _float(p["peak_hour"], pre + "peak_hour", 0.0, 1000.0)
            for lo_hi, key in ((TAMB_RANGE, "tamb"), (PAMB_RANGE, "pamb")):
                m, a = p[f"{key}_mean"], p[f"{key}_amplitude"]
                if m - a < lo_hi[0] or m + a > lo_hi[1]:
                    raise ScenarioError(pre + f"{key}_amplitude", f"mean +- amplitude must stay "
                                        f"in [{lo_hi[0]}, {lo_hi[1]}]")
        else:
            p["points"] = _rows(p["points"], pre + "points", (TAMB_RANGE[0], PAMB_RANGE[0]),
                                (TAMB_RANGE[1], PAMB_RANGE[1]))
        return AmbientSpec(kind=kind, params=p)

    @staticmethod
    def _load(t: dict[str, Any]) -> LoadSpec:
        kind = _take(t, "type", "load.")
        if kind not in LOAD_KINDS:
            raise ScenarioError("load.type", f"{kind!r} unknown; allowed {list(LOAD_KINDS)}")
        defaults = LOAD_DEFAULTS[kind]
        _unknown(t, ("type", *defaults), "load.")
        p = {**defaults, **{k: v for k, v in t.items() if k != "type"}}
        if kind == "constant":
            p["value"] = _float(p["value"], "load.value", *LOAD_RANGE)
        elif kind == "steps":
            p["initial"] = _float(p["initial"], "load.initial", *LOAD_RANGE)
            p["steps"] = (_rows(p["steps"], "load.steps", (LOAD_RANGE[0],), (LOAD_RANGE[1],))
                          if p["steps"] else [])
        elif kind == "table":
            p["points"] = _rows(p["points"], "load.points", (LOAD_RANGE[0],), (LOAD_RANGE[1],))
        else:
            pre = "load."
            p["low"] = _float(p["low"], pre + "low", *LOAD_RANGE)
            p["high"] = _float(p["high"], pre + "high", *LOAD_RANGE)
            if p["high"] <= p["low"]:
                raise ScenarioError(pre + "high", f"must exceed low ({p['low']})")
            if p["initial"] is not None:
                p["initial"] = _float(p["initial"], pre + "initial", p["low"], p["high"])
            for key in ("hold_min", "ramp_min"):
                p[key] = _int(p[key], pre + key, 1, MAX_DURATION)
            p["hold_max"] = _int(p["hold_max"], pre + "hold_max", p["hold_min"], MAX_DURATION)
            p["ramp_max"] = _int(p["ramp_max"], pre + "ramp_max", p["ramp_min"], MAX_DURATION)
            p["ramp_fraction"] = _float(p["ramp_fraction"], pre + "ramp_fraction", 0.0, 1.0)
            p["max_step"] = _float(p["max_step"], pre + "max_step", 0.0, 1.0)
            p["max_rate"] = _float(p["max_rate"], pre + "max_rate", 0.0, 1.0, lo_open=True)
        return LoadSpec(kind=kind, params=p)

    @staticmethod
    def _sensors(t: dict[str, Any]) -> SensorSpec:
        from gt_fdi.plant.sensors import CHANNEL_NAMES
        _unknown(t, ("bias", "quantise", "low_frequency", *CHANNEL_NAMES), "sensors.")
        flags = {k: _bool(t.get(k, False), "sensors." + k)
                 for k in ("bias", "quantise", "low_frequency")}
        channels: dict[str, dict[str, float]] = {}
        for c in CHANNEL_NAMES:
            if c not in t:
                continue
            ct = _table(t[c], "sensors." + c)
            _unknown(ct, SENSOR_FIELDS, f"sensors.{c}.")
            channels[c] = {k: _float(v, f"sensors.{c}.{k}", 0.0, 1e7) for k, v in ct.items()}
        return SensorSpec(channels=channels, **flags)

    @staticmethod
    def _noise(t: dict[str, Any]) -> NoiseSpec:
        _unknown(t, ("enabled", "scale"), "noise.")
        enabled = t.get("enabled", True)
        if not isinstance(enabled, bool):
            raise ScenarioError("noise.enabled", f"must be true or false, got {enabled!r}")
        scale = _float(t.get("scale", 1.0), "noise.scale", 0.0, 10.0)
        return NoiseSpec(enabled=enabled, scale=scale)

    @staticmethod
    def _profile(t: dict[str, Any], duration: int) -> ProfileSpec:
        kind = _take(t, "type", "profile.")
        if kind not in PROFILE_KINDS:
            raise ScenarioError("profile.type", f"{kind!r} unknown; allowed {list(PROFILE_KINDS)}")
        defaults = PROFILE_DEFAULTS[kind]
        _unknown(t, ("type", *defaults), "profile.")
        for key in _REQUIRED[kind]:
            _take(t, key, "profile.")
        p = {**defaults, **{k: v for k, v in t.items() if k != "type"}}
        pre = "profile."
        if kind == "constant":
            p["value"] = _angle(p["value"], pre + "value")
        elif kind == "steps":
            p["initial"] = _angle(p["initial"], pre + "initial")
            p["steps"] = [list(x) for x in _points(p["steps"], pre + "steps", duration)]
        elif kind == "table":
            p["points"] = [list(x) for x in _points(p["points"], pre + "points", duration)]
        elif kind in ("ramps", "random"):
            p["low"] = _angle(p["low"], pre + "low")
            p["high"] = _angle(p["high"], pre + "high")
            if p["high"] <= p["low"]:
                raise ScenarioError(pre + "high", f"must exceed low ({p['low']})")
            if kind == "ramps":
                p["ramp"] = _int(p["ramp"], pre + "ramp", 1, MAX_DURATION)
                p["hold"] = _int(p["hold"], pre + "hold", 0, MAX_DURATION)
                if p["start"] not in ("low", "high"):
                    raise ScenarioError(pre + "start", f"{p['start']!r}; allowed ['low', 'high']")
            else:
                if p["initial"] is not None:
                    p["initial"] = _angle(p["initial"], pre + "initial")
                    if not p["low"] <= p["initial"] <= p["high"]:
                        raise ScenarioError(pre + "initial", f"must lie in [low, high] = "
                                            f"[{p['low']}, {p['high']}]")
                p["hold_min"] = _int(p["hold_min"], pre + "hold_min", 1, MAX_DURATION)
                p["hold_max"] = _int(p["hold_max"], pre + "hold_max", p["hold_min"],
                                     MAX_DURATION)
                p["ramp_fraction"] = _float(p["ramp_fraction"], pre + "ramp_fraction", 0.0, 1.0)
                p["ramp_min"] = _int(p["ramp_min"], pre + "ramp_min", 1, MAX_DURATION)
                p["ramp_max"] = _int(p["ramp_max"], pre + "ramp_max", p["ramp_min"],
                                     MAX_DURATION)
                p["max_step"] = _float(p["max_step"], pre + "max_step", 0.0, AV_TRAVEL[1])
                p["max_rate"] = _float(p["max_rate"], pre + "max_rate", 0.0, AV_TRAVEL[1],
                                       lo_open=True)
        return ProfileSpec(kind=kind, params=p)

    @staticmethod
    def _fault(t: dict[str, Any], duration: int) -> FaultSpec:
        _unknown(t, ("type", "inception", "ramp", "size", "magnitude"), "fault.")
        kind = _take(t, "type", "fault.")
        if isinstance(kind, bool) or not isinstance(kind, str | int):
            raise ScenarioError("fault.type", f"must be a name or code; allowed "
                                f"{sorted(_FAULT_KEYS)} or 0..4")
        if isinstance(kind, int):
            if not 0 <= kind <= 4:
                raise ScenarioError("fault.type", f"code {kind} unknown; allowed 0..4")
            code = kind
        else:
            if kind.lower() not in _FAULT_KEYS:
                raise ScenarioError("fault.type", f"{kind!r} unknown; allowed "
                                    f"{sorted(_FAULT_KEYS)}")
            code = _FAULT_KEYS[kind.lower()]
        inception = _int(t.get("inception", min(250, duration)), "fault.inception", 0,
                         duration)
        ramp = _int(t.get("ramp", 1000), "fault.ramp", 0, MAX_DURATION)
        if "size" in t and "magnitude" in t:
            raise ScenarioError("fault.magnitude", "give either size (x nominal) or magnitude "
                                "(absolute), not both")
        if "magnitude" in t:
            from gt_fdi.plant.faults import FAULTS
            from gt_fdi.plant.parameters import DEFAULT
            if code == NONE:
                raise ScenarioError("fault.magnitude", "not allowed with fault type none")
            nominal = FAULTS[code].nominal(DEFAULT)
            mag = _float(t["magnitude"], "fault.magnitude", 0.0, MAX_SIZE * nominal,
                         lo_open=True)
            size = mag / nominal
        else:
            size = _float(t.get("size", 1.0), "fault.size", 0.0, MAX_SIZE, lo_open=True)
        return FaultSpec(code=code, inception=inception, ramp=ramp, size=size)

    @staticmethod
    def _plant(t: dict[str, Any]) -> dict[str, float]:
        from gt_fdi.plant.parameters import PlantParameters
        allowed = tuple(f.name for f in fields(PlantParameters))
        _unknown(t, allowed, "plant.")
        out: dict[str, float] = {}
        for k, v in t.items():
            if k == "nsub":
                out[k] = _int(v, "plant.nsub", 6, 64)
            else:
                out[k] = _float(v, "plant." + k, -1e12, 1e12)
        return out

    def to_dict(self) -> dict[str, Any]:
        """Canonical mapping (TOML-serialisable apart from ``None`` initial values)."""
        d: dict[str, Any] = {"name": self.name, "seed": self.seed, "duration": self.duration}
        if self.description:
            d["description"] = self.description
        d["role"] = self.role
        if self.suite:
            d["suite"] = self.suite
        d["noise"] = {"enabled": self.noise.enabled, "scale": self.noise.scale}
        prof = {"type": self.profile.kind}
        prof.update({k: v for k, v in self.profile.params.items() if v is not None})
        d["profile"] = prof
        if self.fault.code == NONE:
            d["fault"] = {"type": "none"}
        else:
            d["fault"] = {"type": f"f{self.fault.code}", "inception": self.fault.inception,
                          "ramp": self.fault.ramp, "size": self.fault.size}
        if self.faults:
            d["faults"] = [f.to_dict() for f in self.faults]
        if self.plant:
            d["plant"] = dict(self.plant)
        d["ambient"] = {"type": self.ambient.kind, **self.ambient.params}
        d["load"] = {"type": self.load.kind,
                     **{k: v for k, v in self.load.params.items() if v is not None}}
        sens: dict[str, Any] = {"bias": self.sensors.bias, "quantise": self.sensors.quantise,
                                "low_frequency": self.sensors.low_frequency}
        sens.update({c: dict(v) for c, v in self.sensors.channels.items()})
        d["sensors"] = sens
        return d


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ScenarioError("<file>", f"{path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("<file>", f"{path} is not valid TOML: {exc}") from None
    return Scenario.from_dict(data, source=str(path))


def builtin_dir() -> Path:
    """The built-in scenario library (``scenarios/`` at the project root)."""
    return project_root() / "scenarios"
