# SPDX-License-Identifier: Apache-2.0
"""`lbcs sweep` at a service that is no Dask scheduler, with a sweep larger than memory,
and with more workers than there is work (issue 21, items 7, 11, 16)."""

from __future__ import annotations

import contextlib
import json
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from lbcs_ros.cli import sweep as cli
from lbcs_ros.sweep import backends
from lbcs_ros.sweep.backends import available_cores, local_workers

pytestmark = pytest.mark.ros_free

ROOT = Path(__file__).resolve().parents[2]
BASE_8_2 = ROOT / "config" / "scenarios" / "example_8_2.yaml"


def write_spec(tmp_path: Path, count: str = "2") -> Path:
    """A spec of `count` (as written in the file) tiny Example 8.2 worlds."""
    path = tmp_path / "spec.yaml"
    path.write_text(json.dumps({
        "name": "tiny", "base": str(BASE_8_2), "worlds": {"count": "COUNT", "seed": 3},
        "vary": {"landmarks": {"count": 20}, "obstacles": {"count": 8}},
        "gains": {"grid": {"lambda": [0.1]}},
        "overrides": {"integration.dt": 0.02, "integration.t_final": 2.0},
    }).replace('"COUNT"', count))
    return path


def one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@contextlib.contextmanager
def tcp_service(banner: bytes | None) -> Iterator[str]:
    """A TCP server of our own on 127.0.0.1 that sends `banner` on each connection (None:
    stays silent) and keeps it open; yields its tcp:// address."""
    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(0.2)
    kept: list[socket.socket] = []
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            if banner is not None:
                conn.sendall(banner)
            kept.append(conn)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(timeout=5)
        for conn in kept:
            conn.close()
        server.close()


@pytest.mark.parametrize("banner", [b"SSH-2.0-OpenSSH_9.2p1 Debian-2\r\n",
                                    b"220 smtp.example ESMTP ready\r\n",
                                    b"HTTP/1.1 400 Bad Request\r\n\r\n"])
def test_a_scheduler_that_sends_a_banner_is_one_line(tmp_path: Path, banner: bytes,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """Before: `_ArrayMemoryError: Unable to allocate 2.82 EiB` (the banner read as a length)."""
    spec = write_spec(tmp_path)
    with tcp_service(banner) as address:
        code = cli.main([str(spec), "--scheduler", address, "--out", str(tmp_path / "r.csv"),
                         "--no-progress"])
    line = one_line(capsys.readouterr().err)
    assert code == 2
    assert line.startswith(f"lbcs sweep: {spec}: --scheduler: {address} is not a Dask "
                           f"scheduler (it sent '{banner[:8].decode()}"), line
    assert not (tmp_path / "r.csv").exists()


def test_a_silent_scheduler_times_out_in_one_line(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Before: hung for more than 100 s (distributed waits for the handshake for ever)."""
    monkeypatch.setattr(backends, "SCHEDULER_TIMEOUT", 1.0)
    spec = write_spec(tmp_path)
    with tcp_service(None) as address:
        started = time.monotonic()
        code = cli.main([str(spec), "--scheduler", address, "--out", str(tmp_path / "r.csv"),
                         "--no-progress"])
        elapsed = time.monotonic() - started
    assert code == 2
    assert one_line(capsys.readouterr().err) == (
        f"lbcs sweep: {spec}: --scheduler: {address} sent nothing within 1 s (a Dask scheduler "
        "answers at once): is it a Dask scheduler?")
    assert elapsed < 60  # bounded by the timeout, not by distributed's patience
    assert not (tmp_path / "r.csv").exists()


def test_a_real_scheduler_passes_the_probe() -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(host="127.0.0.1", n_workers=0, processes=True,
                                  dashboard_address=None) as cluster:
        backends.probe_scheduler(cluster.scheduler_address, 10.0)


def test_a_sweep_larger_than_memory_is_refused_before_any_task(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Before: `worlds.count: 1e12` with `--max-runs 1e15` grew to 1.7 GB in 120 s
    without starting a run."""
    spec = write_spec(tmp_path, count="1e12")
    for extra in ([], ["--dry-run"]):
        code = cli.main([str(spec), "--max-runs", "1e15", "--workers", "1",
                         "--no-progress", "--out", str(tmp_path / "r.csv"), *extra])
        line = one_line(capsys.readouterr().err)
        assert code == 2
        assert line.startswith(f"lbcs sweep: {spec}: worlds.count: 1,000,000,000,000 runs' "
                               "tasks would hold about "), line
        assert "GiB of memory; run fewer at a time (--limit-worlds N" in line
    assert not (tmp_path / "r.csv").exists()


def test_worlds_count_in_exponent_form_is_a_count(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path, count="2e0")
    assert cli.main([str(spec), "--dry-run", "--out", str(tmp_path / "r.csv")]) == 0
    assert capsys.readouterr().out.startswith("tiny: 2 runs (2 worlds x 1 gain sets)")


def test_workers_are_bounded_by_the_cores_and_the_work() -> None:
    """Before: `--workers 1000` started a process per chunk."""
    cores = available_cores()
    assert local_workers(1000, 3) == min(3, cores)
    assert local_workers(1000, 10**6) == cores
    assert local_workers(None, 1) == 1
    assert local_workers(2, 10**6) == min(2, cores)


def test_sweep_with_1000_workers_uses_at_most_the_cores(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    spec = write_spec(tmp_path)
    code = cli.main([str(spec), "--workers", "1000", "--no-progress", "--out",
                     str(tmp_path / "r.csv")])
    err = capsys.readouterr().err
    assert code == 0, err
    n = min(2, available_cores())
    assert f"lbcs sweep: --workers 1000: {n} processes (at most the cores" in err
    where = "this process" if n == 1 else f"{n} local processes"
    assert f"to run on {where}, 1 per chunk" in err


def test_sweep_out_may_not_be_the_spec_or_its_base(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """Before: `--out SPEC.yaml --restart` deleted the spec (it was taken for old results)."""
    spec = write_spec(tmp_path)
    before = spec.read_bytes()
    for out in (spec, BASE_8_2):
        code = cli.main([str(spec), "--out", str(out), "--restart", "--workers", "1",
                         "--no-progress"])
        line = one_line(capsys.readouterr().err)
        assert code == 2 and line.startswith(f"lbcs sweep: --out {out}: "), line
        assert line.endswith(", an input of the sweep; name another file"), line
    out = tmp_path / "spec.yaml.csv"  # results beside the spec are fine
    assert cli.main([str(spec), "--out", str(out), "--dry-run"]) == 0
    assert spec.read_bytes() == before


# A parent with a Python SIGINT handler (as `lbcs sweep` has), Ctrl-C to its whole process
# group while its pool's forkserver and workers start, then the first chunk's result.
CTRL_C_AT_START = """
import os, signal, threading
from lbcs_ros.sweep.backends import PoolBackend
signal.signal(signal.SIGINT, lambda signum, frame: None)
for delay in (0.0, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6):
    threading.Timer(delay, os.killpg, (0, signal.SIGINT)).start()
print("rows", next(iter(PoolBackend(2).run(len, [[1], [2]]))), flush=True)
"""


def test_pool_workers_starting_up_take_a_ctrl_c_without_a_traceback() -> None:
    """Issue 21 (a sweep's Ctrl-C under load): the workers ignored SIGINT only once their
    initializer ran, after the forkserver's start and their imports; a Ctrl-C before that
    was a KeyboardInterrupt traceback in them (and a broken pool)."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", CTRL_C_AT_START], cwd=ROOT, timeout=120,
                          capture_output=True, text=True, start_new_session=True)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert done.stdout.strip() == "rows 1", done.stdout
