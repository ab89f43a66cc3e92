"""Lint: flake8 over this package (configured in its setup.cfg)."""

from pathlib import Path

from gt_fdi_ros.lint import flake8_problems


def test_flake8():
    assert flake8_problems(Path(__file__).resolve().parents[1]) == []
