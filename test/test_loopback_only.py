# SPDX-License-Identifier: Apache-2.0
"""DDS traffic stays on loopback: a publisher and a subscriber process run under strace and
every network destination they send to (or connect to) must be 127.0.0.0/8 or ::1.

What this guards (observed with rmw_fastrtps on Jazzy and Kilted): with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, discovery goes by unicast to 127.0.0.1 ports and
user data by shared memory or UDP to 127.0.0.1; nothing is sent to multicast or to eth0.
The participants do bind a send socket to eth0 and list eth0's address among the locators
they announce (inside datagrams sent to 127.0.0.1); peers on this host map those to
loopback. A Fast DDS XML profile cannot change that: in LOCALHOST mode rmw_fastrtps appends
its own unrestricted UDPv4 transport to whatever the profile configures.
"""

from __future__ import annotations

import importlib.util
import ipaddress
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

STRACE = shutil.which("strace")
HAVE_RCLPY = importlib.util.find_spec("rclpy") is not None

# One script, three roles: `pair` starts a `pub` and a `sub` process and waits for both.
PUBSUB = textwrap.dedent(
    """
    import os, subprocess, sys, time

    role = sys.argv[1]
    stop = __file__ + ".stop"  # the publisher runs until the subscriber is done
    if role == "pair":
        pub = subprocess.Popen([sys.executable, __file__, "pub"])
        sub = subprocess.run([sys.executable, __file__, "sub"], timeout=60)
        open(stop, "w").close()
        pub.wait(timeout=60)
        sys.exit(sub.returncode or pub.returncode)

    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import String

    rclpy.init()
    node = Node("loopback_" + role)
    got = []
    if role == "pub":
        pub = node.create_publisher(String, "loopback_chatter", 10)
        node.create_timer(0.05, lambda: pub.publish(String(data="ping")))
        deadline = time.monotonic() + 30
    else:
        node.create_subscription(String, "loopback_chatter", lambda m: got.append(m.data), 10)
        deadline = time.monotonic() + 20
    while time.monotonic() < deadline and len(got) < 5 and not os.path.exists(stop):
        rclpy.spin_once(node, timeout_sec=0.05)
    print(role, "received", len(got), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if role == "pub" or len(got) >= 5 else 1)
    """
)

# strace renders socket addresses as e.g.
#   {sa_family=AF_INET, sin_port=htons(7412), sin_addr=inet_addr("127.0.0.1")}
#   {sa_family=AF_INET6, sin6_port=htons(7412), ..., inet_pton(AF_INET6, "::1", &sin6_addr), ...}
# AF_UNIX (lttng, nscd) and AF_NETLINK (interface listing) are not network traffic.
INET4 = re.compile(r'sin_addr=inet_addr\("([^"]+)"\)')
INET6 = re.compile(r'inet_pton\(AF_INET6, "([^"]+)"')


def destinations(trace: str) -> list[str]:
    return INET4.findall(trace) + INET6.findall(trace)


def is_loopback(address: str) -> bool:
    ip = ipaddress.ip_address(address)
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        ip = ip.ipv4_mapped
    return ip.is_loopback


def test_destination_parser() -> None:
    trace = (
        '12 sendto(3, "x", 1, 0, {sa_family=AF_INET, sin_port=htons(7400), '
        'sin_addr=inet_addr("239.255.0.1")}, 16) = 1\n'
        "12 connect(4, {sa_family=AF_INET6, sin6_port=htons(7400), sin6_flowinfo=htonl(0), "
        'inet_pton(AF_INET6, "::1", &sin6_addr), sin6_scope_id=0}, 28) = 0\n'
        '12 connect(5, {sa_family=AF_UNIX, sun_path="/var/run/nscd/socket"}, 110) = -1\n'
    )
    assert destinations(trace) == ["239.255.0.1", "::1"]
    assert [is_loopback(a) for a in destinations(trace)] == [False, True]
    assert is_loopback("127.0.0.53") and is_loopback("::ffff:127.0.0.1")
    assert not is_loopback("192.0.2.2") and not is_loopback("0.0.0.0")


def _strace_works() -> bool:
    # ptrace may be forbidden (e.g. in an unprivileged container).
    done = subprocess.run([STRACE, "-f", "-o", "/dev/null", "true"], capture_output=True)
    return done.returncode == 0


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy is not installed (run scripts/setup_env.sh)")
@pytest.mark.skipif(STRACE is None, reason="strace is not installed (apt-get install strace)")
def test_pub_sub_sends_only_to_loopback(tmp_path: Path, ros_env: dict[str, str]) -> None:
    if not _strace_works():
        pytest.skip("strace cannot trace processes here (ptrace not permitted)")
    assert ros_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    script = tmp_path / "pubsub.py"
    script.write_text(PUBSUB)
    trace_file = tmp_path / "strace.txt"
    cmd = [
        STRACE, "-f", "-qq", "-o", str(trace_file),
        "-e", "trace=sendto,sendmsg,sendmmsg,connect", "-e", "signal=none",
        sys.executable, str(script), "pair",
    ]  # fmt: skip
    done = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"pub/sub pair failed:\n{done.stdout}\n{done.stderr}"
    assert "sub received" in done.stdout

    seen = destinations(trace_file.read_text())
    # Discovery with LOCALHOST is unicast UDP to 127.0.0.1; seeing none means the trace or
    # its parsing is broken, not that the traffic is clean.
    assert seen, "no IP destinations in the strace output"
    foreign = sorted({a for a in seen if not is_loopback(a)})
    assert not foreign, f"DDS sent to non-loopback addresses: {foreign}"
