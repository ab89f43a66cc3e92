"""Training the default isolator on a small copy of the isolation suites (the fast variant):
it writes a loadable model whose choices come from validation runs, and refuses test runs."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from gt_fdi.dataset import TestScenarioError
from gt_fdi.isolate.direction import load_direction_model
from gt_fdi.isolate.symptoms import SymptomConfig, white_lag_correlation, white_share
from gt_fdi.paths import project_root
from gt_fdi.training.episode_grid import CLASS_WEIGHTS, MIN_NORM_QUANTILES, rank
from gt_fdi.training.isolator import (
    MARGIN_BUDGETS,
    SHARE_QUANTILE,
    corr_limits,
    long_fault_free,
    share_limits,
    train_isolator,
)

SUITES = project_root() / "scenarios" / "isolation"


def _copy(role: str, names: list[str], dst):
    dst.mkdir(parents=True, exist_ok=True)
    for n in names:
        shutil.copy(SUITES / role / f"{n}.toml", dst)
    return dst


def _short_hours(dst, name: str = "val_ff_random_a", samples: int = 3000):
    """One long fault-free validation run of the streak margin (``HOURS_SUITE``), cut short."""
    dst.mkdir(parents=True, exist_ok=True)
    text = (project_root() / "scenarios" / "validation" / f"{name}.toml").read_text()
    assert "duration = 54000" in text
    (dst / f"{name}.toml").write_text(text.replace("duration = 54000", f"duration = {samples}"))
    return dst


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    d = tmp_path_factory.mktemp("iso")
    tr = _copy("train", [f"iso_train_f{f}_{k}_{i:02d}" for f in range(1, 5)
                         for k, i in (("random", 3), ("steps", 6))], d / "train")
    va = _copy("validation", [f"iso_valid_f{f}_random_03" for f in range(1, 5)]
               + ["iso_valid_ff_random_03", "iso_valid_ff_steps_06"], d / "validation")
    # two streaks of the grid (off and one length) keep the fixture short; the grid's other
    # axes are the shipped ones
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("gt_fdi.training.episode_grid.STREAKS", (None, 10))
        mp.setattr("gt_fdi.training.episode_grid.CLASS_STREAKS", (5, 20))
        rec = train_isolator(d / "out", train_dir=tr, validation_dir=va, unknown_dir=None,
                             hours_dir=_short_hours(d / "hours"), per_class=200, mlp_epochs=3,
                             noise_gains=(0.25, 1.0))
    return d, rec


def test_small_training_writes_a_model_chosen_on_validation(small):
    d, rec = small
    model, meta = load_direction_model(d / "out" / "isolator.json")
    assert model.faults == (1, 2, 3, 4) and model.temperature > 0
    assert meta["extra"]["validation_scenarios"] == sorted(
        p.stem for p in (d / "validation").glob("*.toml"))
    c = rec["comparison"]
    assert model.class_weight in CLASS_WEIGHTS and model.class_model is not None
    assert c["default"] == ("hybrid" if model.class_weight > 0 else
                            "nearest_signature_direction")
    assert c["class_weight"] == model.class_weight and "episode rule" in c["reason"]
    assert c["more_accurate"] in ("nearest_signature_direction", "paper_mlp_25_15_2")
    best = max(c["nearest_signature_direction"]["validation_accuracy"],
               c["paper_mlp_25_15_2"]["validation_accuracy"])
    assert c[c["more_accurate"]]["validation_accuracy"] == best
    assert rec["reject"]["min_norm_quantile"] in MIN_NORM_QUANTILES
    assert np.isfinite(model.max_distance) and model.min_norm >= 0
    grid, ep = rec["episode"]["grid"], rec["episode"]
    per = ep["class_streaks"]
    # the best grid row of the chosen share: its one streak length (or, off, twice the
    # window's, which names nothing the window would not) is refined to one per class
    chosen = rec["episode"]["best_per_class_weight"][f"{model.class_weight:g}"]
    chosen = next(g for g in grid if all(g[k] == chosen[k] for k in (
        "window", "commit", "min_samples", "streak", "min_norm_quantile"))
        and g["class_weight"] == model.class_weight)
    assert chosen["min_norm"] == model.min_norm
    assert {k: chosen[k] for k in ("window", "commit", "min_samples")} == {
        k: ep["chosen"][k] for k in ("window", "commit", "min_samples")}
    assert per["start"] == [chosen["streak"] or 2 * chosen["window"]] * 4
    assert ep["chosen"]["streak"] == per["chosen"]
    # every share's best row was refined, and the chosen share's lengths rank first
    by = ep["class_streaks_by_weight"]
    assert set(by) == {f"{a:g}" for a in CLASS_WEIGHTS}
    assert by[f"{model.class_weight:g}"]["chosen"] == per["chosen"]
    assert all(rank(by[f"{model.class_weight:g}"]) <= rank(b) for b in by.values())
    assert set(per["chosen"]) <= {5, 20, per["start"][0]}
    # a class is given a shorter length only with twice the margin over the longest
    # streak validation runs built for it as the wrong class; any longer one may be tried
    for k, start, longest, allowed in zip(per["chosen"], per["start"],
                                          per["longest_wrong"], per["allowed"], strict=True):
        assert k in allowed and (k >= start or 2 * longest < k)
        assert {n for n in per["lengths"] if n > start} <= set(allowed)
    # the longest over all is the longest of the kinds of run it is recorded for
    by = per["longest_wrong_by"]
    assert set(by) <= {"validation", "stand_in", "alarms"} and "validation" in by
    assert per["longest_wrong"] == np.max(list(by.values()), axis=0).tolist()
    # the detector's false alarms at looser budgets on the validation fault-free runs and
    # the long one (its margin only)
    assert ep["margin_alarms"] == {"budgets": list(MARGIN_BUDGETS), "runs": 3,
                                   "long_runs": ["val_ff_random_a"],
                                   "samples": ep["margin_alarms"]["samples"]}
    assert ep["margin_alarms"]["samples"] > 3000
    tried = {tuple(t["streak"]): t for t in per["tried"]}
    # the per-class lengths rank no worse than the grid's one length, and the start (the
    # streak off: twice the window) ranks as the grid row it starts from
    assert rank(tried[tuple(per["chosen"])]) <= rank(tried[tuple(per["start"])])
    assert rank(tried[tuple(per["start"])]) == rank(chosen)
    chosen = tried[tuple(per["chosen"])]
    assert chosen["final_wrong"] == 0 and chosen["false_alarm_named"] == 0
    assert {g["class_weight"] for g in grid} == set(CLASS_WEIGHTS)
    assert {g["streak"] for g in grid} == {None, 10}  # the fixture's streaks, each scored
    # no share of the MLP beats the chosen one by the rule's first two keys
    for a, b in rec["episode"]["best_per_class_weight"].items():
        assert (b["final_wrong"] + b["false_alarm_named"] + b["stand_in_alarm_named"],
                b["detected_runs"] - b["final_right"]) >= (
            chosen["final_wrong"] + chosen["false_alarm_named"]
            + chosen["stand_in_alarm_named"], chosen["detected_runs"] - chosen["final_right"]), a
    assert model.noise_cov is not None and np.all(np.diag(model.noise_cov) > 0)
    assert len(model.size_gain) == 4 and np.all(model.size_gain > 0)
    assert model.size_units[1] == "K"
    # the variance-share limits: each halfway from its class's 0.999 share quantile to 1 (a
    # pure change of variance), or none (inf) where the class reaches 1
    sh = rec["reject"]["variance_share"]
    assert model.symptom_config.variance_share and sh["samples"] > 0
    for q, lim, got in zip(sh["quantile_own"], sh["limit"], model.share_limit, strict=True):
        want = np.inf if q >= 1.0 else 0.5 * (q + 1.0)
        assert got == pytest.approx(want) and (lim is None or lim == pytest.approx(want))
    # the lag-correlation limits, from the same samples: halfway from the 0.001 quantile to
    # white noise's level, or none (-inf) at or under it
    lc = rec["reject"]["lag_correlation"]
    white = white_lag_correlation(model.symptom_config)
    assert model.symptom_config.lag_correlation and lc["samples"] == sh["samples"]
    for q, lim, got in zip(lc["quantile_own"], lc["limit"], model.corr_limit, strict=True):
        want = -np.inf if q <= white else 0.5 * (q + white)
        assert got == pytest.approx(want) and (lim is None or lim == pytest.approx(want))


def test_share_limits_lie_halfway_to_a_pure_change_of_variance_or_are_none():
    cfg = SymptomConfig(variance_share=True)
    w0 = white_share(cfg)

    def rows(shares):
        # one leading channel: excess mean square 4 about normal, a share f of it about the
        # signed change (e = sqrt(1 + x) - 1, w = sqrt(w0 (1 + f x)) - 1); the rest at rest
        S = np.zeros((len(shares), 15))
        S[:, 10:] = np.sqrt(w0) - 1.0
        S[:, 5 + 1] = np.sqrt(1 + 4.0) - 1
        S[:, 10 + 1] = np.sqrt(w0 * (1 + 4.0 * np.asarray(shares))) - 1
        return S

    shares = {1: np.linspace(-0.2, 0.1, 50), 2: np.linspace(0.0, 0.6, 50),
              3: np.linspace(0.0, 0.2, 50), 4: np.linspace(0.98, 1.03, 50)}
    S = np.concatenate([rows(v) for v in shares.values()])
    y = np.repeat(list(shares), 50)
    got = share_limits(S, y, cfg, 5)
    want_q = [float(np.quantile(v, SHARE_QUANTILE)) for v in shares.values()]
    assert got["quantile_own"] == pytest.approx(want_q)
    assert got["limit"][:3] == pytest.approx([0.5 * (q + 1.0) for q in want_q[:3]])
    assert got["limit"][3] == np.inf and got["samples"] == 200
    with pytest.raises(ValueError, match="no validation sample of fault 4"):
        share_limits(S[:150], y[:150], cfg, 5)


def test_corr_limits_lie_halfway_to_white_noise_or_are_none():
    cfg = SymptomConfig(variance_share=True, lag_correlation=True)
    white = white_lag_correlation(cfg)

    def rows(corrs):
        # one leading channel (excess mean square 4 about normal, 2 about the signed change),
        # its lag-1 product a share r of the latter; the rest at rest
        S = np.zeros((len(corrs), 20))
        S[:, 5 + 1] = np.sqrt(1 + 4.0) - 1
        S[:, 10 + 1] = np.sqrt(2.0) - 1
        S[:, 15 + 1] = 2.0 * np.asarray(corrs)
        return S

    corrs = {1: np.linspace(-0.2, 0.1, 50), 2: np.linspace(-0.05, 0.3, 50),
             3: np.linspace(0.1, 0.4, 50), 4: np.linspace(0.5, 0.9, 50)}
    S = np.concatenate([rows(v) for v in corrs.values()])
    y = np.repeat(list(corrs), 50)
    got = corr_limits(S, y, cfg, 5)
    want_q = [float(np.quantile(v, 1.0 - SHARE_QUANTILE)) for v in corrs.values()]
    assert got["quantile_own"] == pytest.approx(want_q)
    assert want_q[0] <= white and want_q[1] <= white < want_q[2]
    assert got["limit"][:2] == [-np.inf, -np.inf]
    assert got["limit"][2:] == pytest.approx([0.5 * (q + white) for q in want_q[2:]])
    assert got["samples"] == 200
    with pytest.raises(ValueError, match="no validation sample of fault 4 for its "
                                         "lag-correlation limit"):
        corr_limits(S[:150], y[:150], cfg, 5)


def test_the_margins_long_runs_are_fault_free_validation_runs(tmp_path):
    """The streak margin's long runs: the ten fault-free validation runs of the detector's
    suite by default; a folder without that suite, or with a fault in it, is refused by
    name."""
    from gt_fdi.training.isolator import HOURS_SUITE, training_scenarios

    sc = training_scenarios()["hours"]
    assert len(sc) == 10 and all(s.suite == HOURS_SUITE and s.role == "validation"
                                 and not s.fault_labels and s.duration == 54000 for s in sc)
    with pytest.raises(FileNotFoundError, match=f"no validation runs of suite {HOURS_SUITE}"):
        long_fault_free(SUITES / "validation")
    d = _short_hours(tmp_path / "h")
    text = (d / "val_ff_random_a.toml").read_text()
    assert "[fault]\ntype = \"none\"" in text
    (d / "val_ff_broken.toml").write_text(
        text.replace('name = "val_ff_random_a"', 'name = "val_ff_broken"')
        .replace("[fault]\ntype = \"none\"", "[fault]\ntype = \"f1\""))
    with pytest.raises(ValueError, match="must be fault-free, these are not: val_ff_broken"):
        long_fault_free(d)


def test_training_refuses_a_test_role_run(small, tmp_path):
    d, _ = small
    tr = shutil.copytree(d / "train", tmp_path / "train")
    shutil.copy(SUITES / "test" / "iso_test_f1_random_03.toml", tr)
    with pytest.raises(TestScenarioError, match="iso_test_f1_random_03"):
        train_isolator(tmp_path / "out", train_dir=tr, validation_dir=d / "validation",
                       unknown_dir=None)


def test_batched_scoring_equals_the_episode_isolator_run_by_run():
    """The grid search scores settings with all runs stepped together, one recursion per
    window; every run's published classes equal isolate_episodes on that run alone."""
    from gt_fdi.isolate.episode import EpisodeConfig, isolate_episodes
    from gt_fdi.training.episode_grid import decide, published, record_runs
    from gt_fdi.training.isolator import gate_scheme, load_suite, prepare

    model, _ = load_direction_model(project_root() / "models" / "isolator.json")
    sc = [s for s in load_suite(SUITES / "validation2")
          if s.name.endswith(("f1_steps_01", "f4_random_08", "ff_table_04"))]
    runs = prepare(gate_scheme(project_root() / "models"), sc)
    assert len(runs) == 3 and all(r.detected.any() for r in runs[:2])
    for cfg in (EpisodeConfig(window=25, commit=0.8, min_samples=5),
                EpisodeConfig(window=100, commit=0.95),
                EpisodeConfig(window=100, commit=0.9, min_samples=40, streak=5),
                EpisodeConfig(window=100, commit=0.9, min_samples=40, streak=(3, 20, 8, 40)),
                EpisodeConfig(window=100, commit=0.9, streak=(10, 10, 8, 10), strong=0.99,
                              strong_streak=(3, 10, 2, 4))):
        got = published(model, runs, cfg)
        for r, f in zip(runs, got, strict=True):
            R, ready = r.isolator_input(model.channels)
            want = isolate_episodes(model, R, r.detected, ready, cfg).fault
            np.testing.assert_array_equal(f, want)
        assert any(np.isin(f, (1, 2, 3, 4)).any() for f in got)
    # the grid records one recursion per window and decides every min_samples and commit
    # from it: each setting equals its own recursion, and the settings do differ
    rec = record_runs(model, runs, EpisodeConfig(window=50))
    seen = set()
    for m, c, k, s in ((5, 0.8, None, None), (20, 0.9, None, None), (None, 0.95, None, None),
                       (None, 0.9, 3, None), (20, 0.8, 10, None),
                       (None, 0.9, (2, 30, 4, 30), None), (None, 0.9, (10, 30, 8, 30), 2),
                       (None, 0.8, None, (3, 2, 5, 5))):
        cfg = EpisodeConfig(window=50, commit=c, min_samples=m, streak=k,
                            strong=None if s is None else 0.995, strong_streak=s)
        got, _, _ = decide(rec, cfg, model.faults)
        for r, f in zip(runs, got, strict=True):
            R, ready = r.isolator_input(model.channels)
            np.testing.assert_array_equal(
                f, isolate_episodes(model, R, r.detected, ready, cfg).fault)
        seen.add(tuple(int(np.argmax(np.isin(f, (1, 2, 3, 4)))) for f in got))
    assert len(seen) > 1  # the settings name at different samples
    with pytest.raises(ValueError, match=r"window, release, warm-up \(50, 25, None\)"):
        decide(rec, EpisodeConfig(window=100), model.faults)


def _near_miss_by_hand(model, r, cfg) -> tuple[float, int]:
    """One episode recursion followed by hand over a prepared run: the highest window score
    and the longest streak of a class other than the sample's truth while no class is named
    (the score once the window holds min_samples)."""
    from gt_fdi.isolate.episode import EpisodeState
    from gt_fdi.isolate.online import batch_inputs

    faults = np.asarray(model.faults)
    R, ready = r.isolator_input(model.channels)
    _, det, valid, count = batch_inputs(R, r.detected, ready)
    ev = model.evaluate(r.symptoms)
    st = EpisodeState(cfg, model, cfg.warmup_samples(model.symptom_config))
    score, streak = 0.0, 0
    for k in range(len(det)):
        if not valid[k]:
            st.clear()
            continue
        if not det[k] and not st.active:
            continue
        st.step(bool(det[k]), int(count[k]), ev.posterior[k], bool(ev.accepted[k]),
                ev.projection[k])
        if st.named is not None:
            continue
        if len(st.evidence) >= cfg.commit_after:
            mean = st._sum / len(st.evidence)
            score = max(score, float(mean[faults != r.truth[k]].max()))
        if st.run and faults[st.run_class] != r.truth[k]:
            streak = max(streak, st.run)
    return score, streak


def test_near_miss_record_is_the_wrong_classes_best_before_a_name():
    """The grid's near-miss record equals a single episode recursion followed by hand: per
    run, the highest window score and the longest streak of a class other than the sample's
    truth while no class is named (a fault-free run: of any class)."""
    from gt_fdi.isolate.episode import EpisodeConfig
    from gt_fdi.training.episode_grid import published_and_top
    from gt_fdi.training.isolator import gate_scheme, load_suite, prepare

    model, _ = load_direction_model(project_root() / "models" / "isolator.json")
    sc = [s for s in load_suite(SUITES / "validation") if s.name.endswith(
        ("f1_random_08", "f3_steps_01", "f2_table_04", "ff_table_04"))]
    # abrupt f1 runs: their first samples lean to f3 and build wrong streaks
    sc += [s for s in load_suite(SUITES / "validation3") if "_f1_" in s.name][:5]
    runs = prepare(gate_scheme(project_root() / "models"), sc)
    # a streak too long to name, so that every wrong streak before the window's name counts
    cfg = EpisodeConfig(window=50, commit=0.8, min_samples=10, streak=1000)
    _, top, share = published_and_top(model, runs, cfg)
    for r, t, n in zip(runs, top, share, strict=True):
        score, streak = _near_miss_by_hand(model, r, cfg)
        # the record is the longest wrong streak as a share of its class's length (1000)
        assert t == pytest.approx(score, abs=1e-12) and n == pytest.approx(streak / 1000), \
            r.run.name
    assert top.max() > 0 and share.max() > 0  # wrong classes scored and built streaks


def test_budget_alarms_are_the_detector_at_a_looser_budget():
    """budget_alarms keeps the fault-free runs with the gating detector's decision at another
    budget: at the default budget that is the run's own detection, and a looser budget
    detects every sample a tighter one does, and more."""
    from gt_fdi.training.isolator import budget_alarms, gate_scheme, load_suite, prepare

    scheme = gate_scheme(project_root() / "models")
    sc = [s for s in load_suite(SUITES / "validation")
          if s.name.endswith(("ff_steps_01", "f1_steps_01"))]
    runs = prepare(scheme, sc)
    assert sorted(r.code for r in runs) == [0, 1]
    [own] = budget_alarms(scheme, runs, scheme.budget)  # the f1 run is left out
    free = next(r for r in runs if r.code == 0)
    np.testing.assert_array_equal(own.detected, free.detected)
    det = {b: budget_alarms(scheme, runs, b)[0].detected for b in (1.0, 10.0, 1000.0)}
    assert not (det[1.0] & ~det[10.0]).any() and not (det[10.0] & ~det[1000.0]).any()
    assert det[1000.0].sum() > det[1.0].sum()
    assert not (det[1000.0] & ~free.ready).any()


def test_longest_wrong_streaks_count_runs_of_a_class_where_it_is_not_the_truth():
    """Per class, the longest run of sure samples of that class on samples whose truth is
    another class: a run of the true class does not count, an unsure sample ends a run."""
    from gt_fdi.training.episode_grid import Recorded, longest_wrong_streaks

    T, C = 9, 4
    top = np.array([[1, 1, 1, 0, 0, 0, 0, 1, 1]])  # class indices
    top_p = np.array([[0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.5, 0.95]])
    truth = np.zeros((1, T), int)  # every sample's truth is class 0
    wrong = np.arange(C)[None, None, :] != truth[:, :, None]
    on = np.ones((1, T), bool)
    rec = Recorded([T], (50, 25, None), on, on, on, np.ones((1, T), np.int64),
                   np.ones((1, T), np.int64), np.zeros((1, T, C)), wrong, on, top, top_p)
    # class 1 (wrong): 3 in a row, then after class 0's run an unsure sample, then 1 more
    # class 0: 4 in a row, but it is the truth there
    assert longest_wrong_streaks(rec, 0.9).tolist() == [0, 3, 0, 0]


def test_the_strong_streak_keeps_the_margin_at_its_level_and_only_names_sooner():
    """choose_strong on a few validation runs: at every level the lengths allowed keep more
    than twice the longest wrong-class streak at that level (measured here independently),
    the chosen lengths are among them, and with the chosen strong streak no run is named
    later than without it."""
    from dataclasses import replace

    from gt_fdi.isolate.episode import EpisodeConfig
    from gt_fdi.training.episode_grid import (
        NEAR_MISS_STREAK,
        longest_wrong_streaks,
        published,
        record_runs,
    )
    from gt_fdi.training.isolator import gate_scheme, load_suite, prepare, stand_in_alarms
    from gt_fdi.training.strong_streak import choose_strong

    model, meta = load_direction_model(project_root() / "models" / "isolator.json")
    sc = [s for s in load_suite(SUITES / "validation2") if s.name.endswith(
        ("f1_steps_01", "f2_table_04", "f3_steps_06", "f4_random_08", "ff_table_04"))]
    sc += [s for s in load_suite(SUITES / "validation3") if "_f1_" in s.name][:3]
    scheme = gate_scheme(project_root() / "models")
    runs = prepare(scheme, sc)
    chance = stand_in_alarms(scheme, [r for r in runs if r.code == 0])
    chosen = meta["extra"]["episode"]["chosen"]
    cfg = EpisodeConfig(**{k: chosen[k] for k in ("window", "commit", "min_samples", "streak")})
    got = choose_strong(model, runs, chance, [], cfg, levels=(0.998, 0.99))
    start = list(cfg.streaks(len(model.faults)))
    ev = [model.evaluate(r.symptoms) for r in runs]
    rec = record_runs(model, runs, EpisodeConfig(window=cfg.window), ev)
    for level, per in got["levels"].items():
        longest = longest_wrong_streaks(rec, float(level))
        assert per["longest_wrong"] == longest.tolist()
        for c, allowed in enumerate(per["allowed"]):
            assert start[c] in allowed and per["chosen"][c] in allowed
            assert all(longest[c] < NEAR_MISS_STREAK * k for k in allowed if k != start[c])
            assert max(allowed) == start[c]  # a longer strong streak is never tried
    strong = got["chosen"]
    if strong["strong"] is None:  # every level kept the streak's lengths
        assert all(p["chosen"] == start for p in got["levels"].values())
        return
    on = published(model, runs, replace(cfg, **strong), ev)
    off = published(model, runs, cfg, ev)
    for a, b in zip(on, off, strict=True):
        first = [int(np.argmax(np.isin(x, (1, 2, 3, 4)))) if np.isin(x, (1, 2, 3, 4)).any()
                 else len(x) for x in (a, b)]
        assert first[0] <= first[1]
    assert any(not np.array_equal(a, b) for a, b in zip(on, off, strict=True))


def test_the_grid_accepts_what_the_model_would_accept_at_each_floor():
    """The grid re-derives acceptance at each evidence floor it tries from one evaluation:
    equal to a fresh evaluation at that floor, the sample checks included (runs on which the
    checks reject samples)."""
    from gt_fdi.training.episode_grid import _floored
    from gt_fdi.training.isolator import gate_scheme, load_suite, prepare

    model, _ = load_direction_model(project_root() / "models" / "isolator.json")
    sc = [s for s in load_suite(SUITES / "validation2") if s.name.endswith(
        ("f1_steps_01", "f2_table_04", "f4_random_08", "ff_table_04"))]
    runs = prepare(gate_scheme(project_root() / "models"), sc)
    first = [model.evaluate(r.symptoms) for r in runs]
    shipped = model.min_norm
    checked = 0
    try:
        for floor in (0.0, shipped, 2.0 * shipped):
            model.min_norm = floor
            for e, r in zip(_floored(model, first), runs, strict=True):
                fresh = model.evaluate(r.symptoms)
                np.testing.assert_array_equal(e.accepted, fresh.accepted)
                checked += int((model.accepts(fresh.norm, fresh.distance)
                                & ~fresh.accepted).sum())
    finally:
        model.min_norm = shipped
    assert checked > 0  # the checks rejected samples the floor and distance would accept


def test_a_pair_runs_wrong_classes_are_those_outside_its_pair():
    """Validation two-fault runs enter the streak margin: once the faults overlap (truth
    UNKNOWN) a streak of either of the run's f1-f4 is not a wrong-class streak, one of another
    class is; before inception every class is wrong. Training splits them from the library
    faults of the reject calibration."""
    from gt_fdi import NONE, UNKNOWN
    from gt_fdi.isolate.direction import most_probable
    from gt_fdi.isolate.episode import EpisodeConfig
    from gt_fdi.training.episode_grid import longest_wrong_streaks, record_runs, streak_lengths
    from gt_fdi.training.isolator import gate_scheme, prepare, training_scenarios

    sc = training_scenarios()
    assert len(sc["pairs"]) == 60 and all(len(s.faults) == 2 for s in sc["pairs"])
    assert all(len(s.faults) == 1 for s in sc["unknown"] + sc["left"])
    model, meta = load_direction_model(project_root() / "models" / "isolator.json")
    pick = [s for s in sc["pairs"] if s.name in ("valp_f1_f4_table_1",
                                                  "valp2_f1_qoc_bias_random_1")]
    runs = prepare(gate_scheme(project_root() / "models"), pick)
    assert sorted(r.presets for r in runs) == [(1,), (1, 4)]
    rec = record_runs(model, runs, EpisodeConfig(window=25))
    for i, r in enumerate(runs):
        n = len(r.truth)
        both = r.truth == UNKNOWN
        assert both.any() and (r.truth == NONE).any()
        for c, f in enumerate(model.faults):
            assert (rec.wrong[i, :n, c][both] == (f not in r.presets)).all()
            assert rec.wrong[i, :n, c][r.truth == NONE].all()
    # the margin's longest wrong-class streak, by hand: sure samples whose most probable
    # class is not the truth, and not one of the pair once the faults overlap
    commit = meta["extra"]["episode"]["chosen"]["commit"]
    want = np.zeros(4, int)
    for i, r in enumerate(runs):
        ev = model.evaluate(r.symptoms)
        top = most_probable(ev.posterior)
        p = np.take_along_axis(ev.posterior, top[:, None], axis=1)[:, 0]
        n = len(r.truth)
        runs_at = streak_lengths((rec.evidence[i, :n] & ev.accepted & (np.nan_to_num(p)
                                                                      >= commit))[None],
                                 top[None])[0]
        named = np.asarray(model.faults)[top]
        bad = np.where(r.truth == UNKNOWN, ~np.isin(named, r.presets), named != r.truth)
        for c in range(4):
            want[c] = max(want[c], int(np.where(bad & (top == c), runs_at, 0).max()))
    assert longest_wrong_streaks(rec, commit).tolist() == want.tolist()
    assert want.max() > 0  # a class outside a pair does build a streak in these runs


@pytest.mark.parametrize("gain", [0.0, -1.0, float("nan")])
def test_a_noise_gain_that_is_not_positive_is_refused_before_any_fit(gain):
    from gt_fdi.training.isolator import fit_isolator

    with pytest.raises(ValueError, match="noise_gain must be > 0"):
        fit_isolator(None, [], [], noise_gain=gain)


def test_training_keeps_the_noise_gain_whose_episode_choice_ranks_first(small):
    d, rec = small
    ng = rec["noise_gain"]
    tried = ng["tried"]
    assert [t["noise_gain"] for t in tried] == [1.0, 0.25]  # the larger first: a tie keeps it
    assert ng["chosen"] == min(tried, key=rank)["noise_gain"]
    kept = next(t for t in tried if t["noise_gain"] == ng["chosen"])
    # the model written is that fit: its gain, episode and share of the MLP
    model, meta = load_direction_model(d / "out" / "isolator.json")
    assert model.training["noise_gain"] == ng["chosen"]
    assert kept["episode"] == rec["episode"]["chosen"] == meta["extra"]["episode"]["chosen"]
    assert kept["class_weight"] == model.class_weight
    assert meta["extra"]["noise_gain"]["chosen"] == ng["chosen"]


def test_a_noise_gain_scan_with_no_gain_is_refused():
    from gt_fdi.training.isolator import choose_noise_gain

    with pytest.raises(ValueError, match="noise_gains must name at least one gain"):
        choose_noise_gain(None, {}, ())


def test_a_pair_run_published_as_a_class_outside_its_pair_counts_as_named_wrong():
    from types import SimpleNamespace

    from gt_fdi import NONE, UNKNOWN
    from gt_fdi.training.episode_grid import pairs_named_wrong

    # f1 alone, then f1 with a library fault (truth UNKNOWN, f1 still among its presets)
    truth = np.array([NONE, NONE, 1, 1, UNKNOWN, UNKNOWN])
    run = SimpleNamespace(truth=truth, presets=(1,))
    U = UNKNOWN
    right = np.array([NONE, NONE, U, 1, 1, 1])  # f1 named, kept through the overlap
    outside = np.array([NONE, NONE, U, U, 3, 3])  # f3: neither of its faults
    early = np.array([NONE, 2, U, 1, 1, 1])  # f2 named before the fault
    assert pairs_named_wrong([run], [right], (1, 2, 3, 4)) == 0
    assert pairs_named_wrong([run] * 3, [right, outside, early], (1, 2, 3, 4)) == 2
    # once its one fault is there, naming the other f1-f4 is wrong before the overlap
    assert pairs_named_wrong([run], [np.array([NONE, NONE, 4, 4, 1, 1])], (1, 2, 3, 4)) == 1


@pytest.mark.parametrize("bad,why", [("0", "must be > 0, got 0"), ("nan", "must be > 0"),
                                     ("half", "must be a number, got 'half'")])
def test_train_refuses_a_noise_gain_that_is_not_a_positive_number(bad, why, capsys):
    from gt_fdi.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["train", "--isolator-only", "--noise-gains", "1", bad])
    assert "a noise gain " + why in capsys.readouterr().err


def test_train_parses_the_noise_gains_given_and_defaults_to_none():
    from gt_fdi.cli import build_parser

    args = build_parser().parse_args(["train", "--isolator-only", "--noise-gains", "0.5", "1"])
    assert args.noise_gains == [0.5, 1.0]
    assert build_parser().parse_args(["train", "--isolator-only"]).noise_gains is None
