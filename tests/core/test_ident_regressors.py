"""Tapped-delay-line regressors and orders (gt_fdi.ident.regressors, normalise)."""

import numpy as np
import pytest

from gt_fdi.ident import PAPER_ORDERS, NNARXOrders, Normaliser, build_regressors


def _encoded_runs(lengths, n_in=2):
    """Runs whose every value encodes (run, signal, sample): r*1e6 + s*1e4 + k."""
    us, ys = [], []
    for r, n in enumerate(lengths):
        k = np.arange(n, dtype=float)
        ys.append(r * 1e6 + k)
        us.append(np.column_stack([r * 1e6 + (1 + j) * 1e4 + k for j in range(n_in)]))
    return us, ys


def _decode(v):
    r = np.floor(v / 1e6)
    s = np.floor((v - r * 1e6) / 1e4)
    k = v - r * 1e6 - s * 1e4
    return r.astype(int), s.astype(int), k.astype(int)


@pytest.mark.parametrize(
    "orders",
    [NNARXOrders(3, (3, 4)), NNARXOrders(2, (3, 5), delay=(0, 2)), NNARXOrders(0, (2, 0))],
)
def test_regressors_have_the_documented_lags_and_never_cross_runs(orders):
    lengths = [40, 3, 25, 17]
    us, ys = _encoded_runs(lengths)
    X, Y = build_regressors(us, ys, orders)
    L = orders.max_lag
    assert X.shape == (sum(max(0, n - L) for n in lengths), orders.n_regressors)
    r_t, _, k_t = _decode(Y)
    r_x, s_x, k_x = _decode(X)
    # every entry of a row comes from the same run as its target
    assert np.all(r_x == r_t[:, None])
    # expected (signal, lag) per column: y lags 1..ny, then u_j lags d_j..d_j+n_j-1
    exp_sig = [0] * orders.ny
    exp_lag = list(range(1, orders.ny + 1))
    for j, (n, d) in enumerate(zip(orders.nu, orders.delay, strict=True)):
        exp_sig += [1 + j] * n
        exp_lag += list(range(d, d + n))
    assert np.all(s_x == np.array(exp_sig)[None, :])
    assert np.all(k_x == k_t[:, None] - np.array(exp_lag)[None, :])
    assert np.all(k_x >= 0)
    # targets are exactly samples max_lag..N-1 of every run long enough
    for r, n in enumerate(lengths):
        assert np.array_equal(np.sort(k_t[r_t == r]), np.arange(L, n) if n > L else [])


def test_orders_defaults_and_validation():
    o = NNARXOrders(3, (3, 4))
    assert o.delay == (1, 1)
    assert o.n_regressors == 10 and o.max_lag == 4
    assert NNARXOrders(1, (2,), delay=(0,)).max_lag == 1
    assert NNARXOrders(0, (1, 3), delay=(0, 2)).max_lag == 4
    assert NNARXOrders.from_dict(o.to_dict()) == o
    with pytest.raises(ValueError):
        NNARXOrders(2, (1, 1), delay=(1,))
    with pytest.raises(ValueError):
        NNARXOrders(-1, (1, 1))
    with pytest.raises(ValueError):
        NNARXOrders(0, (0, 0))


def test_paper_orders_match_table_2():
    got = {k: (o.nu[0], o.nu[1], o.ny) for k, o in PAPER_ORDERS.items()}
    assert got == {"qoc": (3, 4, 3), "toc": (3, 4, 2), "pocc": (3, 5, 2), "pccb": (2, 2, 2)}


def test_wrong_input_count_is_rejected():
    us, ys = _encoded_runs([20], n_in=3)
    with pytest.raises(ValueError, match="inputs"):
        build_regressors(us, ys, NNARXOrders(2, (1, 1)))


def test_normaliser_maps_training_data_to_zero_mean_unit_std():
    rng = np.random.default_rng(0)
    u = [rng.normal([5.0, -3.0], [2.0, 0.1], (300, 2)), rng.normal(1.0, 1.0, (200, 2))]
    y = [rng.normal(640.0, 10.0, 300), rng.normal(600.0, 5.0, 200)]
    u[1][:, 1] = 0.0
    nz = Normaliser.fit(u, y)
    un = np.concatenate([nz.norm_u(a) for a in u])
    yn = np.concatenate([nz.norm_y(a) for a in y])
    np.testing.assert_allclose(un.mean(0), 0.0, atol=1e-12)
    np.testing.assert_allclose(un.std(0), 1.0, rtol=1e-12)
    np.testing.assert_allclose([yn.mean(), yn.std()], [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(nz.denorm_y(yn), np.concatenate(y), rtol=1e-14)
    assert Normaliser.from_dict(nz.to_dict()) == nz
    const = Normaliser.fit(np.ones((10, 1)), np.full(10, 3.0))
    assert const.y_std == 1.0 and const.u_std == (1.0,)
