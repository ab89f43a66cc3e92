"""MLP, analytic Jacobian and Levenberg-Marquardt training (gt_fdi.ident.mlp, lm, train)."""

import numpy as np
import pytest
import torch

from gt_fdi.ident import (
    MLP,
    LMConfig,
    NNARXOrders,
    fit_arx,
    fit_mlp,
    levenberg_marquardt,
    mlp_forward_jacobian,
    mse,
    n_params,
    nguyen_widrow_init,
)
from gt_fdi.ident.synthetic import SYNTHETIC_ORDERS, simulate_system

torch.set_num_threads(1)
NOISE = 0.05


@pytest.fixture(scope="module")
def nonlinear_data():
    return simulate_system(3000, 11, noise_std=NOISE), simulate_system(2000, 12, noise_std=NOISE)


@pytest.mark.parametrize("p,h", [(1, 1), (5, 3), (10, 7)])
def test_analytic_jacobian_equals_autograd(p, h):
    gen = torch.Generator().manual_seed(p * 100 + h)
    X = torch.randn(37, p, dtype=torch.float64, generator=gen)
    theta = torch.randn(n_params(p, h), dtype=torch.float64, generator=gen)
    yhat, J = mlp_forward_jacobian(theta, X, h)

    mlp = MLP(p, h)

    def f(th):
        return torch.func.functional_call(mlp, _unflat_dict(mlp, th), (X,))

    J_auto = torch.func.jacrev(f)(theta)
    torch.testing.assert_close(J, J_auto, rtol=0, atol=1e-13)
    mlp.set_flat(theta)
    torch.testing.assert_close(yhat, mlp(X).detach(), rtol=0, atol=1e-14)
    torch.testing.assert_close(mlp.get_flat(), theta, rtol=0, atol=0)


def _unflat_dict(module, theta):
    out, i = {}, 0
    for name, prm in module.named_parameters():
        out[name] = theta[i : i + prm.numel()].view_as(prm)
        i += prm.numel()
    return out


def test_nguyen_widrow_init_is_deterministic_and_spreads_units():
    a = nguyen_widrow_init(6, 8, torch.Generator().manual_seed(3))
    b = nguyen_widrow_init(6, 8, torch.Generator().manual_seed(3))
    c = nguyen_widrow_init(6, 8, torch.Generator().manual_seed(4))
    assert torch.equal(a, b) and not torch.equal(a, c)
    W1 = a[:48].view(8, 6)
    norms = W1.norm(dim=1)
    torch.testing.assert_close(norms, torch.full((8,), norms[0].item(), dtype=torch.float64))


def test_lm_solves_a_linear_least_squares_problem_in_a_few_epochs():
    rng = np.random.default_rng(0)
    A = torch.from_numpy(rng.normal(size=(200, 4)))
    x_true = torch.tensor([1.0, -2.0, 0.5, 3.0], dtype=torch.float64)
    Y = A @ x_true

    def fwd(theta, jac):
        return A @ theta, (A if jac else None)

    res = levenberg_marquardt(fwd, Y, torch.zeros(4, dtype=torch.float64),
                              config=LMConfig(max_epochs=20, patience=None))
    torch.testing.assert_close(res.theta, x_true, rtol=0, atol=1e-8)
    assert res.train_mse[0] > 1.0 and min(res.train_mse) < 1e-16


def test_lm_fits_nonlinear_system_to_noise_floor(nonlinear_data):
    (u, y), (uv, yv) = nonlinear_data
    pred, res = fit_mlp(u, y, SYNTHETIC_ORDERS, 8, u_val=uv, y_val=yv, seed=0)
    val = mse(yv, pred.predict(uv, yv, "one_step"))
    # history is in normalised units and agrees with the independent evaluation
    assert res.best_val_mse * pred.normaliser.y_std**2 == pytest.approx(val, rel=1e-9)
    assert 0.8 * NOISE**2 < val < 1.3 * NOISE**2
    # training decreases the training MSE monotonically (LM only accepts descent)
    assert np.all(np.diff(res.train_mse) < 0)
    assert len(res.train_mse) == len(res.val_mse) == res.n_epochs + 1


def test_mlp_beats_arx_on_nonlinear_system(nonlinear_data):
    (u, y), (uv, yv) = nonlinear_data
    mlp, _ = fit_mlp(u, y, SYNTHETIC_ORDERS, 8, u_val=uv, y_val=yv)
    arx = fit_arx(u, y, SYNTHETIC_ORDERS)
    for mode in ("one_step", "free_run"):
        m_mlp = mse(yv, mlp.predict(uv, yv, mode))
        m_arx = mse(yv, arx.predict(uv, yv, mode))
        assert m_mlp < 0.2 * m_arx, mode


def test_arx_matches_mlp_on_linear_system():
    u, y = simulate_system(3000, 21, noise_std=NOISE, nonlinear=False)
    uv, yv = simulate_system(2000, 22, noise_std=NOISE, nonlinear=False)
    arx = fit_arx(u, y, SYNTHETIC_ORDERS)
    mlp, _ = fit_mlp(u, y, SYNTHETIC_ORDERS, 4, u_val=uv, y_val=yv)
    m_arx = mse(yv, arx.predict(uv, yv))
    m_mlp = mse(yv, mlp.predict(uv, yv))
    assert m_arx < 1.1 * NOISE**2
    assert m_mlp == pytest.approx(m_arx, rel=0.1)
    # the least-squares ARX recovers the true linear coefficients (physical units)
    nz = arx.normaliser
    a = arx.theta[:2]
    b_u1 = arx.theta[2:4] * nz.y_std / nz.u_std[0]
    np.testing.assert_allclose(a, [0.6, -0.1], atol=0.02)
    np.testing.assert_allclose(b_u1, [0.8, 0.3], atol=0.02)


def test_early_stopping_returns_min_validation_parameters():
    u, y = simulate_system(90, 31, noise_std=0.3)
    uv, yv = simulate_system(1500, 32, noise_std=0.3)
    orders = NNARXOrders(3, (3, 3))
    cfg = LMConfig(max_epochs=200, patience=8)
    pred, res = fit_mlp(u, y, orders, 15, u_val=uv, y_val=yv, config=cfg, seed=1)
    assert res.stop_reason == "early_stopping"
    assert res.n_epochs == res.best_epoch + cfg.patience
    assert res.best_val_mse == min(res.val_mse)
    assert res.val_mse[-1] > res.best_val_mse  # it did overfit after the minimum
    assert res.train_mse[-1] < res.best_train_mse
    # the returned predictor really is the minimum-validation network
    val = mse(yv, pred.predict(uv, yv)) / pred.normaliser.y_std**2
    assert val == pytest.approx(res.best_val_mse, rel=1e-9)


def test_training_is_deterministic_given_seed(nonlinear_data):
    (u, y), (uv, yv) = nonlinear_data
    cfg = LMConfig(max_epochs=15)
    a, ra = fit_mlp(u[:800], y[:800], SYNTHETIC_ORDERS, 5, u_val=uv, y_val=yv, config=cfg)
    b, rb = fit_mlp(u[:800], y[:800], SYNTHETIC_ORDERS, 5, u_val=uv, y_val=yv, config=cfg)
    c, _ = fit_mlp(u[:800], y[:800], SYNTHETIC_ORDERS, 5, u_val=uv, y_val=yv, config=cfg,
                   seed=1)
    assert np.array_equal(a.flat_params(), b.flat_params())
    assert ra.val_mse == rb.val_mse
    assert not np.array_equal(a.flat_params(), c.flat_params())


def test_free_run_validation_mode_selects_on_simulation_error(nonlinear_data):
    (u, y), (uv, yv) = nonlinear_data
    cfg = LMConfig(max_epochs=10)
    pred, res = fit_mlp(u[:1000], y[:1000], SYNTHETIC_ORDERS, 5, u_val=uv[:500],
                        y_val=yv[:500], config=cfg, val_mode="free_run")
    sim = mse(yv[:500], pred.predict(uv[:500], yv[:500], "free_run"))
    assert sim / pred.normaliser.y_std**2 == pytest.approx(res.best_val_mse, rel=1e-9)


def test_set_flat_copies_instead_of_aliasing():
    mlp = MLP(3, 2)
    theta = torch.arange(n_params(3, 2), dtype=torch.float64)
    mlp.set_flat(theta)
    with torch.no_grad():
        for prm in mlp.parameters():
            prm.add_(1.0)
    assert torch.equal(theta, torch.arange(n_params(3, 2), dtype=torch.float64))
