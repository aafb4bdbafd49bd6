# SPDX-License-Identifier: Apache-2.0
"""Lockstep with an unstamped cmd_vel (Twist): which command answers which odom (ROS-free).

A TwistStamped answer carries the stamp of the odom it answers, and is paired by it. A Twist
carries nothing, so the two ends keep one rule between them:

- The controller answers each odom once. When the same odom comes again (the simulator sends
  it again after `lockstep_resend` without an answer), it answers again only if a cmd_vel
  reader has matched since it answered (that reader may have missed the answer), or when it
  is the second copy since the answer last went out (the answer was lost, or not taken):
  `should_answer_again`.
- An answer sent again reaches every reader, the simulator too, which may have had the first
  one already, only late. So after step k's odom went out n times, up to n - 1 copies of step
  k's answer may follow the one taken, and all of them come before step k + 1's answer (one
  writer, in order). They are the same message: `UnstampedAnswers` takes a command equal to
  step k's, bit for bit, as one of them while any may still come. A step k + 1 answer that
  happens to equal step k's is then taken when the controller answers its odom again.
"""

from __future__ import annotations

Command = tuple[float, float, float]


def should_answer_again(stamped: bool, matched_now: int, matched_then: int, copies: int) -> bool:
    """Whether the controller sends its answer to an odom again: `copies` of the odom have
    come since the answer last went out (this one included), to `matched_then` readers."""
    return stamped or matched_now > matched_then or copies >= 3


class UnstampedAnswers:
    """The simulator's side: which Twist, in lockstep, is the answer to the step it waits for."""

    def __init__(self) -> None:
        self.copies = 0  # of the odom of the step waited for
        self.spare = 0  # copies of the last answer taken that may still come
        self.last: Command | None = None

    def odom_sent(self) -> None:
        self.copies += 1

    def take(self, command: Command) -> bool:
        """True if `command` answers the step waited for, False if it is a copy of the last."""
        if self.spare > 0 and command == self.last:
            self.spare -= 1
            return False
        self.spare = max(self.copies - 1, 0)
        self.copies = 0
        self.last = command
        return True
