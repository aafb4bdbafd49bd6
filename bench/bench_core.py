#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Core benchmark: whole runs, one closed-loop RK4 step, the package against solve_ivp, and
the speed-ups P1-P3 (before against after, in the same run).

Run as ``python bench/bench_core.py [--quick] [--profile]``. Everything is measured in one
process, several times, interleaved, and summarised by the median; the targets are ratios
of figures measured in the same run, never absolute times (the machine is shared/noisy).
"Before" is the core as it was before P1-P3, frozen in ``bench/core_before/`` (verbatim
copies of the four modules), run on the same scenarios in the same process.

0. Agreement, before anything is timed: every example scenario in all three modes, before
   against after (statuses, step counts, largest difference per column), and P1 and P3 on
   their own (each must be bit-identical; P2 may differ at rounding level).
1. Whole runs: ``Scenario.run(mode=...)`` for safe and sampled of examples 8.2 and 9.4
   (the scenario is loaded once, outside the timing; ``run`` builds the system itself),
   against the frozen "before" on the same scenario.
2. One closed-loop RK4 step in the 8.2 world (40 landmarks + the target as candidates of the
   detection rule, 15 obstacles): ``system.select`` + ``rk4_step(closed_loop)`` of the
   package (and of "before") against ``plain_step``, a plain-Python scalar implementation
   of the same arithmetic (lists of floats, for-loops, ``math`` only) written from eqs.
   (28)-(29), (27), Def. 8.1 and rule (39). All must give the same next state to 1e-12 on
   every benchmark state before anything is timed. The package's ``Integrator(system,
   "paper", dt)`` control + step (which also evaluates the command for the record and the
   segment collision test) is timed against ``plain_paper_step``, the same extra arithmetic
   in plain Python, for information.
3. The obstacle sums' two code paths (scalar loop, numpy) against the obstacle count: the
   crossover behind ``potentials.SCALAR_MAX_OBSTACLES``.
4. ``scipy.integrate.solve_ivp(method="RK45", rtol=1e-6)`` on the 8.2 closed loop over the
   horizon of the package's safe-mode run, against that whole safe-mode run. The switching
   rule is evaluated inside the right-hand side (the rule is not held over a step as in the
   package: this is the simplest honest reading of "the same closed loop"); the solution
   must end in the target region.
5. The step size of 8.2 in safe mode: runs at dt = 0.01, 0.02, 0.05, 0.1 and solve_ivp
   (rtol 1e-6) against two references, safe mode at dt = 0.001 and solve_ivp (DOP853,
   rtol 1e-10) with the rule held piecewise (restarted at each switch, found by an event):
   the largest distance between positions at equal times, the largest distance between the
   paths as curves (Hausdorff), the arrival time, the closest approach, the switching
   sequence, and the wall time against solve_ivp's.

Figures go to ``bench/results/core.json``; a table with PASS/MISS per target is printed.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import gc
import json
import math
import os
import platform
import pstats
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy

# bench/core_before: the frozen pre-P1-P3 core (found because this script's folder is on
# sys.path when it runs).
from core_before import integration as before_integration
from core_before import potentials as before_potentials
from core_before import switching as before_switching
from machine_info import cpu_model
from scipy.integrate import solve_ivp
from scipy.spatial import cKDTree

from lbcs_ros.core import load_scenario
from lbcs_ros.core.integration import MODES, Integrator, rk4_step, simulate
from lbcs_ros.core.potentials import SCALAR_MAX_OBSTACLES, LyapunovField, Subsystem
from lbcs_ros.core.record import COLUMNS, Run
from lbcs_ros.core.scenario import Scenario
from lbcs_ros.core.system import System

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"
RESULTS = ROOT / "bench" / "results" / "core.json"
RUNS = (("8_2", "safe"), ("8_2", "sampled"), ("9_4", "safe"), ("9_4", "sampled"))
STEP_TOL = 1e-12
ACCURACY_DTS = (0.005, 0.01, 0.02, 0.05, 0.1)
REFERENCE_DT = 0.001
TARGETS = {
    "rk4_step_speedup_vs_plain_python": (2.0, ">="),
    "safe_8_2_speedup_vs_solve_ivp": (1.0, ">"),
}


# --- timing -------------------------------------------------------------------------------


def interleaved(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, list[float]]:
    """Wall time of each callable, `repeats` times, the callables alternating each round.

    The garbage collector is off during each call (as in timeit), for every callable alike.
    """
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            gc.collect()
            gc.disable()
            try:
                t0 = time.perf_counter()
                fn()
                times[name].append(time.perf_counter() - t0)
            finally:
                gc.enable()
    return times


def med(values: list[float]) -> float:
    return statistics.median(values)


# --- the plain-Python closed loop ---------------------------------------------------------


class PlainWorld:
    """The 8.2 world as lists of floats: nothing from the package but the scenario's numbers.

    Per-world constants (|target - landmark| of Def. 8.1 condition 3 and (r_ok + r_a)^2 of
    (24)) are computed once here, as any scalar implementation would.
    """

    def __init__(self, sc: Scenario) -> None:
        assert sc.rule == "detection" and sc.model == "point_mass" and sc.detection is not None
        self.a, self.b = float(sc.target[0]), float(sc.target[1])
        g = sc.gains
        self.gamma = float(g.gamma)
        self.eps2 = float(g.epsilon) ** 2
        self.mu, self.varphi, self.lam = float(g.mu), float(g.varphi), float(g.lam)
        self.range_ = float(sc.detection.range_)
        self.psi = float(sc.detection.half_angle)
        ra = float(sc.robot_radius)
        # Candidates of rule (39): the n landmarks, then the target (landmark n+1, id n).
        self.landmarks = [(float(x), float(y)) for x, y, _r in sc.landmarks.tolist()]
        self.landmarks.append((self.a, self.b))
        self.lm_to_target = [math.hypot(self.a - xl, self.b - yl) for xl, yl in self.landmarks]
        self.obstacles = [(float(ox), float(oy), (float(r) + ra) ** 2, float(beta))
                          for (ox, oy, r), beta in zip(sc.obstacles.tolist(), g.beta,
                                                       strict=True)]


def plain_select(w: PlainWorld, x: float, y: float) -> tuple[int, float, float, float]:
    """Def. 8.1 and rule (39): (landmark id or -1, alpha, x_LM, y_LM).

    All three conditions are evaluated for every candidate (no early exit), as the
    vectorised rule does. The bearing difference is wrapped into (-pi, pi] (NOTES).
    """
    pi = math.pi
    two_pi = 2.0 * math.pi
    phi = math.atan2(w.b - y, w.a - x)  # bearing to the target
    robot_to_target = math.hypot(x - w.a, y - w.b)
    best = -1
    best_d = math.inf
    i = 0
    for xl, yl in w.landmarks:
        dx = xl - x
        dy = yl - y
        dist = math.hypot(dx, dy)
        diff = math.atan2(dy, dx) - phi
        diff = pi - (pi - diff) % two_pi
        in_sector = abs(diff) <= w.psi or dist == 0.0
        in_range = dist <= w.range_
        d_target = w.lm_to_target[i]
        ahead = d_target <= robot_to_target
        if in_sector and in_range and ahead and d_target < best_d:
            best = i
            best_d = d_target
        i += 1
    if best < 0:
        return -1, 0.0, 0.0, 0.0
    xl, yl = w.landmarks[best]
    return best, w.lam, xl, yl


def plain_gradient(w: PlainWorld, x: float, y: float, alpha: float, xl: float,
                   yl: float) -> tuple[float, float]:
    """(f, g) of (28)-(29), with H (23), V_p (9) and W_k (24)."""
    xa = x - w.a
    yb = y - w.b
    h = 0.5 * (xa * xa + yb * yb) + w.eps2
    v = 0.5 * ((x - xl) * (x - xl) + (y - yl) * (y - yl))
    sum_bw = 0.0
    sum_x = 0.0
    sum_y = 0.0
    for ox, oy, reach2, beta in w.obstacles:
        dx = x - ox
        dy = y - oy
        wk = 0.5 * (dx * dx + dy * dy - reach2)
        sum_bw += beta / wk
        bw2 = beta / (wk * wk)
        sum_x += bw2 * dx
        sum_y += bw2 * dy
    coeff = alpha * v + w.gamma + sum_bw
    f = alpha * h * (x - xl) + coeff * xa - h * sum_x
    g = alpha * h * (y - yl) + coeff * yb - h * sum_y
    return f, g


def plain_rates(w: PlainWorld, s: tuple[float, float, float], alpha: float, xl: float,
                yl: float) -> tuple[float, float, float]:
    """Point mass (5) under law (27): x' = -mu f, y' = -varphi g, theta' = 0."""
    f, g = plain_gradient(w, s[0], s[1], alpha, xl, yl)
    return -w.mu * f, -w.varphi * g, 0.0


def plain_rk4(w: PlainWorld, s: tuple[float, float, float], h: float, alpha: float, xl: float,
              yl: float) -> tuple[float, float, float]:
    k1 = plain_rates(w, s, alpha, xl, yl)
    k2 = plain_rates(w, (s[0] + 0.5 * h * k1[0], s[1] + 0.5 * h * k1[1],
                         s[2] + 0.5 * h * k1[2]), alpha, xl, yl)
    k3 = plain_rates(w, (s[0] + 0.5 * h * k2[0], s[1] + 0.5 * h * k2[1],
                         s[2] + 0.5 * h * k2[2]), alpha, xl, yl)
    k4 = plain_rates(w, (s[0] + h * k3[0], s[1] + h * k3[1], s[2] + h * k3[2]), alpha, xl, yl)
    h6 = h / 6.0
    return (s[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            s[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            s[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]))


def plain_step(w: PlainWorld, s: tuple[float, float, float],
               h: float) -> tuple[float, float, float]:
    """One closed-loop RK4 step, the subsystem selected at its start and held."""
    _lm, alpha, xl, yl = plain_select(w, s[0], s[1])
    return plain_rk4(w, s, h, alpha, xl, yl)


def plain_paper_step(w: PlainWorld, s: tuple[float, float, float],
                     h: float) -> tuple[tuple[float, float, float], int]:
    """What ``Integrator(.., "paper", dt)`` control + step compute: select, the command (for
    the record), the RK4 step, and the first obstacle the straight move enters (or -1)."""
    _lm, alpha, xl, yl = plain_select(w, s[0], s[1])
    plain_rates(w, s, alpha, xl, yl)  # the command in force, as Integrator.control returns it
    new = plain_rk4(w, s, h, alpha, xl, yl)
    ex = new[0] - s[0]
    ey = new[1] - s[1]
    length2 = ex * ex + ey * ey
    hit = -1
    k = 0
    for ox, oy, reach2, _beta in w.obstacles:
        cx = ox - s[0]
        cy = oy - s[1]
        u = min(max((cx * ex + cy * ey) / length2, 0.0), 1.0) if length2 > 0.0 else 0.0
        gx = cx - u * ex
        gy = cy - u * ey
        if hit < 0 and gx * gx + gy * gy - reach2 <= 0.0:
            hit = k
        k += 1
    return new, hit


# --- the core before P1-P3 ----------------------------------------------------------------


def before_system(sc: Scenario, field: str = "before", rule: str = "before") -> System:
    """The closed loop of `sc` with the field and/or the switching rule of the frozen core
    (``bench/core_before``); "after" keeps the package's own. Vehicle and law are shared."""
    system = sc.build_system()
    o = sc.obstacles
    if field == "before":
        system = dataclasses.replace(system, field=before_potentials.LyapunovField(
            sc.target, sc.gains.gamma, sc.gains.epsilon, o[:, :2], o[:, 2],
            np.asarray(sc.gains.beta), sc.robot_radius))
    if rule == "before":
        if sc.rule == "hierarchical":
            old: Any = before_switching.HierarchicalRule(sc.start[:2], sc.landmarks[:, :2],
                                                         sc.target, sc.gains.alpha)
        else:
            assert sc.detection is not None
            old = before_switching.DetectionRule(sc.landmarks[:, :2], sc.target,
                                                 sc.detection, sc.gains.lam)
        system = dataclasses.replace(system, rule=old)
    return system


def before_run(sc: Scenario, mode: str | None = None, dt: float | None = None,
               field: str = "before", rule: str = "before") -> Run:
    """`Scenario.run` as it was: the frozen integrator (and RunBuilder) on `before_system`."""
    integ = sc.integration
    return before_integration.simulate(
        before_system(sc, field, rule), sc.start, dt or integ.dt, integ.t_final,
        mode or integ.mode, integ.safe_fraction, integ.stop_at_target)


def compare_runs(a: Run, b: Run) -> dict[str, Any]:
    """Statuses, step counts, bit-identity and the largest difference of each float column."""
    out: dict[str, Any] = {"status": [a.status, b.status], "steps": [len(a) - 1, len(b) - 1],
                           "same_status_and_steps": a.status == b.status and len(a) == len(b)}
    if not out["same_status_and_steps"]:
        return out
    ca, cb = a.collision, b.collision
    same_collision = (ca is None) == (cb is None) and (
        ca is None or (ca.obstacle, ca.t, ca.x, ca.y) == (cb.obstacle, cb.t, cb.x, cb.y))
    out["bit_identical"] = same_collision and all(
        np.array_equal(a[c], b[c], equal_nan=True) for c in COLUMNS)
    out["same_collision"] = (ca is None) == (cb is None) and (
        ca is None or ca.obstacle == cb.obstacle)
    out["max_position_difference"] = float(np.max(np.hypot(a["x"] - b["x"], a["y"] - b["y"])))
    # Per float column: the largest |after - before|, relative to the column's largest |value|.
    diffs: dict[str, float] = {}
    for c in COLUMNS:
        u, v = a[c].astype(float), b[c].astype(float)
        if np.any(np.isfinite(u) != np.isfinite(v)):
            diffs[c] = math.inf
        elif np.isfinite(v).any():
            both = np.isfinite(v)
            scale = max(float(np.max(np.abs(v[both]))), 1e-300)
            diffs[c] = float(np.max(np.abs(u[both] - v[both]))) / scale
    out["max_difference_relative_to_column_max"] = {c: d for c, d in diffs.items() if d > 0.0}
    return out


def check_agreement() -> dict[str, Any]:
    """Every example in all modes: after vs before, P1 alone, P3 alone (untimed)."""
    out: dict[str, Any] = {}
    for path in sorted(SCENARIOS.glob("example_*.yaml")):
        sc = load_scenario(path)
        for mode in MODES:
            before = before_run(sc, mode)
            after = sc.run(mode=mode)
            # P1 alone: the new rule in the old field and integrator.
            p1 = before_run(sc, mode, rule="after")
            # P3 alone: the old integrator on the new field and rule (P1 + P2) vs the new one.
            p12 = before_run(sc, mode, field="after", rule="after")
            out[f"{path.stem}_{mode}"] = {
                "after_vs_before": compare_runs(after, before),
                "p1_bit_identical": compare_runs(p1, before).get("bit_identical", False),
                "p3_bit_identical": compare_runs(after, p12).get("bit_identical", False),
            }
    bad = [k for k, v in out.items()
           if not (v["after_vs_before"]["same_status_and_steps"]
                   and v["after_vs_before"]["same_collision"]
                   and v["p1_bit_identical"] and v["p3_bit_identical"])]
    if bad:
        raise SystemExit(f"before and after disagree: {bad}")
    return out


# --- benchmarks ---------------------------------------------------------------------------


def bench_runs(scenarios: dict[str, Scenario], repeats: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    fns: dict[str, Callable[[], Run]] = {}
    for name, mode in RUNS:
        sc = scenarios[name]
        fns[f"{name}_{mode}"] = lambda sc=sc, m=mode: sc.run(mode=m)
        fns[f"{name}_{mode}_before"] = lambda sc=sc, m=mode: before_run(sc, m)
    reference = {key: fn() for key, fn in fns.items()}
    times = interleaved(fns, repeats)
    for name, mode in RUNS:
        key = f"{name}_{mode}"
        run = reference[key]
        steps = len(run) - 1
        wall = med(times[key])
        wall_before = med(times[key + "_before"])
        paired = [b / a for a, b in zip(times[key], times[key + "_before"], strict=True)]
        out[key] = {"status": run.status, "steps": steps, "t_end": float(run["t"][-1]),
                    "wall_s_median": wall, "wall_s_all": times[key],
                    "steps_per_s": steps / wall, "us_per_step": 1e6 * wall / steps,
                    "before": {"status": reference[key + "_before"].status,
                               "steps": len(reference[key + "_before"]) - 1,
                               "wall_s_median": wall_before,
                               "wall_s_all": times[key + "_before"],
                               "us_per_step": 1e6 * wall_before / steps},
                    "speedup_vs_before": wall_before / wall,
                    "speedup_vs_before_median_of_paired": med(paired)}
    return out


def step_states(sc: Scenario, count: int) -> list[tuple[float, float, float]]:
    """States along the package's safe-mode 8.2 run, evenly spaced (the mix of subsystems
    the run meets: no landmark, action landmarks, and the target)."""
    run = sc.run(mode="safe")
    idx = np.linspace(0, len(run) - 2, count).round().astype(int)
    return [(float(run["x"][i]), float(run["y"][i]), float(run["theta"][i])) for i in idx]


def bench_step(sc: Scenario, repeats: int, count: int) -> dict[str, Any]:
    system = sc.build_system()
    world = PlainWorld(sc)
    dt = sc.integration.dt
    states = step_states(sc, count)
    integ = Integrator(system, "paper", dt)

    def package_step(s: tuple[float, float, float]) -> tuple[float, float, float]:
        sub = system.select(s)
        return rk4_step(lambda q: system.closed_loop(q, sub), s, dt)

    def package_paper_step(s: tuple[float, float, float]) -> tuple[tuple[float, ...], int]:
        sub, control = integ.control(s)
        result = integ.step(s, sub, control)
        return result.state, result.collided_with

    old = before_system(sc)
    old_integ = before_integration.Integrator(old, "paper", dt)

    def before_step(s: tuple[float, float, float]) -> tuple[float, float, float]:
        sub = old.select(s)
        return before_integration.rk4_step(lambda q: old.closed_loop(q, sub), s, dt)

    def before_paper_step(s: tuple[float, float, float]) -> tuple[tuple[float, ...], int]:
        sub, control = old_integ.control(s)
        result = old_integ.step(s, sub, control)
        return result.state, result.collided_with

    # Agreement first: same subsystem, same next state to STEP_TOL, on every state.
    worst = 0.0
    subsystems: dict[int, int] = {}
    for s in states:
        sub = system.select(s)
        lm, alpha, _, _ = plain_select(world, s[0], s[1])
        if lm != sub.landmark or alpha != sub.alpha:
            raise SystemExit(f"switching rule disagrees at {s}: package {sub}, plain {lm}")
        subsystems[sub.p] = subsystems.get(sub.p, 0) + 1
        a, b = package_step(s), plain_step(world, s, dt)
        pa, hit_a = package_paper_step(s)
        pb, hit_b = plain_paper_step(world, s, dt)
        c, (pc, hit_c) = before_step(s), before_paper_step(s)
        if not hit_a == hit_b == hit_c:
            raise SystemExit(f"segment test disagrees at {s}: {hit_a}, {hit_b}, {hit_c}")
        worst = max(worst, *(abs(u - v) for u, v in zip(a, b, strict=True)),
                    *(abs(u - v) for u, v in zip(pa, pb, strict=True)),
                    *(abs(u - v) for u, v in zip(c, b, strict=True)),
                    *(abs(u - v) for u, v in zip(pc, pb, strict=True)))
    if worst > STEP_TOL:
        raise SystemExit(f"next states differ by {worst:.3g} > {STEP_TOL:g}")

    def loop(fn: Callable[[tuple[float, float, float]], object]) -> Callable[[], None]:
        def run() -> None:
            for s in states:
                fn(s)
        return run

    times = interleaved({
        "package": loop(package_step),
        "plain": loop(lambda s: plain_step(world, s, dt)),
        "package_paper": loop(package_paper_step),
        "plain_paper": loop(lambda s: plain_paper_step(world, s, dt)),
        "before": loop(before_step),
        "before_paper": loop(before_paper_step),
    }, repeats)
    per = {k: [1e6 * t / len(states) for t in v] for k, v in times.items()}
    # The components of the package step, for the profile of where the time goes.
    s_mid = states[len(states) // 2]
    sub_mid = system.select(s_mid)
    inner = 200
    parts = interleaved({
        "select": lambda: [system.select(s_mid) for _ in range(inner)],
        "gradient": lambda: [system.field.gradient(s_mid[0], s_mid[1], sub_mid)
                             for _ in range(inner)],
        "closed_loop": lambda: [system.closed_loop(s_mid, sub_mid) for _ in range(inner)],
        "obstacle_terms": lambda: [system.field.obstacle_terms(s_mid[0], s_mid[1])
                                   for _ in range(inner)],
        "before_select": lambda: [old.select(s_mid) for _ in range(inner)],
        "before_gradient": lambda: [old.field.gradient(s_mid[0], s_mid[1], sub_mid)
                                    for _ in range(inner)],
        "before_closed_loop": lambda: [old.closed_loop(s_mid, sub_mid) for _ in range(inner)],
        "plain_select": lambda: [plain_select(world, s_mid[0], s_mid[1]) for _ in range(inner)],
        "plain_gradient": lambda: [plain_gradient(world, s_mid[0], s_mid[1], sub_mid.alpha,
                                                  sub_mid.xl, sub_mid.yl)
                                   for _ in range(inner)],
    }, repeats)
    return {
        "world": {"landmarks": len(sc.landmarks), "candidates": len(world.landmarks),
                  "obstacles": len(sc.obstacles), "dt": dt},
        "states": len(states), "subsystems_met": {str(k): v for k, v in sorted(subsystems.items())},
        "max_abs_next_state_difference": worst, "tolerance": STEP_TOL,
        "package_us_median": med(per["package"]),
        "plain_python_us_median": med(per["plain"]),
        "package_integrator_paper_us_median": med(per["package_paper"]),
        "plain_python_paper_us_median": med(per["plain_paper"]),
        "before_us_median": med(per["before"]),
        "before_integrator_paper_us_median": med(per["before_paper"]),
        "all_us": per,
        "components_us_median": {k: 1e6 * med(v) / inner for k, v in parts.items()},
    }


def path_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance from a point of `a` (k, 2) to the polyline `b` (m, 2)."""
    p0 = b[:-1]
    e = b[1:] - p0
    length2 = np.maximum(np.einsum("ij,ij->i", e, e), 1e-300)
    worst = 0.0
    for p in a:
        u = np.clip(np.einsum("ij,ij->i", p - p0, e) / length2, 0.0, 1.0)
        worst = max(worst, float(np.min(np.hypot(*(p0 + u[:, None] * e - p).T))))
    return worst


def count_safe_evaluations(sc: Scenario, dt: float | None = None,
                           before: bool = False) -> dict[str, int]:
    """Calls a safe-mode run makes (untimed; instance-level counters). `obstacle_terms`
    counts the fused evaluations of all W_k (the package's `_terms`, however reached)."""
    system = before_system(sc) if before else sc.build_system()
    counts = {"select": 0, "gradient": 0, "value": 0, "clearance": 0, "barriers": 0,
              "obstacle_terms": 0}

    def counting(fn: Callable[..., Any], name: str) -> Callable[..., Any]:
        def counted(*args: Any) -> Any:
            counts[name] += 1
            return fn(*args)
        return counted

    for obj, name, attr in ((system.rule, "select", "select"),
                            (system.field, "gradient", "gradient"),
                            (system.field, "value", "value"),
                            (system.field, "clearance", "clearance"),
                            (system.field, "barriers", "barriers"),
                            (system.field, "obstacle_terms", "_terms")):
        if hasattr(obj, attr):
            setattr(obj, attr, counting(getattr(obj, attr), name))
    integ = sc.integration
    sim = before_integration.simulate if before else simulate
    run = sim(system, sc.start, dt or integ.dt, integ.t_final, "safe", integ.safe_fraction,
              integ.stop_at_target)
    return {"output_steps": len(run) - 1, **counts}


def rule_in_rhs(system: System) -> Callable[[float, np.ndarray], tuple[float, float, float]]:
    """The closed loop as solve_ivp's right-hand side, the rule evaluated at every call."""
    def rhs(_t: float, y: np.ndarray) -> tuple[float, float, float]:
        s = (float(y[0]), float(y[1]), float(y[2]))
        return system.closed_loop(s, system.select(s))
    return rhs


def arrival_event(sc: Scenario) -> Callable[[float, np.ndarray], float]:
    """Terminal event: entering the target region."""
    (a, b), radius = sc.target, sc.target_radius

    def arrive(_t: float, y: np.ndarray) -> float:
        return math.hypot(y[0] - a, y[1] - b) - radius

    arrive.terminal = True  # type: ignore[attr-defined]
    return arrive


def bench_solve_ivp(sc: Scenario, repeats: int) -> dict[str, Any]:
    system = sc.build_system()
    reference = sc.run(mode="safe")
    t_end = float(reference["t"][-1])
    start = np.asarray(sc.start, dtype=float)
    (a, b), radius = sc.target, sc.target_radius
    rhs = rule_in_rhs(system)
    rhs_before = rule_in_rhs(before_system(sc))
    arrive = arrival_event(sc)

    def ivp() -> Any:
        return solve_ivp(rhs, (0.0, t_end), start, method="RK45", rtol=1e-6)

    def ivp_before() -> Any:
        return solve_ivp(rhs_before, (0.0, t_end), start, method="RK45", rtol=1e-6)

    def ivp_to_target() -> Any:
        return solve_ivp(rhs, (0.0, sc.integration.t_final), start, method="RK45", rtol=1e-6,
                         events=arrive, dense_output=True)

    sol = ivp()
    sol_ev = ivp_to_target()
    xf, yf = float(sol.y[0, -1]), float(sol.y[1, -1])
    final_distance = math.hypot(xf - a, yf - b)
    t_arrive = float(sol_ev.t_events[0][0]) if sol_ev.t_events[0].size else math.nan
    dense = sol_ev.sol(np.linspace(0.0, float(sol_ev.t[-1]), 2000))[:2].T
    package_path = np.stack([reference["x"], reference["y"]], axis=1)
    gap = max(path_gap(dense, package_path), path_gap(package_path[::4], dense))
    clearance = min(system.field.clearance(float(x), float(y)) for x, y in dense)
    if not np.allclose(ivp_before().y, sol.y, rtol=1e-9, atol=1e-9):
        raise SystemExit("solve_ivp on the before and after closed loops disagree")
    times = interleaved({"package_safe": lambda: sc.run(mode="safe"), "solve_ivp": ivp,
                         "solve_ivp_to_target": ivp_to_target,
                         "before_package_safe": lambda: before_run(sc, "safe"),
                         "before_solve_ivp": ivp_before}, repeats)
    ratios = [i / p for p, i in zip(times["package_safe"], times["solve_ivp"], strict=True)]
    return {
        "horizon_s": t_end,
        "note": "solve_ivp integrates the package's closed loop with the switching rule "
                "evaluated inside the RHS at every evaluation (not held over a step as in the "
                "package); atol is scipy's default 1e-6. 'solve_ivp' runs over [0, horizon] "
                "(the timed target); 'solve_ivp_to_target' runs to t_final with a terminal "
                "event on entering the target region (the region check)",
        "package_safe": {"status": reference.status, "steps": len(reference) - 1,
                         "wall_s_median": med(times["package_safe"]),
                         "wall_s_all": times["package_safe"],
                         "final_distance_to_target": float(math.hypot(
                             reference["x"][-1] - a, reference["y"][-1] - b)),
                         "evaluations": count_safe_evaluations(sc)},
        "solve_ivp": {"status": int(sol.status), "nfev": int(sol.nfev),
                      "accepted_steps": len(sol.t) - 1,
                      "final_state": [xf, yf, float(sol.y[2, -1])],
                      "final_distance_to_target": final_distance,
                      "in_target_region_at_horizon": final_distance <= radius,
                      "wall_s_median": med(times["solve_ivp"]),
                      "wall_s_all": times["solve_ivp"]},
        "solve_ivp_to_target": {"nfev": int(sol_ev.nfev), "accepted_steps": len(sol_ev.t) - 1,
                                "reached_target_region": bool(sol_ev.t_events[0].size),
                                "arrival_time_s": t_arrive,
                                "wall_s_median": med(times["solve_ivp_to_target"]),
                                "min_clearance_on_dense_path": clearance},
        "path_gap_package_vs_solve_ivp": gap,
        "median_of_paired_ratios": med(ratios),
        "before": {
            "note": "the frozen core (bench/core_before): its safe run, and solve_ivp on its "
                    "closed loop (same solution to 1e-9), timed in this same run",
            "package_safe_wall_s_median": med(times["before_package_safe"]),
            "package_safe_wall_s_all": times["before_package_safe"],
            "solve_ivp_wall_s_median": med(times["before_solve_ivp"]),
            "solve_ivp_wall_s_all": times["before_solve_ivp"],
            "evaluations": count_safe_evaluations(sc, before=True),
            "safe_8_2_speedup_vs_solve_ivp": (med(times["before_solve_ivp"])
                                              / med(times["before_package_safe"])),
        },
    }


def ring_field(q: int, module: Any = None) -> LyapunovField:
    """A field with q obstacles on a ring around (15, 15) (radius 10), for scaling runs."""
    ang = np.linspace(0.0, 2.0 * math.pi, q, endpoint=False)
    centres = np.stack([15.0 + 10.0 * np.cos(ang), 15.0 + 10.0 * np.sin(ang)], axis=1)
    cls = LyapunovField if module is None else module.LyapunovField
    return cls((25.0, 25.0), 0.05, 0.1, centres, np.full(q, 0.5), np.full(q, 0.005), 0.5)


def bench_gradient_scaling(repeats: int, sizes: tuple[int, ...] = (15, 60, 240)) -> dict[str, Any]:
    """The package's gradient (before and after) against the plain-Python loop as obstacles
    grow (obstacles on a ring around the robot, one action landmark)."""
    out: dict[str, Any] = {}
    inner = 200
    x, y = 14.0, 15.5
    sub = Subsystem(p=1, landmark=0, alpha=0.1, xl=17.0, yl=16.0)
    for q in sizes:
        field = ring_field(q)
        old = ring_field(q, before_potentials)
        world = PlainWorld.__new__(PlainWorld)
        world.a, world.b, world.gamma, world.eps2 = 25.0, 25.0, 0.05, 0.01
        world.obstacles = [(float(ox), float(oy), 1.0, 0.005)
                           for ox, oy in zip(field.ox.tolist(), field.oy.tolist(), strict=True)]
        f1, g1 = plain_gradient(world, x, y, sub.alpha, sub.xl, sub.yl)
        for f0, g0 in (field.gradient(x, y, sub), old.gradient(x, y, sub)):
            if (abs(f0 - f1) > STEP_TOL * (1 + abs(f0))
                    or abs(g0 - g1) > STEP_TOL * (1 + abs(g0))):
                raise SystemExit(f"gradients disagree with {q} obstacles")
        t = interleaved({
            "package": lambda f=field: [f.gradient(x, y, sub) for _ in range(inner)],
            "before": lambda f=old: [f.gradient(x, y, sub) for _ in range(inner)],
            "plain": lambda w=world: [plain_gradient(w, x, y, sub.alpha, sub.xl, sub.yl)
                                      for _ in range(inner)],
        }, repeats)
        pkg, pln = 1e6 * med(t["package"]) / inner, 1e6 * med(t["plain"]) / inner
        bef = 1e6 * med(t["before"]) / inner
        out[str(q)] = {"package_us": pkg, "before_us": bef, "plain_python_us": pln,
                       "speedup": pln / pkg, "speedup_vs_before": bef / pkg,
                       "path": "scalar loop" if field.scalar else "numpy"}
    return out


def bench_obstacle_paths(repeats: int, sizes: tuple[int, ...] = (
        1, 5, 10, 15, 20, 30, 35, 40, 45, 50, 55, 60, 70, 80, 120, 240)) -> dict[str, Any]:
    """Both code paths of the obstacle sums at each obstacle count, interleaved: the
    gradient sums of (28)-(29) and the fused W_k terms (24)-(25). The crossover is the
    smallest count from which numpy is faster at that count and every larger one."""
    table: dict[str, dict[str, float]] = {}
    inner = 200
    x, y = 14.0, 15.5
    for q in sizes:
        f = ring_field(q)
        t = interleaved({
            "gradient_loop": lambda f=f: [f.gradient_sums_loop(x, y) for _ in range(inner)],
            "gradient_numpy": lambda f=f: [f.gradient_sums_numpy(x, y) for _ in range(inner)],
            "terms_loop": lambda f=f: [f.obstacle_terms_loop(x, y) for _ in range(inner)],
            "terms_numpy": lambda f=f: [f.obstacle_terms_numpy(x, y) for _ in range(inner)],
        }, repeats)
        table[str(q)] = {k: 1e6 * med(v) / inner for k, v in t.items()}

    def crossover(kind: str) -> int | None:
        qs = [int(q) for q in table]
        wins = [table[str(q)][f"{kind}_numpy"] < table[str(q)][f"{kind}_loop"] for q in qs]
        for i, q in enumerate(qs):
            if all(wins[i:]):
                return q
        return None

    return {"us": table, "crossover_gradient_sums": crossover("gradient"),
            "crossover_obstacle_terms": crossover("terms"),
            "SCALAR_MAX_OBSTACLES": SCALAR_MAX_OBSTACLES,
            "note": "obstacles on a ring of radius 10 about (15, 15), robot at (14, 15.5); "
                    "below SCALAR_MAX_OBSTACLES the package uses the loops"}


# --- step size of 8.2 in safe mode ---------------------------------------------------------


class Path2D:
    """A path as the positions it passes at given times: a package run (interpolated
    between its samples) or a piecewise dense solve_ivp solution."""

    def __init__(self, name: str, t: np.ndarray, xy: np.ndarray,
                 dense: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        self.name, self.t, self.xy, self._dense = name, t, xy, dense
        self.t_end = float(t[-1])

    def at(self, times: np.ndarray) -> np.ndarray:
        if self._dense is not None:
            return self._dense(times)
        return np.stack([np.interp(times, self.t, self.xy[:, 0]),
                         np.interp(times, self.t, self.xy[:, 1])], axis=1)

    @classmethod
    def of_run(cls, name: str, run: Run) -> Path2D:
        return cls(name, run["t"], np.stack([run["x"], run["y"]], axis=1))


def resample(xy: np.ndarray, spacing: float) -> np.ndarray:
    """Points along the polyline `xy`, at most `spacing` apart (its vertices included)."""
    seg = np.hypot(*np.diff(xy, axis=0).T)
    parts = [xy[:1]]
    for a, b, n in zip(xy[:-1], xy[1:], np.maximum(1, np.ceil(seg / spacing)).astype(int),
                       strict=True):
        u = np.arange(1, n + 1)[:, None] / n
        parts.append(a + u * (b - a))
    return np.concatenate(parts)


def hausdorff(a: np.ndarray, b: np.ndarray, spacing: float = 1e-3) -> float:
    """Hausdorff distance between two polylines (to within `spacing` / 2)."""
    pa, pb = resample(a, spacing), resample(b, spacing)
    return float(max(cKDTree(pb).query(pa)[0].max(), cKDTree(pa).query(pb)[0].max()))


def clearances(sc: Scenario, xy: np.ndarray) -> np.ndarray:
    """min_k |x - o_k| - (r_ok + r_a) at each row of `xy` (vectorised, for dense paths)."""
    o = sc.obstacles
    gap = np.hypot(xy[:, :1] - o[None, :, 0], xy[:, 1:] - o[None, :, 1])
    return np.min(gap - (o[None, :, 2] + sc.robot_radius), axis=1)


def sequence(subsystems: list[int] | np.ndarray) -> list[int]:
    """The subsystems in the order they were active (consecutive repeats merged)."""
    out: list[int] = []
    for p in subsystems:
        if not out or out[-1] != int(p):
            out.append(int(p))
    return out


def piecewise_ivp(sc: Scenario, system: System, rtol: float, atol: float,
                  method: str = "DOP853", max_step: float = 0.01) -> dict[str, Any]:
    """solve_ivp with the switching rule held piecewise: the subsystem selected at the start
    of a piece is held until an event finds the position where the rule selects another
    (or the target region is entered); the next piece starts just past that point.

    `max_step` bounds how short a detection episode can be and still be seen.
    """
    arrive = arrival_event(sc)
    t0, y0 = 0.0, np.asarray(sc.start, dtype=float)
    sub = system.select((float(y0[0]), float(y0[1]), float(y0[2])))
    pieces: list[tuple[float, float, Any]] = []
    seq, nfev, t_arrive = [sub.p], 0, math.nan
    while len(pieces) < 10_000:
        cur = sub

        def rhs(_t: float, y: np.ndarray, cur: Subsystem = cur) -> tuple[float, float, float]:
            return system.closed_loop((float(y[0]), float(y[1]), float(y[2])), cur)

        def changed(_t: float, y: np.ndarray, cur: Subsystem = cur) -> float:
            return 1.0 if system.rule.select(float(y[0]), float(y[1])).p == cur.p else -1.0

        changed.terminal = True  # type: ignore[attr-defined]
        sol = solve_ivp(rhs, (t0, sc.integration.t_final), y0, method=method, rtol=rtol,
                        atol=atol, max_step=max_step, events=[changed, arrive],
                        dense_output=True)
        nfev += sol.nfev
        pieces.append((t0, float(sol.t[-1]), sol.sol))
        if sol.t_events[1].size:
            t_arrive = float(sol.t_events[1][0])
            break
        if not sol.t_events[0].size:
            break
        te = float(sol.t_events[0][0])
        # The event's root may sit on either side of the switch: step just past it.
        for d in (0.0, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9, 1e-8):
            ye = sol.sol(te + d)
            new = system.select((float(ye[0]), float(ye[1]), float(ye[2])))
            if new.p != cur.p:
                break
        else:
            raise SystemExit(f"piecewise solve_ivp: no switch found after t = {te}")
        t0, y0, sub = te + d, ye, new
        seq.append(sub.p)

    def dense(times: np.ndarray) -> np.ndarray:
        out = np.full((len(times), 2), np.nan)
        for a, b, fn in pieces:
            m = (times >= a) & (times <= b)
            if m.any():
                out[m] = fn(times[m])[:2].T
        return out

    t_end = pieces[-1][1]
    t = np.linspace(0.0, t_end, max(2, int(t_end / 1e-4)))
    return {"path": Path2D("piecewise", t, dense(t), dense), "sequence": seq,
            "arrival_time_s": t_arrive, "nfev": nfev, "pieces": len(pieces)}


def rule_in_rhs_ivp(sc: Scenario, system: System, rtol: float) -> dict[str, Any]:
    """solve_ivp RK45 as timed in section 4 (rule inside the RHS), run to the target."""
    sol = solve_ivp(rule_in_rhs(system), (0.0, sc.integration.t_final),
                    np.asarray(sc.start, dtype=float), method="RK45", rtol=rtol,
                    events=arrival_event(sc), dense_output=True)
    t_end = float(sol.t[-1])
    t = np.linspace(0.0, t_end, max(2, int(t_end / 1e-4)))

    def dense(times: np.ndarray) -> np.ndarray:
        return sol.sol(times)[:2].T

    seq = sequence([system.rule.select(float(x), float(y)).p for x, y in dense(t[::10])])
    return {"path": Path2D("solve_ivp", t, dense(t), dense), "sequence": seq,
            "arrival_time_s": float(sol.t_events[0][0]) if sol.t_events[0].size else math.nan,
            "nfev": int(sol.nfev)}


def compare_paths(p: Path2D, ref: Path2D, times: np.ndarray) -> dict[str, float]:
    """Largest distance at equal times (at `times`, up to both paths' ends) and between
    the paths as curves (Hausdorff)."""
    t = times[times <= min(p.t_end, ref.t_end)]
    gap = np.hypot(*(p.at(t) - ref.at(t)).T)
    return {"max_distance_at_equal_times": float(np.max(gap)),
            "hausdorff_distance": hausdorff(p.xy, ref.xy)}


def run_outcome(run: Run) -> dict[str, Any]:
    return {"status": run.status, "time": float(run["t"][-1]),
            "closest_approach": float(np.min(run["clearance"]))}


def bench_dt_accuracy(sc: Scenario, repeats: int) -> dict[str, Any]:
    """Safe-mode runs of 8.2 at several dt, and solve_ivp at rtol 1e-6, against references."""
    system = sc.build_system()
    ref_run = sc.run(mode="safe", dt=REFERENCE_DT)
    ref_ivp = piecewise_ivp(sc, system, rtol=1e-10, atol=1e-12)
    refs = {f"safe_dt_{REFERENCE_DT:g}": (Path2D.of_run("safe 0.001", ref_run),
                                          float(ref_run["t"][-1])),
            "piecewise_dop853_rtol_1e-10": (ref_ivp["path"], ref_ivp["arrival_time_s"])}
    rows: dict[str, dict[str, Any]] = {}
    runs = {dt: sc.run(mode="safe", dt=dt) for dt in ACCURACY_DTS}
    for dt, run in runs.items():
        rows[f"safe_dt_{dt:g}"] = {
            "status": run.status, "steps": len(run) - 1, "path": Path2D.of_run(str(dt), run),
            "arrival_time_s": float(run["t"][-1]) if run.reached else math.nan,
            "closest_approach": float(np.min(run["clearance"])),
            "sequence": sequence(run["subsystem"]),
            "gradient_evaluations": count_safe_evaluations(sc, dt)["gradient"],
            # The file's dt also sets paper and sampled runs and the simulator node's period.
            "other_modes": {m: run_outcome(sc.run(mode=m, dt=dt)) for m in ("paper", "sampled")}}
    ivp6 = rule_in_rhs_ivp(sc, system, 1e-6)
    for key, r in (("solve_ivp_rk45_rtol_1e-6", ivp6),
                   ("piecewise_dop853_rtol_1e-10", ref_ivp)):
        rows[key] = {"status": "reached" if math.isfinite(r["arrival_time_s"]) else "timeout",
                     "path": r["path"], "arrival_time_s": r["arrival_time_s"],
                     "closest_approach": float(np.min(clearances(sc, r["path"].xy))),
                     "sequence": r["sequence"], "gradient_evaluations": r["nfev"]}
    rows[f"safe_dt_{REFERENCE_DT:g}"] = {
        "status": ref_run.status, "steps": len(ref_run) - 1,
        "path": refs[f"safe_dt_{REFERENCE_DT:g}"][0],
        "arrival_time_s": float(ref_run["t"][-1]),
        "closest_approach": float(np.min(ref_run["clearance"])),
        "sequence": sequence(ref_run["subsystem"]),
        "gradient_evaluations": count_safe_evaluations(sc, REFERENCE_DT)["gradient"]}
    # Equal times: every 0.01 s (a sample time of every dt compared, and of the references).
    times = np.round(np.arange(0.0, sc.integration.t_final, 0.01), 10)
    for key, row in rows.items():
        path = row.pop("path")
        for ref_key, (ref_path, ref_arrival) in refs.items():
            if ref_key == key:
                continue
            cmp = compare_paths(path, ref_path, times)
            ref_row = rows[ref_key] if ref_key in rows else {}
            row[f"vs_{ref_key}"] = {
                **cmp, "arrival_time_error_s": row["arrival_time_s"] - ref_arrival,
                "closest_approach_error": row["closest_approach"] - ref_row.get(
                    "closest_approach", math.nan),
                "same_sequence": row["sequence"] == ref_row.get("sequence")}
    # Wall time: each safe run and solve_ivp to the target, interleaved.
    fns: dict[str, Callable[[], object]] = {
        f"safe_dt_{dt:g}": (lambda dt=dt: sc.run(mode="safe", dt=dt)) for dt in ACCURACY_DTS}
    fns["solve_ivp_rk45_rtol_1e-6"] = lambda: rule_in_rhs_ivp_timed(sc, system)
    times_s = interleaved(fns, repeats)
    ivp_wall = med(times_s["solve_ivp_rk45_rtol_1e-6"])
    for key, values in times_s.items():
        rows[key]["wall_s_median"] = med(values)
        rows[key]["speedup_vs_solve_ivp_to_target"] = ivp_wall / med(values)
    return {
        "note": "distances in scenario units; equal times compares positions at t = 0, 0.01, "
                "0.02, ... up to the earlier arrival (a run is linearly interpolated between "
                "its samples, solve_ivp uses its dense output); hausdorff is the largest "
                "distance from a point of either path to the other path as a curve (arc-length "
                "resampled at 1e-3); arrival is the first sample in the target for the runs "
                "and the event time for solve_ivp; closest approach is over the run's samples "
                "and over solve_ivp's dense output at 1e-4 s; the solve_ivp rows evaluate the "
                "rule inside the RHS (as timed in section 4) or hold it piecewise (restarted at "
                "each switch found by an event); gradient_evaluations counts RHS evaluations "
                "for solve_ivp; wall times are medians of interleaved repeats, solve_ivp run "
                "to the target with a terminal event",
        "references": {
            f"safe_dt_{REFERENCE_DT:g}": {"steps": len(ref_run) - 1,
                                          "arrival_time_s": float(ref_run["t"][-1])},
            "piecewise_dop853_rtol_1e-10": {k: ref_ivp[k] for k in
                                            ("arrival_time_s", "nfev", "pieces", "sequence")}},
        "rows": rows,
    }


def rule_in_rhs_ivp_timed(sc: Scenario, system: System) -> Any:
    """What `bench_solve_ivp` times as `solve_ivp_to_target`."""
    return solve_ivp(rule_in_rhs(system), (0.0, sc.integration.t_final),
                     np.asarray(sc.start, dtype=float), method="RK45", rtol=1e-6,
                     events=arrival_event(sc), dense_output=True)


def machine() -> dict[str, Any]:
    cpu = cpu_model()
    try:
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True).stdout.strip()
        # Uncommitted changes to what the figures depend on (the worlds, the core).
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--",
                                "lbcs_ros/core", "config/scenarios"], check=True,
                               capture_output=True, text=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        commit, dirty = "", []
    return {"cpu_model": cpu, "cpu_count": os.cpu_count(), "machine": platform.machine(),
            "platform": platform.platform(), "python_version": platform.python_version(),
            "numpy_version": np.__version__, "scipy_version": scipy.__version__,
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
            "loadavg_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
            "git_commit": commit, "uncommitted_core_and_scenarios": dirty}


def verdict(name: str, value: float) -> str:
    bound, op = TARGETS[name]
    ok = value >= bound if op == ">=" else value > bound
    return "PASS" if ok else "MISS"


def profile(sc: Scenario, count: int) -> None:
    """cProfile of the package's select + RK4 step over the benchmark states, and of one
    whole safe-mode run (tottime order: where the time is spent)."""
    system = sc.build_system()
    dt = sc.integration.dt
    states = step_states(sc, count)

    def steps() -> None:
        for _ in range(20):
            for s in states:
                sub = system.select(s)
                rk4_step(lambda q, sub=sub: system.closed_loop(q, sub), s, dt)

    for title, work in (("select + rk4_step, 20 x the benchmark states", steps),
                        ("one safe-mode 8.2 run", lambda: sc.run(mode="safe"))):
        prof = cProfile.Profile()
        prof.runcall(work)
        print(f"--- cProfile: {title}")
        pstats.Stats(prof).sort_stats("tottime").print_stats(12)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    ap.add_argument("--profile", action="store_true",
                    help="also print cProfiles of the package's RK4 step and safe run")
    ap.add_argument("--out", type=Path, default=RESULTS, help=f"results file ({RESULTS})")
    args = ap.parse_args(argv)
    run_reps, step_reps, ivp_reps, count = (3, 5, 3, 50) if args.quick else (11, 31, 11, 200)

    info = machine()
    t0 = time.perf_counter()
    agreement = check_agreement()
    scenarios = {name: load_scenario(SCENARIOS / f"example_{name}.yaml")
                 for name in ("8_2", "9_4")}
    runs = bench_runs(scenarios, run_reps)
    step = bench_step(scenarios["8_2"], step_reps, count)
    scaling = bench_gradient_scaling(step_reps)
    paths = bench_obstacle_paths(step_reps)
    ivp = bench_solve_ivp(scenarios["8_2"], ivp_reps)
    accuracy = bench_dt_accuracy(scenarios["8_2"], ivp_reps)

    ratios = {
        "rk4_step_speedup_vs_plain_python":
            step["plain_python_us_median"] / step["package_us_median"],
        "integrator_paper_step_speedup_vs_plain_python":
            step["plain_python_paper_us_median"] / step["package_integrator_paper_us_median"],
        "safe_8_2_speedup_vs_solve_ivp":
            ivp["solve_ivp"]["wall_s_median"] / ivp["package_safe"]["wall_s_median"],
        "safe_8_2_speedup_vs_solve_ivp_to_target":
            ivp["solve_ivp_to_target"]["wall_s_median"] / ivp["package_safe"]["wall_s_median"],
    }
    before_ratios = {
        "rk4_step_speedup_vs_plain_python":
            step["plain_python_us_median"] / step["before_us_median"],
        "integrator_paper_step_speedup_vs_plain_python":
            step["plain_python_paper_us_median"] / step["before_integrator_paper_us_median"],
        "safe_8_2_speedup_vs_solve_ivp": ivp["before"]["safe_8_2_speedup_vs_solve_ivp"],
    }
    speedups = {
        **{f"{key}_run": r["speedup_vs_before"] for key, r in runs.items()},
        "rk4_step": step["before_us_median"] / step["package_us_median"],
        "integrator_paper_step": (step["before_integrator_paper_us_median"]
                                  / step["package_integrator_paper_us_median"]),
        **{f"{name}": step["components_us_median"][f"before_{name}"]
           / step["components_us_median"][name] for name in ("select", "gradient",
                                                              "closed_loop")},
    }
    worst = {"max_position_difference": max(
        v["after_vs_before"].get("max_position_difference", math.inf)
        for v in agreement.values())}
    for v in agreement.values():
        for col, d in v["after_vs_before"].get("max_difference_relative_to_column_max",
                                               {}).items():
            worst[col] = max(worst.get(col, 0.0), d)
    results = {
        "benchmark": "bench/bench_core.py" + (" --quick" if args.quick else ""),
        "method": "medians of interleaved repeats in one process, gc off while timing; "
                  "ratios are of medians measured in this same run; 'before' is the frozen "
                  "pre-P1-P3 core in bench/core_before, timed in the same run",
        "repeats": {"runs": run_reps, "step": step_reps, "solve_ivp": ivp_reps,
                    "step_states": count},
        "machine": info,
        "targets": {k: {"bound": b, "op": op, "value": ratios[k], "verdict": verdict(k, ratios[k]),
                        "before": before_ratios[k]}
                    for k, (b, op) in TARGETS.items()},
        "ratios": ratios,
        "ratios_before": before_ratios,
        "speedup_after_vs_before": speedups,
        "agreement_after_vs_before": {
            "note": "every example in every mode: same status and step count; P1 alone and P3 "
                    "alone bit-identical (columns and collision); the largest difference per "
                    "column over all runs, relative to that column's largest |value| (P2's "
                    "loops sum in another order and use math.hypot)",
            "worst": worst, "runs": agreement},
        "runs": runs, "rk4_step": step, "gradient_scaling": scaling, "obstacle_paths": paths,
        "solve_ivp_8_2": ivp, "dt_accuracy_8_2_safe": accuracy,
        "bench_wall_s": time.perf_counter() - t0,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")

    print(f"{info['cpu_model']}, python {info['python_version']}, numpy {info['numpy_version']}"
          f", scipy {info['scipy_version']}; medians of interleaved repeats")
    print(f"agreement, {len(agreement)} runs (6 examples x 3 modes): statuses and steps equal, "
          f"P1 and P3 bit-identical; largest difference after vs before: " + ", ".join(
              f"{k} {v:.2g}" for k, v in worst.items()))
    print(f"{'run':<14}{'status':<11}{'steps':>7}{'wall ms':>10}{'before ms':>11}{'speedup':>9}")
    for key, r in runs.items():
        print(f"{key:<14}{r['status']:<11}{r['steps']:>7}{1e3 * r['wall_s_median']:>10.1f}"
              f"{1e3 * r['before']['wall_s_median']:>11.1f}{r['speedup_vs_before']:>9.2f}")
    print(f"RK4 step, 8.2 world ({step['world']['candidates']} candidates, "
          f"{step['world']['obstacles']} obstacles, {step['states']} states), next states agree "
          f"to {step['max_abs_next_state_difference']:.1e}:")
    print(f"  select + rk4_step  package {step['package_us_median']:7.1f} us   before "
          f"{step['before_us_median']:7.1f} us   plain Python "
          f"{step['plain_python_us_median']:7.1f} us")
    print(f"  Integrator paper   package {step['package_integrator_paper_us_median']:7.1f} us"
          f"   before {step['before_integrator_paper_us_median']:7.1f} us   plain Python "
          f"{step['plain_python_paper_us_median']:7.1f} us")
    print("  components (us): " + ", ".join(f"{k} {v:.1f}"
                                            for k, v in step["components_us_median"].items()))
    print("  gradient, package/before/plain us by obstacle count: " + ", ".join(
        f"q={q} {v['package_us']:.1f}/{v['before_us']:.1f}/{v['plain_python_us']:.1f}"
        for q, v in scaling.items()))
    print(f"  obstacle sums, numpy faster from q = {paths['crossover_gradient_sums']} (gradient)"
          f", {paths['crossover_obstacle_terms']} (fused W_k terms); the package switches at "
          f"{SCALAR_MAX_OBSTACLES}")
    sv, se, ps = ivp["solve_ivp"], ivp["solve_ivp_to_target"], ivp["package_safe"]
    ev = ps["evaluations"]
    print(f"8.2 over [0, {ivp['horizon_s']:g}] s: package safe {1e3 * ps['wall_s_median']:.1f} ms "
          f"(before {1e3 * ivp['before']['package_safe_wall_s_median']:.1f}; "
          f"{ev['output_steps']} steps, {ev['gradient']} gradient evaluations, {ev['select']} "
          f"selects); solve_ivp RK45 {1e3 * sv['wall_s_median']:.1f} ms (before "
          f"{1e3 * ivp['before']['solve_ivp_wall_s_median']:.1f}; {sv['nfev']} RHS "
          "evaluations, rule evaluated inside the RHS)")
    print(f"  solve_ivp ends {sv['final_distance_to_target']:.3f} from the target at the horizon "
          f"(radius {scenarios['8_2'].target_radius:g}); with a terminal event it "
          f"{'enters' if se['reached_target_region'] else 'does NOT enter'} the target region "
          f"at t = {se['arrival_time_s']:.3f} s; the two paths lie within "
          f"{ivp['path_gap_package_vs_solve_ivp']:.3f} of each other")
    ref = "piecewise_dop853_rtol_1e-10"
    print(f"8.2 safe mode against {ref} (arrival "
          f"{accuracy['references'][ref]['arrival_time_s']:.4f} s):")
    print(f"  {'row':<29}{'status':<9}{'equal-t':>8}{'curves':>8}{'arrival':>9}{'closest':>9}"
          f"{'evals':>7}{'x ivp':>7}  sequence")
    for key, row in accuracy["rows"].items():
        c = row.get(f"vs_{ref}")
        speed = row.get("speedup_vs_solve_ivp_to_target")
        print(f"  {key:<29}{row['status']:<9}"
              + (f"{c['max_distance_at_equal_times']:>8.3f}{c['hausdorff_distance']:>8.4f}"
                 f"{c['arrival_time_error_s']:>+9.4f}" if c else f"{'':>25}")
              + f"{row['closest_approach']:>9.3f}{row['gradient_evaluations']:>7}"
              + (f"{speed:>7.2f}" if speed else f"{'':>7}")
              + ("  same" if c and c["same_sequence"] else ("  differs" if c else "")))
    print(f"{'ratio':<48}{'value':>8}{'before':>8}{'target':>9}  verdict")
    for k, v in ratios.items():
        b = before_ratios.get(k)
        bs = f"{b:>8.2f}" if b is not None else f"{'':>8}"
        if k in TARGETS:
            bound, op = TARGETS[k]
            print(f"{k:<48}{v:>8.2f}{bs}{op + format(bound, 'g'):>9}  {verdict(k, v)}")
        else:
            print(f"{k:<48}{v:>8.2f}{bs}{'(info)':>9}")
    print(f"wrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    if args.profile:
        profile(scenarios["8_2"], count)
    return 0


if __name__ == "__main__":
    sys.exit(main())
