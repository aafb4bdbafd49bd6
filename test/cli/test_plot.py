# SPDX-License-Identifier: Apache-2.0
"""lbcs_ros.viz and `lbcs plot`: every panel, the files, the data drawn, decimation, errors."""

from __future__ import annotations

import argparse
import math
import os
import re
import struct
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from lbcs_ros.cli import plot as cli_plot
from lbcs_ros.core.record import Run
from lbcs_ros.core.switching import DetectionRegion, DetectionRule
from lbcs_ros.scenario import load_scenario, parse_scenario
from lbcs_ros.viz import (
    PANELS,
    PlotError,
    default_panels,
    load_run,
    minmax_indices,
    path_indices,
    plot_run,
    points_drawn,
    render,
)
from lbcs_ros.viz.loading import read_csv

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
SMALL = (6.0, 5.0)  # inches; with dpi 50 a 300 x 250 PNG, quick to draw
DPI = 50


def _csv_round_trip(run: Run, path: Path) -> Run:
    with path.open("w", encoding="utf-8") as out:
        run.to_csv(out)
    return read_csv(path)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Run]:
    """Short runs of four examples, each written to CSV and read back."""
    d = tmp_path_factory.mktemp("runs")
    short = {"pm_detection": ("example_8_2", 4.5), "pm_hierarchical": ("example_7_2", 40.0),
             "car_detection": ("example_9_4", 60.0), "car_hierarchical": ("example_9_3", 20.0)}
    return {key: _csv_round_trip(load_scenario(SCENARIOS / f"{name}.yaml").run(t_final=t),
                                 d / f"{key}.csv")
            for key, (name, t) in short.items()}


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def svg_size(path: Path) -> tuple[str, str]:
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg")
    return root.attrib["width"], root.attrib["height"]


def lines_with_gid(fig: Figure, prefix: str) -> list[Line2D]:
    return [ln for ax in fig.get_axes() for ln in ax.get_lines()
            if (ln.get_gid() or "").startswith(prefix)]


def nan_runs(values: np.ndarray) -> list[np.ndarray]:
    """Split a line's data at its NaNs."""
    values = np.asarray(values, dtype=float)
    cuts = np.flatnonzero(np.isnan(values))
    parts = (part[~np.isnan(part)] for part in np.split(values, cuts))
    return [part for part in parts if len(part)]


# --- every panel, every kind of run, valid files of the asked size -----------------------


CASES = [(key, panel) for key in ("pm_detection", "pm_hierarchical", "car_detection",
                                  "car_hierarchical")
         for panel in PANELS if panel != "detection" or key.endswith("detection")]


@pytest.mark.parametrize(("key", "panel"), CASES)
def test_every_panel_renders_to_a_png_of_the_asked_size(runs: dict[str, Run], key: str,
                                                        panel: str, tmp_path: Path) -> None:
    out = plot_run(runs[key], tmp_path / f"{panel}.png", panels=[panel], size=SMALL, dpi=DPI)
    assert png_size(out) == (300, 250)


@pytest.mark.parametrize("key", ["pm_detection", "car_detection", "car_hierarchical"])
def test_all_panels_to_svg(runs: dict[str, Run], key: str, tmp_path: Path) -> None:
    out = plot_run(runs[key], tmp_path / "all.svg", panels=["all"], size=(8.0, 7.0))
    assert svg_size(out) == ("576pt", "504pt")  # 72 pt per inch
    assert out.read_text(encoding="utf-8").count("<path") > 50


def test_default_size_png_matches_figure_size(runs: dict[str, Run], tmp_path: Path) -> None:
    run = runs["car_detection"]
    fig = render(run)
    w, h = fig.get_size_inches()
    out = plot_run(run, tmp_path / "default.png")
    assert png_size(out) == (round(w * 100), round(h * 100))


def test_default_panels_fit_the_rule(runs: dict[str, Run]) -> None:
    assert default_panels(runs["pm_detection"]) == PANELS
    assert default_panels(runs["car_hierarchical"]) == ("trajectory", "lyapunov", "velocity")
    fig = render(runs["car_detection"], ["all"], size=SMALL, dpi=DPI)
    titles = " ".join(ax.get_title() for ax in fig.get_axes())
    for fig_number in ("3a", "Figs. 6, 11", "3b", "9b-c"):
        assert fig_number in titles
    fig = render(runs["car_hierarchical"], ["all"], size=SMALL, dpi=DPI)
    assert "Figs. 6, 11" not in " ".join(ax.get_title() for ax in fig.get_axes())


# --- what is drawn is the run ------------------------------------------------------------


@pytest.mark.parametrize("key", ["pm_detection", "car_detection"])
def test_trajectory_lines_are_the_runs_path_by_subsystem(runs: dict[str, Run],
                                                         key: str) -> None:
    run = runs[key]
    fig = render(run, ["trajectory"])  # a few hundred rows: far below the budget
    x, y, sub = run["x"], run["y"], run["subsystem"]
    covered = np.zeros(len(run), dtype=bool)
    lines = lines_with_gid(fig, "path:")
    assert {int(ln.get_gid().split(":")[1]) for ln in lines} == set(np.unique(sub).tolist())
    for line in lines:
        p = int(line.get_gid().split(":")[1])
        for xs, ys in zip(nan_runs(line.get_xdata()), nan_runs(line.get_ydata()),
                          strict=True):
            start = int(np.flatnonzero((x == xs[0]) & (y == ys[0]))[0])
            stop = start + len(xs)
            np.testing.assert_array_equal(xs, x[start:stop])
            np.testing.assert_array_equal(ys, y[start:stop])
            # Every sample but the joining last one belongs to subsystem p.
            assert np.all(sub[start:stop - 1] == p) or len(xs) == 1
            assert stop == len(run) or sub[stop - 1] != p  # joined to the next interval
            covered[start:stop] = True
    assert covered.all()
    colors = {ln.get_color() if isinstance(ln.get_color(), str) else tuple(ln.get_color())
              for ln in lines}
    assert len(colors) == len(lines)  # one colour per subsystem


def test_lyapunov_lines_are_the_runs_values_per_interval(runs: dict[str, Run]) -> None:
    run = runs["pm_detection"]
    fig = render(run, ["lyapunov"])
    t, lyap = run["t"], run["lyapunov"]
    drawn = 0
    for line in lines_with_gid(fig, "lyapunov:"):
        p = int(line.get_gid().split(":")[1])
        for ts, ls in zip(nan_runs(line.get_xdata()), nan_runs(line.get_ydata()),
                          strict=True):
            idx = np.searchsorted(t, ts)
            np.testing.assert_array_equal(t[idx], ts)
            np.testing.assert_array_equal(lyap[idx], ls)
            assert np.all(run["subsystem"][idx] == p)  # never drawn across a switch
            drawn += len(ts)
    assert drawn == len(run)
    switches = [c for ax in fig.get_axes() for c in ax.collections if c.get_gid() == "switches"]
    assert len(switches) == 1
    assert len(switches[0].get_segments()) == np.count_nonzero(np.diff(run["subsystem"]))


def test_lyapunov_axis_is_logarithmic_only_across_decades(runs: dict[str, Run]) -> None:
    run = runs["car_hierarchical"]
    span = run["lyapunov"].max() / run["lyapunov"].min()
    assert span > 100 and render(run, ["lyapunov"]).get_axes()[0].get_yscale() == "log"
    flat = Run({**run.columns, "lyapunov": np.linspace(2.0, 1.0, len(run))}, run.status,
               run.mode, run.dt, world=run.world)
    assert render(flat, ["lyapunov"]).get_axes()[0].get_yscale() == "linear"


def test_velocity_panel_draws_speed_and_steering_limit(runs: dict[str, Run]) -> None:
    pm = runs["pm_hierarchical"]
    fig = render(pm, ["velocity"])
    (speed,) = lines_with_gid(fig, "speed")
    np.testing.assert_allclose(speed.get_ydata(), np.hypot(pm["v"], pm["w"]))
    car = runs["car_detection"]
    fig = render(car, ["velocity"])
    (steer,) = lines_with_gid(fig, "steering")
    np.testing.assert_array_equal(steer.get_ydata(), car["steering_angle"])
    phi_max = car.world["car"]["phi_max"]
    limits = [ln for ax in fig.get_axes() for ln in ax.get_lines()
              if len(set(ln.get_ydata())) == 1 and abs(ln.get_ydata()[0]) == phi_max]
    assert len(limits) == 2  # +-phi_max
    assert {ln.get_gid() for ln in lines_with_gid(fig, "")} >= {"v", "w", "steering", "theta"}


def test_detection_snapshot_shows_the_detected_set_and_action(runs: dict[str, Run]) -> None:
    run = runs["car_detection"]
    world = run.world
    rule = DetectionRule(np.asarray(world["landmarks"])[:, :2], tuple(world["target"][:2]),
                         DetectionRegion(world["detection"]["range"],
                                         world["detection"]["half_angle"]), 1.0)
    # The first step that detects two or more: the panel must show the whole set M.
    row = next(i for i in np.flatnonzero(run["subsystem"] > 0)
               if np.count_nonzero(rule.detected(run["x"][i], run["y"][i])) >= 2)
    t = float(run["t"][row])
    fig = render(run, ["detection"], at=[t])
    legend = fig.get_axes()[0].get_legend()
    (label,) = [tx.get_text() for tx in legend.get_texts() if tx.get_text().startswith("t =")]
    n = len(world["landmarks"])
    ids = np.flatnonzero(rule.detected(run["x"][row], run["y"][row]))
    names = ", ".join("T" if i == n else str(i + 1) for i in ids)  # p = id + 1
    action = int(run["landmark"][row])
    assert label == f"t = {t:g} s: M = {{{names}}}, action {action + 1}"
    assert action in ids


def test_hierarchical_landmarks_are_numbered_by_rank(tmp_path: Path) -> None:
    data = {"model": "point_mass", "rule": "hierarchical", "start": [0.0, 0.0, 0.0],
            "target": {"position": [0.8, 0.6], "radius": 0.1}, "robot_radius": 0.02,
            # listed far-first: the rule (8) ranks them the other way round
            "landmarks": [[0.6, 0.4, 0.03], [0.2, 0.1, 0.03], [0.4, 0.3, 0.03]],
            "obstacles": [], "gains": {"alpha": 0.05, "gamma": 3e-5},
            "integration": {"dt": 0.1, "t_final": 50.0}}
    run = parse_scenario(data).run()
    fig = render(run, ["trajectory"])
    labels = {tx.get_text(): tx.xy for tx in fig.get_axes()[0].texts}
    assert labels["1"][0] == pytest.approx(0.2 + 0.7 * 0.03)
    assert labels["3"][0] == pytest.approx(0.6 + 0.7 * 0.03)


def test_zoom_sets_the_spatial_limits_only(runs: dict[str, Run]) -> None:
    fig = render(runs["car_detection"], zoom=(14.0, 27.0, 12.0, 27.0))
    spatial = [ax for ax in fig.get_axes() if ax.get_xlabel() == "x [m]"]
    assert len(spatial) == 2
    for ax in spatial:
        assert ax.get_xlim() == (14.0, 27.0) and ax.get_ylim() == (12.0, 27.0)
    for bad in [(1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0, math.inf)]:
        with pytest.raises(PlotError, match="zoom: must be"):
            render(runs["car_detection"], zoom=bad)


def test_collision_point_is_marked(tmp_path: Path) -> None:
    run = load_scenario(SCENARIOS / "example_7_2.yaml").run(mode="paper")
    assert run.collision is not None
    (mark,) = lines_with_gid(render(run, ["trajectory"]), "collision")
    assert (mark.get_xdata()[0], mark.get_ydata()[0]) == (run.collision.x, run.collision.y)
    from_csv = _csv_round_trip(run, tmp_path / "c.csv")  # the CSV keeps only the status
    (mark,) = lines_with_gid(render(from_csv, ["trajectory"]), "collision")
    assert mark.get_xdata()[0] == from_csv["x"][-1]


# --- decimation --------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(values=st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=3000),
       buckets=st.integers(1, 200))
def test_minmax_keeps_every_buckets_extremes_and_the_ends(values: list[float],
                                                          buckets: int) -> None:
    y = np.asarray(values)
    idx = minmax_indices(y, buckets)
    assert np.all(np.diff(idx) > 0)
    assert idx[0] == 0 and idx[-1] == len(y) - 1
    assert len(idx) <= max(2 * buckets + 2, len(y) if len(y) <= 2 * buckets else 0)
    assert y[idx].min() == y.min() and y[idx].max() == y.max()
    if len(y) > 2 * buckets:
        k = -(-len(y) // buckets)
        kept = set(idx.tolist())
        for start in range(0, len(y), k):
            chunk = y[start:start + k]
            assert {float(v) for v in y[sorted(i for i in kept if start <= i < start + k)]} >= {
                float(chunk.min()), float(chunk.max())}


def test_a_one_step_spike_survives_decimation() -> None:
    y = np.zeros(100_000)
    y[54_321] = 7.0
    y[12_345] = -3.0
    idx = minmax_indices(y, 500)
    assert len(idx) <= 1002 and {54_321, 12_345, 0, 99_999} <= set(idx.tolist())


def test_path_decimation_bounds_points_and_keeps_ends_and_extent() -> None:
    s = np.linspace(0.0, 40.0 * math.pi, 200_000)
    x, y = s * np.cos(s), s * np.sin(s)  # a spiral much longer than the axes is wide
    idx = path_indices(x, y, 400, 400)
    assert len(idx) <= 2 * (400 + 400)
    assert idx[0] == 0 and idx[-1] == len(x) - 1
    cell = (x.max() - x.min()) / 800
    assert x[idx].max() == pytest.approx(x.max(), abs=2 * cell)
    assert y[idx].min() == pytest.approx(y.min(), abs=2 * cell)
    assert len(path_indices(x[:500], y[:500], 400, 400)) == 500  # short: untouched


def test_a_long_run_draws_a_bounded_number_of_points(runs: dict[str, Run]) -> None:
    base = runs["car_detection"]
    n = 100_000
    cols = {k: np.resize(v, n) for k, v in base.columns.items()}
    cols["t"] = np.arange(n) * 0.01
    cols["x"] = np.linspace(3.0, 25.0, n)
    cols["y"] = np.linspace(2.0, 25.0, n)
    cols["steering_angle"] = np.zeros(n)
    cols["steering_angle"][77_777] = 1.5  # one step past phi_max
    run = Run(cols, "timeout", "safe", 0.01, world=base.world)
    fig = render(run, ["all"], size=(14.0, 12.0), dpi=100)
    total, most = points_drawn(fig)
    assert most <= 2 * (1400 + 1200) + 4 * int(np.count_nonzero(np.diff(cols["subsystem"])))
    assert total < 40_000
    (steer,) = lines_with_gid(fig, "steering")
    assert steer.get_ydata().max() == 1.5 and 77_777 * 0.01 in steer.get_xdata()


# --- edge cases --------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "overrides"), [
    ("example_7_2", {"landmarks": []}),                            # no landmarks
    ("example_9_2", {}),                                           # no obstacles (car)
    ("example_8_2", {"landmarks": [], "obstacles": []}),           # detection, target only
])
def test_worlds_without_landmarks_or_obstacles(name: str, overrides: dict[str, object],
                                               tmp_path: Path) -> None:
    run = load_scenario(SCENARIOS / f"{name}.yaml", overrides).run(t_final=5.0)
    run = _csv_round_trip(run, tmp_path / "run.csv")
    out = plot_run(run, tmp_path / "all.png", panels=["all"], size=SMALL, dpi=DPI)
    assert png_size(out) == (300, 250)


@pytest.mark.parametrize("key", ["pm_detection", "car_detection", "car_hierarchical"])
def test_a_single_row_run(runs: dict[str, Run], key: str, tmp_path: Path) -> None:
    one = runs[key]
    run = Run({k: v[:1] for k, v in one.columns.items()}, "timeout", one.mode, one.dt,
              world=one.world)
    run = _csv_round_trip(run, tmp_path / "one.csv")
    assert len(run) == 1
    assert png_size(plot_run(run, tmp_path / "one.png", ["all"], size=SMALL, dpi=DPI)) == (
        300, 250)


def test_a_run_without_a_world(runs: dict[str, Run], tmp_path: Path) -> None:
    one = runs["car_hierarchical"]
    run = Run(dict(one.columns), one.status, "", one.dt)
    out = plot_run(run, tmp_path / "bare.svg", size=SMALL)
    assert svg_size(out) == ("432pt", "360pt")
    with pytest.raises(PlotError, match="only for the detection rule"):
        render(run, ["detection"])


# --- errors ------------------------------------------------------------------------------


def _one_line(exc: pytest.ExceptionInfo[PlotError]) -> str:
    text = str(exc.value)
    assert "\n" not in text and text
    return text


def test_plot_run_errors_are_one_line(runs: dict[str, Run], tmp_path: Path) -> None:
    run = runs["pm_hierarchical"]
    cases = [
        ({"out": tmp_path / "a.png", "panels": ["trajectroy"]}, "unknown panel 'trajectroy'"),
        ({"out": tmp_path / "a.pdf"}, "unknown figure format '.pdf'"),
        ({"out": tmp_path / "a"}, "unknown figure format no extension"),
        ({"out": tmp_path / "no" / "dir" / "a.png"}, "cannot write: no folder"),
        ({"out": tmp_path / "a.png", "panels": ["detection"]}, "only for the detection rule"),
        ({"out": tmp_path / "a.png", "at": [1.0]}, "at: snapshot times are for the detection"),
    ]
    for kwargs, message in cases:
        with pytest.raises(PlotError) as exc:
            plot_run(run, **kwargs)  # type: ignore[arg-type]
        assert message in _one_line(exc)
    empty = Run({k: v[:0] for k, v in run.columns.items()}, "timeout", "safe", 0.1)
    with pytest.raises(PlotError) as exc:
        plot_run(empty, tmp_path / "a.png")
    assert "no rows" in _one_line(exc)
    with pytest.raises(PlotError) as exc:
        plot_run(runs["pm_detection"], tmp_path / "a.png", at=[1e6])
    assert "outside the run" in _one_line(exc)
    assert not (tmp_path / "a.png").exists()


def _cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="lbcs")
    cli_plot.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return int(args.func(args))


def test_cli_writes_the_figure(runs: dict[str, Run], tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "run.csv"
    with csv.open("w", encoding="utf-8") as out:
        runs["car_detection"].to_csv(out)
    fig = tmp_path / "fig.png"
    assert _cli(["plot", str(csv), "--out", str(fig), "--panel", "trajectory", "detection",
                 "--at", "10,40,55", "--title", "T", "--size", "8x6", "--dpi", "50",
                 "--zoom", "0,30,0,30"]) == 0
    assert png_size(fig) == (400, 300)
    assert capsys.readouterr().err == ""


def test_cli_bad_input_is_exit_2_with_one_line(runs: dict[str, Run], tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str],
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    csv = tmp_path / "run.csv"
    with csv.open("w", encoding="utf-8") as out:
        runs["pm_hierarchical"].to_csv(out)
    garbage = tmp_path / "garbage.csv"
    garbage.write_text("t,x\n1,2\n", encoding="utf-8")
    bag = tmp_path / "bag"
    bag.mkdir()
    monkeypatch.setitem(sys.modules, "lbcs_ros.bag.export", None)  # not importable
    png = str(tmp_path / "f.png")
    cases = [
        ([str(tmp_path / "missing.csv"), "--out", png], "no such file"),
        ([str(garbage), "--out", png], "not an lbcs run"),
        ([str(csv), "--out", png, "--panel", "speed"], "unknown panel 'speed'"),
        ([str(csv), "--out", png, "--panel", "detection"], "only for the detection rule"),
        ([str(csv), "--out", str(tmp_path / "f.jpg")], "unknown figure format '.jpg'"),
        ([str(csv), "--out", str(tmp_path / "x" / "f.png")], "cannot write"),
        ([str(csv), "--out", png, "--at", "10,abc"], "--at: 'abc' is not a time"),
        ([str(csv), "--out", png, "--size", "big"], "--size"),
        ([str(csv), "--out", png, "--dpi", "0"], "--dpi"),
        ([str(csv), "--out", png, "--zoom", "1,2,3"], "--zoom"),
        ([str(csv), "--out", png, "--zoom", "2,1,3,4"], "zoom: must be"),
        ([str(bag), "--out", png], "reading bags needs lbcs_ros.bag.export"),
    ]
    for argv, message in cases:
        assert _cli(["plot", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("lbcs plot: "), err
        assert message in err and "Traceback" not in err
    assert not Path(png).exists()


def test_cli_malformed_run_csv_names_the_file_line_and_field(
        runs: dict[str, Run], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """These were an AttributeError and an IndexError."""
    lines = runs["pm_hierarchical"].csv_text().splitlines(keepends=True)
    row = lines[2].split(",")
    cases = {
        "list world": (['# lbcs_ros world: [1, 2]\n', *lines[1:]],
                       "line 1: the world comment must be a JSON object {...}, got list"),
        "3 of 13 cells": ([*lines[:2], *(",".join(r.split(",")[:3]) + "\n" for r in lines[2:]
                                         )], "line 3: 3 cells, not 13 (no theta)"),
        "one short row": ([*lines[:4], "1,2,3\n", *lines[5:]], "line 5: 3 cells, not 13"),
        "a word": ([*lines[:3], ",".join([*row[:4], "fast", *row[5:]]), *lines[4:]],
                   "line 4: v: not a number: 'fast'"),
        "dt a list": (['# lbcs_ros world: {"dt": [0.1]}\n', *lines[1:]],
                      "line 1: world comment: dt: must be a number, got [0.1]"),
        "huge subsystem": ([*lines[:3], ",".join([*row[:7], "1e300", *row[8:]]), *lines[4:]],
                           "line 4: subsystem: must be a whole number"),
        "target a word": ([lines[0].replace('"target": [', '"target": ["x", '), *lines[1:]],
                          "run world: target: must be a list of 3 numbers"),
    }
    for name, (text, message) in cases.items():
        path = tmp_path / f"{name.replace(' ', '_')}.csv"
        path.write_text("".join(text), encoding="utf-8")
        assert _cli(["plot", str(path), "--out", str(tmp_path / "f.png")]) == 2, name
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert err.startswith(f"lbcs plot: {path}: ") and message in err, (name, err)
    latin = tmp_path / "latin1.csv"
    latin.write_bytes("".join(lines).replace("# lbcs_ros", "# lbcs_r\xf6s").encode("latin-1"))
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)  # no writer: reading it would block forever
    for path, message in ((latin, "not UTF-8 text: byte 0xf6"), (fifo, "not a regular file")):
        assert _cli(["plot", str(path), "--out", str(tmp_path / "f.png")]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"lbcs plot: {path}: ") and message in err, err


def test_plot_after_simulate(tmp_path: Path) -> None:
    run = load_scenario(SCENARIOS / "example_9_2.yaml").run(t_final=10.0)
    cli_plot.plot_after_simulate(run, tmp_path / "sim.png")
    w, h = png_size(tmp_path / "sim.png")
    assert w > 1000 and h > 800
    with pytest.raises(PlotError):
        cli_plot.plot_after_simulate(run, tmp_path / "sim.gif")


# --- bags --------------------------------------------------------------------------------


def test_load_run_hands_bags_to_the_exporter(runs: dict[str, Run], tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """The plumbing, with a stand-in exporter (the real one is tested below)."""
    seen: list[Path] = []
    fake = types.ModuleType("lbcs_ros.bag.export")

    def bag_to_run(path: Path) -> Run:
        seen.append(Path(path))
        if Path(path).name == "bad.mcap":
            raise ValueError(f"{path}: no /odom topic")
        return runs["car_detection"]

    fake.bag_to_run = bag_to_run  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "lbcs_ros.bag.export", fake)
    folder = tmp_path / "bag"
    folder.mkdir()
    (tmp_path / "run.mcap").write_bytes(b"")
    (tmp_path / "bad.mcap").write_bytes(b"")
    assert load_run(folder) is runs["car_detection"]
    assert load_run(tmp_path / "run.mcap") is runs["car_detection"]
    with pytest.raises(PlotError, match=re.escape(f"{tmp_path / 'bad.mcap'}: no /odom topic")):
        load_run(tmp_path / "bad.mcap")
    assert seen == [folder, tmp_path / "run.mcap", tmp_path / "bad.mcap"]

# Plotting a real recorded bag: test/bag/test_shipped_bags.py,
# test_plot_every_panel_of_a_shipped_bag.


def test_a_planned_run_plots_its_path_and_replans_from_the_csv(tmp_path: Path) -> None:
    # One hand-placed landmark behind a wall (rule planned): a stall, then a replan.
    world = {
        "model": "point_mass", "rule": "planned", "start": [0.0, 0.0, 0.0],
        "target": {"position": [20.0, 0.0], "radius": 0.5}, "robot_radius": 0.5,
        "landmarks": [[14.0, 0.0, 0.5]],
        "obstacles": [[10.0, -3.0, 1.8], [10.0, 0.0, 1.8], [10.0, 3.0, 1.8]],
        "gains": {"alpha": [0.05, 0.05], "gamma": 0.05, "beta": 0.005, "epsilon": 0.1},
        "integration": {"mode": "safe", "dt": 0.05, "t_final": 60.0}, "planning": {"replan": 1},
    }
    run = _csv_round_trip(parse_scenario(world).run(), tmp_path / "replan.csv")
    fig = render(run, ["trajectory", "lyapunov"], size=SMALL, dpi=DPI)
    (line,) = lines_with_gid(fig, "plan:")
    path = np.asarray(run.world["replans"][0]["path"])
    np.testing.assert_array_equal(line.get_xdata(), path[:, 0])
    assert line.get_label().startswith("replan 1 from (7.")
    labels = [ln.get_label() for ax in fig.get_axes() for ln in ax.get_lines()]
    assert any(label.endswith("landmark 1 of replan 1") for label in labels)
    planned = load_scenario(SCENARIOS / "example_9_2.yaml", {"planning.enabled": True})
    run = _csv_round_trip(planned.run(t_final=5.0), tmp_path / "planned.csv")
    (line,) = lines_with_gid(render(run, ["trajectory"], size=SMALL, dpi=DPI), "plan:")
    assert line.get_label() == "planned path"
    assert (line.get_xdata()[0], line.get_ydata()[0]) == tuple(planned.start[:2])
