"""Helpers shared by the model-file formats (predictor banks, classifier, fuel path, toc
parity, detector, isolator): the error they raise, reading a (versioned) JSON document,
JSON-safe conversion of metadata, file hashes and the library versions recorded beside the
weights."""

from __future__ import annotations

import hashlib
import json
import math
import platform
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

import gt_fdi


class ModelFileError(ValueError):
    """A model file is missing, corrupt, or inconsistent with its metadata."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


def read_json(path: Path, missing: str, unreadable: str) -> Any:
    """The JSON document at ``path``; :class:`ModelFileError` with reason ``missing`` when
    there is no file, or ``unreadable`` (formatted with ``exc``) when it cannot be read or
    parsed. The caller checks the document's format."""
    if not path.is_file():
        raise ModelFileError(path, missing)
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(path, unreadable.format(exc=exc)) from exc


def read_model_doc(path: str | Path | None, default: Path, what: str, fmt: str,
                   version: int) -> tuple[Path, dict[str, Any]]:
    """``(file, document)`` of a versioned JSON model file: ``path`` (a directory means
    ``default``'s name inside it; None means ``default``), read with :func:`read_json` and
    checked to be format ``fmt`` of ``version`` (:class:`ModelFileError` naming the file)."""
    p = Path(path) if path is not None else default
    if p.is_dir():
        p = p / default.name
    d = read_json(p, f"{what} not found (run 'gt-fdi train' to write it)",
                  f"unreadable {what} ({{exc}})")
    got = (d.get("format"), d.get("format_version")) if isinstance(d, dict) else None
    if got != (fmt, version):
        raise ModelFileError(p, f"not a {fmt} file of version {version} (format and "
                                f"version: {got})")
    return p, d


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
