"""The four faults of the paper as ramped severities, and the fault schedule of a run.

A fault has a *size* (multiple of its nominal magnitude, see :data:`FAULTS`), an inception
sample k0 and a ramp duration R: its severity at sample k is
``size * clip((k - k0 + 1) / R, 0, 1)`` for k >= k0 (``size`` from k0 on when R = 0), and 0
before k0.  The kernel turns the severity into physical changes (docs/plant.md, "Faults").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gt_fdi import (
    COMPRESSOR_CONTAMINATION,
    FAULT_LABELS,
    FUEL_ACTUATOR_FRICTION,
    NONE,
    THERMOCOUPLE_DRIFT,
    TURBINE_SEAL_DAMAGE,
)
from gt_fdi.plant.parameters import PlantParameters


@dataclass(frozen=True)
class FaultModel:
    """Description of one fault class: its primary magnitude, unit and parameter field."""

    code: int
    key: str
    label: str
    magnitude_field: str  # PlantParameters field holding the nominal primary magnitude
    unit: str
    description: str

    def nominal(self, params: PlantParameters) -> float:
        """Nominal (size = 1) primary magnitude in ``unit``."""
        return float(getattr(params, self.magnitude_field))


FAULTS: dict[int, FaultModel] = {
    COMPRESSOR_CONTAMINATION: FaultModel(
        COMPRESSOR_CONTAMINATION, "f1", FAULT_LABELS[COMPRESSOR_CONTAMINATION], "f1_flow",
        "fraction", "compressor fouling: flow-capacity loss, efficiency loss half of it (2:1)",
    ),
    THERMOCOUPLE_DRIFT: FaultModel(
        THERMOCOUPLE_DRIFT, "f2", FAULT_LABELS[THERMOCOUPLE_DRIFT], "f2_drift",
        "K", "Toc thermocouple drift: additive, slowly increasing reading",
    ),
    TURBINE_SEAL_DAMAGE: FaultModel(
        TURBINE_SEAL_DAMAGE, "f3", FAULT_LABELS[TURBINE_SEAL_DAMAGE], "f3_eta",
        "fraction", "turbine seal damage: efficiency loss and a rotor bypass leak (3:1)",
    ),
    FUEL_ACTUATOR_FRICTION: FaultModel(
        FUEL_ACTUATOR_FRICTION, "f4", FAULT_LABELS[FUEL_ACTUATOR_FRICTION], "f4_fs",
        "fraction of stroke", "fuel actuator friction wear: stiction and Coulomb bands grow",
    ),
}

# every spelling accepted for a fault type (scenario files, CLI, set_fault)
FAULT_NAMES: dict[str, int] = {"none": NONE, "f0": NONE, FAULT_LABELS[NONE]: NONE}
for _m in FAULTS.values():
    FAULT_NAMES[_m.key] = _m.code
    FAULT_NAMES[_m.label] = _m.code


def fault_code(value: int | str) -> int:
    """Fault code from a code (0-4) or a name ("none", "f1".."f4", or the long labels)."""
    if isinstance(value, bool):
        raise ValueError(f"fault must be a name or code, got {value!r}")
    if isinstance(value, int | np.integer):
        if int(value) == NONE or int(value) in FAULTS:
            return int(value)
        raise ValueError(f"unknown fault code {value}; allowed 0..4")
    key = str(value).strip().lower()
    if key not in FAULT_NAMES:
        raise ValueError(f"unknown fault {value!r}; allowed {sorted(FAULT_NAMES)}")
    return FAULT_NAMES[key]


@dataclass
class FaultSchedule:
    """One fault ramp: code, size (multiple of nominal), inception sample, ramp samples,
    optionally cleared at a sample (severity 0 and code NONE from then on)."""

    code: int = NONE
    size: float = 1.0
    inception: int = 0
    ramp: int = 0
    cleared_at: int | None = None

    def severity(self, k0: int, n: int) -> np.ndarray:
        """Severity (multiple of nominal) for samples k0 .. k0+n-1."""
        k = np.arange(k0, k0 + n, dtype=np.float64)
        if self.code == NONE:
            return np.zeros(n)
        if self.ramp > 0:
            frac = np.clip((k - self.inception + 1.0) / self.ramp, 0.0, 1.0)
        else:
            frac = (k >= self.inception).astype(np.float64)
        frac[k < self.inception] = 0.0
        if self.cleared_at is not None:
            frac[k >= self.cleared_at] = 0.0
        return self.size * frac

    def active(self, k0: int, n: int) -> np.ndarray:
        """Fault truth label (int) for samples k0 .. k0+n-1: code from inception on."""
        k = np.arange(k0, k0 + n)
        on = k >= self.inception
        if self.cleared_at is not None:
            on &= k < self.cleared_at
        return np.where(on, self.code, NONE).astype(np.int64)

    def matrix(self, k0: int, n: int) -> np.ndarray:
        """(n, 4) severities of f1..f4 as the kernel takes them."""
        out = np.zeros((n, 4))
        if self.code != NONE:
            out[:, self.code - 1] = self.severity(k0, n)
        return out
