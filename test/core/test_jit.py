# SPDX-License-Identifier: Apache-2.0
"""The compiled core against itself interpreted (LBCS_JIT=0), and the equations of the docs.

One subprocess runs a sample of worlds with LBCS_JIT=0 (the very same functions as plain
Python), recording every function of the core it calls; this process runs them compiled.
The runs must be identical bit for bit (numba is asked for IEEE arithmetic: no fastmath,
no fused multiply-add), except the clearance, within 1e-12: compiled, math.hypot is the C
library's hypot, interpreted it is CPython's own (correctly rounded) algorithm, and the two
differ in the last bit in about 0.6% of calls. Every function docs/theory.md's "Equations to
code" table names must have run.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lbcs_ros.core import jit
from lbcs_ros.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "config" / "scenarios"
# Both models, all three rules, both steering laws, the three modes, a stall answered by the
# escape and a planned run; short, so that the interpreted side takes about a second.
SAMPLE = [
    ("example_9_3.yaml", {}, "paper"),
    ("example_8_2.yaml", {"integration.t_final": 3.0}, "sampled"),
    ("example_9_4.yaml", {"limits.max_accel": 0.5, "integration.t_final": 10.0}, "sampled"),
    ("local_minimum.yaml", {"escape.enabled": True}, "safe"),
    ("car_detection_a.yaml", {"planning.enabled": True, "car.steering": "feasible",
                              "integration.t_final": 10.0}, "safe"),
]

HYPOT_COLUMNS = ("clearance",)  # the module docstring says why

INTERPRETED = """
import json, sys
import numpy as np
from lbcs_ros.scenario import load_scenario
from lbcs_ros.core.record import format_switching_record
sample, out = json.loads(sys.argv[1]), sys.argv[2]
called = set()
def profile(frame, event, arg):
    if event == "call" and "lbcs_ros" in frame.f_code.co_filename:
        called.add(frame.f_code.co_filename.rsplit("lbcs_ros/", 1)[1] + ": "
                   + frame.f_code.co_qualname)
sys.setprofile(profile)
runs = {}
for i, (name, overrides, mode) in enumerate(sample):
    run = load_scenario(sys.argv[3] + "/" + name, overrides).run(mode=mode)
    format_switching_record(run.switching_record(), run.dt)
    runs.update({f"{i}:{k}": v for k, v in run.columns.items()})
    runs[f"{i}:status"] = np.array(run.status)
sys.setprofile(None)
np.savez(out, **runs, called=np.array(sorted(called)))
"""


def equation_functions() -> list[str]:
    """`<layer>/<file>.py: name` for every function docs/theory.md's equations table names."""
    theory = (REPO / "docs" / "theory.md").read_text(encoding="utf-8")
    table = theory.split("## Equations to code", 1)[1].split("\n## ", 1)[0]
    names = []
    for cell in re.findall(r"`(\w+/\w+\.py): ([^|]+?)\s*\|", table):
        where, rest = cell
        for part in rest.split(";"):
            part = part.strip()
            m = re.match(r"`?(\w+/\w+\.py): (.*)", part)
            if m:
                where, part = m.group(1), m.group(2)
            names += [f"{where}: {n}" for n in re.findall(r"[A-Za-z_][\w.]*", part)]
    return names


@pytest.fixture(scope="module")
def interpreted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, np.ndarray]:
    out = tmp_path_factory.mktemp("jit") / "interpreted.npz"
    env = {**os.environ, "LBCS_JIT": "0"}
    subprocess.run([sys.executable, "-c", INTERPRETED, json.dumps(SAMPLE), str(out),
                    str(SCENARIOS)], env=env, check=True, timeout=120)
    with np.load(out) as data:
        return dict(data)


def test_compiled_runs_equal_the_interpreted_ones_bit_for_bit(interpreted) -> None:
    if not jit.ENABLED:
        pytest.skip("this process runs with LBCS_JIT=0 itself")
    for i, (name, overrides, mode) in enumerate(SAMPLE):
        run = load_scenario(SCENARIOS / name, overrides).run(mode=mode)
        assert str(interpreted[f"{i}:status"]) == run.status, name
        for column, values in run.columns.items():
            other = interpreted[f"{i}:{column}"]
            if column in HYPOT_COLUMNS:
                assert np.allclose(values, other, rtol=1e-12, atol=1e-12, equal_nan=True), (
                    f"{name} {mode}: column {column} differs compiled / interpreted")
            else:
                assert np.array_equal(values, other, equal_nan=True), (
                    f"{name} {mode}: column {column} differs compiled / interpreted")


def test_a_run_executes_every_function_the_equations_table_names(interpreted) -> None:
    called = set(interpreted["called"].tolist())
    named = equation_functions()
    assert len(named) >= 25  # the table was read
    missing = [n for n in named if n not in called]
    assert not missing, f"named in docs/theory.md's equations table but never run: {missing}"
