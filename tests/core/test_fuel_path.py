"""The fuel-path residual (gt_fdi.fuel_path): one core for batch and streaming, gaps and bad
samples, the model file and its validation, training, and the shipped model on fresh runs."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from gt_fdi.dataset import generate, ident_dir
from gt_fdi.fuel_path import (
    FUEL_PATH_FILE,
    FuelPathModel,
    load_fuel_path,
    weights_sha256,
)
from gt_fdi.ident import ModelFileError, fit_arx, fit_mlp
from gt_fdi.ident.lm import LMConfig
from gt_fdi.ident.regressors import NNARXOrders
from gt_fdi.plant import simulate
from gt_fdi.scenario import load_scenario
from gt_fdi.training import TrainConfig
from gt_fdi.training.fuel_path import CANDIDATES, NO_VALVE, Candidate, train_fuel_path

SC = ident_dir()


def _run(name: str, n: int):
    sc = load_scenario(SC / f"{name}.toml")
    r = simulate(replace(sc, duration=n))
    return r.measurements[:, 0].copy(), r.measurements[:, 1].copy()


@pytest.fixture(scope="module")
def small():
    """An ARX fuel-path model fitted on a short run, and another short fault-free run."""
    av, ff = _run("train_random_a", 1500)
    p = fit_arx(av[:, None], ff, NNARXOrders(ny=4, nu=(3,)), name="ff", input_names=("av",))
    m0 = FuelPathModel(p, 0.0, 1.0)
    r = m0.residuals(av, ff)["residual"]
    r = r[np.isfinite(r)]
    return FuelPathModel(p, float(r.mean()), float(r.std(ddof=1))), _run("val_random", 600)


def test_batch_equals_streaming_and_the_vectorised_predictor(small):
    model, (av, ff) = small
    out = model.residuals(av, ff)
    st = model.stream()
    live = [st.push(a, f) for a, f in zip(av, ff, strict=True)]
    R = np.array([s.residual for s in live])
    np.testing.assert_array_equal(np.isnan(R), np.isnan(out["residual"]))
    np.testing.assert_array_equal(R[~np.isnan(R)], out["residual"][~np.isnan(R)])
    assert [s.alarm for s in live] == out["alarm"].tolist()
    W = model.warmup
    assert not out["ready"][:W].any() and out["ready"][W:].all()
    assert [s.reason for s in live[:W]] == ["filling"] * W
    # an independent implementation: the vectorised one-step prediction of the predictor
    ref = ff - model.predictor.predict(av[:, None], ff, "one_step")
    np.testing.assert_allclose(out["residual"][W:], ref[W:], rtol=0, atol=1e-12)
    # the alarm is the band mu +- beta*sigma
    z = np.abs(out["residual"][W:] - model.mu) / model.sigma
    np.testing.assert_array_equal(out["alarm"][W:], z > 2.0)
    assert 0.005 < out["alarm"][W:].mean() < 0.2


def test_a_nan_or_impossible_value_refills_the_delay_line(small):
    model, (av, ff) = small
    W, j = model.warmup, 200
    clean = model.residuals(av[j + 1:], ff[j + 1:])["residual"]
    for bad_av, bad_ff, why in ((np.nan, ff[j], "av is nan"), (av[j], np.inf, "ff is inf"),
                                (av[j], -0.5, "ff = -0.5 outside")):
        a, f = av.copy(), ff.copy()
        a[j], f[j] = bad_av, bad_ff
        st = model.stream()
        steps = [st.push(x, y) for x, y in zip(a, f, strict=True)]
        assert steps[j].reason.startswith(f"rejected: {why}") and not steps[j].ready
        assert not any(s.ready or s.alarm for s in steps[j:j + 1 + W])
        assert all(s.ready for s in steps[j + 1 + W:])
        # after the hole the stream is a fresh one started at j + 1
        got = np.array([s.residual for s in steps[j + 1:]])
        np.testing.assert_array_equal(got[W:], clean[W:])
        # the batch path agrees
        b = model.residuals(a, f)
        np.testing.assert_array_equal(b["ready"], [s.ready for s in steps])


def test_a_gap_in_the_sample_index_refills_the_delay_line(small):
    model, (av, ff) = small
    W = model.warmup
    k = np.arange(len(av))
    k[300:] += 5  # 5 samples lost
    out = model.residuals(av, ff, samples=k)
    assert out["ready"][W:300].all() and not out["ready"][300:300 + W].any()
    assert out["ready"][300 + W:].all()
    fresh = model.residuals(av[300:], ff[300:])["residual"]
    np.testing.assert_array_equal(out["residual"][300 + W:], fresh[W:])


def test_save_load_round_trip_gives_identical_residuals(small, tmp_path):
    model, (av, ff) = small
    path = model.save(tmp_path / FUEL_PATH_FILE)
    back = load_fuel_path(tmp_path)  # a directory means the file inside it
    assert back.path == path and back.predictor.kind == "arx"
    assert (back.mu, back.sigma, back.beta) == (model.mu, model.sigma, model.beta)
    np.testing.assert_array_equal(back.residuals(av, ff)["residual"],
                                  model.residuals(av, ff)["residual"])
    assert path.stat().st_size < 20_000


def _edited(tmp_path, model, edit):
    d = model.to_dict()
    edit(d)
    p = tmp_path / "edited.json"
    p.write_text(json.dumps(d))
    return p


def _resign(d):
    d["weights_sha256"] = weights_sha256(d)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["weights"]["theta"].__setitem__(0, 0.5), "SHA-256 does not match"),
    (lambda d: d.update(format="something.else"), "not a gt_fdi.fuel_path file of version 1"),
    (lambda d: d.update(format_version=7), "version: \\('gt_fdi.fuel_path', 7\\)"),
    (lambda d: d.update(input_names=["ff"]), "expected \\['av'\\] -> 'ff'"),
    (lambda d: d.update(mode="free_run"), "the fuel-path residual is one-step"),
    (lambda d: d["thresholds"].update(sigma=0.0), "sigma > 0"),
    (lambda d: d.pop("thresholds"), "lacks required key 'thresholds'"),
    (lambda d: (d["weights"]["theta"].pop(), _resign(d)),
     "weight 'theta' has 6 values, orders and neurons imply shape \\(7,\\)"),
    (lambda d: (d["weights"]["theta"].__setitem__(1, None), _resign(d)),
     "weight 'theta' contains non-finite"),
    (lambda d: (d.update(kind="mlp"), _resign(d)), "do not match the mlp kind"),
    (lambda d: (d["normalisation"].update(y_std=-1.0), _resign(d)), "std must be finite"),
])
def test_load_rejects_a_corrupt_or_edited_file_naming_it(small, tmp_path, edit, message):
    model, _ = small
    p = _edited(tmp_path, model, edit)
    with pytest.raises(ModelFileError, match=message) as exc:
        load_fuel_path(p)
    assert exc.value.path == str(p)


def test_load_names_a_missing_or_unreadable_file(tmp_path):
    with pytest.raises(ModelFileError, match="fuel-path model not found"):
        load_fuel_path(tmp_path)
    (tmp_path / FUEL_PATH_FILE).write_text("{ not json")
    with pytest.raises(ModelFileError, match="unreadable fuel-path model"):
        load_fuel_path(tmp_path)


def test_an_mlp_model_round_trips_too(small, tmp_path):
    _, (av, ff) = small
    p, _ = fit_mlp(av[:, None], ff, NNARXOrders(ny=2, nu=(2,)), 2, config=LMConfig(max_epochs=3),
                   name="ff", input_names=("av",))
    m = FuelPathModel(p, 0.0, 1e-3)
    back = load_fuel_path(m.save(tmp_path / "mlp.json"))
    assert back.predictor.kind == "mlp" and back.predictor.n_hidden == 2
    np.testing.assert_array_equal(back.residuals(av, ff)["residual"],
                                  m.residuals(av, ff)["residual"])


def test_a_model_that_is_not_av_to_ff_is_refused(small):
    model, _ = small
    with pytest.raises(ValueError, match="maps \\('av',\\) to 'ff'"):
        FuelPathModel(replace_name(model.predictor, "pocc"), 0.0, 1.0)


def replace_name(p, name):
    from gt_fdi.ident.predictor import ARXPredictor

    return ARXPredictor(p.orders, p.normaliser, p.theta, p.c, name=name, input_names=("av",))


# ------------------------------------------------------------------ training (fast variant)


def test_training_chooses_on_validation_and_writes_a_loadable_file(tmp_path):
    names = {"train": ["train_random_a"], "validation": ["val_random"],
             "threshold": ["thr_random_a"], "modesel": ["modesel_f4_a"]}
    sc = {k: [load_scenario(SC / f"{n}.toml") for n in v] for k, v in names.items()}
    data = generate(sc, purpose="training", max_duration=700)
    cfg = replace(TrainConfig.quick_run(), max_epochs=3)
    cands = (CANDIDATES[0], CANDIDATES[1],
             Candidate("mlp_small", "mlp", NNARXOrders(ny=2, nu=(2,)), 2))
    rec = train_fuel_path(data, cfg, tmp_path, candidates=cands)
    m = load_fuel_path(tmp_path)
    table = {c["name"]: c for c in rec["candidates"]}
    assert set(table) == {c.name for c in cands} | {NO_VALVE.name}
    assert not table[NO_VALVE.name]["eligible"]
    best = min(c["validation_mse"] for c in rec["candidates"] if c["eligible"])
    chosen = table[rec["chosen"]]
    assert chosen["eligible"] and chosen["validation_mse"] <= best * 1.01
    assert m.predictor.orders.to_dict() == chosen["orders"]
    assert m.predictor.kind == chosen["kind"]
    assert m.metadata["threshold_runs"] == ["thr_random_a"]
    # mu, sigma are those of the threshold run's residuals
    thr = data.runs("threshold")[0].measurements
    r = m.residuals(thr[:, 0], thr[:, 1])["residual"]
    r = r[np.isfinite(r)]
    assert m.mu == pytest.approx(r.mean()) and m.sigma == pytest.approx(r.std(ddof=1))
    assert all(c["f4_rms_sigma"] is not None for c in rec["candidates"])


def test_training_refuses_a_faulty_threshold_run(tmp_path):
    sc = {"train": [load_scenario(SC / "train_random_a.toml")],
          "validation": [load_scenario(SC / "val_random.toml")],
          "threshold": [load_scenario(SC / "modesel_f4_a.toml")]}
    data = generate(sc, purpose="training", max_duration=300)
    with pytest.raises(ValueError, match="must be fault-free"):
        train_fuel_path(data, TrainConfig.quick_run(), tmp_path, candidates=CANDIDATES[:1])
    assert not (tmp_path / FUEL_PATH_FILE).exists()


# ------------------------------------------------------------------ the shipped model


@pytest.fixture(scope="module")
def shipped():
    return load_fuel_path()


def test_shipped_model_is_quiet_fault_free_and_sees_f4_on_a_fresh_test_run(shipped):
    """Test-role runs (never used in training): fault-free alarm rate near the Gaussian 4.6 %
    at beta 2, and the residual's rms after f4's inception well above its fault-free rms."""
    sc = load_scenario(SC / "test_random.toml")
    assert sc.role == "test"
    r = simulate(sc)
    out = shipped.residuals(r["av"], r["ff"])
    ok = out["ready"]
    assert 0.01 < out["alarm"][ok].mean() < 0.10
    z = (out["residual"][ok] - shipped.mu) / shipped.sigma
    rms_free = float(np.sqrt(np.mean(z ** 2)))
    assert 0.8 < rms_free < 1.3
    f4 = load_scenario(ident_dir().parent / "test" / "nominal_f4_random_a.toml")
    assert f4.role == "test" and f4.fault.code == 4
    rf = simulate(f4)
    o4 = shipped.residuals(rf["av"], rf["ff"])
    k0 = f4.fault.inception
    z4 = (o4["residual"][k0:] - shipped.mu) / shipped.sigma
    assert float(np.sqrt(np.nanmean(z4 ** 2))) > 2 * rms_free


# ------------------------------------------------------------------ in the residual generator


def test_generator_carries_the_fuel_channel_through_bad_samples_and_gaps(shipped):
    """The scheme's generator: ff fields equal the fuel-path model's own residuals of the
    same samples; bad samples and gaps empty its delay line; alarm/detected unchanged."""
    from gt_fdi.residuals import ResidualGenerator
    from gt_fdi.scheme import load_scheme

    sch = load_scheme()
    assert sch.fuel is not None and sch.fuel.sigma == shipped.sigma
    m = simulate(replace(load_scenario(SC / "val_random.toml"), duration=400)).measurements
    m[100, 3] = np.nan      # toc NaN: the whole sample is rejected
    m[200, 1] = np.inf      # ff Inf
    keep = np.r_[0:300, 306:400]  # a gap of six samples
    gen, plain = sch.generator(), ResidualGenerator(sch.predictor_bank(), sch.band, sch.rule)
    steps = [gen.push(int(k), m[k]) for k in keep]
    ref = [plain.push(int(k), m[k]) for k in keep]
    for s, r in zip(steps, ref, strict=True):
        assert s.ready == r.ready and s.detected == r.detected
        assert s.alarm.tolist() == r.alarm.tolist()
    ff_ready = np.array([s.ff_ready for s in steps])
    ff = np.array([s.ff_residual for s in steps])
    W = sch.fuel.warmup
    i100, i200, i306 = 100, 200, 300
    for i in (i100, i200, i306):
        assert not ff_ready[i:i + W].any() and ff_ready[i + W + (i != i306)]
    assert np.isnan(ff[~ff_ready]).all() and np.isfinite(ff[ff_ready]).all()
    # equal to the model's own residuals of the clean stretch after the last hole
    own = sch.fuel.residuals(m[306:, 0], m[306:, 1])["residual"]
    np.testing.assert_array_equal(ff[i306 + W:], own[W:])
    band = sch.fuel.band(sch.beta)
    assert [s.ff_alarm for s in steps] == band.alarms(ff[:, None])[:, 0].tolist()


def test_beta_changes_the_fuel_band_and_a_scheme_without_the_file_has_no_channel(tmp_path):
    import shutil

    from gt_fdi.paths import models_dir
    from gt_fdi.scheme import load_scheme

    gen = load_scheme().generator()
    gen.set_beta(3.0)
    assert gen.fuel.band.beta == 3.0
    for f in ("residual_bank.pt", "residual_bank.json"):
        shutil.copy(models_dir() / f, tmp_path / f)
    sch = load_scheme(tmp_path)
    assert sch.fuel is None
    m = simulate(replace(load_scenario(SC / "val_random.toml"), duration=60)).measurements
    g = sch.generator()
    steps = [g.push(k, row) for k, row in enumerate(m)]
    assert steps[-1].ready and not any(s.ff_ready or s.ff_alarm for s in steps)
    # a present but damaged file is an error naming it, not a silent absence
    (tmp_path / FUEL_PATH_FILE).write_text("{}")
    with pytest.raises(ModelFileError,
                       match="fuel_path.json: not a gt_fdi.fuel_path file of version 1"):
        load_scheme(tmp_path)


def test_the_visibility_figures_in_the_docs_are_those_of_the_committed_json():
    root = SC.parents[1]
    rows = json.loads((root / "bench" / "results" / "fuel_path_visibility.json")
                      .read_text())["rows"]
    text = " ".join((root / "docs" / "detector_figures.md").read_text().split())
    nom, small = rows["f4 nominal|moving"], rows["f4 small|moving"]
    quiet = [rows[f"f{f} {s}|moving"]["fuel_rms_sigma"] for f in (1, 2, 3)
             for s in ("nominal", "small")]
    want = (f"is {nom['fuel_rms_sigma']:.2f} under nominal f4 with the valve moving (median of "
            f"{nom['runs']} runs) against {nom['bank_rms_sigma']:.2f} on the bank's best channel "
            f"({nom['bank_best_channel']}), {small['fuel_rms_sigma']:.2f} under small f4 "
            f"against {small['bank_rms_sigma']:.2f}, and stays between {min(quiet):.2f} and "
            f"{max(quiet):.2f} under f1–f3 (as fault-free: "
            f"{rows['fault-free|moving']['fuel_rms_sigma']:.2f} over "
            f"{rows['fault-free|moving']['runs']} runs); with valve and load both held it sees "
            f"nothing ({rows['f4 nominal|valve+load constant']['fuel_rms_sigma']:.2f})")
    assert want in text, want
