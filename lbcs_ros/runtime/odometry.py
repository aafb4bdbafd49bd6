# SPDX-License-Identifier: Apache-2.0
"""Which odometry a node trusts (no ROS in here): one publisher, stamps that move forward.

rclpy (Jazzy's 7.1, Kilted's too) hands a subscription callback the message's source and
receive times and sequence numbers, but not the publisher it came from, so two publishers
on `odom` cannot be told apart message by message. The rule therefore rests on what the
graph says and on the stamps:

- One publisher: odometry is trusted while exactly one publisher is matched on the topic.
  With two or more (a second driver, a stray `ros2 topic pub`, a bag played into a live
  robot) none is: the node says so in one line, and acts on no odometry until one is left
  (the controller commands zero, the detector plans no goal), because it cannot know which
  pose is the robot's. The graph can lag discovery by a moment; zero publishers (a
  publisher that already left) count as one.
- Stamps that move forward: a stamp equal to the last is a resend (lockstep) and is taken; a
  later one is the next; an earlier one is a restart (a simulator or driver started again,
  its stamps from 0, or a bag looped): said in one line, and the node forgets what it keyed
  by the stamps before it (`OdomTrust.heard` returns it as `restart`).
"""

from __future__ import annotations

from typing import NamedTuple


class Heard(NamedTuple):
    """What to do with one odometry message: act on it (`trusted`), forget the stamps
    before it (`restart`), and one line to log (`text`, None for nothing to say)."""

    trusted: bool
    restart: bool
    text: str | None


class OdomTrust:
    """The odometry one node acts on (module docstring: the rule)."""

    def __init__(self, topic: str = "odom") -> None:
        self.topic = topic
        self.last: int | None = None  # the latest stamp acted on (ns)
        self.crowded = 0  # publishers counted while untrusted (0: trusted)

    def heard(self, stamp: int, publishers: int) -> Heard:
        """Odometry at `stamp` (ns) while `publishers` publishers are matched on the topic."""
        if publishers > 1:
            said = None
            if publishers != self.crowded:
                said = (f"{self.topic}: {publishers} publishers; trusting none (acting on no "
                        "odometry) until one is left")
            self.crowded = publishers
            return Heard(False, False, said)
        said = None
        if self.crowded:
            said = f"{self.topic}: one publisher again; trusting it"
            self.crowded = 0
        restart = self.last is not None and stamp < self.last
        if restart:
            assert self.last is not None
            said = ((said + "; ") if said else "") + (
                f"{self.topic}: stamps went back from t = {self.last * 1e-9:.3f} s to "
                f"t = {stamp * 1e-9:.3f} s: a restart; forgetting the stamps before it")
        self.last = stamp
        return Heard(True, restart, said)
