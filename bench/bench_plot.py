# SPDX-License-Identifier: Apache-2.0
"""Plot cost of a 100,000-step run: target under 5 s for the full default figure.

Two real runs of about 100,000 steps (the integration is not timed):
- point mass: Example 6.1 at dt = 0.05 s (t in [0, 5000]): 100,001 rows;
- car: Example 9.4 at dt = 0.001 s: ~84,500 rows to the target, padded to 100,001 by
  holding the last state (a recorded run keeps logging after arrival).

For each: the time of `plot_run` to PNG and to SVG (figure built, decimated, drawn,
written), of `load_run` from CSV, and the points handed to matplotlib (total, and the
most in one line) against the rows of the run.

    python bench/bench_plot.py          # writes bench/results/plot.json
"""

from __future__ import annotations

import json
import platform
import tempfile
import time
from pathlib import Path

import matplotlib
import numpy as np

from lbcs_ros.core.record import Run
from lbcs_ros.scenario import load_scenario
from lbcs_ros.viz import load_run, plot_run, points_drawn, render

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results" / "plot.json"
STEPS = 100_000
TARGET_S = 5.0


def pad(run: Run, rows: int) -> Run:
    """Hold the last row until `rows` rows (time keeps running)."""
    n = len(run)
    if n >= rows:
        return run
    cols = {k: np.concatenate([v, np.repeat(v[-1:], rows - n)]) for k, v in run.columns.items()}
    cols["t"] = np.arange(rows) * run.dt
    return Run(cols, run.status, run.mode, run.dt, run.collision, run.world)


def case(name: str, run: Run, tmp: Path) -> dict[str, object]:
    t0 = time.perf_counter()
    fig = render(run)
    t_build = time.perf_counter() - t0
    total, most = points_drawn(fig)
    out: dict[str, object] = {"rows": len(run), "build_s": round(t_build, 3),
                              "points_total": total, "points_most_in_one_line": most,
                              "figure_px": [round(v) for v in fig.get_size_inches() * fig.dpi]}
    for ext in ("png", "svg"):
        t0 = time.perf_counter()
        path = plot_run(run, tmp / f"{name}.{ext}")
        out[f"plot_{ext}_s"] = round(time.perf_counter() - t0, 3)
        out[f"{ext}_bytes"] = path.stat().st_size
    csv = tmp / f"{name}.csv"
    with csv.open("w", encoding="utf-8") as fh:
        run.to_csv(fh)
    t0 = time.perf_counter()
    load_run(csv)
    out["load_csv_s"] = round(time.perf_counter() - t0, 3)
    out["under_target"] = max(float(out["plot_png_s"]), float(out["plot_svg_s"])) < TARGET_S
    return out


def main() -> int:
    scen = ROOT / "config" / "scenarios"
    runs = {
        "point_mass_6_1": load_scenario(scen / "example_6_1.yaml").run(dt=0.05),
        "car_9_4": pad(load_scenario(scen / "example_9_4.yaml").run(dt=0.001), STEPS + 1),
    }
    results: dict[str, object] = {
        "target_s": TARGET_S, "python": platform.python_version(),
        "matplotlib": matplotlib.__version__, "machine": platform.machine(), "cases": {}}
    with tempfile.TemporaryDirectory() as d:
        for name, run in runs.items():
            res = case(name, run, Path(d))
            results["cases"][name] = res  # type: ignore[index]
            print(f"{name}: {res['rows']} rows -> {res['points_total']} points "
                  f"(most {res['points_most_in_one_line']} in a line); png "
                  f"{res['plot_png_s']} s, svg {res['plot_svg_s']} s, csv load "
                  f"{res['load_csv_s']} s")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {RESULTS}")
    return 0 if all(c["under_target"] for c in results["cases"].values()) else 1  # type: ignore[attr-defined]


if __name__ == "__main__":
    raise SystemExit(main())
