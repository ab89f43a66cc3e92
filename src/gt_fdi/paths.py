"""Where the project's shipped files are: scenarios, models, bags.

The core is installed editable from the checkout (``pip install -e src``), so shipped files
are found relative to it. ``GT_FDI_MODELS`` overrides the model directory.
"""

from __future__ import annotations

import os
from pathlib import Path


def project_root() -> Path:
    return Path(__file__).resolve().parents[2]


def models_dir() -> Path:
    """The shipped model directory, or ``$GT_FDI_MODELS`` when set."""
    env = os.environ.get("GT_FDI_MODELS")
    return Path(env) if env else project_root() / "models"


def bags_dir() -> Path:
    return project_root() / "bags"
