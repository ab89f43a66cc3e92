"""The fleet nodes' parameter tables: defaults pass their own checks; site names and fleet
files are checked at start."""

from gt_fleet.fdi_node import PARAMS as FDI
from gt_fleet.fleet_param import site_list
from gt_fleet.sim_node import PARAMS as SIM


def test_defaults_are_valid_and_described():
    for params in (FDI, SIM):
        for name, p in params.items():
            assert p.description and p.validate(name, p.default) is None, name


def test_site_and_fleet_checks(tmp_path):
    assert "not a site name" in FDI["site"].validate("site", "north/7")
    assert SIM["sites"].validate("sites", "north, south") is None
    assert site_list(" north, south,") == ["north", "south"]
    assert "does not exist" in SIM["fleet"].validate("fleet", str(tmp_path / "missing.toml"))


def test_thresholds_and_isolator_settings_are_live():
    assert [n for n, p in FDI.items() if not p.read_only] == [
        "beta", "false_alarms_per_day", "isolator", "window", "commit", "streak",
        "vote_window", "release"]
