# SPDX-License-Identifier: Apache-2.0
"""The core's results on fixed worlds, recorded once and compared after a rewrite.

`scripts/record_core_reference.py` runs every `Case` on the core of the day and writes
`test/data/core_reference.json`; `test/core/test_core_reference.py` runs them again and checks,
with `differences`, the same status, the same switching sequence (every change of the
subsystem p or of its landmark, with its time) and the same states (x, y, theta and the
command v, w at a few rows along the run and at the last one) within `TOLERANCE`.

The cases: the six examples of the paper in the three modes (and `EXTRA_EXAMPLES`), and
`WORLDS` random worlds of each family in `FAMILIES` (both rules, both models, both steering
laws of the car; and `EXTRA_WORLDS` with the escape and with planned landmarks; world i
runs in mode ``MODES[i % 3]``), drawn by the sweep's world generator
(`lbcs_ros.sweep.spec`, `lbcs_ros.sweep.worlds`), so world i of a family is the world i of
`lbcs sweep` with the same spec.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lbcs_ros.core import MODES, Run
from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.guard import GuardSettings
from lbcs_ros.scenario import Scenario, load_scenario, parse_scenario
from lbcs_ros.sweep import SweepSpec, parse_spec

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "config" / "scenarios"
SWEEPS = ROOT / "config" / "sweeps"
DATA = Path(__file__).resolve().parents[1] / "data" / "core_reference.json"
FORMAT = 1
EXAMPLES = ("example_6_1", "example_7_2", "example_8_2", "example_9_2", "example_9_3",
            "example_9_4")
WORLDS = 20
EXTRA_WORLDS = 10
# Beyond the paper's examples: a local minimum left through the escape's virtual landmarks.
EXTRA_EXAMPLES: dict[str, tuple[str, dict[str, Any]]] = {
    "local_minimum_escape": ("local_minimum", {"escape.enabled": True})}
SAMPLES = 8  # rows at equal spacing along a run, besides the first and the last
STATE_COLUMNS = ("x", "y", "theta", "v", "w")
# |new - old| <= TOLERANCE * max(1, |old|): absolute for values up to 1, relative above
# (positions reach 30 m, and the point mass's speed hundreds of m/s after a switch).
TOLERANCE = 1e-9

_HEADING = [-math.pi, math.pi]
_PM_DETECTION = {"landmarks": {"count": 40, "area": [0.0, 30.0, 0.0, 30.0], "radius": 0.3},
                 "obstacles": {"count": 15, "area": [0.0, 30.0, 0.0, 30.0],
                               "radius": [0.5, 1.5]}}
_CAR_WORLD = {"landmarks": {"count": 30, "area": [0.0, 30.0, 0.0, 30.0], "radius": 0.3},
              "obstacles": {"count": 15, "area": [0.0, 30.0, 0.0, 30.0], "radius": [0.5, 1.5],
                            "min_gap": 3.0},
              "start_heading": _HEADING}
# Hierarchical worlds keep every landmark nearer the start than the target, as (12)/(26)
# requires: 7.2's in [0.05, 0.55] x [0.05, 0.45] (at most 0.71 from the start, the target
# 1.0), 9.3's in [2, 24] x [2, 20] (at most 31.2; the target 39.1).
_PM_HIERARCHICAL = {"landmarks": {"count": 3, "area": [0.05, 0.55, 0.05, 0.45],
                                  "radius": 0.03},
                    "obstacles": {"count": 6, "area": [0.0, 0.8, 0.0, 0.6],
                                  "radius": [0.03, 0.05]}}
_CAR_HIERARCHICAL = {"landmarks": {"count": 3, "area": [2.0, 24.0, 2.0, 20.0], "radius": 0.4},
                     "obstacles": {"count": 6, "area": [0.0, 30.0, 0.0, 25.0],
                                   "radius": [1.0, 1.5]},
                     "start_heading": _HEADING}
# Sweep specs (as in config/sweeps/, base relative to it); seed 0 as the shipped specs.
FAMILIES: dict[str, dict[str, Any]] = {
    "point_mass_detection": {"base": "../scenarios/example_8_2.yaml",
                             "worlds": {"count": WORLDS},
                             "vary": _PM_DETECTION},
    "point_mass_hierarchical": {"base": "../scenarios/example_7_2.yaml",
                                "worlds": {"count": WORLDS}, "vary": _PM_HIERARCHICAL},
    "car_detection_paper": {"base": "../scenarios/example_9_4.yaml",
                            "worlds": {"count": WORLDS}, "vary": _CAR_WORLD},
    "car_detection_feasible": {"base": "../scenarios/example_9_4.yaml",
                               "worlds": {"count": WORLDS}, "vary": _CAR_WORLD,
                               "overrides": {"car.steering": "feasible"}},
    "car_hierarchical_paper": {"base": "../scenarios/example_9_3.yaml",
                               "worlds": {"count": WORLDS}, "vary": _CAR_HIERARCHICAL},
    "car_hierarchical_feasible": {"base": "../scenarios/example_9_3.yaml",
                                  "worlds": {"count": WORLDS}, "vary": _CAR_HIERARCHICAL,
                                  "overrides": {"car.steering": "feasible"}},
    # Beyond the rules, models and steering laws: the two answers to a stall that the
    # integrator drives, the escape (virtual landmarks) and the planned landmarks' path
    # rule (replans), on fewer worlds.
    "car_detection_escape": {"base": "../scenarios/example_9_4.yaml",
                             "worlds": {"count": EXTRA_WORLDS}, "vary": _CAR_WORLD,
                             "overrides": {"escape.enabled": True}},
    "point_mass_planned": {"base": "../scenarios/example_8_2.yaml",
                           "worlds": {"count": EXTRA_WORLDS}, "vary": _PM_DETECTION,
                           "planning": {"margin": 0.5, "spacing": 2.0, "capture": 0.5,
                                        "replan": 3}},
}


@dataclass(frozen=True)
class Case:
    """One recorded run: an example file or world `world` of a family, in `mode`."""

    key: str
    mode: str
    example: str = ""
    overrides: tuple[tuple[str, Any], ...] = ()
    family: str = ""
    world: int = -1

    def scenario(self) -> Scenario:
        """The scenario of this case (ScenarioError if a random world cannot be placed)."""
        if self.example:
            return load_scenario(SCENARIOS / f"{self.example}.yaml", dict(self.overrides))
        task = family_spec(self.family).task(self.world, 0)
        return parse_scenario(task.scenario, source=task.source)


@functools.cache
def family_spec(family: str) -> SweepSpec:
    return parse_spec(FAMILIES[family], SWEEPS, source=family)


def cases() -> Iterator[Case]:
    for name in EXAMPLES:
        for mode in MODES:
            yield Case(f"{name}/{mode}", mode, example=name)
    for key, (name, overrides) in EXTRA_EXAMPLES.items():
        for mode in MODES:
            yield Case(f"{key}/{mode}", mode, example=name, overrides=tuple(overrides.items()))
    for family in FAMILIES:
        for i in range(family_spec(family).world_count):
            mode = MODES[i % len(MODES)]
            yield Case(f"{family}/{i}/{mode}", mode, family=family, world=i)


def sample_rows(n: int) -> list[int]:
    """Row indices along a run of n rows: the first, SAMPLES between, and the last."""
    return sorted({round(i * (n - 1) / (SAMPLES + 1)) for i in range(SAMPLES + 2)})


def switches(run: Run) -> list[list[float]]:
    """[t, p, landmark] at the first row and at every row where p or its landmark changes."""
    p, lm, t = run["subsystem"], run["landmark"], run["t"]
    change = np.flatnonzero((np.diff(p) != 0) | (np.diff(lm) != 0)) + 1
    return [[float(t[i]), int(p[i]), int(lm[i])] for i in [0, *change.tolist()]]


def summarise(case: Case) -> dict[str, Any]:
    """What the reference keeps of a case's run (status "invalid" if it cannot be built)."""
    try:
        scenario = case.scenario()
    except ScenarioError as exc:
        return {"mode": case.mode, "status": "invalid", "error": str(exc)}
    if case.mode == "sampled":  # the loop recorded before the guard (test/core/test_guard*)
        scenario = dataclasses.replace(scenario, guard=GuardSettings(enabled=False))
    run = scenario.run(mode=case.mode)
    rows = sample_rows(len(run))
    out: dict[str, Any] = {
        "mode": case.mode, "status": run.status, "rows": len(run),
        "switches": switches(run),
        "samples": [[i, *(float(run[c][i]) for c in STATE_COLUMNS)] for i in rows],
    }
    if run.collision is not None:
        out["collision"] = [run.collision.t, run.collision.obstacle]
    if run.stall is not None:
        out["stall"] = [run.stall.t, run.stall.p]
    for note in ("escapes", "replans"):
        if note in run.notes:
            out[note] = len(run.notes[note])
    return out


def _close(new: float, old: float) -> bool:
    if math.isnan(old) or math.isnan(new):
        return math.isnan(old) and math.isnan(new)
    return abs(new - old) <= TOLERANCE * max(1.0, abs(old))


def differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """How `new` differs from `old` (empty if it matches), one line each, numbers given."""
    out = []
    for key in ("status", "rows", "collision", "stall", "escapes", "replans", "error"):
        if key in ("collision", "stall") and key in old and key in new:
            (t0, i0), (t1, i1) = old[key], new[key]
            if i0 != i1 or not _close(t1, t0):
                out.append(f"{key}: {new[key]} (recorded {old[key]})")
        elif old.get(key) != new.get(key):
            out.append(f"{key}: {new.get(key)!r} (recorded {old.get(key)!r})")
    a, b = old.get("switches", []), new.get("switches", [])
    pairs_differ = [(s0, s1) for s0, s1 in zip(a, b, strict=False)
                    if s0[1:] != s1[1:] or not _close(s1[0], s0[0])]
    if len(a) != len(b) or pairs_differ:
        first = pairs_differ[0] if pairs_differ else None
        out.append(f"switches: {len(b)} (recorded {len(a)})"
                   + (f"; first differing [t, p, landmark] {first[1]} (recorded {first[0]})"
                      if first else ""))
    worst = (0.0, "")
    for s0, s1 in zip(old.get("samples", []), new.get("samples", []), strict=False):
        for c, v0, v1 in zip(STATE_COLUMNS, s0[1:], s1[1:], strict=True):
            if not _close(v1, v0):
                gap = abs(v1 - v0) / max(1.0, abs(v0))
                if gap > worst[0]:
                    worst = (gap, f"row {s0[0]} {c}: {v1!r} (recorded {v0!r})")
    if worst[1]:
        out.append(f"states: largest gap {worst[0]:.3g} (of max(1, |value|)) at {worst[1]}")
    return out
