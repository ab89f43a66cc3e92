"""Hidden-neuron x epoch sweep (gt_fdi.ident.selection; the paper's Fig. 6 / Table 1)."""

import numpy as np
import torch

from gt_fdi.ident import LMConfig, SweepResult, neuron_sweep
from gt_fdi.ident.synthetic import SYNTHETIC_ORDERS, simulate_system

torch.set_num_threads(1)


def test_sweep_tables_and_neuron_curve():
    u, y = simulate_system(1200, 41)
    uv, yv = simulate_system(800, 42)
    cfg = LMConfig(max_epochs=25, patience=None)
    res = neuron_sweep(u, y, uv, yv, SYNTHETIC_ORDERS, [1, 6], config=cfg, seeds=(0, 1),
                       keep_predictors=True)
    assert res.train_mse.shape == res.val_mse.shape == (2, 26)
    for i in range(2):
        row = res.val_mse[i]
        assert res.best_val_mse[i] == np.nanmin(row)
        assert res.val_mse[i, res.best_epoch[i]] == np.nanmin(row)
    # on a nonlinear system one neuron is clearly worse than six
    assert res.best_val_mse[1] < 0.5 * res.best_val_mse[0]
    assert res.select() == 6
    rows = res.table()
    assert [r["neurons"] for r in rows] == [1, 6]
    assert rows[1]["val_mse"] == res.best_val_mse[1]
    assert len(res.predictors) == 2 and res.predictors[1].n_hidden == 6


def test_select_prefers_the_smallest_network_within_tolerance():
    val = np.array([[1.0, 0.5], [1.0, 0.21], [1.0, 0.2], [1.0, 0.2001]])
    r = SweepResult([2, 4, 6, 8], np.zeros_like(val), val, [1, 1, 1, 1], [0] * 4)
    assert r.select(rel_tol=0.1) == 4
    assert r.select(rel_tol=0.0) == 6
