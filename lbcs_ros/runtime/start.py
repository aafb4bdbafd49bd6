# SPDX-License-Identifier: Apache-2.0
"""When the simulator takes step 0: once the pipeline looks connected, and a little later.

DDS matches the two ends of a topic separately: the far end of a link that looks connected
from here can lag, and what is sent before it catches up is lost. So step 0 waits for
`peers` odom subscribers and a cmd_vel publisher (and `clock_peers` /clock subscribers),
then `start_delay` s more; `peers` 0 starts at once. Until then the waiting is said once,
and in real time the start pose goes out about once a second (the vehicle stands still).
ROS-free: the node passes the match counts.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Poll(NamedTuple):
    """What the simulator does now: start, publish the start pose standing, say `text`."""

    start: bool = False
    stand: bool = False
    text: str | None = None


class PipelineStart:
    def __init__(self, peers: int, clock_peers: int, start_delay: float, lockstep: bool) -> None:
        self.peers = peers
        self.clock_peers = clock_peers
        self.start_delay = start_delay
        self.lockstep = lockstep
        self.connected_since: float | None = None
        self.waiting_said = False
        self.last_standing = -math.inf

    def connected(self, odom_subs: int, cmd_pubs: int, clock_subs: int) -> bool:
        if clock_subs < self.clock_peers:
            return False
        return self.peers == 0 or (odom_subs >= self.peers and cmd_pubs > 0)

    def poll(self, now: float, odom_subs: int, cmd_pubs: int, clock_subs: int) -> Poll:
        """Before step 0, at wall time `now` (s) with these many matched ends."""
        if self.connected(odom_subs, cmd_pubs, clock_subs):
            if self.connected_since is None:
                self.connected_since = now
            return Poll(start=self.peers == 0 or now - self.connected_since >= self.start_delay)
        self.connected_since = None
        text = None
        if not self.waiting_said:
            self.waiting_said = True
            text = (f"waiting for {self.peers} odom subscriber(s) and a cmd_vel publisher"
                    + (f" and {self.clock_peers} /clock subscriber(s)" if self.clock_peers
                       else "")
                    + f" (have {odom_subs}, {cmd_pubs}"
                    + (f", {clock_subs}" if self.clock_peers else "")
                    + ")" + ("" if self.lockstep else
                             "; publishing the start pose, standing still"))
        stand = not self.lockstep and now - self.last_standing >= 1.0
        if stand:
            self.last_standing = now
        return Poll(stand=stand, text=text)
