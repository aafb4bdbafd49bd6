# SPDX-License-Identifier: Apache-2.0
"""Reading files a user (or anyone) hands us: text and YAML, bounded before any work.

Scenario files, sweep specs and their `base`, bags' ``metadata.yaml`` and the nodes'
`scenario` parameter all come through here, so that a bad file is one line naming the file
(and the field or line), never a traceback, a hang or gigabytes of memory:

- only a regular file is read: a FIFO, a device (``/dev/zero``) or a folder is refused
  without blocking (the file is opened with O_NONBLOCK and checked with fstat);
- at most `limit` bytes are read (one byte more tells that the file is larger), so the
  size check does not trust stat (``/proc`` files say 0, a file may grow);
- the bytes must be UTF-8 (a UTF-8 byte-order mark is allowed); the error names the byte
  offset and what the bytes look like (UTF-16, binary);
- YAML aliases (``*name``) are bounded: all of them together may add at most
  `MAX_YAML_ALIASED` values when expanded (an alias bomb's 9 x 9 add 387 million), none
  may sit inside its own anchor's value (a cycle), and the depth bound holds expanded
  (PyYAML's own dumper writes aliases for shared values: our bags' metadata has them);
- a duplicate key is refused naming the key and both lines (YAML keeps the last silently);
- nesting is at most `MAX_YAML_DEPTH` deep (deeper would raise RecursionError in the
  composer, or in whatever walks the data);
- numbers are resolved by the YAML 1.2 core schema, as json.dumps, yaml-cpp and ROS 2 write
  them (``1e-08``, ``6e-2``, ``.5``, ``+1.5`` are floats, ``010`` is ten; ``1_000`` and
  ``1:30`` are strings), not by PyYAML's YAML 1.1 rules;
- an integer beyond 64 bits (what a ROS parameter holds) or a float literal that overflows
  to infinity is refused naming the field and line;
- only the plain tags are allowed (``!!python/...``, ``!!binary``, or ``!!timestamp x``
  whose constructor raises AttributeError, are refused); a date is read as a string.

The error is `InputError` unless the caller passes its package's own error type: any
``error(where, reason)`` callable that returns an exception, e.g. ``ScenarioError``.
"""

from __future__ import annotations

import codecs
import errno
import os
import re
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import yaml
from yaml.events import (
    AliasEvent,
    MappingEndEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
)
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from lbcs_ros.io.limits import MAX_FILE_BYTES, MAX_YAML_ALIASED, MAX_YAML_DEPTH

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_YAML_ALIASED",
    "MAX_YAML_DEPTH",
    "ErrorFactory",
    "InputError",
    "OneLineError",
    "parse_yaml",
    "read_bytes",
    "read_text",
    "read_yaml",
]


class OneLineError(Exception):
    """An error whose message is always one line, ``<where>: <reason>``, so a CLI can print
    it as is: `where` names the file, topic or field, `reason` says what is wrong."""

    def __init__(self, where: str, reason: str) -> None:
        where = " ".join(str(where).split())
        reason = " ".join(str(reason).split())
        super().__init__(f"{where}: {reason}")
        self.where = where
        self.reason = reason


class InputError(OneLineError, ValueError):
    """A file that cannot be read as asked; the message is one line, ``<where>: <reason>``."""


ErrorFactory = Callable[[str, str], Exception]

# Tags a data file may carry; the others build Python objects or raise on bad values.
_TAGS = {f"tag:yaml.org,2002:{name}" for name in
         ("str", "int", "float", "bool", "null", "seq", "map", "merge")}
_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"
_INT_BITS = 63  # ROS parameters are int64; nothing we read needs more
_MAX_INT_CHARS = 40  # an int64 is at most a sign and 19 digits (0o and 22 octal digits)


def read_bytes(path: str | Path, limit: int = MAX_FILE_BYTES,
               error: ErrorFactory = InputError) -> bytes:
    """The content of the regular file at `path`, at most `limit` bytes, else `error`.

    Opened non-blocking so that a FIFO does not wait for a writer; checked with fstat on
    the open descriptor (no race with a rename); read up to limit + 1 bytes.
    """
    where = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise error(where, f"cannot read: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(where, f"not a regular file ({_file_kind(mode)})")
        chunks: list[bytes] = []
        size = 0
        while size <= limit:
            try:
                chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            except OSError as exc:
                if exc.errno in (errno.EAGAIN, errno.EINTR):
                    continue
                raise error(where, f"cannot read: {exc.strerror or exc}") from None
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > limit:
            raise error(where, f"larger than the limit of {limit} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)


def _file_kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a file"


def read_text(path: str | Path, limit: int = MAX_FILE_BYTES,
              error: ErrorFactory = InputError) -> str:
    """The UTF-8 text of the regular file at `path` (`read_bytes`), else `error`."""
    return decode_text(read_bytes(path, limit, error), str(path), error)


def decode_text(data: bytes, where: str, error: ErrorFactory = InputError) -> str:
    """`data` as UTF-8 (a leading byte-order mark dropped), else `error` naming the offset."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        offset = exc.start
        if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
            hint = " (it looks like UTF-16; save it as UTF-8)"
        elif b"\0" in data[:4096]:
            hint = " (it looks binary)"
        else:
            hint = " (Latin-1 or another legacy encoding? save it as UTF-8)"
        raise error(where, f"not UTF-8 text: byte {data[offset]:#04x} at offset {offset}"
                    f"{hint}") from None


def read_yaml(path: str | Path, error: ErrorFactory = InputError,
              limit: int = MAX_FILE_BYTES) -> Any:
    """The YAML document in the regular file at `path`, read with every bound above.

    Returns plain data (dict, list, str, int, float, bool, None; an aliased value is
    shared, as with yaml.safe_load); raises `error(str(path), reason)`, one line.
    """
    return parse_yaml(read_text(path, limit, error), str(path), error)


def parse_yaml(text: str, where: str = "<yaml>", error: ErrorFactory = InputError) -> Any:
    """The YAML document in `text`, with the same bounds as `read_yaml` (not the size)."""
    loader = None
    try:
        loader = _BoundedLoader(text)
        return loader.get_single_data()
    except _Refused as exc:
        raise error(where, exc.reason) from None
    except yaml.YAMLError as exc:
        # The field the composer was in names where, in the document, it broke (libyaml
        # itself refuses 1,000 levels of flow brackets before our depth check sees them).
        field = f"{loader._field()}: " if loader is not None and loader._path else ""
        raise error(where, f"{field}not valid YAML{_yaml_problem(exc)}") from None
    except (ValueError, TypeError, AttributeError, OverflowError, RecursionError) as exc:
        # The safe constructor's own conversions (`!!float abc`, a bad `!!timestamp`);
        # the tags and numbers were checked while composing, so this is a last guard.
        raise error(where, f"not valid YAML: {type(exc).__name__}: {exc}") from None
    finally:
        if loader is not None:
            loader.dispose()


def _yaml_problem(exc: yaml.YAMLError) -> str:
    if isinstance(exc, yaml.reader.ReaderError):  # its str() is two lines
        return f": character {exc.character!r} at offset {exc.position} is not allowed in YAML"
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or getattr(exc, "context", None)
    if problem is None and not at:
        problem = str(exc)
    return at + (": " + " ".join(str(problem).split()) if problem else "")


class _Refused(yaml.YAMLError):
    """A document refused while composing: `reason` names the field and the line."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class _PyParser(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser):
    """PyYAML's own parser, where libyaml is missing."""

    def __init__(self, text: str) -> None:
        yaml.reader.Reader.__init__(self, text)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)


try:  # libyaml's parser, ~10x faster; the composer and the checks stay ours
    from yaml.cyaml import CParser as _Parser
except ImportError:  # PyYAML built without libyaml
    _Parser = _PyParser  # type: ignore[misc,assignment]


# Numbers by the YAML 1.2 core schema (what json.dumps, yaml-cpp and ROS 2 write): PyYAML's
# YAML 1.1 rules read `1e-08`, `6e-2` and `1.0e12` as strings, and `010` as octal 8.
_CORE_INT = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_CORE_FLOAT = re.compile(r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
                             |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""", re.X)
_NUMBER_FIRST = "-+0123456789."


class _Resolver(yaml.resolver.Resolver):
    """YAML 1.1's implicit types but dates (``name: 2026-12-15`` stays a string), with
    integers and floats resolved by the YAML 1.2 core schema (an integer before a float:
    ``10`` matches both patterns)."""

    yaml_implicit_resolvers: ClassVar[dict[Any, list[Any]]] = {
        first: [(tag, regexp) for tag, regexp in resolvers
                if tag not in ("tag:yaml.org,2002:timestamp", _INT, _FLOAT)]
        for first, resolvers in yaml.resolver.Resolver.yaml_implicit_resolvers.items()}
    for first in _NUMBER_FIRST:
        yaml_implicit_resolvers.setdefault(first, [])[:0] = [(_INT, _CORE_INT),
                                                               (_FLOAT, _CORE_FLOAT)]
    del first


class _BoundedLoader(yaml.composer.Composer, _Parser, yaml.constructor.SafeConstructor,
                     _Resolver):
    """The safe loader with the composer replaced by a bounded one (libyaml parses if
    available; this composer comes first in the MRO, so the C composer is not used)."""

    def __init__(self, text: str) -> None:
        _Parser.__init__(self, text)
        yaml.composer.Composer.__init__(self)
        yaml.constructor.SafeConstructor.__init__(self)
        _Resolver.__init__(self)
        self._path: list[str] = []
        self._open: set[str] = set()
        self._sizes: dict[int, tuple[int, int]] = {}  # id(node) -> expanded (size, depth)
        self._aliased = 0

    # The composer's walk, with the path of keys kept for the messages.

    def _field(self) -> str:
        path = self._path
        if len(path) > 8:  # a deep document: its top and its bottom say where
            path = [*path[:4], "...", *path[-3:]]
        out = ""
        for part in path:
            out += part if part.startswith("[") or part == "..." or not out else f".{part}"
        return out or "the document"

    def _at(self, node_or_event: Any) -> str:
        mark = node_or_event.start_mark
        return f"line {mark.line + 1}" if mark is not None else "?"

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        if self.check_event(AliasEvent):
            return self._alias(self.get_event())
        if len(self._path) >= MAX_YAML_DEPTH:
            event = self.peek_event()
            raise _Refused(f"{self._field()}: nested deeper than {MAX_YAML_DEPTH} levels at "
                           f"{self._at(event)}")
        event = self.peek_event()
        anchor = event.anchor
        if anchor is not None and anchor in self.anchors:
            raise _Refused(f"{self._field()}: duplicate anchor &{anchor} at {self._at(event)}")
        self.descend_resolver(parent, index)
        node: Node
        if self.check_event(ScalarEvent):
            node = self.compose_scalar_node(anchor)
        elif self.check_event(SequenceStartEvent):
            node = self.compose_sequence_node(anchor)
        else:
            node = self.compose_mapping_node(anchor)
        self.ascend_resolver()
        self._measure(node)
        if anchor is not None:
            self._open.discard(anchor)
        if node.tag not in _TAGS:
            tag = node.tag.replace("tag:yaml.org,2002:", "!!")
            raise _Refused(f"{self._field()}: tag {tag[:60]} at {self._at(node)} is not "
                           "allowed in a data file")
        return node

    def _alias(self, event: Any) -> Node:
        """The anchored node, if what it adds is bounded: no cycle, at most
        MAX_YAML_ALIASED values added by all aliases, no deeper than MAX_YAML_DEPTH."""
        anchor, field, at = event.anchor, self._field(), self._at(event)
        if anchor not in self.anchors:
            raise _Refused(f"{field}: alias *{anchor[:40]} at {at} has no anchor before it")
        if anchor in self._open:
            raise _Refused(f"{field}: alias *{anchor[:40]} at {at} is inside its own anchor's "
                           "value (a cycle)")
        node = self.anchors[anchor]
        size, depth = self._sizes[id(node)]
        self._aliased += size
        if self._aliased > MAX_YAML_ALIASED:
            raise _Refused(f"{field}: aliases up to *{anchor[:40]} at {at} expand to more than "
                           f"{MAX_YAML_ALIASED:,} values (an alias bomb?)")
        if len(self._path) + depth > MAX_YAML_DEPTH:
            raise _Refused(f"{field}: alias *{anchor[:40]} at {at} nests deeper than "
                           f"{MAX_YAML_DEPTH} levels")
        return node

    def _measure(self, node: Node) -> None:
        """Record the node's size and depth with its aliases expanded (for `_alias`)."""
        if isinstance(node, ScalarNode):
            self._sizes[id(node)] = (1, 1)
            return
        children = (node.value if isinstance(node, SequenceNode)
                    else [n for pair in node.value for n in pair])
        measures = [self._sizes[id(c)] for c in children]
        self._sizes[id(node)] = (1 + sum(m[0] for m in measures),
                                 1 + max((m[1] for m in measures), default=0))

    def compose_scalar_node(self, anchor: str | None) -> ScalarNode:
        node = super().compose_scalar_node(anchor)
        if node.tag == _INT:
            self._check_int(node)
        elif node.tag == _FLOAT:
            self._check_float(node)
        return node

    def construct_yaml_int(self, node: ScalarNode) -> int:
        """An integer by the YAML 1.2 core schema: decimal (``010`` is ten), ``0o``, ``0x``."""
        text = str(self.construct_scalar(node))
        if not _CORE_INT.match(text):
            raise ValueError(f"not a YAML 1.2 integer: {text[:40]!r}")
        if text.startswith(("0o", "0x")):
            return int(text[2:], 8 if text[1] == "o" else 16)
        return int(text, 10)

    def construct_yaml_float(self, node: ScalarNode) -> float:
        """A float by the YAML 1.2 core schema (``1e-08``, ``.5``, ``+1.5``, ``-.inf``)."""
        text = str(self.construct_scalar(node))
        if not _CORE_FLOAT.match(text):
            raise ValueError(f"not a YAML 1.2 float: {text[:40]!r}")
        lowered = text.lower()
        if lowered.endswith(".inf"):
            return float("-inf") if text.startswith("-") else float("inf")
        if lowered == ".nan":
            return float("nan")
        return float(text)

    def _check_int(self, node: ScalarNode) -> None:
        text = node.value
        if len(text) > _MAX_INT_CHARS:
            raise _Refused(f"{self._field()}: integer of {len(text)} characters at "
                           f"{self._at(node)} is out of range (at most 64 bits)")
        try:
            value = self.construct_yaml_int(node)
        except (ValueError, TypeError):
            raise _Refused(f"{self._field()}: not an integer at {self._at(node)}: "
                           f"{text!r}") from None
        if not -(1 << _INT_BITS) <= value < (1 << _INT_BITS):
            raise _Refused(f"{self._field()}: integer {text} at {self._at(node)} is out of "
                           "range (at most 64 bits)")

    def _check_float(self, node: ScalarNode) -> None:
        try:
            value = self.construct_yaml_float(node)
        except (ValueError, TypeError, OverflowError):
            raise _Refused(f"{self._field()}: not a number at {self._at(node)}: "
                           f"{node.value[:40]!r}") from None
        lowered = node.value.lower()
        if value in (float("inf"), float("-inf")) and ".inf" not in lowered:
            raise _Refused(f"{self._field()}: {node.value[:40]} at {self._at(node)} is out "
                           "of range for a float")

    def compose_sequence_node(self, anchor: str | None) -> SequenceNode:
        start = self.get_event()
        tag = start.tag
        if tag is None or tag == "!":
            tag = self.resolve(SequenceNode, None, start.implicit)
        node = SequenceNode(tag, [], start.start_mark, None, flow_style=start.flow_style)
        if anchor is not None:
            self.anchors[anchor] = node
            self._open.add(anchor)  # an alias to it inside its own value is a cycle
        index = 0
        while not self.check_event(SequenceEndEvent):
            self._path.append(f"[{index}]")
            node.value.append(self.compose_node(node, index))
            self._path.pop()
            index += 1
        node.end_mark = self.get_event().end_mark
        return node

    def compose_mapping_node(self, anchor: str | None) -> MappingNode:
        start = self.get_event()
        tag = start.tag
        if tag is None or tag == "!":
            tag = self.resolve(MappingNode, None, start.implicit)
        node = MappingNode(tag, [], start.start_mark, None, flow_style=start.flow_style)
        if anchor is not None:
            self.anchors[anchor] = node
            self._open.add(anchor)  # an alias to it inside its own value is a cycle
        seen: dict[tuple[str, str], int] = {}
        while not self.check_event(MappingEndEvent):
            self._path.append("?")  # a key is composed at the mapping's own field
            key = self.compose_node(node, None)
            self._path.pop()
            name = key.value if isinstance(key, ScalarNode) else "?"
            if not str(name).isprintable():  # a key with a newline must not break the line
                name = repr(str(name))
            if isinstance(key, ScalarNode) and key.tag != "tag:yaml.org,2002:merge":
                ident = (key.tag, key.value)
                line = key.start_mark.line + 1
                if ident in seen:
                    self._path.append(name)
                    field = self._field()
                    self._path.pop()
                    raise _Refused(f"{field}: duplicate key '{name}' at line {line} (first at "
                                   f"line {seen[ident]})")
                seen[ident] = line
            self._path.append(str(name))
            value = self.compose_node(node, key)
            self._path.pop()
            node.value.append((key, value))
        node.end_mark = self.get_event().end_mark
        return node


# SafeConstructor registers its own functions, not methods looked up on the instance.
_BoundedLoader.add_constructor(_INT, _BoundedLoader.construct_yaml_int)
_BoundedLoader.add_constructor(_FLOAT, _BoundedLoader.construct_yaml_float)
