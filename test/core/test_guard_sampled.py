# SPDX-License-Identifier: Apache-2.0
"""--mode sampled with the held-command guard: no held command enters an obstacle.

The worlds are the core reference's sampled runs (test/core_reference.py, 49): without the
guard (as the reference records them) 13 collide, 20 with each command one step late; with
it none, and 32 reach the target either way (22 and 16 without).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from core_reference import Case, cases

from lbcs_ros.core import Run
from lbcs_ros.core.errors import ScenarioError
from lbcs_ros.core.guard import GuardSettings

pytestmark = pytest.mark.ros_free

SAMPLED = [c for c in cases() if c.mode == "sampled"]


def guarded_run(case: Case, delay: int, guard: GuardSettings | None = None) -> Run:
    """The case's world in sampled mode, its commands applied `delay` steps late."""
    try:
        scenario = case.scenario()
    except ScenarioError:
        pytest.skip("the world cannot be placed")
    integration = dataclasses.replace(scenario.integration, delay_steps=delay)
    return dataclasses.replace(scenario, integration=integration,
                               guard=guard or GuardSettings()).run("sampled")


@pytest.mark.parametrize("delay", [0, 1])
@pytest.mark.parametrize("case", SAMPLED, ids=[c.key for c in SAMPLED])
def test_no_held_command_enters_an_obstacle(case: Case, delay: int) -> None:
    run = guarded_run(case, delay)
    assert run.status != "collision", (run.collision, case.key)
    held = run["held_clearance"]
    assert np.all(held[np.isfinite(held)] > 0.0)  # over the whole motion, not at rows only
    scale = run["guard_scale"]
    assert np.all((scale >= 0.0) & (scale <= 1.0))


def test_without_the_guard_these_worlds_collide() -> None:
    """The worlds above are a test of the guard: unguarded, 13 collide (20 one step late)."""
    off = GuardSettings(enabled=False)
    collided = {delay: sum(guarded_run(c, delay, off).status == "collision" for c in SAMPLED)
                for delay in (0, 1)}
    assert collided[0] >= 10 and collided[1] >= 10, collided
