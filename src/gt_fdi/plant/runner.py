"""Simulator API: run a scenario block-wise (fast path) or sample by sample (live node).

Time convention: row k is the plant at t_k = k Ts; the inputs of sample k (valve angle,
generator load, ambient conditions) are held over [t_k, t_k+1).  So every output at sample k
depends on av up to k-1 (one-sample input delay), while ff[k] is measured at the same instant
as the outputs.
"""

from __future__ import annotations

import csv
import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gt_fdi import FAULT_LABELS, NONE, SAMPLE_TIME, UNKNOWN
from gt_fdi.plant import kernel as K
from gt_fdi.plant.faults import FaultSchedule, fault_code
from gt_fdi.plant.library import LibraryFault
from gt_fdi.plant.parameters import DEFAULT, PlantParameters, derive
from gt_fdi.plant.profiles import (
    ambient_profile,
    load_profile,
    rng_streams,
    sensor_stream,
    valve_profile,
)
from gt_fdi.plant.sensors import CHANNEL_NAMES, CHANNELS, draw_bias, kernel_settings, quantise
from gt_fdi.scenario import Scenario

MEASUREMENTS = ("av", "ff", "qoc", "toc", "pocc", "pccb")
AMBIENT = ("tamb", "pamb")  # measured ambient channels
MEASURED = MEASUREMENTS + AMBIENT
# state columns: kernel outputs after the 8 measurements; the true valve angle is av_true
STATE = tuple("av_true" if n == "av" else n for n in K.OUTPUT_FIELDS[K.NCH:])

UNITS = {
    "sample": "-", "t": "s", "fault": "-", "fault_size": "x nominal", "fault_mask": "-",
    "av": "rad", "ff": "kg/s", "qoc": "N m", "toc": "K", "pocc": "Pa", "pccb": "Pa",
    "av_true": "rad", "omega": "rad/s", "n": "-", "wc": "kg/s", "wb": "kg/s", "wcc": "kg/s",
    "wt": "kg/s", "wv": "kg/s", "wf": "kg/s", "wf_dem": "kg/s", "t1": "K", "t2": "K",
    "t3": "K", "t4": "K", "p1": "Pa", "p2": "Pa", "p3": "Pa", "p4": "Pa", "pc": "W",
    "pt": "W", "ploss": "W", "q": "W", "domega": "rad/s^2", "qc": "N m", "sm": "-",
    "eta_c": "-", "eta_t": "-", "phi": "-", "toc_sensor": "K", "drift": "K", "t4t": "K",
    "wleak": "kg/s", "area": "m^2", "xi": "kg/s", "m3": "kg", "stuck": "-",
    "tamb": "K", "pamb": "Pa", "t2v": "K", "pgen": "W", "pe": "W", "m2": "kg", "m4": "kg",
    "u2": "J", "u3": "J", "u4": "J", "acc_m_in": "kg", "acc_m_fuel": "kg", "acc_m_out": "kg",
    "acc_e_in": "J", "acc_e_fuel": "J", "acc_e_out": "J", "acc_e_shaft": "J", "e_kin": "J",
    "pamb_true": "Pa", "tamb_true": "K", "wovb": "kg/s",
}


class PlantEnvelopeError(RuntimeError):
    """The plant left its valid envelope; the run stopped before publishing bad samples.

    ``sample``: interval in which the violation happened; ``variable``, ``value``, ``limit``;
    ``result``: the valid samples 0 .. sample-1 (a :class:`RunResult`, possibly empty).
    """

    def __init__(self, sample: int, code: int, value: float, limit: float,
                 result: RunResult | None = None, context: str = "") -> None:
        variable, what = K.VIOLATIONS.get(code, ("?", f"violation code {code}"))
        self.sample, self.code, self.variable = sample, code, variable
        self.value, self.limit, self.result = value, limit, result
        where = context or f"at sample {sample} (t = {sample * SAMPLE_TIME:.2f} s)"
        super().__init__(
            f"plant left its envelope {where}: "
            f"{variable} = {value:.6g}, limit {limit:.6g} ({what})"
        )


@dataclass
class RunResult:
    """All signals of one run, one row per sample.

    ``columns`` maps names to arrays: sample, t, fault, fault_size, fault_mask, the six
    measurements (av, ff, qoc, toc, pocc, pccb) and the true internal state (:data:`STATE`).
    Truth with several faults (``Simulator.truth``): ``fault`` is the preset's code while it
    is the only active fault, UNKNOWN (255) while a library fault or more than one fault is
    active; ``fault_size`` is the current size of the single active fault (x nominal for a
    preset, its own unit for a library fault), 0 with several; bit i of ``fault_mask`` is
    set while fault i is active (bit 0: ``[fault]``, bit i >= 1: ``[[faults]]`` entry i-1).
    """

    name: str
    columns: dict[str, np.ndarray]
    error: PlantEnvelopeError | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.columns["sample"])

    def __getitem__(self, key: str) -> np.ndarray:
        return self.columns[key]

    @property
    def measurements(self) -> np.ndarray:
        """(N, 6) in the order av, ff, qoc, toc, pocc, pccb."""
        return np.column_stack([self.columns[k] for k in MEASUREMENTS])

    @property
    def outputs(self) -> np.ndarray:
        """(N, 4) monitored outputs qoc, toc, pocc, pccb."""
        return self.measurements[:, 2:]

    @property
    def fault(self) -> np.ndarray:
        return self.columns["fault"]

    @property
    def fault_size(self) -> np.ndarray:
        return self.columns["fault_size"]

    @property
    def state(self) -> dict[str, np.ndarray]:
        return {k: self.columns[k] for k in STATE}

    def to_csv(self, path: str | Path) -> None:
        """CSV with a header row ``name[unit]``; one row per sample."""
        names = list(self.columns)
        with Path(path).open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([f"{n}[{UNITS.get(n, '-')}]" for n in names])
            data = np.column_stack([self.columns[n].astype(np.float64) for n in names])
            ints = {i for i, n in enumerate(names) if n in ("sample", "fault")}
            for row in data:
                w.writerow([str(int(v)) if i in ints else repr(float(v))
                            for i, v in enumerate(row)])

    def to_npz(self, path: str | Path) -> None:
        """Compressed numpy archive of every column (plus ``units``)."""
        np.savez_compressed(path, **self.columns,
                            units=np.array([f"{k}:{UNITS.get(k, '-')}" for k in self.columns]))

    def save(self, path: str | Path) -> None:
        """``.npz`` -> numpy archive, anything else -> CSV."""
        (self.to_npz if str(path).endswith(".npz") else self.to_csv)(path)


def _params_for(scenario: Scenario, noise: bool) -> PlantParameters:
    p = DEFAULT.with_(**scenario.plant) if scenario.plant else DEFAULT
    scale = scenario.noise.scale if (noise and scenario.noise.enabled) else 0.0
    return p.with_(noise_scale=scale)


def initial_state(params: PlantParameters = DEFAULT) -> tuple[np.ndarray, float]:
    """Kernel state at the design point (ISA, design load) -> (x, wf_dem)."""
    _, d = derive(params.with_(noise_scale=0.0))
    x = np.zeros(K.NX)
    names = {n: i for i, n in enumerate(K.STATE_FIELDS)}
    for key in ("omega", "m2", "u2", "m3", "u3", "m4", "u4", "wf"):
        x[names[key]] = d[key]
    x[names["xi"]] = d["wf"]
    x[names["tc"]], x[names["sp3"]], x[names["sp2"]] = d["t2"], d["p3"], d["p2"]
    x[names["sq"]], x[names["sta"]], x[names["spa"]] = d["torque"], params.tamb, params.pamb
    return x, float(d["wf"])


@functools.lru_cache(maxsize=256)
def steady_state(av: float, params: PlantParameters = DEFAULT, load: float | None = None,
                 tamb: float | None = None, pamb: float | None = None
                 ) -> tuple[np.ndarray, float]:
    """Settled fault-free, noise-free state at valve angle ``av`` (rad), generator load
    ``load`` (per unit of the design output, default ``params.load_frac``) and ambient
    ``tamb`` [K] / ``pamb`` [Pa] (default ISA) -> (x, wf_dem).

    Starts at the design point, ramps the inputs to the targets over 40 s and holds them for
    100 s; the balance accumulators are zeroed.  Raises PlantEnvelopeError when the point
    cannot be reached inside the envelope.
    """
    params = params.with_(noise_scale=0.0)
    kern, d = derive(params)
    kp = K.make_params(kern)
    x, wf0 = initial_state(params)
    wf = np.array([wf0])
    load = params.load_frac if load is None else load
    tamb = params.tamb if tamb is None else tamb
    pamb = params.pamb if pamb is None else pamb
    n_ramp, n = 500, 1750
    u = np.empty((n, K.NU))
    targets = (av, load * d["pe"], pamb, tamb)
    starts = (params.av_d, d["pe"], params.pamb, params.tamb)
    for j, (a, b) in enumerate(zip(starts, targets, strict=True)):
        u[:, j] = np.concatenate([np.linspace(a, b, n_ramp), np.full(n - n_ramp, b)])
    rows, _, err = K.run_block(kp, x, u, np.zeros((n, K.NF)), np.zeros((n, 2 * K.NCH)), wf)
    if rows < n:
        raise PlantEnvelopeError(0, int(err[0]), err[1], err[2], context=(
            f"before sample 0: no steady state at the initial valve angle {av:.4g} rad, load "
            f"{load:.3g} p.u., ambient {tamb:.5g} K / {pamb:.6g} Pa (useful valve range "
            f"0.95-1.50 rad)"))
    names = K.STATE_FIELDS
    x[names.index("acc_m_in"):K.NINT] = 0.0  # balance accumulators start at zero
    x[names.index("sta")], x[names.index("spa")] = tamb, pamb  # ambient sensors settled
    x.setflags(write=False)
    return x, float(wf[0])


class _NoiseStream:
    """Sequential standard-normal rows, drawn as they are needed: numpy's generator gives the
    same rows however the draws are split, so block and step runs agree."""

    def __init__(self, rng: np.random.Generator | None) -> None:
        self.rng = rng

    def take(self, n: int) -> np.ndarray:
        if self.rng is None:
            return np.zeros((n, 2 * K.NCH))
        return self.rng.standard_normal((n, 2 * K.NCH))


class Simulator:
    """Sample-by-sample or block-wise simulation of one scenario.

    ``noise`` switches sensor noise (only if the scenario also enables it); ``fault=False``
    ignores the scenario's fault.  Faults can be injected or cleared mid-run with
    :meth:`set_fault` / :meth:`clear_fault`.  Beyond the scenario duration the valve angle
    holds its last value unless ``step(av=...)`` overrides it.
    """

    def __init__(self, scenario: Scenario, *, noise: bool = True, fault: bool = True,
                 params: PlantParameters | None = None) -> None:
        self.scenario = scenario
        self.params = params if params is not None else _params_for(scenario, noise)
        self.noise_on = noise and scenario.noise.enabled and self.params.noise_scale > 0
        prof_rng, noise_rng = rng_streams(scenario.seed)
        self.av_profile = valve_profile(scenario.profile, scenario.duration, prof_rng)
        self.load_profile = load_profile(scenario.load, scenario.duration, scenario.seed)
        self._noise = _NoiseStream(noise_rng if self.noise_on else None)
        kern, self.design = derive(self.params)
        sens = scenario.sensors
        self.sensor_models = {c: CHANNELS[c].with_(**sens.channels.get(c, {}))
                              for c in CHANNEL_NAMES}
        lf_on = self.noise_on and sens.low_frequency
        kern.update(kernel_settings(self.sensor_models, self.design["sigma"], self.params.ts,
                                    lf_on))
        self._kp = K.make_params(kern)
        srng = sensor_stream(scenario.seed)
        bias = draw_bias(self.sensor_models, srng)
        self.sensor_bias = bias if (self.noise_on and sens.bias) else dict.fromkeys(bias, 0.0)
        self._quantise = self.noise_on and sens.quantise
        f = scenario.fault
        self.schedule = FaultSchedule(f.code, f.size, f.inception, f.ramp) if (
            fault and f.code != NONE) else FaultSchedule()
        # [[faults]] entries in file order: presets as schedules, library faults
        self.faults: list[FaultSchedule | LibraryFault] = [
            FaultSchedule(e.preset, e.size, e.inception, e.ramp) if e.preset else
            LibraryFault(e.kind, e.size, e.inception, e.ramp, e.channel, scenario.seed, i)
            for i, e in enumerate(scenario.faults if fault else ())]
        self._labels = [e.label for e in scenario.faults] if fault else []
        t0, p0 = ambient_profile(scenario.ambient, 0, 1)
        x0, wf0 = steady_state(float(self.av_profile[0]), self.params.with_(noise_scale=0.0),
                               float(self.load_profile[0]), float(t0[0]), float(p0[0]))
        self._x = np.array(x0)
        lf0 = srng.standard_normal(K.NCH)
        if lf_on:  # AR(1) parts start in their stationary distribution
            i0 = K.STATE_FIELDS.index("lf_av")
            self._x[i0:i0 + K.NCH] = lf0 * np.array([kern[f"lfs_{c}"] for c in CHANNEL_NAMES])
        self._wf = np.array([wf0])
        self.sample = 0
        self.failed: PlantEnvelopeError | None = None

    # ---------------------------------------------------------------- faults

    def set_fault(self, fault: int | str, size: float = 1.0, inception: int | None = None,
                  ramp: int = 0) -> None:
        """Inject a fault (replacing any other): ramp from ``inception`` (default: now)."""
        code = fault_code(fault)
        k0 = self.sample if inception is None else int(inception)
        if size < 0 or ramp < 0:
            raise ValueError("fault size and ramp must be >= 0")
        self.schedule = FaultSchedule(code, float(size), k0, int(ramp))

    def clear_fault(self) -> None:
        """Remove the fault from the current sample on (severity 0, truth NONE)."""
        s = self.schedule
        if s.code != NONE and (s.cleared_at is None or s.cleared_at > self.sample):
            s.cleared_at = max(self.sample, s.inception)
            if s.cleared_at == s.inception:
                self.schedule = FaultSchedule()

    def _fault_matrix(self, k0: int, n: int) -> np.ndarray:
        """(n, NF) kernel fault inputs: f1..f4 severities, then the library's magnitudes."""
        m = np.zeros((n, K.NF))
        m[:, :4] = self.schedule.matrix(k0, n)
        for f in self.faults:
            if isinstance(f, FaultSchedule):
                m[:, :4] += f.matrix(k0, n)
            else:
                f.kernel_rows(k0, n, self.params.wf_max, m)
        return m

    def _truth(self, k0: int, n: int) -> dict[str, np.ndarray]:
        """Truth columns fault, fault_size, fault_mask (see :class:`RunResult`)."""
        code, size = self.schedule.active(k0, n), self.schedule.severity(k0, n)
        mask = (code != NONE).astype(np.int64)
        if not self.faults:
            return {"fault": code, "fault_size": size, "fault_mask": mask}
        count = mask.copy()
        for i, f in enumerate(self.faults, 1):
            on = f.active(k0, n) != 0
            mask |= on.astype(np.int64) << i
            count += on
            single = on & (count == 1)
            code = np.where(single, f.code if isinstance(f, FaultSchedule) else UNKNOWN, code)
            size = np.where(single, f.severity(k0, n), size)
        code = np.where(count > 1, UNKNOWN, code).astype(np.int64)
        return {"fault": code, "fault_size": np.where(count > 1, 0.0, size),
                "fault_mask": mask}

    def truth(self, row: dict[str, float]) -> dict[str, int | float | str]:
        """Fields of the ground-truth message for one :meth:`step` row: fault, label (names
        joined by "+"), size, severity (current / full size), inception, ramp."""
        items = [self.schedule, *self.faults]
        names = [FAULT_LABELS[self.schedule.code], *self._labels]
        on = [i for i in range(len(items)) if int(row["fault_mask"]) >> i & 1]
        if not on:
            return {"fault": NONE, "label": FAULT_LABELS[NONE], "size": 0.0, "severity": 0.0,
                    "inception": 0, "ramp": 0}
        label = "+".join(names[i] for i in on)
        first = items[on[0]]
        if len(on) > 1:
            return {"fault": UNKNOWN, "label": label, "size": 0.0, "severity": 0.0,
                    "inception": min(int(items[i].inception) for i in on), "ramp": 0}
        size = float(first.size)
        return {"fault": int(row["fault"]), "label": label, "size": size,
                "severity": float(row["fault_size"]) / size if size else 0.0,
                "inception": int(first.inception), "ramp": int(first.ramp)}

    # ---------------------------------------------------------------- stepping

    @property
    def remaining(self) -> int:
        return max(0, self.scenario.duration - self.sample)

    def _av(self, k0: int, n: int) -> np.ndarray:
        prof = self.av_profile
        idx = np.minimum(np.arange(k0, k0 + n), len(prof) - 1)
        return prof[idx]

    def _inputs(self, av: np.ndarray, k0: int) -> np.ndarray:
        """(n, NU) kernel inputs: av, P_e [W], p_amb, T_amb (load held beyond the end)."""
        n = len(av)
        idx = np.minimum(np.arange(k0, k0 + n), len(self.load_profile) - 1)
        tamb, pamb = ambient_profile(self.scenario.ambient, k0, n)
        return np.column_stack([av, self.load_profile[idx] * self.design["pe"], pamb, tamb])

    def _advance(self, av: np.ndarray) -> RunResult:
        if self.failed is not None:
            raise RuntimeError(f"simulator stopped after an envelope violation: {self.failed}")
        n, k0 = len(av), self.sample
        faults = self._fault_matrix(k0, n)
        noise = self._noise.take(n)
        u = self._inputs(av, k0)
        rows, out, err = K.run_block(self._kp, self._x, u, faults, noise, self._wf)
        res = self._result(out[:, :rows], k0)
        self.sample += rows
        if rows < n:
            self.failed = PlantEnvelopeError(k0 + rows, int(err[0]), err[1], err[2], res)
            res.error = self.failed
            raise self.failed
        return res

    def _result(self, out: np.ndarray, k0: int) -> RunResult:
        """Columns of a run from the kernel's outputs (NOUT, n) starting at sample k0; the
        state columns are views of ``out`` (no copy)."""
        n = out.shape[1]
        cols: dict[str, np.ndarray] = {
            "sample": np.arange(k0, k0 + n, dtype=np.int64),
            "t": np.arange(k0, k0 + n) * self.params.ts,
            **self._truth(k0, n),
        }
        for i, name in enumerate(MEASURED):
            v = out[i] + self.sensor_bias[name]
            for f in self.faults:
                if isinstance(f, LibraryFault):
                    v = f.apply_reading(name, k0, v)
            cols[name] = quantise(v, self.sensor_models[name].resolution) if self._quantise \
                else v
        for i, name in enumerate(STATE):
            cols[name] = out[K.NCH + i]
        return RunResult(self.scenario.name, cols)

    def step(self, av: float | None = None) -> dict[str, float]:
        """Publish sample ``self.sample`` and advance one sample time (valve angle ``av`` in
        rad overrides the profile).  Returns every column of that sample as a dict."""
        a = self._av(self.sample, 1) if av is None else np.array([float(av)])
        res = self._advance(a)
        return {k: (int(v[0]) if k in ("sample", "fault", "fault_mask") else float(v[0]))
                for k, v in res.columns.items()}

    def run(self, n: int | None = None) -> RunResult:
        """Advance ``n`` samples (default: to the end of the scenario) in one kernel call."""
        n = self.remaining if n is None else int(n)
        return self._advance(self._av(self.sample, n))


def simulate(scenario: Scenario, noise: bool = True, fault: bool = True) -> RunResult:
    """Whole run of a scenario.  ``simulate(s, fault=False, noise=False)`` equals
    ``simulate(s.twin())``: the fault-free, noise-free twin ("perfect-model bound")."""
    return Simulator(scenario, noise=noise, fault=fault).run()


def simulate_batch(scenarios: Sequence[Scenario], noise: bool = True) -> list[RunResult]:
    """Several runs in one C call (same duration and plant parameters required; otherwise
    they are run one after the other).  Results equal :func:`simulate` run by run."""
    sims = [Simulator(s, noise=noise) for s in scenarios]
    same = len({(s.scenario.duration, s.params.with_(noise_scale=0.0)) for s in sims}) == 1
    same_kp = len({bytes(s._kp) for s in sims}) == 1
    if not sims or not same or not same_kp:
        return [s.run() for s in sims]
    n = sims[0].remaining
    x = np.ascontiguousarray(np.stack([s._x for s in sims]))
    av = np.ascontiguousarray(np.stack([s._inputs(s._av(0, n), 0) for s in sims]))
    faults = np.ascontiguousarray(np.stack([s._fault_matrix(0, n) for s in sims]))
    noise_arr = np.ascontiguousarray(np.stack([s._noise.take(n) for s in sims]))
    wf = np.ascontiguousarray(np.concatenate([s._wf for s in sims]))
    status, out, err = K.run_batch(sims[0]._kp, x, av, faults, noise_arr, wf)
    results = []
    for i, s in enumerate(sims):
        rows = int(status[i])
        res = s._result(out[i, :, :rows], 0)
        if rows < n:
            res.error = PlantEnvelopeError(rows, int(err[i, 0]), err[i, 1], err[i, 2], res)
        results.append(res)
    return results
