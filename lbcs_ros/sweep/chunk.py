# SPDX-License-Identifier: Apache-2.0
"""The unit of work: a `Task` is one (world, gain set) run; `run_chunk` runs a list of them.

A chunk function takes a list of tasks and returns one row (a dict over `row_columns`)
per task, in any order. `run_chunk` loops `Scenario.run`; a batch simulator can replace
it (`run_sweep(..., chunk_fn=...)`) as long as it is a module-level function (the process
pool and Dask pickle it by reference) and fills the same rows.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from lbcs_ros.core.errors import ScenarioError, UnreachableError
from lbcs_ros.core.record import Run
from lbcs_ros.runtime.scanned_run import run_scanned
from lbcs_ros.scenario import parse_scenario

Row = dict[str, Any]
ChunkFn = Callable[[Sequence["Task"]], list[Row]]

# Statuses of a row: the core's run statuses, plus two of the sweep's own.
INVALID = "invalid"  # the world could not be built (random placement, a rule's check)
ERROR = "error"  # the simulation raised; the row keeps the exception, the sweep goes on
UNREACHABLE = "unreachable"  # planned landmarks: the planner proved there is no way

ID_COLUMNS = ("world", "gains", "landmarks_seed", "obstacles_seed", "start_heading")
RESULT_COLUMNS = ("status", "reached", "stalled", "collided", "time", "steps", "path_length",
                  "closest_approach", "switches", "max_steering_angle", "final_distance",
                  "held_clearance", "guard_scaled", "guard_stopped", "error")
# held_clearance, guard_scaled and guard_stopped: sampled mode (the held commands), else empty.
# Only in the rows of a spec that plans the landmarks (its `planning` key): the number of
# replans after stalls and the length of the first planned path.
PLAN_COLUMNS = ("replans", "plan_length")
# Only in the rows of a spec with moving obstacles (issue 20): a collision's kind, 0 or 1 each,
# and whether the scanned loop stopped at a track's predicted disk (status "blocked").
MOVING_COLUMNS = ("collisions_robot", "collisions_struck", "blocked")
INT_COLUMNS = ("world", "gains", "landmarks_seed", "obstacles_seed", "steps", "switches",
               "replans", "guard_scaled", "guard_stopped", *MOVING_COLUMNS)
BOOL_COLUMNS = ("reached", "stalled", "collided")
FLOAT_COLUMNS = ("start_heading", "time", "path_length", "closest_approach",
                 "max_steering_angle", "final_distance", "plan_length", "held_clearance")
GAIN_PREFIX = "gain."


def row_columns(gain_keys: Sequence[str], planned: bool = False,
                moving: bool = False) -> tuple[str, ...]:
    """The columns of a results file for a spec whose gain sets set `gain_keys`."""
    return (*ID_COLUMNS, *(GAIN_PREFIX + k for k in gain_keys), *RESULT_COLUMNS,
            *(PLAN_COLUMNS if planned else ()), *(MOVING_COLUMNS if moving else ()))


@dataclass(frozen=True)
class Task:
    """One run: world `world` with gain set `gains`, as a ready scenario mapping."""

    world: int
    gains: int
    landmarks_seed: int | None
    obstacles_seed: int | None
    start_heading: float | None
    gain_values: tuple[tuple[str, Any], ...]
    scenario: dict[str, Any]
    source: str

    @property
    def key(self) -> tuple[int, int]:
        return self.world, self.gains

    def row(self, **result: Any) -> Row:
        """This task's identity columns plus `result`."""
        out: Row = {"world": self.world, "gains": self.gains,
                    "landmarks_seed": self.landmarks_seed,
                    "obstacles_seed": self.obstacles_seed, "start_heading": self.start_heading}
        out.update({GAIN_PREFIX + k: v for k, v in self.gain_values})
        return {**out, **{c: None for c in (*RESULT_COLUMNS, *PLAN_COLUMNS, *MOVING_COLUMNS)},
                **result}


def result_fields(run: Run) -> Row:
    """The result columns of a finished run."""
    s = run.summary()
    return {
        "status": run.status, "reached": run.status == "reached",
        "stalled": run.status == "stalled", "collided": run.status == "collision",
        "time": s["time"], "steps": s["steps"], "path_length": s["path_length"],
        "closest_approach": s["closest_approach"], "switches": s["switches"],
        "max_steering_angle": s["max_steering_angle"], "final_distance": s["final_distance"],
        "held_clearance": s.get("held_clearance"), "guard_scaled": s.get("guard_scaled"),
        "guard_stopped": s.get("guard_stopped"), "error": None, "replans": s.get("replans", 0),
        "plan_length": run.world["plan"]["length"] if "plan" in run.world else None,
        **{c: s[c] for c in MOVING_COLUMNS if c in s},
    }


def one_line(exc: BaseException) -> str:
    """An exception as one CSV-friendly line."""
    return " ".join(str(exc).split()) or type(exc).__name__


def run_task(task: Task) -> Row:
    """Build and run one task; a world that cannot be built is an "invalid" row."""
    try:
        scenario = parse_scenario(task.scenario, source=task.source)
    except UnreachableError as exc:
        return task.row(status=UNREACHABLE, error=one_line(exc))
    except ScenarioError as exc:
        return task.row(status=INVALID, error=one_line(exc))
    try:
        run = run_scanned(scenario)  # closed-loop with the scan if it has a lidar
    except Exception as exc:  # a core bug must not cost the other 999 worlds
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return task.row(status=ERROR, error=f"{type(exc).__name__}: {one_line(exc)} "
                        f"({where.filename.rsplit('/', 1)[-1]}:{where.lineno})")
    return task.row(**result_fields(run))


def run_chunk(tasks: Sequence[Task]) -> list[Row]:
    """The default chunk function: the tasks one after another through `Scenario.run`
    (`run_scanned` with a lidar)."""
    return [run_task(t) for t in tasks]
