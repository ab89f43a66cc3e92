"""Pickle-free model files with JSON metadata (gt_fdi.ident.io)."""

import hashlib
import json

import numpy as np
import pytest
import torch

from gt_fdi.ident import (
    PAPER_ORDERS,
    ModelFileError,
    fit_arx,
    fit_mlp,
    load_predictor,
    load_predictors,
    metadata_path,
    save_predictor,
    save_predictors,
)
from gt_fdi.ident.synthetic import simulate_system

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def trained():
    u, y = simulate_system(400, 5)
    uv, yv = simulate_system(200, 6)
    mlp, _ = fit_mlp(u, y, PAPER_ORDERS["toc"], 4, u_val=uv, y_val=yv, name="toc",
                     input_names=("av", "ff"))
    arx = fit_arx(u, y, PAPER_ORDERS["pccb"], name="pccb", input_names=("av", "ff"))
    return mlp, arx, (uv, yv)


@pytest.fixture
def saved(trained, tmp_path):
    mlp, arx, _ = trained
    path = tmp_path / "bank.pt"
    save_predictors(path, [mlp, arx], metadata={"suite": "synthetic", "beta": 2})
    return path


def _rewrite_weights(path, change):
    """Modify the tensors, re-save, and update the hash so only the content check fires."""
    t = torch.load(path, weights_only=True)
    change(t)
    torch.save(t, path)
    _fix_hash(path)


def test_roundtrip_reproduces_predictions_and_metadata(trained, saved):
    mlp, arx, (uv, yv) = trained
    preds, meta = load_predictors(saved)
    assert list(preds) == ["toc", "pccb"]
    for orig in (mlp, arx):
        got = preds[orig.name]
        assert type(got) is type(orig)
        assert got.orders == orig.orders and got.normaliser == orig.normaliser
        assert got.input_names == ("av", "ff")
        for mode in ("one_step", "free_run"):
            np.testing.assert_array_equal(got.predict(uv, yv, mode), orig.predict(uv, yv, mode))
    entry = meta["predictors"][0]
    assert entry["orders"] == {"ny": 2, "nu": [3, 4], "delay": [1, 1]}
    assert entry["n_hidden"] == 4 and entry["weights"]["W1"] == [4, 9]
    assert entry["training"]["best_epoch"] == mlp.info["best_epoch"]
    assert len(entry["training"]["data_hash"]) == 64
    assert {"numpy", "torch", "gt_fdi", "python"} <= set(meta["versions"])
    assert meta["extra"] == {"suite": "synthetic", "beta": 2}
    # the metadata file is plain readable JSON beside the weights
    assert metadata_path(saved) == saved.with_suffix(".json")


def test_single_predictor_helpers(trained, tmp_path):
    mlp, _, (uv, yv) = trained
    p = tmp_path / "sub" / "toc.pt"
    save_predictor(p, mlp)
    got = load_predictor(p)
    np.testing.assert_array_equal(got.predict(uv, yv), mlp.predict(uv, yv))


def test_missing_metadata_file(saved):
    metadata_path(saved).unlink()
    with pytest.raises(ModelFileError, match="bank.json.*not found"):
        load_predictors(saved)


def test_missing_weight_file(saved):
    saved.unlink()
    with pytest.raises(ModelFileError, match="bank.pt.*not found"):
        load_predictors(saved)


def test_corrupt_weight_file_is_caught_by_hash(saved):
    data = bytearray(saved.read_bytes())
    data[len(data) // 2] ^= 0xFF
    saved.write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match="bank.pt.*SHA-256"):
        load_predictors(saved)


def test_truncated_weight_file_with_matching_hash_is_unreadable(saved):
    saved.write_bytes(saved.read_bytes()[:100])
    _fix_hash(saved)
    with pytest.raises(ModelFileError, match="bank.pt.*cannot read weights"):
        load_predictors(saved)


def _fix_hash(path):
    meta_p = metadata_path(path)
    meta = json.loads(meta_p.read_text())
    meta["weights_sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    meta_p.write_text(json.dumps(meta))


class _Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_pickled_objects_are_refused(saved, capsys):
    torch.save({"toc.W1": _Evil()}, saved)
    _fix_hash(saved)
    with pytest.raises(ModelFileError, match="bank.pt.*cannot read weights"):
        load_predictors(saved)
    assert "must never run" not in capsys.readouterr().out


def test_wrong_tensor_shape(saved):
    _rewrite_weights(saved, lambda t: t.__setitem__("toc.W1", torch.zeros(5, 9,
                                                                            dtype=torch.float64)))
    with pytest.raises(ModelFileError, match=r"bank.pt.*'toc.W1' has shape \(5, 9\)"):
        load_predictors(saved)


def test_missing_tensor(saved):
    _rewrite_weights(saved, lambda t: t.pop("pccb.theta"))
    with pytest.raises(ModelFileError, match="bank.pt.*missing weight tensor 'pccb.theta'"):
        load_predictors(saved)


def test_unexpected_tensor(saved):
    _rewrite_weights(saved, lambda t: t.__setitem__("qoc.W1", torch.zeros(1)))
    with pytest.raises(ModelFileError, match="unexpected weight tensors.*qoc.W1"):
        load_predictors(saved)


def test_wrong_dtype(saved):
    _rewrite_weights(saved, lambda t: t.__setitem__("toc.b1", t["toc.b1"].float()))
    with pytest.raises(ModelFileError, match="'toc.b1' is torch.float32"):
        load_predictors(saved)


@pytest.mark.parametrize(
    "edit, pattern",
    [
        (lambda m: m["predictors"][0].__setitem__("n_hidden", 5), "toc: declared weight shapes"),
        (lambda m: m["predictors"][0]["orders"].__setitem__("ny", 3), "toc: n_regressors"),
        (lambda m: m["predictors"][1].pop("normalisation"), "lacks required key"),
        (lambda m: m["predictors"][1].__setitem__("kind", "rnn"), "unknown kind 'rnn'"),
        (lambda m: m.__setitem__("format_version", 99), "format_version 99"),
        (lambda m: m["predictors"][0]["normalisation"].__setitem__("y_std", 0.0),
         "std must be finite"),
    ],
)
def test_metadata_mismatch(saved, edit, pattern):
    meta_p = metadata_path(saved)
    meta = json.loads(meta_p.read_text())
    edit(meta)
    meta_p.write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match=f"bank.json.*{pattern}") as exc:
        load_predictors(saved)
    assert exc.value.path.endswith("bank.json")


def test_corrupt_metadata(saved):
    metadata_path(saved).write_text("{not json")
    with pytest.raises(ModelFileError, match="bank.json.*unreadable metadata"):
        load_predictors(saved)
