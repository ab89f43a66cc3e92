"""The confidence reliability count of gt_fdi.isolation_eval (what bench_isolation reports)."""

from __future__ import annotations

import numpy as np

from gt_fdi import NONE, UNKNOWN
from gt_fdi.isolation_eval import CONFIDENCE_BINS, _add_reliability, _bin_index


def test_confidences_fall_in_half_open_bins_with_one_in_the_last() -> None:
    conf = np.array([0.0, 0.49, 0.5, 0.85, 0.9, 0.989, 0.99, 1.0, np.nan])
    assert _bin_index(conf).tolist() == [0, 0, 1, 2, 3, 3, 4, 4, -1]
    assert CONFIDENCE_BINS[0] == 0.0 and CONFIDENCE_BINS[-1] == 1.0


def test_only_detected_named_samples_count_and_right_means_the_true_fault() -> None:
    d = {"fault": np.array([NONE, UNKNOWN, 2, 2, 3, 2, 2]),
         "detected": np.array([False, True, True, True, True, False, True]),
         "confidence": np.array([0.0, 0.95, 0.95, 0.3, 0.999, 0.95, np.nan])}
    truth = np.array([NONE, 2, 2, 2, 2, 2, 2])
    rel = [[0, 0] for _ in CONFIDENCE_BINS[:-1]]
    _add_reliability(rel, d, truth)
    # counted: f2 at 0.95 (right), f2 at 0.3 (right), f3 at 0.999 (wrong); not the UNKNOWN,
    # the undetected f2 nor the one without a confidence
    assert rel == [[1, 1], [0, 0], [0, 0], [1, 1], [0, 1]]
