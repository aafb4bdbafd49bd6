# SPDX-License-Identifier: Apache-2.0
"""The maps acceptance on a few seeded pairs (bench/maps_acceptance.py runs 200 per map):
every pair the flood fill connects is reached without touching a cell, every other pair is
unreachable before moving."""

from __future__ import annotations

import pytest
from map_worlds import ROOM, SHARED_MAPS, evaluate

# ROS-free planning on the shipped maps: the same on each distro,
# so CI runs it on Jazzy only (docs/development.md).
pytestmark = pytest.mark.one_distro


def _check(result: dict[str, object], modes: tuple[str, ...]) -> None:
    summary = result["summary"]
    assert isinstance(summary, dict)
    assert summary["separated_unreachable"] == summary["separated"]
    assert summary["connected_unplanned"] == 0
    for mode in modes:
        assert summary[mode]["collisions"] == 0
        assert summary[mode]["reached"] == summary["connected"], summary[mode]["not_reached"]


@pytest.mark.parametrize("model", ["point_mass", "car"])
def test_room(model: str) -> None:
    result = evaluate(model, ROOM, 12, 2, ("safe",))  # seed 2 draws pairs in the closet
    summary = result["summary"]
    assert isinstance(summary, dict) and summary["separated"] > 0  # the closet
    _check(result, ("safe",))


@pytest.mark.skipif(not (SHARED_MAPS / "tb3_sandbox.yaml").is_file(),
                    reason=f"Nav2's maps are not at {SHARED_MAPS} (set LBCS_SHARED_MAPS)")
@pytest.mark.parametrize("model", ["point_mass", "car"])
def test_tb3_sandbox(model: str) -> None:
    _check(evaluate(model, SHARED_MAPS / "tb3_sandbox.yaml", 4, 1, ("safe",)), ("safe",))
