"""scenarios/isolation/: roles apart, the whole range of sizes, ramps, inceptions and profile
kinds in every role, the files what the generator writes; docs/isolation.md's figure blocks are
what bench/bench_isolation.py renders from models/isolator.json and its JSON."""

from __future__ import annotations

import re
import sys

import pytest

from gt_fdi import UNKNOWN
from gt_fdi.paths import project_root
from gt_fdi.scenario import load_scenario

ROOT = project_root()
SUITES = ROOT / "scenarios" / "isolation"
sys.path.insert(0, str(ROOT / "scenarios"))
sys.path.insert(0, str(ROOT / "bench"))
import bench_isolation  # noqa: E402
import generate_isolation_suites as gen  # noqa: E402
import noise_faults  # noqa: E402
import symptom_filters  # noqa: E402


def trained_at(gain: float | None) -> dict:
    """What training chose at one noise gain (``extra.noise_gain.tried`` of
    models/isolator.json; a refit that records none was fitted at 1): a refit bench's row at
    that gain must match it."""
    import json

    from gt_fdi.training.isolator import FIXED_NOISE_GAIN

    meta = json.loads((ROOT / "models" / "isolator.json").read_text())
    g = FIXED_NOISE_GAIN if gain is None else gain
    return next(t for t in meta["extra"]["noise_gain"]["tried"] if t["noise_gain"] == g)


def _load(folder: str) -> list:
    return [load_scenario(p) for p in sorted((SUITES / folder).glob("*.toml"))]


@pytest.mark.parametrize("folder", ["train", "validation", "test", "validation2",
                                    "validation3", "test2"])
def test_each_role_spans_the_space(folder):
    sc = _load(folder)
    role = gen.ROLE_OF.get(folder, folder)
    assert sc and all(s.role == role and s.suite == f"isolation-{folder}" for s in sc)
    faulty = [s for s in sc if s.fault.code]
    for f in (1, 2, 3, 4):
        mine = [s for s in faulty if s.fault.code == f]
        sizes = [s.fault.size for s in mine]
        ramps = [s.fault.ramp for s in mine]
        incs = [s.fault.inception for s in mine]
        assert min(sizes) == pytest.approx(0.3) and max(sizes) == pytest.approx(2.0)
        assert min(ramps) == 0 and max(ramps) == (0 if folder in gen.ABRUPT else 1500)
        assert min(incs) == 200 and max(incs) == 1500
        assert {s.profile.kind for s in mine} == set(gen.KINDS)
        hold = gen.ABRUPT_HOLD if folder in gen.ABRUPT else gen.HOLD
        assert all(s.duration == s.fault.inception + s.fault.ramp + hold for s in mine)
    if role != "train":
        assert len(sc) - len(faulty) == (0 if folder in gen.ABRUPT else 2 * len(gen.KINDS))


def test_training_reads_both_validation_suites_and_no_test_suite():
    from gt_fdi.training.isolator import VALIDATION_DIRS

    assert {ROOT / d for d in VALIDATION_DIRS} == {SUITES / f for f in gen.ROLES
                                                    if gen.ROLE_OF.get(f, f) == "validation"}


def test_isolation_seeds_are_used_by_no_other_scenario():
    mine = [load_scenario(p).seed for p in sorted(SUITES.rglob("*.toml"))]
    assert len(set(mine)) == len(mine)
    others = {load_scenario(p).seed for p in sorted((ROOT / "scenarios").rglob("*.toml"))
              if SUITES not in p.parents}
    assert not others & set(mine)


def test_files_are_what_the_generator_writes(tmp_path, monkeypatch):
    monkeypatch.setattr(gen, "HERE", tmp_path)
    gen.main()
    for role in gen.ROLES:
        made = sorted(p.name for p in (tmp_path / role).glob("*.toml"))
        assert made == sorted(p.name for p in (SUITES / role).glob("*.toml"))
        for name in made:
            assert (tmp_path / role / name).read_text() == (SUITES / role / name).read_text()


@pytest.mark.parametrize("name", sorted(bench_isolation.RENDER))
def test_doc_blocks_match_their_sources(name):
    assert bench_isolation.block(name) == bench_isolation.RENDER[name]()


def test_shipped_symptom_filters_are_the_pair_validation_put_first():
    import json

    from gt_fdi.isolate.direction import load_direction_model

    res = json.loads(symptom_filters.RESULT.read_text())
    top = symptom_filters.best(res["rows"])
    shipped = load_direction_model(ROOT / "models" / "isolator.json")[0].symptom_config
    assert symptom_filters.setting(top) == res["shipped"] == symptom_filters.setting(shipped)
    # the shipped pair's refit chose what the shipped isolator chose at its noise gain
    assert top["episode"] == trained_at(top.get("noise_gain"))["episode"]
    assert sorted(tuple(symptom_filters.setting(r)) for r in res["rows"]) == sorted(
        symptom_filters.CANDIDATES)
    # the prose: the energy about the signed change ranks below, its worse-suite accuracy lower
    top_rank = symptom_filters.rank(top)
    for r in res["rows"]:
        if symptom_filters.setting(r)[2] == "signed":
            assert symptom_filters.rank(r) > top_rank
            assert r["worst_suite_accuracy"] < top["worst_suite_accuracy"]
            # "about as well per sample; names later": longer wrong f2 streaks of the
            # looser budgets' alarms, and no f2 streak where the shipped setting has one
            assert abs(r["direction_sample_accuracy"] - top["direction_sample_accuracy"]) < 0.002
            assert (r["longest_wrong_streak"]["alarms"]["2"]
                    > 2 * top["longest_wrong_streak"]["alarms"]["2"])
            assert (r["longest_wrong_streak"]["validation"]["2"]
                    > top["longest_wrong_streak"]["validation"]["2"])
            assert r["episode"]["streak"][1] >= 2 * r["episode"]["window"]
            assert top["episode"]["streak"][1] < top["episode"]["window"]
    # "the pairs separate the four faults about equally" per sample
    acc = [r["direction_sample_accuracy"] for r in res["rows"]]
    assert max(acc) - min(acc) < 0.005
    # "with the six channels and the three validation suites the faster signed change put
    # first here is the shipped one"
    assert symptom_filters.setting(top)[0] < 2.0


def test_doc_prose_on_the_confidence_holds_for_the_bench_figures():
    import json

    rel = json.loads(bench_isolation.RESULT.read_text())["default"]["confidence_reliability"]
    # "in the single-fault runs every name is right at every confidence"
    assert all(b["right"] == b["of"] for b in rel["known"]) and rel["known"][0]["of"] > 0
    # the unknown faults' names "come at every confidence, most of them at the top"
    named = [b["of"] for b in rel["unknown"]]
    assert min(named) > 0 and named[-1] > sum(named) / 2


def test_doc_prose_on_the_unknown_faults_holds_for_the_bench_figures():
    import json

    per = bench_isolation._unknown_by_fault(json.loads(bench_isolation.RESULT.read_text())[
        "default"])
    meets = {name for name, (unknown, detected, _, _) in per.items() if unknown >= 0.9 * detected}
    # "of the seven held-out test library faults the three sensor drifts and the ff noise meet
    # the goal ... the two leaks and the toc noise do not"
    assert meets == {"pccb_drift", "pocc_drift", "qoc_drift", "ff_noise"}
    assert set(per) - meets == {"bleed_leak", "turbine_leak", "toc_noise"}
    # "with the lag-correlation check every detected sample of its eight runs is published
    # UNKNOWN (with the check off, every run ends on f4 ...)"
    res = json.loads(bench_isolation.RESULT.read_text())
    ff = {k: {r["run"]: r for r in res[k]["unknown"]["per_run"] if r["faults"] == ["ff_noise"]}
          for k in ("default", "lag_check_off")}
    assert len(ff["default"]) == 8 and len(ff["lag_check_off"]) == 8
    assert all(r["unknown"] == r["detected"] > 0 and r["end"] == UNKNOWN
               for r in ff["default"].values())
    assert all(r["end"] == 4 for r in ff["lag_check_off"].values())
    # "at 4 times the meter's sigma in the first test suite and 3 to 8 times in the second"
    from gt_fdi.plant.parameters import PlantParameters

    sig = PlantParameters().sig_ff
    times = {n.split("_")[0]: set() for n in ff["default"]}
    for n in ff["default"]:
        times[n.split("_")[0]].add(round(_fault(n).size / sig, 6))
    assert times["test"] == {4.0} and min(times["test2"]) == 3.0 and max(times["test2"]) == 8.0
    # "... meet the goal of UNKNOWN on nearly all their detected samples and never end on a
    # fault name; the two leaks and the toc noise do not"
    ends = {}
    for r in res["default"]["unknown"]["per_run"]:
        ends.setdefault(r["faults"][0], []).append(r["end"])
    assert {f for f in meets if all(e == UNKNOWN for e in ends[f])} == meets
    assert all(any(e != UNKNOWN for e in ends[f]) for f in set(per) - meets)
    assert all(len(v) == 8 for v in ends.values()) and len(ends) == 7
    # "on the test runs the check costs f4 nothing"
    assert res["default"]["accuracy"]["f4"] == res["lag_check_off"]["accuracy"]["f4"]


def _held_out(run: str):
    """A held-out run's scenario (scenarios/unknown/)."""
    return load_scenario(ROOT / "scenarios" / "unknown" / f"{run}.toml")


def _fault(run: str):
    """The first fault of a held-out run."""
    return _held_out(run).faults[0]


def test_doc_prose_on_the_toc_noise_holds_for_the_bench_figures():
    import json

    res = json.loads(bench_isolation.RESULT.read_text())
    runs = {k: {r["run"]: r for r in res[k]["unknown"]["per_run"] if "toc_noise" in r["run"]}
            for k in ("default", "streak_off", "share_check_off")}
    ramp = {n: _fault(n).ramp for n in runs["default"]}
    # "each held-out case runs eight times"; "with the streak off every detected sample of
    # the eight toc noise runs is UNKNOWN"
    assert all(len(v) == 8 for v in runs.values())
    assert all(r["unknown"] == r["detected"] and r["end"] == UNKNOWN
               for r in runs["streak_off"].values())
    # "six stay UNKNOWN and two end on f2: the first suite's run where the noise ramps in over
    # 1000 samples (an f2 streak forms after 45 detected samples) and the second suite's
    # where it ramps in over 1500 ... a run ramping in over 1200 samples stays UNKNOWN"
    f2 = {n for n, r in runs["default"].items() if r["end"] == 2}
    assert {(n.split("_")[0], ramp[n]) for n in f2} == {("test", 1000), ("test2", 1500)}
    assert all(r["unknown"] == r["detected"] and r["end"] == UNKNOWN
               for n, r in runs["default"].items() if n not in f2)
    [first] = [n for n in f2 if n.startswith("test_")]
    assert runs["default"][first]["unknown"] == 45
    assert any(ramp[n] == 1200 for n in runs["default"] if n not in f2)
    # "with the check off ... more of the runs end on f2"
    off = {n for n, r in runs["share_check_off"].items() if r["end"] == 2}
    assert off > f2


def test_doc_prose_on_the_two_faults_holds_for_the_bench_figures():
    """"Two faults from the same sample (f2 with f3, f1 with f4) end UNKNOWN or on one of the
    pair in every run" (docs/isolation.md, the goals' reading), and the validation pairs of
    "Two faults at once (validation runs)"."""
    import json

    import two_faults

    res = json.loads(bench_isolation.RESULT.read_text())
    codes = {"compressor_contamination": 1, "thermocouple_drift": 2,
             "turbine_seal_damage": 3, "fuel_actuator_friction": 4}

    def third(rows):
        return [r for r in rows if r["end"] != UNKNOWN
                and r["end"] not in {codes.get(f) for f in r["faults"]}]

    assert third(res["default"]["pairs"]) == [] and len(res["default"]["pairs"]) == 24
    assert third(res["streak_off"]["pairs"]) == []
    v = json.loads(two_faults.RESULT.read_text())
    chosen = json.loads((ROOT / "models" / "isolator.json").read_text())["extra"]["episode"]
    assert v["episode"] == chosen["chosen"]  # the figures are the shipped isolator's
    # "every run ends UNKNOWN or on one of its pair, and none is first named another class"
    assert sum(p["runs"] for p in v["by_pair"].values()) == 60
    assert all(p["detected"] == p["runs"] == p["ending_unknown_or_pair"]
               and p["first_another_class"] == 0 for p in v["by_pair"].values())
    # "the one streak for a class outside a pair is f3's, in a run of f1 with a later
    # torque-meter bias, before the bias: right after the detection of an f1 at 0.75 times
    # nominal ramping over 1500 samples"
    f3 = 2
    assert [k > 0 for k in v["longest_outside"]] == [False, False, True, False]
    w = v["longest_outside_run"][f3]
    s = _held_out(w["run"])
    assert s.fault_labels == ("compressor_contamination", "qoc_bias")
    f1, bias = s.faults
    assert (f1.size, f1.ramp) == (0.75, 1500) and w["first_detected"] < w["ends_at"]
    assert w["ends_at"] < bias.inception and w["ends_at"] - w["first_detected"] < 10
    # "more than twice the longest f3 streak of the other runs training sets the lengths on
    # (3), so f3 keeps the grid's length ... at that length no pair run is published as a
    # class outside its pair, so f3 is not lengthened either"
    per = chosen["class_streaks"]
    by = per["longest_wrong_by"]
    others = max(x[f3] for k, x in by.items() if k != "pairs")
    assert others == 3 and by["pairs"][f3] == v["longest_outside"][f3] > 2 * others
    assert chosen["chosen"]["streak"][f3] == per["start"][f3]
    got = next(g for g in per["tried"] if g["streak"] == per["chosen"])
    assert got["pairs_named_wrong"] == 0 and per["pair_runs"] == 60
    # "the first suite's runs build no streak outside a pair at all; the second suite ...
    # builds this one"
    first = [r for r in v["runs"] if r["run"].startswith("valp_")]
    assert len(first) == 30 and all(max(r["longest_outside"]) == 0 for r in first)
    assert w["run"].startswith("valp2_")


def test_doc_prose_numbers_are_the_code_constants():
    from gt_fdi import SAMPLE_TIME
    from gt_fdi.isolate.episode import EpisodeConfig

    text = " ".join((ROOT / "docs" / "isolation.md").read_text().split())
    n = {r: k * len(gen.KINDS) for r, (_, k) in gen.ROLES.items()}
    assert f"`train/` ({n['train']} runs per fault)" in text
    assert f"`validation/` ({n['validation']} per fault and {2 * len(gen.KINDS)} fault-free)" \
        in text and n["test"] == n["validation"]
    assert f"sizes evenly spread over {gen.SIZE[0]:g}–{gen.SIZE[1]:g}× nominal" in text
    assert f"ramps over {gen.RAMP[0]}–{gen.RAMP[1]} samples" in text
    assert f"inceptions over {gen.INCEPTION[0]}–{gen.INCEPTION[1]}" in text
    rel = EpisodeConfig().release
    assert f"({rel} by default, {rel * SAMPLE_TIME:g} s)" in text
    from gt_fdi.training.isolator import GATE_DETECTOR, MIN_FALSE_ALARM_SAMPLES
    assert GATE_DETECTOR == "sequential" and "calibrated sequential detector" in text
    assert f"fewer than {MIN_FALSE_ALARM_SAMPLES} detected fault-free samples" in text


def test_doc_prose_on_the_variance_share_is_the_code_and_the_model():
    import json

    from gt_fdi.isolate.symptoms import SymptomConfig, white_lag_correlation, white_share
    from gt_fdi.training.isolator import ISOLATOR_SYMPTOMS, SHARE_QUANTILE

    text = " ".join((ROOT / "docs" / "isolation.md").read_text().split())
    assert ISOLATOR_SYMPTOMS == SymptomConfig(tau_signed=1.5, variance_share=True,
                                              lag_correlation=True)
    assert f"`w0 = 2(1 − a)²/(2 − a)` = {white_share(ISOLATOR_SYMPTOMS):.3f}" in text
    assert f"between the {SHARE_QUANTILE:g} quantile of the shares of its own" in text
    sh = json.loads((ROOT / "models" / "isolator.json").read_text())["extra"]["reject"][
        "variance_share"]
    # "a class whose quantile reaches 1 has none (f4, ... and f3, at least a tenth of a percent
    # of whose own samples read above 1)"; f1 and f2 have a limit
    q, lim = sh["quantile_own"], sh["limit"]
    assert q[2] >= 1 and q[3] >= 1 and lim[2] is None and lim[3] is None
    assert q[0] < 1 and q[1] < 1 and 1 - SHARE_QUANTILE == pytest.approx(0.001)
    # the lag correlation: "about `−a/2` = −0.026 for white noise"; "halfway between the 0.001
    # quantile of the lag correlations of its own samples ... and the white level; a class
    # whose quantile is no higher than the white level has none (f1–f3 ...)"
    white = white_lag_correlation(ISOLATOR_SYMPTOMS)
    assert f"`−a/2` = {white:.3f}".replace("-", "−") in text
    assert "halfway between the 0.001 quantile of the lag correlations of its own" in text
    lc = json.loads((ROOT / "models" / "isolator.json").read_text())["extra"]["reject"][
        "lag_correlation"]
    q, lim = lc["quantile_own"], lc["limit"]
    assert all(x <= white for x in q[:3]) and lim[:3] == [None] * 3
    assert q[3] > white and lim[3] == pytest.approx(0.5 * (q[3] + white))


def test_doc_prose_on_where_the_accuracy_goes_holds_for_the_bound_figures():
    import json

    res = json.loads((ROOT / "bench" / "results" / "isolation_bound.json").read_text())
    lost = {int(f): v["not_right"] for f, v in res["faults"].items()}
    cols = [k for k in lost[1] if k != "after_first_name"]
    for f, v in lost.items():
        total = sum(v[k] for k in cols)
        # the categories account for every sample the shipped isolator loses (its accuracy
        # is stored to 4 decimals)
        n = res["faults"][str(f)]["samples"]
        assert total == pytest.approx((1 - res["faults"][str(f)]["shipped"]) * n,
                                      abs=5e-5 * n + 0.5)
        # "no sample is named wrong and none is lost after a run's first name"
        assert v["named_wrong"] == 0 and v["after_first_name"] == 0
        share = {k: v[k] / total for k in cols}
        rank = sorted(share, key=share.get, reverse=True)
        if f == 4:  # "for f4 most of it is evidence still under the floor"
            assert share["under_floor"] > 0.5
        else:  # "for f1, f2 and f3 the largest part is the rule's own wait"
            assert rank[0] == "right_at_commit"
        if f == 1:  # "then for f1 accepted evidence with the posterior spread"
            assert (share["other_class_on_top"] + share["right_under_commit"]
                    > max(share[k] for k in rank[1:] if k not in ("other_class_on_top",
                                                                   "right_under_commit")))
        if f == 2:  # "for f2 evidence whose direction is unlike every class"
            assert rank[1] == "far"
        if f == 3:  # "for f3 evidence under the floor"
            assert rank[1] == "under_floor"
        # "both oracles meet the goal for every fault"
        g = res["faults"][str(f)]
        assert g["bound"]["floor"] >= g["goal"] and g["bound_accepted_right"] >= g["goal"]

    # "each class's length keeps a margin ...; ... so f3 keeps the grid's length like the
    # other classes"
    lengths = list(res["streak"].values())
    chosen = json.loads((ROOT / "models" / "isolator.json").read_text())["extra"]["episode"]
    assert lengths == chosen["chosen"]["streak"] == chosen["class_streaks"]["start"]
    # "the isolator keeps every one UNKNOWN, at every budget" and they "build no f2 streak"
    assert all(b["named"] == 0 and b["longest_streak"]["2"] == 0
               for b in res["budgets"].values())


def test_isolation_doc_states_the_near_miss_margin():
    from gt_fdi.training.episode_grid import NEAR_MISS_MARGIN

    text = (ROOT / "docs" / "isolation.md").read_text()
    assert f"`NEAR_MISS_MARGIN` ({NEAR_MISS_MARGIN:g}, `gt_fdi.training.episode_grid`)" in text


def test_noise_fault_runs_are_validation_only_and_unused_elsewhere():
    import re

    from gt_fdi.plant.parameters import PlantParameters, derive

    runs = noise_faults.noise_runs()
    assert {s.role for s in runs} == {"validation"} and len(runs) == 3 * len(
        noise_faults.CHANNELS)
    assert "toc" not in noise_faults.CHANNELS  # the test suite's held-out noise
    used = {int(m) for p in (ROOT / "scenarios").rglob("*.toml")
            for m in re.findall(r"^seed = (\d+)", p.read_text(), re.M)}
    assert not used & {s.seed for s in runs}
    sig = derive(PlantParameters())[0]
    for s in runs:
        (f,) = s.faults
        assert f.kind == "noise" and f.size == pytest.approx(3.0 * sig[f"sig_{f.channel}"])


def test_doc_prose_on_added_noise_holds_for_the_bench_figures():
    import hashlib
    import json

    import numpy as np

    from gt_fdi.isolate.direction import load_direction_model

    res = json.loads(noise_faults.RESULT.read_text())
    path = ROOT / "models" / "isolator.json"
    # the figures are the shipped isolator's (re-run the bench after a retrain)
    assert res["isolator_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    ch = res["channels"]
    # "rejected on every detected sample" (qoc, pocc, pccb); "av ... not detected in any run"
    for c in ("qoc", "pocc", "pccb"):  # "... far beyond the largest accepted distance"
        assert ch[c]["unknown_samples"] == ch[c]["detected_samples"] > 0
        assert ch[c]["runs_ending_named"] == []
        assert ch[c]["median_distance"] > 2 * res["max_distance"]
    assert ch["av"]["runs_detected"] == 0
    # "named f4 ... without the sample checks, and every run then ends on f4"; "its median
    # distance is just under the largest accepted"; "with it every detected ff noise sample is
    # UNKNOWN and no run ends on a name, since the check rejects every sample the model would
    # otherwise accept"
    ff = ch["ff"]
    off = ff["checks_off"]
    assert off["named"] == [4] and len(off["runs_ending_named"]) == ff["runs"]
    assert off["unknown_share"] < 0.1
    assert ff["unknown_samples"] == ff["detected_samples"] > 0 and ff["runs_ending_named"] == []
    lag = ff["lag_check"]
    assert lag["rejected"] == lag["most_probable"]["4"] > 0
    assert set(lag["most_probable"]) <= {"3", "4"} and res["corr_limit"][2] is None
    assert lag["most_probable"].get("3", 0) < 0.1 * lag["accepted_without_distance"]
    assert 0.9 * res["max_distance"] < ff["median_distance"] < 1.1 * res["max_distance"]
    # "the area is well under 0.5" / "does not separate them" / "does, fully on these runs:
    # friction's deviation wanders slowly, the meter's noise is white"
    a = ff["against"]["4"]
    assert a["energy_about_signed_change"] < 0.3
    assert 0.4 < a["first_difference_energy"] < 0.6
    assert a["lag1_autocorrelation"] in (0.0, 1.0)
    noise, friction = a["medians"]["lag1_autocorrelation"]
    assert abs(noise) < 0.2 and friction > 0.5
    # "the variance share of each detected noise reads about 1"; "rejects the noise samples
    # the model would otherwise accept as f1 or f2 ...: nearly all of the qoc noise's, which
    # lean to f2, and most of the pccb noise's, which lean to f1. The pocc noise samples lean
    # to f3 and the ff noise to f4, classes without a share limit"
    assert res["share_limit"][2] is None and res["share_limit"][3] is None
    for c in ("ff", "qoc", "pocc", "pccb"):
        sc = ch[c]["share_check"]
        assert abs(sc["median"] - 1.0) < 0.05
        lean = max(sc["most_probable"], key=sc["most_probable"].get)
        assert lean == {"ff": "4", "qoc": "2", "pocc": "3", "pccb": "1"}[c]
    for c in ("ff", "qoc", "pocc", "pccb"):
        sc = ch[c]["share_check"]
        lean = sc["most_probable"]
        assert sc["rejected"] == lean.get("1", 0) + lean.get("2", 0), c
    q, b = ch["qoc"]["share_check"], ch["pccb"]["share_check"]
    assert q["rejected"] > 0.95 * q["accepted_without_distance"]  # "nearly all"
    assert 0.5 < b["rejected"] / b["accepted_without_distance"] < 0.95  # "most"
    assert ch["pocc"]["share_check"]["rejected"] == 0
    assert ch["ff"]["share_check"]["rejected"] == 0  # f4 has no share limit
    # "the f4 direction's ff energy component is near 1, its signed ff component near 0"
    model = load_direction_model(path)[0]
    f4 = np.asarray(model.mean)[model.index(4)]
    n = model.channels  # signed changes, then energies; ff is channel 4
    assert abs(f4[4]) < 0.05 and f4[n + 4] > 0.9


def test_doc_prose_on_the_parity_channel_holds_for_the_bench_figures():
    import json

    from parity_channel import RESULT

    six, five = json.loads(RESULT.read_text())["variants"].values()
    # "both fits end every detected validation run right, with no near miss and no
    # false-alarm sample named ... it puts the six channels first"
    for v in (six, five):
        assert v["final_right"] == v["detected_runs"] and v["final_wrong"] == 0
        assert v["near_misses"] == 0 and v["stand_in_alarm_named"] == 0
    assert six["worst_suite_accuracy"] > five["worst_suite_accuracy"]
    # "f1, f2 and f3 gain several points, and f4 moves by under a fifth of a point"
    gain = [six["accuracy"][f]["percent"] - five["accuracy"][f]["percent"]
            for f in six["accuracy"]]
    assert min(gain[:3]) > 2.0 and abs(gain[3]) < 0.2
    # "without the parity channel the detector's false alarms at looser budgets build long
    # f2 streaks ..., with it none, so f2 can be named by a streak shorter than the window;
    # without it the validation runs also build long wrong streaks for f3, and every class
    # but f4 goes without a streak of its own. Both fits have the onset Gaussians"
    assert five["longest_wrong_streak"]["alarms"][1] > 20
    assert six["longest_wrong_streak"]["alarms"][1] == 0
    assert six["episode"]["streak"][1] < six["episode"]["window"]
    assert five["longest_wrong_streak"]["validation"][2] > 10
    from gt_fdi.training.episode_grid import off_length

    off = off_length(five["episode"]["window"])
    assert five["episode"]["streak"][:3] == [off] * 3 and five["episode"]["streak"][3] < off
    assert six["episode"] == json.loads((ROOT / "models" / "isolator.json").read_text())[
        "extra"]["episode"]["chosen"]  # the six-channel fit is the shipped isolator


def test_doc_prose_on_abrupt_faults_holds_for_the_bench_figures():
    import json

    import abrupt_faults

    res = json.loads(abrupt_faults.RESULT.read_text())
    # "no run is first named a class that is not one of its faults"
    assert set(res["by_kind"]) == {"f1", "f3", "f1_f4"}
    for v in res["by_kind"].values():
        assert v["runs"] == v["detected"] == 9 and v["named_another_class"] == 0
    assert res["episode"] == json.loads((ROOT / "models" / "isolator.json").read_text())[
        "extra"]["episode"]["chosen"]  # the figures are the shipped isolator's


def test_doc_prose_on_the_onset_gaussians_holds_for_the_bench_figures():
    import json

    from onset_components import RESULT

    from gt_fdi.training.episode_grid import off_length
    from gt_fdi.training.isolator import ONSET_SAMPLES

    text = " ".join((ROOT / "docs" / "isolation.md").read_text().split())
    assert f"`ONSET_SAMPLES` ({ONSET_SAMPLES}) detected samples" in text
    v = json.loads(RESULT.read_text())["variants"]
    before, both, *onsets, gradual = v.values()
    (shipped,) = (x for k, x in v.items() if k.endswith("(shipped)"))
    assert gradual["onset_gradual"] and not any(x["onset_gradual"] for x in onsets)
    # the figures are the shipped design's at the bench's noise gain: training's fit at that
    # gain chose the same (re-run the bench after a retrain)
    assert shipped["onset_samples"] == ONSET_SAMPLES == 50
    assert shipped["episode"] == trained_at(shipped.get("noise_gain"))["episode"]
    # "every fit ends every detected validation run right, with no near miss and no
    # false-alarm sample named ... it puts the onset Gaussians of 50 samples first"
    for x in v.values():
        assert x["final_right"] == x["detected_runs"] and x["final_wrong"] == 0
        assert x["near_misses"] == 0 and x["stand_in_alarm_named"] == 0
    worst = [x["worst_suite_accuracy"] for x in v.values()]
    assert max(worst) == shipped["worst_suite_accuracy"] and worst.count(max(worst)) == 1
    # "the three onset lengths lie within 0.2 points of each other there"
    assert {x["onset_samples"] for x in onsets} == {50, 100, 200}
    ow = [x["worst_suite_accuracy"] for x in onsets]
    assert max(ow) - min(ow) < 0.002
    # "the abrupt training runs alone add little; with the onset Gaussians f3 gains most ...,
    # and f1 gains too"
    assert abs(both["worst_suite_accuracy"] - before["worst_suite_accuracy"]) < 0.005
    gain = [shipped["accuracy"][f]["percent"] - before["accuracy"][f]["percent"]
            for f in shipped["accuracy"]]
    assert max(gain) == gain[2] and gain[0] > 0
    # "a validation f3 run ... leans to f1 for up to 21 samples in a row ... so f1 keeps a
    # streak of 10 where it had 3"
    assert shipped["longest_wrong_streak"]["validation"][0] == 21
    assert (shipped["episode"]["streak"][0], before["episode"]["streak"][0]) == (10, 3)
    # "no validation or test run is" named f1 while f3 is its fault
    res = json.loads(bench_isolation.RESULT.read_text())
    assert res["default"]["accuracy"]["f3"]["named_wrong"] == 0
    # "the distance limit costs f2 215 samples, every one before its run's first name"
    import isolation_losses

    losses = json.loads(isolation_losses.RESULT.read_text())["roles"]["validation"]["faults"]
    far = losses["2"]["by"]["far"]
    assert f"costs f2 {far} samples, every one before" in text
    assert losses["2"]["after_first_name"] == 0
    # the ramped onsets: "a validation run builds an f2 streak of 27 ..., and the detector's
    # false alarms at looser budgets (...) one of 23. So training leaves the f1 and f2 streaks
    # off ..., and f1, f2 and f3 lose accuracy; only f4 gains, and by less than f1, f2 and f3
    # lose"
    assert gradual["onset_samples"] == ONSET_SAMPLES
    long = gradual["longest_wrong_streak"]
    assert f"builds an f2 streak of {long['validation'][1]} while f2 is the wrong" in text
    assert f"the 12 h) one of {long['alarms'][1]}. So training" in text
    off = off_length(gradual["episode"]["window"])
    assert gradual["episode"]["streak"][:2] == [off, off]
    d = [gradual["accuracy"][f]["percent"] - shipped["accuracy"][f]["percent"]
         for f in shipped["accuracy"]]
    assert max(d[:3]) < 0 < d[3] < min(-x for x in d[:3])


def test_doc_prose_on_the_episode_levers_holds_for_the_bench_figures():
    import json

    from episode_levers import RESULT

    from gt_fdi.training.episode_grid import NEAR_MISS_STREAK

    res = json.loads(RESULT.read_text())
    lv = res["levers"]
    ship = lv["shipped"]
    # the figures are the shipped isolator's (re-run the bench after a retrain)
    chosen = json.loads((ROOT / "models" / "isolator.json").read_text())["extra"]["episode"]
    assert ship["streak"] == chosen["chosen"]["streak"]
    assert ship["longest_wrong_streak"] == [
        max(v) for v in zip(*chosen["class_streaks"]["longest_wrong_by"].values())]
    assert ship["near_misses"] == 0 and ship["final_right"] == ship["detected_runs"]
    named = ("false_alarm_named", "stand_in_alarm_named", "budget_alarm_named")
    # "a streak of 5 for every class would reach the accuracy goals ... for f1, f3 and f4,
    # and f2 within a few hundredths of a point, naming no false-alarm sample, but three runs
    # become near misses"
    five = lv["streak 5 for every class"]
    assert list(lv)[1] == "streak 5 for every class"  # "the second row"
    # the classifier node's streak:=5 is that setting: the shipped one with 5 for every class
    from dataclasses import replace

    from gt_fdi.fleet.isolator_model import direction_settings
    from gt_fdi.isolate.direction import load_direction_model
    from gt_fdi.isolate.episode import EpisodeConfig

    model, meta = load_direction_model(ROOT / "models" / "isolator.json")
    _, cfg = direction_settings(model, meta, "default", streak=5)
    assert cfg.streaks(4).tolist() == five["streak"] == [5] * 4
    assert cfg == replace(EpisodeConfig(**chosen["chosen"]), streak=5)
    a = five["accuracy"]
    assert a["f1"] >= 0.99 and a["f3"] >= 0.99 and a["f4"] >= 0.97 and 0.9895 <= a["f2"] < 0.99
    assert all(five[k] == 0 for k in named) and five["near_misses"] == 3
    # "an f3 run of validation2/ builds an f1 streak of 21 ... 7 in validation/ and 1 in
    # validation3/"
    by = res["longest_wrong_streak_by_suite"]
    assert [by[f"isolation-{s}"][0] for s in ("validation2", "validation", "validation3")] == [
        21, 7, 1]
    # "a streak of 3 ends runs on a wrong class and names the detector's false alarms"
    three = lv["streak 3 for every class"]
    assert three["final_wrong"] > 0 and three["false_alarm_named"] > 0
    # "a streak held through rejected samples gains little (a fraction of a point at most),
    # and a validation library fault (a compressor efficiency loss) then builds an f2 streak
    # of half its length"
    f2 = 1
    for name in ("streak held through 1 rejected sample", "streak held through 2 rejected samples"):
        v = lv[name]
        assert all(0 <= v["accuracy"][f] - ship["accuracy"][f] < 0.01 for f in v["accuracy"])
        assert v["near_miss_runs"] == ["val_compressor_efficiency_loss_random"]
        assert v["longest_wrong_streak"][f2] >= NEAR_MISS_STREAK * v["streak"][f2]
    # "a streak counted from before detection gains under 0.2 points for f1, f3 and f4 and
    # about a hundredth of a point for f2 ... f3's longest wrong-class streak rises from 7 to
    # 9, and an f1 run becomes a near miss"
    lead = lv["streak counted from before detection"]
    gain = {f: lead["accuracy"][f] - ship["accuracy"][f] for f in ship["accuracy"]}
    assert all(0 < gain[f] < 0.002 for f in ("f1", "f3", "f4")) and 0 <= gain["f2"] <= 0.0001
    assert all(lead[k] == 0 for k in named) and lead["final_wrong"] == 0
    f3 = 2
    assert (ship["longest_wrong_streak"][f3], lead["longest_wrong_streak"][f3]) == (7, 9)
    assert lead["near_misses"] == 1 and all("_f1_" in r for r in lead["near_miss_runs"])
    # "a lower floor for f4 alone names the detector's own false alarms on the validation runs
    # at once, and many more at looser budgets ... (140 of their 161 samples lean to f4)"
    floors = [v for k, v in lv.items() if k.startswith("f4 floor")]
    assert len(floors) == 2 and all(v["false_alarm_named"] > 0 for v in floors)
    assert 0 < floors[0]["budget_alarm_named"] < floors[1]["budget_alarm_named"]
    bound = json.loads((ROOT / "bench" / "results" / "isolation_bound.json").read_text())
    det = bound["detector_false_alarm"]
    assert det["samples"] == ship["false_alarm_samples"]  # the same false alarms
    text = " ".join((ROOT / "docs" / "isolation.md").read_text().split())
    assert f"{det['lean']['4']} of their {det['samples']} samples lean to f4" in text
    # "weak evidence accepted at any distance gains f2 and f4 about half a point, but the
    # chance alarms and the detector's false alarms at looser budgets are then named, and
    # runs end on a wrong class"
    (weak,) = [v for k, v in lv.items() if k.endswith("accepted at any distance")]
    for f in ("f2", "f4"):
        assert 0.003 <= weak["accuracy"][f] - ship["accuracy"][f] <= 0.007
    assert weak["stand_in_alarm_named"] > 0 and weak["budget_alarm_named"] > 0
    assert weak["final_wrong"] > 0
    # "most of the four faults' samples that the distance limit rejects are weak, and few of
    # the library faults' are"
    w = weak["far_rejected_weak"]
    assert w["faults"]["weak"] > 0.5 * w["faults"]["rejected"]
    assert w["library"]["weak"] < 0.1 * w["library"]["rejected"]
    # "each of the detector's false alarms is a burst that peaks in its first samples and
    # decays. Yet the bursts stay at 1 σ or more for up to 29 samples in a row, and at every
    # level at most two of the twelve f4 runs ... hold e_ff for more than twice the false
    # alarms' longest stretch"; "holds the fuel-path energy at about 1 σ"
    fr = res["friction"]
    assert fr["f4_under_floor_median"] == 1.0
    for x in fr["detector_false_alarms"]:
        assert x["peak_at"] <= 6 and x["last"] < x["first"] / 2
    assert fr["looser_budgets_reaching_1"]["latest_peak_at"] <= 6
    assert max(fr["levels"]["1"]["validation"], fr["levels"]["1"]["alarms"]) == 29
    for v in fr["levels"].values():
        longest = max(v["validation"], v["alarms"])
        assert len(v["f4_under_floor_longest"]) == 12
        assert sum(k > 2 * longest for k in v["f4_under_floor_longest"]) <= 2
    # "at the energy filter's time constant (5 s, 62 samples) that takes longer than f4's goal
    # lets a run wait for its name (a median of 38 samples, the bound's block)"
    sym = json.loads((ROOT / "models" / "isolator.json").read_text())["symptoms"]
    tau = sym["tau_energy"] / sym["sample_time"]
    assert (sym["tau_energy"], int(tau)) == (5.0, 62)
    assert bound["faults"]["4"]["unknown_allowed_median"] == 38 < tau


def test_episode_levers_held_streak_pauses_on_rejected_samples_only():
    import numpy as np
    from episode_levers import held_streak_lengths

    from gt_fdi.training.episode_grid import streak_lengths

    sure = np.array([[1, 1, 0, 1, 1, 0, 0, 1, 0, 1]], bool)
    pause = np.array([[0, 0, 1, 0, 0, 1, 1, 0, 0, 0]], bool)  # rejected samples
    top = np.zeros((1, 10), np.int64)
    # with no gap allowed it is the shipped rule
    assert (held_streak_lengths(sure, pause, top, 0) == streak_lengths(sure, top)).all()
    # one rejected sample keeps the count, two in a row end it, so does an unsure sample
    assert held_streak_lengths(sure, pause, top, 1).tolist() == [
        [1, 2, 0, 3, 4, 0, 0, 1, 0, 1]]
    assert held_streak_lengths(sure, pause, top, 2)[0, 7] == 5
    # a sure sample of another class starts its own count
    top[0, 3] = 1
    assert held_streak_lengths(sure, pause, top, 1)[0, :5].tolist() == [1, 2, 0, 1, 1]


def test_episode_levers_lead_in_streak_counts_undetected_samples_and_names_on_detected():
    import numpy as np
    from episode_levers import lead_streak_lengths

    sure = np.array([[1, 1, 1, 1, 0, 1, 1]], bool)
    detected = np.array([[0, 0, 1, 1, 1, 0, 1]], bool)
    top = np.zeros((1, 7), np.int64)
    # three sure samples before detection count: the first detected one reads 3, and the
    # count is read (can name) on detected samples only
    assert lead_streak_lengths(sure, top, detected).tolist() == [[0, 0, 3, 4, 0, 0, 2]]
    top[0, 1] = 1  # another class's sure sample starts its own count
    assert lead_streak_lengths(sure, top, detected)[0, 2] == 1


def test_doc_prose_on_the_streak_5_column_holds_for_the_bench_figures():
    import json

    res = json.loads(bench_isolation.RESULT.read_text())
    d, five = res["default"], res["streak_5"]
    assert "(\"streak_5\", \"default, streak:=5 (not chosen)\")" in (
        ROOT / "bench" / "bench_isolation.py").read_text()
    assert [k for k, _ in bench_isolation.COLUMNS].index("streak_5") == 4  # "the fifth"
    # "it names f2, f3 and f4 sooner, but it ends f1 runs on a wrong class and names samples
    # of the detector's false alarms at looser budgets"
    for f in ("f2", "f3", "f4"):
        assert five["accuracy"][f]["percent"] > d["accuracy"][f]["percent"]
    assert five["final_class"]["f1"]["right"] < five["final_class"]["f1"]["of"]
    assert five["accuracy"]["f1"]["named_wrong"] > 0
    assert d["final_class"]["f1"]["right"] == d["final_class"]["f1"]["of"]
    assert any(v["named"] > 0 for v in five["budget_false_alarm"].values())
    assert all(v["named"] == 0 for v in d["budget_false_alarm"].values())


def test_doc_prose_on_the_strong_streak_holds_for_the_bench_figures():
    """docs/isolation.md, "What the waits protect" and the goals' sixth column: the strong
    streak choose_strong sets on validation ends no validation run wrong and names no false
    alarm there, rests on no wrong-class streak of f4 at its level, keeps f3's margin over
    the two-fault runs' lean; on test it ends no run wrong, gains under a point and meets no
    accuracy goal; the shipped isolator carries none."""
    import json

    import episode_levers

    lev = json.loads(episode_levers.RESULT.read_text())
    st = lev["strong_streak"]
    assert st["chosen"]["strong"] is not None
    level = f"{st['chosen']['strong']:g}"
    longest, lengths = st["levels"][level]["longest_wrong"], st["chosen"]["strong_streak"]
    streak = lev["levers"]["shipped"]["streak"]
    f3, f4 = 2, 3
    assert longest[f4] == 0 and lengths[f4] < streak[f4]  # f4: no lean at that level
    # "with those runs f3's strong length keeps its margin over a lean of 3"
    assert longest[f3] == 3 and 2 * longest[f3] < lengths[f3] < streak[f3]
    [row] = [v for k, v in lev["levers"].items() if k.startswith("strong streak at")]
    assert row["final_wrong"] == 0 and row["final_right"] == row["detected_runs"]
    assert row["false_alarm_named"] + row["stand_in_alarm_named"] + row["budget_alarm_named"] == 0
    assert row["near_misses"] == 0
    res = json.loads(bench_isolation.RESULT.read_text())
    d, strong = res["default"], res["strong"]
    assert [k for k, _ in bench_isolation.COLUMNS].index("strong") == 5  # "the sixth"
    # "it now ends no run on a wrong class and names no false alarm, but it gains under a
    # point (f1, f3 and f4) and meets no accuracy goal"
    assert strong["final_wrong_runs"] == [] == d["final_wrong_runs"]
    assert all(v["right"] == v["of"] for v in strong["final_class"].values())
    assert all(v["named_wrong"] == 0 for v in strong["accuracy"].values())
    for f in ("f1", "f3", "f4"):
        gain = strong["accuracy"][f]["percent"] - d["accuracy"][f]["percent"]
        assert 0 < gain < 1.0
    assert all(strong["accuracy"][f]["percent"] < 99 for f in ("f1", "f2", "f3"))
    assert strong["accuracy"]["f4"]["percent"] < 97
    assert strong["false_alarm"]["named"] == strong["stand_in_false_alarm"]["named"] == 0
    assert all(v["named"] == 0 for v in strong["budget_false_alarm"].values())
    meta = json.loads((ROOT / "models" / "isolator.json").read_text())
    assert meta["extra"]["episode"]["chosen"].get("strong") is None  # not shipped


def test_doc_prose_on_the_isolation_losses_holds_for_the_bench_figures():
    import json

    import isolation_losses

    res = json.loads(isolation_losses.RESULT.read_text())
    val, test = (res["roles"][r]["faults"] for r in ("validation", "test"))
    goals = json.loads(bench_isolation.RESULT.read_text())["default"]["accuracy"]
    for role in (val, test):
        for x in role.values():
            assert x["not_right"] == sum(x["by"].values())
            assert x["after_first_name"] == 0  # "no sample is lost after a run's first name"
    # the test role scores the same samples as the goals table
    for f, x in test.items():
        g = goals[f"f{f}"]
        assert (x["samples"], x["samples"] - x["not_right"]) == (g["of"], g["right"])
    assert res["roles"]["test"]["folders"] == list(bench_isolation.TEST_DIRS)
    assert all(x["runs"] == 30 for role in (val, test) for x in role.values())
    # "its interval over the runs spans from 0.7 points (f2) to 3.7 (f4) ... Each fault's
    # validation interval overlaps its test interval. The test intervals of f1, f2 and f3
    # lie wholly under their goal; f4's reaches over it."
    span = {f: x["shipped_interval"][1] - x["shipped_interval"][0] for f, x in test.items()}
    assert min(span, key=span.get) == "2" and round(100 * span["2"], 1) == 0.7
    assert max(span, key=span.get) == "4" and round(100 * span["4"], 1) == 3.7
    for f, x in test.items():
        (a, b), (c, d) = x["shipped_interval"], val[f]["shipped_interval"]
        assert a <= x["shipped"] <= b and c <= val[f]["shipped"] <= d
        assert a <= d and c <= b
        assert (b < x["goal"]) == (f in ("1", "2", "3"))
    # "it meets every goal in both roles"
    for role in (val, test):
        assert all(x["bound_accepted_right"] >= x["goal"] for x in role.values())

    def share(x: dict, what: str) -> float:
        return x["by"][what] / x["not_right"]

    # "the rule's wait on sure evidence ... a smaller share of every fault's loss than on the
    # validation runs, and evidence unlike every class a larger share of f1's, f2's and f3's"
    for f, x in test.items():
        assert share(x, "right_at_commit") < share(val[f], "right_at_commit")
    for f in ("1", "2", "3"):
        assert share(test[f], "far") > share(val[f], "far")
    # f1: "the largest part of its loss is early evidence ... unlike every class ..., and the
    # two runs that lose the most, at a third to a half of nominal size, lose mostly that
    # way; on the validation runs f1 loses little that way"
    by = test["1"]["by"]
    assert max(by, key=by.get) == "far" and share(val["1"], "far") < 0.05
    for t in test["1"]["top_runs"]:
        assert t["mostly"] == "far" and re.search(r"x0\.(3|4\d*),", t["description"])
    # f4: "loses most under the floor in both roles. In each role the two runs that lose the
    # most are friction at a third of its nominal size, the worst of them on a constant load"
    for role in (val, test):
        x = role["4"]
        assert share(x, "under_floor") > 0.5
        assert all("f4 x0.3," in t["description"] and t["mostly"] == "under_floor"
                   for t in x["top_runs"])
        assert "constant profile" in x["top_runs"][0]["description"]


def test_isolation_losses_interval_resamples_whole_runs():
    import isolation_losses
    import numpy as np

    rng = np.random.default_rng(0)
    assert isolation_losses.run_interval([100] * 10, [2] * 10, rng) == [0.98, 0.98]
    # one run holding all the loss: the interval reaches 1 (draws without it) and well
    # under the pooled accuracy of 0.95
    lo, hi = isolation_losses.run_interval([100] * 10, [0] * 9 + [50], rng)
    assert hi == 1.0 and lo < 0.9


def test_benches_score_the_episode_settings_the_classifier_node_runs():
    from gt_fdi.fleet.isolator_model import direction_settings
    from gt_fdi.paths import models_dir
    from gt_fdi.training.isolator import shipped_isolator

    _, model, meta, episode = shipped_isolator(models_dir())
    assert direction_settings(model, meta, "default")[1] == episode
    assert episode.streak == tuple(meta["extra"]["episode"]["chosen"]["streak"])


def test_doc_prose_on_the_noise_widening_holds_for_the_bench_figures():
    import json

    import numpy as np
    from noise_widening import GAINS, RESULT

    from gt_fdi.paths import models_dir
    from gt_fdi.training.isolator import NOISE_GAIN_SCAN, NOISE_GAINS, trained_noise_gain

    v = json.loads(RESULT.read_text())["variants"]
    none, *scaled = v.values()
    assert none["noise_gain"] is None and [x["noise_gain"] for x in scaled] == list(GAINS)
    (shipped,) = (x for k, x in v.items() if k.endswith("(shipped)"))
    assert shipped["noise_gain"] == trained_noise_gain(models_dir()) == 1.0
    assert NOISE_GAINS == (1.0,)  # "training's default fits that gain alone"
    # the figures are the shipped isolator's (re-run the bench after a retrain)
    assert shipped["episode"] == json.loads((ROOT / "models" / "isolator.json").read_text())[
        "extra"]["episode"]["chosen"]
    # "every refit ends every detected validation run right, with no near miss and no
    # chance-alarm sample named, so the worst suite's accuracy decides"
    for x in v.values():
        assert x["final_right"] == x["detected_runs"] and x["final_wrong"] == 0
        assert x["near_misses"] == 0 and x["stand_in_alarm_named"] == 0
    # "among the gains of the scan ... it puts a quarter first; a smaller and a larger gain
    # both lose"
    scan = [x for x in scaled if x["noise_gain"] in NOISE_GAIN_SCAN]
    assert len(scan) == len(NOISE_GAIN_SCAN) and min(NOISE_GAIN_SCAN) == 1 / 16
    worst = [x["worst_suite_accuracy"] for x in scan]
    q = scan[int(np.argmax(worst))]
    assert q["noise_gain"] == 0.25 and worst.count(max(worst)) == 1
    assert min(NOISE_GAIN_SCAN) < 0.25 < max(NOISE_GAIN_SCAN)
    # "at a quarter the grid's one length is 5; the per-class step gives f2 3 (the longest
    # wrong-class streak any of these runs builds for it is 1), keeps f4 at 5 (the
    # detector's false alarms at looser budgets on the 12 h build an f4 streak of 4) and
    # lengthens f3 to 8, past the f3 streak of 5 a validation two-fault run builds"
    import fault_free_hours

    longest = np.max(list(q["longest_wrong_streak"].values()), axis=0)
    assert q["grid_streak"] == 5 and longest[1] == 1 and longest[3] == 4
    assert q["longest_wrong_streak"]["alarms"] == [0, 0, 0, 4]
    hours = json.loads(fault_free_hours.RESULT.read_text())["isolators"]
    w, wo = hours["0.25 with the 12 h"], hours["0.25 without the 12 h"]
    assert w["longest_wrong_by"]["alarms"][3] == 4 > wo["longest_wrong_by"]["alarms"][3]
    assert q["episode"]["streak"][1] == 3 and q["episode"]["streak"][3] == 5
    assert q["episode"]["streak"][2] == 8 and q["longest_wrong_streak"]["pairs"][2] == 5
    assert q["pairs_named_wrong"] == 0
    # "on these runs f4 then reaches its goal level, f1 falls short by less than a hundredth
    # of a point, and f2 and f3 by about 0.3 points"
    acc = [a["percent"] for a in q["accuracy"].values()]
    assert acc[3] >= 97 and 0 < 99 - acc[0] < 0.01
    assert all(0.25 < 99 - a < 0.35 for a in acc[1:3])
    # "more widening loses, and so does none at all"
    for x in [none] + [x for x in scaled if x["noise_gain"] > 1]:
        assert x["worst_suite_accuracy"] < shipped["worst_suite_accuracy"]
    # on the isolation suites' runs "no false alarm at looser budgets built a wrong-class
    # streak longer than 1" (that fit's margin, without the 12 h); "the false alarms' lean to
    # f2 ... shows in the validation runs' false alarms only at a sixteenth, whose false
    # alarms at looser budgets build an f2 streak of 11 ...; at no gain do the chance alarms
    # build one"
    assert max(wo["longest_wrong_by"]["alarms"]) == 1
    f2 = {x["noise_gain"]: x["longest_wrong_streak"]["alarms"][1] for x in v.values()}
    assert f2.pop(1 / 16) == 11 and max(f2.values()) == 0
    assert all(x["longest_wrong_streak"]["stand_in"][1] == 0 for x in v.values())
    # "the quarter's waits are shorter than gain 1's throughout (streaks of 5, 3, 8 and 5
    # against 10 for every class, and a name after 20 detected samples rather than the full
    # window of 25)"
    assert q["episode"]["streak"] == [5, 3, 8, 5] and shipped["episode"]["streak"] == [10] * 4
    assert q["episode"]["window"] == shipped["episode"]["window"] == 25
    assert q["episode"]["min_samples"] == 20 and shipped["episode"]["min_samples"] is None
    # scored once on the test runs: the JSON is of the quarter "as it was fitted before the
    # 12 h joined the margin (f4's length 3 ...)", the refit without them of the 12 h's bench
    ship_t = json.loads(bench_isolation.RESULT.read_text())
    q_t = json.loads(bench_isolation.GAIN_RESULT.read_text())
    assert q_t["episode"] == wo["episode"] and ship_t["episode"] == shipped["episode"]
    assert q_t["episode"]["streak"] == q["episode"]["streak"][:3] + [3]
    a, b = ship_t["default"], q_t["default"]
    # "the quarter gains f1, f3 and f4 less than half a point each and reaches no goal that
    # gain 1 misses"
    for f, goal in (("f1", 99), ("f2", 99), ("f3", 99), ("f4", 97)):
        d = b["accuracy"][f]["percent"] - a["accuracy"][f]["percent"]
        assert d < 0.5 and (f == "f2" or d > 0)
        assert not (b["accuracy"][f]["percent"] >= goal > a["accuracy"][f]["percent"])
    # "the detector's false alarms at looser budgets ... are named (the rows of 100 and 1000
    # per day), and one of the eight held-out ff noise runs ends on a fault name, where gain
    # 1 names none of those samples and ends none of those runs"
    for budget in ("100", "1000"):
        assert a["budget_false_alarm"][budget]["named"] == 0
        assert b["budget_false_alarm"][budget]["named"] > 0
    ff = [[r for r in x["unknown"]["per_run"] if r["faults"] == ["ff_noise"]] for x in (a, b)]
    assert [len(r) for r in ff] == [8, 8]
    assert [sum(r["end"] in (1, 2, 3, 4) for r in runs) for runs in ff] == [0, 1]
    assert sum(r["detected"] - r["unknown"] for r in ff[0]) == 0
    assert a["false_alarm"]["named"] == b["false_alarm"]["named"] == 0


def test_doc_prose_on_the_noise_gain_and_the_pairs_holds_for_the_model_record():
    import json

    from gt_fdi.training.isolator import NOISE_GAINS

    text = " ".join((ROOT / "docs" / "isolation.md").read_text().split())
    x = json.loads((ROOT / "models" / "isolator.json").read_text())["extra"]
    ng = x["noise_gain"]
    # "the default, `NOISE_GAINS`, is the whole of `N` alone (gain 1)"
    assert [t["noise_gain"] for t in ng["tried"]] == list(NOISE_GAINS) == [1.0]
    assert ng["chosen"] == 1.0 and "`NOISE_GAINS`, is the whole of `N` alone (gain 1)" in text
    kept = ng["tried"][0]
    assert kept["episode"] == x["episode"]["chosen"]
    # the pairs count in the per-class step: the shipped lengths name no pair run outside
    # its pair
    per = x["episode"]["class_streaks"]
    assert per["pair_runs"] == 60
    chosen = next(g for g in per["tried"] if g["streak"] == per["chosen"])
    assert chosen["pairs_named_wrong"] == 0 == kept["pairs_named_wrong"]
    # "a class may also take any longer length of `CLASS_STREAKS`"
    assert all(max(a) == max(per["lengths"]) for a in per["allowed"])


def test_doc_prose_on_the_twelve_hours_holds_for_the_bench_figures():
    import json

    import fault_free_hours
    import noise_widening

    from gt_fdi.training.episode_grid import rank
    from gt_fdi.training.isolator import long_fault_free

    res = json.loads(fault_free_hours.RESULT.read_text())
    assert (res["runs"], res["samples"], res["hours"]) == (10, 540000, 12.0)
    ship, w, wo = (res["isolators"][k] for k in ("shipped", "0.25 with the 12 h",
                                                 "0.25 without the 12 h"))
    meta = json.loads((ROOT / "models" / "isolator.json").read_text())["extra"]["episode"]
    # the figures are the shipped isolator's, trained with the 12 h in its margin
    assert ship["episode"] == meta["chosen"] and ship["margin_long_runs"] == 10
    assert meta["margin_alarms"]["long_runs"] == [s.name for s in long_fault_free()]
    # "the isolation validation suites hold 20 fault-free runs, about 2 h of operation"
    ma = meta["margin_alarms"]
    assert ma["runs"] == 30 and 1.5 < (ma["samples"] - res["samples"]) * 0.08 / 3600 < 2.5
    budgets = [k for k in ship["kinds"] if k.startswith("detector at")]
    # "the refit at a quarter names one of the detector's false alarms at 100 per day and at
    # the looser budgets, in val_ff_table_b, as f4: 671 samples at 100 per day"
    for k, v in wo["kinds"].items():
        looser = k in ("detector at 100 per day", "detector at 300 per day",
                       "detector at 1000 per day")
        assert (v["named"] > 0) == looser and v["stretches_named"] == int(looser)
        assert v["runs_named"] == ([["val_ff_table_b", [4]]] if looser else [])
    assert wo["kinds"]["detector at 100 per day"]["named"] == 671
    # "that false alarm builds an f4 streak of 4, and the refit's f4 length was 3, allowed
    # because no false alarm of the isolation suites builds one longer than 1"
    assert wo["kinds"]["detector at 100 per day"]["longest_streak"]["4"] == 4
    assert wo["episode"]["streak"][3] == 3 and wo["margin_long_runs"] == 0
    assert max(v[3] for v in wo["longest_wrong_by"].values()) == 1
    # "the shipped isolator names none of them: its f4 length is 10"; "the 12 h are named
    # nowhere" at a quarter with them in the margin
    for v in (ship, w):
        assert all(x["named"] == 0 and not x["runs_named"] for x in v["kinds"].values())
    assert ship["episode"]["streak"][3] == 10
    # "its margin's longest f4 streak was 4 already (from the isolation suites' runs)"
    before = json.loads((ROOT / "bench" / "results" / "parity_channel.json").read_text())
    assert before["variants"]["six channels (shipped)"]["longest_wrong_streak"]["alarms"][3] == 4
    assert ship["longest_wrong_by"]["alarms"][3] == 4
    # "at a quarter f4 keeps the grid's length of 5 ... the worst validation suite drops from
    # 98.09 to 98.02 %, still above gain 1's 97.73 %: the quarter still ranks first"
    q = json.loads(noise_widening.RESULT.read_text())["variants"]["noise x0.25"]
    assert q["grid_streak"] == 5 and w["episode"]["streak"][3] == 5
    assert [f"{100 * v['validation']['worst_suite_accuracy']:.2f}" for v in (wo, w, ship)] == [
        "98.09", "98.02", "97.73"]
    assert rank(w["validation"]) < rank(ship["validation"])
    # the noise-widening rows "are fitted with them": its quarter is this bench's refit with
    # the 12 h, whose f4 length is 5 where the one without them has 3
    assert q["episode"] == w["episode"] and q["worst_suite_accuracy"] == w["validation"][
        "worst_suite_accuracy"]
    assert wo["episode"]["streak"] == q["episode"]["streak"][:3] + [3]
    # "on the 12 h no false alarm builds an f2 or an f3 streak at all"
    for v in (w, wo):
        assert all(x["longest_streak"]["2"] == x["longest_streak"]["3"] == 0
                   for x in v["kinds"].values())
    assert budgets == [f"detector at {b:g} per day" for b in fault_free_hours.BUDGETS]
