# SPDX-License-Identifier: Apache-2.0
"""Fuzz of `lbcs plot` (run CSVs) and `lbcs sweep` (specs and their
base): truncated and mutated files through the one harness (`fuzzing.run_fuzz`: one
bounded child, < 1 GiB, < 10 s a case). Every case exits 0, 1 or 2, with one stderr line
on 2, never a traceback.

A plot case that still reads as a run is drawn (a small SVG: drawing is most of a case's
time); the bag cases are those of the bag commands' fuzz (`bag_fuzz_cases.bag_cases`). A
sweep spec that validates is not run: ``--dry-run`` checks it and its --out.
"""

from __future__ import annotations

import json
from pathlib import Path

from fuzzing import FuzzTarget, byte_mutations, run_fuzz, values, yaml_mutations
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "config" / "scenarios"
SWEEPS = ROOT / "config" / "sweeps"
HERE = "test/cli/test_fuzz_plot_sweep.py"
WORLD_PREFIX = b"# lbcs_ros world: "
# Cells a careless edit or a bad exporter could leave in a run CSV.
_CELLS = ["nan", "inf", "-inf", "1e308", "1.7e308", "-1e300", "-0", "", " ", "x", "1e999",
          "0x10", "1_0", "9" * 400, "1,2", "\"3\"", "True", "-1", "2147483648", "1e-320"]


# --- lbcs plot -----------------------------------------------------------------------------


def _run_csvs() -> list[bytes]:
    """Short runs of the three kinds of figure: point mass with the hierarchical rule (7.2,
    three times: the cheapest to draw), car with the hierarchical rule (9.3) and car with
    the detection rule (9.4: detection snapshots and velocity panels)."""
    from lbcs_ros.scenario import load_scenario

    runs = {name: load_scenario(SCENARIOS / f"{name}.yaml").run(t_final=3.0).csv_text()
            for name in ("example_7_2", "example_9_3", "example_9_4")}
    return [runs[n].encode() for n in ("example_7_2",) * 3 + ("example_9_3", "example_9_4")]


@st.composite
def _world_mutation(draw: st.DrawFn, seed: bytes) -> bytes:
    """The world comment (line 1, JSON) with one key set to any value, or dropped."""
    head, rest = seed.split(b"\n", 1)
    world = json.loads(head[len(WORLD_PREFIX):])
    key = draw(st.sampled_from([*world, "plan", "replans", "detection", "car", "dt"]))
    if draw(st.integers(0, 5)) == 0:
        world.pop(key, None)
    else:
        world[key] = draw(st.one_of(values(), st.lists(st.lists(values(), max_size=4),
                                                       max_size=3)))
    return WORLD_PREFIX + json.dumps(world).encode() + b"\n" + rest


@st.composite
def _cell_mutation(draw: st.DrawFn, seed: bytes) -> bytes:
    """One to three cells of the table set to a value that is not a plain number."""
    lines = seed.split(b"\n")
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(2, len(lines) - 2))  # a data row
        cells = lines[i].split(b",")
        j = draw(st.integers(0, len(cells) - 1))
        cells[j] = draw(st.sampled_from(_CELLS)).encode()
        lines[i] = b",".join(cells)
    return b"\n".join(lines)


@st.composite
def _row_mutation(draw: st.DrawFn, seed: bytes) -> bytes:
    """Rows dropped, repeated, reversed or cut to a few cells."""
    lines = seed.split(b"\n")
    head, rows = lines[:2], [r for r in lines[2:] if r]
    what = draw(st.sampled_from(("drop", "repeat", "reverse", "short", "none")))
    if what == "drop":
        i = draw(st.integers(0, len(rows)))
        rows = rows[:i] + rows[draw(st.integers(i, len(rows))):]
    elif what == "repeat":
        rows = rows * draw(st.integers(2, 20))
    elif what == "reverse":
        rows = rows[::-1]
    elif what == "short":
        n = draw(st.integers(0, 10))
        rows = [b",".join(r.split(b",")[:n]) for r in rows]
    else:
        rows = []
    return b"\n".join(head + rows) + b"\n"


def run_csv_cases() -> st.SearchStrategy[dict[str, bytes]]:
    seeds = _run_csvs()
    return st.sampled_from(seeds).flatmap(lambda seed: st.one_of(
        byte_mutations(seed), _world_mutation(seed), _world_mutation(seed),
        _cell_mutation(seed), _row_mutation(seed))).map(lambda data: {"run.csv": data})


def plot_target() -> FuzzTarget:
    return FuzzTarget(files=run_csv_cases(),
                      argv=["plot", "{dir}/run.csv", "-o", "{dir}/run.svg", "--size", "3x2"])


def plot_bag_target() -> FuzzTarget:
    """`lbcs plot` on the shipped bags, mutated as the bag commands' fuzz mutates them."""
    from bag_fuzz_cases import bag_cases

    return FuzzTarget(files=bag_cases(),
                      argv=["plot", "{dir}/b", "-o", "{dir}/run.svg", "--size", "3x2"])


# --- lbcs sweep ----------------------------------------------------------------------------


def sweep_cases() -> st.SearchStrategy[dict[str, bytes]]:
    """A shipped spec as ``sweeps/s.yaml`` beside the shipped scenarios it names: the spec
    mutated (mostly), or its base."""
    import yaml

    specs = [p.read_bytes() for p in sorted(SWEEPS.glob("*.yaml"))]
    bases = {Path(yaml.safe_load(s)["base"]).name for s in specs}
    scenarios = {name: (SCENARIOS / name).read_bytes() for name in sorted(bases)}

    @st.composite
    def case(draw: st.DrawFn) -> dict[str, bytes]:
        spec = draw(st.sampled_from(specs))
        files = {f"scenarios/{name}": data for name, data in scenarios.items()}
        if draw(st.integers(0, 4)) == 0:
            base = f"scenarios/{Path(yaml.safe_load(spec)['base']).name}"
            files[base] = draw(yaml_mutations(files[base]))
        elif draw(st.integers(0, 9)):  # else the spec as shipped
            spec = draw(yaml_mutations(spec))
        return {**files, "sweeps/s.yaml": spec}

    return case()


def sweep_target() -> FuzzTarget:
    return FuzzTarget(files=sweep_cases(),
                      argv=["sweep", "{dir}/sweeps/s.yaml", "--out", "{dir}/r.csv",
                            "--dry-run", "--no-progress"])


# Cases per CI run: a drawn plot costs 0.1-0.5 s, a bag plot 0.5-1 s (read and decoded), a
# checked spec about 10 ms. bench/fuzz_plot_sweep.py runs many more.
PLOT_CASES = 60
PLOT_BAG_CASES = 12
SWEEP_CASES = 600


def test_fuzz_plot_run_csvs() -> None:
    report = run_fuzz(f"{HERE}:plot_target", PLOT_CASES)
    assert not report.failure, report.failure
    # Some mutations must leave a plottable run, or the fuzz never reaches the drawing (11 of
    # 60 in one CI run; which cases are drawn moves whenever the harness's strategies change).
    assert report.cases >= PLOT_CASES and report.exits.get("0", 0) >= PLOT_CASES // 10


def test_fuzz_plot_bags() -> None:
    report = run_fuzz(f"{HERE}:plot_bag_target", PLOT_BAG_CASES)
    assert not report.failure, report.failure
    assert report.cases >= PLOT_BAG_CASES


def test_fuzz_sweep_specs() -> None:
    report = run_fuzz(f"{HERE}:sweep_target", SWEEP_CASES)
    assert not report.failure, report.failure
    assert report.cases >= SWEEP_CASES and report.exits.get("0", 0) > SWEEP_CASES // 5
