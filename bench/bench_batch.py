#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Batch simulator benchmark: scenario-steps per second of `lbcs_ros.core.batch` against
the single-world integrator (`Scenario.run`) and a plain-Python RK4 loop, in one run.

Run as ``python bench/bench_batch.py [--quick] [--worlds N] [--steps S]``.

Worlds: 8.2-like (point mass, detection rule (39), 40 random landmarks + the target as
candidates, 15 random obstacles), each with its own seeds; dt = 0.01 as in example_8_2;
t_final = S * dt. Modes paper and safe.

- batch: `BatchSimulator(worlds, mode).run()` over all N worlds, construction included
  (per-step tables kept, as `Scenario.run` returns them); also without the construction
  (run only), the integration loop alone (`BatchSimulator.timings`, without building the
  Runs), and with ``summaries=True``;
- single: `Scenario.run(mode)` over the first `--single` worlds;
- plain Python: `plain_run`, adapted from bench_core.py's plain_* functions: one world at
  a time, lists of floats, for-loops and `math` only, computing what the batch computes
  per world-step (the same formulas in the same order: Def. 8.1 / (39) on the sorted
  candidates with the sector test as dot/cross, the fused obstacle pass of (24), (25),
  (28)-(29), (27), RK4, the segment test with the same pre-filter, the target and stall
  tests, the safe mode's acceptance test, and a record row per step). Its rule selection
  scans the candidates as the core does; the batch's neighbour lists and stability balls
  could save it at most its select, which is timed on its own and reported. Before
  timing, its runs must match `Scenario.run` (status, steps, positions to 1e-9).

Targets (ratios of figures measured in this same run, single core; the machine is shared):
batch >= 50x the plain-Python loop in scenario-steps/s, and the batch kernel's flop rate
(over the integration loop) within 3x of numpy's on a multiply-add chain over arrays of the
kernel's (obstacles, worlds) shape, timed in the same rounds: against the median of those
rounds and, stricter, against the best of them (the rate varies by +-20% between rounds on
a shared machine, enough to move the ratio across 3). The kernel's flops are
estimated from `BatchSimulator.stats` (world evaluations of each part) times the element
operations each part performs per world (`batch.FLOPS`, counted from the code of
`lbcs_ros/core/batch.py`; every ufunc element operation counts as one flop, a division,
sqrt, compare or gather too).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import statistics
import sys
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from machine_info import cpu_model, git_commit

from lbcs_ros.core import load_scenario
from lbcs_ros.core.batch import BatchSimulator, trig_matches_math
from lbcs_ros.core.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "config" / "scenarios" / "example_8_2.yaml"
RESULTS = ROOT / "bench" / "results" / "batch.json"
TARGET_PLAIN = 50.0
TARGET_NUMPY = 3.0


# --- the plain-Python loop ----------------------------------------------------------------


class PlainWorld:
    """One 8.2-like world as lists of floats (per-world constants computed once)."""

    def __init__(self, sc: Scenario) -> None:
        assert sc.model == "point_mass" and sc.rule == "detection" and sc.detection is not None
        g = sc.gains
        self.a, self.b = float(sc.target[0]), float(sc.target[1])
        self.radius = float(sc.target_radius)
        self.gamma = float(g.gamma)
        self.eps2 = float(g.epsilon) ** 2
        self.nmu, self.nvarphi = -float(g.mu), -float(g.varphi)
        self.lam = float(g.lam)
        r = float(sc.detection.range_)
        psi = float(sc.detection.half_angle)
        self.r2 = r * r
        self.spsi, self.cpsi = math.sin(psi), math.cos(psi)
        cands = [(float(x), float(y)) for x, y, _ in sc.landmarks.tolist()] + [(self.a, self.b)]
        dtt = [math.hypot(x - self.a, y - self.b) for x, y in cands]
        order = sorted(range(len(cands)), key=lambda i: dtt[i])
        self.cands = [(cands[i][0], cands[i][1], dtt[i], i) for i in order]
        ra = float(sc.robot_radius)
        self.obstacles = [(float(ox), float(oy), 0.5 * (float(r_) + ra) * (float(r_) + ra),
                           float(r_) + ra, (float(r_) + ra) * (float(r_) + ra), float(beta))
                          for (ox, oy, r_), beta in zip(sc.obstacles.tolist(), g.beta,
                                                        strict=True)]
        self.size = 1.0 + max([abs(self.a), abs(self.b), abs(sc.start[0]), abs(sc.start[1])]
                              + [abs(o[0]) + o[3] for o in self.obstacles]
                              + [abs(o[1]) + o[3] for o in self.obstacles])
        self.start = (float(sc.start[0]), float(sc.start[1]), float(sc.start[2]))
        self.steps = round(sc.integration.t_final / sc.integration.dt)
        self.dt = float(sc.integration.dt)
        self.sf = float(sc.integration.safe_fraction)
        self.stop = sc.integration.stop_at_target
        st = sc.stall
        self.stall = (st.enabled, st.speed, st.gradient, st.dwell)


def plain_select(w: PlainWorld, x: float, y: float) -> tuple[int, float, float, float]:
    """Def. 8.1 / (39): the first candidate (by d_p) ahead, in range and in the sector."""
    ux = w.a - x
    uy = w.b - y
    rt = math.sqrt(ux * ux + uy * uy)
    for cx, cy, dtt, lid in w.cands:
        if dtt > rt:
            break
        dx = cx - x
        dy = cy - y
        if dx * dx + dy * dy > w.r2:
            continue
        if (dx * ux + dy * uy) * w.spsi - abs(dx * uy - dy * ux) * w.cpsi >= 0.0:
            return lid, w.lam, cx, cy
    return -1, 0.0, 0.0, 0.0


def plain_pass(w: PlainWorld, x: float, y: float,
               terms: bool) -> tuple[float, float, float, bool, float]:
    """sum beta/W, sum beta/W^2 (x - o), (y - o) of (25), (28)-(29); all W > 0; clearance."""
    inv = sx = sy = 0.0
    outside = True
    clear = math.inf
    for ox, oy, h2, reach, _reach2, beta in w.obstacles:
        dx = x - ox
        dy = y - oy
        d2 = dx * dx + dy * dy
        wk = 0.5 * d2 - h2
        bw = beta / wk
        inv += bw
        bw2 = bw / wk
        sx += bw2 * dx
        sy += bw2 * dy
        if terms:
            if not wk > 0.0:
                outside = False
            gap = math.sqrt(d2) - reach
            if gap < clear:
                clear = gap
    return inv, sx, sy, outside, clear


def plain_gradient(w: PlainWorld, x: float, y: float, alpha: float, lx: float, ly: float,
                   inv: float, sx: float, sy: float) -> tuple[float, float, float, float]:
    """(f, g) of (28)-(29), H (23), |x - x_LM|^2."""
    xa = x - w.a
    yb = y - w.b
    h = 0.5 * (xa * xa + yb * yb) + w.eps2
    xl = x - lx
    yl = y - ly
    t = xl * xl + yl * yl
    coeff = w.gamma + alpha * 0.5 * t + inv
    ahh = alpha * h
    return ahh * xl - h * sx + coeff * xa, ahh * yl - h * sy + coeff * yb, h, t


def plain_rates(w: PlainWorld, x: float, y: float, alpha: float, lx: float,
                ly: float) -> tuple[float, float]:
    inv, sx, sy, _, _ = plain_pass(w, x, y, False)
    f, g, _, _ = plain_gradient(w, x, y, alpha, lx, ly, inv, sx, sy)
    return w.nmu * f, w.nvarphi * g


def plain_rk4(w: PlainWorld, x: float, y: float, h: float, k1: tuple[float, float],
              alpha: float, lx: float, ly: float) -> tuple[float, float]:
    hh = 0.5 * h
    k2 = plain_rates(w, x + hh * k1[0], y + hh * k1[1], alpha, lx, ly)
    k3 = plain_rates(w, x + hh * k2[0], y + hh * k2[1], alpha, lx, ly)
    k4 = plain_rates(w, x + h * k3[0], y + h * k3[1], alpha, lx, ly)
    h6 = h / 6.0
    return (x + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            y + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]))


def plain_segment(w: PlainWorld, ax: float, ay: float, bx: float, by: float,
                  clear: float) -> int:
    ex = bx - ax
    ey = by - ay
    length2 = ex * ex + ey * ey
    if clear > 2.0 * math.sqrt(length2) + 1e-9 * (w.size + abs(ax) + abs(ay)):
        return -1
    for k, (ox, oy, _h2, _reach, reach2, _beta) in enumerate(w.obstacles):
        cx = ox - ax
        cy = oy - ay
        u = min(max((cx * ex + cy * ey) / length2, 0.0), 1.0) if length2 > 0.0 else 0.0
        gx = cx - u * ex
        gy = cy - u * ey
        if gx * gx + gy * gy - reach2 <= 0.0:
            return k
    return -1


def plain_run(w: PlainWorld, mode: str) -> tuple[str, list[tuple[float, ...]]]:
    """One world in paper or safe mode, as `integration.simulate`; the status and rows
    (t, x, y, theta, v, w, steering angle, p, landmark, L_p, clearance)."""
    x, y, th = w.start
    dt = w.dt
    rows: list[tuple[float, ...]] = []
    enabled, st_speed, st_grad, dwell = w.stall
    window: deque[tuple[float, float, float, float, float]] = deque()
    sums = [0.0, 0.0]
    terms = None
    for k in range(w.steps + 1):
        t = k * dt
        lid, alpha, lx, ly = plain_select(w, x, y)
        if terms is None:
            terms = plain_pass(w, x, y, True)
        inv, sx, sy, _outside, clear = terms
        f, g, h, tl = plain_gradient(w, x, y, alpha, lx, ly, inv, sx, sy)
        v, vw = w.nmu * f, w.nvarphi * g
        value = w.gamma * h + alpha * 0.5 * tl * h + h * inv
        rows.append((t, x, y, th, v, vw, math.nan, lid + 1, lid, value, clear))
        dxt = x - w.a
        dyt = y - w.b
        in_t = math.sqrt(dxt * dxt + dyt * dyt) <= w.radius
        if k == w.steps or (w.stop and in_t):
            return ("reached" if in_t else "timeout"), rows
        # StallDetector.update
        if not enabled or in_t:
            window.clear()
            sums = [0.0, 0.0]
        else:
            window.append((t, x, y, f, g))
            sums[0] += f
            sums[1] += g
            while len(window) > 1 and t - window[1][0] >= dwell:
                _, _, _, f0, g0 = window.popleft()
                sums[0] -= f0
                sums[1] -= g0
            span = t - window[0][0]
            if span >= dwell:
                moved = math.sqrt((x - window[0][1]) ** 2 + (y - window[0][2]) ** 2)
                mean_g = math.sqrt(sums[0] * sums[0] + sums[1] * sums[1]) / len(window)
                if moved < st_speed * span and mean_g < st_grad:
                    return "stalled", rows
        k1 = (v, vw)
        if mode == "paper":
            nx, ny = plain_rk4(w, x, y, dt, k1, alpha, lx, ly)
            if plain_segment(w, x, y, nx, ny, clear) >= 0:
                return "collision", rows
            x, y = nx, ny
            th = th + 0.0
            terms = None
            continue
        # safe: Integrator._safe_step with `_acceptable`
        full = 1 << 40
        done, level = 0, 0
        sx_, sy_ = x, y
        before = value
        s_clear = clear
        while done < full:
            hstep = dt / (1 << level)
            cx, cy = plain_rk4(w, sx_, sy_, hstep, k1, alpha, lx, ly)
            cterms = plain_pass(w, cx, cy, True)
            cinv, csx, csy, coutside, cclear = cterms
            cf, cg, ch, ct = plain_gradient(w, cx, cy, alpha, lx, ly, cinv, csx, csy)
            after = w.gamma * ch + alpha * 0.5 * ct * ch + ch * cinv
            ex = cx - sx_
            ey = cy - sy_
            ok = (coutside and not math.sqrt(ex * ex + ey * ey) > w.sf * s_clear
                  and after <= before + 1e-12 * abs(before))
            if ok:
                sx_, sy_, before, s_clear = cx, cy, after, cclear
                k1 = (w.nmu * cf, w.nvarphi * cg)
                terms = cterms
                done += full >> level
                if level and done % (full >> (level - 1)) == 0:
                    level -= 1
            elif level < 40:
                level += 1
            else:
                return "step_underflow", rows
        x, y = sx_, sy_
        th = th + 0.0
    raise AssertionError("unreachable")


# --- worlds -------------------------------------------------------------------------------


def worlds(count: int, steps: int) -> list[Scenario]:
    """8.2-like worlds: the file's settings, seeds 1.., t_final = steps * dt."""
    base = load_scenario(SCENARIO)
    dt = base.integration.dt
    out = []
    seed = 0
    while len(out) < count:
        seed += 1
        out.append(load_scenario(SCENARIO, {"landmarks.random.seed": seed,
                                            "obstacles.random.seed": 10_000 + seed,
                                            "integration.t_final": steps * dt}))
    return out


def check_plain(scs: list[Scenario], mode: str) -> float:
    """The plain loop's runs against `Scenario.run`: same status and steps, positions."""
    worst = 0.0
    for sc in scs:
        ref = sc.run(mode=mode)
        status, rows = plain_run(PlainWorld(sc), mode)
        if status != ref.status or len(rows) != len(ref):
            raise SystemExit(f"plain loop disagrees with Scenario.run ({mode}): {status} "
                             f"{len(rows)} vs {ref.status} {len(ref)}")
        xy = np.array([(r[1], r[2]) for r in rows])
        worst = max(worst, float(np.max(np.abs(xy - np.column_stack([ref["x"], ref["y"]])))))
    if worst > 1e-9:
        raise SystemExit(f"plain loop positions differ from Scenario.run by {worst:.3g}")
    return worst


def interleaved(fns: dict[str, Callable[[], object]],
                repeats: int) -> dict[str, dict[str, list[float]]]:
    """Wall and CPU times of each callable, alternating each round, gc off while timing."""
    out: dict[str, dict[str, list[float]]] = {k: {"wall": [], "cpu": []} for k in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            gc.collect()
            gc.disable()
            try:
                c0, t0 = time.process_time(), time.perf_counter()
                fn()
                t1, c1 = time.perf_counter(), time.process_time()
            finally:
                gc.enable()
            out[name]["wall"].append(t1 - t0)
            out[name]["cpu"].append(c1 - c0)
    return out


def numpy_fma_rate(shape: tuple[int, int], reps: int = 200) -> float:
    """numpy's flop rate on a multiply-add chain x = a * x + b over arrays of `shape`
    (out= buffers, no allocation): 2 flops per element per link."""
    rng = np.random.default_rng(0)
    a = rng.uniform(0.5, 1.0, shape)
    b = rng.uniform(-1.0, 1.0, shape)
    x = rng.uniform(-1.0, 1.0, shape)
    t = np.empty(shape)
    t0 = time.perf_counter()
    for _ in range(reps):
        np.multiply(a, x, out=t)
        np.add(t, b, out=x)
    return 2.0 * a.size * reps / (time.perf_counter() - t0)


def machine() -> dict[str, Any]:
    cpu = cpu_model()
    commit = git_commit(ROOT)
    return {"cpu_model": cpu, "cpu_count": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "platform": platform.platform(),
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
            "loadavg_at_start": list(os.getloadavg()), "git_commit": commit,
            "numpy_trig_vs_math": trig_matches_math(20_000)}


def steps_of(runs: list[Any]) -> int:
    return sum((len(r) - 1) if hasattr(r, "columns") else r.steps for r in runs)


def bench_mode(scs: list[Scenario], few: list[Scenario], mode: str,
               repeats: int) -> dict[str, Any]:
    """Agreement (untimed), then interleaved timings of batch, single and plain Python."""
    refs = [sc.run(mode=mode) for sc in few]
    sim = BatchSimulator(scs, mode)
    runs = sim.run()
    worst = 0.0
    for ref, got in zip(refs, runs[:len(refs)], strict=True):
        if ref.status != got.status or len(ref) != len(got):
            raise SystemExit(f"batch disagrees with Scenario.run ({mode})")
        worst = max(worst, float(np.max(np.abs(ref["x"] - got["x"]))),
                    float(np.max(np.abs(ref["y"] - got["y"]))))
    plain_worst = check_plain(few, mode)
    flops = sim.flop_estimate()
    stats = dict(sim.stats)
    batch_steps = steps_of(runs)
    plains = [PlainWorld(sc) for sc in few]
    few_steps = steps_of(refs)
    q, n = sim.worlds.reach2.shape
    rate_box: list[float] = []
    rate_1d: list[float] = []
    # The plain loop's rule selection alone, over the states of its runs (the batch uses
    # neighbour lists and stability balls there, the plain loop scans as the core does).
    states = [(p, r[1], r[2]) for p in plains for r in plain_run(p, mode)[1][::7]]
    loops: list[float] = []

    def batch() -> None:
        sim = BatchSimulator(scs, mode)
        sim.run()
        loops.append(sim.timings["loop_s"])

    times = interleaved({
        "batch_construct": lambda: BatchSimulator(scs, mode),
        "batch": batch,
        "batch_summaries": lambda: BatchSimulator(scs, mode).run(summaries=True),
        "single": lambda: [sc.run(mode=mode) for sc in few],
        "plain_python": lambda: [plain_run(p, mode) for p in plains],
        "numpy_fma": lambda: rate_box.append(numpy_fma_rate((q, n), reps=3000)),
        "numpy_fma_1d": lambda: rate_1d.append(numpy_fma_rate((1, n), reps=30000)),
        "plain_select": lambda: [plain_select(p, sx, sy) for p, sx, sy in states],
    }, repeats)
    med = {k: statistics.median(v["wall"]) for k, v in times.items()}
    cpu = {k: statistics.median(v["cpu"]) for k, v in times.items()}
    rate = {
        "batch": batch_steps / med["batch"],
        "batch_summaries": batch_steps / med["batch_summaries"],
        "single": few_steps / med["single"],
        "plain_python": few_steps / med["plain_python"],
    }
    rate["batch_run_only"] = batch_steps / (med["batch"] - med["batch_construct"])
    loop = statistics.median(loops)
    rate["batch_loop_only"] = batch_steps / loop
    kernel_rate = flops / loop
    numpy_rate = statistics.median(rate_box)
    numpy_best = max(rate_box)
    by_status: dict[str, int] = {}
    for r in runs:
        by_status[r.status] = by_status.get(r.status, 0) + 1
    return {
        "worlds": len(scs), "single_worlds": len(few), "scenario_steps_batch": batch_steps,
        "scenario_steps_single": few_steps, "statuses": by_status,
        "agreement": {"max_position_difference_batch_vs_single": worst,
                      "max_position_difference_plain_vs_single": plain_worst,
                      "worlds_compared": len(few)},
        "wall_s_median": {**med, "batch_loop": loop}, "cpu_s_median": cpu,
        "wall_s_all": {k: v["wall"] for k, v in times.items()},
        "scenario_steps_per_s": rate,
        "us_per_scenario_step": {k: 1e6 / v for k, v in rate.items()},
        "plain_python_select_us_per_call": 1e6 * med["plain_select"] / len(states),
        "kernel": {"flops_estimate": flops, "flops_per_scenario_step": flops / batch_steps,
                   "flop_rate": kernel_rate,
                   "flop_rate_timed_over": "the integration loop (BatchSimulator.timings"
                                           "['loop_s']: no construction, no output assembly)",
                   "numpy_fma_rate": numpy_rate, "numpy_fma_rate_best": numpy_best,
                   "numpy_fma_rates_all": rate_box,
                   "numpy_fma_shape": [q, n],
                   "numpy_fma_rate_per_world_vectors": statistics.median(rate_1d),
                   "numpy_fma_rate_per_world_vectors_note": "the same chain over (worlds,) "
                   "arrays, where numpy's per-call cost dominates (information)",
                   "stats": stats},
        "ratios": {
            "batch_vs_plain_python": rate["batch"] / rate["plain_python"],
            "batch_run_only_vs_plain_python": rate["batch_run_only"] / rate["plain_python"],
            "batch_loop_only_vs_plain_python": rate["batch_loop_only"] / rate["plain_python"],
            "batch_vs_single": rate["batch"] / rate["single"],
            "batch_summaries_vs_plain_python": rate["batch_summaries"] / rate["plain_python"],
            "numpy_fma_rate_over_kernel_rate": numpy_rate / kernel_rate,
            "numpy_best_fma_rate_over_kernel_rate": numpy_best / kernel_rate,
            "batch_cpu_over_wall": cpu["batch"] / med["batch"],
        },
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--single", type=int, default=10, help="worlds timed one at a time")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="200 worlds, 100 steps, 3 repeats")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    if args.quick:
        args.worlds, args.steps, args.repeats = 200, 100, 3
    info = machine()
    t0 = time.perf_counter()
    scs = worlds(args.worlds, args.steps)
    few = scs[:args.single]
    modes = {mode: bench_mode(scs, few, mode, args.repeats) for mode in ("paper", "safe")}
    targets = {}
    for mode, r in modes.items():
        ratio = r["ratios"]["batch_vs_plain_python"]
        targets[f"{mode}_batch_vs_plain_python"] = {
            "value": ratio, "bound": TARGET_PLAIN, "op": ">=",
            "verdict": "PASS" if ratio >= TARGET_PLAIN else "MISS"}
        for key, label in (("numpy_fma_rate_over_kernel_rate", "numpy_rate"),
                           ("numpy_best_fma_rate_over_kernel_rate", "numpy_best_rate")):
            ratio = r["ratios"][key]
            targets[f"{mode}_{label}_over_kernel_rate"] = {
                "value": ratio, "bound": TARGET_NUMPY, "op": "<=",
                "verdict": "PASS" if ratio <= TARGET_NUMPY else "MISS"}
    results = {
        "benchmark": "bench/bench_batch.py" + (" --quick" if args.quick else ""),
        "method": "medians of interleaved repeats in one process (gc off while timing); "
                  "scenario-steps = output steps of dt summed over worlds; batch over all "
                  "worlds, Scenario.run and the plain-Python loop over the first --single "
                  "worlds; one thread (numpy ufuncs, no BLAS); kernel flops estimated from "
                  "BatchSimulator.stats x batch.FLOPS; numpy's rate on x = a * x + b over "
                  "(obstacles, worlds) arrays, timed in the same rounds",
        "worlds": {"scenario": str(SCENARIO.relative_to(ROOT)), "count": args.worlds,
                   "steps": args.steps, "landmarks": 40, "obstacles": 15,
                   "seeds": "landmarks 1.., obstacles 10001.."},
        "machine": info, "targets": targets, "modes": modes,
        "bench_wall_s": time.perf_counter() - t0,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")

    print(f"{info['cpu_model']}, {info['cpu_count']} cores, python {info['python']}, numpy "
          f"{info['numpy']}; load at start {info['loadavg_at_start'][0]:.2f}")
    print(f"{args.worlds} 8.2-like worlds (40 landmarks, 15 obstacles), {args.steps} steps of "
          f"dt = 0.01; medians of {args.repeats} interleaved repeats")
    print(f"{'mode':<7}{'what':<18}{'steps/s':>12}{'us/step':>10}{'x plain':>9}{'x single':>10}")
    for mode, r in modes.items():
        for key in ("batch", "batch_run_only", "batch_loop_only", "batch_summaries", "single",
                    "plain_python"):
            v = r["scenario_steps_per_s"][key]
            print(f"{mode:<7}{key:<18}{v:>12.0f}{1e6 / v:>10.2f}"
                  f"{v / r['scenario_steps_per_s']['plain_python']:>9.1f}"
                  f"{v / r['scenario_steps_per_s']['single']:>10.1f}")
        k = r["kernel"]
        shape = tuple(k["numpy_fma_shape"])
        n = shape[1]
        agree = r["agreement"]
        print(f"{'':<7}plain Python's select: {r['plain_python_select_us_per_call']:.2f} us of its "
              f"{r['us_per_scenario_step']['plain_python']:.2f} us step")
        print(f"{mode:<7}kernel {k['flops_per_scenario_step']:.0f} flops/step at "
              f"{k['flop_rate'] / 1e9:.2f} Gflop/s; numpy x = a x + b on {shape}: "
              f"{k['numpy_fma_rate'] / 1e9:.2f} Gflop/s (best {k['numpy_fma_rate_best'] / 1e9:.2f}"
              f"; on ({n},): "
              f"{k['numpy_fma_rate_per_world_vectors'] / 1e9:.2f}); cpu/wall "
              f"{r['ratios']['batch_cpu_over_wall']:.2f}")
        print(f"{'':<7}largest position difference against Scenario.run: batch "
              f"{agree['max_position_difference_batch_vs_single']:.1e}, plain Python "
              f"{agree['max_position_difference_plain_vs_single']:.1e}; statuses "
              f"{r['statuses']}")
    print(f"{'target':<44}{'value':>8}{'bound':>9}  verdict")
    for name, tgt in targets.items():
        print(f"{name:<44}{tgt['value']:>8.2f}{tgt['op'] + format(tgt['bound'], 'g'):>9}  "
              f"{tgt['verdict']}")
    print(f"wrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
