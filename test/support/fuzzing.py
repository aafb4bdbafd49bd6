# SPDX-License-Identifier: Apache-2.0
"""The one fuzz harness: mutated input files fed to the `lbcs` command line, bounded.

A fuzz test names a target, ``"test/cli/test_foo.py:my_target"`` (a function returning a
`FuzzTarget`: a strategy drawing the files of one case, and the `lbcs` arguments), and
calls `run_fuzz`. That starts ONE child process (this file as a script), which sets an
address-space limit (1 GiB over what it holds after the imports) and runs every case
in-process, through `lbcs_ros.cli.main.main`, under a per-case limit of 10 s of CPU time (a
busy machine must not fail a case) and 60 s of wall time (a read that blocks). A case fails
when the command raises (a traceback), exits with a code outside the target's, prints
"Traceback", prints more than one line on stderr when it exits 2 (bad input gets one
line), runs out of memory or time. The first failure is reported as drawn (no shrinking: a
case near a limit would cost minutes of shrinking in CI); `run_fuzz`
returns a `FuzzReport` with the number of cases, the time, and that failure.

`run_bounded(commands)` runs a few given `lbcs` commands in such a child (a FIFO, an alias
bomb: inputs that hung or ate memory before), returning each `CliResult`.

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
import pickle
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
REPO = HERE.parents[1]
MEMORY_BYTES = 1 << 30
CASE_SECONDS = 10.0  # CPU time: the limit the issue sets per bad input
BLOCKED_SECONDS = 60.0  # wall time: a case that waits (a FIFO) uses no CPU
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclasses.dataclass(frozen=True)
class FuzzTarget:
    """What one fuzz test feeds to `lbcs`.

    `files` draws one case: relative path -> bytes, written into a fresh folder. `argv` is
    the `lbcs` command; ``{dir}`` in an argument is replaced by that folder. `exits` are
    the allowed exit codes; `one_line` asks for at most one stderr line on exit 2.
    `prepare` (optional) runs once in the child before the bounds are set: a warm-up (JIT
    compilation, caches) that must not count against the first case's 10 s and 1 GiB.
    """

    files: st.SearchStrategy[dict[str, bytes]]
    argv: Sequence[str]
    exits: frozenset[int] = frozenset({0, 1, 2})
    one_line: bool = True
    prepare: Callable[[], object] | None = None


@dataclasses.dataclass
class FuzzReport:
    """What the child saw: `cases` run in `seconds`; `failure` describes the first (shrunk)
    failing case (its files, output, traceback), or is empty."""

    cases: int
    seconds: float
    failure: str = ""
    exits: dict[str, int] = dataclasses.field(default_factory=dict)  # exit code -> cases


# --- strategies ------------------------------------------------------------------------------

_TRICKY_NUMBERS: list[Any] = [0, -1, 1, 0.0, -0.0, 1e-300, 1e300, 1e7, 5e-324, 10**400,
                              -(10**30), 2**63, float("nan"), float("inf"), float("-inf"), 0.5]
_TRICKY_TEXT = ["", " ", "~", "null", "yes", "\u00e9", "../../../../etc/passwd", "/dev/zero",
                "[", "{", "*a", "&a", "!!python/object", "x" * 300, "\t", "2026-12-15", "1e999"]


def values() -> st.SearchStrategy[Any]:
    """Any value a YAML file may hold, with the edge cases most likely to break a reader."""
    return _VALUES


def _values() -> st.SearchStrategy[Any]:
    leaf = st.one_of(
        st.sampled_from(_TRICKY_NUMBERS), st.sampled_from(_TRICKY_TEXT), st.none(),
        st.booleans(), st.integers(-(10**6), 10**6),
        st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
    # Flat containers: st.recursive costs more to draw than a case costs to run.
    return st.one_of(leaf, st.lists(leaf, max_size=4),
                     st.dictionaries(st.text(max_size=6), leaf, max_size=3))


_VALUES = _values()  # built once: a strategy is costly to build, cheap to draw from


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


def _copy(data: Any) -> Any:
    return pickle.loads(pickle.dumps(data))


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
        # A huge int (10**400 from an earlier change) overflows a float in / and + 1e-9.
        small = abs(current) < 1e300
        parent[last] = draw(st.sampled_from([
            current * 10**6, -current, current / 10**6 if small else current // 10**6,
            current * 10**300, 0, current + 1e-9 if small else current + 1]))
    elif what == "grow" and isinstance(current, list):
        parent[last] = _copy(current * draw(st.integers(2, 40)))  # no shared items: no
        # aliases in the dump (alias mutations are made in the text)
    elif what == "nest":
        parent[last] = draw(st.sampled_from(([current], {"random": current}, [[current]])))
    elif what == "add" and isinstance(current, dict):
        current[draw(st.one_of(st.sampled_from(_keys(data) or ["x"]),
                               st.text(max_size=8)))] = draw(values())
    elif what == "swap":
        other = draw(st.sampled_from(paths))
        if other[:len(path)] != path and path[:len(other)] != other:  # not a cycle
            node = data
            for part in other:
                node = node[part]
            parent[last] = _copy(node)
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


_SEEDS: dict[bytes, bytes] = {}


def _parsed(seed: bytes) -> Any:
    """A fresh copy of the parsed seed (parsed once; a pickle copy is cheaper than YAML)."""
    if seed not in _SEEDS:
        _SEEDS[seed] = pickle.dumps(yaml.load(seed.decode("utf-8"), Loader=_Loader))
    return pickle.loads(_SEEDS[seed])


@st.composite
def yaml_mutations(draw: st.DrawFn, seed: bytes, max_changes: int = 3) -> bytes:
    """`seed` (a YAML document) with 1..`max_changes` changes to its tree, text or bytes."""
    data = _parsed(seed)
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


def mutated_file(name: str,
                 seeds: Sequence[Path | bytes]) -> st.SearchStrategy[dict[str, bytes]]:
    """One file `name`, a YAML mutation of one of `seeds` (files, or their bytes)."""
    blobs = [s if isinstance(s, bytes) else Path(s).read_bytes() for s in seeds]
    return st.sampled_from(blobs).flatmap(yaml_mutations).map(lambda data: {name: data})


# --- the runner (parent side) ----------------------------------------------------------------


def run_fuzz(target: str, examples: int, timeout: float = 600.0) -> FuzzReport:
    """Run `examples` cases of `target` ("path/to/file.py:function") in one bounded child."""
    with tempfile.TemporaryDirectory(prefix="lbcs-fuzz-") as tmp:
        out = Path(tmp) / "report.json"
        proc = subprocess.run([sys.executable, str(Path(__file__)), target, str(examples),
                               str(out)], env=_child_env(), cwd=REPO, capture_output=True,
                              text=True, timeout=timeout)
        if not out.exists():
            return FuzzReport(0, 0.0, f"the fuzz child died (exit {proc.returncode}):\n"
                              f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
        return FuzzReport(**json.loads(out.read_text(encoding="utf-8")))


# --- the child -------------------------------------------------------------------------------


class _CaseTimeout(BaseException):
    """Raised in a case that used CASE_SECONDS of CPU, or waited BLOCKED_SECONDS."""


def _on_alarm(signum: int, frame: Any) -> None:
    raise _CaseTimeout(signum)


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


@dataclasses.dataclass
class CliResult:
    """One `lbcs` call: its exit code (None if it did not return), output, and `problem`
    ('' if it behaved: an allowed exit, no traceback, one stderr line on exit 2)."""

    code: int | None
    stdout: str
    stderr: str
    problem: str


def run_cli(argv: Sequence[str], exits: frozenset[int] = frozenset({0, 1, 2}),
            one_line: bool = True) -> CliResult:
    """`lbcs argv` in this process, under the per-case alarm (the child's memory limit
    applies when called there)."""
    from lbcs_ros.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    problem = ""
    code: int | None = None
    signal.setitimer(signal.ITIMER_PROF, CASE_SECONDS)
    signal.setitimer(signal.ITIMER_REAL, BLOCKED_SECONDS)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(argv))
            except SystemExit as exc:  # argparse
                code = exc.code if isinstance(exc.code, int) else 2
    except _CaseTimeout as exc:
        problem = (f"used more than {CASE_SECONDS:g} s of CPU" if exc.args[0] == signal.SIGPROF
                   else f"blocked for {BLOCKED_SECONDS:g} s")
    except MemoryError:
        problem = f"needed more than {MEMORY_BYTES >> 20} MiB"
    except BaseException:  # any escape is the failure we look for
        problem = "traceback:\n" + traceback.format_exc(limit=-8)
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
    stderr = err.getvalue()
    if not problem:
        lines = [ln for ln in stderr.split("\n") if ln.strip()]  # a terminal's lines
        if code not in exits:
            problem = f"exit {code} (allowed: {sorted(exits)})"
        elif "Traceback" in stderr or "Traceback" in out.getvalue():
            problem = "printed a traceback"
        elif code == 2 and one_line and len(lines) != 1:
            problem = f"exit 2 with {len(lines)} stderr lines, not one"
    return CliResult(code, out.getvalue(), stderr, problem)


def _clear(workdir: Path, keep: dict[str, bytes]) -> None:
    """An empty case folder but for the files about to be overwritten (a fresh folder per
    case costs more than a case)."""
    workdir.mkdir(parents=True, exist_ok=True)
    tops = {Path(rel).parts[0] for rel in keep}
    for entry in os.scandir(workdir):
        if entry.name in tops and entry.is_file(follow_symlinks=False):
            continue
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(entry.path, ignore_errors=True)
        else:
            os.unlink(entry.path)


def run_case(target: FuzzTarget, files: dict[str, bytes], workdir: Path,
             exits: dict[str, int] | None = None) -> str:
    """Run one case in this process; '' if it behaved, else what went wrong. `exits`
    counts the exit codes seen."""
    _clear(workdir, keep=files)
    for rel, data in files.items():
        (workdir / rel).parent.mkdir(parents=True, exist_ok=True)
        (workdir / rel).write_bytes(data)
    argv = [a.replace("{dir}", str(workdir)) for a in target.argv]
    result = run_cli(argv, target.exits, target.one_line)
    if exits is not None:
        exits[str(result.code)] = exits.get(str(result.code), 0) + 1
    if not result.problem:
        return ""
    shown = {k: v[:2000] for k, v in files.items()}
    return (f"{result.problem}\nargv: {argv}\nfiles: {shown!r}\nstderr: "
            f"{result.stderr[-2000:]}\nstdout: {result.stdout[-1000:]}")


def run_bounded(commands: Sequence[Sequence[str]], timeout: float = 300.0) -> list[CliResult]:
    """Each `lbcs` command of `commands`, in turn, in one child bounded like the fuzz cases
    (1 GiB over its start, 10 s each): for the inputs that hung or ate memory before."""
    with tempfile.TemporaryDirectory(prefix="lbcs-bounded-") as tmp:
        request, report = Path(tmp) / "commands.json", Path(tmp) / "results.json"
        request.write_text(json.dumps([list(c) for c in commands]), encoding="utf-8")
        proc = subprocess.run([sys.executable, str(Path(__file__)), "--commands", str(request),
                               str(report)], env=_child_env(), cwd=REPO, capture_output=True,
                              text=True, timeout=timeout)
        if not report.exists():
            raise AssertionError(f"the bounded child died (exit {proc.returncode}):\n"
                                 f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
        return [CliResult(**r) for r in json.loads(report.read_text(encoding="utf-8"))]


def _child_env() -> dict[str, str]:
    return dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
                NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")


def _bound_this_process() -> None:
    import lbcs_ros.cli.main  # noqa: F401 - imported before the memory limit is set

    limit = _vm_bytes() + MEMORY_BYTES
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    signal.signal(signal.SIGALRM, _on_alarm)
    signal.signal(signal.SIGPROF, _on_alarm)


def _commands_child(request: Path, report: Path) -> None:
    _bound_this_process()
    results = [dataclasses.asdict(run_cli(c)) for c in json.loads(request.read_text("utf-8"))]
    report.write_text(json.dumps(results), encoding="utf-8")


def _child(spec: str, examples: int, report: Path) -> None:
    target = _load_target(spec)
    if target.prepare is not None:
        target.prepare()
    _bound_this_process()
    workdir = Path(tempfile.mkdtemp(prefix="lbcs-fuzz-case-"))
    count = 0
    first: list[str] = []
    exits: dict[str, int] = {}

    @settings(max_examples=examples, database=None, derandomize=True, deadline=None,
              phases=(Phase.generate,), suppress_health_check=list(HealthCheck),
              report_multiple_bugs=False)
    @given(target.files)
    def case(files: dict[str, bytes]) -> None:
        nonlocal count
        count += 1
        problem = run_case(target, files, workdir / "case", exits)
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
    except Exception as exc:  # hypothesis' own (Flaky: a failure that did not repeat)
        first.append(first[-1] if first else f"{type(exc).__name__}: {exc}")
    seconds = time.perf_counter() - start
    shutil.rmtree(workdir, ignore_errors=True)
    report.write_text(json.dumps(dataclasses.asdict(FuzzReport(
        count, seconds, first[-1] if first else "", exits))), encoding="utf-8")


if __name__ == "__main__":
    sys.path.insert(0, str(HERE))
    if sys.argv[1] == "--commands":
        _commands_child(Path(sys.argv[2]), Path(sys.argv[3]))
    else:
        _child(sys.argv[1], int(sys.argv[2]), Path(sys.argv[3]))
