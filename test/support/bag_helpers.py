# SPDX-License-Identifier: Apache-2.0
"""Shared helpers for the bag tests (no tests here): sample messages, value comparison,
an in-process rclpy harness and the recorder/player subprocesses."""

from __future__ import annotations

import importlib
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from lbcs_ros.cli.main import main
from lbcs_ros.ros.processes import NodeProcess, start_node

DISK_FULL = ("No space left on device", "File too large")  # tmpfs, or the rlimit fallback


def lbcs(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """`lbcs ARGV` in this process: (exit code, stdout, stderr)."""
    capsys.readouterr()
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str, prefix: str) -> str:
    assert err.startswith(prefix) and err.count("\n") == 1, err
    assert "Traceback" not in err
    return err


def msg_class(msgtype: str) -> Any:
    pkg, ns, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


def sample_messages() -> list[tuple[str, str, Any]]:
    """(topic, type, message) for every type the bag must carry, with distinctive values."""
    Odometry = msg_class("nav_msgs/msg/Odometry")
    Twist = msg_class("geometry_msgs/msg/Twist")
    PointStamped = msg_class("geometry_msgs/msg/PointStamped")
    Point = msg_class("geometry_msgs/msg/Point")
    MarkerArray = msg_class("visualization_msgs/msg/MarkerArray")
    Marker = msg_class("visualization_msgs/msg/Marker")
    ColorRGBA = msg_class("std_msgs/msg/ColorRGBA")
    Float64 = msg_class("std_msgs/msg/Float64")
    Int32 = msg_class("std_msgs/msg/Int32")
    String = msg_class("std_msgs/msg/String")
    Clock = msg_class("rosgraph_msgs/msg/Clock")

    odom = Odometry()
    odom.header.stamp.sec, odom.header.stamp.nanosec = 12, 345_678_901
    odom.header.frame_id = "odom"
    odom.child_frame_id = "base_link"
    odom.pose.pose.position.x, odom.pose.pose.position.y = 1.25, -2.5
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = 0.6, 0.8
    odom.pose.covariance = [float(i) / 7.0 for i in range(36)]
    odom.twist.twist.linear.x, odom.twist.twist.angular.z = 0.5, -0.125
    odom.twist.covariance = [float(-i) for i in range(36)]

    twist = Twist()
    twist.linear.x, twist.linear.y, twist.angular.z = 0.3, -0.1, 1.5

    point = PointStamped()
    point.header.frame_id = "map"
    point.header.stamp.sec = 99
    point.point.x, point.point.y, point.point.z = 3.0, 4.0, -5.5

    markers = MarkerArray()
    for i in range(3):
        m = Marker()
        m.header.frame_id = "map"
        m.ns, m.id = "landmarks", i
        m.type, m.action = Marker.SPHERE_LIST, Marker.ADD
        m.pose.position.x = float(i)
        m.scale.x = m.scale.y = m.scale.z = 0.2
        m.color.r, m.color.a = 1.0, 0.5
        m.lifetime.sec = i
        m.points = [Point(x=float(j), y=float(i), z=0.5) for j in range(i + 2)]
        m.colors = [ColorRGBA(r=0.1 * j, g=0.2, b=0.3, a=1.0) for j in range(i + 2)]
        m.text = f"landmark {i} ✓"
        markers.markers.append(m)

    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 1_700_000_000, 5

    return [
        ("/odom", "nav_msgs/msg/Odometry", odom),
        ("/cmd_vel", "geometry_msgs/msg/Twist", twist),
        ("/target", "geometry_msgs/msg/PointStamped", point),
        ("/landmarks", "visualization_msgs/msg/MarkerArray", markers),
        ("/lyapunov", "std_msgs/msg/Float64", Float64(data=-0.0625)),
        ("/mode", "std_msgs/msg/Int32", Int32(data=-42)),
        ("/sim_clock", "rosgraph_msgs/msg/Clock", clock),
        ("/status", "std_msgs/msg/String", String(data="switched to mode 2 — ok")),
    ]


def _plain(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, bytes | bytearray):
        return list(value)
    if isinstance(value, tuple | list) or type(value).__name__ == "array":
        return list(value)
    return value


def assert_same(expected: Any, got: Any, path: str = "msg", f32: bool = False) -> None:
    """Field-by-field equality of an rclpy message and a decoded one (rosbags, mcap_ros2).

    Floats are exact; float32 fields are compared after rounding to float32, since the
    rclpy side holds the Python float that was set, the wire the float32.
    """
    if hasattr(expected, "get_fields_and_field_types"):
        for name, ftype in expected.get_fields_and_field_types().items():
            assert hasattr(got, name), f"{path}.{name} missing in decoded message"
            is_f32 = ftype == "float" or ftype.startswith(("float[", "sequence<float"))
            assert_same(getattr(expected, name), getattr(got, name), f"{path}.{name}", is_f32)
        return
    exp, act = _plain(expected), _plain(got)
    if isinstance(exp, list):
        assert isinstance(act, list), f"{path}: expected a sequence, got {type(got)}"
        assert len(exp) == len(act), f"{path}: length {len(act)} != {len(exp)}"
        for i, (e, a) in enumerate(zip(expected, got, strict=True)):
            assert_same(e, a, f"{path}[{i}]", f32)
        return
    if f32 and isinstance(exp, float):
        exp = struct.unpack("<f", struct.pack("<f", exp))[0]
    assert exp == act, f"{path}: {act!r} != {exp!r}"


def wait_until(predicate: Callable[[], bool], timeout: float, step: float = 0.02) -> bool:
    """Poll `predicate` until true or `timeout` s pass; returns the last result."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return predicate()


def wait_matched(publishers: Sequence[Any], timeout: float = 30.0, settle: float = 0.5) -> bool:
    """Wait until every publisher has a subscriber, then `settle` s more.

    A publisher sees the match when its own end has it; the subscriber's end matches on its
    own, and a volatile reader drops what arrives before then. Nothing here can see the
    far end, so the margin is a guess (the simulator's `start_delay` is the same idea).
    """
    if not wait_until(lambda: all(p.get_subscription_count() for p in publishers), timeout):
        return False
    time.sleep(settle)
    return True


class Ros:
    """An rclpy context of its own with one node spun in a background thread."""

    def __init__(self, name: str = "bag_test") -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy

        self._stop = True
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@contextmanager
def ros_harness(name: str = "bag_test") -> Iterator[Ros]:
    harness = Ros(name)
    try:
        yield harness
    finally:
        harness.close()


def bag_node(module: str, params: dict[str, str], env: dict[str, str], log: Path
             ) -> NodeProcess:
    """`python -m lbcs_ros.ros.nodes.<module> --ros-args -p ...`, its output in `log`."""
    return start_node(module, params, log.parent, env, name=log.stem)


def reliable_qos(depth: int | None = None, latched: bool = False) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if depth is None else HistoryPolicy.KEEP_LAST,
        depth=depth or 1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


# -- a full disk ----------------------------------------------------------------------------

# Runs inside a private mount namespace (`unshare`): mounts a tmpfs, fills it to the last
# block, then runs the steps; "free" deletes the filler. Prints one JSON list of results.
_DISK_DRIVER = r"""
import errno, json, os, subprocess, sys
spec = json.loads(sys.argv[1])
mount = spec["mount"]
filler = os.path.join(mount, ".filler")
if spec["tmpfs"]:
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=" + spec["size"], "tmpfs", mount],
                   check=True)
    if spec["full"]:
        fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
        try:
            while os.write(fd, bytes(1 << 16)):
                pass
        except OSError as exc:
            assert exc.errno == errno.ENOSPC, exc
        os.close(fd)
limit = []
if not spec["tmpfs"] and spec["full"]:  # no namespace here: every file may hold 0 bytes
    import resource
    limit = [lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.RLIM_INFINITY))]
out = []
for step in spec["steps"]:
    if step == "free":
        if os.path.exists(filler):
            os.unlink(filler)
        limit = []
        continue
    done = subprocess.run(step, capture_output=True, text=True, timeout=120,
                          preexec_fn=limit[0] if limit else None)
    files = sorted(os.path.relpath(os.path.join(d, n), mount)
                   for d, dirs, names in os.walk(mount) for n in dirs + names)
    out.append({"returncode": done.returncode, "stdout": done.stdout, "stderr": done.stderr,
                "files": [f for f in files if f != ".filler"]})
print(json.dumps(out))
"""


def _unshare(mount: Path) -> list[str] | None:
    """The `unshare` command whose private mount namespace can mount a tmpfs at `mount`."""
    import os
    import shutil

    if shutil.which("unshare") is None or shutil.which("mount") is None:
        return None
    for cmd in (["unshare", "--mount"], ["unshare", "--map-root-user", "--mount"]):
        if os.geteuid() != 0 and "--map-root-user" not in cmd:
            continue
        probe = [*cmd, "mount", "-t", "tmpfs", "-o", "size=4k", "tmpfs", str(mount)]
        if subprocess.run(probe, capture_output=True, timeout=30).returncode == 0:
            return cmd
    return None


def on_full_disk(mount: Path, steps: Sequence[Sequence[str] | str], size: str = "1m",
                 full: bool = True) -> tuple[str, list[dict[str, Any]]]:
    """Run each step (a command, or "free") with a `size` tmpfs at `mount`, filled first
    when `full`; "free" deletes the filler. Returns (how, results): per command its
    returncode, stdout, stderr and the files then under `mount`.

    The tmpfs lives in a private mount namespace (`unshare`, root or a user namespace), so
    the writes meet a real ENOSPC and nothing outside sees the mount. Where no namespace can
    be had, `how` is "rlimit": RLIMIT_FSIZE 0 instead (EFBIG, "File too large"), a kernel
    refusal of every write by the same code path, and `size` is ignored.
    """
    import json

    mount.mkdir(parents=True, exist_ok=True)
    unshare = _unshare(mount)
    spec = {"mount": str(mount), "size": size, "full": full, "tmpfs": unshare is not None,
            "steps": [s if isinstance(s, str) else list(s) for s in steps]}
    cmd = [*(unshare or []), sys.executable, "-c", _DISK_DRIVER, json.dumps(spec)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return ("tmpfs" if unshare else "rlimit"), json.loads(done.stdout)
