"""The classifier node's parameter table: defaults pass their own checks."""

from fdi_classifier_node.node import CLASSIFIER_FILE, PARAMS


def test_defaults_are_valid(tmp_path):
    for name, p in PARAMS.items():
        assert p.description and p.validate(name, p.default) is None, name
    assert PARAMS["vote_window"].validate("vote_window", 0) is not None
    # streak: 0 = the value chosen on validation, -1 = off, below that out of range
    assert PARAMS["streak"].validate("streak", -1) is None
    assert PARAMS["streak"].validate("streak", -2) is not None
    assert CLASSIFIER_FILE == "classifier.json"
