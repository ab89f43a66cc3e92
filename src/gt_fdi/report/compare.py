"""Is a retrained model directory the same as the shipped one? Weights **and** metadata.

Compared: the three weight files byte for byte, and the three JSON metadata files field by
field (thresholds, normalisation, default mode, orders, classifier codes, symptoms, residual
statistics, training records ...), leaving out only what legitimately changes between two
identical trainings: creation time, library versions and wall-clock durations.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from gt_fdi.toc_parity import TOC_PARITY_FILE

#: the sequential detector's calibration, compared field by field when present (and so is the
#: toc parity relation of its input, TOC_PARITY_FILE)
DETECTOR_FILE = "detector.json"

__all__ = ["MODEL_FILES", "VOLATILE_KEYS", "compare_model_dirs", "metadata_differences"]

#: weight files and the metadata beside each
MODEL_FILES = {"residual_bank.pt": "residual_bank.json", "arx_bank.pt": "arx_bank.json",
               "classifier.npz": "classifier.json"}
#: metadata keys that differ between two identical trainings (time, versions, durations, and
#: the regenerate command, which names the output directory)
VOLATILE_KEYS = frozenset({"created_utc", "versions", "library_versions", "wall_time_s",
                           "seconds", "regenerate"})


def _walk(a: Any, b: Any, path: str) -> Iterator[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in VOLATILE_KEYS:
                continue
            if k not in a or k not in b:
                yield f"{path}.{k}".lstrip(".")
            else:
                yield from _walk(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            yield from _walk(x, y, f"{path}[{i}]")
    elif a != b:
        yield path.lstrip(".")


def metadata_differences(a: Path, b: Path) -> list[str]:
    """Dotted paths of the fields that differ between two metadata JSON files (volatile keys
    left out); ``["<missing>"]`` if either file is missing."""
    if not (a.is_file() and b.is_file()):
        return ["<missing>"]
    return list(_walk(json.loads(a.read_text()), json.loads(b.read_text()), ""))


def compare_model_dirs(a: Path, b: Path) -> dict[str, Any]:
    """``{"identical": bool, "files": {name: bool}, "differences": {json name: [paths]}}``
    for the weight files and metadata of two model directories."""
    files: dict[str, bool] = {}
    diffs: dict[str, list[str]] = {}
    for w, m in MODEL_FILES.items():
        pa, pb = Path(a) / w, Path(b) / w
        files[w] = pa.is_file() and pb.is_file() and pa.read_bytes() == pb.read_bytes()
        d = metadata_differences(Path(a) / m, Path(b) / m)
        files[m] = not d
        if d:
            diffs[m] = d
    # the calibrated detector and the toc parity relation of its input (coefficients inside):
    # compared when the retrained directory has them
    for name in (DETECTOR_FILE, TOC_PARITY_FILE):
        if (Path(a) / name).is_file():
            d = metadata_differences(Path(a) / name, Path(b) / name)
            files[name] = not d
            if d:
                diffs[name] = d
    return {"identical": all(files.values()), "files": files, "differences": diffs}
