"""BatchedIsolator: for every turbine, every decision field equals the single isolator's
(the default direction isolator and the paper preset), sample by sample, on real residuals
of short simulated runs with faults, with one turbine's gaps, NaN, not-ready rows, reordered
and absent samples leaving the other turbines untouched."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gt_fdi import NONE, UNKNOWN
from gt_fdi.fleet.isolator import BatchedIsolator, decision
from gt_fdi.fleet.isolator_model import load_isolator_model
from gt_fdi.isolate import Isolator, IsolatorConfig, load_classifier
from gt_fdi.isolate.direction import isolator_input, load_direction_model
from gt_fdi.isolate.episode import DirectionIsolator, EpisodeConfig
from gt_fdi.paths import models_dir
from gt_fdi.plant import simulate
from gt_fdi.scenario import FaultSpec, builtin_dir, load_scenario
from gt_fdi.scheme import load_scheme, residuals_for_run

N_SAMPLES = 700
FIELDS = ("fault", "confidence", "size", "size_sd", "distance", "detected")


@pytest.fixture(scope="module")
def streams() -> dict[str, np.ndarray]:
    """Residuals, detection and readiness of five short runs: fault-free and f1..f4 at
    twice their nominal size from sample 150 (a short ramp), through the shipped scheme."""
    scheme = load_scheme(detector="sequential")
    base = load_scenario(builtin_dir() / "f1_nominal.toml")
    R, D, rd, F, P = [], [], [], [], []
    for code in range(5):
        sc = replace(base, seed=5100 + code, duration=N_SAMPLES,
                     fault=FaultSpec(code=code, inception=150, ramp=100, size=2.0))
        out = residuals_for_run(scheme, simulate(sc))
        R.append(out["residual"])
        D.append(out["detected"])
        rd.append(out["ready"])
        F.append(out["fuel_residual"])
        P.append(out["parity_residual"])
    return {"residual": np.stack(R), "detected": np.stack(D), "ready": np.stack(rd),
            "fuel": np.stack(F), "parity": np.stack(P)}


@pytest.fixture(scope="module")
def direction():
    model, meta = load_direction_model(models_dir() / "isolator.json")
    chosen = meta["extra"]["episode"]["chosen"]
    return model, EpisodeConfig(window=int(chosen["window"]), commit=float(chosen["commit"]),
                                min_samples=chosen.get("min_samples"),
                                streak=chosen.get("streak"), strong=chosen.get("strong"),
                                strong_streak=chosen.get("strong_streak"))


@pytest.fixture(scope="module")
def classifier():
    clf, _ = load_classifier(models_dir() / "classifier.json")
    return clf


def fleet_inputs(streams, n: int, seed: int = 0, channels: int = 4) -> dict[str, np.ndarray]:
    """``n`` turbines, each one of the five runs started at its own offset: arrays
    ``(T, n, ...)`` of sample, residual (of an isolator of ``channels`` residual channels,
    :func:`isolator_input`), detected, ready and pushed (all True)."""
    R, ready = isolator_input(channels, streams["residual"], streams["ready"], streams["fuel"],
                              parity_residual=streams["parity"])
    rng = np.random.default_rng(seed)
    src = (np.arange(n) + 1) % 5  # turbine 0: f1; 4, 9, ...: fault-free
    off = rng.integers(0, 60, n)
    T = N_SAMPLES - 60
    t = np.arange(T)[:, None] + off[None, :]
    return {"sample": np.broadcast_to(np.arange(T)[:, None], (T, n)).copy(),
            "residual": R[src[None, :], t],
            "detected": streams["detected"][src[None, :], t],
            "ready": ready[src[None, :], t],
            "pushed": np.ones((T, n), bool)}


def perturb(x: dict[str, np.ndarray], j: int) -> dict[str, np.ndarray]:
    """Turbine ``j`` gets a gap, NaN rows, a not-ready stretch, a late and a duplicate
    sample, a restart and absent samples; the other turbines keep their streams."""
    x = {k: v.copy() for k, v in x.items()}
    s, R, rd, p = x["sample"], x["residual"], x["ready"], x["pushed"]
    s[200:, j] += 7            # a forward gap of 7 samples
    R[260, j, 1] = np.nan      # NaN while ready
    R[261, j] = np.inf
    rd[300:310, j] = False     # not ready
    s[350, j] = s[348, j]      # late
    s[351, j] = s[349, j]      # a repeat of the last one accepted
    s[400, j] = s[399, j]      # duplicate of the last one
    p[450:470, j] = False      # absent
    s[520:, j] -= s[520, j]    # restart at 0
    return x


def run_batched(iso: BatchedIsolator, x: dict[str, np.ndarray]) -> list:
    return [iso.push_arrays(x["sample"][t], x["residual"][t], x["detected"][t],
                            x["ready"][t], x["pushed"][t]) for t in range(x["sample"].shape[0])]


def assert_same(got, want, where: str) -> None:
    """Two Decisions equal field by field (NaN equal to NaN, otherwise exact)."""
    for f in FIELDS + ("output",):
        np.testing.assert_array_equal(getattr(got, f), getattr(want, f), err_msg=f"{where} {f}")
    assert (got.label, got.size_unit) == (want.label, want.size_unit), where


def assert_equal_to_single(batch: list, x: dict[str, np.ndarray], make) -> dict[int, int]:
    """Every turbine's rows equal a fresh single isolator's decisions (NaN-aware, exact);
    returns how many samples published each fault code."""
    n = x["sample"].shape[1]
    published: dict[int, int] = {}
    for i in range(n):
        single = make()
        for t, b in enumerate(batch):
            if not x["pushed"][t, i]:
                assert not b.valid[i]
                continue
            rd = bool(x["ready"][t, i])
            d = single.push(x["residual"][t, i], bool(x["detected"][t, i]) and rd, rd,
                            sample=int(x["sample"][t, i]))
            assert b.valid[i] == (d is not None), (i, t)
            if d is None:
                continue
            assert_same(decision(b, i), d, f"turbine {i} row {t}")
            published[d.fault] = published.get(d.fault, 0) + 1
    return published


@pytest.mark.parametrize("n", [1, 7, 40])
def test_default_isolator_equals_single_per_turbine(streams, direction, n):
    model, cfg = direction
    x = fleet_inputs(streams, n, seed=n, channels=model.channels)
    if n > 1:
        x = perturb(x, 3)
    batch = run_batched(BatchedIsolator(model, n, cfg), x)
    pub = assert_equal_to_single(batch, x, lambda: DirectionIsolator(model, cfg))
    assert pub.get(NONE, 0) > 0 and pub.get(UNKNOWN, 0) > 0
    if n > 1:  # the faulty runs end named: the episode path is exercised
        assert len(set(pub) & {1, 2, 3, 4}) >= 3, pub


@pytest.mark.parametrize("weight", [0.5, 1.0])
def test_hybrid_weights_equal_single_per_turbine(streams, direction, weight):
    """Whatever share of the class MLP the model is given, the batched twin equals the
    single isolator (the MLP's products are one-row products in the model itself)."""
    model, cfg = direction
    assert model.class_model is not None  # the shipped file carries the class network
    hyb = model.with_class_weight(weight)
    x = perturb(fleet_inputs(streams, 9, seed=9, channels=model.channels), 2)
    batch = run_batched(BatchedIsolator(hyb, 9, cfg), x)
    pub = assert_equal_to_single(batch, x, lambda: DirectionIsolator(hyb, cfg))
    assert len(set(pub) & {1, 2, 3, 4}) >= 3, pub
    v = np.linspace(-2.0, 1.0, model.n_columns)[None]
    want = model.with_class_weight(0.0).evaluate(v)
    got = hyb.evaluate(v)
    assert not np.array_equal(got.posterior, want.posterior)  # the MLP really takes part


@pytest.mark.parametrize("n", [1, 12])
def test_paper_isolator_equals_single_per_turbine(streams, classifier, n):
    cfg = IsolatorConfig(vote_window=15, release=25)
    x = fleet_inputs(streams, n, seed=10 + n)
    if n > 1:
        x = perturb(x, 5)
    batch = run_batched(BatchedIsolator(classifier, n, cfg), x)
    pub = assert_equal_to_single(batch, x, lambda: Isolator.from_classifier(classifier, cfg))
    assert pub.get(NONE, 0) > 0
    if n > 1:
        assert len(set(pub) & {1, 2, 3, 4}) >= 2, pub


def test_one_turbines_bad_input_leaves_the_others_untouched(streams, direction):
    model, cfg = direction
    x = fleet_inputs(streams, 10, seed=3, channels=model.channels)
    clean = run_batched(BatchedIsolator(model, 10, cfg), x)
    bad = run_batched(BatchedIsolator(model, 10, cfg), perturb(x, 4))
    others = np.arange(10) != 4
    changed = 0
    for a, b in zip(clean, bad, strict=True):
        for f in FIELDS + ("valid", "output"):
            np.testing.assert_array_equal(getattr(a, f)[others], getattr(b, f)[others])
        changed += int(not np.array_equal(a.fault[4], b.fault[4]) or a.valid[4] != b.valid[4])
    assert changed > 0  # turbine 4 itself did see its perturbation


def test_order_counts_per_turbine(streams, direction):
    model, cfg = direction
    x = perturb(fleet_inputs(streams, 6, seed=4, channels=model.channels), 2)
    iso = BatchedIsolator(model, 6, cfg)
    run_batched(iso, x)
    single = DirectionIsolator(model, cfg)
    for t in range(x["sample"].shape[0]):
        if x["pushed"][t, 2]:
            single.push(x["residual"][t, 2], bool(x["detected"][t, 2]), bool(x["ready"][t, 2]),
                        sample=int(x["sample"][t, 2]))
    assert iso.order_counts(2) == single.order.count
    assert single.order.count.gaps >= 1 and single.order.count.late >= 1
    assert iso.order_counts(0).as_dict() == {"duplicates": 0, "late": 0, "gaps": 0,
                                             "restarts": 0, "skipped_samples": 0}


def test_new_settings_restart_every_turbine_and_keep_the_order(streams, direction):
    """A live parameter change: as the node, which rebuilds its isolator keeping the order."""
    model, cfg = direction
    x = fleet_inputs(streams, 5, seed=5, channels=model.channels)
    new = replace(cfg, window=20, commit=0.8, min_samples=10)
    iso = BatchedIsolator(model, 5, cfg)
    singles = [DirectionIsolator(model, cfg) for _ in range(5)]
    T = x["sample"].shape[0]
    named_after = 0
    for t in range(T):
        if t == 300:
            iso.configure(new)
            for i, s in enumerate(singles):
                order = s.order
                singles[i] = DirectionIsolator(model, new)
                singles[i].order = order
        b = iso.push_arrays(x["sample"][t], x["residual"][t], x["detected"][t], x["ready"][t])
        for i, s in enumerate(singles):
            d = s.push(x["residual"][t, i], bool(x["detected"][t, i]), bool(x["ready"][t, i]),
                       sample=int(x["sample"][t, i]))
            assert_same(decision(b, i), d, f"turbine {i} row {t}")
            named_after += int(t > 300 and d.fault in (1, 2, 3, 4))
    assert named_after > 0


def test_stacked_products_equal_the_single_models_row_by_row(streams, direction, classifier):
    """The batched projections and MLP outputs give the single models' bits for every row
    (a plain product over many rows does not: it rounds differently for most rows)."""
    from gt_fdi.fleet.isolator import _mlp_outputs, _projection
    from gt_fdi.isolate import compute_symptoms

    model, _ = direction
    R, ready = isolator_input(model.channels, streams["residual"], streams["ready"],
                              streams["fuel"], parity_residual=streams["parity"])
    S = compute_symptoms(R.reshape(-1, model.channels), model.residual_mu,
                         model.residual_sigma, model.symptom_config, ready.reshape(-1))[::3]
    assert np.isnan(S).any() and np.isfinite(S).all(axis=1).sum() > 500
    P, ev = _projection(model, S), model.evaluate(S)
    S4 = compute_symptoms(streams["residual"].reshape(-1, 4), classifier.residual_mu,
                          classifier.residual_sigma, classifier.symptom_config,
                          streams["ready"].reshape(-1))[::3]
    ok = np.isfinite(S4).all(axis=1)
    Y = _mlp_outputs(classifier, S4[ok])
    for k in range(len(S)):
        one = model.evaluate(S[k])
        np.testing.assert_array_equal(P[k], one.projection[0])
        for f in ("posterior", "distance", "accepted"):
            np.testing.assert_array_equal(getattr(ev, f)[k], getattr(one, f)[0])
    for k, s in enumerate(S4[ok]):
        np.testing.assert_array_equal(Y[k], classifier.outputs(s)[0])


def test_bad_construction_and_shapes_are_clear_errors(direction, classifier):
    model, cfg = direction
    with pytest.raises(ValueError, match="n must be"):
        BatchedIsolator(model, 0)
    with pytest.raises(TypeError, match="EpisodeConfig"):
        BatchedIsolator(model, 2, IsolatorConfig())
    with pytest.raises(TypeError, match="IsolatorConfig"):
        BatchedIsolator(classifier, 2, cfg)
    with pytest.raises(TypeError, match="DirectionModel or a FaultClassifier"):
        BatchedIsolator(object(), 2)
    iso = BatchedIsolator(model, 3, cfg)
    with pytest.raises(ValueError, match=rf"residual \(3, {model.channels}\)"):
        iso.push_arrays(np.zeros(3), np.zeros((2, 4)), np.zeros(3), np.ones(3))


@pytest.mark.parametrize("kind", ["default", "direction", "paper"])
def test_built_from_the_nodes_isolator_model(streams, kind):
    """From an IsolatorModel (the classifier node's models and settings): equal to its
    ``single()`` isolator, with its output width and size units."""
    im = load_isolator_model(None, kind)
    x = perturb(fleet_inputs(streams, 6, seed=20,
                             channels=4 if kind == "paper" else im.direction.channels), 1)
    iso = BatchedIsolator(im, 6)
    assert iso.config == (im.paper if kind == "paper" else im.episode)
    batch = run_batched(iso, x)
    assert batch[0].output.shape == (6, im.width) and batch[0].units == im.units
    pub = assert_equal_to_single(batch, x, im.single)
    assert set(pub) & {1, 2, 3, 4}


def test_direction_preset_is_the_directions_alone_with_their_settings():
    """``direction``: the shipped file's model without the class MLP and the episode
    settings chosen for the directions alone; ``default``: the share chosen on validation."""
    _, meta = load_direction_model(models_dir() / "isolator.json")
    ep = meta["extra"]["episode"]
    d, h = load_isolator_model(None, "direction"), load_isolator_model(None, "default")
    assert d.direction.class_weight == 0.0 and not d.direction.hybrid
    assert h.direction.class_weight == ep["class_weight"]
    alone = {**ep["best_per_class_weight"]["0"],
             "streak": ep["class_streaks_by_weight"]["0"]["chosen"]}
    if not h.direction.hybrid:  # the default is the directions alone: the same settings
        assert alone == {**alone, **ep["chosen"]}
    for im, want in ((d, alone), (h, ep["chosen"])):
        streak = want["streak"]
        assert (im.episode.window, im.episode.commit, im.episode.min_samples,
                im.episode.streak) == (want["window"], want["commit"], want["min_samples"],
                                       tuple(streak) if isinstance(streak, list) else streak)
    assert (h.episode.strong, h.episode.strong_streak) == (
        ep["chosen"].get("strong"), _tuple(ep["chosen"].get("strong_streak")))
    off = load_isolator_model(None, "default", streak=-1)
    assert off.episode.streak is None and off.episode.window == h.episode.window
    assert off.episode.strong is None and off.episode.strong_streak is None
    assert load_isolator_model(None, "default", streak=7).episode.streak == 7
    with pytest.raises(ValueError, match="unknown isolator"):
        load_isolator_model(None, "hybrid")


def _tuple(v):
    return tuple(v) if isinstance(v, list) else v


def test_a_strong_streak_in_the_isolator_file_is_taken_as_chosen():
    """A model file whose chosen settings carry a strong streak (the shipped one has none)
    runs with it; streak -1 turns it off with the streak; a commit at or above its level is
    refused with the way out in the message; a file without one runs without it."""
    from gt_fdi.fleet.isolator_model import direction_settings

    model, meta = load_direction_model(models_dir() / "isolator.json")
    chosen = {"window": 25, "commit": 0.9, "min_samples": None, "streak": [10, 10, 8, 10],
              "strong": 0.995, "strong_streak": [5, 10, 3, 3]}
    m = {**meta, "extra": {**meta["extra"], "episode": {**meta["extra"]["episode"],
                                                        "chosen": chosen}}}

    def ep(**kw):
        return direction_settings(model, m, "default", **kw)[1]

    assert (ep().strong, ep().strong_streak, ep().streak) == (0.995, (5, 10, 3, 3),
                                                              (10, 10, 8, 10))
    off = ep(streak=-1)
    assert off.streak is None and off.strong is None and off.strong_streak is None
    assert ep(streak=7).strong_streak == (5, 10, 3, 3)
    with pytest.raises(ValueError, match=r"commit 0.995 is at or above the level 0.995 of "
                                         r"the strong streak .*streak to -1"):
        ep(commit=0.995)
    assert ep(commit=0.995, streak=-1).commit == 0.995
    m["extra"]["episode"]["chosen"] = {k: v for k, v in chosen.items()
                                       if not k.startswith("strong")}
    assert ep().strong is None and ep().strong_streak is None


@pytest.mark.parametrize("kind", ["default", "paper"])
def test_fed_by_the_reference_monitors_steps_it_gives_its_decisions(kind):
    """Wired as in the fleet monitor: BatchStep in (one turbine with a gap, NaN, implausible,
    late, duplicate and restarted samples), every decision field equal to the reference
    monitor's loop over single isolators."""
    from fleet_streams import mishaps, site_runs

    from gt_fdi.fleet.monitor import ReferenceFleetMonitor

    im = load_isolator_model(None, kind)
    values = site_runs(3, 700)
    k, v, p = mishaps(values, turbine=1)
    ref = ReferenceFleetMonitor(load_scheme(detector="sequential"), im, ["a", "b", "c"])
    iso = BatchedIsolator(im, 3)
    named = 0
    for t in range(k.shape[0]):
        step, want, _ = ref.push(k[t], v[t], p[t])
        got = iso.push(step)
        for f in FIELDS + ("valid", "output"):
            np.testing.assert_array_equal(getattr(got, f), getattr(want, f), err_msg=f"{t} {f}")
        assert got.labels == want.labels and got.size_units == want.size_units
        named += int(np.isin(got.fault, (1, 2, 3, 4)).sum())
    assert named > 0


@pytest.mark.parametrize("least, streak, strong", [
    (None, None, None), (3, None, None), (None, 3, None), (3, 2, None), (3, (2, 5, 3, 4), None),
    (None, 6, (0.8, 2)), (3, (2, 5, 3, 4), (0.7, (1, 2, 4, 4))), (None, None, (0.7, 3))])
def test_episode_arrays_equal_episode_state_on_random_evidence(direction, least, streak,
                                                               strong):
    """The vectorised episode recursion against EpisodeState itself: a short window (the
    ring buffers wrap), naming on a full or a part-filled window, by a streak or a strong
    streak, drop-outs shorter and longer than the release, resets, NaN projections, slots
    given back and reused."""
    from gt_fdi.fleet.episodes import EpisodeArrays
    from gt_fdi.isolate.episode import EpisodeState

    model, _ = direction
    level, lengths = strong or (None, None)
    cfg = EpisodeConfig(window=6, commit=0.55, release=4, min_samples=least, streak=streak,
                        strong=level, strong_streak=lengths)
    n, T, C = 30, 400, len(model.faults)
    rng = np.random.default_rng(7)
    arr = EpisodeArrays(cfg, model, 3, n)
    singles = [EpisodeState(cfg, model, 3) for _ in range(n)]
    lead = rng.integers(0, C, n)
    n_valid = np.zeros(n, np.int64)
    named = 0
    for t in range(T):
        reset = rng.random(n) < 0.01
        arr.clear(np.flatnonzero(reset))
        for i in np.flatnonzero(reset):
            singles[i].clear()
        n_valid = np.where(reset, 0, n_valid) + 1
        det = (rng.random(n) < 0.7) | (np.arange(n) < 5)
        post = rng.dirichlet(np.ones(C) * 0.3, n)
        post[np.arange(n), lead] += 2.0 * (rng.random(n) < 0.8)
        post /= post.sum(axis=1, keepdims=True)
        acc = rng.random(n) < 0.85
        proj = rng.normal(2.0, 1.0, (n, C))
        proj[rng.random((n, C)) < 0.05] = np.nan
        rows = arr.evidence_rows(det, n_valid)
        f, c, s, sd = arr.step(np.arange(n), det, n_valid, post, acc, proj[rows])
        for i in range(n):
            want = singles[i].step(bool(det[i]), int(n_valid[i]), post[i].copy(),
                                   bool(acc[i]), proj[i].copy())
            np.testing.assert_array_equal([f[i], c[i], s[i], sd[i]], want, err_msg=f"{t} {i}")
            named += int(want[0] in model.faults)
    assert named > 0 and arr.changes.sum() == sum(s.changes for s in singles) > n
    assert arr.episodes.tolist() == [s.episodes for s in singles]
    held = arr.slot >= 0  # ring buffers only for the turbines inside an episode
    assert held.any() and not np.any(held & ~arr.active)
    assert len(set(arr.slot[held].tolist())) == held.sum() <= arr._ev.shape[0] <= 2 * n


def test_ring_buffers_only_for_turbines_in_episodes(streams, direction):
    """A long window costs memory for the turbines inside an episode only."""
    model, cfg = direction
    x = fleet_inputs(streams, 50, seed=6, channels=model.channels)
    x["detected"][:, 2:] = False  # only turbines 0 and 1 (f1 and f2 runs) detect
    iso = BatchedIsolator(model, 50, replace(cfg, window=2000))
    run_batched(iso, x)
    ep = iso._episodes
    assert ep._ev.shape[0] <= 8 and ep._ev.shape[1] == 2000
    assert ep.active[:2].all() and not ep.active[2:].any()
