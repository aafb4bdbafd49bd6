#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Core benchmark: the compiled kernels against the same functions interpreted, and a safe
8.2 run against solve_ivp.

    python bench/bench_core.py [--quick]

The core's equations are numba-compiled functions (`lbcs_ros.core.jit`); with
``LBCS_JIT=0`` the very same functions run as plain Python, the baseline of the issue's
"plain-Python loop". This script times the compiled code here and the interpreted code in a
subprocess started with LBCS_JIT=0 (the switch is read at import), on the same inputs, and
checks that both give the same numbers before it reports a ratio:

1. One closed-loop RK4 step in the 8.2 world (40 landmarks plus the target as candidates of
   rule (39), 15 obstacles), the rule included: the core's `step_closed_loop` (`select`
   and `subsystem`, Def. 8.1 and (39), the command (27) from (28)-(29), RK4 of
   `closed_loop` with the subsystem held) from each of 200 states taken along the safe 8.2
   run, called by `closed_loop_steps` below (compiled, that loop is compiled too;
   interpreted, it is a Python loop over the same Python functions). Target: compiled
   >= 100x interpreted, per step.
2. Whole runs, `Scenario.run(mode)` of 8.2 and 9.4 (the scenario loaded once, untimed),
   compiled against interpreted (for information).
3. A safe 8.2 run (`Scenario.run(mode="safe")`, compiled) against
   `scipy.integrate.solve_ivp(method="RK45", rtol=1e-6)` on the same closed loop over the
   run's horizon: the right-hand side is one compiled kernel (`switched_rates`: the rule's
   selection and the closed loop at every evaluation, as solve_ivp has no notion of a rule
   held over a step), so solve_ivp pays only its own overhead. Target: >= 10x. solve_ivp is
   also run to t_final with a terminal event on the target, to check that it gets there.

Every figure is the median of repeats, the garbage collector off while timing. Results go to
bench/results/core.json with every raw time and the machine; a table with PASS/MISS per
target is printed. About 2 minutes (`--quick`: 40 s).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy
from machine_info import cpu_model, git_commit
from scipy.integrate import solve_ivp
from timing import timed

from lbcs_ros.core.controllers import LawData
from lbcs_ros.core.integration import step_closed_loop
from lbcs_ros.core.jit import ENABLED, jit
from lbcs_ros.core.potentials import FieldData
from lbcs_ros.core.switching import RuleData, select, subsystem
from lbcs_ros.core.system import closed_loop
from lbcs_ros.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"
RESULTS = ROOT / "bench" / "results" / "core.json"
STEP_STATES = 200
RUNS = (("example_8_2", "safe"), ("example_8_2", "sampled"), ("example_8_2", "paper"),
        ("example_9_4", "safe"), ("example_9_4", "sampled"))
TARGETS = {"rk4_step_compiled_vs_interpreted": 100.0, "safe_8_2_vs_solve_ivp": 10.0}


@jit
def closed_loop_steps(field: FieldData, law: LawData, rule: RuleData, states: np.ndarray,
                      dt: float, reps: int, out: np.ndarray) -> None:
    """`step_closed_loop` from each state (`reps` times over, for the timer's resolution)."""
    for _ in range(reps):
        for i in range(states.shape[0]):
            out[i, 0], out[i, 1], out[i, 2] = step_closed_loop(
                field, law, rule, states[i, 0], states[i, 1], states[i, 2], dt)


@jit
def switched_rates(field: FieldData, law: LawData, rule: RuleData, x: float, y: float,
                   theta: float) -> tuple[float, float, float]:
    """The closed loop with the rule evaluated at the point itself (solve_ivp's RHS)."""
    _, _, alpha, xl, yl = subsystem(rule, select(rule, x, y))
    return closed_loop(field, law, alpha, xl, yl, x, y, theta)


# --- timing -------------------------------------------------------------------------------



def med(values: list[float]) -> float:
    return statistics.median(values)


# --- what both sides time -----------------------------------------------------------------


def step_states(sc: Scenario) -> np.ndarray:
    """STEP_STATES states along the safe 8.2 run, evenly spaced (no landmark, action
    landmarks and the target in force, as the run meets them)."""
    run = sc.run(mode="safe")
    idx = np.linspace(0, len(run) - 2, STEP_STATES).round().astype(int)
    return np.ascontiguousarray(np.stack([run["x"][idx], run["y"][idx], run["theta"][idx]],
                                         axis=1))


def measure(repeats: int) -> dict[str, Any]:
    """The step and the whole runs on this process's core (compiled, or LBCS_JIT=0)."""
    sc = load_scenario(SCENARIOS / "example_8_2.yaml")
    system = sc.build_system()
    field, law, rule = system.field.data, system.law, system.rule.data
    states = step_states(sc)
    out = np.zeros_like(states)
    t0 = time.perf_counter()
    closed_loop_steps(field, law, rule, states, sc.integration.dt, 1, out)  # compiles, if on
    first_call = time.perf_counter() - t0
    once = time.perf_counter()
    closed_loop_steps(field, law, rule, states, sc.integration.dt, 1, out)
    once = time.perf_counter() - once
    # Enough repeats of the 200 steps inside one call that a timing lasts ~50 ms.
    reps = max(1, round(0.05 / max(once, 1e-9)))
    step = timed(lambda: closed_loop_steps(field, law, rule, states, sc.integration.dt, reps,
                                           out), repeats).walls
    runs: dict[str, Any] = {}
    scenarios = {name: load_scenario(SCENARIOS / f"{name}.yaml") for name, _ in RUNS}
    for name, mode in RUNS:
        s = scenarios[name]
        run = s.run(mode=mode)
        times = timed(lambda s=s, m=mode: s.run(mode=m), max(3, repeats // 2)).walls
        runs[f"{name}/{mode}"] = {"status": run.status, "steps": len(run) - 1,
                                  "final_state": [float(run[c][-1]) for c in ("x", "y", "theta")],
                                  "wall_s_all": times, "wall_s_median": med(times)}
    return {"jit": ENABLED, "first_call_s": first_call, "reps_per_timing": reps,
            "step_us_all": [1e6 * t / (reps * len(states)) for t in step],
            "step_us_median": 1e6 * med(step) / (reps * len(states)),
            "next_states": out.tolist(), "runs": runs}


def interpreted(repeats: int) -> dict[str, Any]:
    """`measure` in a subprocess with LBCS_JIT=0."""
    env = {**os.environ, "LBCS_JIT": "0"}
    proc = subprocess.run([sys.executable, __file__, "--worker", "--repeats", str(repeats)],
                          env=env, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"the LBCS_JIT=0 worker failed:\n{proc.stderr[-3000:]}")
    result = json.loads(proc.stdout)
    if result["jit"]:
        raise SystemExit("the worker ran compiled code: LBCS_JIT=0 was not honoured")
    return result


# --- solve_ivp ----------------------------------------------------------------------------


def bench_solve_ivp(repeats: int) -> dict[str, Any]:
    sc = load_scenario(SCENARIOS / "example_8_2.yaml")
    system = sc.build_system()
    field, law, rule = system.field.data, system.law, system.rule.data
    reference = sc.run(mode="safe")
    t_end = float(reference["t"][-1])
    start = np.asarray(sc.start, dtype=float)
    (a, b), radius = sc.target, sc.target_radius

    def rhs(_t: float, s: np.ndarray) -> tuple[float, float, float]:
        return switched_rates(field, law, rule, s[0], s[1], s[2])

    def arrive(_t: float, s: np.ndarray) -> float:
        return math.hypot(s[0] - a, s[1] - b) - radius

    arrive.terminal = True  # type: ignore[attr-defined]

    def ivp() -> Any:
        return solve_ivp(rhs, (0.0, t_end), start, method="RK45", rtol=1e-6)

    def package() -> Any:
        return sc.run(mode="safe")

    sol = ivp()
    to_target = solve_ivp(rhs, (0.0, sc.integration.t_final), start, method="RK45", rtol=1e-6,
                          events=arrive)
    times: dict[str, list[float]] = {"package_safe": [], "solve_ivp": []}
    for _ in range(repeats):  # alternating, so load drifts hit both alike
        times["package_safe"] += timed(package, 1).walls
        times["solve_ivp"] += timed(ivp, 1).walls
    xf, yf = float(sol.y[0, -1]), float(sol.y[1, -1])
    return {
        "horizon_s": t_end,
        "package_safe": {"status": reference.status, "steps": len(reference) - 1,
                         "wall_s_all": times["package_safe"],
                         "wall_s_median": med(times["package_safe"])},
        "solve_ivp": {"nfev": int(sol.nfev), "accepted_steps": len(sol.t) - 1,
                      "final_distance_to_target": math.hypot(xf - a, yf - b),
                      "wall_s_all": times["solve_ivp"], "wall_s_median": med(times["solve_ivp"])},
        "solve_ivp_to_target": {
            "reached_target_region": bool(to_target.t_events[0].size),
            "arrival_time_s": (float(to_target.t_events[0][0]) if to_target.t_events[0].size
                               else math.nan),
            "nfev": int(to_target.nfev)},
        "ratio": med(times["solve_ivp"]) / med(times["package_safe"]),
        "note": "solve_ivp's right-hand side is the compiled switched_rates kernel (the rule "
                "evaluated at every evaluation); atol is scipy's default 1e-6",
    }


# --- report -------------------------------------------------------------------------------


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    repeats = args.repeats or (5 if args.quick else 11)
    if args.worker:
        print(json.dumps(measure(repeats)))
        return 0
    if not ENABLED:
        raise SystemExit("run without LBCS_JIT=0: this process times the compiled code")
    compiled = measure(repeats)
    slow = interpreted(max(3, repeats // 2))
    gap = float(np.max(np.abs(np.asarray(compiled["next_states"])
                              - np.asarray(slow["next_states"]))))
    differ = [k for k, r in compiled["runs"].items()
              if (r["status"], r["steps"]) != (slow["runs"][k]["status"],
                                               slow["runs"][k]["steps"])
              or r["final_state"] != slow["runs"][k]["final_state"]]
    ivp = bench_solve_ivp(repeats)
    step_ratio = slow["step_us_median"] / compiled["step_us_median"]
    runs = {k: {"compiled_s": r["wall_s_median"], "interpreted_s": slow["runs"][k]["wall_s_median"],
                "ratio": slow["runs"][k]["wall_s_median"] / r["wall_s_median"],
                "status": r["status"], "steps": r["steps"]}
            for k, r in compiled["runs"].items()}
    ratios = {"rk4_step_compiled_vs_interpreted": step_ratio,
              "safe_8_2_vs_solve_ivp": ivp["ratio"]}
    result = {
        "commit": git_commit(ROOT),
        "step": {"world": "example_8_2: 40 landmarks + the target as candidates, 15 obstacles",
                 "states": STEP_STATES, "dt": 0.01,
                 "compiled_us_median": compiled["step_us_median"],
                 "interpreted_us_median": slow["step_us_median"],
                 "compiled_us_all": compiled["step_us_all"],
                 "interpreted_us_all": slow["step_us_all"],
                 "compile_or_cache_load_s": compiled["first_call_s"],
                 "max_abs_next_state_difference": gap},
        "runs": runs, "runs_differing_compiled_vs_interpreted": differ,
        "solve_ivp": ivp, "ratios": ratios, "targets": TARGETS,
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "numpy": np.__version__,
                    "scipy": scipy.__version__, "numba": _numba_version(),
                    "load_average_at_end": os.getloadavg()},
    }
    RESULTS.write_text(json.dumps(result, indent=1) + "\n")
    print(f"one RK4 step, 8.2 world: compiled {compiled['step_us_median']:.3f} us, "
          f"interpreted {slow['step_us_median']:.1f} us; next states differ by at most {gap:.3g}")
    for k, r in runs.items():
        print(f"{k:22s} {r['status']:9s} {r['steps']:6d} steps  compiled "
              f"{1e3 * r['compiled_s']:8.2f} ms  interpreted {1e3 * r['interpreted_s']:9.1f} ms"
              f"  x{r['ratio']:.0f}")
    if differ:
        print(f"compiled and interpreted runs differ: {differ}")
    print(f"safe 8.2 run {1e3 * ivp['package_safe']['wall_s_median']:.2f} ms, solve_ivp RK45 "
          f"rtol 1e-6 {1e3 * ivp['solve_ivp']['wall_s_median']:.2f} ms "
          f"({ivp['solve_ivp']['nfev']} evaluations; to the target: "
          f"{ivp['solve_ivp_to_target']['reached_target_region']})")
    for name, value in ratios.items():
        target = TARGETS[name]
        print(f"{name:36s} {value:8.1f}  target >= {target:g}: "
              f"{'PASS' if value >= target else 'MISS'}")
    print(f"written to {RESULTS}")
    return 0


def _numba_version() -> str:
    try:
        import numba
    except ImportError:
        return ""
    return str(numba.__version__)


if __name__ == "__main__":
    sys.exit(main())
