# SPDX-License-Identifier: Apache-2.0
"""The controller's lockstep pairing of odom, action landmark and plan, without DDS."""

from __future__ import annotations

import pytest

from lbcs_ros.core import NO_LANDMARK
from lbcs_ros.runtime.pairing import LockstepPairing, Ready

pytestmark = pytest.mark.ros_free


@pytest.fixture
def system() -> object:
    return object()  # the plan's closed loop: carried along, never called here


def ready(key: int, system: object, ident: int = 0) -> Ready:
    return Ready(key, NO_LANDMARK, ident, system, (0.0, 0.0))  # type: ignore[arg-type]


def test_a_stamp_pairs_once_whichever_comes_first(system: object) -> None:
    pairing: LockstepPairing[str, str] = LockstepPairing()
    assert pairing.odom(1, "odom 1") is None
    odom, landmark = pairing.landmark(ready(1, system, ident=7))
    assert (odom, landmark.key, landmark.ident) == ("odom 1", 1, 7)
    assert pairing.landmark(ready(2, system)) is None
    assert pairing.odom(2, "odom 2")[0] == "odom 2"
    assert pairing.odom(2, "odom 2 again") is None  # nothing left to pair it with
    assert not pairing.odoms.get(1) and not pairing.landmarks


def test_an_odom_that_comes_again_is_answered_by_the_lockstep_rule(system: object) -> None:
    pairing: LockstepPairing[str, str] = LockstepPairing()
    pairing.odom(5, "odom")
    pairing.landmark(ready(5, system))
    assert not pairing.answered(4)
    pairing.answer(5, "cmd 5", matched=1)
    assert pairing.answered(5)
    assert pairing.again(5, stamped=False, matched_now=1) is None  # the second copy
    assert pairing.again(5, stamped=False, matched_now=1) == "cmd 5"  # the third: lost
    assert pairing.again(5, stamped=False, matched_now=1) is None  # counted from 1 again
    assert pairing.again(5, stamped=False, matched_now=2) == "cmd 5"  # a new reader
    assert pairing.answers[5].matched == 2
    assert pairing.again(5, stamped=True, matched_now=2) == "cmd 5"  # matched by stamp


def test_memory_is_bounded(system: object) -> None:
    pairing: LockstepPairing[int, int] = LockstepPairing(memory=3)
    for k in range(10):
        pairing.odom(k, k)
        pairing.landmark(ready(100 + k, system))
        pairing.answer(k, k, 0)
    assert list(pairing.odoms) == [7, 8, 9]
    assert list(pairing.landmarks) == [107, 108, 109]
    assert list(pairing.answers) == [7, 8, 9]
