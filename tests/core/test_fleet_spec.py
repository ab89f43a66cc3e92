"""Fleet files: listed and generated turbines, determinism, errors naming the field."""

from __future__ import annotations

import pytest

from gt_fdi import NONE
from gt_fdi.fleet.spec import FleetError, fleet_from_dict, load_fleet
from gt_fdi.paths import project_root
from gt_fdi.scenario import load_scenario


def _gen(**site) -> dict:
    return {"name": "x", "seed": 3, "sites": [{"name": "s", "turbines": 8, **site}]}


def test_demo_fleet_lists_and_generates() -> None:
    f = load_fleet("fleets/demo.toml")
    assert [s.name for s in f.sites] == ["north", "south"]
    north = f.site("north")
    assert north.ids == ("demo_f1", "north-ff")
    assert north.turbines[0].scenario == load_scenario(project_root() / "scenarios/demo_f1.toml")
    south = f.site("south")
    assert south.ids == ("south-0", "south-1", "south-2", "south-3")
    faulty = [t for t in south.turbines if t.scenario.fault.code != NONE]
    assert len(faulty) == 2  # fraction 0.5 of 4
    for t in faulty:
        assert 0.8 <= t.scenario.fault.size <= 1.5
        assert 250 <= t.scenario.fault.inception <= 600
        assert 0 <= t.scenario.fault.ramp <= 500
    assert len({t.scenario.seed for t in f.turbines}) == len(f.turbines)


def test_thousand_turbine_fleet() -> None:
    f = load_fleet("fleets/fleet_1000.toml")
    assert [len(s.turbines) for s in f.sites] == [250, 250, 250, 250]
    assert len({t.id for t in f.turbines}) == 1000
    assert sum(t.scenario.fault.code != NONE for t in f.turbines) == 100


def test_generation_is_deterministic_in_the_seed() -> None:
    spec = _gen(profile="mixed", faults={"fraction": 0.5})
    a, b = fleet_from_dict(spec), fleet_from_dict(spec)
    assert a == b
    c = fleet_from_dict({**spec, "seed": 4})
    assert [t.scenario.seed for t in c.turbines] != [t.scenario.seed for t in a.turbines]
    kinds = {t.scenario.profile.kind for t in a.turbines}
    assert kinds <= {"random", "ramps", "constant"} and len(kinds) > 1


@pytest.mark.parametrize("doc, field", [
    ({"seed": 1, "sites": [{"name": "s", "turbines": 1}]}, "name"),
    ({"name": "x", "sites": []}, "sites"),
    ({"name": "x", "colour": 1, "sites": [{"name": "s", "turbines": 1}]}, "colour"),
    (_gen(name="1bad"), "sites[0].name"),
    (_gen(turbines=-1), "sites[0].turbines"),
    (_gen(profile="zigzag"), "sites[0].profile"),
    (_gen(faults={"fraction": 1.5}), "sites[0].faults.fraction"),
    (_gen(faults={"kinds": ["f9"]}), "sites[0].faults.kinds"),
    (_gen(faults={"size": [2.0, 1.0]}), "sites[0].faults.size"),
    (_gen(duration=500, faults={"inception": [100, 900]}), "sites[0].faults.inception"),
    (_gen(faults={"when": 3}), "sites[0].faults.when"),
    ({"name": "x", "sites": [{"name": "s"}]}, "sites[0].turbines"),
    ({"name": "x", "sites": [{"name": "s", "scenarios": ["nope.toml"]}]},
     "sites[0].scenarios[0]"),
    ({"name": "x", "sites": [{"name": "s", "turbines": 1}, {"name": "s", "turbines": 1}]},
     "sites[1].name"),
    ({"name": "x", "sites": [{"name": "s", "turbines": 1},
                             {"name": "t", "turbines": 1, "id_prefix": "s-"}]}, "sites[1]"),
])
def test_errors_name_the_field(doc: dict, field: str) -> None:
    with pytest.raises(FleetError) as e:
        fleet_from_dict(doc)
    assert e.value.field == field
    assert f"'{field}'" in str(e.value)


def test_missing_and_broken_files(tmp_path) -> None:
    with pytest.raises(FleetError, match="not found"):
        load_fleet(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(FleetError, match="not valid TOML"):
        load_fleet(bad)


def test_fleets_readme_numbers_come_from_the_fleet_files() -> None:
    import tomllib

    from test_doc_numbers import _unchecked, _values

    from gt_fdi import SAMPLE_TIME
    from gt_fdi.fleet import spec

    root = project_root() / "fleets"
    docs = [tomllib.loads(p.read_text()) for p in sorted(root.glob("*.toml"))]
    big = load_fleet("fleets/fleet_1000.toml")
    durations = {t.scenario.duration for t in big.turbines}
    assert durations == {15000}
    values = _values(docs) + [spec.DEFAULT_DURATION, 1 / SAMPLE_TIME,
                              15000 * SAMPLE_TIME / 60, len(big.sites[0].turbines)]
    bad = _unchecked((root / "README.md").read_text(), values)
    assert not bad, f"fleets/README.md numbers not in the fleet files: {bad}"
