# SPDX-License-Identifier: Apache-2.0
"""The batch simulator (`lbcs_ros.core.batch`) gives the single-world runs.

- Agreement: 20 random worlds per family (detection: 8.2-like point mass, 9.4-like car with
  the paper's and the feasible steering law; hierarchical: 7.2-like point mass and
  9.3-like car, both laws, positions perturbed), each in paper, safe and sampled mode,
  batched against `Scenario.run`: the same statuses, step counts, collisions and stalls,
  every step's x, y, theta, v, w, subsystem and landmark within 1e-9 (in fact
  bit-identical), the other columns (computed with x * x / sqrt / np.arctan where the
  core uses ** 2 / math.hypot / math.atan) to 1e-12 relative.
- Discrete decisions at their thresholds: the batch's rule selection equals the core's
  at points on the detection region's edges and the hierarchical thresholds.
- Padding: a world alone and in a batch with bigger worlds gives identical numbers.
- Mixed statuses in one batch; `simulate_many` grouping, order, escape fallback, summaries.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import pytest

from lbcs_ros.core import load_scenario
from lbcs_ros.core.batch import (
    BatchSimulator,
    RunSummary,
    simulate_many,
    summarize_run,
    trig_matches_math,
)
from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.integration import MODES
from lbcs_ros.core.potentials import SCALAR_MAX_OBSTACLES
from lbcs_ros.core.record import COLUMNS, Run
from lbcs_ros.core.scenario import Scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"
WORLDS = 20
EXACT = ("x", "y", "theta", "v", "w", "subsystem", "landmark")
ROUNDED = ("t", "steering_angle", "lyapunov", "clearance")


def reseeded(name: str, count: int, t_final: float, extra: dict | None = None) -> list[Scenario]:
    """`count` worlds of a random-world scenario with fresh landmark and obstacle seeds."""
    out: list[Scenario] = []
    seed = 0
    while len(out) < count:
        seed += 1
        ov = {"landmarks.random.seed": 7000 + seed, "obstacles.random.seed": 9000 + seed,
              "integration.t_final": t_final, **(extra or {})}
        try:
            out.append(load_scenario(SCENARIOS / name, ov))
        except ScenarioError:
            continue
    return out


def perturbed(name: str, count: int, scale: float, t_final: float, seed: int,
              extra: dict | None = None) -> list[Scenario]:
    """`count` copies of a hand-placed world with landmarks, obstacles and the start
    heading perturbed (redrawn until the scenario is valid)."""
    base = load_scenario(SCENARIOS / name).to_mapping()
    rng = np.random.default_rng(seed)
    out: list[Scenario] = []
    while len(out) < count:
        data = dict(base)
        data["landmarks"] = (np.asarray(base["landmarks"])
                             + np.c_[rng.uniform(-scale, scale, (len(base["landmarks"]), 2)),
                                     np.zeros(len(base["landmarks"]))]).tolist()
        data["obstacles"] = (np.asarray(base["obstacles"])
                             + np.c_[rng.uniform(-scale, scale, (len(base["obstacles"]), 2)),
                                     np.zeros(len(base["obstacles"]))]).tolist()
        data["start"] = [base["start"][0], base["start"][1], float(rng.uniform(-math.pi,
                                                                               math.pi))]
        ov = {"integration.t_final": t_final, **(extra or {})}
        try:
            out.append(parse_scenario(data, ov, source=name))
        except ScenarioError:
            continue
    return out


FAMILIES = {
    "detection_point_mass": lambda: reseeded("example_8_2.yaml", WORLDS, 12.0),
    "detection_car": lambda: reseeded("example_9_4.yaml", WORLDS, 60.0),
    "detection_car_feasible": lambda: reseeded("example_9_4.yaml", WORLDS, 60.0,
                                               {"car.steering": "feasible"}),
    "hierarchical_point_mass": lambda: perturbed("example_7_2.yaml", WORLDS, 0.02, 120.0, 1),
    "hierarchical_car": lambda: perturbed("example_9_3.yaml", WORLDS, 1.0, 80.0, 2),
    "hierarchical_car_feasible": lambda: perturbed("example_9_3.yaml", WORLDS, 1.0, 80.0, 3,
                                                   {"car.steering": "feasible"}),
}
_CACHE: dict[str, list[Scenario]] = {}


def family(name: str) -> list[Scenario]:
    if name not in _CACHE:
        _CACHE[name] = FAMILIES[name]()
    return _CACHE[name]


def compare(ref: Run, got: Run) -> dict[str, float]:
    """Assert the batch run `got` equals the single-world `ref`; the largest differences."""
    assert got.status == ref.status
    assert len(got) == len(ref)
    assert got.mode == ref.mode and got.dt == ref.dt
    for a, b in ((ref.collision, got.collision), (ref.stall, got.stall)):
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            fa, fb = dataclasses.astuple(a), dataclasses.astuple(b)
            assert fa[0] == fb[0] and fa[3:] == fb[3:]  # t, and the obstacle / p, landmark
            for u, v in zip(fa[1:3], fb[1:3], strict=True):  # x, y (equal when bit-identical)
                assert abs(u - v) <= 1e-9 * max(1.0, abs(u))
    assert got.world == ref.world
    diffs: dict[str, float] = {}
    for c in COLUMNS:
        a, b = ref[c], got[c]
        assert a.dtype == b.dtype, c
        assert np.array_equal(np.isnan(a.astype(float)), np.isnan(b.astype(float))), c
        fin = np.isfinite(a.astype(float))
        assert np.array_equal(fin, np.isfinite(b.astype(float))), c
        d = np.abs(a[fin].astype(float) - b[fin].astype(float))
        diffs[c] = float(d.max()) if d.size else 0.0
        if c in EXACT:
            assert diffs[c] <= 1e-9, (c, diffs[c])
        else:
            scale = max(1.0, float(np.max(np.abs(a[fin])))) if fin.any() else 1.0
            assert diffs[c] <= 1e-12 * scale, (c, diffs[c])
    return diffs


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", list(FAMILIES))
def test_agreement_with_single_world(name: str, mode: str) -> None:
    scs = family(name)
    t0 = time.perf_counter()
    refs = [sc.run(mode=mode) for sc in scs]
    t1 = time.perf_counter()
    sim = BatchSimulator(scs, mode)
    runs = sim.run()
    t2 = time.perf_counter()
    worst: dict[str, float] = {}
    for ref, got in zip(refs, runs, strict=True):
        for c, d in compare(ref, got).items():
            worst[c] = max(worst.get(c, 0.0), d)
    statuses = sorted({r.status for r in refs})
    steps = sum(len(r) - 1 for r in refs)
    fallbacks = {k: v for k, v in sim.stats.items() if k.startswith("fallback")}
    print(f"\n{name} {mode}: {len(scs)} worlds, {steps} steps, statuses {statuses}; "
          f"single {t1 - t0:.2f} s, batch {t2 - t1:.2f} s; largest differences "
          + ", ".join(f"{c} {d:.1e}" for c, d in worst.items() if d)
          + f"; decisions handed to the core {fallbacks} of {sim.stats['select']} selects")
    # Positions and commands are bit-identical (the module's claim), not merely close.
    assert all(worst[c] == 0.0 for c in EXACT), worst
    assert all(r.collision == g.collision and r.stall == g.stall
               for r, g in zip(refs, runs, strict=True))


@pytest.mark.parametrize("mode", ["paper", "safe"])
def test_agreement_beyond_the_core_scalar_loops(mode: str) -> None:
    """From `SCALAR_MAX_OBSTACLES` obstacles on, the core sums with numpy (pairwise, BLAS
    dot) and the batch in obstacle order: the same statuses and steps, positions to
    rounding (not bit-identical; 1e-13 measured)."""
    scs = reseeded("example_8_2.yaml", 6, 12.0, {"obstacles.random.count": 50,
                                                 "obstacles.random.radius": [0.3, 0.6]})
    assert all(len(sc.obstacles) >= SCALAR_MAX_OBSTACLES for sc in scs)
    worst = 0.0
    for ref, got in zip([sc.run(mode=mode) for sc in scs], BatchSimulator(scs, mode).run(),
                        strict=True):
        diffs = compare(ref, got)
        worst = max(worst, diffs["x"], diffs["y"])
    print(f"\n50 obstacles, {mode}: largest position difference {worst:.1e}")


def test_trig_of_this_machine() -> None:
    """The car's bit-identity rests on numpy's sin/cos being libm's here (reported)."""
    counts = trig_matches_math(20_000)
    print(f"\nnumpy vs math, differing floats of {counts['samples']}: {counts}")
    assert counts["sin"] == 0 and counts["cos"] == 0


# --- decisions at their thresholds ----------------------------------------------------------


def test_detection_select_on_region_edges() -> None:
    """At points on the range circle, the sector's edges, the line d_p = |x - U| and on
    landmarks themselves, the batch's selection is the core's (`DetectionRule.select`)."""
    sc = family("detection_point_mass")[0]
    sim = BatchSimulator([sc], "paper")
    rule = sim.system(0).rule
    assert sc.detection is not None
    r, psi = sc.detection.range_, sc.detection.half_angle
    tx, ty = sc.target
    rng = np.random.default_rng(4)
    xs, ys = [], []
    for lx, ly in rule.positions.tolist():
        for _ in range(6):
            # on the range circle about the landmark, and on the sector's edges
            a = rng.uniform(-math.pi, math.pi)
            xs.append(lx + r * math.cos(a))
            ys.append(ly + r * math.sin(a))
            d = rng.uniform(0.1, r)
            x0 = lx - d * math.cos(a)
            y0 = ly - d * math.sin(a)
            phi = math.atan2(ty - y0, tx - x0)
            for edge in (psi, -psi):
                xs.append(lx - d * math.cos(phi + edge))
                ys.append(ly - d * math.sin(phi + edge))
        xs.append(lx)
        ys.append(ly)
        # on the circle |x - U| = d_p
        dp = math.hypot(lx - tx, ly - ty)
        a = rng.uniform(-math.pi, math.pi)
        xs.append(tx + dp * math.cos(a))
        ys.append(ty + dp * math.sin(a))
    xs += rng.uniform(-5.0, 35.0, 2000).tolist()
    ys += rng.uniform(-5.0, 35.0, 2000).tolist()
    x, y = np.array(xs), np.array(ys)
    worlds = sim.worlds.take(np.zeros(x.size, np.intp))
    with np.errstate(all="ignore"):  # as in BatchSimulator.run
        sub = sim._select(worlds, x, y)
    for j in range(x.size):
        core = rule.select(xs[j], ys[j])
        assert (int(sub.p[j]), int(sub.lid[j]), float(sub.alpha[j])) == (
            core.p, core.landmark, core.alpha), (xs[j], ys[j])
    print(f"\n{x.size} points, {sim.stats['fallback_select']} decided by the core")
    assert sim.stats["fallback_select"] > 0  # the edges were met


def test_detection_select_along_random_walks() -> None:
    """Along random walks (steps from 1e-6 to 1), where the batch reuses a selection while
    the world stays in its ball and remakes neighbour lists as it goes: every selection is
    the core's."""
    scs = family("detection_point_mass")
    sim = BatchSimulator(scs, "paper")
    rng = np.random.default_rng(6)
    worlds = sim.worlds
    x = worlds.x_start.copy()
    y = worlds.y_start.copy()
    rules = [sim.system(i).rule for i in range(len(scs))]
    for _ in range(600):
        step = 10.0 ** rng.uniform(-6.0, 0.0, x.size)
        a = rng.uniform(-math.pi, math.pi, x.size)
        x = np.clip(x + step * np.cos(a), -2.0, 32.0)
        y = np.clip(y + step * np.sin(a), -2.0, 32.0)
        with np.errstate(all="ignore"):
            sub = sim._select(worlds, x, y)
        for j, rule in enumerate(rules):
            core = rule.select(float(x[j]), float(y[j]))
            assert (int(sub.p[j]), int(sub.lid[j]), float(sub.alpha[j]),
                    float(sub.lx[j]), float(sub.ly[j])) == (
                core.p, core.landmark, core.alpha, core.xl, core.yl)
    computed = sim.stats["select_computed"] / sim.stats["select"]
    print(f"\nselections computed anew: {computed:.0%}; lists remade "
          f"{sim.stats['neighbour_lists']}; decided by the core {sim.stats['fallback_select']}")
    assert computed < 0.9  # the balls were used


def test_hierarchical_select_on_thresholds() -> None:
    sc = family("hierarchical_car")[0]
    sim = BatchSimulator([sc], "paper")
    rule = sim.system(0).rule
    rng = np.random.default_rng(5)
    xs, ys = [], []
    for d in [*rule.thresholds, 0.0]:
        for a in rng.uniform(-math.pi, math.pi, 20):
            xs.append(rule.x0 + d * math.cos(a))
            ys.append(rule.y0 + d * math.sin(a))
    xs += rng.uniform(-10.0, 40.0, 500).tolist()
    ys += rng.uniform(-10.0, 40.0, 500).tolist()
    x, y = np.array(xs), np.array(ys)
    with np.errstate(all="ignore"):
        sub = sim._select(sim.worlds.take(np.zeros(x.size, np.intp)), x, y)
    for j in range(x.size):
        core = rule.select(xs[j], ys[j])
        assert (int(sub.p[j]), int(sub.lid[j]), float(sub.alpha[j])) == (
            core.p, core.landmark, core.alpha)
    assert sim.stats["fallback_select"] > 0


# --- padding ---------------------------------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_padding_changes_nothing(mode: str) -> None:
    """A world alone and in a batch with worlds of more landmarks and obstacles."""
    small = load_scenario(SCENARIOS / "example_8_2.yaml", {
        "landmarks.random.count": 12, "obstacles.random.count": 4,
        "integration.t_final": 10.0})
    big = reseeded("example_8_2.yaml", 3, 10.0, {"landmarks.random.count": 60,
                                                 "obstacles.random.count": 25})
    alone = BatchSimulator([small], mode).run()[0]
    batch = BatchSimulator([big[0], small, *big[1:]], mode).run()[1]
    assert alone.status == batch.status and len(alone) == len(batch)
    for c in COLUMNS:
        assert np.array_equal(alone[c], batch[c], equal_nan=True), c
    compare(small.run(mode=mode), alone)


def test_padding_hierarchical() -> None:
    """Hierarchical worlds with 0 and 3 landmarks, 3 and 6 obstacles, in one batch."""
    lm = load_scenario(SCENARIOS / "local_minimum.yaml",
                       {"integration.dt": 0.1, "target.position": [5.0, 15.0]})
    other = load_scenario(SCENARIOS / "example_7_2.yaml", {"integration.t_final": 30.0})
    alone = BatchSimulator([lm], "safe").run()[0]
    both = BatchSimulator([other, lm], "safe").run()
    for c in COLUMNS:
        assert np.array_equal(alone[c], both[1][c], equal_nan=True), c
    compare(lm.run(mode="safe"), alone)
    compare(other.run(mode="safe"), both[0])


# --- statuses, grouping, summaries -------------------------------------------------------


def mixed_worlds() -> list[Scenario]:
    """Point mass, hierarchical rule, dt = 0.1: one collides, one reaches, one times out,
    one stalls (in paper mode)."""
    return [
        load_scenario(SCENARIOS / "example_7_2.yaml"),                          # collision
        load_scenario(SCENARIOS / "local_minimum.yaml",
                      {"integration.dt": 0.1, "target.position": [0.0, 20.0]}),  # reached
        load_scenario(SCENARIOS / "example_6_1.yaml", {"integration.t_final": 100.0}),
        load_scenario(SCENARIOS / "local_minimum.yaml", {"integration.dt": 0.1}),  # stalled
    ]


def test_mixed_statuses_in_one_batch() -> None:
    scs = mixed_worlds()
    runs = BatchSimulator(scs, "paper").run()
    assert [r.status for r in runs] == ["collision", "reached", "timeout", "stalled"]
    for sc, run in zip(scs, runs, strict=True):
        compare(sc.run(mode="paper"), run)
    assert runs[0].collision is not None and runs[3].stall is not None


def test_mixed_statuses_safe_mode() -> None:
    """Safe mode, where each world keeps its own clock: one underflows (it starts 1e-9
    outside an obstacle's reach, so even dt / 2**40 moves too far), one reaches, one
    times out, one stalls, and 7.2 (which collides in paper mode) passes its obstacles."""
    under = load_scenario(SCENARIOS / "local_minimum.yaml", {
        "integration.dt": 0.1, "start": [10.0 - 2.3 - 1e-9, 0.0, 0.0],
        "target.position": [0.0, 0.0]})
    scs = [under, *mixed_worlds()]
    runs = BatchSimulator(scs, "safe").run()
    assert [r.status for r in runs] == ["step_underflow", "reached", "reached", "timeout",
                                        "stalled"]
    for sc, run in zip(scs, runs, strict=True):
        compare(sc.run(mode="safe"), run)


def test_simulate_many_groups_and_keeps_order() -> None:
    """Mixed models, rules and modes (one with the escape enabled): the runs of
    `Scenario.run`, in the order given."""
    det = reseeded("example_8_2.yaml", 2, 3.0)
    car = reseeded("example_9_4.yaml", 2, 20.0)
    hier = mixed_worlds()
    escape = load_scenario(SCENARIOS / "local_minimum.yaml",
                           {"escape.enabled": True, "integration.t_final": 60.0})
    safe_file = load_scenario(SCENARIOS / "example_7_2.yaml", {"integration.t_final": 20.0})
    scs = [det[0], hier[0], car[0], escape, det[1], hier[3], car[1], safe_file, hier[1]]
    runs = simulate_many(scs)
    for sc, run in zip(scs, runs, strict=True):
        ref = sc.run()
        compare(ref, run)
        assert run.notes == ref.notes  # the escape's virtual landmarks, for the one alone
    paper = simulate_many(scs, mode="paper", batch_size=2)
    for sc, run in zip(scs, paper, strict=True):
        compare(sc.run(mode="paper"), run)


def test_batch_refuses_mixed_worlds_and_escape() -> None:
    det = reseeded("example_8_2.yaml", 1, 3.0)[0]
    car = reseeded("example_9_4.yaml", 1, 20.0)[0]
    with pytest.raises(ValueError, match="share"):
        BatchSimulator([det, car])
    escape = load_scenario(SCENARIOS / "local_minimum.yaml", {"escape.enabled": True})
    with pytest.raises(ValueError, match="escape"):
        BatchSimulator([escape])


def test_summaries() -> None:
    scs = [*mixed_worlds(), *mixed_worlds()[:2]]
    full = BatchSimulator(scs, "safe").run()
    short = BatchSimulator(scs, "safe").run(summaries=True)
    for run, s in zip(full, short, strict=True):
        assert isinstance(s, RunSummary)
        ref = summarize_run(run)
        assert (s.status, s.steps, s.final_state, s.collision, s.stall) == (
            ref.status, ref.steps, ref.final_state, ref.collision, ref.stall)
        for key, value in ref.summary.items():
            got = s.summary[key]
            if isinstance(value, float) and math.isfinite(value):
                assert got == pytest.approx(value, rel=1e-12, abs=1e-12), key
            elif isinstance(value, float):
                assert (math.isnan(got) and math.isnan(value)) or got == value, key
            else:
                assert got == value, key
