"""Helpers shared by the model-file formats (predictor banks, classifier): JSON-safe
conversion of metadata, file hashes and the library versions recorded beside the weights."""

from __future__ import annotations

import hashlib
import math
import platform
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

import gt_fdi


def jsonable(x: Any) -> Any:
    """``x`` with numpy values turned into Python ones and non-finite floats into None."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def library_versions() -> dict[str, str]:
    """Versions of the libraries that produced a model file."""
    import scipy
    import torch

    return {"gt_fdi": gt_fdi.__version__, "numpy": np.__version__, "scipy": scipy.__version__,
            "torch": torch.__version__, "python": platform.python_version()}
