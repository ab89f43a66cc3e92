"""Full ``ros2msg`` message definitions, assembled the way rosbag2 stores them in MCAP schemas.

The text of the top-level ``.msg`` file comes first. Every type it depends on (recursively,
each once, dependencies of one file visited in sorted order, depth first) follows as::

    <previous text>\\n
    ================================================================================
    MSG: <type as referenced, e.g. std_msgs/Header>
    <text of that .msg file>

Dependencies are the field types of the ``.msg`` text that are not primitives; a type
written without a package (``Foo``) belongs to the referencing package. As a convenience
for ROS 1 style files, a bare ``Header`` with no such type in the package resolves to
``std_msgs/Header``.

Files are looked up purely on disk: ``<prefix>/share/<pkg>/msg/<Type>.msg`` for each prefix
of ``AMENT_PREFIX_PATH`` (or an explicit list of prefixes). No ROS import.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from gt_fdi.bag.errors import DefinitionNotFoundError

__all__ = [
    "DELIMITER",
    "PRIMITIVE_TYPES",
    "assemble_definition",
    "ament_prefixes",
    "find_msg_file",
    "msg_dependencies",
    "resolve_definition",
    "split_type_name",
]

#: Line of 80 ``=`` that separates the definitions of dependent types.
DELIMITER = "=" * 80

#: Field types that are not message dependencies.
PRIMITIVE_TYPES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string", "wstring",
    }
)

# A field line: optional indentation, the type (letters, digits, '_' and '/'), an optional
# array suffix, then whitespace. Comments, constants of bounded strings etc. do not match.
_FIELD_TYPE = re.compile(r"^\s*([A-Za-z0-9_/]+)(?:\[[^\]]*\])?\s+")
_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into ``(pkg, "msg", Type)``."""
    match = _TYPE_RE.match(type_name.strip())
    if not match:
        raise ValueError(
            f"invalid ROS type name {type_name!r}: expected 'pkg/msg/Type' or 'pkg/Type'"
        )
    pkg, namespace, name = match.groups()
    return pkg, namespace or "msg", name


def ament_prefixes(env: str | None = None) -> list[Path]:
    """Install prefixes listed in ``AMENT_PREFIX_PATH`` (or in ``env`` when given)."""
    value = os.environ.get("AMENT_PREFIX_PATH", "") if env is None else env
    return [Path(p) for p in value.split(os.pathsep) if p]


def find_msg_file(type_name: str, prefixes: Iterable[str | os.PathLike[str]] | None = None) -> Path:
    """Path of the ``.msg`` file of ``type_name`` in the first prefix that has it.

    Raises :class:`DefinitionNotFoundError` naming the type and the prefixes searched.
    """
    pkg, namespace, name = split_type_name(type_name)
    roots = [Path(p) for p in prefixes] if prefixes is not None else ament_prefixes()
    for root in roots:
        candidate = root / "share" / pkg / namespace / f"{name}.msg"
        if candidate.is_file():
            return candidate
    searched = ", ".join(str(r) for r in roots) or "(none: AMENT_PREFIX_PATH is empty)"
    raise DefinitionNotFoundError(
        f"no .msg file for {type_name!r} (looked for share/{pkg}/{namespace}/{name}.msg "
        f"under: {searched})"
    )


def msg_dependencies(text: str) -> list[str]:
    """Non-primitive field types referenced by a ``.msg`` text, as written, sorted, unique."""
    deps: set[str] = set()
    for line in text.splitlines():
        match = _FIELD_TYPE.match(line)
        if match and match.group(1) not in PRIMITIVE_TYPES:
            deps.add(match.group(1))
    return sorted(deps)


def assemble_definition(type_name: str, load: Callable[[str], str | None]) -> str:
    """Full definition of ``type_name`` with every dependency appended in rosbag2 form.

    ``load(name)`` returns the ``.msg`` text of ``name`` (``pkg/Type`` or ``pkg/msg/Type``)
    or None when unknown; unknown dependencies raise :class:`DefinitionNotFoundError`.
    """
    root_text = load(type_name)
    if root_text is None:
        raise DefinitionNotFoundError(f"no .msg definition for {type_name!r}")
    seen: set[tuple[str, str]] = set()

    def canonical(ref: str) -> tuple[str, str]:
        pkg, _, name = split_type_name(ref)
        return pkg, name

    def expand(name: str, text: str, depth: int) -> str:
        if depth > 64:
            raise DefinitionNotFoundError(f"dependency chain too deep while resolving {type_name}")
        pkg = split_type_name(name)[0]
        out = [text]
        resolved: list[tuple[str, str]] = []
        for dep in msg_dependencies(text):
            ref = dep if "/" in dep else f"{pkg}/{dep}"
            dep_text = load(ref)
            if dep_text is None and dep == "Header":
                ref = "std_msgs/Header"
                dep_text = load(ref)
            if dep_text is None:
                raise DefinitionNotFoundError(
                    f"no .msg definition for {ref!r} (field type {dep!r} used by {name!r})"
                )
            resolved.append((ref, dep_text))
        # rosbag2 visits the dependencies of one file in the sorted order of their full names.
        for ref, dep_text in sorted(set(resolved)):
            key = canonical(ref)
            if key in seen:
                continue
            seen.add(key)
            out.append(f"\n{DELIMITER}\nMSG: {ref}\n")
            out.append(expand(ref, dep_text, depth + 1))
        return "".join(out)

    return expand(type_name, root_text, 0)


def resolve_definition(
    type_name: str, prefixes: Sequence[str | os.PathLike[str]] | None = None
) -> str:
    """Full ``ros2msg`` definition of ``type_name`` from ``.msg`` files on disk.

    ``prefixes`` are install prefixes (``<prefix>/share/<pkg>/msg/<Type>.msg``); default:
    ``AMENT_PREFIX_PATH``.
    """
    roots = [Path(p) for p in prefixes] if prefixes is not None else ament_prefixes()
    cache: dict[tuple[str, str], str | None] = {}

    def load(name: str) -> str | None:
        pkg, _, short = split_type_name(name)
        if (pkg, short) not in cache:
            try:
                path = find_msg_file(name, roots)
            except DefinitionNotFoundError:
                cache[(pkg, short)] = None
            else:
                # Bytes as stored on disk (newline='' keeps CRLF files byte-identical).
                cache[(pkg, short)] = path.read_bytes().decode("utf-8")
        return cache[(pkg, short)]

    try:
        return assemble_definition(type_name, load)
    except DefinitionNotFoundError as err:
        searched = ", ".join(str(r) for r in roots) or "(none: AMENT_PREFIX_PATH is empty)"
        raise DefinitionNotFoundError(f"{err}; searched prefixes: {searched}") from None
