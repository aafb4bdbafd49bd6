# SPDX-License-Identifier: Apache-2.0
"""When the simulator takes step 0, from the match counts alone."""

from __future__ import annotations

import pytest

from lbcs_ros.runtime.safety import CommandHold
from lbcs_ros.runtime.start import PipelineStart, Poll

pytestmark = pytest.mark.ros_free


def test_waits_for_the_pipeline_then_the_start_delay() -> None:
    gate = PipelineStart(peers=2, clock_peers=0, start_delay=0.5, lockstep=False)
    first = gate.poll(0.0, 1, 1, 0)
    assert not first.start and first.stand
    assert first.text == ("waiting for 2 odom subscriber(s) and a cmd_vel publisher (have 1, 1)"
                          "; publishing the start pose, standing still")
    assert gate.poll(0.5, 1, 1, 0) == Poll()  # said once; stands once a second
    assert gate.poll(1.0, 1, 1, 0) == Poll(stand=True)
    assert gate.poll(1.1, 2, 1, 0) == Poll()  # connected: the delay runs
    assert gate.poll(1.3, 1, 1, 0) == Poll()  # lost: the delay starts again
    assert gate.poll(1.4, 2, 1, 0) == Poll()
    assert gate.poll(1.8, 2, 1, 0) == Poll()
    assert gate.poll(1.9, 2, 1, 0) == Poll(start=True)


def test_clock_subscribers_and_lockstep() -> None:
    gate = PipelineStart(peers=1, clock_peers=1, start_delay=0.0, lockstep=True)
    poll = gate.poll(0.0, 1, 1, 0)
    assert poll == Poll(text="waiting for 1 odom subscriber(s) and a cmd_vel publisher and 1 "
                        "/clock subscriber(s) (have 1, 1, 0)")
    assert gate.poll(0.1, 1, 1, 1) == Poll(start=True)


def test_no_peers_starts_at_once() -> None:
    gate = PipelineStart(peers=0, clock_peers=0, start_delay=10.0, lockstep=False)
    assert gate.poll(0.0, 0, 0, 0) == Poll(start=True)


def test_an_answer_to_an_earlier_step_is_newest_but_not_this_steps() -> None:
    hold = CommandHold(timeout=0.5, wait=0.2)
    hold.asked(0.0)
    hold.command((0.3, 0.0, 0.1), 0.05, for_this_step=False)
    assert hold.twist == (0.3, 0.0, 0.1) and not hold.ready(0.1)
    assert hold.current(0.1) == ((0.0, 0.0, 0.0), None)  # never fresh: nothing came for it
    hold.command((0.4, 0.0, 0.0), 0.15)
    assert hold.ready(0.15) and hold.current(0.15) == ((0.4, 0.0, 0.0), None)
