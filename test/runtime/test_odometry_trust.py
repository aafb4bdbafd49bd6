# SPDX-License-Identifier: Apache-2.0
"""Issue 21, items 3 and 4 without DDS: which odometry a node trusts (`OdomTrust`)."""

from __future__ import annotations

import pytest

from lbcs_ros.runtime.odometry import OdomTrust

pytestmark = pytest.mark.ros_free

S = 1_000_000_000


def test_one_publisher_with_stamps_forward_or_resent_is_trusted_silently() -> None:
    trust = OdomTrust()
    for stamp in (0, S, S, 2 * S):  # S twice: a lockstep resend
        assert trust.heard(stamp, 1) == (True, False, None)
    assert trust.heard(3 * S, 0) == (True, False, None)  # the graph lags: still one


def test_two_publishers_are_trusted_by_none_said_once_and_again_when_one_is_left() -> None:
    trust = OdomTrust()
    trust.heard(4 * S, 1)
    first = trust.heard(12 * S, 2)
    assert not first.trusted and first.text is not None and "\n" not in first.text
    assert "2 publishers; trusting none" in first.text
    assert [trust.heard(13 * S, 2).text for _ in range(100)] == [None] * 100  # said once
    assert "3 publishers" in (trust.heard(14 * S, 3).text or "")  # a change is said
    back = trust.heard(int(4.1 * S), 1)
    # The rogue's stamps were never taken, so the real ones are no restart.
    assert back.trusted and not back.restart
    assert back.text == "odom: one publisher again; trusting it"


def test_stamps_going_back_are_a_restart_said_in_one_line() -> None:
    trust = OdomTrust()
    trust.heard(21 * S + 800_000_000, 1)
    restart = trust.heard(0, 1)
    assert restart.trusted and restart.restart
    assert restart.text == ("odom: stamps went back from t = 21.800 s to t = 0.000 s: a "
                            "restart; forgetting the stamps before it")
    assert trust.heard(S // 10, 1) == (True, False, None)  # the new run goes on
