"""Identification data sets: simulator runs (fault-free, and fault runs) from scenario files.

The residual bank is identified from simulator runs described by scenario files in
``scenarios/ident/`` (format: ``scenarios/README.md``; the split of each file is given by its
``suite`` tag, see ``scenarios/ident/README.md``):

============= ================= ================ ===============================================
split         suite             role             used for
============= ================= ================ ===============================================
train         ident-train       train            fitting the predictors (LM / least squares)
validation    ident-validation  validation       early stopping, neuron selection, Table 1 val
threshold     ident-threshold   validation       thresholds mu +- beta sigma (Table 3)
modesel       ident-modesel     validation       prediction-mode decision (f1-f4, FAR, drift)
classifier    isolate-train     train            fault runs for the classifier patterns
test          ident-test        test             evaluation only -- training refuses it
============= ================= ================ ===============================================

Every run is simulated with sensor noise, and its fault-free, noise-free twin (same seed and
valve profile) is kept beside it, so the model error can be separated from the sensor noise.
Generation is deterministic (the scenario seeds fix profile and noise), and
:attr:`Dataset.hash` -- SHA-256 over the scenario definitions and every measurement array --
identifies the data a model was trained on.

Training guard: :func:`generate` with ``purpose="training"`` (what ``gt-fdi train`` uses)
raises :class:`TestScenarioError` naming the scenario if any scenario has role ``"test"``, in
whatever split it was put, **or** has the seed or the content (:func:`content_hash`: what is
simulated, without the labels) of a test-role scenario of ``scenarios/``, so a relabelled copy
of a test run is refused too (``docs/evaluation.md``).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import INPUTS, NONE, OUTPUTS
from gt_fdi.scenario import AV_USEFUL, Scenario, builtin_dir, load_scenario

__all__ = [
    "SPLITS",
    "SPLIT_SUITES",
    "SPLIT_ROLES",
    "TRAINING_SPLITS",
    "TestScenarioError",
    "RunData",
    "Dataset",
    "ident_dir",
    "load_split_scenarios",
    "check_not_test",
    "content_hash",
    "test_scenarios",
    "generate",
]

#: Splits in the order they are generated and reported.
SPLITS = ("train", "validation", "threshold", "modesel", "classifier", "test")
#: Suite tag of the scenario files of each split.
SPLIT_SUITES = {
    "train": "ident-train",
    "validation": "ident-validation",
    "threshold": "ident-threshold",
    "modesel": "ident-modesel",
    "classifier": "isolate-train",
    "test": "ident-test",
}
#: Scenario role each split requires.
SPLIT_ROLES = {
    "train": "train",
    "validation": "validation",
    "threshold": "validation",
    "modesel": "validation",
    "classifier": "train",
    "test": "test",
}
#: Splits the training pipeline uses (never ``test``).
TRAINING_SPLITS = ("train", "validation", "threshold", "modesel", "classifier")

_SUITE_SPLIT = {v: k for k, v in SPLIT_SUITES.items()}


class TestScenarioError(ValueError):
    """A test scenario (by role, seed or content) was given to training."""

    __test__ = False  # not a pytest test class

    def __init__(self, scenario: Scenario, split: str, why: str = "has role 'test'") -> None:
        where = f" ({scenario.source})" if scenario.source else ""
        super().__init__(
            f"scenario '{scenario.name}'{where} {why} and was given to training "
            f"(split '{split}'): test runs must never be seen by training, threshold setting "
            "or model selection"
        )
        self.scenario = scenario
        self.split = split


def ident_dir() -> Path:
    """The shipped identification scenarios (``scenarios/ident/``)."""
    return builtin_dir() / "ident"


def load_split_scenarios(directory: str | Path | None = None,
                         splits: Iterable[str] = SPLITS) -> dict[str, list[Scenario]]:
    """Read every ``*.toml`` in ``directory`` (default :func:`ident_dir`) and group by split.

    The split of a file is its ``suite`` tag (:data:`SPLIT_SUITES`); files with another suite
    are ignored. Each split's scenarios are sorted by name. A file whose role does not match
    its split's role (:data:`SPLIT_ROLES`) raises ``ValueError`` naming the file.
    """
    d = Path(directory) if directory is not None else ident_dir()
    if not d.is_dir():
        raise FileNotFoundError(f"scenario directory {d} does not exist")
    want = tuple(splits)
    out: dict[str, list[Scenario]] = {s: [] for s in want}
    for path in sorted(d.glob("*.toml")):
        sc = load_scenario(path)
        split = _SUITE_SPLIT.get(sc.suite)
        if split is None or split not in out:
            continue
        if sc.role != SPLIT_ROLES[split]:
            raise ValueError(f"{path}: suite '{sc.suite}' (split '{split}') needs role "
                             f"'{SPLIT_ROLES[split]}', the file says '{sc.role}'")
        out[split].append(sc)
    for split in out:
        out[split].sort(key=lambda s: s.name)
    return out


_LABELS = ("name", "description", "role", "suite")


def content_hash(sc: Scenario) -> str:
    """SHA-256 of what a scenario simulates: every field but its labels (name, description,
    role, suite) and source path. The seed only drives the sensor noise and random profiles,
    so it is left out when the noise is off and the profile is not random: two scenarios with
    the same content hash simulate the same run."""
    d = {k: v for k, v in sc.to_dict().items() if k not in _LABELS}
    if not sc.noise.enabled and sc.profile.kind != "random":
        d.pop("seed")
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()


_TEST_CACHE: dict[tuple[str, tuple[tuple[str, float], ...]], list[Scenario]] = {}


def test_scenarios(directory: str | Path | None = None) -> list[Scenario]:
    """Every scenario file with role ``"test"`` under ``directory`` (default: the project's
    ``scenarios/``, all sub-folders), cached while the files are unchanged."""
    d = Path(directory) if directory is not None else builtin_dir()
    files = sorted(d.rglob("*.toml"))
    key = (str(d), tuple((str(p), p.stat().st_mtime) for p in files))
    if key not in _TEST_CACHE:
        _TEST_CACHE.clear()
        _TEST_CACHE[key] = [s for s in (load_scenario(p) for p in files) if s.role == "test"]
    return _TEST_CACHE[key]


test_scenarios.__test__ = False  # not a pytest test function


def check_not_test(scenarios: Mapping[str, Sequence[Scenario]],
                   known: Sequence[Scenario] | None = None) -> None:
    """Raise :class:`TestScenarioError` for the first scenario that has role ``"test"``, or
    the seed or :func:`content_hash` of a test-role scenario in ``known`` (default
    :func:`test_scenarios`), whatever its own label."""
    known = test_scenarios() if known is None else known
    seeds = {s.seed: s for s in known}
    hashes = {content_hash(s): s for s in known}
    for split, items in scenarios.items():
        for sc in items:
            if sc.role == "test":
                raise TestScenarioError(sc, split)
            if sc.seed in seeds:
                raise TestScenarioError(sc, split, f"has the seed {sc.seed} of test scenario "
                                        f"'{seeds[sc.seed].name}'")
            h = content_hash(sc)
            if h in hashes:
                raise TestScenarioError(sc, split, "has the content of test scenario "
                                        f"'{hashes[h].name}'")


@dataclass
class RunData:
    """One simulated run: the six measurements, fault truth and the noise-free twin outputs."""

    scenario: Scenario
    measurements: np.ndarray  #: (N, 6) av, ff, qoc, toc, pocc, pccb (SI units)
    fault: np.ndarray  #: (N,) fault code per sample (truth)
    fault_size: np.ndarray  #: (N,) current severity, x nominal
    twin: np.ndarray | None = None  #: (N, 4) fault-free, noise-free outputs (same profile)

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def u(self) -> np.ndarray:
        """(N, 2) inputs av [rad], ff [kg/s]."""
        return self.measurements[:, : len(INPUTS)]

    @property
    def y(self) -> np.ndarray:
        """(N, 4) outputs qoc [N m], toc [K], pocc [Pa], pccb [Pa]."""
        return self.measurements[:, len(INPUTS):]

    @property
    def inception(self) -> int | None:
        """First faulty sample (k0), ``None`` for a fault-free run."""
        idx = np.flatnonzero(self.fault != NONE)
        return int(idx[0]) if idx.size else None

    @property
    def fault_code(self) -> int:
        """The earliest injected fault: f1-f4, UNKNOWN for a library fault, NONE if none
        (:attr:`gt_fdi.scenario.Scenario.first_fault`, ``[fault]`` or ``[[faults]]``)."""
        return self.scenario.first_fault[0]

    def __len__(self) -> int:
        return int(self.measurements.shape[0])


def _scenario_digest(sc: Scenario) -> dict[str, Any]:
    d = sc.to_dict()
    return json.loads(json.dumps(d, sort_keys=True, default=str))


@dataclass
class Dataset:
    """Runs per split, with the hash that identifies them."""

    splits: dict[str, list[RunData]]
    purpose: str = "training"
    max_duration: int | None = None
    hash: str = field(default="")

    def __post_init__(self) -> None:
        if not self.hash:
            self.hash = self.compute_hash()

    def compute_hash(self) -> str:
        """SHA-256 over split names, scenario definitions and measurement arrays, in order."""
        h = hashlib.sha256()
        for split in SPLITS:
            for run in self.splits.get(split, []):
                h.update(split.encode())
                h.update(json.dumps(_scenario_digest(run.scenario), sort_keys=True).encode())
                m = np.ascontiguousarray(run.measurements, dtype=np.float64)
                h.update(f"{m.shape}".encode())
                h.update(m.tobytes())
        return h.hexdigest()

    def runs(self, split: str) -> list[RunData]:
        return self.splits.get(split, [])

    def u(self, split: str) -> list[np.ndarray]:
        return [r.u for r in self.runs(split)]

    def y(self, split: str, output: int | str) -> list[np.ndarray]:
        i = OUTPUTS.index(output) if isinstance(output, str) else int(output)
        return [r.y[:, i] for r in self.runs(split)]

    def twin(self, split: str, output: int | str) -> list[np.ndarray]:
        i = OUTPUTS.index(output) if isinstance(output, str) else int(output)
        out = []
        for r in self.runs(split):
            if r.twin is None:
                raise ValueError(f"run {r.name} has no noise-free twin")
            out.append(r.twin[:, i])
        return out

    def n_samples(self, split: str) -> int:
        return int(sum(len(r) for r in self.runs(split)))

    def summary(self) -> dict[str, Any]:
        """JSON-able description: per split the scenarios, samples and valve-angle coverage."""
        out: dict[str, Any] = {"hash": self.hash, "purpose": self.purpose,
                               "max_duration": self.max_duration, "splits": {}}
        for split in SPLITS:
            runs = self.runs(split)
            if not runs:
                continue
            av = np.concatenate([r.u[:, 0] for r in runs])
            out["splits"][split] = {
                "runs": [{"name": r.name, "seed": r.scenario.seed, "samples": len(r),
                          "fault": r.fault_code, "size": r.scenario.first_fault[1]
                          if r.fault_code else 0.0, "source": _rel(r.scenario.source)}
                         for r in runs],
                "samples": int(av.size),
                "av_range_rad": [float(av.min()), float(av.max())],
                "av_coverage": coverage(av),
            }
        return out

    def scenario_names(self) -> dict[str, list[str]]:
        return {s: [r.name for r in self.runs(s)] for s in SPLITS if self.runs(s)}

    # ------------------------------------------------------------------ files

    def save(self, directory: str | Path) -> Path:
        """Write ``<split>.npz`` per split (arrays ``<run>.measurements`` / ``.fault`` /
        ``.fault_size`` / ``.twin``) and ``dataset.json`` (summary, scenario definitions,
        units). Returns the JSON path."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        scen: dict[str, list[dict[str, Any]]] = {}
        for split in SPLITS:
            runs = self.runs(split)
            if not runs:
                continue
            arrays: dict[str, np.ndarray] = {}
            for r in runs:
                arrays[f"{r.name}.measurements"] = r.measurements
                arrays[f"{r.name}.fault"] = r.fault
                arrays[f"{r.name}.fault_size"] = r.fault_size
                if r.twin is not None:
                    arrays[f"{r.name}.twin"] = r.twin
            np.savez_compressed(d / f"{split}.npz", **arrays)
            scen[split] = [_scenario_digest(r.scenario) for r in runs]
        meta = {
            **self.summary(),
            "columns": {"measurements": ["av[rad]", "ff[kg/s]", "qoc[N m]", "toc[K]",
                                         "pocc[Pa]", "pccb[Pa]"],
                        "twin": ["qoc[N m]", "toc[K]", "pocc[Pa]", "pccb[Pa]"],
                        "fault": "code per sample (0 = none)",
                        "fault_size": "severity, x nominal"},
            "scenarios": scen,
        }
        path = d / "dataset.json"
        path.write_text(json.dumps(meta, indent=2, default=str) + "\n")
        return path


def _rel(source: str) -> str:
    if not source:
        return ""
    try:
        return str(Path(source).resolve().relative_to(builtin_dir().parent))
    except ValueError:
        return source


def coverage(av: np.ndarray, bins: int = 11) -> float:
    """Fraction of equal-width bins of the useful valve range (0.95-1.50 rad) holding at
    least 1 % of the samples: 1.0 means the whole operating range is represented."""
    lo, hi = AV_USEFUL
    counts, _ = np.histogram(np.clip(av, lo, hi), bins=bins, range=(lo, hi))
    return float(np.mean(counts >= 0.01 * max(1, av.size)))


def _cap(sc: Scenario, max_duration: int | None) -> Scenario:
    if max_duration is None or sc.duration <= max_duration:
        return sc
    d = sc.to_dict()
    d["duration"] = int(max_duration)
    if "inception" in d.get("fault", {}):
        # keep a faulty tail in shortened fault runs
        d["fault"]["inception"] = min(d["fault"]["inception"], max(1, max_duration // 4))
        d["fault"]["ramp"] = min(d["fault"]["ramp"], max(1, max_duration // 2))
    return Scenario.from_dict(d, source=sc.source)


def _simulate(scenarios: Sequence[Scenario]) -> list[RunData]:
    from gt_fdi.plant import simulate, simulate_batch

    if not scenarios:
        return []
    noisy = simulate_batch(list(scenarios), noise=True)
    out = []
    for sc, res in zip(scenarios, noisy, strict=True):
        if res.error is not None:
            raise RuntimeError(f"scenario '{sc.name}' ({sc.source}): {res.error}")
        twin = simulate(sc, noise=False, fault=False)
        out.append(RunData(scenario=sc, measurements=res.measurements,
                           fault=np.asarray(res.fault, dtype=np.int64),
                           fault_size=np.asarray(res.fault_size, dtype=np.float64),
                           twin=twin.outputs))
    return out


def generate(
    scenarios: Mapping[str, Sequence[Scenario]] | None = None,
    *,
    purpose: str = "training",
    max_duration: int | None = None,
) -> Dataset:
    """Simulate the scenarios of every split (with sensor noise) and their noise-free twins.

    Args:
        scenarios: scenarios per split; default: the shipped ``scenarios/ident`` files (for
            ``purpose="training"`` only the :data:`TRAINING_SPLITS`).
        purpose: ``"training"`` refuses every scenario with role ``"test"``
            (:class:`TestScenarioError`); ``"evaluation"`` allows them.
        max_duration: cap every run at this many samples (small test pipelines); fault runs
            keep their fault by moving the inception to a quarter of the capped run.

    Raises:
        TestScenarioError: a test-role scenario was given for training.
    """
    if purpose not in ("training", "evaluation"):
        raise ValueError(f"purpose must be 'training' or 'evaluation', got {purpose!r}")
    if scenarios is None:
        splits = TRAINING_SPLITS if purpose == "training" else SPLITS
        scenarios = load_split_scenarios(splits=splits)
    if purpose == "training":
        check_not_test(scenarios)
    unknown = set(scenarios) - set(SPLITS)
    if unknown:
        raise ValueError(f"unknown splits {sorted(unknown)}; expected some of {SPLITS}")
    runs = {split: _simulate([_cap(s, max_duration) for s in scenarios[split]])
            for split in SPLITS if split in scenarios}
    return Dataset(splits=runs, purpose=purpose, max_duration=max_duration)
