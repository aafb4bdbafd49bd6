# SPDX-License-Identifier: Apache-2.0
"""Landmarks from a planned path, and why the path-order rule reaches the target through them.

`lbcs_ros.planning.paths` finds a shortest collision-free path for the robot's disk (plus a
margin); this module places the landmarks along it and checks, at plan time, the
conditions under which the switched system of the paper (one subsystem L2p (25) per
landmark, `PathRule` choosing them in path order) really passes through every
one of them. A condition that does not hold is reported in `LandmarkPlan.violations`
(and by `lbcs simulate`), never silently accepted.

Why L2p falls between switches. While landmark p is active the closed loop is the
paper's subsystem p: L2p = gamma H + alpha_p V_p H + sum_k beta_k H / W_k (25) with a fixed
alpha_p and a fixed landmark, and the laws are (27) (point mass) or (43)/(46) (car). So
along the motion dL2p/dt = -(mu f^2 + varphi g^2) <= 0 (30) for the point mass and
-(1/kappa)(v^2 + eta^2 w^2 / 4) <= 0 for the car; the steering-feasible law keeps
dL/dt = -kappa A^2 - delta |A| - s kappa B^2 <= 0 (`controllers.feasible_steering_law`).
The rule only changes which L is in force, at a switch; it never changes the law between
switches, so the argument of the paper applies to each piece unchanged.

What makes every switch happen. Subsystem p is left when the robot comes within the
capture distance c of landmark p. L2p is bounded below and falls, so the robot tends to
the set where its gradient vanishes: a minimiser of L2p (a local minimum; a saddle is
unstable). The switch happens if the minimiser it tends to lies inside the capture disk.
At the landmark x = x_LMp the term alpha_p V_p vanishes with its gradient, so the gradient
there does not depend on alpha_p:

    grad L2p(x_LMp) = (gamma + S) (x_LMp - U) - H sum_k beta_k (x_LMp - o_k) / W_k^2,

with U the target, S = sum_k beta_k / W_k and H = |x_LMp - U|^2 / 2 + eps^2, all taken at
x_LMp. The Hessian there is about (alpha_p H + gamma + S) I, so one Newton step puts the
minimiser at an offset

    delta_p ~= |grad L2p(x_LMp)| / (alpha_p H + gamma + S)

from the landmark. Without obstacles, with D = |x_LMp - U|, this is
delta = gamma D / (alpha_p (D^2 / 2 + eps^2) + gamma): small for a far landmark, at most
about sqrt(gamma / (2 alpha_p)) (at D ~ sqrt(2 gamma / alpha_p)), and always less than D
(the exact minimiser lies on the segment from the landmark to the target, a root of
alpha d^3 - (3/2) alpha D d^2 + (alpha D^2 / 2 + alpha eps^2 + gamma) d - gamma D = 0 in the
offset d). The estimate holds while delta << D; when alpha D^2 / 2 is not large against
gamma (D^2 < 4 eps^2 + 4 gamma / alpha: one root only) L2p has no minimum near the landmark
at all, and the flow goes on to the target. Obstacles near
the landmark add their push, the last term. The condition is delta_p < c. `place_landmarks`
takes alpha_p = max(alpha, the alpha that gives delta_p = c / 2 by the estimate) (a larger
alpha_p pulls the minimiser in), then locates the minimiser numerically (damped Newton on
L2p from the landmark, `locate_minimiser`) and reports every landmark whose minimiser lies
outside the capture disk. Landmarks within c of the target are dropped: the target is the
last landmark, and its own L2p (V = R) has its minimum at the target.

A minimiser inside the disk is necessary, not sufficient: from where it switches the robot
must also descend to it, not to another minimum between the landmarks. The path keeps
`margin` clear of every obstacle; the robot starts each piece within c of the previous
landmark and heads for the next, so it stays close to the chord between landmarks, which
lies within the sagitta spacing^2 / (8 R) of the path (R the inflated radius, at least
r_k + r_a). Its direction mixes the pull to the landmark and to the target,
grad ~ alpha H (x - x_LMp) + alpha V_p (x - U), weights |x - U| and |x - x_LMp|: a spacing that
is small against the distance to the target keeps it on the chord. Where this fails
anyway the stall detector fires (for the path rule: any `stall.dwell` without progress,
whatever the gradient) and the robot replans from where it stands, the k-th replan's
landmarks at spacing / k (at most `planning.replan` replans).

Landmark spacing for the car. Landmarks are placed every `spacing` of arc length along the
path. The car's steering limit (47) gives a minimum turning radius rho = eta / tan(phi_max)
(2 m for the paper's car with phi_max = atan 2). The path is made of straight tangents and
arcs of the inflated circles, radius R_k = r_k + r_v + margin; consecutive landmarks on an arc
of radius R turn the direction by spacing / R, which the car can follow when R >= rho.
For the car the margin is therefore raised to at least rho - r_v - min_k r_k (nothing for
the paper's car: r_v = 2.51 > rho), and the turning radius of the landmark sequence
(circumradius of each three consecutive landmarks) is checked against rho; a tighter turn
is reported. The start heading is free: the feasible law reverses while it turns when the
first landmark lies behind the car (`controllers.feasible_steering_law`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np

from lbcs_ros.core.errors import ScenarioError, UnreachableError
from lbcs_ros.core.potentials import NO_LANDMARK, FloatArray, LyapunovField, Subsystem
from lbcs_ros.core.switching import INDEX, PATH, TableRule, rule_data, subsystem_table
from lbcs_ros.io.limits import MAX_PLANNED_LANDMARKS
from lbcs_ros.planning.paths import PlannedPath, Unreachable, plan_path

_NEWTON_STEPS = 60
_ALPHA_CAP = 1.0e3  # at most this many times the base alpha (a landmark against a barrier)
_ALPHA_DOUBLINGS = 12


@dataclass(frozen=True)
class PlanningSettings:
    """The scenario's `planning:` section.

    `enabled` replaces the landmarks and the rule by planned ones; `margin` is added to the
    robot's radius around every obstacle; landmarks are `spacing` apart along the path and
    captured at `capture`; `alpha` is the least alpha_p (None: the scenario's lambda or
    largest alpha); `replan` is the number of replans allowed after stalls.
    """

    enabled: bool = False
    margin: float = 0.5
    spacing: float = 2.0
    capture: float = 0.5
    alpha: float | None = None
    replan: int = 3


@dataclass(frozen=True)
class LandmarkPlan:
    """Landmarks placed along a planned path, their gains and the checks made on them.

    `landmarks` is (n, 2) in path order; `alpha` has n + 1 entries (the target last);
    `offsets[p]` is the distance of the minimiser of L2p from landmark p (inf if none was
    found); `violations` lists, one line each, every condition of the module doc that fails.
    """

    path: PlannedPath
    landmarks: FloatArray
    alpha: tuple[float, ...]
    capture: float
    spacing: float
    margin: float
    offsets: tuple[float, ...]
    violations: tuple[str, ...]


def minimiser_offset_estimate(field: LyapunovField, xl: float, yl: float, alpha: float) -> float:
    """delta_p of the module doc: one Newton step from the landmark to the minimiser of L2p."""
    sub = Subsystem(p=1, landmark=0, alpha=alpha, xl=xl, yl=yl)
    f, g = field.gradient(xl, yl, sub)
    return math.hypot(f, g) / _curvature(field, xl, yl, alpha)


def _curvature(field: LyapunovField, x: float, y: float, alpha: float) -> float:
    """alpha H + gamma + sum_k beta_k / W_k: the Hessian of L2p near the landmark, about."""
    h = 0.5 * ((x - field.a) ** 2 + (y - field.b) ** 2) + field.eps2
    return alpha * h + field.gamma + field.obstacle_terms(x, y).inverse_sum


def capture_alpha(field: LyapunovField, xl: float, yl: float, alpha: float,
                  capture: float) -> float:
    """The least alpha_p >= alpha whose estimated offset is at most capture / 2."""
    f, g = field.gradient(xl, yl, Subsystem(p=1, landmark=0, alpha=0.0, xl=xl, yl=yl))
    rest = _curvature(field, xl, yl, 0.0)  # gamma + S
    h = 0.5 * ((xl - field.a) ** 2 + (yl - field.b) ** 2) + field.eps2
    need = (math.hypot(f, g) / (0.5 * capture) - rest) / h
    return float(min(max(alpha, need), _ALPHA_CAP * alpha))


def locate_minimiser(field: LyapunovField, sub: Subsystem, limit: float,
                     tolerance: float) -> tuple[float, float]:
    """The minimiser of L2p (25) near landmark `sub`, by damped Newton from the landmark.

    Steps are the gradient over `_curvature` (the Hessian's dominant part), at most `limit`
    long and halved until L2p falls; it stops when a step is shorter than `tolerance`.
    (nan, nan) when no descent stays outside the obstacles.
    """
    x, y = sub.xl, sub.yl
    value = field.value(x, y, sub)
    for _ in range(_NEWTON_STEPS):
        f, g = field.gradient(x, y, sub)
        step = 1.0 / _curvature(field, x, y, sub.alpha)
        norm = math.hypot(f, g) * step
        if norm < tolerance:
            break
        if norm > limit:
            step *= limit / norm
        for _ in range(30):
            nx, ny = x - step * f, y - step * g
            terms = field.obstacle_terms(nx, ny)
            if terms.outside:
                new = field.value(nx, ny, sub, terms)
                if new <= value:
                    break
            step *= 0.5
        else:
            return (x, y) if field.obstacle_terms(x, y).outside else (math.nan, math.nan)
        x, y, value = nx, ny, new
    return x, y


def turning_radii(points: FloatArray) -> FloatArray:
    """Circumradius of each three consecutive points (inf where they are collinear)."""
    if len(points) < 3:
        return np.zeros(0)
    a, b, c = points[:-2], points[1:-1], points[2:]
    ab = np.hypot(*(b - a).T)
    bc = np.hypot(*(c - b).T)
    ca = np.hypot(*(a - c).T)
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = ab * bc * ca / (2.0 * cross)
    return np.where(cross > 1e-12 * np.maximum(ab * bc, 1e-300), radius, np.inf)


def place_landmarks(path: PlannedPath, field: LyapunovField, spacing: float, capture: float,
                    alpha: float, margin: float, target_radius: float,
                    rho: float | None = None) -> LandmarkPlan:
    """Landmarks every `spacing` along `path`, alpha_p chosen and checked (module doc).

    `field` is the world's L2p without a landmark (target, gamma, eps, obstacles, beta);
    `rho` the car's minimum turning radius (None for the point mass).
    """
    count = path.length / spacing
    if not count <= MAX_PLANNED_LANDMARKS:  # each costs a few field evaluations: bound first
        raise ScenarioError("planning.spacing", f"a planned path of {path.length:.6g} m at "
                            f"spacing {spacing:g} m is {count:.6g} landmarks, more than the "
                            f"limit of {MAX_PLANNED_LANDMARKS} (a larger spacing, or a "
                            "nearer target?)")
    points = path.sample(spacing)[:-1]  # the last sample is the target, landmark n+1
    target = path.vertices[-1]
    if len(points):
        points = points[np.hypot(*(points - target).T) > capture]
    violations: list[str] = []
    alphas: list[float] = []
    offsets: list[float] = []
    tx, ty = float(target[0]), float(target[1])
    for p, (xl, yl) in enumerate(points):
        a = capture_alpha(field, float(xl), float(yl), alpha, capture)
        # The estimate is first order; double alpha_p until the minimiser is in the disk.
        for _ in range(_ALPHA_DOUBLINGS):
            mx, my = locate_minimiser(field, Subsystem(p + 1, p, a, float(xl), float(yl)),
                                      0.25 * capture, 1e-3 * capture)
            offset = math.hypot(mx - xl, my - yl) if math.isfinite(mx) else math.inf
            # A minimiser inside the target disk ends the run there: as good as a switch.
            if offset < capture or math.hypot(mx - tx, my - ty) <= target_radius:
                break
            if a >= _ALPHA_CAP * alpha:
                break
            a = min(2.0 * a, _ALPHA_CAP * alpha)
        alphas.append(a)
        offsets.append(offset)
        if not (offset < capture or math.hypot(mx - tx, my - ty) <= target_radius):
            violations.append(
                f"landmarks[{p}]: the minimiser of L2p lies {offset:.3g} from it, outside the "
                f"capture distance {capture:g} (alpha_p {a:.3g}); the switch may not happen")
    if rho is not None and len(points) >= 1:
        chain = np.vstack([path.vertices[:1], points, path.vertices[-1:]])
        radii = turning_radii(chain)
        for i in np.flatnonzero(radii < rho):
            violations.append(
                f"landmarks[{i}]: the landmarks turn with radius {radii[i]:.3g} < rho "
                f"{rho:.3g}, tighter than the car can steer (47)")
    alphas.append(alpha)  # the target's own subsystem
    return LandmarkPlan(path=path, landmarks=np.asarray(points, dtype=float).reshape(-1, 2),
                        alpha=tuple(alphas), capture=capture, spacing=spacing, margin=margin,
                        offsets=tuple(offsets), violations=tuple(violations))


class PathPlan(Protocol):
    """What a replan gives `PathRule`: landmarks (n, 2) in path order, n + 1 alphas."""

    landmarks: FloatArray
    alpha: tuple[float, ...]
class PathRule(TableRule):
    """Path order: landmark p is active until the robot comes within `capture` of it, then
    p + 1; the target (id n) last (`switching.path_landmark`). Each piece is L2p (25) with
    that landmark's alpha_p; the module docstring explains why every switch happens.

    Unlike (12), which ranks landmarks by their distance from the start, this follows a path
    that may turn back. The rule is stateful: `index` is the active landmark id, and it only
    moves forward; `select` is idempotent at a position.

    Resuming after a restart (the same plan): a process that kept `index` restores it with
    `resume(index=...)`; one that did not calls `resume(x, y)`, which takes the landmark
    after the piece of the chain start, landmarks..., target nearest the robot (the piece it
    is driving along), then skips landmarks already within capture. A process that lost a
    replanned plan plans again from where the robot stands instead
    (`scenario.plan_scenario(scenario, start=pose)`), which starts at index 0.

    A stall (the detector of `lbcs_ros.core.stall`) calls `on_stall`: with a `replanner`
    and attempts left, the rule loads a new plan from where the robot stands; so does safe
    mode's "no acceptable step" (`replans_on_underflow`). For this rule
    a stall is no progress for `stall.dwell`, whatever the gradient
    (`stall_without_progress`): a replan helps a robot held away from any minimum too, e.g.
    a car whose steering-feasible law chatters on its gear change (A = 0 in
    `controllers.feasible_steering_law`) against an obstacle. Subsystem
    numbers continue across replans (the first plan is p = 1..n+1, the next starts at
    n + 2), so the run's table never gives two pieces the same p.
    """

    stall_without_progress = True
    replans_on_underflow = True  # safe mode's "no acceptable step" is answered the same way

    def __init__(
        self,
        start: tuple[float, float],
        landmarks: FloatArray,
        target: tuple[float, float],
        alpha: Sequence[float],
        capture: float,
        replanner: Callable[[float, float, int], PathPlan | None] | None = None,
        attempts: int = 0,
    ) -> None:
        n = len(landmarks)
        if len(alpha) != n + 1:
            raise ScenarioError("gains.alpha", f"needs {n + 1} values (landmarks, then target)")
        if not capture > 0.0:
            raise ScenarioError("planning.capture", f"must be > 0, got {capture!r}")
        self.target = (float(target[0]), float(target[1]))
        self.capture = float(capture)
        self.replanner = replanner
        self.attempts = attempts
        self._initial = (float(start[0]), float(start[1]),
                         np.asarray(landmarks, dtype=float).reshape(-1, 2), tuple(alpha))
        self.reset()

    def reset(self) -> None:
        """Back to the first plan, its first landmark (`integration.simulate` starts here)."""
        x0, y0, landmarks, alpha = self._initial
        self.replans: list[dict[str, Any]] = []
        self._load((x0, y0), landmarks, alpha, first_p=1)

    def _load(self, start: tuple[float, float], landmarks: FloatArray,
              alpha: Sequence[float], first_p: int) -> None:
        self.start = start
        self.positions = np.vstack([landmarks.reshape(-1, 2), np.asarray([self.target])])
        self.subsystems = [
            Subsystem(p=first_p + i, landmark=i, alpha=float(alpha[i]),
                      xl=float(self.positions[i, 0]), yl=float(self.positions[i, 1]))
            for i in range(len(self.positions))]
        self._set_table(self.subsystems)
        self.data = rule_data(PATH, subsystem_table(self.subsystems), target=self.target,
                              capture=self.capture)

    @property
    def index(self) -> int:
        """The active landmark's id (it only moves forward)."""
        return int(self.data.state[INDEX])

    @index.setter
    def index(self, value: int) -> None:
        self.data.state[INDEX] = value

    @property
    def n(self) -> int:
        """Landmarks of the plan in force (the target is id n)."""
        return len(self.positions) - 1

    def subsystem_of(self, landmark: int) -> Subsystem:
        return self.subsystems[landmark] if 0 <= landmark <= self.n else NO_LANDMARK

    def resume(self, x: float | None = None, y: float | None = None,
               index: int | None = None) -> int:
        """Set the active landmark after a restart (class doc); returns it."""
        if index is not None:
            if not 0 <= index <= self.n:
                raise ValueError(f"index: must be in 0..{self.n}, got {index}")
            self.index = index
            return index
        if x is None or y is None:
            raise ValueError("resume: give the position (x, y) or the index")
        chain = np.vstack([np.asarray([self.start]), self.positions])
        a, b = chain[:-1], chain[1:]
        d = b - a
        length2 = np.einsum("ij,ij->i", d, d)
        u = np.clip(np.einsum("ij,ij->i", np.array([x, y]) - a, d)
                    / np.where(length2 > 0.0, length2, 1.0), 0.0, 1.0)
        gap = np.hypot(a[:, 0] + u * d[:, 0] - x, a[:, 1] + u * d[:, 1] - y)
        self.index = int(np.argmin(gap))  # piece i leads to landmark i
        self.select(x, y)
        return self.index

    def on_stall(self, x: float, y: float) -> bool:
        """Replan from (x, y); False when there is no replanner, no attempt left, or no way."""
        stalls = sum(1 for r in self.replans if "cause" not in r)  # a scan's are not counted
        if self.replanner is None or stalls >= self.attempts:
            return False
        plan = self.replanner(x, y, stalls)
        if plan is None:
            return False
        self.follow(x, y, plan)
        return True

    def follow(self, x: float, y: float, plan: PathPlan, cause: str | None = None) -> None:
        """Load `plan`, made from (x, y), as the plan in force (a stall's replan, or one for
        `cause`, e.g. "scan": a scan found the plan blocked; those do not use up attempts)."""
        next_p = self.subsystems[-1].p + 1
        record: dict[str, Any] = {"at": [float(x), float(y)], "first_p": next_p, "plan": plan}
        if cause is not None:
            record["cause"] = cause
        self.replans.append(record)
        self._load((float(x), float(y)), np.asarray(plan.landmarks, dtype=float),
                   plan.alpha, first_p=next_p)

    def notes(self) -> dict[str, Any]:
        """For the run's record: the replans, in order."""
        return {"replans": list(self.replans)}


class _Gains(Protocol):
    @property
    def alpha(self) -> tuple[float, ...]: ...
    @property
    def lam(self) -> float: ...


class _Car(Protocol):
    @property
    def rho(self) -> float: ...
    @property
    def v_max(self) -> float: ...


class _Integration(Protocol):
    @property
    def dt(self) -> float: ...
    @property
    def delay_steps(self) -> int: ...


class World(Protocol):
    """What planning reads of a scenario (`lbcs_ros.scenario.Scenario` is one): the world,
    the robot, the gains and the `planning:` settings."""

    @property
    def rule(self) -> str: ...
    @property
    def start(self) -> tuple[float, float, float]: ...
    @property
    def target(self) -> tuple[float, float]: ...
    @property
    def target_radius(self) -> float: ...
    @property
    def robot_radius(self) -> float: ...
    @property
    def obstacles(self) -> FloatArray: ...
    @property
    def gains(self) -> _Gains: ...
    @property
    def car(self) -> _Car | None: ...
    @property
    def planning(self) -> PlanningSettings: ...
    @property
    def v_max(self) -> float: ...
    @property
    def integration(self) -> _Integration: ...
    def field(self, target: tuple[float, float] | None = None) -> LyapunovField: ...


W = TypeVar("W", bound=World)


def base_alpha(rule: str, lam: float, alpha: Sequence[float]) -> float:
    """alpha of planned landmarks by default: lambda (detection) or the largest alpha."""
    return lam if rule == "detection" else max(alpha)


def inside(point: Sequence[float], obstacles: FloatArray, robot_radius: float) -> str | None:
    """"inside obstacles[k] (...)" if the robot's disk at `point` overlaps an obstacle,
    W_k <= 0 of (24) for some k, else None."""
    reach = obstacles[:, 2] + robot_radius
    w = 0.5 * ((point[0] - obstacles[:, 0]) ** 2 + (point[1] - obstacles[:, 1]) ** 2 - reach**2)
    hits = np.flatnonzero(w <= 0.0)
    if not hits.size:
        return None
    k = int(hits[0])
    return f"inside obstacles[{k}] (W_{k + 1} = {w[k]:.6g} <= 0, counting the robot radius)"


def check_outside(point: Sequence[float], what: str, obstacles: FloatArray,
                  robot_radius: float) -> None:
    """ScenarioError naming `what` if the robot's disk at `point` overlaps an obstacle."""
    reason = inside(point, obstacles, robot_radius)
    if reason is not None:
        raise ScenarioError(what, reason)


# Where no path keeps the full margin (a narrow passage), the planner keeps the largest
# margin some path has, found to this fraction of the full margin by bisection.
_MARGIN_BISECTIONS = 6


def held_motion_margin(scenario: World) -> float:
    """The margin a sampled robot needs beside the continuous loop's: (1 + d) v_max dt.

    A command held for dt, applied d = `integration.delay_steps` steps late, moves the
    robot at most (1 + d) v_max dt before the next one can turn it away. On the hard worlds
    (`scripts/hard_worlds.py --stray`) the clearance the held loop lost against the
    continuous one stayed below 0.52 v_max dt. 0 for a point mass without a speed limit:
    nothing bounds its step (the held-command guard keeps it out instead).
    """
    v_max = scenario.car.v_max if scenario.car is not None else scenario.v_max
    integ = scenario.integration
    return (1 + integ.delay_steps) * v_max * integ.dt if v_max > 0.0 else 0.0


def plan_landmarks(scenario: World, start: tuple[float, float], target: tuple[float, float],
                   attempt: int = 0) -> LandmarkPlan | str:
    """Landmarks along a shortest path from `start` to `target`, or why there is none.

    The path keeps `planning.margin`, at least `held_motion_margin` (for the car also at
    least rho - r_v - min r_k, so that its arcs can be steered,
    `lbcs_ros.planning.landmarks`); where no path keeps it, the
    largest margin one keeps (to 1/64 of it: `_MARGIN_BISECTIONS`). Never margin 0 where
    some path keeps more: landmarks on an arc of margin 0 lie on W_k = 0, where L2p (25) is
    infinite and no minimiser of it can be located (alpha_p would climb to its cap). Replan
    `attempt` k places the landmarks at spacing / (k + 1).
    """
    settings = scenario.planning
    margin = max(settings.margin, held_motion_margin(scenario))
    rho = scenario.car.rho if scenario.car is not None else None
    if rho is not None and len(scenario.obstacles):
        margin = max(margin, rho - scenario.robot_radius - float(scenario.obstacles[:, 2].min()))

    def path_at(m: float, explain: bool = False) -> PlannedPath | Unreachable:
        return plan_path(start, target, scenario.obstacles, scenario.robot_radius, m, explain)

    path, kept = path_at(margin, margin == 0.0), margin
    if not isinstance(path, PlannedPath) and margin > 0.0:
        path, kept = path_at(0.0, True), 0.0
        if isinstance(path, PlannedPath):
            lo, hi = 0.0, margin  # a path keeps lo, none keeps hi
            for _ in range(_MARGIN_BISECTIONS):
                mid = 0.5 * (lo + hi)
                wider = path_at(mid)
                if isinstance(wider, PlannedPath):
                    path, kept, lo = wider, mid, mid
                else:
                    hi = mid
    if not isinstance(path, PlannedPath):
        return path.reason
    assert settings.alpha is not None  # resolved by parse_scenario
    return place_landmarks(path, scenario.field(target), settings.spacing / (attempt + 1),
                           settings.capture, settings.alpha, kept, scenario.target_radius, rho)


def plan_record(plan: LandmarkPlan) -> dict[str, Any]:
    """A landmark plan as plain data (JSON) for the world of a run: the path as a polyline."""
    return {"path": plan.path.polyline(0.25).tolist(), "length": plan.path.length,
            "landmarks": plan.landmarks.tolist(), "alpha": list(plan.alpha),
            "capture": plan.capture, "spacing": plan.spacing, "margin": plan.margin,
            "violations": list(plan.violations)}


def plan_scenario(scenario: W, start: tuple[float, float, float] | None = None,
                  target: tuple[float, float] | None = None) -> W:
    """A copy of `scenario` with landmarks planned from `start` to `target` and the path rule.

    Start and target default to the scenario's; obstacles, gains, model and integration are
    kept, the landmarks and the rule replaced (`lbcs_ros.planning.landmarks`). Raises
    `ScenarioError` for a start or target inside an obstacle and `UnreachableError`
    (``target: unreachable: <reason>``) when no collision-free path exists, before any motion.
    """
    s = scenario.start if start is None else (float(start[0]), float(start[1]), float(start[2]))
    t = scenario.target if target is None else (float(target[0]), float(target[1]))
    for what, point in (("start", s[:2]), ("target", t)):
        check_outside(point, what, scenario.obstacles, scenario.robot_radius)
    planning = scenario.planning
    if planning.alpha is None:
        planning = dataclasses.replace(planning, alpha=base_alpha(
            scenario.rule, scenario.gains.lam, scenario.gains.alpha))
    scenario = dataclasses.replace(
        scenario, planning=dataclasses.replace(planning, enabled=True))
    plan = plan_landmarks(scenario, s[:2], t)
    if isinstance(plan, str):  # the planner's reason names what is enclosed
        raise UnreachableError("start" if plan.startswith("the start") else "target",
                               f"unreachable: {plan}")
    n = len(plan.landmarks)
    landmarks = np.column_stack([plan.landmarks, np.full(n, plan.capture)]).reshape(-1, 3)
    return dataclasses.replace(
        scenario, rule="planned", start=s, target=t, landmarks=landmarks, detection=None,
        gains=dataclasses.replace(scenario.gains, alpha=plan.alpha), landmark_plan=plan)
