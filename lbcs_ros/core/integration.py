# SPDX-License-Identifier: Apache-2.0
"""Fixed-step RK4 integration of the switched system, in three modes: one compiled loop.

- ``paper``: RK4 as in the paper; the rule selects at the start of each step, held through
  it. A step that enters an obstacle ends the run as a collision (NOTES: RK4 can jump in).
- ``safe``: a step that would make any W_k <= 0, move farther than `safe_fraction` of the
  clearance, or raise the active L_p (the ODE cannot) is retried with half the step.
- ``sampled``: the nodes' pipeline. Each period the pose as Odometry carries it selects the
  subsystem and the command (zero in the target), held as a body-frame twist while RK4
  moves the vehicle; acceleration limits act on the change from the command before.

`integrate` runs a world until it ends or stalls, one record row per step; `simulate` calls
it and answers a stall through the rule (escape, replan) between two calls. The nodes call
the same compiled functions one at a time.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lbcs_ros.core.controllers import (
    POINT_MASS_LAW,
    AccelerationLimits,
    LawData,
    control_law,
    limit_acceleration,
)
from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.frames import body_twist, measured_yaw
from lbcs_ros.core.jit import jit
from lbcs_ros.core.potentials import (
    OX,
    OY,
    REACH,
    FieldData,
    Subsystem,
    lyapunov,
    lyapunov_gradient,
    obstacle_terms,
)
from lbcs_ros.core.record import COLUMNS, STATUSES, Collision, Run, run_from_table
from lbcs_ros.core.stall import (
    EscapeRule,
    EscapeSettings,
    Stall,
    StallResponse,
    StallSettings,
    at_rest,
)
from lbcs_ros.core.switching import RuleData, select, subsystem
from lbcs_ros.core.system import (
    System,
    closed_loop,
    command,
    held_twist_rates,
    row_steering_angle,
    target_reached,
    vehicle_rates,
)
from lbcs_ros.core.vehicles import State

MODES = ("paper", "safe", "sampled")
PAPER, SAFE, SAMPLED = 0, 1, 2
REACHED, TIMEOUT, COLLISION, STALLED, STEP_UNDERFLOW = range(5)
_MAX_HALVINGS = 40
_MAX_TRIALS = 4096  # RK4 steps in one safe dt (a smooth run needs a handful)
T, X, Y, THETA, V, W, STEER, SUBSYSTEM, LANDMARK, LYAPUNOV, CLEARANCE = range(len(COLUMNS))


@jit
def stage_rates(field: FieldData, law: LawData, alpha: float, xl: float, yl: float,
                twist_x: float, twist_y: float, twist_z: float, held: bool, x: float, y: float,
                theta: float) -> tuple[float, float, float]:
    """The right-hand side RK4 steps: the closed loop, or the vehicle under a held twist."""
    if held:
        return held_twist_rates(law, twist_x, twist_y, twist_z, theta)
    return closed_loop(field, law, alpha, xl, yl, x, y, theta)


@jit
def rk4_step(field: FieldData, law: LawData, alpha: float, xl: float, yl: float,
             twist_x: float, twist_y: float, twist_z: float, held: bool, x: float, y: float,
             theta: float, h: float, k1x: float, k1y: float,
             k1t: float) -> tuple[float, float, float]:
    """One classical Runge-Kutta step of size h of `stage_rates`; k1 is its value at the start."""
    k2x, k2y, k2t = stage_rates(field, law, alpha, xl, yl, twist_x, twist_y, twist_z, held,
                                x + 0.5 * h * k1x, y + 0.5 * h * k1y, theta + 0.5 * h * k1t)
    k3x, k3y, k3t = stage_rates(field, law, alpha, xl, yl, twist_x, twist_y, twist_z, held,
                                x + 0.5 * h * k2x, y + 0.5 * h * k2y, theta + 0.5 * h * k2t)
    k4x, k4y, k4t = stage_rates(field, law, alpha, xl, yl, twist_x, twist_y, twist_z, held,
                                x + h * k3x, y + h * k3y, theta + h * k3t)
    h6 = h / 6.0
    return (x + h6 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            y + h6 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y),
            theta + h6 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t))


@jit
def plant_rk4(field: FieldData, law: LawData, x: float, y: float, theta: float,
              twist_x: float, twist_y: float, twist_z: float,
              dt: float) -> tuple[float, float, float]:
    """The simulator node's step: the twist held while RK4 integrates the vehicle."""
    k1x, k1y, k1t = held_twist_rates(law, twist_x, twist_y, twist_z, theta)
    return rk4_step(field, law, 0.0, 0.0, 0.0, twist_x, twist_y, twist_z, True, x, y, theta, dt,
                    k1x, k1y, k1t)


@jit
def segment_hits(field: FieldData, ax: float, ay: float, bx: float, by: float) -> int:
    """Index of an obstacle the straight move a -> b enters (W_k <= 0 on it), else -1.

    The point of the segment nearest o_k is a + u (b - a), u clipped to [0, 1]; the move
    enters obstacle k when that point is within r_ok + r_a of o_k, i.e. W_k (24) <= 0 there.
    """
    obs = field.obstacles
    ex = bx - ax
    ey = by - ay
    length2 = ex * ex + ey * ey
    for k in range(obs.shape[0]):
        cx = obs[k, OX] - ax
        cy = obs[k, OY] - ay
        u = min(max((cx * ex + cy * ey) / length2, 0.0), 1.0) if length2 > 0.0 else 0.0
        gx = cx - u * ex
        gy = cy - u * ey
        if gx * gx + gy * gy - obs[k, REACH] * obs[k, REACH] <= 0.0:
            return k
    return -1


@jit
def safe_step(field: FieldData, law: LawData, alpha: float, xl: float, yl: float, x: float,
              y: float, theta: float, dt: float, safe_fraction: float, k1x: float, k1y: float,
              k1t: float, clear: float,
              inv: float) -> tuple[bool, float, float, float, float, float]:
    """Advance by dt in RK4 steps, each halved until it stays outside every obstacle, moves
    less than `safe_fraction` of the clearance where it starts, and does not raise the
    active L_p (11)/(25) (the ODE cannot); False: step underflow. k1, `clear` and `inv` are
    the rates and `obstacle_terms` at the start; those at the end are returned with it. The
    position along the step counts units of dt / 2**40, so the sum is exact. At most
    _MAX_TRIALS RK4 steps per dt, else underflow too: stiff gains (varphi = 1e6) could
    otherwise take up to 2**40 tiny accepted steps to cover one dt.
    """
    before = lyapunov(field, alpha, xl, yl, x, y, inv)
    full = 1 << _MAX_HALVINGS
    done = 0
    level = 0
    trials = 0
    have_k1 = True  # kept for the retries from s: the rates at s do not depend on h
    while done < full:
        trials += 1
        if trials > _MAX_TRIALS:
            return False, x, y, theta, clear, inv
        if not have_k1:
            k1x, k1y, k1t = closed_loop(field, law, alpha, xl, yl, x, y, theta)
            have_k1 = True
        cx, cy, ct = rk4_step(field, law, alpha, xl, yl, 0.0, 0.0, 0.0, False, x, y, theta,
                              dt / (1 << level), k1x, k1y, k1t)
        outside, clear_c, inv_c = obstacle_terms(field, cx, cy)
        after = lyapunov(field, alpha, xl, yl, cx, cy, inv_c)
        if ((field.obstacles.shape[0] == 0 or (
                outside and not math.hypot(cx - x, cy - y) > safe_fraction * clear))
                and after <= before + 1e-12 * abs(before)):
            x, y, theta, clear, inv, before = cx, cy, ct, clear_c, inv_c, after
            have_k1 = False
            done += full >> level
            if level and done % (full >> (level - 1)) == 0:
                level -= 1
        elif level < _MAX_HALVINGS:
            level += 1
        else:
            return False, x, y, theta, clear, inv
    return True, x, y, theta, clear, inv


@jit
def sampled_control(field: FieldData, law: LawData, rule: RuleData, target_radius: float,
                    x: float, y: float, theta: float, pv: float, pw: float, dt: float,
                    max_accel: float, max_decel: float) -> tuple[int, float, float, float]:
    """Detector and controller of the node pipeline on the pose odometry carries.

    Returns (rule row, v, w, measured yaw). Like the controller node it commands zero in
    the target (not rate limited: stopping comes first), and otherwise limits the change
    from (pv, pw), the command held over the dt before.
    """
    yaw = measured_yaw(theta)
    row = select(rule, x, y)
    if target_reached(x, y, field.a, field.b, target_radius):
        return row, 0.0, 0.0, yaw
    _, _, alpha, xl, yl = subsystem(rule, row)
    v, w = command(field, law, alpha, xl, yl, x, y, yaw)
    v, w = limit_acceleration(pv, pw, v, w, dt, law.kind != POINT_MASS_LAW, max_accel,
                              max_decel)
    return row, v, w, yaw


@jit
def step_closed_loop(field: FieldData, law: LawData, rule: RuleData, x: float, y: float,
                     theta: float, dt: float) -> tuple[float, float, float]:
    """One paper-mode step: the rule selects at the start, its law is held through RK4."""
    _, _, alpha, xl, yl = subsystem(rule, select(rule, x, y))
    v, w = command(field, law, alpha, xl, yl, x, y, theta)
    k1x, k1y, k1t = vehicle_rates(law, theta, v, w)
    return rk4_step(field, law, alpha, xl, yl, 0.0, 0.0, 0.0, False, x, y, theta, dt, k1x, k1y,
                    k1t)


@jit
def integrate(field: FieldData, law: LawData, rule: RuleData, target_radius: float,
              mode: int, dt: float, steps: int, k_start: int, resume: bool, x: float, y: float,
              theta: float, pv: float, pw: float, safe_fraction: float, stop_at_target: bool,
              stall: np.ndarray, max_accel: float, max_decel: float, out: np.ndarray,
              gradients: np.ndarray) -> tuple[int, int, float, float, float, float, float, int,
                                              float, float]:
    """Integrate one world from step `k_start` at (x, y, theta); row k of `out` is step k.

    Returns (status, k, x, y, theta, pv, pw, obstacle, cx, cy): the last step, its state and
    the command held before it, and for a collision the obstacle and where the step ended.
    STALLED hands a stall at k to the caller, which may call again from k with `resume` (the
    rule selects anew, the stall window restarts). `stall` is [on, speed, gradient, dwell].
    """
    stall_on = stall[0] != 0.0
    head = k_start + 1 if resume else k_start  # the stall window is rows head..k
    sum_f = 0.0
    sum_g = 0.0
    car = law.kind != POINT_MASS_LAW
    carried = False
    clearance = inverse_sum = 0.0
    for k in range(k_start, steps + 1):
        t = k * dt
        yaw = theta
        f = g = math.nan
        if mode == SAMPLED:
            row, v, w, yaw = sampled_control(field, law, rule, target_radius, x, y, theta, pv,
                                             pw, dt, max_accel, max_decel)
            p, landmark, alpha, xl, yl = subsystem(rule, row)
        else:
            row = select(rule, x, y)
            p, landmark, alpha, xl, yl = subsystem(rule, row)
            f, g = lyapunov_gradient(field, alpha, xl, yl, x, y)
            v, w = control_law(law, f, g, theta)
        if not carried:  # else the safe step's last candidate had them, at this very state
            _, clearance, inverse_sum = obstacle_terms(field, x, y)
        carried = False
        if not (resume and k == k_start):
            r = out[k]
            r[T], r[X], r[Y], r[THETA], r[V], r[W] = t, x, y, theta, v, w
            r[STEER] = row_steering_angle(law, v, w)
            r[SUBSYSTEM], r[LANDMARK] = p, landmark
            r[LYAPUNOV] = lyapunov(field, alpha, xl, yl, x, y, inverse_sum)
            r[CLEARANCE] = clearance
            reached = target_reached(x, y, field.a, field.b, target_radius)
            if k == steps or (stop_at_target and reached):
                return (REACHED if reached else TIMEOUT), k, x, y, theta, pv, pw, -1, x, y
            if stall_on:
                if reached:
                    head = k + 1
                    sum_f = sum_g = 0.0
                else:
                    if mode == SAMPLED:
                        f, g = lyapunov_gradient(field, alpha, xl, yl, x, y)
                    gradients[k, 0], gradients[k, 1] = f, g
                    sum_f += f
                    sum_g += g
                    while k - head >= 1 and t - out[head + 1, T] >= stall[3]:
                        sum_f -= gradients[head, 0]
                        sum_g -= gradients[head, 1]
                        head += 1
                    if at_rest(x - out[head, X], y - out[head, Y], t - out[head, T], sum_f,
                               sum_g, k - head + 1, stall[1], stall[2], stall[3]):
                        return STALLED, k, x, y, theta, pv, pw, -1, x, y
        if mode == SAMPLED:
            pv, pw = v, w
            tx, ty, tz = body_twist(v, w, yaw, car)
            nx, ny, nt = plant_rk4(field, law, x, y, theta, tx, ty, tz, dt)
        elif mode == PAPER:
            k1x, k1y, k1t = vehicle_rates(law, theta, v, w)  # the rates of the command in force
            nx, ny, nt = rk4_step(field, law, alpha, xl, yl, 0.0, 0.0, 0.0, False, x, y,
                                  theta, dt, k1x, k1y, k1t)
        else:
            k1x, k1y, k1t = vehicle_rates(law, theta, v, w)
            ok, nx, ny, nt, clearance, inverse_sum = safe_step(
                field, law, alpha, xl, yl, x, y, theta, dt, safe_fraction, k1x, k1y, k1t,
                clearance, inverse_sum)
            carried = True
            if not ok:
                return STEP_UNDERFLOW, k, x, y, theta, pv, pw, -1, x, y
        if mode != SAFE:
            hit = segment_hits(field, x, y, nx, ny)
            if hit >= 0:
                return COLLISION, k, x, y, theta, pv, pw, hit, nx, ny
        x, y, theta = nx, ny, nt
    return TIMEOUT, steps, x, y, theta, pv, pw, -1, x, y


def plant_step(system: System, state: State, twist: tuple[float, float, float],
               dt: float) -> State:
    """The simulator node's step (`plant_rk4`): the received twist held over dt."""
    return plant_rk4(system.field.data, system.law, float(state[0]), float(state[1]),
                     float(state[2]), float(twist[0]), float(twist[1]), float(twist[2]),
                     float(dt))


def system_step(system: System, state: State, sub: Subsystem, h: float) -> State:
    """One RK4 step of size h of the system's closed loop with `sub` held (paper mode)."""
    k1 = system.closed_loop(state, sub)
    return rk4_step(system.field.data, system.law, sub.alpha, sub.xl, sub.yl, 0.0, 0.0, 0.0,
                    False, float(state[0]), float(state[1]), float(state[2]), float(h), *k1)


def segment_hits_obstacle(system: System, a: State, b: State) -> int:
    """`segment_hits` for a `System`: the obstacle the move a -> b enters, else -1."""
    return segment_hits(system.field.data, float(a[0]), float(a[1]), float(b[0]), float(b[1]))


def simulate(system: System, start: State, dt: float, t_final: float, mode: str = "safe",
             safe_fraction: float = 0.5, stop_at_target: bool = True,
             stall: StallSettings | None = None, escape: EscapeSettings | None = None,
             limits: AccelerationLimits | None = None) -> Run:
    """Integrate from `start` until t_final, the target (if `stop_at_target`), or a failure.

    With `stall` settings a local minimum ends the run as "stalled" unless the rule answers
    it (`StallResponse`: the escape's virtual landmark, `stall`; the path rule's replan), for
    which (`stall_without_progress`) any `dwell` without progress is a stall. A stateful rule
    (`reset`) starts afresh. `limits` (sampled mode only) rate-limit the commands.
    """
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {mode!r}")
    if limits is not None and limits.enabled and mode != "sampled":
        key = "limits.max_accel" if limits.max_accel > 0.0 else "limits.max_decel"
        raise ScenarioError(key, f"only with integration.mode: sampled, not {mode} (a rate "
                            "limit acts between the commands of a sampled loop)")
    reset = getattr(system.rule, "reset", None)
    if reset is not None:
        reset()
    rule: StallResponse | None = (system.rule if isinstance(system.rule, StallResponse)
                                  else None)
    if escape is not None and escape.enabled:
        rule = EscapeRule(system.rule, system.field, system.target, escape)
        system = dataclasses.replace(system, rule=rule)
    if stall is not None and getattr(system.rule, "stall_without_progress", False):
        stall = dataclasses.replace(stall, gradient=math.inf)  # no progress is a stall
    window = np.array([1.0, stall.speed, stall.gradient, stall.dwell]
                      if stall is not None and stall.enabled else [0.0, 0.0, 0.0, 1.0])
    bounds = limits.bounds if limits is not None else (math.inf, math.inf)
    steps = round(t_final / dt)
    out = np.empty((steps + 1, len(COLUMNS)))
    gradients = np.empty((steps + 1, 2))
    state = (float(start[0]), float(start[1]), float(start[2]))
    previous = (0.0, 0.0)
    k, resume = 0, False
    while True:  # resumed from a stall with the rule's new landmark (or plan) in force
        status, k, *rest = integrate(
            system.field.data, system.law, system.rule.data, float(system.target_radius),
            MODES.index(mode), float(dt), steps, k, resume, *state, *previous,
            float(safe_fraction), bool(stop_at_target), window, *bounds, out, gradients)
        state, previous = (rest[0], rest[1], rest[2]), (rest[3], rest[4])
        resume = status == STALLED and rule is not None and rule.on_stall(state[0], state[1])
        if not resume:
            break
    run = run_from_table(out[:k + 1], STATUSES[status], mode, dt)
    if status == COLLISION:
        run.collision = Collision(k * dt + dt, rest[6], rest[7], rest[5])
    elif status == STALLED:
        run.stall = Stall(k * dt, state[0], state[1], int(out[k, SUBSYSTEM]),
                          int(out[k, LANDMARK]))
    if rule is not None:
        run.notes.update(rule.notes())  # virtual landmarks, replans, in order
    return run
