# SPDX-License-Identifier: Apache-2.0
"""Stamp pairing: which odom, action landmark and plan belong together (no ROS in here).

Every message of the control loop carries the stamp of the odom it answers (ns,
`lbcs_ros.runtime.stamps`); no message on one topic is ordered against another. The
controller pairs, by stamp:

- each action landmark with the plan its `lbcs/plan_stamp` names (`PlanFollower`; the
  protocol is in `lbcs_ros.runtime.goals`), real time and lockstep alike;
- in lockstep, each odom with its action landmark, answering every stamp once and again
  only by the rule of `lbcs_ros.runtime.lockstep` (`LockstepPairing`).

Nothing waits for what is not coming: every table keeps the last `MEMORY` stamps.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, NamedTuple, TypeVar

from lbcs_ros.core import Subsystem, System
from lbcs_ros.core.potentials import FloatArray
from lbcs_ros.core.vehicles import State
from lbcs_ros.runtime.goals import PLAN_HISTORY, PlanInputs
from lbcs_ros.runtime.lockstep import should_answer_again
from lbcs_ros.runtime.map_frame import NO_DISKS

MEMORY = 1000  # stamps remembered while pairing, and answered
Odom = TypeVar("Odom")  # what an odom brings (the message and its pose)
A = TypeVar("A")  # what answered it (the command sent)
# A plan's two messages paired: id, start, goal, disks, target radius (PlanParts).
Whole = tuple[int, State, tuple[float, float], FloatArray, float]


class Ready(NamedTuple):
    """The action landmark `point` of stamp `key` read in plan `ident` (its closed loop
    `system`): `sub` is None if the point is no landmark of that plan."""

    key: int
    sub: Subsystem | None
    ident: int
    system: System
    point: tuple[float, float]


class PlanFollower:
    """The controller's side: each stamp's action landmark, read in the plan it came from.

    `build(None)` is the closed loop of the scenario's own plan, `build(PlanInputs)` that
    of a plan from the detector (`Plan`'s inputs: its pose, goal and obstacles). Until the
    detector's plan stamps are heard (`expect_stamps`, or a first stamp), a landmark is read
    in the scenario's own plan: that is the plan in force until a goal comes, and a goal's
    plan only comes into force after the detector has sent stamps. From then on a landmark
    waits for its stamp, and a stamp for its plan.

    DDS matches the two ends of a link separately, so the first stamps can be lost although
    this end sees the detector's publisher. Once a stamp is heard, a landmark older than every
    stamp heard, with no goal's plan known in force at or before it, is therefore read in the
    scenario's own plan, instead of waiting for a stamp that will never come.
    """

    def __init__(self, build: Callable[[PlanInputs | None], System]) -> None:
        self.build = build
        self.inputs: OrderedDict[int, PlanInputs | None] = OrderedDict({0: None})
        self.systems: dict[int, System] = {0: build(None)}
        self.points: OrderedDict[int, tuple[float, float]] = OrderedDict()
        self.stamps: OrderedDict[int, int] = OrderedDict()
        self.stamped = False
        self.first_stamp: int | None = None  # the oldest stamp key heard

    def expect_stamps(self) -> None:
        self.stamped = True

    def rebuild(self) -> None:
        """Every known plan again, after the scenario changed (gains, v_max)."""
        self.systems = {ident: self.build(inputs) for ident, inputs in self.inputs.items()}

    def add_plan(self, ident: int, start: State, goal: tuple[float, float],
                 obstacles: FloatArray = NO_DISKS, target_radius: float = 0.0
                 ) -> list[Ready]:
        """A plan from lbcs/plan (with its target radius, 0: the scenario's) and its
        lbcs/obstacles; raises ScenarioError if it cannot be rebuilt here."""
        inputs = PlanInputs(start, goal, obstacles, target_radius)
        known = self.inputs.get(ident)
        if ident == 0 or (known is not None and known.key() == inputs.key()):
            return []  # the scenario's own, or one heard before (transient local)
        # A new plan with a known id: one of a run before the odometry restarted.
        self.inputs.pop(ident, None)
        self.systems[ident] = self.build(inputs)
        self.inputs[ident] = inputs
        while len(self.inputs) > PLAN_HISTORY + 1:
            old, _ = next((k, v) for k, v in self.inputs.items() if k != 0)
            del self.inputs[old], self.systems[old]
        return [r for key, want in list(self.stamps.items()) if want == ident
                for r in self._release(key)]

    def restart(self) -> None:
        """The odometry restarted (stamps went back): the stamps and landmarks waiting are of
        the run before; the plans known stay (a goal's plan stays in force)."""
        self.points.clear()
        self.stamps.clear()
        self.first_stamp = None

    def add_stamp(self, key: int, ident: int) -> list[Ready]:
        self.stamped = True
        earlier: list[Ready] = []
        if self.first_stamp is None or key < self.first_stamp:
            self.first_stamp = key
            # Landmarks that waited for stamps lost before this one.
            earlier = [r for old in [k for k in self.points if k < key]
                       for r in self._release(old)]
        self.stamps[key] = ident
        bound(self.stamps)
        return earlier + self._release(key)

    def add_landmark(self, key: int, x: float, y: float) -> list[Ready]:
        self.points[key] = (x, y)
        bound(self.points)
        return self._release(key)

    def _release(self, key: int) -> list[Ready]:
        point = self.points.get(key)
        if point is None:
            return []
        if key in self.stamps:
            ident = self.stamps[key]
        elif self.stamped and not self._before_stamps(key):
            return []  # its plan stamp is on the way
        else:
            ident = 0
        system = self.systems.get(ident)
        if system is None:
            return []  # its plan is on the way
        del self.points[key]
        self.stamps.pop(key, None)
        return [Ready(key, system.subsystem_at_point(*point), ident, system, point)]


    def _before_stamps(self, key: int) -> bool:
        """True if `key` precedes every stamp heard and no goal's plan can be in force there."""
        if self.first_stamp is None or key >= self.first_stamp:
            return False
        return not any(0 < ident <= key for ident in self.systems)




class PlanParts:
    """A plan's two messages, lbcs/plan (its pose and goal) and lbcs/obstacles (its disks),
    paired by the plan's id: every plan the detector publishes has both (reliable,
    transient local), in either order. The last `PLAN_HISTORY` ids of each are kept."""

    def __init__(self) -> None:
        self.paths: OrderedDict[int, tuple[State, tuple[float, float], float]] = OrderedDict()
        self.disks: OrderedDict[int, FloatArray] = OrderedDict()

    def path(self, ident: int, start: State, goal: tuple[float, float],
             target_radius: float = 0.0) -> Whole | None:
        self.paths[ident] = (start, goal, target_radius)
        bound(self.paths, PLAN_HISTORY)
        return self._pair(ident)

    def obstacles(self, ident: int, disks: FloatArray) -> Whole | None:
        self.disks[ident] = disks
        bound(self.disks, PLAN_HISTORY)
        return self._pair(ident)

    def _pair(self, ident: int) -> Whole | None:
        """(id, start, goal, disks, target radius): `PlanFollower.add_plan`'s arguments."""
        if ident not in self.paths or ident not in self.disks:
            return None
        start, goal, radius = self.paths.pop(ident)
        return ident, start, goal, self.disks.pop(ident), radius


class Answer(NamedTuple, Generic[A]):
    """The command sent for a stamp, the cmd_vel readers matched when it went out, and the
    copies of that odom since."""

    sent: A
    matched: int
    copies: int


class LockstepPairing(Generic[Odom, A]):
    """Lockstep: odom k and action landmark k (read in its plan) paired by stamp.

    `odom` and `landmark` return the pair once both are in, never twice; `answer` records
    what was sent for it, and `again` says whether an odom that comes again is answered
    again (`lockstep.should_answer_again`) and with what.
    """

    def __init__(self, memory: int = MEMORY) -> None:
        self.memory = memory
        self.odoms: OrderedDict[int, Odom] = OrderedDict()
        self.landmarks: OrderedDict[int, Ready] = OrderedDict()
        self.answers: OrderedDict[int, Answer[A]] = OrderedDict()

    def answered(self, key: int) -> bool:
        return key in self.answers

    def odom(self, key: int, odom: Odom) -> tuple[Odom, Ready] | None:
        self.odoms[key] = odom
        return self._pair(key)

    def landmark(self, ready: Ready) -> tuple[Odom, Ready] | None:
        self.landmarks[ready.key] = ready
        return self._pair(ready.key)

    def _pair(self, key: int) -> tuple[Odom, Ready] | None:
        pair = None
        if key in self.odoms and key in self.landmarks:
            pair = (self.odoms.pop(key), self.landmarks.pop(key))
        bound(self.odoms, self.memory)
        bound(self.landmarks, self.memory)
        return pair

    def answer(self, key: int, sent: A, matched: int) -> None:
        """`sent` answered stamp `key`, with `matched` cmd_vel readers counted before it went
        out (a reader matched while it went out may have missed it: volatile)."""
        self.answers[key] = Answer(sent, matched, 1)
        bound(self.answers, self.memory)

    def again(self, key: int, stamped: bool, matched_now: int) -> A | None:
        """Odom `key` came again: the answer to send again, or None (`answers` updated)."""
        sent, matched, copies = self.answers[key]
        copies += 1
        resend = should_answer_again(stamped, matched_now, matched, copies)
        # copies of odom k since its answer last went out
        self.answers[key] = Answer(sent, max(matched_now, matched), 1 if resend else copies)
        return sent if resend else None


def bound(pending: OrderedDict[int, object], memory: int = MEMORY) -> None:
    """Forget the oldest stamps beyond `memory`."""
    while len(pending) > memory:
        pending.popitem(last=False)
