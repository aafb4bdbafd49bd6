#!/usr/bin/env python
# SPDX-License-Identifier: Apache-2.0
"""Benchmark: the controller node's start-up, from process start to its first cmd_vel.

    python bench/bench_startup.py [--repeats 3] [--scenario config/scenarios/example_8_2.yaml]

For each measurement a simulator (stepping at once, in real time) and the landmark detector
of the scenario are started, and once odometry flows here the controller is started; this
process listens on cmd_vel.
The time is from just before the controller's process is started to the first cmd_vel
message heard here (DDS discovery included), for three caches of the compiled kernels:

- cold: NUMBA_CACHE_DIR an empty folder, so every kernel the node runs is compiled (what
  the first start after installing costs, unless `lbcs warm` ran);
- warm: the same folder again, now holding what the cold start compiled;
- interpreted: LBCS_JIT=0 (numba not imported; the floor of rclpy, imports and discovery).

The target is warm < 2 s, on the first non-zero command (the first the law computed: the
controller commands zero until it has odometry and an action landmark); the first message
of any kind is recorded too. Each repeat runs the three in that order; the medians and
every time go to bench/results/startup.json, with the controller's CPU time (user + system,
all threads, /proc) at its first non-zero command: on a shared machine the wall time also
counts the waits for a core, the CPU time does not. DDS stays on
loopback (ROS_DOMAIN_ID from the environment, else one of this process's own).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from machine_info import cpu_model, git_commit  # noqa: E402
from timing import cpu_seconds  # noqa: E402

from lbcs_ros.ros import processes  # noqa: E402

RESULTS = ROOT / "bench" / "results" / "startup.json"
TARGET_WARM_S = 2.0
TIMEOUT_S = 180.0


class Listener:
    """A node of this process that notes when odometry and commands arrive."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import Twist, TwistStamped
        from nav_msgs.msg import Odometry

        from lbcs_ros.ros.cmd_vel import stamped_by_default
        from lbcs_ros.ros.qos import STREAM_QOS

        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("bench_startup")
        self.odoms = 0
        self.first_cmd: float | None = None
        self.first_moving_cmd: float | None = None
        self.node.create_subscription(Odometry, "odom", self.on_odom, STREAM_QOS)
        # The controller's default type for the distro (TwistStamped from Kilted on).
        self.node.create_subscription(TwistStamped if stamped_by_default() else Twist, "cmd_vel",
                                      self.on_cmd, STREAM_QOS)

    def on_odom(self, _msg: Any) -> None:
        self.odoms += 1

    def on_cmd(self, msg: Any) -> None:
        now = time.perf_counter()
        if self.first_cmd is None:
            self.first_cmd = now
        twist = getattr(msg, "twist", msg)
        moving = twist.linear.x != 0.0 or twist.linear.y != 0.0 or twist.angular.z != 0.0
        if moving and self.first_moving_cmd is None:
            self.first_moving_cmd = now

    def spin_until(self, done: Any, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                raise SystemExit("timed out waiting; see the node logs")
            self.rclpy.spin_once(self.node, timeout_sec=0.01)

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.shutdown()


def start_controller(listener: Listener, params: dict[str, dict[str, Any]],
                     env: dict[str, str], log_dir: Path, name: str) -> dict[str, float]:
    """A fresh simulator and detector (robot at the start, odometry flowing), then the
    controller: the time to its first (and first non-zero) command. All three stopped."""
    others = [processes.start_node(n, params[n], log_dir, processes.loopback_env(),
                                   name=f"{n}_{name}") for n in ("simulator", "landmark_detector")]
    node = None
    try:
        listener.odoms = 0
        listener.spin_until(lambda: listener.odoms >= 10, TIMEOUT_S)
        listener.first_cmd = listener.first_moving_cmd = None
        t0 = time.perf_counter()
        node = processes.start_node("controller", params["controller"], log_dir, env,
                                    name=f"controller_{name}")
        listener.spin_until(lambda: listener.first_moving_cmd is not None, TIMEOUT_S)
        cpu = cpu_seconds(node.popen.pid)
    finally:
        processes.stop([*others, *([node] if node is not None else [])])
    assert listener.first_cmd is not None and listener.first_moving_cmd is not None
    return {"first_cmd_s": listener.first_cmd - t0,
            "first_moving_cmd_s": listener.first_moving_cmd - t0, "cpu_s": cpu}



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scenario", type=Path,
                    default=ROOT / "config" / "scenarios" / "example_8_2.yaml")
    args = ap.parse_args()
    env = processes.loopback_env()
    os.environ.update(env)
    # The simulator starts stepping at once (the robot held still until commands come).
    params = processes.pipeline_params(args.scenario.resolve(), lockstep=False,
                                       extra={"simulator": {"wait_for_subscribers": 0,
                                                      "exit_on_finish": False}})
    times: dict[str, list[dict[str, float]]] = {"cold": [], "warm": [], "interpreted": []}
    with tempfile.TemporaryDirectory(prefix="lbcs_bench_startup_") as tmp:
        log_dir = Path(tmp)
        listener = Listener()
        try:
            for i in range(args.repeats):
                cache = log_dir / f"numba_cache_{i}"
                cache.mkdir()
                cached = {**env, "NUMBA_CACHE_DIR": str(cache)}
                for kind, kind_env in (("cold", cached), ("warm", cached),
                                       ("interpreted", {**env, "LBCS_JIT": "0"})):
                    t = start_controller(listener, params, kind_env, log_dir, f"{kind}_{i}")
                    times[kind].append(t)
                    print(f"repeat {i + 1}: {kind:12s} first cmd_vel {t['first_cmd_s']:6.2f} s"
                          f" (first non-zero {t['first_moving_cmd_s']:6.2f} s, CPU "
                          f"{t['cpu_s']:.2f} s)", flush=True)
        finally:
            listener.close()
    # The headline is the first non-zero command: the first the law computed (a controller
    # that has not heard odometry and an action landmark yet says zero).
    medians = {k: statistics.median(t["first_moving_cmd_s"] for t in v)
               for k, v in times.items()}
    medians_any = {k: statistics.median(t["first_cmd_s"] for t in v) for k, v in times.items()}
    medians_cpu = {k: statistics.median(t["cpu_s"] for t in v) for k, v in times.items()}
    result = {
        "scenario": str(args.scenario.relative_to(ROOT)) if args.scenario.is_relative_to(ROOT)
        else str(args.scenario),
        "commit": git_commit(ROOT), "repeats": args.repeats, "times": times,
        "median_first_moving_cmd_s": medians, "median_first_cmd_s": medians_any,
        "median_cpu_s_at_first_moving_cmd": medians_cpu,
        "target_warm_s": TARGET_WARM_S,
        "warm_within_target": medians["warm"] < TARGET_WARM_S,
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "load_average_at_end": os.getloadavg(),
                    # Set, every start compiles lbcs_ros' modules from source (no .pyc).
                    "python_dont_write_bytecode": bool(os.environ.get("PYTHONDONTWRITEBYTECODE")),
                    "ros_domain_id": env["ROS_DOMAIN_ID"]},
    }
    RESULTS.write_text(json.dumps(result, indent=1) + "\n")
    for kind, value in medians.items():
        print(f"{kind:12s} median {value:6.2f} s to the first non-zero cmd_vel "
              f"({medians_any[kind]:.2f} s to the first of any), the controller's CPU by then "
              f"{medians_cpu[kind]:.2f} s")
    verdict = "PASS" if medians["warm"] < TARGET_WARM_S else "MISS"
    print(f"warm < {TARGET_WARM_S:g} s: {verdict}")
    print(f"written to {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
