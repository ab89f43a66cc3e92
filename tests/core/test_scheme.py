"""gt_fdi.scheme: loading the shipped residual scheme safely, and offline residuals equal to the
node's streaming computation."""

from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest
import torch

from gt_fdi import OUTPUTS
from gt_fdi.dataset import ident_dir
from gt_fdi.ident import ModelFileError
from gt_fdi.paths import models_dir
from gt_fdi.plant import simulate
from gt_fdi.scenario import load_scenario
from gt_fdi.scheme import load_scheme, residuals_for_run


@pytest.fixture(scope="module")
def run():
    sc = load_scenario(ident_dir() / "test_random.toml")
    d = sc.to_dict()
    d["duration"] = 700
    from gt_fdi.scenario import Scenario
    return simulate(Scenario.from_dict(d).with_fault("f3", inception=200, ramp=300))


@pytest.fixture
def model_copy(tmp_path):
    for f in models_dir().glob("*_bank.*"):
        shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _streaming(sch, m, samples=None):
    gen = sch.generator()
    ks = range(len(m)) if samples is None else samples
    steps = [gen.push(int(k), row) for k, row in zip(ks, m, strict=True)]
    return {"residual": np.array([s.residual for s in steps]),
            "alarm": np.array([s.alarm for s in steps]),
            "detected": np.array([s.detected for s in steps]),
            "ready": np.array([s.ready for s in steps])}


@pytest.mark.parametrize("bank", ["mlp", "arx"])
@pytest.mark.parametrize("mode", ["one_step", "free_run"])
def test_residuals_for_run_equals_the_streaming_generator(run, bank, mode):
    sch = load_scheme(bank=bank, mode=mode)
    off = residuals_for_run(sch, run)
    ref = _streaming(sch, run.measurements)
    np.testing.assert_array_equal(off["ready"], ref["ready"])
    assert not off["ready"][: sch.warmup].any() and off["ready"][sch.warmup:].all()
    scale = np.abs(run.outputs).max(axis=0)  # compare relative to each signal's size
    np.testing.assert_allclose(off["residual"] / scale, ref["residual"] / scale, rtol=0,
                               atol=1e-12, equal_nan=True)
    np.testing.assert_array_equal(off["alarm"], ref["alarm"])
    np.testing.assert_array_equal(off["detected"], ref["detected"])
    assert off["alarm"].any(), "a faulty run should raise some alarm"


def test_residuals_for_run_with_bad_samples_and_gaps_follows_the_node(run):
    sch = load_scheme()
    m = run.measurements.copy()
    m[300, 3] = np.nan          # rejected sample
    k = np.arange(len(m))
    k[500:] += 7                # a gap in the sample index
    off = residuals_for_run(sch, m, samples=k)
    ref = _streaming(sch, m, k)
    for key in ("residual", "alarm", "detected", "ready"):
        np.testing.assert_array_equal(off[key], ref[key])
    assert not off["ready"][300 : 301 + sch.warmup].any()
    assert not off["ready"][500 : 500 + sch.warmup].any() and off["ready"][500 + sch.warmup]


def test_load_scheme_mode_beta_and_fresh_generators():
    sch = load_scheme()
    ex = sch.metadata["extra"]
    assert sch.bank == "mlp" and sch.mode == ex["default_mode"] and sch.beta == 2.0
    assert list(sch.predictors) == list(OUTPUTS)
    s3 = load_scheme(beta=3.0, mode="one_step")
    b = s3.band
    np.testing.assert_allclose(b.upper - b.mu, 3.0 * np.asarray(ex["thresholds"]["one_step"]
                                                                 ["sigma"]))
    g1, g2 = sch.generator(), sch.generator()
    assert g1.bank is not g2.bank
    g1.push(0, np.array([1.2, 0.3, 4500.0, 620.0, 1.0e6, 1.05e6]))
    assert g1.bank.count == 1 and g2.bank.count == 0
    with pytest.raises(ValueError, match="prediction mode"):
        load_scheme(mode="sideways")
    with pytest.raises(ValueError, match="beta"):
        load_scheme(beta=0.0)
    with pytest.raises(ValueError, match="unknown bank"):
        load_scheme(bank="rnn")


# ------------------------------------------------------------------ file errors


def _edit(path, fn):
    meta = json.loads(path.read_text())
    fn(meta)
    path.write_text(json.dumps(meta, indent=2))


def test_missing_files_are_named(model_copy):
    (model_copy / "residual_bank.pt").unlink()
    with pytest.raises(ModelFileError, match=r"residual_bank\.pt.*not found"):
        load_scheme(model_copy)
    (model_copy / "arx_bank.json").unlink()
    with pytest.raises(ModelFileError, match=r"arx_bank\.json.*not found"):
        load_scheme(model_copy, bank="arx")


def test_edited_orders_are_detected(model_copy):
    js = model_copy / "residual_bank.json"

    def swap(meta):  # qoc 3/(3, 4) -> 2/(4, 4): same regressor count, weight shapes still fit
        meta["predictors"][0]["orders"].update(ny=2, nu=[4, 4])
    _edit(js, swap)
    with pytest.raises(ModelFileError, match=r"residual_bank\.json.*edited after training"):
        load_scheme(model_copy)
    # orders changing the regressor count: caught by the shape check of ident.io
    shutil.copy(models_dir() / "residual_bank.json", js)
    _edit(js, lambda m: m["predictors"][1]["orders"].update(ny=5))
    with pytest.raises(ModelFileError, match=r"residual_bank\.json"):
        load_scheme(model_copy)
    # the declared scheme orders disagree with the predictors
    shutil.copy(models_dir() / "residual_bank.json", js)
    _edit(js, lambda m: m["extra"]["orders"]["pccb"].update(ny=3))
    with pytest.raises(ModelFileError, match=r"residual_bank\.json.*pccb: orders"):
        load_scheme(model_copy)


def test_wrong_weight_shapes_are_named(model_copy):
    pt = model_copy / "arx_bank.pt"
    t = torch.load(pt, weights_only=True)
    t["toc.theta"] = torch.zeros(3, dtype=torch.float64)
    torch.save(t, pt)
    js = model_copy / "arx_bank.json"
    _edit(js, lambda m: m.update(weights_sha256=hashlib.sha256(pt.read_bytes()).hexdigest()))
    with pytest.raises(ModelFileError, match=r"arx_bank\.pt.*toc\.theta.*shape"):
        load_scheme(model_copy, bank="arx")


def test_bad_thresholds_and_bank_kind_are_named(model_copy):
    js = model_copy / "residual_bank.json"
    _edit(js, lambda m: m["extra"]["thresholds"]["free_run"].update(sigma=[1.0, 2.0, 3.0]))
    with pytest.raises(ModelFileError, match=r"residual_bank\.json.*thresholds\.free_run"):
        load_scheme(model_copy)
    shutil.copy(models_dir() / "residual_bank.json", js)
    _edit(js, lambda m: m["extra"]["thresholds"]["one_step"]["sigma"].__setitem__(0, -1.0))
    with pytest.raises(ModelFileError, match=r"thresholds\.one_step.*positive"):
        load_scheme(model_copy)
    # the ARX files put where the MLP bank belongs
    for ext in ("pt", "json"):
        shutil.copy(model_copy / f"arx_bank.{ext}", model_copy / f"residual_bank.{ext}")
    _edit(js, lambda m: m.update(weights_file="residual_bank.pt"))
    with pytest.raises(ModelFileError, match=r"residual_bank\.json.*'arx' bank"):
        load_scheme(model_copy)
    # a corrupt weight file
    shutil.copy(models_dir() / "residual_bank.json", js)
    (model_copy / "residual_bank.pt").write_bytes(b"not a torch file")
    with pytest.raises(ModelFileError, match=r"residual_bank\.pt.*SHA-256"):
        load_scheme(model_copy)
