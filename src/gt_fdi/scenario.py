"""Scenario files: what one simulated run is (seed, duration, noise, valve-angle profile, fault).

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

from gt_fdi import FAULT_LABELS, NONE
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


# ------------------------------------------------------------------ dataclasses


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

    def twin(self) -> Scenario:
        """The fault-free, noise-free twin: same seed, duration and valve profile."""
        return replace(self, name=self.name + "_twin", fault=FaultSpec(), noise=NoiseSpec(
            enabled=False, scale=self.noise.scale))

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
               "fault", "plant")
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
        plant = cls._plant(_table(d.get("plant", {}), "plant"))
        return cls(name=name, seed=seed, duration=duration, profile=profile, fault=fault,
                   noise=noise, role=role, suite=suite, description=description, plant=plant,
                   source=source)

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
        if self.plant:
            d["plant"] = dict(self.plant)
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
