"""Fleet files: which turbines a fleet has, per site, each with the scenario it runs.

Format (TOML, documented in ``fleets/README.md``)::

    name = "demo"          # fleet name
    seed = 16              # fleet seed: every generated turbine derives from it
    [[sites]]
    name = "north"                                   # a ROS namespace: [A-Za-z][A-Za-z0-9_]*
    scenarios = ["../scenarios/demo_f1.toml",         # one turbine per scenario file
                 {id = "n2", file = "../scenarios/fault_free.toml"}]
    turbines = 4           # and/or N generated turbines (ids "<prefix>000" ...)
    duration = 3000        # their samples
    profile = "random"     # random, ramps, constant or mixed
    [sites.faults]         # optional fault schedule of the generated turbines
    fraction = 0.25        # of the site's generated turbines (rounded), picked by the seed
    kinds = ["f1", "f2", "f3", "f4"]
    size = [0.5, 1.5]      # a number or a [low, high] range (uniform)
    inception = [250, 1500]
    ramp = [0, 1000]

A relative scenario path is read from the fleet file's folder, else from the project root.
Everything generated is deterministic in the fleet seed and the site's position in the file.
Any missing, unknown or out-of-range field raises :class:`FleetError` naming the field.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi.paths import project_root
from gt_fdi.scenario import AV_USEFUL, MAX_DURATION, Scenario, ScenarioError, load_scenario

__all__ = ["FleetError", "FleetSpec", "SiteSpec", "TurbineSpec", "load_fleet", "fleet_from_dict",
           "GENERATED_PROFILES", "FAULT_KINDS"]

GENERATED_PROFILES = ("random", "ramps", "constant", "mixed")
FAULT_KINDS = ("f1", "f2", "f3", "f4")
_SITE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]*\Z")
_TOP = ("name", "description", "seed", "sites")
_SITE = ("name", "scenarios", "turbines", "id_prefix", "duration", "profile", "faults")
_FAULTS = ("fraction", "kinds", "size", "inception", "ramp")
MAX_TURBINES = 100_000
DEFAULT_DURATION = 3000  #: samples of a generated turbine's run unless the site says


class FleetError(ValueError):
    """Invalid fleet file; ``field`` is the dotted name of the offending field."""

    def __init__(self, field_name: str, message: str) -> None:
        super().__init__(f"fleet field '{field_name}': {message}")
        self.field = field_name


@dataclass(frozen=True)
class TurbineSpec:
    """One turbine: its id (unique in the fleet) and the scenario it runs."""

    id: str
    scenario: Scenario


@dataclass(frozen=True)
class SiteSpec:
    """One site: a name (its namespace) and its turbines."""

    name: str
    turbines: tuple[TurbineSpec, ...]

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(t.id for t in self.turbines)


@dataclass(frozen=True)
class FleetSpec:
    """A fleet: its name and its sites."""

    name: str
    sites: tuple[SiteSpec, ...]
    seed: int = 0
    description: str = ""

    @property
    def turbines(self) -> tuple[TurbineSpec, ...]:
        """Every turbine, site after site."""
        return tuple(t for s in self.sites for t in s.turbines)

    def site(self, name: str) -> SiteSpec:
        for s in self.sites:
            if s.name == name:
                return s
        raise KeyError(f"no site {name!r} in fleet {self.name!r}; sites are "
                       f"{[s.name for s in self.sites]}")


# ------------------------------------------------------------------ validation helpers


def _unknown(d: dict[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
    extra = sorted(set(d) - set(allowed))
    if extra:
        raise FleetError(prefix + extra[0], f"unknown field; allowed {list(allowed)}")


def _int(v: Any, name: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise FleetError(name, f"must be an integer in [{lo}, {hi}], got {v!r}")
    if not lo <= v <= hi:
        raise FleetError(name, f"{v} out of range; allowed [{lo}, {hi}]")
    return int(v)


def _range(v: Any, name: str, lo: float, hi: float, integer: bool) -> tuple[float, float]:
    """A number or a ``[low, high]`` pair inside [lo, hi]."""
    pair = list(v) if isinstance(v, list | tuple) else [v, v]
    if len(pair) != 2:
        raise FleetError(name, f"must be a number or [low, high], got {v!r}")
    kind = int if integer else int | float
    for x in pair:
        if isinstance(x, bool) or not isinstance(x, kind) or not lo <= x <= hi:
            what = "an integer" if integer else "a number"
            raise FleetError(name, f"must be {what} or [low, high] within [{lo}, {hi}], "
                             f"got {v!r}")
    if pair[1] < pair[0]:
        raise FleetError(name, f"high {pair[1]} is below low {pair[0]}")
    return float(pair[0]), float(pair[1])


def _scenario_path(file: Any, name: str, base: Path | None) -> Path:
    if not isinstance(file, str) or not file:
        raise FleetError(name, f"must be a scenario file path, got {file!r}")
    p = Path(file)
    if p.is_absolute():
        cands = [p]
    else:
        cands = ([base / p] if base is not None else []) + [Path.cwd() / p, project_root() / p]
    for c in cands:
        if c.is_file():
            return c.resolve()
    raise FleetError(name, f"scenario file {file!r} not found (looked in "
                     f"{', '.join(str(c.parent) for c in cands)})")


# ------------------------------------------------------------------ sites


def _listed(v: Any, pre: str, base: Path | None) -> list[TurbineSpec]:
    if not isinstance(v, list):
        raise FleetError(pre, f"must be a list of scenario files, got {v!r}")
    out = []
    for j, e in enumerate(v):
        name = f"{pre}[{j}]"
        if isinstance(e, dict):
            _unknown(e, ("id", "file"), name + ".")
            if "file" not in e:
                raise FleetError(name + ".file", "missing (required)")
            path, tid = _scenario_path(e["file"], name + ".file", base), e.get("id")
        else:
            path, tid = _scenario_path(e, name, base), None
        try:
            sc = load_scenario(path)
        except ScenarioError as exc:
            raise FleetError(name, f"{path}: {exc}") from exc
        out.append(TurbineSpec(_check_id(sc.name if tid is None else tid, name), sc))
    return out


def _check_id(tid: Any, name: str) -> str:
    if not isinstance(tid, str) or not _ID.match(tid):
        raise FleetError(name, f"turbine id {tid!r} invalid: letters, digits, '_', '.', '-', "
                         "starting with a letter or digit")
    return tid


def _profile(kind: str, rng: np.random.Generator) -> dict[str, Any]:
    if kind == "mixed":
        kind = GENERATED_PROFILES[int(rng.integers(0, 3))]
    if kind == "constant":
        return {"type": "constant", "value": round(float(rng.uniform(*AV_USEFUL)), 4)}
    if kind == "ramps":
        lo = round(float(rng.uniform(AV_USEFUL[0], 1.15)), 4)
        return {"type": "ramps", "low": lo, "high": round(lo + float(rng.uniform(0.1, 0.3)), 4)}
    return {"type": "random"}


def _generated(t: dict[str, Any], pre: str, site_name: str, seed: int,
               index: int) -> list[TurbineSpec]:
    n = _int(t["turbines"], pre + "turbines", 0, MAX_TURBINES)
    duration = _int(t.get("duration", DEFAULT_DURATION), pre + "duration", 1, MAX_DURATION)
    kind = t.get("profile", "random")
    if kind not in GENERATED_PROFILES:
        raise FleetError(pre + "profile", f"{kind!r} unknown; allowed {list(GENERATED_PROFILES)}")
    prefix = t.get("id_prefix", f"{site_name}-")
    if not isinstance(prefix, str):
        raise FleetError(pre + "id_prefix", f"must be a string, got {prefix!r}")
    rng = np.random.default_rng([int(seed), int(index)])
    seeds = rng.integers(0, 2**31 - 1, size=n)
    profiles = [_profile(kind, rng) for _ in range(n)]
    faults = _schedule(t.get("faults"), pre + "faults.", n, duration, rng)
    width = len(str(max(n - 1, 0)))
    out = []
    for i in range(n):
        tid = _check_id(f"{prefix}{i:0{width}d}", pre + "id_prefix")
        d = {"name": tid, "seed": int(seeds[i]), "duration": duration,
             "profile": profiles[i], "role": "any", "suite": "fleet"}
        if faults[i] is not None:
            d["fault"] = faults[i]
        try:
            sc = Scenario.from_dict(d, source=f"{pre}turbine {tid}")
        except ScenarioError as exc:
            raise FleetError(pre + ("faults" if faults[i] else "turbines"), str(exc)) from exc
        out.append(TurbineSpec(tid, sc))
    return out


def _schedule(f: Any, pre: str, n: int, duration: int,
              rng: np.random.Generator) -> list[dict[str, Any] | None]:
    """Per generated turbine its ``[fault]`` table, or None (fault-free)."""
    if f is None:
        return [None] * n
    if not isinstance(f, dict):
        raise FleetError(pre[:-1], f"must be a table, got {f!r}")
    _unknown(f, _FAULTS, pre)
    frac = f.get("fraction", 1.0)
    if isinstance(frac, bool) or not isinstance(frac, int | float) or not 0 <= frac <= 1:
        raise FleetError(pre + "fraction", f"must be a number in [0, 1], got {frac!r}")
    kinds = f.get("kinds", list(FAULT_KINDS))
    if not isinstance(kinds, list) or not kinds or any(k not in FAULT_KINDS for k in kinds):
        raise FleetError(pre + "kinds", f"must be a non-empty list of {list(FAULT_KINDS)}, "
                         f"got {kinds!r}")
    size = _range(f.get("size", 1.0), pre + "size", 0.0, 5.0, integer=False)
    inc = _range(f.get("inception", 250), pre + "inception", 0, duration - 1, integer=True)
    ramp = _range(f.get("ramp", 1000), pre + "ramp", 0, MAX_DURATION, integer=True)
    k = int(round(frac * n))
    faulty = set(rng.permutation(n)[:k].tolist())
    out: list[dict[str, Any] | None] = []
    for i in range(n):
        kind = kinds[int(rng.integers(0, len(kinds)))]
        s = round(float(rng.uniform(*size)), 4)
        a = int(rng.integers(int(inc[0]), int(inc[1]) + 1))
        r = int(rng.integers(int(ramp[0]), int(ramp[1]) + 1))
        out.append({"type": kind, "size": s, "inception": a, "ramp": r} if i in faulty
                   else None)
    return out


def _site(t: Any, i: int, seed: int, base: Path | None) -> SiteSpec:
    pre = f"sites[{i}]."
    if not isinstance(t, dict):
        raise FleetError(pre[:-1], f"must be a table, got {t!r}")
    _unknown(t, _SITE, pre)
    name = t.get("name")
    if name is None:
        raise FleetError(pre + "name", "missing (required)")
    if not isinstance(name, str) or not _SITE_NAME.match(name):
        raise FleetError(pre + "name", f"{name!r} is not a namespace name: a letter, then "
                         "letters, digits or '_'")
    if "scenarios" not in t and "turbines" not in t:
        raise FleetError(pre + "turbines", "missing: a site needs 'scenarios' or 'turbines'")
    if "turbines" not in t:
        for key in ("duration", "profile", "faults", "id_prefix"):
            if key in t:
                raise FleetError(pre + key, "only applies to generated turbines ('turbines')")
    turbines = _listed(t["scenarios"], pre + "scenarios", base) if "scenarios" in t else []
    if "turbines" in t:
        turbines += _generated(t, pre, name, seed, i)
    if not turbines:
        raise FleetError(pre + "turbines", "the site has no turbine")
    return SiteSpec(name, tuple(turbines))


def fleet_from_dict(d: Any, base: Path | None = None) -> FleetSpec:
    """Validate a mapping (as read from TOML); ``base``: folder of relative scenario paths."""
    if not isinstance(d, dict):
        raise FleetError("<fleet>", f"must be a table, got {type(d).__name__}")
    _unknown(d, _TOP, "")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise FleetError("name", f"must be a non-empty string, got {name!r}")
    seed = _int(d.get("seed", 0), "seed", 0, 2**63 - 1)
    desc = d.get("description", "")
    if not isinstance(desc, str):
        raise FleetError("description", f"must be a string, got {desc!r}")
    sites = d.get("sites")
    if not isinstance(sites, list) or not sites:
        raise FleetError("sites", "missing or empty: a fleet needs at least one [[sites]]")
    specs = tuple(_site(t, i, seed, base) for i, t in enumerate(sites))
    seen: dict[str, str] = {}
    for i, s in enumerate(specs):
        if any(s.name == o.name for o in specs[:i]):
            raise FleetError(f"sites[{i}].name", f"site {s.name!r} appears twice")
        for t in s.turbines:
            if t.id in seen:
                raise FleetError(f"sites[{i}]", f"turbine id {t.id!r} is already used in site "
                                 f"{seen[t.id]!r}")
            seen[t.id] = s.name
    return FleetSpec(name, specs, seed, desc)


def load_fleet(path: str | Path) -> FleetSpec:
    """Read and validate a fleet file (relative paths: as given, then the project root)."""
    p = Path(path)
    if not p.is_absolute() and not p.is_file():
        p = project_root() / p
    try:
        with p.open("rb") as fh:
            d = tomllib.load(fh)
    except FileNotFoundError:
        raise FleetError("<file>", f"fleet file {str(path)!r} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise FleetError("<file>", f"{p}: not valid TOML: {exc}") from exc
    return fleet_from_dict(d, base=p.parent)
