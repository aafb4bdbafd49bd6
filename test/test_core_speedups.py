# SPDX-License-Identifier: Apache-2.0
"""The core's speed-ups keep its results.

- P1, `DetectionRule.select` (sorted candidates, bisection, first hit): the same subsystem
  as the mask of Def. 8.1 and the argmin of rule (39), bit for bit, at random and boundary
  points.
- P2, the obstacle sums of (24)-(25) and (28)-(29): the scalar loops and the numpy code
  agree to 1e-12 relative at random points for 0, 1, 15 and 60 obstacles.
- P3, RK4 with k1 reused and the obstacle terms shared per state: runs bit-identical to
  the frozen core in `bench/core_before` given the same field and rule, and every example
  keeps its status and step count in every mode.
"""

from __future__ import annotations

import dataclasses
import importlib
import itertools
import math
import sys
from dataclasses import astuple
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lbcs_ros.core import load_scenario
from lbcs_ros.core.integration import (
    MODES,
    Integrator,
    rk4_step,
    segment_hits_loop,
    segment_hits_numpy,
    simulate,
)
from lbcs_ros.core.potentials import NO_LANDMARK, LyapunovField, Subsystem
from lbcs_ros.core.record import COLUMNS, Run, RunBuilder
from lbcs_ros.core.scenario import Scenario
from lbcs_ros.core.switching import DetectionRegion, DetectionRule, _wrap, wrap_angle
from lbcs_ros.core.system import System

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "config" / "scenarios").glob("example_*.yaml"))
coord = st.floats(-40.0, 40.0, allow_nan=False)


def before(module: str) -> ModuleType:
    """A module of the frozen pre-speed-up core (bench/core_before)."""
    bench = str(ROOT / "bench")
    if bench not in sys.path:
        sys.path.insert(0, bench)
    return importlib.import_module(f"core_before.{module}")


# --- P1: the detection rule -----------------------------------------------------------------


def reference_select(rule: DetectionRule, x: float, y: float) -> Subsystem:
    """Rule (39) read literally: the detected landmark (mask of Def. 8.1) of least d_p."""
    mask = rule.detected(x, y)
    if not mask.any():
        return NO_LANDMARK
    ids = np.flatnonzero(mask)
    return rule.subsystem_of(int(ids[np.argmin(rule.to_target[ids])]))


@st.composite
def worlds(draw: st.DrawFn) -> DetectionRule:
    n = draw(st.integers(0, 25))
    target = (draw(st.floats(-10, 10)), draw(st.floats(-10, 10)))
    pts = [(draw(st.floats(-15, 15)), draw(st.floats(-15, 15))) for _ in range(n)]
    # Ties in d_p: mirror some landmarks through the target.
    for i in range(draw(st.integers(0, min(n, 5)))):
        pts.append((2 * target[0] - pts[i][0], 2 * target[1] - pts[i][1]))
    region = DetectionRegion(draw(st.floats(0.5, 12.0)), draw(st.floats(0.05, math.pi)))
    return DetectionRule(np.array(pts, dtype=float).reshape(-1, 2), target, region, 0.1)


@settings(max_examples=300, deadline=None)
@given(worlds(), coord, coord)
def test_select_matches_the_mask_at_random_points(rule: DetectionRule, x: float,
                                                  y: float) -> None:
    assert rule.select(x, y) == reference_select(rule, x, y)


def sector_edge(rule: DetectionRule, lm: int, rho: float, lo: float, hi: float,
                side: float) -> tuple[float, float] | None:
    """A robot at distance rho from landmark `lm` on the edge Psi - Phi = side * psi of its
    sector (bisection down to adjacent floats), or None if [lo, hi] brackets no edge."""
    xl, yl = rule.positions[lm]
    tx, ty = rule.target

    def excess(theta: float) -> bool:
        x, y = xl - rho * math.cos(theta), yl - rho * math.sin(theta)
        return side * wrap_angle(theta - math.atan2(ty - y, tx - x)) > rule.region.half_angle

    if excess(lo) == excess(hi):
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if excess(mid) == excess(lo) else (lo, mid)
    return xl - rho * math.cos(lo), yl - rho * math.sin(lo)


@settings(max_examples=150, deadline=None)
@given(worlds(), st.integers(0, 30), st.floats(-math.pi, math.pi), st.integers(-3, 3),
       st.floats(0.05, 1.0))
def test_select_matches_the_mask_on_the_region_boundaries(
        rule: DetectionRule, which: int, angle: float, ulps: int, frac: float) -> None:
    """Robots on the edges of a landmark's region, give or take a few ulps: where
    math.hypot / math.atan2 and numpy's hypot / arctan2 may round differently."""
    lm = which % len(rule.positions)
    xl, yl = rule.positions[lm]
    r = rule.region.range_
    for _ in range(abs(ulps)):
        r = math.nextafter(r, math.copysign(math.inf, ulps))
    points = [(xl - r * math.cos(angle), yl - r * math.sin(angle))]  # condition 2's circle
    d_p = float(rule.to_target[lm])  # condition 3's circle about the target
    points.append((rule.target[0] + d_p * math.cos(angle),
                   rule.target[1] + d_p * math.sin(angle)))
    grid = np.linspace(-math.pi, math.pi, 33).tolist()
    for side in (1.0, -1.0):  # condition 1's two edges
        for lo, hi in itertools.pairwise(grid):
            edge = sector_edge(rule, lm, frac * rule.region.range_, lo, hi, side)
            if edge is not None:
                points.append(edge)
    for x, y in points:
        for step in (-1, 0, 1):
            xe = x if step == 0 else math.nextafter(x, step * math.inf)
            assert rule.select(xe, y) == reference_select(rule, xe, y)


def test_select_ties_take_the_lowest_id_and_nan_selects_nothing() -> None:
    # Both landmarks are detected from (0, 0) and equally far (hypot(22, 1)) from the target,
    # which is out of range: the lower id wins, whichever of the two it is.
    for pts in ([[8.0, 1.0], [8.0, -1.0]], [[8.0, -1.0], [8.0, 1.0]]):
        rule = DetectionRule(np.array(pts), (30.0, 0.0), DetectionRegion(9.0, math.pi / 2),
                             0.2)
        assert rule.select(0.0, 0.0) == Subsystem(p=1, landmark=0, alpha=0.2, xl=8.0,
                                                  yl=pts[0][1])
        assert rule.select(math.nan, 0.0) is NO_LANDMARK
        assert rule.select(0.0, math.inf) is NO_LANDMARK
    # A landmark at the robot's own position counts as inside the sector.
    rule = DetectionRule(np.array([[1.0, 1.0]]), (5.0, 5.0), DetectionRegion(2.0, 0.1), 0.2)
    assert rule.select(1.0, 1.0).landmark == 0


def test_select_matches_the_frozen_rule_along_the_examples() -> None:
    old = before("switching")
    for path in SCENARIOS:
        sc = load_scenario(path)
        if sc.rule != "detection":
            continue
        assert sc.detection is not None
        new = sc.build_system().rule
        frozen = old.DetectionRule(sc.landmarks[:, :2], sc.target, sc.detection, sc.gains.lam)
        rng = np.random.default_rng(0)
        for x, y in rng.uniform(-5.0, 45.0, (3000, 2)).tolist():
            assert astuple(new.select(x, y)) == astuple(frozen.select(x, y))


@settings(max_examples=500, deadline=None)
@given(st.one_of(st.floats(-100.0, 100.0),
                 st.sampled_from([math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 0.0, -0.0,
                                  math.nextafter(math.pi, 4.0),
                                  math.nextafter(-math.pi, -4.0)])))
def test_scalar_wrap_is_wrap_angle_bit_for_bit(angle: float) -> None:
    # Equal, -pi included: wrap_angle itself gives -pi just above pi (pi - a rounds).
    assert _wrap(angle) == wrap_angle(angle)


# --- P2: the obstacle sums ----------------------------------------------------------------


def field_with(q: int, seed: int) -> LyapunovField:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, 30.0, (q, 2))
    return LyapunovField((25.0, 25.0), 0.05, 0.1, centres, rng.uniform(0.3, 1.5, q),
                         rng.uniform(1e-4, 1e-2, q), 0.5)


FIELDS = {q: field_with(q, seed=q) for q in (0, 1, 15, 60)}


def sums_scale(field: LyapunovField, x: float, y: float) -> tuple[float, float, float]:
    """Sums of |terms| of (25), (28), (29): rounding is relative to these."""
    dx, dy = x - field.ox, y - field.oy
    w = np.abs(field.barriers(x, y))
    return (float(np.sum(field.beta / w)), float(np.sum(field.beta / w**2 * np.abs(dx))),
            float(np.sum(field.beta / w**2 * np.abs(dy))))


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(FIELDS)), st.floats(-5.0, 35.0), st.floats(-5.0, 35.0))
def test_loop_and_numpy_sums_agree(q: int, x: float, y: float) -> None:
    field = FIELDS[q]
    assume(q == 0 or float(np.min(np.abs(field.barriers(x, y)))) > 1e-9)
    loop, vec = field.gradient_sums_loop(x, y), field.gradient_sums_numpy(x, y)
    for a, b, scale in zip(loop, vec, sums_scale(field, x, y), strict=True):
        assert abs(a - b) <= 1e-12 * scale
    if q:
        t_loop, t_vec = field.obstacle_terms_loop(x, y), field.obstacle_terms_numpy(x, y)
        assert t_loop.outside == t_vec.outside
        assert abs(t_loop.clearance - t_vec.clearance) <= 1e-12 * max(1.0, abs(t_vec.clearance))
        assert abs(t_loop.inverse_sum - t_vec.inverse_sum) <= 1e-12 * sums_scale(field, x, y)[0]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(FIELDS)), st.floats(-5.0, 35.0), st.floats(-5.0, 35.0),
       st.floats(0.0, 1.0), st.floats(0.0, 30.0), st.floats(0.0, 30.0))
def test_gradient_and_value_agree_on_both_paths(q: int, x: float, y: float, alpha: float,
                                                xl: float, yl: float) -> None:
    """(25) and (28)-(29) with the loop sums against the numpy sums, 1e-12 relative."""
    field = FIELDS[q]
    assume(q == 0 or float(np.min(np.abs(field.barriers(x, y)))) > 1e-9)
    sub = Subsystem(p=1, landmark=0, alpha=alpha, xl=xl, yl=yl)
    other = dataclasses.replace  # noqa: F841  (keeps the import list honest below)
    results = []
    for scalar in (True, False):
        f = LyapunovField.__new__(LyapunovField)
        f.__dict__.update(field.__dict__)
        f._gradient_sums = f.gradient_sums_loop if scalar else f.gradient_sums_numpy
        f._terms = f.obstacle_terms_loop if scalar else f.obstacle_terms_numpy
        results.append((f.gradient(x, y, sub), f.value(x, y, sub)))
    (f1, g1), v1 = results[0]
    (f2, g2), v2 = results[1]
    h = 0.5 * ((x - 25.0) ** 2 + (y - 25.0) ** 2) + 0.01
    s_bw, s_x, s_y = sums_scale(field, x, y)
    landmark = alpha * h * (abs(x - xl) + abs(y - yl))
    coeff = 0.05 + alpha * 0.5 * ((x - xl) ** 2 + (y - yl) ** 2) + s_bw
    scale = landmark + coeff * (abs(x - 25.0) + abs(y - 25.0)) + h * (s_x + s_y)
    assert abs(f1 - f2) <= 1e-12 * scale and abs(g1 - g2) <= 1e-12 * scale
    assert abs(v1 - v2) <= 1e-12 * (abs(v2) + h * s_bw)


def test_loop_paths_fall_back_to_numpy_on_a_disk_edge_and_at_nan() -> None:
    # W_0 = 0 exactly at (1, 0): the loop would divide by zero; numpy gives inf.
    field = LyapunovField((5.0, 5.0), 0.1, 0.0, np.array([[0.0, 0.0], [9.0, 9.0]]),
                          np.array([0.5, 0.5]), np.array([0.01, 0.01]), 0.5)
    assert field.scalar
    with np.errstate(divide="ignore", invalid="ignore"):
        np.testing.assert_array_equal(field.gradient_sums_loop(1.0, 0.0),
                                      field.gradient_sums_numpy(1.0, 0.0))
        np.testing.assert_array_equal(field.obstacle_terms_loop(1.0, 0.0),
                                      field.obstacle_terms_numpy(1.0, 0.0))
        nan_terms = field.obstacle_terms(math.nan, 0.0)
    assert not nan_terms.outside and math.isnan(nan_terms.clearance)
    assert field.clearance(1.0, 0.0) == 0.0


def test_the_crossover_picks_the_path() -> None:
    assert FIELDS[15].scalar and not FIELDS[60].scalar
    assert FIELDS[0].obstacle_terms(1.0, 2.0) == (True, math.inf, 0.0)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([1, 15, 60]), coord, coord, coord, coord)
def test_segment_test_loop_matches_numpy(q: int, ax: float, ay: float, bx: float,
                                         by: float) -> None:
    field = FIELDS[q]
    a, b = (ax, ay, 0.0), (bx, by, 0.0)
    assert segment_hits_loop(field, a, b) == segment_hits_numpy(field, a, b)
    assert segment_hits_loop(field, a, a) == segment_hits_numpy(field, a, a)


# --- P3: k1 reuse and the shared obstacle terms -------------------------------------------


@settings(max_examples=200, deadline=None)
@given(st.floats(-5.0, 35.0), st.floats(-5.0, 35.0), st.floats(-3.0, 3.0),
       st.floats(1e-4, 0.2))
def test_rk4_step_with_k1_is_the_same_step(x: float, y: float, theta: float, h: float) -> None:
    system = load_scenario(SCENARIOS[-1]).build_system()  # the car of 9.4
    s = (x, y, theta)
    sub = system.select(s)

    def rates(q: tuple[float, float, float]) -> tuple[float, float, float]:
        return system.closed_loop(q, sub)

    assert rk4_step(rates, s, h, k1=rates(s)) == rk4_step(rates, s, h)


def test_step_ignores_a_command_it_did_not_compute() -> None:
    """k1 comes from `control` only for the objects `control` returned."""
    system = load_scenario(SCENARIOS[2]).build_system()
    for mode in ("paper", "safe"):
        integ = Integrator(system, mode, 0.01)
        s = (3.0, 2.0, 0.0)
        sub, control = integ.control(s)
        reused = integ.step(s, sub, control).state
        fresh = Integrator(system, mode, 0.01).step(s, sub, (99.0, -99.0)).state
        assert reused == fresh


def test_record_rows_are_the_same_with_shared_terms() -> None:
    system = load_scenario(SCENARIOS[2]).build_system()
    a, b = RunBuilder(system, "safe", 0.01), RunBuilder(system, "safe", 0.01)
    integ = Integrator(system, "safe", 0.01)
    for s in ((3.0, 2.0, 0.0), (10.0, 12.0, 0.0), (24.0, 24.5, 1.0)):
        sub, control = integ.control(s)
        a.add(0.0, s, sub, control)
        b.add(0.0, s, sub, control, integ.obstacle_terms(s))
        assert integ.obstacle_terms(s) == system.field.obstacle_terms(s[0], s[1])
    assert a.rows == b.rows


def frozen_system(sc: Scenario, field: bool, rule: bool) -> System:
    """`sc`'s system with the frozen field and/or rule."""
    system = sc.build_system()
    o = sc.obstacles
    if field:
        system = dataclasses.replace(system, field=before("potentials").LyapunovField(
            sc.target, sc.gains.gamma, sc.gains.epsilon, o[:, :2], o[:, 2],
            np.asarray(sc.gains.beta), sc.robot_radius))
    if rule:
        old = before("switching")
        if sc.rule == "hierarchical":
            frozen = old.HierarchicalRule(sc.start[:2], sc.landmarks[:, :2], sc.target,
                                          sc.gains.alpha)
        else:
            frozen = old.DetectionRule(sc.landmarks[:, :2], sc.target, sc.detection,
                                       sc.gains.lam)
        system = dataclasses.replace(system, rule=frozen)
    return system


def frozen_run(sc: Scenario, mode: str, field: bool, rule: bool) -> Run:
    i = sc.integration
    return before("integration").simulate(frozen_system(sc, field, rule), sc.start, i.dt,
                                          i.t_final, mode, i.safe_fraction, i.stop_at_target)


def identical(a: Run, b: Run) -> bool:
    ca, cb = a.collision, b.collision
    return (a.status == b.status and len(a) == len(b)
            and (ca is None) == (cb is None)
            and (ca is None or astuple(ca) == astuple(cb))
            and all(np.array_equal(a[c], b[c], equal_nan=True) for c in COLUMNS))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_examples_keep_their_results(path: Path) -> None:
    sc = load_scenario(path)
    for mode in MODES:
        new = sc.run(mode=mode)
        old = frozen_run(sc, mode, field=True, rule=True)
        # P1 alone (the new rule in the frozen field and integrator) is bit-identical.
        assert identical(frozen_run(sc, mode, field=True, rule=False), old)
        # P3 alone (the frozen integrator on the new field and rule) is bit-identical.
        assert identical(new, frozen_run(sc, mode, field=False, rule=False))
        # All of P1-P3: same status, steps and collision; differences at rounding level.
        assert new.status == old.status and len(new) == len(old)
        assert (new.collision is None) == (old.collision is None)
        if new.collision is not None:
            assert new.collision.obstacle == old.collision.obstacle
        assert float(np.max(np.hypot(new["x"] - old["x"], new["y"] - old["y"]))) <= 1e-12
        for c in ("lyapunov", "clearance"):
            finite = np.isfinite(old[c])
            assert np.array_equal(finite, np.isfinite(new[c]))
            assert np.array_equal(new[c][~finite], old[c][~finite])  # inf without obstacles
            if finite.any():
                scale = max(1.0, float(np.max(np.abs(old[c][finite]))))
                assert float(np.max(np.abs(new[c][finite] - old[c][finite]))) <= 1e-12 * scale


def test_simulate_accepts_systems_built_by_hand() -> None:
    """`simulate` only needs the System protocol: the frozen rule drives it as before."""
    sc = load_scenario(SCENARIOS[2])
    i = sc.integration
    a = simulate(frozen_system(sc, field=False, rule=True), sc.start, i.dt, i.t_final, "safe")
    assert identical(a, sc.run(mode="safe"))
