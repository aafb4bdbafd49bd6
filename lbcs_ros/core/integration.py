# SPDX-License-Identifier: Apache-2.0
"""Fixed-step RK4 integration of the switched system, in three modes: one compiled loop.

- ``paper``: RK4 as in the paper; the rule selects at the start of each step, held through
  it. A step that enters an obstacle ends the run as a collision (NOTES: RK4 can jump in).
- ``safe``: a step that would make any W_k <= 0, move farther than `safe_fraction` of the
  clearance, or raise the active L_p (the ODE cannot) is retried with half the step.
- ``sampled``: the nodes' pipeline. Each period the pose as Odometry carries it selects the
  subsystem and the command (zero in the target), held as a body-frame twist while RK4
  moves the vehicle; acceleration limits act on the change from the command before, then
  the held-command guard (`lbcs_ros.core.guard`) scales it so that its motion over the
  hold stays outside every obstacle. With `delay_steps` d, command k is applied during
  step k + d (zero before), and the guard checks it from where it will start (the
  commands in flight held from the measured pose). A collision is judged on the exact
  motion of the applied command (arc or segment), not on the chord between rows.

`integrate` runs a world until it ends or stalls, one record row per step; `simulate` calls
it and answers a stall through the rule (escape, replan) between two calls. The nodes call
the same compiled functions one at a time.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from lbcs_ros.core.controllers import (
    POINT_MASS_LAW,
    AccelerationLimits,
    LawData,
    control_law,
    limit_acceleration,
)
from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.frames import body_twist, measured_yaw, twist_command
from lbcs_ros.core.guard import (
    GuardSettings,
    guard_scale,
    held_pose,
    motion_contact,
    moving_guard_scale,
)
from lbcs_ros.core.jit import inline, jit
from lbcs_ros.core.motion import (
    MotionData,
    moving_clearance,
    moving_contact,
    moving_step_clear,
    place_obstacles,
    struck,
)
from lbcs_ros.core.potentials import (
    OX,
    OY,
    REACH,
    FieldData,
    FloatArray,
    Subsystem,
    barrier_sums,
    gradient_from_sums,
    lyapunov,
    obstacle_clearance,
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
from lbcs_ros.io.limits import BYTES_PER_RUN_STEP, memory_refusal

MODES = ("paper", "safe", "sampled")
PAPER, SAFE, SAMPLED = 0, 1, 2
REACHED, TIMEOUT, COLLISION, STALLED, STEP_UNDERFLOW = range(5)
PAUSED = 5  # `integrate` stopped at `until`, its loop state in `carry`: call again from k
CHUNK_STEPS = 20_000
"""Steps per call of the compiled loop: between calls Python sees a pending Ctrl-C (a
compiled call holds signals until it returns); a few ms of work each."""
_MAX_HALVINGS = 40
_MAX_TRIALS = 4096  # RK4 steps in one safe dt (a smooth run needs a handful)
(T, X, Y, THETA, V, W, STEER, SUBSYSTEM, LANDMARK, LYAPUNOV, CLEARANCE, HELD_CLEARANCE,
 GUARD_SCALE) = range(len(COLUMNS))


@inline
def rk4_step(field: FieldData, law: LawData, alpha: float, xl: float, yl: float,
             twist_x: float, twist_y: float, twist_z: float, held: bool, x: float, y: float,
             theta: float, h: float, k1x: float, k1y: float,
             k1t: float) -> tuple[float, float, float]:
    """One classical Runge-Kutta step of size h of the closed loop, or of the vehicle under a
    held twist; k1 is its rate at the start. The three later stages are one loop (k4 at h k3,
    the others at h/2), summed as k1 + 2 k2 + 2 k3 + k4."""
    kx, ky, kt = k1x, k1y, k1t
    sum_x, sum_y, sum_t = k1x, k1y, k1t
    for stage in range(3):
        c = h if stage == 2 else 0.5 * h
        if held:
            kx, ky, kt = held_twist_rates(law, twist_x, twist_y, twist_z, theta + c * kt)
        else:
            kx, ky, kt = closed_loop(field, law, alpha, xl, yl, x + c * kx, y + c * ky,
                                     theta + c * kt)
        weight = 1.0 if stage == 2 else 2.0
        sum_x += weight * kx
        sum_y += weight * ky
        sum_t += weight * kt
    h6 = h / 6.0
    return x + h6 * sum_x, y + h6 * sum_y, theta + h6 * sum_t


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
    """Index of an obstacle the straight move a -> b enters (W_k <= 0 on it), else -1."""
    return segment_hits_disks(field.obstacles, ax, ay, bx, by)


@inline
def segment_hits_disks(obs: FloatArray, ax: float, ay: float, bx: float, by: float) -> int:
    """`segment_hits` over the rows `obs` (FieldData.obstacles or its still part).

    The point of the segment nearest o_k is a + u (b - a), u clipped to [0, 1]; the move
    enters obstacle k when that point is within r_ok + r_a of o_k, i.e. W_k (24) <= 0 there.
    """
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
              k1t: float, clear: float, sums: tuple[float, float, float], motion: MotionData,
              t0: float, t1: float
              ) -> tuple[bool, float, float, float, float, tuple[float, float, float], float]:
    """Advance by dt in RK4 steps, each halved until it stays outside every obstacle, moves
    less than `safe_fraction` of the clearance where it starts, and does not raise the
    active L_p (11)/(25) (the ODE cannot); False: step underflow. k1, `clear` and `sums`
    (`barrier_sums` but `outside`) are the rates, clearance and obstacle sums at the start,
    returned for the end (the next row's command uses them). The position along the step
    counts units of dt / 2**40, so the sum is exact. At most _MAX_TRIALS RK4 steps per dt,
    else underflow too: stiff gains (varphi = 1e6) could take 2**40 tiny steps to cover one.

    Moving obstacles (`motion`, the step is [t0, t1]) are held where they are at the start
    of each RK4 step (the law sees o_k there, and L_p must not rise at them: the robot's own
    descent); the step must also keep each relative displacement under `safe_fraction` of
    the gap (`moving_step_clear`), and the obstacles move on before the next. The last value
    returned is the time reached (t1 unless an underflow stopped it earlier).
    """
    before = lyapunov(field, alpha, xl, yl, x, y, sums[0])
    full = 1 << _MAX_HALVINGS
    done = level = trials = 0
    moving = motion.count.shape[0] > 0
    tau = t0
    while done < full:
        trials += 1
        if trials > _MAX_TRIALS:
            return False, x, y, theta, clear, sums, tau
        h = dt / (1 << level)
        cx, cy, ct = rk4_step(field, law, alpha, xl, yl, 0.0, 0.0, 0.0, False, x, y, theta,
                              h, k1x, k1y, k1t)
        outside, inverse_sum, sum_x, sum_y = barrier_sums(field, cx, cy)
        after = lyapunov(field, alpha, xl, yl, cx, cy, inverse_sum)
        tau_next = t1 if done + (full >> level) == full else tau + h
        if ((field.obstacles.shape[0] == 0 or (
                outside and not math.hypot(cx - x, cy - y) > safe_fraction * clear))
                and after <= before + 1e-12 * abs(before)
                and (not moving or moving_step_clear(field.obstacles, motion, tau, tau_next, x,
                                                     y, cx, cy, safe_fraction))):
            x, y, theta, before = cx, cy, ct, after
            if moving:  # the obstacles move on; the sums, clearance and L_p there
                tau = tau_next
                place_obstacles(field.obstacles, motion, tau)
                _, inverse_sum, sum_x, sum_y = barrier_sums(field, x, y)
                before = lyapunov(field, alpha, xl, yl, x, y, inverse_sum)
            clear, sums = obstacle_clearance(field, x, y), (inverse_sum, sum_x, sum_y)
            done += full >> level
            if level and done % (full >> (level - 1)) == 0:
                level -= 1
            if done < full:  # the rates here, for the next RK4 step and its retries
                f, g = gradient_from_sums(field, alpha, xl, yl, x, y, inverse_sum, sum_x, sum_y)
                v, w = control_law(law, f, g, theta)
                k1x, k1y, k1t = vehicle_rates(law, theta, v, w)
        elif level < _MAX_HALVINGS:
            level += 1
        else:
            return False, x, y, theta, clear, sums, tau
    return True, x, y, theta, clear, sums, t1


@inline
def held_moving_contact(obstacles: FloatArray, motion: MotionData, car: bool, t0: float,
                        t1: float, x0: float, y0: float, theta0: float, x1: float, y1: float,
                        theta1: float) -> tuple[int, bool, float]:
    """A held step (x0, y0, theta0) at t0 -> (x1, y1, theta1) at t1 against the moving
    obstacles, W_k (24) at their centres at the same time: (j, struck, clearance), j the
    first moving obstacle entered (-1: none; `moving_contact`), its kind (`struck`) and the
    least clearance over the step (`moving_clearance`). Both take the chord of the motion;
    a car's arc is off it by at most its sagitta, which covers it. The sampled loop and the
    simulator node judge a step so."""
    sag = 0.0 if not car else 0.125 * math.hypot(x1 - x0, y1 - y0) * abs(theta1 - theta0)
    gap = moving_clearance(obstacles, motion, t0, t1, x0, y0, x1, y1) - sag
    j, _, _, _, cr, co = moving_contact(obstacles, motion, t0, t1, x0, y0, x1, y1, sag)
    return j, (j >= 0 and struck(cr, co)), gap


@jit
def sampled_control(law: LawData, in_target: bool, f: float, g: float, theta: float,
                    pv: float, pw: float, dt: float, max_accel: float,
                    max_decel: float) -> tuple[float, float, float]:
    """The controller node's (v, w, measured yaw) on the pose odometry carries, for the
    gradient (f, g) of the subsystem the detector selects there. Like the node it commands
    zero in the target (not rate limited: stopping comes first), and otherwise limits the
    change from (pv, pw), the command held over the dt before."""
    yaw = measured_yaw(theta)
    if in_target:
        return 0.0, 0.0, yaw
    v, w = control_law(law, f, g, yaw)
    v, w = limit_acceleration(pv, pw, v, w, dt, law.kind != POINT_MASS_LAW, max_accel,
                              max_decel)
    return v, w, yaw


@jit
def guarded_command(field: FieldData, law: LawData, x: float, y: float, yaw: float, v: float,
                    w: float, dt: float, guard: np.ndarray, pending: np.ndarray,
                    k: int, motion: MotionData) -> tuple[float, float, float]:
    """(s v, s w, s): the sampled command scaled by the guard (`guard_scale`; `guard` is [on,
    hold, margin]), checked from where it starts: the measured pose, moved on by the
    commands in flight (`pending`, body twists, the one of step k at k % len) when they
    are delayed. With moving obstacles, `moving_guard_scale` over the hold from the time
    the command starts."""
    if guard[0] == 0.0 or (v == 0.0 and w == 0.0):
        return v, w, 1.0
    car = law.kind != POINT_MASS_LAW
    for i in range(pending.shape[0]):
        tw = pending[(k + i) % pending.shape[0]]
        pv, pw = twist_command(tw[0], tw[1], tw[2], yaw, car)
        x, y, yaw = held_pose(car, law.eta, x, y, yaw, pv, pw, dt)
    if motion.count.shape[0]:
        s = moving_guard_scale(field.obstacles, motion, (k + pending.shape[0]) * dt, car,
                               law.eta, x, y, yaw, v, w, guard[1], guard[2])
    else:
        s = guard_scale(field.obstacles, car, law.eta, x, y, yaw, v, w, guard[1], guard[2])
    return s * v, s * w, s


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
              gradients: np.ndarray, guard: np.ndarray, pending: np.ndarray, until: int,
              carry: np.ndarray, motion: MotionData
              ) -> tuple[int, int, float, float, float, float, float, int, float, float, bool]:
    """Integrate one world from step `k_start` at (x, y, theta); row k of `out` is step k.

    Sampled mode: `guard` is [on, hold, margin] (`guarded_command`); `pending` the body
    twists of the last `delay_steps` commands (its length), the one applied in step k at
    k % length, kept between calls.

    Returns (status, k, x, y, theta, pv, pw, obstacle, cx, cy, struck): the last step, its
    state and the command held before it, and for a collision the obstacle, where the step
    ended and its kind (`lbcs_ros.core.motion.struck`; a still obstacle's is the robot's).

    Moving obstacles (`motion`) are placed at their centres at t = k dt before each row
    (and along the safe step); a safe step with no acceptable move leaves the robot still
    for the rest of the step, struck if a moving obstacle reaches it there.
    STALLED hands a stall at k to the caller, which may call again from k with `resume` (the
    rule selects anew, the stall window restarts). `stall` is [on, speed, gradient, dwell].
    PAUSED at step `until` (before it) leaves the loop's state in `carry` (with carry[0] = 1):
    called again from k with it, the run goes on exactly as if it had not stopped.
    """
    stall_on = stall[0] != 0.0
    car = law.kind != POINT_MASS_LAW
    moving = motion.count.shape[0] > 0
    still = field.obstacles[:motion.first] if moving else field.obstacles
    if carry[0] != 0.0:  # going on after PAUSED
        head = int(carry[1])
        sum_f, sum_g, clearance = carry[2], carry[3], carry[5]
        carried = carry[4] != 0.0
        inverse_sum, sum_x, sum_y = carry[6], carry[7], carry[8]
    else:
        head = k_start + 1 if resume else k_start  # the stall window is rows head..k
        sum_f = sum_g = 0.0
        carried = False
        clearance = inverse_sum = sum_x = sum_y = 0.0
    for k in range(k_start, steps + 1):
        if k == until and k != k_start:
            carry[0], carry[1], carry[2], carry[3] = 1.0, float(head), sum_f, sum_g
            carry[4] = 1.0 if carried else 0.0
            carry[5], carry[6], carry[7], carry[8] = clearance, inverse_sum, sum_x, sum_y
            return PAUSED, k, x, y, theta, pv, pw, -1, x, y, False
        t = k * dt
        t_next = (k + 1) * dt  # the next row's t exactly (k dt + dt may differ by an ulp)
        yaw = theta
        if moving:
            place_obstacles(field.obstacles, motion, t)
        if not carried:  # else the safe step's last candidate had them, at this very state
            _, inverse_sum, sum_x, sum_y = barrier_sums(field, x, y)
            clearance = obstacle_clearance(field, x, y)
        carried = False
        # The gradient (28)-(29) of the row serves the command and the stall window.
        p, landmark, alpha, xl, yl = subsystem(rule, select(rule, x, y))
        f, g = gradient_from_sums(field, alpha, xl, yl, x, y, inverse_sum, sum_x, sum_y)
        reached = target_reached(x, y, field.a, field.b, target_radius)
        scale = math.nan
        if mode == SAMPLED:
            v, w, yaw = sampled_control(law, reached, f, g, theta, pv, pw, dt, max_accel,
                                        max_decel)
            v, w, scale = guarded_command(field, law, x, y, yaw, v, w, dt, guard, pending, k,
                                          motion)
        else:
            v, w = control_law(law, f, g, theta)
        if not (resume and k == k_start):
            r = out[k]
            r[T], r[X], r[Y], r[THETA], r[V], r[W] = t, x, y, theta, v, w
            r[STEER] = row_steering_angle(law, v, w)
            r[SUBSYSTEM], r[LANDMARK] = p, landmark
            r[LYAPUNOV] = lyapunov(field, alpha, xl, yl, x, y, inverse_sum)
            r[CLEARANCE] = clearance
            r[HELD_CLEARANCE] = clearance if mode == SAMPLED else math.nan  # no motion yet
            r[GUARD_SCALE] = scale
            if k == steps or (stop_at_target and reached):
                return (REACHED if reached else TIMEOUT), k, x, y, theta, pv, pw, -1, x, y, False
            if stall_on:
                if reached:
                    head = k + 1
                    sum_f = sum_g = 0.0
                else:
                    gradients[k, 0], gradients[k, 1] = f, g
                    sum_f += f
                    sum_g += g
                    while k - head >= 1 and t - out[head + 1, T] >= stall[3]:
                        sum_f -= gradients[head, 0]
                        sum_g -= gradients[head, 1]
                        head += 1
                    if at_rest(x - out[head, X], y - out[head, Y], t - out[head, T], sum_f,
                               sum_g, k - head + 1, stall[1], stall[2], stall[3]):
                        return STALLED, k, x, y, theta, pv, pw, -1, x, y, False
        held = -1
        kind = False
        if mode == SAMPLED:
            pv, pw = v, w
            tx, ty, tz = body_twist(v, w, yaw, car)
            if pending.shape[0]:  # the command of step k - d is applied; this one waits
                slot = pending[k % pending.shape[0]]
                tx, ty, tz, slot[0], slot[1], slot[2] = slot[0], slot[1], slot[2], tx, ty, tz
            nx, ny, nt = plant_rk4(field, law, x, y, theta, tx, ty, tz, dt)
            av, aw = twist_command(tx, ty, tz, theta, car)
            held_gap, nearest = motion_contact(still, car, law.eta, x, y, theta, av, aw, dt)
            if not held_gap > 0.0 and nearest >= 0:
                held = nearest
            if moving:
                j, is_struck, gap = held_moving_contact(field.obstacles, motion, car, t, t_next,
                                                        x, y, theta, nx, ny, nt)
                held_gap = min(held_gap, gap)
                if held < 0 and j >= 0:
                    held, kind = motion.first + j, is_struck
            out[k, HELD_CLEARANCE] = held_gap
        elif mode == PAPER:
            k1x, k1y, k1t = vehicle_rates(law, theta, v, w)  # the rates of the command in force
            nx, ny, nt = rk4_step(field, law, alpha, xl, yl, 0.0, 0.0, 0.0, False, x, y,
                                  theta, dt, k1x, k1y, k1t)
        else:
            k1x, k1y, k1t = vehicle_rates(law, theta, v, w)
            ok, nx, ny, nt, clearance, sums, reached_t = safe_step(
                field, law, alpha, xl, yl, x, y, theta, dt, safe_fraction, k1x, k1y, k1t,
                clearance, (inverse_sum, sum_x, sum_y), motion, t, t_next)
            inverse_sum, sum_x, sum_y = sums
            carried = True
            if not ok and not moving:
                return STEP_UNDERFLOW, k, x, y, theta, pv, pw, -1, x, y, False
            if not ok:  # the robot stops where it got to; is it struck there?
                j, _, _, _, cr, co = moving_contact(field.obstacles, motion, reached_t, t_next,
                                                    nx, ny, nx, ny, 0.0)
                if j >= 0:
                    return (COLLISION, k, nx, ny, nt, pv, pw, motion.first + j, nx, ny,
                            struck(cr, co))
                carried = False  # the sums at t_next: the next row's
        if mode == PAPER:
            hit = segment_hits_disks(still, x, y, nx, ny)
            if hit < 0 and moving:
                j, _, _, _, cr, co = moving_contact(field.obstacles, motion, t, t_next, x, y,
                                                    nx, ny, 0.0)
                if j >= 0:
                    hit, kind = motion.first + j, struck(cr, co)
        else:
            hit = held
        if hit >= 0:
            return COLLISION, k, x, y, theta, pv, pw, hit, nx, ny, kind
        x, y, theta = nx, ny, nt
    return TIMEOUT, steps, x, y, theta, pv, pw, -1, x, y, False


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


def check_run_memory(steps: float) -> None:
    """`ScenarioError` if a run of `steps` steps cannot be recorded in this machine's memory
    (a raised `integration.max_steps`): one line before the table is allocated."""
    reason = memory_refusal(steps + 1, BYTES_PER_RUN_STEP, "recorded steps (t_final / dt)")
    if reason is not None:
        raise ScenarioError("integration.t_final", f"{reason}; lower t_final or raise dt")


class Sensed(Protocol):
    """A world the robot learns while it runs (`lbcs_ros.runtime.scanned_run`): `simulate`
    stops every `period_steps` steps and calls `sense`, which may hand back a new system
    (more obstacles in its field, a new plan in its rule); `true_hit` checks the motion of
    steps k0..k1 - 1 (rows k0..k1 - 1 of the table, then `state` at k1) against the true
    world: (step, obstacle, x, y) of the first that entered one, or (step, obstacle, x, y,
    struck) when a moving obstacle may have reached the robot (`motion.struck`), else None."""

    period_steps: int

    def sense(self, k: int, state: State, system: System) -> System | None: ...

    def true_hit(self, table: np.ndarray, k0: int, k1: int, state: State
                 ) -> tuple[int, int, float, float] | tuple[int, int, float, float, bool] | None:
        ...


def simulate(system: System, start: State, dt: float, t_final: float, mode: str = "safe",
             safe_fraction: float = 0.5, stop_at_target: bool = True,
             stall: StallSettings | None = None, escape: EscapeSettings | None = None,
             limits: AccelerationLimits | None = None, guard: GuardSettings | None = None,
             delay_steps: int = 0, sensed: Sensed | None = None) -> Run:
    """Integrate from `start` until t_final, the target (if `stop_at_target`), or a failure.

    With `stall` settings a local minimum ends the run as "stalled" unless the rule answers
    it (`StallResponse`: the escape's virtual landmark, `stall`; the path rule's replan), for
    which (`stall_without_progress`) any `dwell` without progress is a stall. A stateful rule
    (`reset`) starts afresh. `limits` (sampled mode only) rate-limit the commands; the
    `guard` (sampled mode, on by default) scales each held command; `delay_steps` (sampled
    mode only) applies command k during step k + delay_steps. `sensed`: the world changes
    between chunks of `sensed.period_steps` (`Sensed`); without it the chunks are as they
    always were.
    """
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {mode!r}")
    if limits is not None and limits.enabled and mode != "sampled":
        key = "limits.max_accel" if limits.max_accel > 0.0 else "limits.max_decel"
        raise ScenarioError(key, f"only with integration.mode: sampled, not {mode} (a rate "
                            "limit acts between the commands of a sampled loop)")
    if delay_steps and mode != "sampled":
        raise ScenarioError("integration.delay_steps", f"only with integration.mode: sampled, "
                            f"not {mode} (a delay acts between the commands of a sampled loop)")
    guard = guard if guard is not None else GuardSettings()
    guard_data = np.array([1.0 if guard.enabled else 0.0, guard.hold(dt), guard.margin])
    pending = np.zeros((int(delay_steps), 3))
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
    check_run_memory(steps)
    out = np.empty((steps + 1, len(COLUMNS)))
    gradients = np.empty((steps + 1, 2))
    state = (float(start[0]), float(start[1]), float(start[2]))
    previous = (0.0, 0.0)
    carry = np.zeros(9)
    motion = system.motion
    field = system.field.data
    if motion.count.shape[0]:  # the run moves its own copy of the obstacles
        field = field._replace(obstacles=field.obstacles.copy())
    k, resume = 0, False
    next_sense, checked = 0, 0
    while True:  # in chunks; resumed from a stall with the rule's new landmark (or plan)
        until = k + CHUNK_STEPS
        if sensed is not None:
            if k >= next_sense:
                changed = sensed.sense(k, state, system)
                if changed is not None:  # the disks known now, the tracks (moving) among them
                    system = changed
                    field = system.field.data
                    motion = system.motion
                    if motion.count.shape[0]:
                        field = field._replace(obstacles=field.obstacles.copy())
                    carry[4] = 0.0  # the barrier sums of the new field, at this state
                next_sense = k + sensed.period_steps
            until = min(until, next_sense)
        status, k, *rest = integrate(
            field, system.law, system.rule.data, float(system.target_radius),
            MODES.index(mode), float(dt), steps, k, resume, *state, *previous,
            float(safe_fraction), bool(stop_at_target), window, *bounds, out, gradients,
            guard_data, pending, until, carry, motion)
        state, previous = (rest[0], rest[1], rest[2]), (rest[3], rest[4])
        if sensed is not None:
            hit = sensed.true_hit(out, checked, k, state)
            if hit is not None:  # into an obstacle the loop did not know (yet)
                status, k = COLLISION, hit[0]
                # the robot's, unless a moving obstacle reached it (`motion.struck`)
                rest[5], rest[6], rest[7] = hit[1], hit[2], hit[3]
                rest[8] = bool(hit[4]) if len(hit) > 4 else False
                break
            checked = k
        if status == PAUSED:  # a pending Ctrl-C is raised here
            resume = False
            continue
        carry[0] = 0.0
        # A planned run answers "no acceptable step" like a stall: a replan from here.
        answers = status == STALLED or (status == STEP_UNDERFLOW
                                        and getattr(rule, "replans_on_underflow", False))
        resume = answers and rule is not None and rule.on_stall(state[0], state[1])
        if not resume:
            break
    run = run_from_table(out[:k + 1], STATUSES[status], mode, dt)
    if status == COLLISION:
        run.collision = Collision(k * dt + dt, rest[6], rest[7], rest[5],
                                  "struck" if rest[8] else "robot")
    elif status == STALLED:
        run.stall = Stall(k * dt, state[0], state[1], int(out[k, SUBSYSTEM]),
                          int(out[k, LANDMARK]))
    if rule is not None:
        run.notes.update(rule.notes())  # virtual landmarks, replans, in order
    return run
