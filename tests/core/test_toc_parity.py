"""The toc parity residual: one core for the node (stream), offline runs (batch) and the fleet
(turbines at once), bit for bit; gaps and bad values empty the delay line; a thermocouple
fault passes whole while the gas path it is predicted from stays healthy; bad files are
refused with the reason."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gt_fdi.ident import ModelFileError
from gt_fdi.plant import simulate
from gt_fdi.scenario import Scenario
from gt_fdi.toc_parity import TocParityBatch, load_toc_parity
from gt_fdi.training.toc_parity import fit_toc_parity

BASE = {"name": "p", "seed": 5, "duration": 2000,
        "profile": {"type": "random", "low": 1.0, "high": 1.3}}


def run(seed: int = 5, **extra) -> np.ndarray:
    return simulate(Scenario.from_dict({**BASE, "seed": seed, **extra})).measurements


@pytest.fixture(scope="module")
def model():
    return fit_toc_parity([run(11), run(12)], lags=16)


def test_stream_batch_and_fleet_give_the_same_bits(model) -> None:
    m = run(7)
    m[700, 4] = np.nan  # a bad pressure empties the delay line
    batch = model.residuals(m)
    s = model.stream()
    live = np.array([s.push(row) for row in m.tolist()])
    assert np.array_equal(np.isnan(live), ~batch["ready"])
    assert np.array_equal(live[batch["ready"]], batch["residual"][batch["ready"]])
    # not ready for L - 1 samples at the start and after the bad one, ready otherwise
    assert not batch["ready"][:15].any() and batch["ready"][15:700].all()
    assert not batch["ready"][700:716].any() and batch["ready"][716:].all()
    # the fleet: turbine 1 gets the same rows one sample late (absent first), turbine 0 all
    fleet = TocParityBatch(model, 2)
    out = np.full((len(m), 2), np.nan)
    for k in range(len(m)):
        v = np.vstack([m[k], m[k - 1] if k else m[0]])
        good = np.array([np.isfinite(m[k]).all(), k > 0 and np.isfinite(m[k - 1]).all()])
        fleet.reset(np.array([not good[0], k > 0 and not good[1]]))
        r, _ = fleet.push(good, v)
        out[k] = r
    assert np.array_equal(out[:, 0], live, equal_nan=True)
    assert np.array_equal(out[1:, 1], live[:-1], equal_nan=True)


def test_reset_empties_the_stream(model) -> None:
    m = run(8)[:100].tolist()
    s = model.stream()
    for row in m[:40]:
        s.push(row)
    s.reset()
    assert all(math.isnan(s.push(row)) for row in m[40:55])
    assert math.isfinite(s.push(m[55]))


def test_thermocouple_bias_passes_whole_and_the_fault_free_residual_is_near_the_noise(model):
    clean = model.residuals(run(9))["residual"]
    assert abs(np.nanmean(clean)) < 0.2 and np.nanstd(clean) < 0.85  # sensor noise 0.70 K
    biased = model.residuals(run(9, faults=[{"type": "bias", "channel": "toc", "size": 3.0,
                                             "inception": 1000, "ramp": 0}]))["residual"]
    shift = biased[1000:] - clean[1000:]
    assert np.allclose(shift, 3.0, atol=1e-6)  # a pure toc fault: exactly its size
    assert np.array_equal(biased[:1000], clean[:1000], equal_nan=True)


def test_bad_files_name_the_reason(model, tmp_path) -> None:
    p = model.save(tmp_path / "toc_parity.json")
    assert np.array_equal(load_toc_parity(tmp_path).theta, model.theta)
    d = json.loads(p.read_text())
    d["theta"][0][0] += 1e-3
    p.write_text(json.dumps(d))
    with pytest.raises(ModelFileError, match="edited after training"):
        load_toc_parity(p)
    del d["bias"]
    p.write_text(json.dumps(d))
    with pytest.raises(ModelFileError, match="lacks required key 'bias'"):
        load_toc_parity(p)
    with pytest.raises(ModelFileError, match="not found"):
        load_toc_parity(tmp_path / "none.json")


def test_the_default_detector_takes_the_channel_and_refuses_to_load_without_its_file(tmp_path):
    import shutil

    from gt_fdi.paths import models_dir
    from gt_fdi.scheme import load_scheme

    sch = load_scheme(detector="sequential")
    assert sch.sequential.channels[0] == "toc_parity" and sch.parity is not None
    assert sch.parity_to_detector and sch.generator().parity is not None
    # the band rule takes no parity channel, but the steps still carry the residual (a
    # channel of the default isolator)
    paper = load_scheme(detector="paper")
    assert paper.parity is not None and not paper.parity_to_detector
    for f in models_dir().iterdir():
        if f.is_file() and f.name != "toc_parity.json":
            shutil.copy(f, tmp_path / f.name)
    with pytest.raises(ModelFileError, match="toc_parity.json: toc parity model not found"):
        load_scheme(tmp_path, detector="sequential")
    assert load_scheme(tmp_path, detector="paper").parity is None


@pytest.mark.parametrize("detector", ["sequential", "paper"])
def test_every_step_carries_the_parity_residual(detector: str) -> None:
    """The residual steps (what fdi/residuals publishes) hold the parity residual with either
    detector; the batch, streaming and fleet paths give the same values and readiness."""
    from gt_fdi.fleet.generator import BatchedResidualGenerator
    from gt_fdi.scheme import load_scheme, residuals_for_run

    sch = load_scheme(detector=detector)
    m = run(9)[:600]
    want = sch.parity.residuals(m)["residual"]
    assert np.isnan(want[: sch.parity.lags - 1]).all()
    assert np.isfinite(want[sch.parity.lags - 1:]).all()
    for streaming in (False, True):
        got = residuals_for_run(sch, m, streaming=streaming)["parity_residual"]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9, equal_nan=True)
    gen = sch.generator()
    steps = [gen.push(k, row) for k, row in enumerate(m)]
    assert [s.parity_ready for s in steps] == np.isfinite(want).tolist()
    fleet = BatchedResidualGenerator(sch, 1)
    rows = [fleet.push(np.array([k]), row[None, :], np.array([True])) for k, row in enumerate(m)]
    np.testing.assert_allclose([r.parity_residual[0] for r in rows], want, rtol=0, atol=1e-9,
                               equal_nan=True)
    assert [bool(r.parity_ready[0]) for r in rows] == np.isfinite(want).tolist()
