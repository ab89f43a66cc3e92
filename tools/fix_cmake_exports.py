"""Rewrite build-machine paths baked into the ROS 2 wheels' CMake export files.

The ros-python-wheels builds export CMake targets whose INTERFACE_INCLUDE_DIRECTORIES name the
build machine's interpreter, e.g. ``/opt/python/cp311-cp311/include/python3.11`` and
``/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include``. CMake refuses
targets with non-existent include paths, so this script replaces every such path (any
``/opt/python/cpXY-cpXY`` prefix) with this interpreter's include directory and
``numpy.get_include()``. Idempotent; prints how many files it changed.

Usage: python fix_cmake_exports.py VENV_PREFIX
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

BUILD_PREFIX = r"/opt/python/cp3\d+-cp3\d+"
NUMPY_INCLUDE = re.compile(
    BUILD_PREFIX + r"/lib/python3\.\d+/site-packages/numpy/(?:_?core)/include")
PY_INCLUDE = re.compile(BUILD_PREFIX + r"/include/python3\.\d+")
ANY_LEFT = re.compile(BUILD_PREFIX + r"[^;\"\s)]*")


def fix_text(text: str, py_include: str, np_include: str) -> str:
    text = NUMPY_INCLUDE.sub(np_include, text)
    return PY_INCLUDE.sub(py_include, text)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    prefix = Path(argv[1])
    import numpy  # the venv's numpy: the script runs with the venv's interpreter

    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed, leftovers = 0, []
    for path in sorted((prefix / "share").glob("*/cmake/*.cmake")):
        text = path.read_text(encoding="utf-8", errors="surrogateescape")
        if "/opt/python/" not in text:
            continue
        new = fix_text(text, py_include, np_include)
        if new != text:
            path.write_text(new, encoding="utf-8", errors="surrogateescape")
            changed += 1
        leftovers += [f"{path}: {m}" for m in ANY_LEFT.findall(new)]
    print(f"fix_cmake_exports: {changed} file(s) rewritten "
          f"(python {py_include}, numpy {np_include})")
    if leftovers:
        print("fix_cmake_exports: build-machine paths left that this script does not know:",
              *leftovers, sep="\n  ", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
