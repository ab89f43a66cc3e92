"""Pickle-free save/load of the classifier and clear errors for bad files."""

from __future__ import annotations

import hashlib
import json
import zipfile

import numpy as np
import pytest

from gt_fdi.ident.io import ModelFileError
from gt_fdi.isolate import (
    ClassifierConfig,
    CodeTable,
    Isolator,
    SymptomConfig,
    classifier_paths,
    load_classifier,
    save_classifier,
    train_classifier,
)
from gt_fdi.isolate.synthetic import MU, SIGMA


@pytest.fixture(scope="module")
def clf():
    rng = np.random.default_rng(0)
    y = np.repeat([0, 1, 2, 3, 4], 30)
    X = rng.normal(0, 1, (150, 8)) + y[:, None] * 0.8
    return train_classifier(X, y, codes=CodeTable.binary((0, 1, 2, 3, 4)),
                            config=ClassifierConfig(hidden=(5, 4), epochs=5),
                            symptom_config=SymptomConfig(tau_signed=1.5), residual_mu=MU,
                            residual_sigma=SIGMA)


def test_roundtrip_gives_equal_outputs_and_readable_metadata(clf, tmp_path):
    w, m = save_classifier(tmp_path / "models" / "isolator", clf, metadata={"suite": "unit"})
    assert (w.name, m.name) == ("isolator.npz", "isolator.json")
    assert classifier_paths(m) == (w, m) and classifier_paths(w.with_suffix("")) == (w, m)
    with zipfile.ZipFile(w) as z:  # plain .npy members, no pickled objects
        assert sorted(z.namelist()) == sorted(f"{k}.npy" for k in clf.weights)
    with np.load(w, allow_pickle=False) as z:
        assert all(z[k].dtype == np.float64 for k in z.files)
    meta = json.loads(m.read_text())
    assert meta["network"]["hidden"] == [5, 4] and meta["network"]["n_out"] == 3
    assert meta["codes"]["words"][4] == [1, 0, 0]
    assert meta["symptoms"]["tau_signed"] == 1.5 and len(meta["symptoms"]["names"]) == 8
    assert meta["residual_stats"]["sigma"] == SIGMA.tolist()
    assert meta["training"]["epochs_max"] == 5 and len(meta["training"]["data_sha256"]) == 64
    assert {"numpy", "torch", "gt_fdi"} <= set(meta["versions"]) and meta["extra"]["suite"]
    for p in (w, m, tmp_path / "models" / "isolator"):
        back, _ = load_classifier(p)
        X = np.random.default_rng(1).normal(0, 2, (20, 8))
        np.testing.assert_array_equal(back.outputs(X), clf.outputs(X))
        assert back.codes == clf.codes and back.symptom_config == clf.symptom_config
    iso = Isolator.from_classifier(back)
    np.testing.assert_array_equal(iso.filter.sigma, SIGMA)


def _saved(clf, tmp_path):
    return save_classifier(tmp_path / "c.npz", clf)


def test_shape_mismatch_names_file_and_weight(clf, tmp_path):
    w, m = _saved(clf, tmp_path)
    meta = json.loads(m.read_text())
    meta["network"]["hidden"] = [6, 4]
    m.write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match=r"c\.npz: weight W1 has shape \(5, 8\).*"
                                             r"8-6-4-3") as e:
        load_classifier(w)
    assert e.value.path.endswith("c.npz")


def test_code_table_and_output_mismatch(clf, tmp_path):
    w, m = _saved(clf, tmp_path)
    meta = json.loads(m.read_text())
    meta["codes"] = CodeTable.binary((1, 2, 3, 4)).to_dict()
    m.write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match=r"c\.json: code words have 2 bits .* 3 outputs"):
        load_classifier(w)


def test_corrupt_weight_file_and_hash(clf, tmp_path):
    w, m = _saved(clf, tmp_path)
    w.write_bytes(w.read_bytes()[:100])
    with pytest.raises(ModelFileError, match=r"c\.npz: SHA-256 does not match"):
        load_classifier(w)
    meta = json.loads(m.read_text())
    meta["weights_sha256"] = hashlib.sha256(w.read_bytes()).hexdigest()
    m.write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match=r"c\.npz: unreadable weight file"):
        load_classifier(w)


def test_missing_and_corrupt_metadata(clf, tmp_path):
    with pytest.raises(ModelFileError, match=r"nothing\.json: metadata file not found"):
        load_classifier(tmp_path / "nothing.npz")
    w, m = _saved(clf, tmp_path)
    m.write_text("{ not json")
    with pytest.raises(ModelFileError, match=r"c\.json: unreadable metadata"):
        load_classifier(w)
    w, m = _saved(clf, tmp_path)
    meta = json.loads(m.read_text())
    meta["format"] = "something.else"
    m.write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match="format is 'something.else'"):
        load_classifier(w)
    w, m = _saved(clf, tmp_path)
    w.unlink()
    with pytest.raises(ModelFileError, match=r"c\.npz: weight file not found"):
        load_classifier(m)


def test_symptom_settings_must_match_inputs(clf, tmp_path):
    w, m = _saved(clf, tmp_path)
    meta = json.loads(m.read_text())
    meta["symptoms"]["energy"] = False
    m.write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match="give 4 symptoms but the network has 8 inputs"):
        load_classifier(w)
