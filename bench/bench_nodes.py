# SPDX-License-Identifier: Apache-2.0
"""Benchmark: lockstep pipeline steps/s against a raw rclpy ping-pong, in the same run.

    python bench/bench_nodes.py [--round-trips 3000] [--repeats 3]

(a) ping-pong: one process publishes Odometry, another answers each with a Twist; round
    trips per second. (b) lockstep steps per second of simulator + landmark_detector +
    controller on Example 9.4 (3 processes). One lockstep step has 3 messages on its
    critical path (odom -> detector, action_landmark -> controller, cmd_vel -> simulator),
    a round trip has 2, so the target is
        steps/s >= 0.5 * (2 * round_trips/s) / 3,
    i.e. the nodes' own work costs no more than the middleware does. (c) each node's
    CPU time per callback (p50, p99), from the line it logs when it stops.
Results go to bench/results/nodes.json. DDS stays on loopback.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from lbcs_ros.ros import processes  # noqa: E402

CRITICAL_PATH_MESSAGES = 3
SCENARIO = ROOT / "config" / "scenarios" / "example_9_4.yaml"


def echo_main() -> None:
    """The echo side of the ping-pong: a Twist back for every Odometry."""
    import rclpy
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry

    from lbcs_ros.ros.qos import STREAM_QOS

    rclpy.init()
    node = rclpy.create_node("bench_echo")
    pub = node.create_publisher(Twist, "pong", STREAM_QOS)

    def answer(msg: Odometry) -> None:
        t = Twist()
        t.linear.x = msg.pose.pose.position.x
        pub.publish(t)

    node.create_subscription(Odometry, "ping", answer, STREAM_QOS)
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.25)
    except (KeyboardInterrupt, Exception):
        pass


def ping_pong(round_trips: int, env: dict[str, str]) -> float:
    """Round trips per second between this process and an echo process."""
    import rclpy
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry

    from lbcs_ros.ros.qos import STREAM_QOS

    echo = subprocess.Popen([sys.executable, __file__, "--echo"], env=env)
    rclpy.init()
    node = rclpy.create_node("bench_ping")
    pub = node.create_publisher(Odometry, "ping", STREAM_QOS)
    got: list[float] = []
    sub = node.create_subscription(Twist, "pong", lambda m: got.append(m.linear.x), STREAM_QOS)
    try:
        while not (pub.get_subscription_count() and sub.get_publisher_count()):
            rclpy.spin_once(node, timeout_sec=0.05)
        msg = Odometry()
        for warm in range(100):  # warm-up, not timed
            msg.pose.pose.position.x = float(warm)
            pub.publish(msg)
            while len(got) <= warm:
                rclpy.spin_once(node, timeout_sec=1.0)
        got.clear()
        start = time.perf_counter()
        for i in range(round_trips):
            msg.pose.pose.position.x = float(i)
            pub.publish(msg)
            while len(got) <= i:
                rclpy.spin_once(node, timeout_sec=1.0)
        elapsed = time.perf_counter() - start
    finally:
        node.destroy_node()
        rclpy.shutdown()
        echo.terminate()
        echo.wait(timeout=20)
    return round_trips / elapsed


def lockstep_pipeline(env: dict[str, str], log_dir: Path) -> tuple[float, int, dict[str, str]]:
    """Steps per second of the 3-node lockstep pipeline on Example 9.4, and each node's log."""
    params = processes.pipeline_params(SCENARIO, lockstep=True)
    nodes = [processes.start_node(n, params[n], log_dir, env)
             for n in ("landmark_detector", "controller")]
    nodes.append(processes.start_node("simulator", params["simulator"], log_dir, env))
    try:
        nodes[-1].popen.wait(timeout=300)
    finally:
        processes.stop(nodes)
    log = nodes[-1].text()
    stamps = [float(m) for m in re.findall(r"\[INFO\] \[(\d+\.\d+)\] \[simulator\]: "
                                           r"(?:pipeline connected|finished)", log)]
    steps = round(float(re.search(r"finished at t = ([\d.]+) s", log).group(1)) / 0.1)
    return steps / (stamps[1] - stamps[0]), steps, {p.name: p.text() for p in nodes}


def callback_times(logs: dict[str, str]) -> dict[str, dict[str, float]]:
    out = {}
    for name, text in logs.items():
        m = re.search(r"CPU time over (\d+) callbacks: p50 (\d+) us, p99 (\d+) us", text)
        if m:
            out[name] = {"callbacks": int(m.group(1)), "p50_us": float(m.group(2)),
                         "p99_us": float(m.group(3))}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--round-trips", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    env = processes.loopback_env()
    os.environ.update(env)
    if args.echo:
        echo_main()
        return
    rtts, steps_per_s, times = [], [], []
    for _ in range(args.repeats):  # interleaved, so load drifts hit both alike
        rtts.append(ping_pong(args.round_trips, env))
        with tempfile.TemporaryDirectory() as tmp:
            rate, steps, logs = lockstep_pipeline(env, Path(tmp))
        steps_per_s.append(rate)
        times.append(callback_times(logs))
    rtt = statistics.median(rtts)
    pipeline = statistics.median(steps_per_s)
    bound = 0.5 * (2 * rtt) / CRITICAL_PATH_MESSAGES
    result = {
        "ping_pong_round_trips_per_s": rtts,
        "pipeline_steps_per_s": steps_per_s,
        "pipeline_steps": steps,
        "median_round_trips_per_s": rtt,
        "median_pipeline_steps_per_s": pipeline,
        "critical_path_messages": CRITICAL_PATH_MESSAGES,
        "target_steps_per_s": bound,
        "pipeline_vs_target": pipeline / bound,
        "pipeline_vs_middleware_bound": pipeline / (2 * rtt / CRITICAL_PATH_MESSAGES),
        "callback_times": times[len(times) // 2],
        "machine": {"python": platform.python_version(), "cpu": platform.processor()
                    or platform.machine(), "cores": os.cpu_count(),
                    "ros_domain_id": env["ROS_DOMAIN_ID"]},
    }
    out = ROOT / "bench" / "results" / "nodes.json"
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"ping-pong            {rtt:8.0f} round trips/s (median of {args.repeats})")
    print(f"lockstep pipeline    {pipeline:8.0f} steps/s on Example 9.4 ({steps} steps)")
    print(f"target               {bound:8.0f} steps/s = 0.5 x 2 x rtt/s / {CRITICAL_PATH_MESSAGES}")
    verdict = "PASS" if pipeline >= bound else "MISS"
    print(f"pipeline / target    {pipeline / bound:8.2f}  {verdict}")
    for name, t in result["callback_times"].items():
        print(f"{name:20s} p50 {t['p50_us']:6.0f} us  p99 {t['p99_us']:6.0f} us  "
              f"({t['callbacks']} callbacks)")
    print(f"written to {out}")


if __name__ == "__main__":
    main()
