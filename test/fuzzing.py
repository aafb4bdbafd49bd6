# SPDX-License-Identifier: Apache-2.0
"""The one fuzz harness: mutated input files fed to the `lbcs` command line, bounded.

A fuzz test names a target, ``"test/test_foo.py:my_target"`` (a function returning a
`FuzzTarget`: a strategy drawing the files of one case, and the `lbcs` arguments), and
calls `run_fuzz`. That starts ONE child process (this file as a script), which sets an
address-space limit (1 GiB over what it holds after the imports) and runs every case
in-process, through `lbcs_ros.cli.main.main`, under a per-case alarm (10 s). A case fails
when the command raises (a traceback), exits with a code outside the target's, prints
"Traceback", prints more than one line on stderr when it exits 2 (bad input gets one
line), runs out of memory or time. Hypothesis shrinks the first failure; `run_fuzz`
returns a `FuzzReport` with the number of cases, the time, and that failure.

Strategies (`yaml_mutations`, `byte_mutations`, `mutated_file`) mutate a seed file's keys,
types, values, YAML structure and bytes; a target combines them per file.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import io
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
MEMORY_BYTES = 1 << 30
CASE_SECONDS = 10.0
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


@dataclasses.dataclass(frozen=True)
class FuzzTarget:
    """What one fuzz test feeds to `lbcs`.

    `files` draws one case: relative path -> bytes, written into a fresh folder. `argv` is
    the `lbcs` command; ``{dir}`` in an argument is replaced by that folder. `exits` are
    the allowed exit codes; `one_line` asks for at most one stderr line on exit 2.
    `prepare` (optional) runs once in the child before the cases, e.g. to build a seed bag.
    """

    files: st.SearchStrategy[dict[str, bytes]]
    argv: Sequence[str]
    exits: frozenset[int] = frozenset({0, 1, 2})
    one_line: bool = True


@dataclasses.dataclass
class FuzzReport:
    """What the child saw: `cases` run in `seconds`; `failure` describes the first (shrunk)
    failing case (its files, output, traceback), or is empty."""

    cases: int
    seconds: float
    failure: str = ""


# --- strategies ------------------------------------------------------------------------------

_TRICKY_NUMBERS: list[Any] = [0, -1, 1, 0.0, -0.0, 1e-300, 1e300, 1e7, 5e-324, 10**400,
                              -(10**30), 2**63, float("nan"), float("inf"), float("-inf"), 0.5]
_TRICKY_TEXT = ["", " ", "~", "null", "yes", "\u00e9", "../../../../etc/passwd", "/dev/zero",
                "[", "{", "*a", "&a", "!!python/object", "x" * 300, "\t", "2026-12-15", "1e999"]


def values() -> st.SearchStrategy[Any]:
    """Any value a YAML file may hold, with the edge cases most likely to break a reader."""
    leaf = st.one_of(
        st.sampled_from(_TRICKY_NUMBERS), st.sampled_from(_TRICKY_TEXT), st.none(),
        st.booleans(), st.integers(-(10**6), 10**6),
        st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
    return st.recursive(leaf, lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
        max_leaves=8)


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path (keys and indices) into `data`, the root included."""
    out = [prefix]
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _paths(v, (*prefix, i))
    return out


def _keys(data: Any) -> list[Any]:
    out: list[Any] = []
    if isinstance(data, dict):
        for k, v in data.items():
            out += [k, *_keys(v)]
    elif isinstance(data, list):
        for v in data:
            out += _keys(v)
    return out


def _mutate_tree(draw: st.DrawFn, data: Any) -> Any:
    """One change to the parsed document: a key deleted, renamed or added, a value of
    another type or value, a list grown, shrunk or nested, a mapping turned into a list."""
    paths = _paths(data)
    path = draw(st.sampled_from(paths))
    if not path:
        return draw(values()) if draw(st.integers(0, 9)) == 0 else data
    parent = data
    for part in path[:-1]:
        parent = parent[part]
    last = path[-1]
    current = parent[last]
    what = draw(st.sampled_from(("delete", "rename", "value", "type", "grow", "nest", "add",
                                 "swap")))
    if what == "delete":
        del parent[last]
    elif what == "rename" and isinstance(parent, dict):
        new = draw(st.one_of(st.sampled_from(_keys(data) or ["x"]), st.text(max_size=8),
                             st.sampled_from([str(last).upper(), f"{last}_", str(last)[:-1]])))
        del parent[last]
        parent[new] = current
    elif what == "value" and isinstance(current, int | float) and not isinstance(current, bool):
        parent[last] = draw(st.sampled_from([current * 10**6, -current, current / 10**6,
                                             current * 10**300, 0, current + 1e-9]))
    elif what == "grow" and isinstance(current, list):
        parent[last] = current * draw(st.integers(2, 40))
    elif what == "nest":
        parent[last] = draw(st.sampled_from(([current], {"random": current}, [[current]])))
    elif what == "add" and isinstance(current, dict):
        current[draw(st.one_of(st.sampled_from(_keys(data) or ["x"]),
                               st.text(max_size=8)))] = draw(values())
    elif what == "swap":
        other = draw(st.sampled_from(paths))
        if other and other != path:
            node = data
            for part in other:
                node = node[part]
            parent[last] = node
    else:
        parent[last] = draw(values())
    return data


_SPECIAL = ["[", "]", "{", "}", ":", ",", "- ", "&a ", "*a", "!!", "|", ">", "'", '"', "#",
            "%", "@", "`", "\t", "\n", "  ", "? ", "<<: ", "\\", "\0", "\u00e9", "\ufeff"]


def _mutate_text(draw: st.DrawFn, text: str) -> str:
    """One change to the YAML text: a line deleted, duplicated or moved, an indent changed,
    a special character or an alias/anchor inserted, the text truncated or nested deep."""
    lines = text.split("\n")
    i = draw(st.integers(0, max(0, len(lines) - 1)))
    what = draw(st.sampled_from(("delete", "duplicate", "move", "indent", "insert", "truncate",
                                 "deep", "alias", "long")))
    if what == "delete" and lines:
        del lines[i]
    elif what == "duplicate" and lines:
        lines.insert(draw(st.integers(0, len(lines))), lines[i])
    elif what == "move" and lines:
        lines.insert(draw(st.integers(0, len(lines) - 1)), lines.pop(i))
    elif what == "indent" and lines:
        lines[i] = draw(st.sampled_from(("", " ", "  ", "\t", "    "))) + lines[i].lstrip()
    elif what == "truncate":
        return text[:draw(st.integers(0, len(text)))]
    elif what == "deep" and lines:
        depth = draw(st.sampled_from((10, 70, 200, 5000)))
        lines[i] = lines[i].split(":")[0] + ": " + "[" * depth + "1" + "]" * depth
    elif what == "alias":
        lines.insert(i, draw(st.sampled_from(
            ("a: &a [1, 2, 3]", "b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]", "c: *b", "d: *x",
             "<<: *a"))))
    elif what == "long" and lines:
        lines[i] = lines[i].split(":")[0] + ": 1" + "0" * draw(st.sampled_from((20, 400, 5000)))
    else:
        pos = draw(st.integers(0, len(text)))
        return text[:pos] + draw(st.sampled_from(_SPECIAL)) + text[pos:]
    return "\n".join(lines)


def _mutate_bytes(draw: st.DrawFn, data: bytes) -> bytes:
    """One change to the bytes: flipped, inserted or cut, or the text in another encoding."""
    what = draw(st.sampled_from(("flip", "insert", "cut", "encode", "bom", "empty")))
    if what == "flip" and data:
        i = draw(st.integers(0, len(data) - 1))
        return data[:i] + bytes([data[i] ^ draw(st.integers(1, 255))]) + data[i + 1:]
    if what == "insert":
        i = draw(st.integers(0, len(data)))
        return data[:i] + draw(st.binary(min_size=1, max_size=8)) + data[i:]
    if what == "cut" and data:
        i = draw(st.integers(0, len(data) - 1))
        return data[:i] + data[i + draw(st.integers(1, 64)):]
    if what == "encode":
        text = data.decode("utf-8", "replace") + "# \u00e9\n"
        return text.encode(draw(st.sampled_from(("latin-1", "utf-16", "utf-32", "cp1252"))),
                           "replace")
    if what == "bom":
        return draw(st.sampled_from((b"\xef\xbb\xbf", b"\xff\xfe", b"\0"))) + data
    return b""


@st.composite
def yaml_mutations(draw: st.DrawFn, seed: bytes, max_changes: int = 3) -> bytes:
    """`seed` (a YAML document) with 1..`max_changes` changes to its tree, text or bytes."""
    data = yaml.safe_load(seed.decode("utf-8"))
    kind = draw(st.sampled_from(("tree", "tree", "tree", "text", "text", "bytes")))
    n = draw(st.integers(1, max_changes))
    if kind == "tree":
        for _ in range(n):
            data = _mutate_tree(draw, data)
        return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True,
                         width=10**6).encode("utf-8")
    text = seed.decode("utf-8")
    if kind == "text":
        for _ in range(n):
            text = _mutate_text(draw, text)
        return text.encode("utf-8", "surrogatepass")
    out = seed
    for _ in range(n):
        out = _mutate_bytes(draw, out)
    return out


@st.composite
def byte_mutations(draw: st.DrawFn, seed: bytes, max_changes: int = 3) -> bytes:
    """`seed` (any file, e.g. an MCAP or a CSV) flipped, cut, grown or truncated."""
    out = seed
    for _ in range(draw(st.integers(1, max_changes))):
        if draw(st.booleans()) and out:
            out = out[:draw(st.integers(0, len(out)))]  # truncated: a crash mid-write
        else:
            out = _mutate_bytes(draw, out)
    return out


def mutated_file(name: str, seeds: Sequence[Path]) -> st.SearchStrategy[dict[str, bytes]]:
    """One file `name`, a YAML mutation of one of `seeds` (or the seed unchanged, rarely)."""
    blobs = [Path(s).read_bytes() for s in seeds]
    return st.sampled_from(blobs).flatmap(
        lambda b: st.one_of(yaml_mutations(b), yaml_mutations(b), yaml_mutations(b),
                            yaml_mutations(b), yaml_mutations(b), yaml_mutations(b),
                            yaml_mutations(b), yaml_mutations(b), yaml_mutations(b),
                            st.just(b))).map(lambda data: {name: data})


# --- the runner (parent side) ----------------------------------------------------------------


def run_fuzz(target: str, examples: int, timeout: float = 600.0) -> FuzzReport:
    """Run `examples` cases of `target` ("path/to/file.py:function") in one bounded child."""
    with tempfile.TemporaryDirectory(prefix="lbcs-fuzz-") as tmp:
        out = Path(tmp) / "report.json"
        env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
                   MKL_NUM_THREADS="1", NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")
        proc = subprocess.run([sys.executable, str(Path(__file__)), target, str(examples),
                               str(out)], env=env, cwd=REPO, capture_output=True, text=True,
                              timeout=timeout)
        if not out.exists():
            return FuzzReport(0, 0.0, f"the fuzz child died (exit {proc.returncode}):\n"
                              f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
        return FuzzReport(**json.loads(out.read_text(encoding="utf-8")))


# --- the child -------------------------------------------------------------------------------


class _CaseTimeout(BaseException):
    """Raised by the alarm in a case that runs longer than CASE_SECONDS."""


def _on_alarm(signum: int, frame: Any) -> None:
    raise _CaseTimeout


def _vm_bytes() -> int:
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[0]) * resource.getpagesize()


def _load_target(spec: str) -> FuzzTarget:
    path, _, name = spec.partition(":")
    module_spec = importlib.util.spec_from_file_location(Path(path).stem, REPO / path)
    assert module_spec is not None and module_spec.loader is not None
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[module_spec.name] = module
    module_spec.loader.exec_module(module)
    target: Callable[[], FuzzTarget] = getattr(module, name)
    return target()


def run_case(target: FuzzTarget, files: dict[str, bytes], workdir: Path) -> str:
    """Run one case in this process; '' if it behaved, else what went wrong."""
    from lbcs_ros.cli.main import main

    shutil.rmtree(workdir, ignore_errors=True)
    workdir.mkdir(parents=True)
    for rel, data in files.items():
        (workdir / rel).parent.mkdir(parents=True, exist_ok=True)
        (workdir / rel).write_bytes(data)
    argv = [a.replace("{dir}", str(workdir)) for a in target.argv]
    out, err = io.StringIO(), io.StringIO()
    problem = ""
    signal.setitimer(signal.ITIMER_REAL, CASE_SECONDS)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse
                code = exc.code if isinstance(exc.code, int) else 2
    except _CaseTimeout:
        problem = f"ran longer than {CASE_SECONDS:g} s"
    except MemoryError:
        problem = f"needed more than {MEMORY_BYTES >> 20} MiB"
    except BaseException:  # any escape is the failure we look for
        problem = "traceback:\n" + traceback.format_exc(limit=-8)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    stderr = err.getvalue()
    if not problem:
        lines = [ln for ln in stderr.split("\n") if ln.strip()]  # a terminal's lines
        if code not in target.exits:
            problem = f"exit {code} (allowed: {sorted(target.exits)})"
        elif "Traceback" in stderr or "Traceback" in out.getvalue():
            problem = "printed a traceback"
        elif code == 2 and target.one_line and len(lines) != 1:
            problem = f"exit 2 with {len(lines)} stderr lines, not one"
    if problem:
        shown = {k: v[:2000] for k, v in files.items()}
        problem += (f"\nargv: {argv}\nfiles: {shown!r}\nstderr: {stderr[-2000:]}"
                    f"\nstdout: {out.getvalue()[-1000:]}")
    return problem


def _child(spec: str, examples: int, report: Path) -> None:
    target = _load_target(spec)
    import lbcs_ros.cli.main  # noqa: F401 - imported before the memory limit is set

    limit = _vm_bytes() + MEMORY_BYTES
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    signal.signal(signal.SIGALRM, _on_alarm)
    workdir = Path(tempfile.mkdtemp(prefix="lbcs-fuzz-case-"))
    count = 0
    first: list[str] = []

    @settings(max_examples=examples, database=None, derandomize=True, deadline=None,
              phases=(Phase.generate, Phase.shrink), suppress_health_check=list(HealthCheck),
              report_multiple_bugs=False)
    @given(target.files)
    def case(files: dict[str, bytes]) -> None:
        nonlocal count
        count += 1
        problem = run_case(target, files, workdir / "case")
        if problem:
            if not first:
                first.append(problem)
            first[-1] = problem  # the last failure seen is the shrunk one
            raise AssertionError(problem)

    start = time.perf_counter()
    try:
        case()
    except AssertionError:
        pass
    seconds = time.perf_counter() - start
    shutil.rmtree(workdir, ignore_errors=True)
    report.write_text(json.dumps(dataclasses.asdict(FuzzReport(
        count, seconds, first[-1] if first else ""))), encoding="utf-8")


if __name__ == "__main__":
    sys.path.insert(0, str(HERE))
    _child(sys.argv[1], int(sys.argv[2]), Path(sys.argv[3]))
