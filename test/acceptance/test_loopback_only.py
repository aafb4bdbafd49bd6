# SPDX-License-Identifier: Apache-2.0
"""DDS stays on loopback: every network destination the processes send to (strace), and
every UDP socket they bind (/proc/net/udp, udp6), is 127.0.0.0/8 or ::1.

What this guards (observed with rmw_fastrtps on Jazzy and Kilted): with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone, discovery goes by unicast to 127.0.0.1 and
user data by shared memory or UDP to 127.0.0.1, but the rmw appends an unrestricted UDPv4
transport: each participant binds its discovery ports on 0.0.0.0 and send sockets on
0.0.0.0 and on eth0's address. The Fast DDS profile config/fastdds_localhost.xml (set by
`lbcs_ros.ros.dds.localhost_env`, scripts/ros_env.sh and the `ros_env` fixture, with the
range SYSTEM_DEFAULT so that the rmw keeps the profile's transports) binds 127.0.0.1 only.
"""

from __future__ import annotations

import importlib.util
import ipaddress
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import SCENARIOS, RosHarness

from lbcs_ros.ros import dds
from lbcs_ros.ros.processes import NODES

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
    assert ros_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] in ("LOCALHOST", "SYSTEM_DEFAULT")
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
    # Discovery on loopback is unicast UDP to 127.0.0.1; seeing none means the trace or
    # its parsing is broken, not that the traffic is clean.
    assert seen, "no IP destinations in the strace output"
    foreign = sorted({a for a in seen if not is_loopback(a)})
    assert not foreign, f"DDS sent to non-loopback addresses: {foreign}"


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy is not installed (run scripts/setup_env.sh)")
def test_a_running_pipeline_binds_loopback_addresses_only(ros: RosHarness) -> None:
    """The three nodes and this test's participant, mid-run, hold UDP
    sockets on 127.0.0.1 only (was: 0.0.0.0 and eth0 too), and still talk (odom comes)."""
    from nav_msgs.msg import Odometry

    from lbcs_ros.ros.processes import pipeline_params
    from lbcs_ros.ros.qos import STREAM_QOS

    assert [ros.env.get(name) for name in dds.profile_variables()] == [str(dds.profile_path())]
    params = pipeline_params(SCENARIOS / "example_9_4.yaml", False,
                             {"simulator": {"wait_for_subscribers": 3}})
    odoms: list[Odometry] = []
    ros.node.create_subscription(Odometry, "odom", odoms.append, STREAM_QOS)
    nodes = [ros.start(name, params[name]) for name in NODES]
    ros.spin_until(lambda: len(odoms) >= 20, what="odom from a running pipeline")
    pids = [os.getpid(), *(n.popen.pid for n in nodes)]
    bound = dds.udp_sockets(pids)
    assert all(n.popen.poll() is None for n in nodes), ros.logs()
    # Each process has its discovery and user-data ports at least: none would mean the
    # inode lookup is broken, not that the sockets are clean.
    assert len(bound) >= 2 * len(pids), bound
    foreign = sorted({f"{s.address}:{s.port}" for s in bound if not s.loopback})
    assert not foreign, f"DDS bound non-loopback addresses: {foreign}"


def test_socket_table_parser(tmp_path: Path) -> None:
    """/proc/net/udp{,6} hold addresses as host-order hex words."""
    from lbcs_ros.ros.dds import UdpSocket, _address

    assert _address("0100007F") == "127.0.0.1" and _address("00000000") == "0.0.0.0"
    assert _address("0200A8C0") == "192.168.0.2"
    assert _address("00000000000000000000000001000000") == "::1"
    assert UdpSocket(_address("0000000000000000FFFF00000100007F"), 1, 1).loopback
    assert UdpSocket("::ffff:127.0.0.1", 1, 1).loopback and UdpSocket("::1", 1, 1).loopback
    assert not UdpSocket("0.0.0.0", 1, 1).loopback
    assert not UdpSocket("192.0.2.2", 1, 1).loopback


@pytest.mark.parametrize("edit", [
    ("<address>127.0.0.1</address>\n            </interfaceWhiteList>",
     "<address>10.0.0.1</address></interfaceWhiteList>"),
    ("<useBuiltinTransports>false", "<useBuiltinTransports>true"),
    ("<initialPeersList>", "<metatrafficMulticastLocatorList><locator><udpv4><address>"
     "239.255.0.1</address></udpv4></locator></metatrafficMulticastLocatorList>"
     "<initialPeersList>"),
    ("</profiles>", ""),
])
def test_a_profile_that_is_not_loopback_only_keeps_localhost(tmp_path: Path, monkeypatch,
                                                              edit: tuple[str, str]) -> None:
    """SYSTEM_DEFAULT would be multicast on every interface: only the loopback profile gets it."""
    shipped = dds.profile_path().read_text()
    assert dds.loopback_only(dds.profile_path())
    assert dds.localhost_env({})["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert edit[0] in shipped
    edited = tmp_path / "fastdds.xml"
    edited.write_text(shipped.replace(*edit))
    monkeypatch.setattr(dds, "profile_path", lambda: edited)
    env = dds.localhost_env({})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert not set(dds.PROFILE_VARIABLES) & set(env)
