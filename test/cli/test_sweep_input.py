# SPDX-License-Identifier: Apache-2.0
"""`lbcs sweep` on careless or hostile input: one line and exit 2, never a
traceback, lost or doubled rows, debris, or gigabytes before the first run.

The sweeps here are tiny (one or two worlds of Example 8.2 at dt 0.02); the two tests
that need a sweep to be running start a long one and stop it.
"""

from __future__ import annotations

import contextlib
import csv
import os
import re
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_sweep import BASE_8_2, ROOT, write_spec

from lbcs_ros.cli import sweep as cli
from lbcs_ros.io.limits import MAX_RUNS_PER_SWEEP
from lbcs_ros.sweep import spec_record_path, summary_path
from lbcs_ros.sweep.lock import lock_path


def spec_data(**changes: Any) -> dict[str, Any]:
    """2 worlds x 2 gain sets of short Example 8.2 runs."""
    data: dict[str, Any] = {
        "name": "tiny", "base": str(BASE_8_2), "worlds": {"count": 2, "seed": 3},
        "vary": {"landmarks": {"count": 20}, "obstacles": {"count": 8}},
        "gains": {"grid": {"lambda": [0.1, 0.2]}},
        "overrides": {"integration.dt": 0.02, "integration.t_final": 20.0},
    }
    data.update(changes)
    return data


def sweep(*args: str | Path) -> int:
    return cli.main([str(a) for a in args] + ["--workers", "1", "--no-progress"])


def one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def keys(path: Path) -> list[tuple[int, int]]:
    with path.open(newline="", encoding="utf-8") as f:
        return [(int(r["world"]), int(r["gains"])) for r in csv.DictReader(f)]


@contextlib.contextmanager
def running_sweep(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], Path, Path]]:
    """A real `lbcs sweep` child (own process group, 2 workers) that has written its
    first row; far too long to finish while a test talks to it (400 slow worlds)."""
    spec = write_spec(tmp_path, spec_data(
        name="long", worlds={"count": 400, "seed": 5}, gains={"list": [{"lambda": 0.1}]},
        overrides={"integration.t_final": 60.0}))
    out = tmp_path / "long.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "lbcs_ros.cli.sweep", str(spec), "--out", str(out),
         "--workers", "2", "--chunk", "1"], cwd=ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120  # liveness bound, not a measurement
        while not (out.exists() and out.read_text().count("\n") >= 2):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.02)
        yield proc, out, spec
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()


# --- two sweeps on one --out ----------------------------------------------------------------


def test_a_second_sweep_on_a_running_sweeps_out_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with running_sweep(tmp_path) as (proc, out, spec):
        before = out.read_text()
        assert sweep(spec, "--out", out, "--limit-worlds", "1") == 2
        line = one_error_line(capsys.readouterr().err)
        assert f"{out} is being written by another lbcs sweep (pid {proc.pid}" in line, line
        assert out.read_text().startswith(before)  # the refused sweep wrote nothing
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=60) == 130
    assert not lock_path(out).exists()  # the holder removed its lock on the way out


def test_a_lock_file_left_by_a_killed_sweep_does_not_block(tmp_path: Path) -> None:
    spec = write_spec(tmp_path, spec_data(worlds={"count": 1}, gains={"list": [{"lambda": 0.1}]}))
    out = tmp_path / "r.csv"
    lock_path(out).write_text("999999\n")  # SIGKILL leaves the file; the kernel, no lock
    assert sweep(spec, "--out", out) == 0
    assert keys(out) == [(0, 0)] and not lock_path(out).exists()


def test_rows_written_twice_count_once_and_resume_adds_none(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path, spec_data())
    out = tmp_path / "r.csv"
    assert sweep(spec, "--out", out, "--limit-worlds", "1") == 0
    # Two sweeps that shared the file before the lock: every row of world 0 twice.
    text = out.read_text()
    out.write_text(text + "".join(text.splitlines(keepends=True)[1:]))
    capsys.readouterr()
    assert sweep(spec, "--out", out) == 0  # resume: world 1 only
    captured = capsys.readouterr()
    assert f"{out}: 2 rows repeat a (world, gain set) pair" in captured.err
    assert "2 already in" in captured.err and "2 to run" in captured.err
    assert keys(out) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    with summary_path(out).open(newline="", encoding="utf-8") as f:
        assert [int(r["rows"]) for r in csv.DictReader(f)] == [2, 2]
    assert re.search(r"^\*? +lambda=0\.1 +2 ", captured.out, re.M), captured.out


# --- runs per sweep -------------------------------------------------------------------------


@pytest.mark.parametrize(("changes", "field", "numbers"), [
    ({"worlds": {"count": 10**12}, "gains": {"list": [{"lambda": 0.1}]}}, "worlds.count",
     "1000000000000 worlds x 1 gain sets = 1000000000000 runs"),
    ({"worlds": {"count": 1}, "gains": {"grid": {"lambda": [0.1] * 10**4,
                                                 "gamma": [0.05] * 10**4}}},
     "gains.grid", "1 worlds x 100000000 gain sets = 100000000 runs"),
], ids=["1e12 worlds", "1e8 gain sets"])
def test_a_sweep_of_too_many_runs_is_refused_up_front(tmp_path: Path, changes: dict,
                                                      field: str, numbers: str) -> None:
    spec = write_spec(tmp_path, spec_data(**changes))

    def at_most_2_gib() -> None:  # before the fix these grew without bound
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    done = subprocess.run([sys.executable, "-m", "lbcs_ros.cli.sweep", str(spec), "--out",
                           str(tmp_path / "r.csv")], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, preexec_fn=at_most_2_gib)
    assert done.returncode == 2, done.stderr[-2000:]
    line = one_error_line(done.stderr)
    runs = numbers.rsplit(" = ", 1)[1].split()[0]
    assert line == (f"lbcs sweep: {field}: {numbers}, more than the limit of "
                    f"{MAX_RUNS_PER_SWEEP} runs per sweep (pass --max-runs {runs} to run them "
                    "all)")
    assert sorted(os.listdir(tmp_path)) == ["spec.yaml"]


def test_max_runs_lets_a_huge_spec_run_part_of_it(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path, spec_data(worlds={"count": 10**12},
                                          gains={"list": [{"lambda": 0.1}]}))
    out = tmp_path / "r.csv"
    assert sweep(spec, "--out", out, "--max-runs", str(10**12), "--limit-worlds", "1") == 0
    assert "1000000000000" not in capsys.readouterr().err and keys(out) == [(0, 0)]


# --- a name is a name -----------------------------------------------------------------------


@pytest.mark.parametrize("name", ["ABS", "../../escaped", "sub/dir", "a..b", "line\nbreak"])
def test_a_spec_name_that_is_a_path_is_refused(tmp_path: Path, name: str,
                                               monkeypatch: pytest.MonkeyPatch,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    cwd = tmp_path / "a" / "b"
    cwd.mkdir(parents=True)
    monkeypatch.chdir(cwd)
    name = str(tmp_path / "abs" / "x") if name == "ABS" else name
    spec = write_spec(tmp_path, spec_data(name=name, worlds={"count": 1}))
    assert sweep(spec) == 2  # no --out: the results would go to NAME.csv
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith("lbcs sweep: name: must be ") and repr(name) in line, line
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b", "spec.yaml"]


# --- results files that are not UTF-8 -------------------------------------------------------


@pytest.mark.parametrize(("encode", "where"), [
    (lambda text: text.replace(",timeout,", ",timeout\xe9,").encode("latin-1"),
     "byte 0xe9 at offset"),
    (lambda text: text.encode("utf-16"), "byte 0xff at offset 0 (it looks like UTF-16"),
    (lambda text: text.encode() + b"\x00\xff\xfe\x80garbage\n", "byte 0xff at offset"),
], ids=["latin-1 cell", "utf-16", "binary tail"])
def test_a_results_file_that_is_not_utf8_is_one_line(tmp_path: Path, encode: Any, where: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path, spec_data(worlds={"count": 1},
                                          overrides={"integration.dt": 0.02,
                                                     "integration.t_final": 1.0}))
    out = tmp_path / "r.csv"
    assert sweep(spec, "--out", out) == 0
    text = out.read_text()
    assert text.count(",timeout,") == 2  # 1 s runs end by timeout
    out.write_bytes(encode(text))
    capsys.readouterr()
    assert sweep(spec, "--out", out) == 2
    message = one_error_line(capsys.readouterr().err)
    assert message.startswith(f"lbcs sweep: {spec}: --out: {out}: not UTF-8 text: "), message
    assert where in message and "--restart" in message, message
    assert sweep(spec, "--out", out, "--restart") == 0  # the advice works


@pytest.mark.parametrize("which", ["spec", "base"])
@pytest.mark.parametrize("encoding", ["latin-1", "utf-16"])
def test_a_spec_or_base_that_is_not_utf8_is_one_line(tmp_path: Path, which: str,
                                                     encoding: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    base = tmp_path / "base.yaml"
    base.write_bytes(BASE_8_2.read_bytes())
    spec = write_spec(tmp_path, spec_data(base="base.yaml"))
    bad = spec if which == "spec" else base
    # A comment only: the file is valid but for its encoding.
    bad.write_text("# caf\xe9\n" + bad.read_text(encoding="utf-8"), encoding=encoding)
    assert sweep(spec, "--out", tmp_path / "r.csv") == 2
    message = one_error_line(capsys.readouterr().err)
    assert f"{bad}: not UTF-8 text: byte 0x" in message, message
    assert not (tmp_path / "r.csv").exists()


# --- Ctrl-C twice ---------------------------------------------------------------------------


def test_two_quick_ctrl_c_exit_130_with_one_interrupted_line(tmp_path: Path) -> None:
    with running_sweep(tmp_path) as (proc, out, _):
        # As a terminal does: to the whole process group (workers and all), twice; the
        # second lands in the cleanup of the first, or in the pool's exit hook.
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err  # the documented exit (EPILOG, README)
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert len(re.findall("interrupted", err)) == 1, err
    rows = keys(out)
    kept = int(re.search(r"interrupted: (\d+) of 400 runs", err)[1])
    assert len(rows) == kept >= 1 and len(set(rows)) == len(rows)
    assert out.read_text().endswith("\n")  # no row cut in half


# --- advice that works, failures that leave nothing -----------------------------------------


def test_out_naming_a_folder_gives_advice_that_works(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path, spec_data(worlds={"count": 1}, gains={"list": [{"lambda": 0.1}]}))
    folder = tmp_path / "results"
    folder.mkdir()
    assert sweep(spec, "--out", folder) == 2
    line = one_error_line(capsys.readouterr().err)
    assert f"{folder} is a folder" in line, line
    # Follow the advice as a user would: the command it suggests must work.
    suggested = re.search(r"(--restart)|--out (\S+)", line)
    assert suggested, line
    args = ["--out", folder, "--restart"] if suggested[1] else ["--out", suggested[2]]
    assert sweep(spec, *args) == 0, capsys.readouterr().err
    assert folder.is_dir()


def test_a_scheduler_that_fails_leaves_no_debris(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("distributed")
    spec = write_spec(tmp_path, spec_data())
    new = tmp_path / "new" / "r.csv"
    args = ["--scheduler", "tcp://127.0.0.1"]  # no port: refused at once
    assert cli.main([str(spec), "--out", str(new), *args]) == 2
    assert "--scheduler: cannot connect to tcp://127.0.0.1" in one_error_line(
        capsys.readouterr().err)
    assert sorted(os.listdir(tmp_path)) == ["spec.yaml"]  # no OUT.spec.json, lock or folder
    # --restart with a failing scheduler keeps the old results (nothing ran instead).
    old = tmp_path / "old.csv"
    assert sweep(spec, "--out", old, "--limit-worlds", "1") == 0
    files = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    assert cli.main([str(spec), "--out", str(old), "--restart", *args]) == 2
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == files
    assert spec_record_path(old).name in files
