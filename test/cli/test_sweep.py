# SPDX-License-Identifier: Apache-2.0
"""`lbcs sweep`: spec validation, results and summary, resume after interruption, Dask.

The sweeps here are small (a few dozen short runs of Example 8.2's worlds at dt 0.02 and
t_final 40 s, where some runs reach the target and some time out).
"""

from __future__ import annotations

import csv
import io
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from lbcs_ros.cli import sweep as cli
from lbcs_ros.scenario import parse_scenario
from lbcs_ros.sweep import (
    SweepError,
    Task,
    format_table,
    load_spec,
    row_columns,
    run_chunk,
    run_sweep,
    run_task,
    spec_record_path,
    summary_path,
    wilson_interval,
)
from lbcs_ros.sweep.summary import summarise

ROOT = Path(__file__).resolve().parents[2]
BASE_8_2 = ROOT / "config" / "scenarios" / "example_8_2.yaml"
SWEEPS = ROOT / "config" / "sweeps"


def spec_data(**changes: Any) -> dict[str, Any]:
    """A small, fast spec on Example 8.2's base: 8 worlds x 2 gain sets."""
    data: dict[str, Any] = {
        "name": "small",
        "base": str(BASE_8_2),
        "worlds": {"count": 8, "seed": 3},
        "vary": {"landmarks": {"count": 20}, "obstacles": {"count": 8}},
        "gains": {"grid": {"lambda": [0.1, 0.2]}},
        "overrides": {"integration.dt": 0.02, "integration.t_final": 40.0},
    }
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


def write_spec(directory: Path, data: dict[str, Any], name: str = "spec.yaml") -> Path:
    path = directory / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def keys(rows: list[dict[str, Any]]) -> list[tuple[int, int]]:
    return [(int(r["world"]), int(r["gains"])) for r in rows]


class Counting:
    """A chunk function that records the tasks it ran (in-process backend only)."""

    def __init__(self, interrupt_after: int | None = None) -> None:
        self.seen: list[tuple[int, int]] = []
        self.calls = 0
        self.interrupt_after = interrupt_after

    def __call__(self, tasks: list) -> list:
        if self.interrupt_after is not None and self.calls == self.interrupt_after:
            raise KeyboardInterrupt
        self.calls += 1
        self.seen += [t.key for t in tasks]
        return run_chunk(tasks)


# --- spec validation ----------------------------------------------------------------------


BAD_SPECS = [
    ({"base": None}, "base: missing"),
    ({"base": "/nonexistent/scenario.yaml"}, "base: /nonexistent/scenario.yaml: cannot read"),
    ({"worlds": {"count": 0}}, "worlds.count: must be a whole number >= 1"),
    ({"worlds": {"cont": 5}}, "worlds.cont: unknown key (did you mean 'count'?)"),
    ({"worlds": {"count": 5, "seed": -1}}, "worlds.seed: must be a whole number >= 0"),
    ({"gain": {}}, "gain: unknown key (did you mean 'gains'?)"),
    ({"vary": {"landmarks": {"seed": 1}}}, "vary.landmarks.seed: unknown key (seeds come"),
    ({"vary": {"obstacles": {"radius": -1.0}}}, "vary.obstacles.radius: must be > 0"),
    ({"vary": {"obstacles": {"area": [0, 1, 2]}}}, "vary.obstacles.area: must be a list of 4"),
    ({"vary": {"obstacles": {"count": 500, "area": [0, 10, 0, 10]}}},
     "vary.obstacles: none of the first 8 worlds can be placed"),
    ({"vary": {"start_heading": [1.0, 0.0]}}, "vary.start_heading: must be [lo, hi]"),
    ({"vary": {"heading": [0, 1]}}, "vary.heading: unknown key"),
    ({"gains": {"grid": {"lamda": [0.1]}}}, "gains.grid.lamda: unknown gain (did you mean"),
    ({"gains": {"grid": {"lambda": [0.1, -0.1]}}}, "gains.grid.lambda: must be > 0"),
    ({"gains": {"grid": {"lambda": ["fast"]}}}, "gains.grid.lambda[0]: must be a number"),
    ({"gains": {"grid": {"lambda": []}}}, "gains.grid.lambda: must be a non-empty list"),
    ({"gains": {"list": [{"lambda": 0.1}, {"gamma": 0.1}]}}, "gains.list[1]: sets gamma"),
    ({"gains": {"list": [{"lambda": 0.1}, {"lambda": 0.0}]}},
     "gains.list[1].lambda: must be > 0"),
    ({"gains": {"grid": {"lambda": [0.1]}, "list": [{"lambda": 0.1}]}},
     "gains: must have exactly one of grid, list"),
    ({"gains": {"grid": {"integration.mode": ["safe", "fast"]}}},
     "gains.grid.integration.mode: must be one of"),
    ({"overrides": {"integration.dt": -1.0}}, "overrides.integration.dt: must be > 0"),
    ({"overrides": {"integration.mode": "fast"}}, "overrides.integration.mode: must be one of"),
    ({"overrides": {"integration.t_fnal": 3}},
     "overrides.integration.t_fnal: unknown key (did you mean 't_final'?)"),
]


@pytest.mark.parametrize(("changes", "message"), BAD_SPECS,
                         ids=[m.split(":")[0] for _, m in BAD_SPECS])
def test_bad_spec_is_one_line_naming_the_field(tmp_path: Path, changes: dict,
                                               message: str) -> None:
    path = write_spec(tmp_path, spec_data(**changes))
    with pytest.raises(SweepError) as info:
        load_spec(path)
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(message), text


def test_error_in_the_base_is_reported_as_the_base(tmp_path: Path) -> None:
    base = yaml.safe_load(BASE_8_2.read_text())
    base["gains"]["mu"] = -1.0
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    path = write_spec(tmp_path, spec_data(base="base.yaml"))  # relative to the spec file
    with pytest.raises(SweepError, match=r"^base: .*base.yaml: gains.mu: must be > 0"):
        load_spec(path)


def test_bad_spec_on_the_command_line_exits_2_with_one_line(tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]
                                                            ) -> None:
    path = write_spec(tmp_path, spec_data(worlds={"count": "many"}))
    assert cli.main([str(path), "--out", str(tmp_path / "r.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "worlds.count: must be a whole number" in err
    assert not (tmp_path / "r.csv").exists()


def test_not_yaml(tmp_path: Path) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text("name: [unclosed\n", encoding="utf-8")
    with pytest.raises(SweepError, match=r"not valid YAML at line 2"):
        load_spec(path)


def test_shipped_specs_load() -> None:
    sizes = {}
    for path in sorted(SWEEPS.glob("*.yaml")):
        spec = load_spec(path)
        sizes[spec.name] = (spec.world_count, len(spec.gain_sets))
    assert sizes == {"gains_8_2": (1000, 3), "gains_9_4": (1000, 3),
                     "paper_8_2": (1000, 1), "paper_9_4": (1000, 1),
                     "escape_8_2": (1000, 1), "escape_9_4": (1000, 2),
                     "planned_8_2": (1000, 1), "planned_9_4": (1000, 1)}


# --- worlds and gain sets -----------------------------------------------------------------


def test_grid_is_the_cartesian_product_last_key_fastest(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, spec_data(
        gains={"grid": {"lambda": [0.1, 0.2], "gamma": [0.05, 0.5]}})))
    assert [tuple(g.values()) for g in spec.gain_sets] == [
        (0.1, 0.05), (0.1, 0.5), (0.2, 0.05), (0.2, 0.5)]
    assert spec.columns == row_columns(("lambda", "gamma"))


def test_world_depends_on_seed_and_index_only(tmp_path: Path) -> None:
    small = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 3, "seed": 3}), "a.yaml"))
    large = load_spec(write_spec(tmp_path, spec_data(
        worlds={"count": 50, "seed": 3}, gains={"list": [{"gamma": 0.5}]}), "b.yaml"))
    other = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 3, "seed": 4}), "c.yaml"))
    a = parse_scenario(small.task(2, 0).scenario)
    b = parse_scenario(large.task(2, 0).scenario)
    np.testing.assert_array_equal(a.obstacles, b.obstacles)
    np.testing.assert_array_equal(a.landmarks, b.landmarks)
    assert a.gains.gamma != b.gains.gamma
    assert not np.array_equal(a.obstacles, parse_scenario(small.task(1, 0).scenario).obstacles)
    assert not np.array_equal(a.obstacles, parse_scenario(other.task(2, 0).scenario).obstacles)
    # The base file's own seeds are not used.
    base = yaml.safe_load(BASE_8_2.read_text())["obstacles"]["random"]["seed"]
    assert small.task(0, 0).obstacles_seed != base


def test_vary_merges_into_the_base_random_section(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, spec_data(
        vary={"obstacles": {"count": 4, "radius": [0.2, 0.4]}})))
    s = parse_scenario(spec.task(0, 0).scenario)
    assert len(s.obstacles) == 4 and np.all((s.obstacles[:, 2] >= 0.2)
                                            & (s.obstacles[:, 2] <= 0.4))
    assert len(s.landmarks) == 40  # not varied: the base's count, re-seeded
    assert np.all(s.obstacles[:, :2] >= 0.0) and np.all(s.obstacles[:, :2] <= 30.0)


def test_start_heading_is_drawn_in_range_and_recorded(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, spec_data(vary={"start_heading": [-0.5, 0.25]})))
    headings = []
    for i in range(8):
        task = spec.task(i, 1)
        s = parse_scenario(task.scenario)
        assert s.start[2] == task.start_heading
        headings.append(task.start_heading)
    assert all(-0.5 <= h <= 0.25 for h in headings) and len(set(headings)) == 8


def test_unplaceable_world_is_an_invalid_row(tmp_path: Path) -> None:
    # 35 obstacles of radius 1.5-2.5 fit in some of these worlds and not in others.
    spec = load_spec(write_spec(tmp_path, spec_data(
        worlds={"count": 6, "seed": 0},
        vary={"obstacles": {"count": 35, "radius": [1.5, 2.5]}, "landmarks": {"count": 10}},
        overrides={"integration.dt": 0.05, "integration.t_final": 2.0})))
    rows = run_chunk(list(spec.tasks()))
    status = {(r["world"], r["gains"]): r["status"] for r in rows}
    invalid = sorted({w for (w, _), s in status.items() if s == "invalid"})
    assert invalid and len(invalid) < 6
    for r in rows:
        if r["status"] == "invalid":
            assert r["error"].startswith("obstacles.random: placed only")
            assert r["time"] is None and r["reached"] is None
    summary = summarise(rows, ["a", "b"])
    assert [s.invalid for s in summary] == [len(invalid)] * 2
    assert [s.n for s in summary] == [6 - len(invalid)] * 2


def test_a_raising_simulation_is_an_error_row(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    spec = load_spec(write_spec(tmp_path, spec_data()))

    def boom(self: Any, **_: Any) -> None:
        raise FloatingPointError("overflow in\nstep")

    monkeypatch.setattr("lbcs_ros.scenario.model.Scenario.run", boom)
    row = run_task(spec.task(0, 0))
    assert row["status"] == "error"
    assert row["error"].startswith("FloatingPointError: overflow in step (test_sweep.py:")


# --- a sweep and its summary --------------------------------------------------------------


def test_sweep_rows_match_direct_runs_and_summary_is_right(tmp_path: Path) -> None:
    spec_path = write_spec(tmp_path, spec_data())
    spec = load_spec(spec_path)
    out = tmp_path / "r.csv"
    result = run_sweep(spec, out, workers=2, progress=False, log=io.StringIO())
    assert result.complete and result.ran == 16 and result.total == 16
    rows = read_rows(out)
    assert keys(rows) == [(w, g) for w in range(8) for g in range(2)]  # sorted once done
    assert tuple(rows[0]) == spec.columns

    # A few rows against the world built by hand from the documented seed rule.
    base = yaml.safe_load(BASE_8_2.read_text())
    for w, g in [(0, 0), (3, 1), (7, 1)]:
        lm, ob, _ = np.random.SeedSequence(3, spawn_key=(w,)).generate_state(3)
        world = {**base, "landmarks": {"random": {**base["landmarks"]["random"],
                                                  "count": 20, "seed": int(lm)}},
                 "obstacles": {"random": {**base["obstacles"]["random"], "count": 8,
                                          "seed": int(ob)}}}
        scenario = parse_scenario(world, {"integration.dt": 0.02, "integration.t_final": 40.0,
                                          "gains.lambda": [0.1, 0.2][g]})
        direct = scenario.run()
        s = direct.summary()
        row = rows[2 * w + g]
        assert (int(row["landmarks_seed"]), int(row["obstacles_seed"])) == (lm, ob)
        assert float(row["gain.lambda"]) == [0.1, 0.2][g]
        assert row["status"] == direct.status
        assert row["reached"] == str(direct.reached)
        assert int(row["steps"]) == s["steps"] and int(row["switches"]) == s["switches"]
        for col in ("time", "path_length", "closest_approach", "final_distance"):
            assert float(row[col]) == s[col], col

    statuses = {r["status"] for r in rows}
    assert {"reached", "timeout"} <= statuses  # the summary has both kinds to count

    # The summary, recounted from the CSV.
    table = read_rows(summary_path(out))
    assert len(table) == 2
    for g, line in enumerate(table):
        mine = [r for r in rows if int(r["gains"]) == g]
        ok = [r for r in mine if r["status"] == "reached"]
        assert int(line["n"]) == len(mine) == 8
        assert int(line["reached"]) == len(ok)
        assert float(line["success_rate"]) == pytest.approx(len(ok) / 8)
        lo, hi = wilson_interval(len(ok), 8)
        assert float(line["success_low"]) == pytest.approx(lo)
        assert float(line["success_high"]) == pytest.approx(hi)
        assert float(line["stall_rate"]) == pytest.approx(
            sum(r["status"] == "stalled" for r in mine) / 8)
        assert float(line["collision_rate"]) == pytest.approx(
            sum(r["status"] == "collision" for r in mine) / 8)
        assert float(line["mean_time"]) == pytest.approx(
            np.mean([float(r["time"]) for r in ok]))
        assert float(line["mean_path_length"]) == pytest.approx(
            np.mean([float(r["path_length"]) for r in ok]))
    lows = [float(line["success_low"]) for line in table]
    best = [line["best"] == "True" for line in table]
    assert best.count(True) == 1 and lows[best.index(True)] == max(lows)
    text = format_table(result.summary)
    assert "lambda=0.1" in text and "lambda=0.2" in text and "best" in text


def test_command_line_sweep_prints_the_table(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    path = write_spec(tmp_path, spec_data(worlds={"count": 3, "seed": 1}))
    out = tmp_path / "r.csv"
    assert cli.main([str(path), "--out", str(out), "--workers", "1"]) == 0
    captured = capsys.readouterr()
    assert "success [95% CI]" in captured.out and "best (highest success" in captured.out
    assert "3 worlds x 2 gain sets" in captured.err and "runs/s" in captured.err
    assert len(read_rows(out)) == 6 and summary_path(out).exists()
    # Again: nothing to run, the same table.
    assert cli.main([str(path), "--out", str(out), "--workers", "1"]) == 0
    again = capsys.readouterr()
    assert "all 6 runs are in" in again.err
    assert again.out.splitlines()[1:] == captured.out.splitlines()[1:]


# --- resume -------------------------------------------------------------------------------


def test_limit_worlds_then_resume_runs_only_the_rest(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, spec_data()))
    out = tmp_path / "r.csv"
    first = Counting()
    r1 = run_sweep(spec, out, workers=1, limit_worlds=3, chunk_fn=first, progress=False,
                   log=io.StringIO())
    assert r1.complete and sorted(first.seen) == [(w, g) for w in range(3) for g in range(2)]
    before = read_rows(out)

    second = Counting()
    r2 = run_sweep(spec, out, workers=1, chunk_fn=second, progress=False, log=io.StringIO())
    assert r2.done_before == 6 and r2.ran == 10
    assert sorted(second.seen) == [(w, g) for w in range(3, 8) for g in range(2)]
    after = read_rows(out)
    assert sorted(keys(after)) == [(w, g) for w in range(8) for g in range(2)]
    assert after[:6] == before  # the first session's rows, untouched


def test_interrupted_sweep_keeps_finished_chunks_and_resumes(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, spec_data()))
    out = tmp_path / "r.csv"
    stopper = Counting(interrupt_after=3)
    r1 = run_sweep(spec, out, workers=1, chunk=2, chunk_fn=stopper, progress=False,
                   log=io.StringIO())
    assert r1.interrupted and r1.ran == 6 and not summary_path(out).exists()
    kept = read_rows(out)
    assert sorted(keys(kept)) == sorted(stopper.seen)

    rest = Counting()
    r2 = run_sweep(spec, out, workers=1, chunk=2, chunk_fn=rest, progress=False,
                   log=io.StringIO())
    assert r2.complete and r2.done_before == 6
    assert not set(rest.seen) & set(stopper.seen)
    final = keys(read_rows(out))
    assert final == sorted(set(final)) and len(final) == 16


def test_cut_off_last_line_is_dropped_and_rerun(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 3, "seed": 3})))
    out = tmp_path / "r.csv"
    run_sweep(spec, out, workers=1, progress=False, log=io.StringIO())
    text = out.read_text()
    lines = text.splitlines(keepends=True)
    out.write_text("".join(lines[:-1]) + lines[-1][:25])  # killed mid-write
    redo = Counting()
    run_sweep(spec, out, workers=1, chunk_fn=redo, progress=False, log=io.StringIO())
    assert redo.seen == [(2, 1)]
    assert out.read_text() == text


def test_changed_spec_refuses_to_resume_unless_restart(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    spec = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 2, "seed": 3})))
    run_sweep(spec, out, workers=1, progress=False, log=io.StringIO())
    changed = load_spec(write_spec(tmp_path, spec_data(
        worlds={"count": 2, "seed": 3}, gains={"grid": {"lambda": [0.1, 0.3]}})))
    with pytest.raises(SweepError) as info:
        run_sweep(changed, out, workers=1, progress=False, log=io.StringIO())
    assert str(info.value).startswith("--out: ") and "(changed: gains)" in str(info.value)
    assert "\n" not in str(info.value) and "--restart" in str(info.value)
    assert len(read_rows(out)) == 4  # untouched

    again = run_sweep(changed, out, workers=1, restart=True, progress=False, log=io.StringIO())
    assert again.ran == 4 and {r["gain.lambda"] for r in read_rows(out)} == {"0.1", "0.3"}


def test_more_worlds_resumes_and_a_lost_record_refuses(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    small = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 2, "seed": 3})))
    run_sweep(small, out, workers=1, progress=False, log=io.StringIO())
    grown = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 3, "seed": 3})))
    counted = Counting()
    run_sweep(grown, out, workers=1, chunk_fn=counted, progress=False, log=io.StringIO())
    assert sorted(counted.seen) == [(2, 0), (2, 1)]
    spec_record_path(out).unlink()
    with pytest.raises(SweepError, match=r"^--out: .* exists but r.csv.spec.json does not"):
        run_sweep(grown, out, workers=1, progress=False, log=io.StringIO())


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_mid_sweep_then_resume(tmp_path: Path, signum: int) -> None:
    # Unmodified 8.2 runs (dt 0.01) are slow enough to interrupt after a few rows.
    path = write_spec(tmp_path, spec_data(worlds={"count": 40, "seed": 5},
                                          gains={"list": [{"lambda": 0.1}]},
                                          overrides={"integration.t_final": 60.0}))
    out = tmp_path / "r.csv"
    cmd = [sys.executable, "-m", "lbcs_ros.cli.sweep", str(path), "--out", str(out),
           "--workers", "2", "--chunk", "1"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120  # liveness bound, not a measurement
    while not (out.exists() and out.read_text().count("\n") >= 4):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.02)
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted:" in stderr
    kept = keys(read_rows(out))
    assert 3 <= len(kept) < 40 and len(set(kept)) == len(kept)

    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{len(kept)} already in" in done.stderr
    assert re.search(rf"ran {40 - len(kept)} runs in", done.stderr), done.stderr
    final = keys(read_rows(out))
    assert final == [(w, 0) for w in range(40)]


# --- Dask ---------------------------------------------------------------------------------


def test_dask_cluster_on_loopback_gives_the_pool_rows(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    spec = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 6, "seed": 11})))
    pool_out, dask_out = tmp_path / "pool.csv", tmp_path / "dask.csv"
    run_sweep(spec, pool_out, workers=2, chunk=3, progress=False, log=io.StringIO())
    with distributed.LocalCluster(host="127.0.0.1", n_workers=2, threads_per_worker=1,
                                  processes=True, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        workers = list(cluster.scheduler_info["workers"])
        assert len(workers) == 2 and all(w.startswith("tcp://127.0.0.1:") for w in workers)
        log = io.StringIO()
        result = run_sweep(spec, dask_out, scheduler=address, chunk=2, progress=False, log=log)
    assert result.complete and result.workers == 2 and "Dask at tcp://127.0.0.1:" in log.getvalue()
    assert dask_out.read_bytes() == pool_out.read_bytes()
    assert summary_path(dask_out).read_bytes() == summary_path(pool_out).read_bytes()


def test_unreachable_scheduler_is_one_line_naming_the_option() -> None:
    pytest.importorskip("distributed")
    from lbcs_ros.sweep.backends import DaskBackend

    with pytest.raises(SweepError, match=r"^--scheduler: cannot connect to tcp://127.0.0.1:1: "):
        DaskBackend("tcp://127.0.0.1:1", timeout=1.0)  # loopback port 1: nothing listens


# --- parquet ------------------------------------------------------------------------------


def test_parquet_out(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    spec = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 3, "seed": 3})))
    out = tmp_path / "r.parquet"
    stopper = Counting(interrupt_after=2)
    assert run_sweep(spec, out, workers=1, chunk=1, chunk_fn=stopper, progress=False,
                     log=io.StringIO()).interrupted
    assert pq.read_table(out).num_rows == 2  # merged on interrupt too
    run_sweep(spec, out, workers=1, progress=False, log=io.StringIO())
    rows = pq.read_table(out).to_pylist()
    assert keys(rows) == [(w, g) for w in range(3) for g in range(2)]
    assert not (tmp_path / "r.parquet.journal.csv").exists()
    csv_out = tmp_path / "r.csv"
    run_sweep(spec, csv_out, workers=1, progress=False, log=io.StringIO())
    for a, b in zip(rows, read_rows(csv_out), strict=True):
        assert a["status"] == b["status"] and a["time"] == float(b["time"])


def test_parquet_without_pyarrow_falls_back_to_csv(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pyarrow" else real(name, *a))
    spec = load_spec(write_spec(tmp_path, spec_data(worlds={"count": 1, "seed": 3})))
    log = io.StringIO()
    result = run_sweep(spec, tmp_path / "r.parquet", workers=1, progress=False, log=log)
    assert result.out == tmp_path / "r.csv" and len(read_rows(tmp_path / "r.csv")) == 2
    assert "pyarrow is not installed: writing CSV to" in log.getvalue()
    assert not (tmp_path / "r.parquet").exists()


def test_table_marks_the_best_and_says_when_intervals_overlap() -> None:
    def rows(j: int, ok: int, n: int) -> list[dict]:
        return [{"gains": j, "status": "reached" if i < ok else "stalled", "time": 10.0 + j,
                 "path_length": 30.0} for i in range(n)]

    clear = summarise(rows(0, 90, 100) + rows(1, 10, 100), ["a", "b"])
    assert [s.best for s in clear] == [True, False]
    assert clear[1].stall_rate == pytest.approx(0.9)
    assert format_table(clear).splitlines()[-1] == (
        "best (highest success lower bound): gain set 0, a")
    close = summarise(rows(0, 50, 100) + rows(1, 52, 100) + rows(2, 5, 100), ["a", "b", "c"])
    assert [s.best for s in close] == [False, True, False]
    assert format_table(close).splitlines()[-1].endswith(
        "gain set 1, b; its 95% interval overlaps 1 other set")
    assert format_table(close).splitlines()[2].startswith("*  b ")


# --- Wilson interval ----------------------------------------------------------------------


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (score, no continuity correction)
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
    (5, 10, 0.2366, 0.7634),
    (10, 10, 0.7225, 1.0),
])
def test_wilson_known_values(k: int, n: int, lo: float, hi: float) -> None:
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=5e-5)


@given(st.integers(1, 10_000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_is_symmetric_and_contains_the_rate(kn: tuple[int, int]) -> None:
    k, n = kn
    lo, hi = wilson_interval(k, n)
    lo2, hi2 = wilson_interval(n - k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    assert lo == pytest.approx(1.0 - hi2, abs=1e-12) and hi == pytest.approx(1.0 - lo2, abs=1e-12)


def test_wilson_without_trials_is_uninformative() -> None:
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_progress_line_counts_and_estimates() -> None:
    from lbcs_ros.sweep.progress import Progress, format_duration

    stream = io.StringIO()
    bar = Progress(10, done=4, stream=stream, log_every=0.0)
    bar.t0 -= 2.0  # two seconds "elapsed" for 2 runs: 1 run/s, 4 runs to go
    bar.update(2)
    line = stream.getvalue().strip()
    assert line.startswith("[#################...........] 6/10  60%")
    assert "ETA 0:04" in line
    assert format_duration(3725) == "1:02:05" and format_duration(float("nan")) == "--:--"



# --- planned landmarks as a sweep option -----------------------------------------------


def test_planning_spec_key_plans_every_world_and_adds_its_columns(tmp_path: Path) -> None:
    data = spec_data(planning={"spacing": 2.0, "replan": 2}, gains=None,
                     worlds={"count": 3, "seed": 3})
    spec = load_spec(write_spec(tmp_path, data))
    assert spec.planned and spec.columns[-2:] == ("replans", "plan_length")
    assert spec.task(0, 0).scenario["planning"] == {"enabled": True, "spacing": 2.0,
                                                    "replan": 2}
    out = tmp_path / "out.csv"
    result = run_sweep(spec, out, workers=1, progress=False, log=io.StringIO())
    rows = read_rows(out)
    assert [r["status"] for r in rows] == ["reached"] * 3
    assert all(float(r["plan_length"]) > 0 and r["replans"] == "0" for r in rows)
    assert result.summary[0].replans == 0 and result.summary[0].unreachable == 0
    # The spec's hash covers it; the hashes of specs without it are what they were.
    assert spec.spec_hash != load_spec(write_spec(tmp_path, spec_data(gains=None, worlds={
        "count": 3, "seed": 3}), "plain.yaml")).spec_hash
    for name in ("paper_9_4", "escape_8_2"):
        record = ROOT / "bench" / "results" / "sweeps" / f"{name}.csv.spec.json"
        old = json.loads(record.read_text(encoding="utf-8"))["spec_hash"]
        assert load_spec(SWEEPS / f"{name}.yaml").spec_hash == old


def test_planning_spec_errors_name_the_field(tmp_path: Path) -> None:
    with pytest.raises(SweepError, match=r"^planning\.capture: must be > 0"):
        load_spec(write_spec(tmp_path, spec_data(planning={"capture": -1.0})))
    with pytest.raises(SweepError, match=r"^planning: must be a mapping"):
        load_spec(write_spec(tmp_path, spec_data(planning=[1])))


def test_an_unreachable_world_is_its_own_status_outside_the_rate() -> None:
    enclosed = yaml.safe_load((ROOT / "config" / "scenarios" / "enclosed_target.yaml")
                              .read_text(encoding="utf-8"))
    task = Task(0, 0, None, None, 0.0, (), enclosed, "enclosed")
    row = run_task(task)
    assert row["status"] == "unreachable" and "unreachable" in row["error"]
    reached = {**row, "world": 1, "status": "reached", "time": 1.0, "path_length": 1.0,
               "replans": 2}
    (summary,) = summarise([row, reached], ["planned"])
    assert (summary.n, summary.unreachable, summary.success_rate) == (1, 1, 1.0)
    assert (summary.replans, summary.replanned) == (2, 1)
    assert "unreachable" in format_table([summary]).splitlines()[0]
