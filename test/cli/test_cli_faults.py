# SPDX-License-Identifier: Apache-2.0
"""The `lbcs` command line on careless input and hostile places (issue 21, items 10, 11,
12, 15, 16): one line and exit 2, never a traceback, an overwritten input or half a file."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import on_full_disk

from lbcs_ros.cli.main import main
from lbcs_ros.core.integration import CHUNK_STEPS
from lbcs_ros.io.files import read_yaml
from lbcs_ros.io.limits import BYTES_PER_RUN_STEP

pytestmark = pytest.mark.ros_free

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "config" / "scenarios"
EXAMPLE_9_3 = SCENARIOS / "example_9_3.yaml"
LBCS = [sys.executable, "-m", "lbcs_ros.cli.main"]
DISK_FULL = ("No space left on device", "File too large")  # tmpfs, or the rlimit fallback


def lbcs(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """`lbcs ARGV` in this process: (exit code, stdout, stderr); argparse's exit too."""
    capsys.readouterr()
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    assert err.count("\n") == 1 and err.endswith("\n") and "Traceback" not in err, err
    return err.rstrip("\n")


def short_scenario(tmp_path: Path, stem: str = "short", **changes: object) -> Path:
    """Example 9.3 (run for 2 s by `simulate_args`: a second's work), with `changes`."""
    data = read_yaml(EXAMPLE_9_3)
    data.update(changes)
    path = tmp_path / f"{stem}.yaml"
    path.write_text(json.dumps(data, ensure_ascii=False), encoding="utf-8")
    return path


def simulate_args(path: Path) -> list[str]:
    return ["simulate", str(path), "--t-final", "2", "--quiet"]


# --- item 16: usage errors, demo's --timeout ------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["simulate"], ["simulate", "x.yaml", "--dt", "abc"], ["no-such-command"],
    ["bag", "export", "x"], ["sweep", "s.yaml", "--workers", "0"], ["plot", "r.csv"],
    ["demo", "--timeout", "0"], ["demo", "--timeout", "nan"], ["demo", "--timeout", "-5"],
    ["demo", "--timeout", "inf"], ["demo", "--realtime", "--time-scale", "0"],
    ["warm", "--jobs", "0"], ["warm", "--jobs", "two"],
])
def test_a_usage_error_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str],
                                              argv: list[str]) -> None:
    """Before: argparse's usage block and the error, 5-6 lines; --timeout 0|nan|-5 exit 1."""
    code, out, err = lbcs(capsys, *argv)
    line = one_line(err)
    assert code == 2 and out == "", (code, out)
    assert line.startswith("lbcs") and ": error: " in line and line.endswith(" --help)"), line


def test_the_sweep_module_usage_error_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    from lbcs_ros.cli import sweep

    with pytest.raises(SystemExit) as caught:
        sweep.main(["s.yaml", "--chunk", "x"])
    assert caught.value.code == 2
    assert one_line(capsys.readouterr().err).startswith("lbcs sweep: error: argument --chunk")


# --- item 10: demo --logs /dev/null, stdout on a full disk, an ASCII terminal ---------------

def test_demo_logs_that_are_not_a_folder_are_one_line(capsys: pytest.CaptureFixture[str],
                                                      tmp_path: Path) -> None:
    """Before: FileExistsError traceback."""
    code, _, err = lbcs(capsys, "demo", str(EXAMPLE_9_3), "--logs", os.devnull)
    assert code == 2
    assert one_line(err) == f"lbcs demo: --logs {os.devnull}: exists and is not a folder"
    plain = tmp_path / "a_file"
    plain.write_text("")
    code, _, err = lbcs(capsys, "demo", str(EXAMPLE_9_3), "--logs", str(plain / "logs"))
    assert code == 2 and one_line(err).startswith(f"lbcs demo: --logs {plain / 'logs'}: ")


def test_simulate_to_a_full_stdout_is_one_line(tmp_path: Path) -> None:
    """Before: "OSError: [Errno 28]" traceback (and "Exception ignored" at exit)."""
    path = short_scenario(tmp_path)
    with open("/dev/full", "w") as full:
        done = subprocess.run([*LBCS, *simulate_args(path)], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=300)
    assert done.returncode == 2
    assert one_line(done.stderr) == ("lbcs: cannot write the standard output: No space left "
                                     "on device")


def test_a_non_ascii_name_on_an_ascii_terminal_is_escaped(tmp_path: Path) -> None:
    """Before: UnicodeEncodeError traceback with PYTHONIOENCODING=ascii."""
    path = short_scenario(tmp_path, "caf\u00e9", name="caf\u00e9 \u4e16\u754c")
    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    done = subprocess.run([*LBCS, *simulate_args(path)], capture_output=True, timeout=300,
                          env=env)
    assert done.returncode in (0, 1), done.stderr
    assert b"Traceback" not in done.stderr
    assert done.stdout.startswith(b"caf\\xe9 \\u4e16\\u754c: car, "), done.stdout[:80]


# --- item 12: no output over an input; no half-written CSV ----------------------------------

def test_simulate_out_may_not_be_the_scenario(capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path) -> None:
    """Before: `lbcs simulate S.yaml --out S.yaml` replaced the scenario with the CSV."""
    path = short_scenario(tmp_path)
    before = path.read_bytes()
    link = tmp_path / "link.yaml"
    link.symlink_to(path)
    for option in ("--out", "--plot"):
        for out in (path, link, tmp_path / "." / path.name):
            code, stdout, err = lbcs(capsys, *simulate_args(path), option, str(out))
            assert code == 2 and stdout == ""
            assert one_line(err) == (f"lbcs simulate: {option} {out}: is the scenario file; "
                                     "name another file")
    assert path.read_bytes() == before


def test_simulate_out_on_a_full_disk_leaves_no_truncated_csv(tmp_path: Path) -> None:
    """Before: exit 2, but a truncated CSV was left (the file was written in place)."""
    path = short_scenario(tmp_path)
    disk = tmp_path / "disk"
    run = [*LBCS, *simulate_args(path), "--out", str(disk / "run.csv")]
    how, (full, again) = on_full_disk(disk, [run, "free", run], size="1m")
    assert full["returncode"] == 2, (how, full)
    line = one_line(full["stderr"])
    assert line.startswith(f"lbcs simulate: --out {disk / 'run.csv'}: ")
    assert any(reason in line for reason in DISK_FULL), line
    assert full["files"] == []  # neither run.csv nor its temporary file
    assert again["returncode"] in (0, 1), (how, again)
    assert again["files"] == ["run.csv"]


def test_simulate_out_replaces_an_old_csv_whole(capsys: pytest.CaptureFixture[str],
                                                tmp_path: Path) -> None:
    path = short_scenario(tmp_path)
    out = tmp_path / "run.csv"
    out.write_text("old\n")
    out.chmod(0o640)
    code, _, err = lbcs(capsys, *simulate_args(path), "--out", str(out))
    assert code in (0, 1), err
    assert out.read_text().startswith("# lbcs_ros world: ")
    assert out.stat().st_mode & 0o777 == 0o640  # the file's mode is kept
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "short.yaml"]


# --- item 11: a world of 100,000 obstacles ---------------------------------------------------

def test_obstacles_are_drawn_as_collections_not_a_patch_each() -> None:
    """Before: two Circle patches per obstacle (100,000 obstacles: more than 120 s)."""
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lbcs_ros.core.record import Run
    from lbcs_ros.viz.panels import Canvas, draw_world

    rng = np.random.default_rng(3)
    obstacles = [[float(x), float(y), 0.2] for x, y in rng.uniform(-50, 50, (2000, 2))]
    world = {"model": "point_mass", "rule": "detection", "start": [60.0, 60.0, 0.0],
             "target": [70.0, 70.0, 0.5], "robot_radius": 0.5, "landmarks": [],
             "obstacles": obstacles}
    cols = {name: np.zeros(3) for name in ("t", "x", "y", "theta", "v", "w", "steering_angle",
                                           "subsystem", "landmark", "lyapunov", "clearance")}
    run = Run(cols, "timeout", "safe", 0.1, world=world)
    fig, ax = plt.subplots()
    canvas = Canvas.of(run, 400, 400)
    draw_world(ax, canvas)
    assert len(ax.patches) <= 2  # the target (and nothing per obstacle)
    sizes = sorted(len(c.get_offsets()) for c in ax.collections)
    assert sizes == [2000, 2000]
    plt.close(fig)


# --- item 15: Ctrl-C during a compiled run ---------------------------------------------------

CTRL_C_CHILD = r"""
import json, os, sys
from lbcs_ros.cli.main import main
from lbcs_ros.io.files import read_yaml
from lbcs_ros.scenario import load_scenario
source, path = sys.argv[1:]
load_scenario(source, {"integration.t_final": 1.0}).run()  # compiled (or cached) now
data = read_yaml(source)
memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
steps = int(min(3e7, 0.5 * memory / 430))  # tens of seconds of work (430 bytes a step)
data["integration"].update(t_final=steps * data["integration"]["dt"], stop_at_target=False,
                           max_steps=steps)
with open(path, "w") as out:
    json.dump(data, out)  # YAML 1.2 reads JSON
print("ready", flush=True)
sys.exit(main(["simulate", path, "--quiet"]))
"""


def resident_bytes(pid: int) -> int:
    """The resident memory of process `pid` (/proc/PID/statm)."""
    with open(f"/proc/{pid}/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_ctrl_c_during_a_compiled_run_is_honoured_within_a_chunk(tmp_path: Path) -> None:
    """Before: the signal waited for the end of the run (SIGINT at 2 s, exit 130 at 8.8 s;
    here a run of Example 9.3 that goes on after the target: minutes of compiled work).

    Measured in work, not in time, so that load cannot break it: the run writes its table
    row by row (BYTES_PER_RUN_STEP a step), so the child's resident memory says how far it
    got. The signal goes once the table grows (the compiled loop runs); the child's memory
    until it exits stays within a few chunks of what it had then, far from the whole table.
    (A suite whose SIGINT is ignored, as in the background of a script, had the child run to
    the end and exit 0: test/conftest.py gives the children a terminal's SIGINT.)"""
    child = subprocess.Popen([sys.executable, "-c", CTRL_C_CHILD, str(EXAMPLE_9_3),
                              str(tmp_path / "long.json")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env={**os.environ, "LBCS_JIT": "1"})
    chunk = CHUNK_STEPS * BYTES_PER_RUN_STEP
    try:
        assert child.stdout is not None and child.stdout.readline() == "ready\n"
        base = resident_bytes(child.pid)
        while resident_bytes(child.pid) < base + 4 * chunk:  # into the compiled loop
            assert child.poll() is None, child.communicate()[1]
            time.sleep(0.01)
        child.send_signal(signal.SIGINT)
        reached = most = resident_bytes(child.pid)
        while child.poll() is None:
            most = max(most, resident_bytes(child.pid))  # 0 once it has exited
            time.sleep(0.01)
        err = child.communicate()[1]
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 130, err
    assert one_line(err) == "lbcs: interrupted"
    assert most < reached + 10 * chunk, f"the run went on after the signal: {most} B"

