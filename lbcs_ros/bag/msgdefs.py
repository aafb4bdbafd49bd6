# SPDX-License-Identifier: Apache-2.0
"""Complete message definitions (``ros2msg``/``ros2idl``) from the installed interface files.

The text is built exactly as rosbag2's ``LocalMessageDefinitionSource`` builds it for the
MCAP storage plugin: the root definition as written, then each dependency not yet seen,
depth first in sorted order, each preceded by a newline, a line of 80 ``=`` and a line
``MSG: <name as referenced>``. When some type has no ``.msg`` file the whole definition
falls back to ``.idl`` files (``IDL: pkg/msg/Type`` headers, root included), as rosbag2 does.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import cache
from pathlib import Path
from typing import NamedTuple

from .errors import BagError

DELIMITER = "=" * 80 + "\n"

# Same patterns as rosbag2_cpp: a field's type is the first token of a line.
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_PRIMITIVES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string",
    }
)  # fmt: skip
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
_MAX_DEPTH = 50


class MessageDefinition(NamedTuple):
    """A complete definition: ``encoding`` is ``ros2msg`` or ``ros2idl``."""

    encoding: str
    text: str


class _NotFound(Exception):
    pass


def _split(msgtype: str) -> tuple[str, str, str]:
    match = _TYPE_NAME.match(msgtype)
    if not match:
        raise BagError(msgtype, "not a ROS type name (expected pkg/msg/Type or pkg/Type)")
    pkg, ns, name = match.groups()
    return pkg, ns or "msg", name


def normalize_type(msgtype: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type``."""
    pkg, ns, name = _split(msgtype)
    return f"{pkg}/{ns}/{name}"


def share_dirs() -> list[Path]:
    """Prefixes' ``share`` folders searched for interface files, in search order."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    seen: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / "share"
        if share not in seen:
            seen.append(share)
    return seen


def interface_file(msgtype: str, suffix: str) -> Path | None:
    """The first installed ``share/<pkg>/<ns>/<Type><suffix>`` file, or None."""
    pkg, ns, name = _split(msgtype)
    for share in share_dirs():
        candidate = share / pkg / ns / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    return None


@cache
def _spec(msgtype: str, suffix: str) -> tuple[str, tuple[str, ...]]:
    path = interface_file(msgtype, suffix)
    if path is None:
        raise _NotFound(msgtype)
    text = path.read_text(encoding="utf-8")
    if suffix == ".msg":
        pkg = _split(msgtype)[0]
        deps = set()
        for found in _MSG_FIELD_TYPE.findall(text):
            if found in _PRIMITIVES:
                continue
            deps.add(found if "/" in found else f"{pkg}/{found}")
    else:
        deps = set(_IDL_INCLUDE.findall(text))
    return text, tuple(sorted(deps))


def _full_text(root: str, suffix: str, header: str) -> str:
    seen: set[str] = set()

    def append(msgtype: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(root, "message definition nests too deep (a cycle?)")
        text, deps = _spec(msgtype, suffix)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts.append(f"\n{DELIMITER}{header}: {dep}\n")
                parts.append(append(dep, depth - 1))
        return "".join(parts)

    return append(root, _MAX_DEPTH)


@cache
def get_definition(msgtype: str) -> MessageDefinition:
    """Complete definition of `msgtype` (``pkg/msg/Type``), cached per type.

    Raises BagError when neither ``.msg`` nor ``.idl`` files for it and all its
    dependencies are installed.
    """
    _split(msgtype)
    try:
        return MessageDefinition("ros2msg", _full_text(msgtype, ".msg", "MSG"))
    except _NotFound:
        pass
    idl_root = normalize_type(msgtype)
    try:
        text = f"{DELIMITER}IDL: {idl_root}\n" + _full_text(idl_root, ".idl", "IDL")
    except _NotFound as exc:
        searched = ", ".join(str(s) for s in share_dirs())
        raise BagError(msgtype, f"no .msg or .idl file for {exc} under {searched}") from None
    return MessageDefinition("ros2idl", text)


def message_definition(msgtype: str) -> str:
    """Complete ``ros2msg`` (or ``ros2idl``) text of `msgtype`; see `get_definition`."""
    return get_definition(msgtype).text


@cache
def type_hash(msgtype: str) -> str:
    """The ``RIHS01_…`` type description hash from the installed ``.json``, or ``""``."""
    full = normalize_type(msgtype)
    path = interface_file(full, ".json")
    if path is None:
        return ""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        for entry in data.get("type_hashes", []):
            if entry.get("type_name") == full:
                return str(entry.get("hash_string", ""))
    except (OSError, ValueError, AttributeError):
        return ""
    return ""
