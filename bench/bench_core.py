#!/usr/bin/env python
"""Core benchmark: whole runs, one closed-loop RK4 step, and the package against solve_ivp.

Run as ``python bench/bench_core.py [--quick] [--profile]``. Everything is measured in one
process, several times, interleaved, and summarised by the median; the targets are ratios
of figures measured in the same run, never absolute times (the machine is shared/noisy).

1. Whole runs: ``Scenario.run(mode=...)`` for safe and sampled of examples 8.2 and 9.4
   (the scenario is loaded once, outside the timing; ``run`` builds the system itself).
2. One closed-loop RK4 step in the 8.2 world (40 landmarks + the target as candidates of the
   detection rule, 15 obstacles): ``system.select`` + ``rk4_step(closed_loop)`` of the
   package against ``plain_step``, a plain-Python scalar implementation of the same
   arithmetic (lists of floats, for-loops, ``math`` only) written from eqs. (28)-(29),
   (27), Def. 8.1 and rule (39). Both must give the same next state to 1e-12 on every
   benchmark state before anything is timed. The package's ``Integrator(system, "paper",
   dt)`` control + step (which also evaluates the command for the record and the segment
   collision test) is timed against ``plain_paper_step``, the same extra arithmetic in
   plain Python, for information.
3. ``scipy.integrate.solve_ivp(method="RK45", rtol=1e-6)`` on the 8.2 closed loop over the
   horizon of the package's safe-mode run, against that whole safe-mode run. The switching
   rule is evaluated inside the right-hand side (the rule is not held over a step as in the
   package: this is the simplest honest reading of "the same closed loop"); the solution
   must end in the target region.

Figures go to ``bench/results/core.json``; a table with PASS/MISS per target is printed.
"""

from __future__ import annotations

import argparse
import cProfile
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
from scipy.integrate import solve_ivp

from lbcs_ros.core import load_scenario
from lbcs_ros.core.integration import Integrator, rk4_step, simulate
from lbcs_ros.core.potentials import LyapunovField, Subsystem
from lbcs_ros.core.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"
RESULTS = ROOT / "bench" / "results" / "core.json"
RUNS = (("8_2", "safe"), ("8_2", "sampled"), ("9_4", "safe"), ("9_4", "sampled"))
STEP_TOL = 1e-12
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


# --- benchmarks ---------------------------------------------------------------------------


def bench_runs(scenarios: dict[str, Scenario], repeats: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    fns = {f"{name}_{mode}": (lambda sc=scenarios[name], m=mode: sc.run(mode=m))
           for name, mode in RUNS}
    reference = {key: fn() for key, fn in fns.items()}
    times = interleaved(fns, repeats)
    for key, run in reference.items():
        steps = len(run) - 1
        wall = med(times[key])
        out[key] = {"status": run.status, "steps": steps, "t_end": float(run["t"][-1]),
                    "wall_s_median": wall, "wall_s_all": times[key],
                    "steps_per_s": steps / wall, "us_per_step": 1e6 * wall / steps}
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
        if hit_a != hit_b:
            raise SystemExit(f"segment test disagrees at {s}: {hit_a} vs {hit_b}")
        worst = max(worst, *(abs(u - v) for u, v in zip(a, b, strict=True)),
                    *(abs(u - v) for u, v in zip(pa, pb, strict=True)))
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


def count_safe_evaluations(sc: Scenario) -> dict[str, int]:
    """Calls the package's safe-mode 8.2 run makes (untimed; instance-level counters)."""
    system = sc.build_system()
    counts = {"select": 0, "gradient": 0, "value": 0, "clearance": 0, "barriers": 0}

    def counting(fn: Callable[..., Any], name: str) -> Callable[..., Any]:
        def counted(*args: Any) -> Any:
            counts[name] += 1
            return fn(*args)
        return counted

    for obj, name in ((system.rule, "select"), (system.field, "gradient"),
                      (system.field, "value"), (system.field, "clearance"),
                      (system.field, "barriers")):
        setattr(obj, name, counting(getattr(obj, name), name))
    integ = sc.integration
    run = simulate(system, sc.start, integ.dt, integ.t_final, "safe", integ.safe_fraction,
                   integ.stop_at_target)
    return {"output_steps": len(run) - 1, **counts}


def bench_solve_ivp(sc: Scenario, repeats: int) -> dict[str, Any]:
    system = sc.build_system()
    reference = sc.run(mode="safe")
    t_end = float(reference["t"][-1])
    start = np.asarray(sc.start, dtype=float)
    (a, b), radius = sc.target, sc.target_radius

    def rhs(_t: float, y: np.ndarray) -> tuple[float, float, float]:
        s = (float(y[0]), float(y[1]), float(y[2]))
        return system.closed_loop(s, system.select(s))

    def arrive(_t: float, y: np.ndarray) -> float:
        return math.hypot(y[0] - a, y[1] - b) - radius

    arrive.terminal = True  # type: ignore[attr-defined]

    def ivp() -> Any:
        return solve_ivp(rhs, (0.0, t_end), start, method="RK45", rtol=1e-6)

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
    times = interleaved({"package_safe": lambda: sc.run(mode="safe"), "solve_ivp": ivp,
                         "solve_ivp_to_target": ivp_to_target}, repeats)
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
    }


def bench_gradient_scaling(repeats: int, sizes: tuple[int, ...] = (15, 60, 240)) -> dict[str, Any]:
    """The package's numpy gradient against the plain-Python loop as obstacles grow
    (obstacles on a ring around the robot, one action landmark)."""
    out: dict[str, Any] = {}
    inner = 200
    x, y = 14.0, 15.5
    sub = Subsystem(p=1, landmark=0, alpha=0.1, xl=17.0, yl=16.0)
    for q in sizes:
        ang = np.linspace(0.0, 2.0 * math.pi, q, endpoint=False)
        centres = np.stack([15.0 + 10.0 * np.cos(ang), 15.0 + 10.0 * np.sin(ang)], axis=1)
        radii = np.full(q, 0.5)
        beta = np.full(q, 0.005)
        field = LyapunovField((25.0, 25.0), 0.05, 0.1, centres, radii, beta, 0.5)
        world = PlainWorld.__new__(PlainWorld)
        world.a, world.b, world.gamma, world.eps2 = 25.0, 25.0, 0.05, 0.01
        world.obstacles = [(float(ox), float(oy), 1.0, 0.005) for ox, oy in centres.tolist()]
        f0, g0 = field.gradient(x, y, sub)
        f1, g1 = plain_gradient(world, x, y, sub.alpha, sub.xl, sub.yl)
        if abs(f0 - f1) > STEP_TOL * (1 + abs(f0)) or abs(g0 - g1) > STEP_TOL * (1 + abs(g0)):
            raise SystemExit(f"gradients disagree with {q} obstacles")
        t = interleaved({
            "package": lambda f=field: [f.gradient(x, y, sub) for _ in range(inner)],
            "plain": lambda w=world: [plain_gradient(w, x, y, sub.alpha, sub.xl, sub.yl)
                                      for _ in range(inner)],
        }, repeats)
        pkg, pln = 1e6 * med(t["package"]) / inner, 1e6 * med(t["plain"]) / inner
        out[str(q)] = {"package_us": pkg, "plain_python_us": pln, "speedup": pln / pkg}
    return out


def machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = ""
    return {"cpu_model": cpu, "cpu_count": os.cpu_count(), "machine": platform.machine(),
            "platform": platform.platform(), "python_version": platform.python_version(),
            "numpy_version": np.__version__, "scipy_version": scipy.__version__,
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
            "loadavg_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
            "git_commit": commit}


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
    scenarios = {name: load_scenario(SCENARIOS / f"example_{name}.yaml")
                 for name in ("8_2", "9_4")}
    runs = bench_runs(scenarios, run_reps)
    step = bench_step(scenarios["8_2"], step_reps, count)
    scaling = bench_gradient_scaling(step_reps)
    ivp = bench_solve_ivp(scenarios["8_2"], ivp_reps)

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
    results = {
        "benchmark": "bench/bench_core.py" + (" --quick" if args.quick else ""),
        "method": "medians of interleaved repeats in one process, gc off while timing; "
                  "ratios are of medians measured in this same run",
        "repeats": {"runs": run_reps, "step": step_reps, "solve_ivp": ivp_reps,
                    "step_states": count},
        "machine": info,
        "targets": {k: {"bound": b, "op": op, "value": ratios[k], "verdict": verdict(k, ratios[k])}
                    for k, (b, op) in TARGETS.items()},
        "ratios": ratios,
        "runs": runs, "rk4_step": step, "gradient_scaling": scaling, "solve_ivp_8_2": ivp,
        "bench_wall_s": time.perf_counter() - t0,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")

    print(f"{info['cpu_model']}, python {info['python_version']}, numpy {info['numpy_version']}"
          f", scipy {info['scipy_version']}; medians of interleaved repeats")
    print(f"{'run':<14}{'status':<11}{'steps':>7}{'wall ms':>10}{'steps/s':>10}")
    for key, r in runs.items():
        print(f"{key:<14}{r['status']:<11}{r['steps']:>7}{1e3 * r['wall_s_median']:>10.1f}"
              f"{r['steps_per_s']:>10.0f}")
    print(f"RK4 step, 8.2 world ({step['world']['candidates']} candidates, "
          f"{step['world']['obstacles']} obstacles, {step['states']} states), next states agree "
          f"to {step['max_abs_next_state_difference']:.1e}:")
    print(f"  select + rk4_step  package {step['package_us_median']:7.1f} us   plain Python "
          f"{step['plain_python_us_median']:7.1f} us")
    print(f"  Integrator paper   package {step['package_integrator_paper_us_median']:7.1f} us"
          f"   plain Python {step['plain_python_paper_us_median']:7.1f} us")
    print("  components (us): " + ", ".join(f"{k} {v:.1f}"
                                            for k, v in step["components_us_median"].items()))
    print("  gradient, package/plain us by obstacle count: " + ", ".join(
        f"q={q} {v['package_us']:.1f}/{v['plain_python_us']:.1f}" for q, v in scaling.items()))
    sv, se, ps = ivp["solve_ivp"], ivp["solve_ivp_to_target"], ivp["package_safe"]
    ev = ps["evaluations"]
    print(f"8.2 over [0, {ivp['horizon_s']:g}] s: package safe {1e3 * ps['wall_s_median']:.1f} ms "
          f"({ev['output_steps']} steps, {ev['gradient']} gradient evaluations, {ev['select']} "
          f"selects); solve_ivp RK45 {1e3 * sv['wall_s_median']:.1f} ms ({sv['nfev']} RHS "
          "evaluations, rule evaluated inside the RHS)")
    print(f"  solve_ivp ends {sv['final_distance_to_target']:.3f} from the target at the horizon "
          f"(radius {scenarios['8_2'].target_radius:g}); with a terminal event it "
          f"{'enters' if se['reached_target_region'] else 'does NOT enter'} the target region "
          f"at t = {se['arrival_time_s']:.3f} s; the two paths lie within "
          f"{ivp['path_gap_package_vs_solve_ivp']:.3f} of each other")
    print(f"{'ratio':<48}{'value':>8}{'target':>9}  verdict")
    for k, v in ratios.items():
        if k in TARGETS:
            b, op = TARGETS[k]
            print(f"{k:<48}{v:>8.2f}{op + format(b, 'g'):>9}  {verdict(k, v)}")
        else:
            print(f"{k:<48}{v:>8.2f}{'(info)':>9}")
    print(f"wrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    if args.profile:
        profile(scenarios["8_2"], count)
    return 0


if __name__ == "__main__":
    sys.exit(main())
