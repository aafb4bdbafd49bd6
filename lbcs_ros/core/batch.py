# SPDX-License-Identifier: Apache-2.0
"""Vectorised batch simulation: many worlds advanced in lock step with numpy.

`BatchSimulator` integrates a batch of worlds that share the model (point mass (5) or car
(41), and the car's steering law), the switching rule (hierarchical (12)/(26) or detection
Def. 8.1 with (39)), the mode (paper, safe, sampled) and dt; `simulate_many` splits any list
of scenarios into such batches and returns the runs in the order given. Worlds may differ in
everything else: gains, start, target, stall settings, t_final, and the numbers of landmarks
and obstacles, which are padded with inert entries (obstacles at 1e100 with beta = 0 and
reach 0, which add exact zeros to every sum; candidates at 1e100 with d_p = inf, never
detected; hierarchical thresholds at inf, never passed), so padding changes no number.

Agreement with the single-world integrator (`Scenario.run`) is by construction, not by
tolerance:

- every state update repeats the core's arithmetic operation for operation (the same
  association of + and *, the obstacle sums of (25), (28)-(29) in obstacle order, as the
  scalar loops of `potentials.py` add them; IEEE +, -, *, / and sqrt are correctly rounded in
  numpy as in Python), so positions are bit-identical wherever the core uses its scalar
  loops (fewer than `SCALAR_MAX_OBSTACLES` obstacles; from there on the core sums with
  numpy's pairwise sum and BLAS dot, and the batch differs by rounding). The car's cos/sin
  are numpy's (they equal `math`'s on the machines measured, see `trig_matches_math`); the
  sampled car's measured yaw goes through `frames.measured_yaw` itself, since numpy's
  arctan2 differs from `math.atan2` by an ulp in about 8% of cases;
- every discrete decision is evaluated vectorised from quantities whose error against the
  core's (math.hypot, math.atan2, x ** 2 through libm pow) is a few ulps, and wherever a
  decision lies within a band of its threshold far wider than that error (1e-12 relative for
  distances, 1e-9 rad for the detection sector's edge, 1e-13 relative for the rise of L_p),
  the world's decision is recomputed by the core itself on the same floats
  (`DetectionRule.select`, `HierarchicalRule.select`, `System.in_target`,
  `Integrator._acceptable`, math.hypot for the stall test). `BatchSimulator.stats` counts
  these fallbacks.

Where the work goes (the benchmark, bench/bench_batch.py, measures it): the obstacle pass of
each RK4 stage over (obstacles, worlds) arrays in scratch buffers (`_pass`); the detection
rule only on a per-world neighbour list of candidates (remade when the world has moved a
quarter of its range) and only for worlds that have left the ball in which their selection
provably cannot change (`_detect`); in safe mode each world keeps its own clock, so
that a world halving its step delays no other (`_run_safe`); finished worlds are dropped
from the arrays.

Not in the batch: the escape strategy (`escape.enabled`), the path rule of planned
landmarks (rule "planned", stateful, with replans) and acceleration limits (`limits`, one
limiter in the core: `controllers.limit_acceleration`); `simulate_many` runs such scenarios
with `Scenario.run`. The record's lyapunov, clearance and steering_angle columns are computed
with x * x, sqrt and np.arctan where the core uses ** 2, math.hypot and math.atan, so they
may differ from the core's by a few ulps (they feed no decision).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbcs_ros.core.frames import measured_yaw
from lbcs_ros.core.integration import _MAX_HALVINGS, MODES, Integrator
from lbcs_ros.core.potentials import Subsystem
from lbcs_ros.core.record import COLUMNS, Collision, Run
from lbcs_ros.core.scenario import Scenario
from lbcs_ros.core.stall import Stall
from lbcs_ros.core.system import System

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]
BatchKey = tuple[str, str, str, str, float]

# Padding: far enough that every padded term is an exact zero or never wins a min, near
# enough that squares stay finite (1e200).
_FAR = 1e100
# Bands around decision thresholds inside which the core's own code decides (module doc).
_DIST_BAND = 1e-12    # relative, distances (math.hypot against sqrt: <= 2 ulp)
_SQ_BAND = 4e-12      # relative, squared distances
_ANGLE_BAND = 1e-9    # sin of the angle to the sector's edge (atan2 against dot/cross)
_VALUE_BAND = 1e-13   # relative, L_p (x ** 2 through pow against x * x: a few ulps)
_SEGMENT_MARGIN = 1e-9  # relative to the world's size, the segment test's pre-filter
_BLOCK_WORLDS = 1024  # simulate_many's batch size
# The obstacle pass works on at most this many worlds at a time (L2-sized scratch arrays).
_PASS_CHUNK = 1024
# A world's detection candidates are those within (1 + margin) r of where its list was made
# and no farther from the target than it was plus margin r; remade once it has moved
# margin r.
_NEIGHBOUR_MARGIN = 0.25


# Element operations per world evaluation of each part, counted from the code below as
# (per world, per obstacle, per candidate); "name:model" entries apply to that model only.
# The benchmark's flop estimate is `stats` times these (`BatchSimulator.flop_estimate`).
FLOPS: dict[str, tuple[int, int, int]] = {
    "obstacle_sums": (4, 13, 0),      # 2 sub, 2 mul, add, sub, 2 div, 2 mul, 3 sums; x2 x2
    "obstacle_terms": (0, 5, 0),      # compare, all, sqrt, sub, min
    "gradient": (26, 0, 0),           # (28)-(29) with H and |x - x_LM|^2
    "law:point_mass": (2, 0, 0),
    "law:car": (18, 0, 0),            # kappa (46), (43), limit_speed
    "law:car_feasible": (30, 0, 0),
    "rates:car": (7, 0, 0),           # (41)
    "trig": (2, 0, 0),                # cos, sin
    "value": (6, 0, 0),
    "rk4:point_mass": (27, 0, 0),     # stage states and the weighted sum (x, y)
    "rk4:car": (39, 0, 0),
    "rk4:car_feasible": (39, 0, 0),
    "select": (16, 0, 0),             # per world: list and ball staleness, the copies
    "select_pairs": (52, 0, 0),       # per neighbour-list entry, with the ball's radius
    "select_computed": (20, 0, 0),    # per world selected anew
    "neighbour_lists": (0, 0, 12),    # a list remade: every candidate
    "in_target": (8, 0, 0),
    "segment_filter": (13, 0, 0),
    "segment_tests": (0, 18, 0),
    "stall": (30, 0, 0),
    "safe_attempts": (40, 0, 0),      # the acceptance test and the per-world bookkeeping
    "world_steps": (11, 0, 0),        # the record row
}


def _reduce_is_sequential() -> bool:
    """True when numpy's sum over the obstacle axis of a (3, q, w >= 2) array adds row after
    row, as the core's scalar loops add (25), (28)-(29).

    numpy does so for a reduction over an outer axis (a single column, w = 1, would be
    summed pairwise, which `_seqsum` avoids). Checked once, on numbers whose sum depends
    on the order; if not, `_seqsum` adds row by row itself.
    """
    rng = np.random.default_rng(12345)
    a = rng.standard_normal((3, 23, 3)) * np.exp(rng.uniform(-30.0, 30.0, (3, 23, 3)))
    seq = np.zeros((3, 3))
    for k in range(a.shape[1]):
        seq = seq + a[:, k]
    return bool(np.array_equal(np.add.reduce(a, axis=-2), seq)
                and np.array_equal(np.add.reduce(a[0], axis=-2), seq[0]))


_SEQUENTIAL = _reduce_is_sequential()


def _seqsum(a: FloatArray) -> FloatArray:
    """sum_k a[..., k, :] added in the order k = 0, 1, ..., as the core's loops add (25),
    (28)-(29); `a` is (obstacles, worlds) or (m, obstacles, worlds)."""
    if _SEQUENTIAL and a.shape[-1] > 1:
        return np.add.reduce(a, axis=-2)
    out = np.zeros(a.shape[:-2] + a.shape[-1:])
    for k in range(a.shape[-2]):
        out += a[..., k, :]
    return out


def trig_matches_math(samples: int = 100_000, seed: int = 0) -> dict[str, int]:
    """How many of `samples` random angles numpy's sin, cos (and arctan2, arctan) give a
    different float than `math` (the car's bit-identity rests on sin and cos)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-4.0, 4.0, samples)
    b = rng.uniform(-4.0, 4.0, samples)
    al, bl = a.tolist(), b.tolist()
    return {
        "sin": int(np.count_nonzero(np.sin(a) != np.array([math.sin(v) for v in al]))),
        "cos": int(np.count_nonzero(np.cos(a) != np.array([math.cos(v) for v in al]))),
        "arctan2": int(np.count_nonzero(np.arctan2(a, b) != np.array(
            [math.atan2(u, v) for u, v in zip(al, bl, strict=True)]))),
        "arctan": int(np.count_nonzero(np.arctan(a) != np.array([math.atan(v) for v in al]))),
        "samples": samples,
    }


def batch_key(scenario: Scenario, mode: str | None = None) -> BatchKey:
    """What worlds of one batch share: model, steering law, rule, mode and dt."""
    steering = scenario.car.steering if scenario.car is not None else ""
    return (scenario.model, steering, scenario.rule, mode or scenario.integration.mode,
            float(scenario.integration.dt))


@dataclass
class RunSummary:
    """A run without its per-step table: `summary` has the keys of `Run.summary()`."""

    status: str
    mode: str
    dt: float
    steps: int
    summary: dict[str, Any]
    final_state: tuple[float, float, float]
    collision: Collision | None = None
    stall: Stall | None = None
    world: dict[str, Any] = field(default_factory=dict)

    @property
    def reached(self) -> bool:
        return self.status == "reached"


def simulate_many(scenarios: Sequence[Scenario], mode: str | None = None,
                  summaries: bool = False,
                  batch_size: int = _BLOCK_WORLDS) -> list[Run] | list[RunSummary]:
    """Simulate every scenario; the same runs as ``[sc.run(mode) for sc in scenarios]``.

    Scenarios are grouped by `batch_key` into homogeneous batches of at most `batch_size`
    worlds, each run by `BatchSimulator`; the results come back in the order given.
    Scenarios with ``escape.enabled``, planned landmarks or acceleration `limits` are not
    batched (`batchable`: their switching or command is stateful per world): they run with
    `Scenario.run` (and, with `summaries`, are summarised from that run).
    """
    if mode is not None and mode not in MODES:
        raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {mode!r}")
    out: list[Any] = [None] * len(scenarios)
    groups: dict[BatchKey, list[int]] = {}
    for i, sc in enumerate(scenarios):
        if not batchable(sc):
            run = sc.run(mode=mode)
            out[i] = summarize_run(run) if summaries else run
        else:
            groups.setdefault(batch_key(sc, mode), []).append(i)
    for members in groups.values():
        for lo in range(0, len(members), batch_size):
            chunk = members[lo:lo + batch_size]
            results = BatchSimulator([scenarios[i] for i in chunk], mode).run(summaries)
            for i, res in zip(chunk, results, strict=True):
                out[i] = res
    return out


def batchable(scenario: Scenario) -> bool:
    """Whether `BatchSimulator` implements this scenario's closed loop (no escape, no
    planned landmarks: both switch per world, statefully; no acceleration limits, which
    only the single-world core implements)."""
    return (not scenario.escape.enabled and scenario.rule != "planned"
            and not scenario.limits.enabled)


def summarize_run(run: Run) -> RunSummary:
    """The `RunSummary` of a full run."""
    last = (float(run["x"][-1]), float(run["y"][-1]), float(run["theta"][-1]))
    return RunSummary(run.status, run.mode, run.dt, len(run) - 1, run.summary(), last,
                      run.collision, run.stall, run.world)


class _Worlds:
    """Per-world constants of a set of worlds (and `state`, per-world arrays that change
    during the run); the world axis is the last of every array.

    Arrays of the same dtype and shape are stored stacked in one block, and each name is
    a view of its row, so that gathering a subset of worlds (`take`) is one np.take per
    block (which also keeps every block C-contiguous; v[..., idx] would not).
    """

    def __init__(self, arrays: dict[str, np.ndarray],
                 state: dict[str, np.ndarray] | None = None,
                 blocks: tuple[list[np.ndarray], dict[str, tuple[int, int]]] | None = None,
                 ) -> None:
        if blocks is None:
            groups: dict[tuple[Any, ...], list[str]] = {}
            for name, value in arrays.items():
                groups.setdefault((value.dtype.str, value.shape), []).append(name)
            stacked: list[np.ndarray] = []
            where: dict[str, tuple[int, int]] = {}
            for names in groups.values():
                for j, name in enumerate(names):
                    where[name] = (len(stacked), j)
                stacked.append(np.stack([arrays[n] for n in names]))
            blocks = (stacked, where)
        self.blocks, self.where = blocks
        self.state = state if state is not None else {}
        for name, (b, j) in self.where.items():
            setattr(self, name, self.blocks[b][j])

    def __getattr__(self, name: str) -> Any:  # the arrays, set in __init__ (for the type checker)
        raise AttributeError(name)

    def take(self, idx: IntArray) -> _Worlds:
        return _Worlds({}, {k: np.take(v, idx, axis=-1) for k, v in self.state.items()},
                       ([np.take(b, idx, axis=-1) for b in self.blocks], self.where))


@dataclass
class _Sub:
    """The subsystem in force per world: p, landmark id, alpha_p, alpha_p / 2, x_LMp, y_LMp."""

    p: IntArray
    lid: IntArray
    alpha: FloatArray
    ah: FloatArray
    lx: FloatArray
    ly: FloatArray

    def take(self, idx: IntArray) -> _Sub:
        return _Sub(self.p[idx], self.lid[idx], self.alpha[idx], self.ah[idx], self.lx[idx],
                    self.ly[idx])

    def subsystem(self, j: int) -> Subsystem:
        return Subsystem(p=int(self.p[j]), landmark=int(self.lid[j]), alpha=float(self.alpha[j]),
                         xl=float(self.lx[j]), yl=float(self.ly[j]))


# (inv, sx, sy, outside, clear): sum_k beta_k / W_k, sum_k beta_k / W_k^2 (x - o_k1), the same
# in y, all W_k > 0, and the clearance min_k |x - o_k| - (r_ok + r_a), per world.
_Pass = tuple[FloatArray, FloatArray, FloatArray, BoolArray, FloatArray]


def _take_pass(p: _Pass, idx: IntArray) -> _Pass:
    return p[0][idx], p[1][idx], p[2][idx], p[3][idx], p[4][idx]


class _Workspace:
    """Scratch arrays, reused across calls (ufuncs write into them with out=): fresh
    arrays of a few hundred kB would cost page faults on every allocation."""

    def __init__(self) -> None:
        self._bufs: dict[tuple[Any, ...], list[np.ndarray]] = {}

    def get(self, tag: str, shape: tuple[int, int], n: int, dtype: Any = float,
            ) -> list[np.ndarray]:
        key = (tag, shape, dtype)
        bufs = self._bufs.get(key)
        if bufs is None:
            if len(self._bufs) > 16:
                self._bufs.clear()
            bufs = [np.empty(shape, dtype) for _ in range(n)]
            self._bufs[key] = bufs
        return bufs


class _Table:
    """The per-step rows of every world, stored step by step for the worlds alive."""

    def __init__(self) -> None:
        self.ids: list[IntArray] = []
        self.cols: dict[str, list[np.ndarray]] = {c: [] for c in COLUMNS}

    def add(self, ids: IntArray, values: dict[str, np.ndarray]) -> None:
        self.ids.append(ids)
        for c in COLUMNS:
            self.cols[c].append(values[c])

    def split(self, count: int) -> list[dict[str, np.ndarray]]:
        ids = np.concatenate(self.ids) if self.ids else np.zeros(0, np.intp)
        order = np.argsort(ids, kind="stable")  # per world, rows stay in time order
        bounds = np.searchsorted(ids[order], np.arange(count + 1))
        out: list[dict[str, np.ndarray]] = [{} for _ in range(count)]
        for c in COLUMNS:
            col = np.concatenate(self.cols[c])[order] if self.ids else np.zeros(0)
            if c in ("subsystem", "landmark"):
                col = col.astype(np.int64)
            for i in range(count):
                out[i][c] = col[bounds[i]:bounds[i + 1]]
        return out


class _Summaries:
    """Running figures of `Run.summary()` per world, for runs kept without their table."""

    def __init__(self, count: int) -> None:
        self.path = np.zeros(count)
        self.closest = np.full(count, math.inf)
        self.switches = np.zeros(count, np.intp)
        self.max_steer = np.full(count, -math.inf)
        self.rows = np.zeros(count, np.intp)
        self.last_x = np.zeros(count)
        self.last_y = np.zeros(count)
        self.last_th = np.zeros(count)
        self.last_t = np.zeros(count)
        self.last_p = np.zeros(count, np.intp)

    def add(self, ids: IntArray, v: dict[str, np.ndarray]) -> None:
        x, y = v["x"], v["y"]
        old = self.rows[ids] > 0
        step = np.hypot(x - self.last_x[ids], y - self.last_y[ids])
        self.path[ids] += np.where(old, step, 0.0)
        self.switches[ids] += old & (v["subsystem"] != self.last_p[ids])
        self.closest[ids] = np.fmin(self.closest[ids], v["clearance"])
        self.max_steer[ids] = np.fmax(self.max_steer[ids], np.abs(v["steering_angle"]))
        self.rows[ids] += 1
        self.last_x[ids], self.last_y[ids], self.last_th[ids] = x, y, v["theta"]
        self.last_t[ids] = v["t"]
        self.last_p[ids] = v["subsystem"]


class BatchSimulator:
    """Integrates a batch of worlds sharing model, steering law, rule, mode and dt.

    Per output step and world, as `integration.simulate` does: the rule (12)/(26) or Def. 8.1
    with (39) selects the subsystem at the step's start and holds it; the law (16)/(27),
    (43)/(46) or `feasible_steering_law` (with `limit_speed`) acts on the gradient (14)-(15)/
    (28)-(29); classical RK4 advances the state (paper), with per-world step halving on
    W_k <= 0, a move beyond `safe_fraction` of the clearance or a rise of L_p (11)/(25)
    (safe: each world keeps its own level and progress through the step, and its own clock,
    `_run_safe`), or with the command held and sent through the body frame (sampled, zero
    inside the target). A run stops at the target (if
    `stop_at_target`), at t_final, on a collision (the straight move enters a disk, W_k <= 0),
    on a step underflow, or when the windowed stall test of `StallDetector` fires.

    `stats` counts world evaluations (for the benchmark's flop estimate) and the decisions
    handed to the core (`fallback_*`); `timings` has the last run's wall times.
    """

    def __init__(self, scenarios: Sequence[Scenario], mode: str | None = None) -> None:
        if not scenarios:
            raise ValueError("BatchSimulator: no scenarios")
        keys = {batch_key(sc, mode) for sc in scenarios}
        if len(keys) != 1:
            raise ValueError("BatchSimulator: the worlds of one batch must share model, "
                             f"steering, rule, mode and dt; got {sorted(keys)} (use "
                             "simulate_many)")
        for sc in scenarios:
            if not batchable(sc):
                raise ValueError(f"BatchSimulator: {sc.name} has escape.enabled, planned "
                                 "landmarks or limits; the batch implements none of them "
                                 "(simulate_many runs it alone)")
        self.model, self.steering, self.rule, self.mode, self.dt = next(iter(keys))
        if self.mode not in MODES:
            raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {self.mode!r}")
        self.scenarios = list(scenarios)
        self._systems: list[System | None] = [None] * len(self.scenarios)
        self.cand: tuple[Any, ...] = ()
        self.car = self.model == "car"
        self.feasible = self.steering == "feasible"
        self.stats: Counter[str] = Counter()
        # Wall times of the last run: the integration loop, and run() with the output.
        self.timings: dict[str, float] = {}
        self._ws = _Workspace()
        self._integrators: dict[int, Integrator] = {}
        self.worlds = self._build()

    def flop_estimate(self) -> float:
        """Element operations done so far (`stats` times `FLOPS`), every ufunc element
        operation counted as one flop (a division, sqrt, compare or gather too)."""
        q = self.worlds.reach2.shape[0]
        c = self.cand[4] if self.rule == "detection" else self.worlds.thr.shape[0]
        model = ("car_feasible" if self.feasible else "car") if self.car else "point_mass"
        total = 0.0
        for key, (per_world, per_obstacle, per_candidate) in FLOPS.items():
            name, _, which = key.partition(":")
            if which and which != model:
                continue
            total += self.stats[name] * (per_world + per_obstacle * q + per_candidate * c)
        return total

    # --- the batch's arrays ---------------------------------------------------------------

    def system(self, world: int) -> System:
        """The core's closed loop of world `world` (built when a decision needs it)."""
        sy = self._systems[world]
        if sy is None:
            sy = self._systems[world] = self.scenarios[world].build_system()
        return sy

    def _build(self) -> _Worlds:
        """The per-world arrays, from the scenarios with the expressions the core's
        constructors use (`LyapunovField`, `HierarchicalRule`, `DetectionRule`, `System`),
        so each is the core's float."""
        scs = self.scenarios
        count = len(scs)
        q = max(1, *(len(sc.obstacles) for sc in scs))
        arr: dict[str, np.ndarray] = {}

        def col(fn: Any, dtype: Any = float) -> np.ndarray:
            return np.array([fn(sc) for sc in scs], dtype=dtype)

        arr["ids"] = np.arange(count)
        arr["a"] = col(lambda sc: float(sc.target[0]))
        arr["b"] = col(lambda sc: float(sc.target[1]))
        arr["eps2"] = col(lambda sc: float(sc.gains.epsilon) ** 2)
        arr["gamma"] = col(lambda sc: float(sc.gains.gamma))
        arr["radius"] = col(lambda sc: sc.target_radius)
        arr["nmu"] = col(lambda sc: -sc.gains.mu)          # (-mu) * f, as Python parses it
        arr["nvarphi"] = col(lambda sc: -sc.gains.varphi)
        arr["sf"] = col(lambda sc: sc.integration.safe_fraction)
        arr["stop"] = col(lambda sc: sc.integration.stop_at_target, bool)
        arr["steps"] = col(lambda sc: round(sc.integration.t_final / self.dt), np.intp)
        arr["stall_on"] = col(lambda sc: sc.stall.enabled, bool)
        arr["st_speed"] = col(lambda sc: sc.stall.speed)
        arr["st_grad"] = col(lambda sc: sc.stall.gradient)
        arr["dwell"] = col(lambda sc: sc.stall.dwell)
        arr["has_obs"] = col(lambda sc: len(sc.obstacles) > 0, bool)
        arr["x_start"] = col(lambda sc: float(sc.start[0]))
        arr["y_start"] = col(lambda sc: float(sc.start[1]))
        arr["th_start"] = col(lambda sc: float(sc.start[2]))
        if self.car:
            arr["vmax"] = col(lambda sc: sc.car.v_max)
            arr["chi"] = col(lambda sc: sc.car.chi)
            arr["eta"] = col(lambda sc: sc.car.eta)
            arr["heta"] = col(lambda sc: 0.5 * sc.car.eta)  # (0.5 * eta) * w of (41)
            arr["rho"] = col(lambda sc: sc.car.rho)
        # Obstacles, (q, worlds); padding: at _FAR, reach 0, beta 0.
        for name in ("reach", "reach2", "beta2"):
            arr[name] = np.zeros((q, count))
        arr["oxy"] = np.full((2, q, count), _FAR)
        size = np.ones(count)
        for i, sc in enumerate(scs):
            o = sc.obstacles
            k = len(o)
            reach = np.asarray(o[:, 2], dtype=float) + float(sc.robot_radius)  # r_ok + r_a
            arr["oxy"][0, :k, i] = o[:, 0]
            arr["oxy"][1, :k, i] = o[:, 1]
            arr["reach"][:k, i] = reach
            arr["reach2"][:k, i] = reach * reach      # (r_ok + r_a)^2, as field.discs
            arr["beta2"][:k, i] = 2.0 * np.asarray(sc.gains.beta, dtype=float)
            pts = [abs(arr["a"][i]), abs(arr["b"][i]), abs(arr["x_start"][i]),
                   abs(arr["y_start"][i])]
            if k:
                pts += [float(np.max(np.abs(o[:, 0]) + reach)),
                        float(np.max(np.abs(o[:, 1]) + reach))]
            size[i] = 1.0 + max(pts)
        arr["size"] = size
        arr["maxreach"] = np.max(arr["reach"], axis=0)
        if self.rule == "detection":
            self._build_detection(arr)
        else:
            self._build_hierarchical(arr)
        return _Worlds(arr)

    def _build_detection(self, arr: dict[str, np.ndarray]) -> None:
        """Candidates of (39) per world (the landmarks, then the target as id n) in the order
        of d_p = |U - x_LMp| (stable: lowest id first on ties), the order
        `DetectionRule.select` walks; d_p is the core's np.hypot. Kept by world id (not
        compacted with the worlds), in `self.cand`: x, y, d_p, id."""
        scs = self.scenarios
        count = len(scs)
        c = max(len(sc.landmarks) for sc in scs) + 2  # the last row: never a neighbour
        cx = np.full((c, count), _FAR)
        cy = np.full((c, count), _FAR)
        dtt = np.full((c, count), math.inf)
        clid = np.full((c, count), -1, np.intp)
        r2 = np.zeros(count)
        spsi = np.zeros(count)
        cpsi = np.zeros(count)
        lam = np.zeros(count)
        for i, sc in enumerate(scs):
            assert sc.detection is not None
            target = (float(sc.target[0]), float(sc.target[1]))
            positions = np.vstack([np.asarray(sc.landmarks[:, :2], dtype=float).reshape(-1, 2),
                                   np.asarray([target])])
            d = np.hypot(positions[:, 0] - target[0], positions[:, 1] - target[1])
            order = sorted(range(len(d)), key=lambda j, d=d: float(d[j]))
            n = len(order)
            cx[:n, i] = positions[order, 0]
            cy[:n, i] = positions[order, 1]
            dtt[:n, i] = d[order]
            clid[:n, i] = order
            r = float(sc.detection.range_)
            psi = float(sc.detection.half_angle)
            r2[i] = r * r
            spsi[i] = math.sin(psi)
            cpsi[i] = math.cos(psi)
            lam[i] = float(sc.gains.lam)
        self.cand = (cx.ravel(), cy.ravel(), dtt.ravel(), clid.ravel(), c)
        reach = np.sqrt(r2) + _NEIGHBOUR_MARGIN * np.sqrt(r2)
        arr.update(r2=r2, r2hi=r2 * (1.0 + _SQ_BAND), r2lo=r2 * (1.0 - _SQ_BAND), spsi=spsi,
                   cpsi=cpsi, lam=lam, nb_reach2=reach * reach * (1.0 + 1e-9),
                   nb_margin=_NEIGHBOUR_MARGIN * np.sqrt(r2),
                   nb_stale2=(_NEIGHBOUR_MARGIN * np.sqrt(r2) * (1.0 - 1e-9)) ** 2)

    def _build_hierarchical(self, arr: dict[str, np.ndarray]) -> None:
        """Thresholds d_LMp of (8) (math.hypot from the start, as the core) and the
        subsystems in rank order (the target last)."""
        scs = self.scenarios
        count = len(scs)
        n = max(1, *(len(sc.landmarks) for sc in scs))
        thr = np.full((n, count), math.inf)
        hp = np.zeros((n + 1, count), np.intp)
        hlid = np.full((n + 1, count), -1, np.intp)
        halpha = np.zeros((n + 1, count))
        hlx = np.zeros((n + 1, count))
        hly = np.zeros((n + 1, count))
        x0 = np.zeros(count)
        y0 = np.zeros(count)
        for i, sc in enumerate(scs):
            landmarks = sc.landmarks[:, :2]
            m = len(landmarks)
            x0[i], y0[i] = float(sc.start[0]), float(sc.start[1])
            d_lm = [math.hypot(lx - x0[i], ly - y0[i]) for lx, ly in landmarks]
            order = sorted(range(m), key=lambda j, d_lm=d_lm: d_lm[j])
            alpha = sc.gains.alpha
            for k, j in enumerate(order):
                thr[k, i] = d_lm[j]
                hp[k, i], hlid[k, i], halpha[k, i] = k + 1, j, float(alpha[j])
                hlx[k, i], hly[k, i] = float(landmarks[j][0]), float(landmarks[j][1])
            hp[m, i], hlid[m, i], halpha[m, i] = m + 1, m, float(alpha[m])
            hlx[m, i], hly[m, i] = float(sc.target[0]), float(sc.target[1])
        arr.update(thr=thr, hp=hp, hlid=hlid, halpha=halpha, hlx=hlx, hly=hly, x0=x0, y0=y0)

    # --- switching rules ------------------------------------------------------------------

    def _select(self, P: _Worlds, x: FloatArray, y: FloatArray) -> _Sub:
        self.stats["select"] += x.size
        if self.rule == "detection":
            return self._select_detection(P, x, y)
        return self._select_hierarchical(P, x, y)

    def _from_core(self, P: _Worlds, sub: _Sub, fallback: BoolArray, x: FloatArray,
                   y: FloatArray) -> None:
        """The core's rule decides the worlds near a boundary (or at NaN)."""
        self._from_core_ids(P.ids, sub, fallback, x, y)

    def _from_core_ids(self, ids: IntArray, sub: _Sub, fallback: BoolArray, x: FloatArray,
                       y: FloatArray) -> None:
        for j in np.flatnonzero(fallback).tolist():
            self.stats["fallback_select"] += 1
            s = self.system(int(ids[j])).rule.select(float(x[j]), float(y[j]))
            sub.p[j], sub.lid[j], sub.alpha[j] = s.p, s.landmark, s.alpha
            sub.ah[j], sub.lx[j], sub.ly[j] = s.alpha * 0.5, s.xl, s.yl

    def _select_hierarchical(self, P: _Worlds, x: FloatArray, y: FloatArray) -> _Sub:
        """(12)/(26): subsystem p + 1 while d_LMp <= d < d_LM(p+1), d = |x - x(t0)|.

        The count of thresholds <= d is `bisect_right` of the core; d within 1e-12 of a
        threshold (math.hypot there, sqrt here) goes to the core.
        """
        dx = x - P.x0
        dy = y - P.y0
        d = np.sqrt(dx * dx + dy * dy)
        rank = np.add.reduce(P.thr <= d, axis=0, dtype=np.intp)
        near = np.logical_or.reduce(np.abs(P.thr - d) <= _DIST_BAND * d, axis=0)
        fallback = near | ~np.isfinite(d)
        cols = np.arange(x.size)
        alpha = P.halpha[rank, cols]
        sub = _Sub(P.hp[rank, cols], P.hlid[rank, cols], alpha, alpha * 0.5, P.hlx[rank, cols],
                   P.hly[rank, cols])
        if fallback.any():
            self._from_core(P, sub, fallback, x, y)
        return sub

    def _select_detection(self, P: _Worlds, x: FloatArray, y: FloatArray) -> _Sub:
        """Def. 8.1 and (39): of the candidates with (3) d_p <= |x - U|, (2) |x - x_LMp| <= r
        and (1) the bearing within psi of the target's, the one of least d_p (lowest id on
        ties).

        A world's selection is recomputed only once it has left the ball in which it
        provably cannot change (`_detect` returns its radius: the distance to the nearest
        band edge of any condition of any candidate on the neighbour list, and to the
        list's own limit); inside it, every condition keeps its value, so the core would
        select the same.
        """
        st = P.state
        w = x.size
        if "sel_p" not in st:
            st["sel_x"] = np.full(w, math.nan)
            st["sel_y"] = np.full(w, math.nan)
            st["sel_m2"] = np.zeros(w)
            for name in ("sel_p", "sel_lid"):
                st[name] = np.zeros(w, np.intp)
            for name in ("sel_alpha", "sel_lx", "sel_ly"):
                st[name] = np.zeros(w)
        ddx = x - st["sel_x"]
        ddy = y - st["sel_y"]
        redo = np.flatnonzero(~(ddx * ddx + ddy * ddy < st["sel_m2"]))
        if redo.size:
            self.stats["select_computed"] += redo.size
            every = redo.size == w
            pick = (lambda v: v) if every else (lambda v: v[..., redo])
            xs, ys = pick(x), pick(y)
            ids = pick(P.ids)
            # A world outside its list's limit is outside its ball: only these lists matter.
            nb = self._neighbours(P, redo, xs, ys)
            sub, m2 = self._detect(
                ids, nb, xs, ys, pick(P.a), pick(P.b), pick(P.spsi), pick(P.cpsi), pick(P.r2),
                pick(P.r2lo), pick(P.r2hi), pick(P.lam), pick(st["nb_x"]), pick(st["nb_y"]),
                pick(P.nb_margin))
            st["sel_x"][redo], st["sel_y"][redo], st["sel_m2"][redo] = xs, ys, m2
            st["sel_p"][redo], st["sel_lid"][redo] = sub.p, sub.lid
            st["sel_alpha"][redo], st["sel_lx"][redo], st["sel_ly"][redo] = (sub.alpha, sub.lx,
                                                                               sub.ly)
        alpha = st["sel_alpha"].copy()
        return _Sub(st["sel_p"].copy(), st["sel_lid"].copy(), alpha, alpha * 0.5,
                    st["sel_lx"].copy(), st["sel_ly"].copy())

    def _detect(self, ids: IntArray, nb: IntArray, x: FloatArray, y: FloatArray,
                a: FloatArray, b: FloatArray, spsi: FloatArray, cpsi: FloatArray,
                r2: FloatArray, r2lo: FloatArray, r2hi: FloatArray, lam: FloatArray,
                nb_x: FloatArray, nb_y: FloatArray,
                nb_margin: FloatArray) -> tuple[_Sub, FloatArray]:
        """The selection of Def. 8.1 / (39) on the neighbour lists `nb` (every candidate
        that can meet (2) and (3) here, `_neighbours`), and the squared radius of the ball
        about (x, y) in which it cannot change.

        (2) and (3) are tested on squared distances and sqrt, (1) as dot sin(psi) -
        |cross| cos(psi) >= 0 (= |d||u| sin(psi - angle)), without atan2, each with its
        band moved in (strict) and out (loose): the core's decision (math.hypot, atan2)
        lies between the two, so where they agree it is the core's, and where they do not
        the world goes to `DetectionRule.select`.

        The ball: moving by delta changes |x - x_LMp| and |x - U| by at most delta and, for
        delta <= half of both, the angle between them by at most 1.2 delta (1/|x - x_LMp| +
        1/|x - U|) (law of sines); |sin(psi - angle)| - 1e-9 bounds the angle's distance
        to the sector's band. The radius is the least of these distances to the band
        edges over the list, and the list's own margin, shrunk by 1e-6 for rounding.
        """
        fcx, fcy, fdtt, fclid, c = self.cand
        total = len(self.scenarios)
        at = nb * total + ids
        cx, cy, dtt = np.take(fcx, at), np.take(fcy, at), np.take(fdtt, at)
        self.stats["select_pairs"] += at.size
        dx = cx - x
        dy = cy - y
        d2 = dx * dx + dy * dy
        ux = a - x
        uy = b - y
        rt = np.sqrt(ux * ux + uy * uy)
        s = (dx * ux + dy * uy) * spsi - np.abs(dx * uy - dy * ux) * cpsi
        d = np.sqrt(d2)
        tol = d * (rt * _ANGLE_BAND)                # the sector's band, |d||u| 1e-9
        # Each condition with its band moved in (strict) and out (loose).
        strict = (d2 <= r2lo) & (dtt <= rt * (1.0 - _DIST_BAND)) & (s >= tol)
        loose = (d2 <= r2hi) & (dtt <= rt * (1.0 + _DIST_BAND)) & (s >= -tol)
        fallback = (np.logical_or.reduce(strict != loose, axis=0)
                    | ~(np.isfinite(x) & np.isfinite(y)))
        rank = np.min(np.where(strict, nb, c), axis=0)  # the least d_p detected
        found = rank < c
        pos = np.where(found, rank, 0) * total + ids
        lid = np.where(found, np.take(fclid, pos), -1)
        alpha = np.where(found, lam, 0.0)
        sub = _Sub(lid + 1, lid, alpha, alpha * 0.5, np.where(found, np.take(fcx, pos), 0.0),
                   np.where(found, np.take(fcy, pos), 0.0))
        # The ball in which no condition reaches its band.
        r = np.sqrt(r2)
        m_range = np.abs(d - r) - 4.0 * _SQ_BAND * r
        m_ahead = np.abs(rt - dtt) - 2.0 * _DIST_BAND * rt
        m_sector = np.minimum(0.5 * np.minimum(d, rt),
                              (np.abs(s) - tol) / (1.2 * (d + rt)))
        radius = np.min(np.minimum(np.minimum(m_range, m_ahead), m_sector), axis=0)
        ex = x - nb_x
        ey = y - nb_y
        radius = np.minimum(radius, nb_margin - np.sqrt(ex * ex + ey * ey))
        radius = radius * (1.0 - 1e-6) - 1e-9 * (1.0 + rt + r)
        m2 = np.where((radius > 0.0) & ~fallback, radius * radius, 0.0)
        if fallback.any():
            self._from_core_ids(ids, sub, fallback, x, y)
        return sub, m2

    def _neighbours(self, P: _Worlds, idx: IntArray, x: FloatArray,
                    y: FloatArray) -> IntArray:
        """The neighbour lists of the worlds `idx` (at (x, y)): the ranks of the candidates
        that can meet (2) and (3) there, in rank order, padded with the last candidate row
        (never detected).

        A list made at a (the anchor) holds the candidates with |a - x_LMp| <= r + m and
        d_p <= |a - U| + m (m = margin r, both with relative slack 1e-9); while
        |x - a| < m every candidate with |x - x_LMp| <= r and d_p <= |x - U| (even within
        the bands) is on it, by the triangle inequality. Lists older than that are remade.
        """
        st = P.state
        w = P.ids.size
        fcx, fcy, fdtt, _, c = self.cand
        total = len(self.scenarios)
        if "nb" not in st:
            st["nb"] = np.full((1, w), c - 1, np.intp)
            st["nb_x"] = np.full(w, math.nan)
            st["nb_y"] = np.full(w, math.nan)
        ddx = x - st["nb_x"][idx]
        ddy = y - st["nb_y"][idx]
        stale = np.flatnonzero(~(ddx * ddx + ddy * ddy < P.nb_stale2[idx]))
        if stale.size:
            self.stats["neighbour_lists"] += stale.size
            xs, ys = x[stale], y[stale]
            which = idx[stale]
            at = np.arange(c)[:, None] * total + P.ids[which]
            cx, cy, dtt = np.take(fcx, at), np.take(fcy, at), np.take(fdtt, at)
            dx = cx - xs
            dy = cy - ys
            ux = P.a[which] - xs
            uy = P.b[which] - ys
            rt = np.sqrt(ux * ux + uy * uy)
            ok = ((dx * dx + dy * dy <= P.nb_reach2[which])
                  & (dtt <= (rt + P.nb_margin[which]) * (1.0 + 1e-9)))
            ok[-1] = False
            key = np.where(ok, np.arange(c)[:, None], c - 1)
            key.sort(axis=0)
            k = max(1, int(np.max(np.count_nonzero(ok, axis=0))))
            nb = st["nb"]
            if k > nb.shape[0]:
                nb = np.vstack([nb, np.full((k - nb.shape[0], w), c - 1, np.intp)])
                st["nb"] = nb
            nb[:, which] = key[:nb.shape[0]]
            st["nb_x"][which] = xs
            st["nb_y"][which] = ys
        return st["nb"][:, idx]

    # --- the field and the laws -----------------------------------------------------------

    def _pass(self, P: _Worlds, x: FloatArray, y: FloatArray,
              terms: bool) -> tuple[FloatArray, ...]:
        """The obstacle sums of (25), (28)-(29) at (x, y) per world, and with `terms` also
        all W_k > 0 and the clearance (`LyapunovField.obstacle_terms`), from one evaluation
        of every W_k (24); bit for bit the floats of `gradient_sums_loop`.

        With D_k = |x - o_k|^2 - (r_ok + r_a)^2 the core's W_k = 0.5 |x - o_k|^2 -
        (r_ok + r_a)^2 / 2 is exactly D_k / 2 (halving commutes with rounding), so
        beta_k / W_k = (2 beta_k) / D_k and beta_k / W_k^2 = 2 ((beta_k / W_k) / D_k), and
        each term of sum_k beta_k / W_k^2 (x - o_k1) is twice the float of
        ((beta_k / W_k) / D_k) (x - o_k1): the same floats with one operation less.
        """
        w = P.reach2.shape[1]
        if w > _PASS_CHUNK:  # column chunks whose scratch arrays stay in cache
            parts = [self._pass_chunk(P, x, y, terms, lo, min(w, lo + _PASS_CHUNK))
                     for lo in range(0, w, _PASS_CHUNK)]
            return tuple(np.concatenate(z) for z in zip(*parts, strict=True))
        return self._pass_chunk(P, x, y, terms, 0, w)

    def _pass_chunk(self, P: _Worlds, x: FloatArray, y: FloatArray, terms: bool, lo: int,
                    hi: int) -> tuple[FloatArray, ...]:
        """`_pass` for the worlds lo:hi."""
        q = P.reach2.shape[0]
        w = hi - lo
        x, y = x[lo:hi], y[lo:hi]
        oxy, reach2, beta2, reach = (P.oxy[..., lo:hi], P.reach2[:, lo:hi], P.beta2[:, lo:hi],
                                     P.reach[:, lo:hi])
        self.stats["obstacle_sums"] += w
        dxy, sq = self._ws.get("pass2", (2, q, w), 2)
        d2, dd = self._ws.get("pass1", (q, w), 2)
        (terms3,) = self._ws.get("pass3", (3, q, w), 1)
        pos = np.empty((2, 1, w))
        pos[0, 0] = x
        pos[1, 0] = y
        np.subtract(pos, oxy, out=dxy)            # x - o_k1, y - o_k2
        np.multiply(dxy, dxy, out=sq)
        np.add(sq[0], sq[1], out=d2)
        np.subtract(d2, reach2, out=dd)           # D_k = 2 W_k (24)
        np.divide(beta2, dd, out=terms3[0])       # beta_k / W_k
        np.divide(terms3[0], dd, out=sq[0])       # (beta_k / W_k^2) / 2
        np.multiply(sq[0], dxy, out=terms3[1:])
        sums = _seqsum(terms3)
        inv, sx, sy = sums[0], sums[1] * 2.0, sums[2] * 2.0
        if not terms:
            return inv, sx, sy
        self.stats["obstacle_terms"] += w
        outside = np.logical_and.reduce(dd > 0.0, axis=0)
        np.sqrt(d2, out=d2)
        np.subtract(d2, reach, out=d2)
        return inv, sx, sy, outside, d2.min(axis=0)

    def _gradient(self, P: _Worlds, x: FloatArray, y: FloatArray, sub: _Sub, inv: FloatArray,
                  sx: FloatArray, sy: FloatArray) -> tuple[FloatArray, ...]:
        """(f, g) of (28)-(29) ((14)-(15) without obstacles), as `LyapunovField.gradient`,
        and H (23) and |x - x_LMp|^2 for L_p. With alpha_p = 0 the landmark terms are exact
        zeros; with no obstacles the sums are."""
        self.stats["gradient"] += x.size
        xa = x - P.a
        yb = y - P.b
        h = 0.5 * (xa * xa + yb * yb) + P.eps2
        xl = x - sub.lx
        yl = y - sub.ly
        t = xl * xl + yl * yl
        coeff = P.gamma + sub.ah * t           # gamma + (alpha_p 0.5) |x - x_LMp|^2
        ahh = sub.alpha * h
        f = ahh * xl
        g = ahh * yl
        coeff = coeff + inv
        f = f - h * sx
        g = g - h * sy
        return f + coeff * xa, g + coeff * yb, h, t

    def _value(self, P: _Worlds, h: FloatArray, t: FloatArray, sub: _Sub,
               inv: FloatArray) -> FloatArray:
        """L_p of (11)/(25): gamma H + alpha_p V_p H + H sum_k beta_k / W_k."""
        self.stats["value"] += h.size
        return P.gamma * h + (sub.alpha * (0.5 * t)) * h + h * inv

    def _law(self, P: _Worlds, f: FloatArray, g: FloatArray, c: FloatArray | None,
             s: FloatArray | None) -> tuple[FloatArray, FloatArray]:
        """The command: (16)/(27) for the point mass; (43) with kappa (46), or
        `feasible_steering_law`, then `limit_speed`, for the car (cos, sin of the heading)."""
        self.stats["law"] += f.size
        if not self.car:
            return P.nmu * f, P.nvarphi * g
        assert c is not None and s is not None
        k = P.vmax / (P.chi + np.abs(f) + np.abs(g))
        if not self.feasible:
            v = -k * (f * c + g * s)
            w = (2.0 * k / P.eta) * (f * s - g * c)
        else:
            a = f * c + g * s
            b = f * s - g * c
            ww = (2.0 * k / P.eta) * b
            p1 = k * np.abs(a)
            p2 = P.rho * np.abs(ww)
            mx = np.where(p2 > p1, p2, p1)               # Python's max(p1, p2)
            speed = np.where(mx < P.vmax, mx, P.vmax)    # Python's min(v_max, mx)
            v = np.where(a != 0.0, -np.copysign(speed, a), speed)
            ratio = np.abs(v) / p2
            scale = np.where(ratio < 1.0, ratio, 1.0)
            w = np.where(ww == 0.0, 0.0, ww * scale)
        speed = np.abs(v)                                # limit_speed, model car
        over = ~(speed <= P.vmax)
        if over.any():
            scale = P.vmax / speed
            v = np.where(over, v * scale, v)
            w = np.where(over, w * scale, w)
        return v, w

    def _rates(self, P: _Worlds, v: FloatArray, w: FloatArray, c: FloatArray | None,
               s: FloatArray | None) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(5): (v, w, 0); (41): v cos th - (eta/2) w sin th, v sin th + (eta/2) w cos th, w."""
        self.stats["rates"] += v.size
        if not self.car:
            return v, w, np.zeros_like(v)
        half = P.heta * w
        return v * c - half * s, v * s + half * c, w

    def _trig(self, th: FloatArray) -> tuple[FloatArray | None, FloatArray | None]:
        if not self.car:
            return None, None
        self.stats["trig"] += th.size
        return np.cos(th), np.sin(th)

    def _closed_loop(self, P: _Worlds, x: FloatArray, y: FloatArray, th: FloatArray,
                     sub: _Sub) -> tuple[FloatArray, FloatArray, FloatArray]:
        """`System.closed_loop`: the rates under the law of `sub` at (x, y, th)."""
        inv, sx, sy = self._pass(P, x, y, terms=False)
        f, g, _, _ = self._gradient(P, x, y, sub, inv, sx, sy)
        c, s = self._trig(th)
        v, w = self._law(P, f, g, c, s)
        return self._rates(P, v, w, c, s)

    def _rk4(self, P: _Worlds, x: FloatArray, y: FloatArray, th: FloatArray,
             h: float | FloatArray, k1: tuple[FloatArray, ...],
             rates: Any) -> tuple[FloatArray, ...]:
        """`integration.rk4_step`, the same association of every operation."""
        self.stats["rk4"] += x.size
        hh = 0.5 * h
        h6 = h / 6.0
        if not self.car:
            # theta' = 0: every stage's theta, and the new one, is theta + h * 0.0 = theta + 0.0.
            t0 = th + 0.0
            k2 = rates(x + hh * k1[0], y + hh * k1[1], t0)
            k3 = rates(x + hh * k2[0], y + hh * k2[1], t0)
            k4 = rates(x + h * k3[0], y + h * k3[1], t0)
            return (x + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                    y + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]), t0)
        k2 = rates(x + hh * k1[0], y + hh * k1[1], th + hh * k1[2])
        k3 = rates(x + hh * k2[0], y + hh * k2[1], th + hh * k2[2])
        k4 = rates(x + h * k3[0], y + h * k3[1], th + h * k3[2])
        return (x + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                y + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
                th + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]))

    # --- tests with a threshold -----------------------------------------------------------

    def _in_target(self, P: _Worlds, x: FloatArray, y: FloatArray,
                   th: FloatArray) -> BoolArray:
        """|x - U| <= r_tau (`System.in_target`; math.hypot there, the core decides near it)."""
        self.stats["in_target"] += x.size
        dx = x - P.a
        dy = y - P.b
        d = np.sqrt(dx * dx + dy * dy)
        inside = d <= P.radius
        near = (np.abs(d - P.radius) <= _DIST_BAND * P.radius) | ~np.isfinite(d)
        for j in np.flatnonzero(near).tolist():
            self.stats["fallback_in_target"] += 1
            inside[j] = self.system(int(P.ids[j])).in_target(
                (float(x[j]), float(y[j]), float(th[j])))
        return inside

    def _segment_hits(self, P: _Worlds, ax: FloatArray, ay: FloatArray, bx: FloatArray,
                      by: FloatArray, clear: FloatArray) -> IntArray:
        """`segment_hits_obstacle`: the first obstacle the straight move a -> b enters, or -1.

        Only worlds whose move is not clearly shorter than half the clearance at a are
        tested: with clear > 2 |b - a| + margin no point of the move comes near a disk, and
        the core's test gives -1 there (its rounding is far below the margin).
        """
        self.stats["segment_filter"] += ax.size
        ex = bx - ax
        ey = by - ay
        length2 = ex * ex + ey * ey
        hits = np.full(ax.size, -1, np.intp)
        safe = clear > 2.0 * np.sqrt(length2) + _SEGMENT_MARGIN * (P.size + np.abs(ax)
                                                                   + np.abs(ay))
        idx = np.flatnonzero(P.has_obs & ~safe)
        if not idx.size:
            return hits
        self.stats["segment_tests"] += idx.size
        ox, oy, reach2 = (np.take(a, idx, axis=-1) for a in (P.oxy[0], P.oxy[1], P.reach2))
        exi, eyi, l2 = ex[idx], ey[idx], length2[idx]
        cx = ox - ax[idx]
        cy = oy - ay[idx]
        u = np.where(l2 > 0.0, np.clip((cx * exi + cy * eyi) / l2, 0.0, 1.0), 0.0)
        gx = cx - u * exi
        gy = cy - u * eyi
        hit = gx * gx + gy * gy - reach2 <= 0.0
        first = np.argmax(hit, axis=0)
        hits[idx] = np.where(hit[first, np.arange(idx.size)], first, -1)
        return hits

    # --- safe mode ------------------------------------------------------------------------

    def _integrator(self, world: int) -> Integrator:
        integ = self._integrators.get(world)
        if integ is None:
            sc = self.scenarios[world]
            integ = Integrator(self.system(world), "safe", self.dt, sc.integration.safe_fraction)
            self._integrators[world] = integ
        return integ

    def _exact_acceptable(self, world: int, s: tuple[float, float, float],
                          cand: tuple[float, float, float], sub: Subsystem) -> bool:
        """The core's own acceptance test of a safe step, for a decision near its threshold."""
        return self._integrator(world)._acceptable(s, cand, sub)

    # --- sampled mode ---------------------------------------------------------------------

    def _sampled_plant(self, P: _Worlds, x: FloatArray, y: FloatArray, th: FloatArray,
                       v: FloatArray, w: FloatArray,
                       yaw: FloatArray) -> tuple[FloatArray, ...]:
        """`plant_step`: the command sent as a body-frame twist (`command_to_body` at the
        measured yaw), held while RK4 integrates the vehicle (`body_to_command` at its yaw)."""
        if self.car:  # twist (v, 0, w) and back: the command itself
            def rates(px: FloatArray, py: FloatArray,
                      pt: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
                c, s = np.cos(pt), np.sin(pt)
                return self._rates(P, v, w, c, s)
        else:
            cm, sm = np.cos(yaw), np.sin(yaw)
            lx = cm * v + sm * w
            ly = -sm * v + cm * w

            def rates(px: FloatArray, py: FloatArray,
                      pt: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
                c, s = np.cos(pt), np.sin(pt)
                return c * lx - s * ly, s * lx + c * ly, np.zeros_like(px)

        return self._rk4(P, x, y, th, self.dt, rates(x, y, th), rates)

    # --- the run --------------------------------------------------------------------------

    def run(self, summaries: bool = False) -> list[Run] | list[RunSummary]:
        """Simulate every world; a `Run` each (as `Scenario.run` returns), or with
        `summaries` a `RunSummary` each (no per-step table kept)."""
        with np.errstate(all="ignore"):  # W_k = 0 and NaN give numpy's inf/nan, as the core
            t0 = time.perf_counter()
            out = self._run(summaries)
            self.timings["run_s"] = time.perf_counter() - t0
            return out

    def _run(self, summaries: bool) -> list[Run] | list[RunSummary]:
        allw = self.worlds
        count = allw.ids.size
        dt = self.dt
        table = _Summaries(count) if summaries else _Table()
        status: list[str] = [""] * count
        collisions: list[Collision | None] = [None] * count
        stalls: list[Stall | None] = [None] * count
        window = _StallWindow(allw, dt)

        t0 = time.perf_counter()
        if self.mode == "safe":
            self._run_safe(table, status, stalls, window)
            self.timings["loop_s"] = time.perf_counter() - t0
            return self._results(table, status, collisions, stalls)
        P = allw
        x, y, th = allw.x_start.copy(), allw.y_start.copy(), allw.th_start.copy()
        cache: _Pass | None = None
        yaw_pm = np.array([measured_yaw(v) for v in th.tolist()]) if not self.car else None
        kmax = int(allw.steps.max())
        for k in range(kmax + 1):
            t = k * dt
            m = x.size
            self.stats["world_steps"] += m
            sub = self._select(P, x, y)
            if cache is None:
                cache = self._pass(P, x, y, terms=True)  # type: ignore[assignment]
            assert cache is not None
            inv, sx, sy, _outside, clear = cache
            in_t = self._in_target(P, x, y, th)
            if self.mode == "sampled":  # the pose as odometry carries it
                yaw = (np.array([measured_yaw(v) for v in th.tolist()]) if self.car
                       else yaw_pm[P.ids])  # type: ignore[index]
            else:
                yaw = th
            f, g, h, tl = self._gradient(P, x, y, sub, inv, sx, sy)
            c, s = self._trig(yaw)
            v, w = self._law(P, f, g, c, s)
            if self.mode == "sampled":  # the controller node commands zero in the target
                v = np.where(in_t, 0.0, v)
                w = np.where(in_t, 0.0, w)
            value = self._value(P, h, tl, sub, inv)
            table.add(P.ids, {
                "t": np.full(m, t), "x": x, "y": y, "theta": th, "v": v, "w": w,
                "steering_angle": self._steering_angle(P, v, w), "subsystem": sub.p,
                "landmark": sub.lid, "lyapunov": value,
                "clearance": np.where(P.has_obs, clear, math.inf)})
            # Stop: t_final, or the target (if stop_at_target).
            stop = (k == P.steps) | (P.stop & in_t)
            for j in np.flatnonzero(stop).tolist():
                status[int(P.ids[j])] = "reached" if in_t[j] else "timeout"
            # The windowed stall test, for the worlds that go on.
            stalled = window.update(self, k, t, P, ~stop, in_t, x, y, f, g)
            for j in np.flatnonzero(stalled).tolist():
                i = int(P.ids[j])
                status[i] = "stalled"
                stalls[i] = Stall(t, float(x[j]), float(y[j]), int(sub.p[j]), int(sub.lid[j]))
            go = np.flatnonzero(~stop & ~stalled)
            if not go.size:
                break
            if go.size < m:
                P, sub = P.take(go), sub.take(go)
                x, y, th, yaw = x[go], y[go], th[go], yaw[go]
                v, w, value, in_t = v[go], w[go], value[go], in_t[go]
                cache = _take_pass(cache, go)
                if c is not None and s is not None:
                    c, s = c[go], s[go]
            # One output step.
            if self.mode == "paper":
                k1 = self._rates(P, v, w, c, s)
                new = self._rk4(P, x, y, th, dt, k1, lambda px, py, pt, P=P, sub=sub:
                                self._closed_loop(P, px, py, pt, sub))
            else:
                new = self._sampled_plant(P, x, y, th, v, w, yaw)
            hits = self._segment_hits(P, x, y, new[0], new[1], cache[4])
            failed = hits >= 0
            for j in np.flatnonzero(failed).tolist():
                i = int(P.ids[j])
                status[i] = "collision"
                collisions[i] = Collision(t + dt, float(new[0][j]), float(new[1][j]),
                                          int(hits[j]))
            cache = None
            x, y, th = new
            if failed.any():
                keep = np.flatnonzero(~failed)
                P = P.take(keep)
                x, y, th = x[keep], y[keep], th[keep]
        self.timings["loop_s"] = time.perf_counter() - t0
        return self._results(table, status, collisions, stalls)

    def _run_safe(self, table: _Table | _Summaries, status: list[str],
                  stalls: list[Stall | None], window: _StallWindow) -> None:
        """Safe mode, each world on its own clock: every iteration makes one attempt of
        `Integrator._safe_step` for every world (RK4 with the subsystem held, over
        dt / 2**level from where the world is within its output step; accepted unless a
        W_k <= 0, the move exceeds safe_fraction of the clearance, or L_p rises, as
        `Integrator._acceptable` decides; halve on rejection, double back once aligned),
        and a world that has completed its output step does the next one's start (rule,
        record row, target and t_final, stall test) in the same iteration. So a world that
        halves its step delays only itself, and every attempt is made in full-width arrays.
        """
        dt = self.dt
        full = 1 << _MAX_HALVINGS
        P = self.worlds
        m = P.ids.size
        x, y, th = P.x_start.copy(), P.y_start.copy(), P.th_start.copy()
        cache: _Pass = self._pass(P, x, y, terms=True)  # type: ignore[assignment]
        k = np.zeros(m, np.intp)            # each world's output step
        bnd = np.ones(m, bool)              # at the start of an output step
        zero_i = np.zeros(m, np.intp)
        sub = _Sub(zero_i, zero_i - 1, np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m))
        level = np.zeros(m, np.int64)
        done = np.zeros(m, np.int64)
        sx, sy, sth = x, y, th              # where the world is within its step
        k1x = k1y = k1t = before = sclear = np.zeros(m)
        while m:
            gone = np.zeros(m, bool)
            if bnd.any():
                rows = np.flatnonzero(bnd)
                self.stats["world_steps"] += rows.size
                new = self._select(P, x, y)
                inv, gsx, gsy, _outside, clear = cache
                in_t = self._in_target(P, x, y, th)
                f, g, h, tl = self._gradient(P, x, y, new, inv, gsx, gsy)
                c, s = self._trig(th)
                v, w = self._law(P, f, g, c, s)
                value = self._value(P, h, tl, new, inv)
                t = k.astype(float) * dt
                table.add(P.ids[rows], {
                    "t": t[rows], "x": x[rows], "y": y[rows], "theta": th[rows],
                    "v": v[rows], "w": w[rows],
                    "steering_angle": self._steering_angle(P, v, w)[rows],
                    "subsystem": new.p[rows], "landmark": new.lid[rows],
                    "lyapunov": value[rows],
                    "clearance": np.where(P.has_obs, clear, math.inf)[rows]})
                stop = bnd & ((k == P.steps) | (P.stop & in_t))
                for j in np.flatnonzero(stop).tolist():
                    status[int(P.ids[j])] = "reached" if in_t[j] else "timeout"
                stalled = window.update(self, k, t, P, bnd & ~stop, in_t, x, y, f, g)
                for j in np.flatnonzero(stalled).tolist():
                    i = int(P.ids[j])
                    status[i] = "stalled"
                    stalls[i] = Stall(float(t[j]), float(x[j]), float(y[j]), int(new.p[j]),
                                      int(new.lid[j]))
                gone = stop | stalled
                start = bnd & ~gone     # `_safe_step` from the state, the command's k1
                k1 = self._rates(P, v, w, c, s)
                sub = _Sub(*(np.where(start, a, b) for a, b in (
                    (new.p, sub.p), (new.lid, sub.lid), (new.alpha, sub.alpha),
                    (new.ah, sub.ah), (new.lx, sub.lx), (new.ly, sub.ly))))
                level = np.where(start, 0, level)
                done = np.where(start, 0, done)
                sx, sy, sth = (np.where(start, a, b) for a, b in ((x, sx), (y, sy), (th, sth)))
                k1x, k1y, k1t = (np.where(start, a, b) for a, b in zip(k1, (k1x, k1y, k1t),
                                                                        strict=True))
                before = np.where(start, value, before)
                sclear = np.where(start, clear, sclear)
                bnd = bnd & ~start
            if gone.any():
                keep = np.flatnonzero(~gone)
                P, sub = P.take(keep), sub.take(keep)
                x, y, th, k, bnd, level, done = (a[keep] for a in (x, y, th, k, bnd, level, done))
                sx, sy, sth, k1x, k1y, k1t, before, sclear = (
                    a[keep] for a in (sx, sy, sth, k1x, k1y, k1t, before, sclear))
                cache = _take_pass(cache, keep)
                m = keep.size
                if not m:
                    break
            # One attempt for every world.
            self.stats["safe_attempts"] += m
            h = dt / np.left_shift(1, level).astype(float)   # dt / 2**level, exact
            cx, cy, cth = self._rk4(P, sx, sy, sth, h, (k1x, k1y, k1t),
                                    lambda px, py, pt, P=P, sub=sub:
                                    self._closed_loop(P, px, py, pt, sub))
            cpass = self._pass(P, cx, cy, terms=True)
            cinv, csx, csy, outside, cclear = cpass
            f, g, hc, tc = self._gradient(P, cx, cy, sub, cinv, csx, csy)
            after = self._value(P, hc, tc, sub, cinv)
            # `Integrator._acceptable`: W_k > 0, the move within safe_fraction of the
            # clearance, and L_p not risen; near a threshold, the core's own test.
            has = P.has_obs
            ex, ey = cx - sx, cy - sy
            moved = np.sqrt(ex * ex + ey * ey)
            lim = P.sf * sclear
            ok_out = ~has | outside
            too_far = has & (moved > lim)
            thr = before + 1e-12 * np.abs(before)
            accept = ok_out & ~too_far & (after <= thr)
            near_move = has & (np.abs(moved - lim) <= _DIST_BAND * (
                moved + P.sf * (np.abs(sclear) + P.maxreach)))
            near_value = ((np.abs(after - thr) <= _VALUE_BAND * (np.abs(after) + np.abs(before)))
                          | ~np.isfinite(after) | ~np.isfinite(before))
            near = ok_out & (near_move | ~np.isfinite(moved) | (~too_far & near_value))
            for j in np.flatnonzero(near).tolist():
                self.stats["fallback_safe_accept"] += 1
                accept[j] = self._exact_acceptable(
                    int(P.ids[j]), (float(sx[j]), float(sy[j]), float(sth[j])),
                    (float(cx[j]), float(cy[j]), float(cth[j])), sub.subsystem(j))
            # The rates at an accepted candidate are the next attempt's first stage.
            cc, cs = self._trig(cth)
            v, w = self._law(P, f, g, cc, cs)
            nk = self._rates(P, v, w, cc, cs)
            lv = level
            done = np.where(accept, done + np.right_shift(full, lv), done)
            aligned = (lv > 0) & (done % np.right_shift(full, np.maximum(lv - 1, 0)) == 0)
            level = np.where(accept, np.where(aligned, lv - 1, lv),
                             np.where(lv < _MAX_HALVINGS, lv + 1, lv))
            failed = ~accept & (lv >= _MAX_HALVINGS)
            sx, sy, sth = (np.where(accept, a, b) for a, b in ((cx, sx), (cy, sy), (cth, sth)))
            k1x, k1y, k1t = (np.where(accept, a, b) for a, b in zip(nk, (k1x, k1y, k1t),
                                                                     strict=True))
            sclear = np.where(accept, cclear, sclear)
            before = np.where(accept, after, before)
            arrived = accept & (done >= full)       # the output step is complete
            if arrived.any():
                x, y, th = (np.where(arrived, a, b) for a, b in ((sx, x), (sy, y), (sth, th)))
                cache = tuple(np.where(arrived, a, b)  # type: ignore[assignment]
                              for a, b in zip(cpass, cache, strict=True))
                k = np.where(arrived, k + 1, k)
                bnd = arrived
            if failed.any():
                for j in np.flatnonzero(failed).tolist():
                    status[int(P.ids[j])] = "step_underflow"
                keep = np.flatnonzero(~failed)
                P, sub = P.take(keep), sub.take(keep)
                x, y, th, k, bnd, level, done = (a[keep] for a in (x, y, th, k, bnd, level, done))
                sx, sy, sth, k1x, k1y, k1t, before, sclear = (
                    a[keep] for a in (sx, sy, sth, k1x, k1y, k1t, before, sclear))
                cache = _take_pass(cache, keep)
                m = keep.size

    def _steering_angle(self, P: _Worlds, v: FloatArray, w: FloatArray) -> FloatArray:
        """`steering_angle`: atan(eta w / v), +-pi/2 turning on the spot; NaN for the point mass."""
        if not self.car:
            return np.full(v.size, math.nan)
        turn = np.where(w == 0.0, 0.0, np.copysign(math.pi / 2.0, w))
        return np.where(v == 0.0, turn, np.arctan(P.eta * w / v))

    def _results(self, table: _Table | _Summaries, status: list[str],
                 collisions: list[Collision | None],
                 stalls: list[Stall | None]) -> list[Run] | list[RunSummary]:
        count = len(self.scenarios)
        if isinstance(table, _Table):
            runs: list[Run] = []
            for i, cols in enumerate(table.split(count)):
                run = Run(cols, status[i], self.mode, self.dt, collision=collisions[i],
                          stall=stalls[i])
                run.world = self.scenarios[i].world()
                runs.append(run)
            return runs
        out: list[RunSummary] = []
        for i, sc in enumerate(self.scenarios):
            tx, ty = sc.target
            lx, ly = float(table.last_x[i]), float(table.last_y[i])
            steer = float(table.max_steer[i])
            summary = {
                "status": status[i], "reached": status[i] == "reached",
                "final_distance": float(math.hypot(lx - tx, ly - ty)),
                "time": float(table.last_t[i]), "steps": int(table.rows[i]) - 1,
                "path_length": float(table.path[i]),
                "closest_approach": float(table.closest[i]),
                "switches": int(table.switches[i]),
                "max_steering_angle": steer if math.isfinite(steer) else math.nan,
            }
            out.append(RunSummary(status[i], self.mode, self.dt, int(table.rows[i]) - 1, summary,
                                  (lx, ly, float(table.last_th[i])), collisions[i], stalls[i],
                                  sc.world()))
        return out


class _StallWindow:
    """`StallDetector` for every world: a ring buffer of the last samples (x, y, f, g of
    t_j = j dt, by world id), and per world (in `P.state`, compacted with the worlds) the
    running sums of f and g (added and subtracted in the core's order) and the window's
    first index and length."""

    def __init__(self, worlds: _Worlds, dt: float) -> None:
        self.total = worlds.ids.size
        self.size = math.ceil(float(np.max(worlds.dwell)) / dt) + 4
        self.buf = np.zeros((4, self.size * self.total))  # x, y, f, g at slot * total + id
        self.dt = dt

    def update(self, sim: BatchSimulator, k: int | IntArray, t: float | FloatArray,
               P: _Worlds, active: BoolArray, in_t: BoolArray, x: FloatArray, y: FloatArray,
               f: FloatArray, g: FloatArray) -> BoolArray:
        """`StallDetector.update` for the `active` worlds at sample k (t = k dt; one for
        all, or one per world); the mask of those now stalled."""
        sim.stats["stall"] += x.size
        st = P.state
        m = x.size
        if "st_n" not in st:
            st["st_n"] = np.zeros(m, np.intp)
            st["st_first"] = np.zeros(m, np.intp)
            st["st_f"] = np.zeros(m)
            st["st_g"] = np.zeros(m)
        reset = active & (~P.stall_on | in_t)      # disabled, or in the target: reset
        app = active & ~reset
        n = np.where(reset, 0, st["st_n"])
        sf = np.where(reset, 0.0, st["st_f"])
        sg = np.where(reset, 0.0, st["st_g"])
        first = st["st_first"]
        stalled = np.zeros(m, bool)
        if app.any():
            ids = P.ids
            kk = np.broadcast_to(np.asarray(k), (m,))
            at = (kk[app] % self.size) * self.total + ids[app]
            for row, val in enumerate((x, y, f, g)):
                self.buf[row, at] = val[app]
            sf = np.where(app, sf + f, sf)
            sg = np.where(app, sg + g, sg)
            n = np.where(app, n + 1, n)
            first = np.where(app, k - n + 1, first)
            dwell = P.dwell
            dt = self.dt
            span = t - first.astype(float) * dt
            if not np.max(np.where(app, span, -math.inf)) >= float(np.min(dwell)) * (1 - 1e-12):
                # No window spans a dwell yet: nothing to pop (t - t_(first+1) <= span) and
                # no test; only the sums were due.
                st["st_n"], st["st_first"], st["st_f"], st["st_g"] = n, first, sf, sg
                return stalled
            while True:  # pop while the second sample is a dwell or more old
                pop = app & (n > 1) & (t - (first + 1).astype(float) * dt >= dwell)
                if not pop.any():
                    break
                old = (first % self.size) * self.total + ids
                sf = np.where(pop, sf - np.take(self.buf[2], old), sf)
                sg = np.where(pop, sg - np.take(self.buf[3], old), sg)
                first = np.where(pop, first + 1, first)
                n = np.where(pop, n - 1, n)
            span = t - first.astype(float) * dt
            ready = app & ~(span < dwell)
            if ready.any():
                old = (first % self.size) * self.total + ids
                ex = x - np.take(self.buf[0], old)
                ey = y - np.take(self.buf[1], old)
                moved = np.sqrt(ex * ex + ey * ey)
                lim_move = P.st_speed * span
                mean_g = np.sqrt(sf * sf + sg * sg) / n
                lim_g = P.st_grad
                stalled = ready & (moved < lim_move) & (mean_g < lim_g)
                near = ready & ((np.abs(moved - lim_move) <= _DIST_BAND * lim_move)
                                | (np.abs(mean_g - lim_g) <= _DIST_BAND * lim_g)
                                | ~np.isfinite(moved) | ~np.isfinite(mean_g))
                for j in np.flatnonzero(near).tolist():  # math.hypot, as the core
                    sim.stats["fallback_stall"] += 1
                    stalled[j] = (math.hypot(float(ex[j]), float(ey[j])) < float(lim_move[j])
                                  and math.hypot(float(sf[j]), float(sg[j])) / int(n[j])
                                  < float(lim_g[j]))
        st["st_n"], st["st_first"], st["st_f"], st["st_g"] = n, first, sf, sg
        return stalled
