# SPDX-License-Identifier: Apache-2.0
"""The hierarchical rule (12)/(26), the detection region of Def. 8.1 and rule (39)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbcs_ros.core import ScenarioError
from lbcs_ros.core.switching import DetectionRegion, DetectionRule, HierarchicalRule, wrap

PSI = math.pi / 4


def test_wrap_angle_range() -> None:
    assert wrap(math.pi) == pytest.approx(math.pi)
    assert wrap(-math.pi) == pytest.approx(math.pi)
    assert wrap(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap(0.1 - 2 * math.pi) == pytest.approx(0.1)


def detected(x: float, y: float, landmarks: list[tuple[float, float]],
             target: tuple[float, float], r: float = 5.0, psi: float = PSI) -> list[bool]:
    return DetectionRegion(r, psi).detected(x, y, np.array(landmarks, dtype=float),
                                            target).tolist()


def test_bearing_straddling_the_pi_cut() -> None:
    """Target due west (Phi = pi); landmarks just above and below the cut are both inside.

    Literally |Psi - Phi| is ~2 pi for the one below; wrapped it is 0.1 rad.
    """
    robot, target = (0.0, 0.0), (-20.0, 0.0)
    above = (-3.0 * math.cos(0.1), 3.0 * math.sin(0.1))    # Psi = pi - 0.1
    below = (-3.0 * math.cos(0.1), -3.0 * math.sin(0.1))   # Psi = -pi + 0.1
    assert detected(*robot, [above, below], target) == [True, True]
    outside = (-3.0 * math.cos(PSI + 0.05), -3.0 * math.sin(PSI + 0.05))
    assert detected(*robot, [outside], target) == [False]


def test_landmark_exactly_at_range_is_detected() -> None:
    assert detected(0.0, 0.0, [(5.0, 0.0), (5.0 + 1e-9, 0.0)], (20.0, 0.0)) == [True, False]


def test_half_angle_boundary() -> None:
    edge = (3.0 * math.cos(PSI * (1 - 1e-9)), 3.0 * math.sin(PSI * (1 - 1e-9)))
    beyond = (3.0 * math.cos(PSI * 1.01), 3.0 * math.sin(PSI * 1.01))
    assert detected(0.0, 0.0, [edge, beyond], (20.0, 0.0)) == [True, False]


def test_landmark_behind_the_robot_is_not_detected() -> None:
    # Behind relative to the target: bearing off by pi, and farther from the target.
    assert detected(0.0, 0.0, [(-2.0, 0.0)], (20.0, 0.0)) == [False]


def test_condition_3_landmark_no_farther_from_target_than_robot() -> None:
    # In the sector and in range, but beyond the target: farther from it than the robot is.
    assert detected(0.0, 0.0, [(4.5, 0.0), (4.9, 0.0)], (2.0, 0.0), r=5.0) == [False, False]
    # Exactly as far from the target as the robot (2.0) still counts: the rule says <=.
    assert detected(0.0, 0.0, [(1.0, 0.0), (3.0, 0.0), (4.0, 0.0)], (2.0, 0.0)) == [
        True, True, True]


def test_rule_39_picks_detected_landmark_nearest_target() -> None:
    landmarks = np.array([[2.0, 0.5], [4.0, -0.5], [9.0, 0.0], [3.0, 3.5]])
    rule = DetectionRule(landmarks, (20.0, 0.0), DetectionRegion(5.0, PSI), lam=0.1)
    assert rule.detected(0.0, 0.0).tolist() == [True, True, False, False, False]
    sub = rule.select(0.0, 0.0)
    assert (sub.p, sub.landmark, sub.alpha, sub.xl, sub.yl) == (2, 1, 0.1, 4.0, -0.5)


def test_rule_39_none_detected_means_no_landmark() -> None:
    rule = DetectionRule(np.array([[-3.0, 0.0]]), (20.0, 0.0), DetectionRegion(5.0, PSI), 0.1)
    sub = rule.select(0.0, 0.0)
    assert (sub.p, sub.landmark, sub.alpha) == (0, -1, 0.0)


def test_rule_39_target_is_landmark_n_plus_1() -> None:
    rule = DetectionRule(np.array([[-3.0, 0.0], [1.0, 5.0]]), (3.0, 0.0),
                         DetectionRegion(5.0, PSI), 0.1)
    sub = rule.select(0.0, 0.0)
    assert (sub.p, sub.landmark, sub.xl, sub.yl) == (3, 2, 3.0, 0.0)


def hierarchical() -> HierarchicalRule:
    # Given out of order on purpose: ranked by distance from the start (8).
    landmarks = np.array([[0.0, 6.0], [2.0, 0.0], [0.0, 4.0]])
    return HierarchicalRule((0.0, 0.0), landmarks, (10.0, 0.0), alpha=[0.1, 0.2, 0.3, 0.4])


def test_hierarchical_ranks_by_distance_from_start() -> None:
    rule = hierarchical()
    assert rule.thresholds == [2.0, 4.0, 6.0]
    assert [(s.p, s.landmark, s.alpha) for s in rule.subsystems] == [
        (1, 1, 0.2), (2, 2, 0.3), (3, 0, 0.1), (4, 3, 0.4)]


@pytest.mark.parametrize(("d", "p"), [
    (0.0, 1), (2.0 - 1e-12, 1), (2.0, 2), (3.9, 2), (4.0, 3), (6.0 - 1e-12, 3), (6.0, 4),
    (10.0, 4), (15.0, 4),
])
def test_hierarchical_band_boundaries(d: float, p: int) -> None:
    """(12): p is active while d_LM(p-1) <= d < d_LMp, d measured from the start."""
    rule = hierarchical()
    for angle in (0.0, 2.0, -2.5):  # only the distance from the start matters
        assert rule.select(d * math.cos(angle), d * math.sin(angle)).p == p


def test_hierarchical_landmark_beyond_target_is_an_error() -> None:
    with pytest.raises(ScenarioError, match=r"landmarks\[1\].*nearer than the target"):
        HierarchicalRule((0.0, 0.0), np.array([[1.0, 0.0], [0.0, 12.0]]), (10.0, 0.0),
                         alpha=[1.0, 1.0, 1.0])


def test_landmark_at_maps_points_back_to_ids() -> None:
    from lbcs_ros.core.switching import landmark_at

    rule = hierarchical()
    assert landmark_at(rule, 0.0, 4.0) == 2
    assert landmark_at(rule, 10.0, 0.0) == 3  # the target is id n
    assert landmark_at(rule, 0.0, 4.001) == -1
    assert rule.subsystem_of(2).p == 2 and rule.subsystem_of(0).p == 3
    det = DetectionRule(np.array([[1.0, 1.0]]), (5.0, 5.0), DetectionRegion(5.0, PSI), 0.1)
    assert landmark_at(det, 5.0, 5.0) == 1 and det.subsystem_of(1).p == 2
    assert det.subsystem_of(-1).p == 0
