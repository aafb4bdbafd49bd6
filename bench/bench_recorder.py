# SPDX-License-Identifier: Apache-2.0
"""Recorder throughput: zero-loss rate vs a bare rclpy subscription, and file cost.

Each trial publishes Odometry (reliable, KEEP_ALL) from this process while two
subscribers listen at once: the ``recorder`` node (a subprocess, writing a bag) and a bare
rclpy raw subscription (another subprocess, only counting). Both use the same QoS
(reliable, KEEP_LAST 1000).

1. Sweep: short trials at rising rates; the highest rate each side receives with zero
   loss is its sustained rate. Target: recorder >= 80 % of bare.
2. Endurance: Odometry at 1 kHz for ``--duration`` s (30 for the full run) for each
   compression, count checked; MB/s written and bytes per message.

    python bench/bench_recorder.py                 # short (5 s endurance)
    python bench/bench_recorder.py --duration 30   # full length

DDS stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) in a domain of its own.
Results go to bench/results/recorder.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import cpu_seconds

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "77")

RESULTS = Path(__file__).resolve().parent / "results" / "recorder.json"
TOPIC = "/bench_odom"
DEPTH = 1000

BARE = r"""
import json, signal, sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from nav_msgs.msg import Odometry
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node("bare_sub")
state = {"n": 0, "first": 0, "last": 0}
def cb(data, info):
    t = info["received_timestamp"]
    if not state["n"]:
        state["first"] = t
    state["last"] = t
    state["n"] += 1
node.create_subscription(Odometry, sys.argv[1], cb,
                         QoSProfile(depth=int(sys.argv[2]), reliability=ReliabilityPolicy.RELIABLE),
                         raw=True)
ex = SingleThreadedExecutor()
ex.add_node(node)
while not stop:
    ex.spin_once(timeout_sec=0.1)
end = time.monotonic() + 1.0
count = state["n"]
while time.monotonic() < end:
    ex.spin_once(timeout_sec=0.05)
    if state["n"] == count and time.monotonic() > end - 0.9:
        break
    count = state["n"]
print(json.dumps({"count": state["n"], "first_ns": state["first"], "last_ns": state["last"]}))
"""



class Trial:
    """One publisher burst heard by the recorder and the bare subscriber."""

    def __init__(self, node, pub, workdir: Path, compression: str, name: str) -> None:
        self.node, self.pub = node, pub
        self.bag = workdir / name
        self.rec_log = (workdir / f"{name}.rec.log").open("w")
        self.recorder = subprocess.Popen(
            [sys.executable, "-m", "lbcs_ros.ros.nodes.recorder", "--ros-args",
             "-p", f"output:={self.bag}", "-p", f"topics:=[{TOPIC}]",
             "-p", f"compression:={compression}", "-p", f"queue_depth:={DEPTH}"],
            stdout=self.rec_log, stderr=subprocess.STDOUT,
        )  # fmt: skip
        self.bare = subprocess.Popen(
            [sys.executable, "-c", BARE, TOPIC, str(DEPTH)],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
        )  # fmt: skip

    def wait_matched(self, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while self.pub.get_subscription_count() < 2:
            if time.monotonic() > deadline:
                raise SystemExit("bench: subscribers did not match in time")
            time.sleep(0.05)
        time.sleep(0.5)  # let both finish matching before the burst

    def publish(self, rate: float, duration: float) -> tuple[int, float]:
        from nav_msgs.msg import Odometry

        msg = Odometry()
        msg.header.frame_id = "odom"
        msg.child_frame_id = "base_link"
        # A vehicle on a circle with noisy covariance, so compression sees realistic data.
        rng = random.Random(7)
        msg.pose.covariance = [rng.gauss(0, 1e-3) for _ in range(36)]
        count = int(rate * duration)
        start = time.perf_counter()
        for i in range(count):
            target = start + i / rate
            while (left := target - time.perf_counter()) > 0:
                time.sleep(left if left > 0.002 else 0)
            yaw = i * 1e-3
            p, t = msg.pose.pose, msg.twist.twist
            p.position.x, p.position.y = 5 * math.cos(yaw), 5 * math.sin(yaw)
            p.orientation.z, p.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            t.linear.x = 0.5 + rng.gauss(0, 0.01)
            t.angular.z = 0.1 + rng.gauss(0, 0.01)
            msg.twist.covariance[0] = msg.twist.covariance[35] = rng.random() * 1e-4
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
            self.pub.publish(msg)
        return count, time.perf_counter() - start

    def finish(self) -> dict:
        from rclpy.duration import Duration

        from lbcs_ros.bag import read_info

        self.pub.wait_for_all_acked(Duration(seconds=20))
        time.sleep(0.3)
        rec_cpu = cpu_seconds(self.recorder.pid)
        for proc in (self.recorder, self.bare):
            proc.send_signal(signal.SIGINT)
        bare_out, _ = self.bare.communicate(timeout=30)
        rec_rc = self.recorder.wait(timeout=30)
        self.rec_log.close()
        if rec_rc != 0:
            raise SystemExit(f"bench: recorder exited {rec_rc}; see {self.rec_log.name}")
        bare = json.loads(bare_out.strip().splitlines()[-1])
        info = read_info(self.bag)
        size = sum(f.stat().st_size for f in self.bag.glob("*.mcap"))
        return {
            "recorder_count": info.message_count,
            "recorder_span_s": info.duration_ns / 1e9,
            "recorder_cpu_s": rec_cpu,
            "bare_count": bare["count"],
            "bare_span_s": (bare["last_ns"] - bare["first_ns"]) / 1e9,
            "file_bytes": size,
        }


def run_trial(node, pub, workdir, name, rate, duration, compression="zstd") -> dict:
    trial = Trial(node, pub, workdir, compression, name)
    trial.wait_matched()
    sent, elapsed = trial.publish(rate, duration)
    out = trial.finish()
    out.update(
        name=name,
        compression=compression,
        target_rate=rate,
        sent=sent,
        publish_s=elapsed,
        achieved_rate=sent / elapsed if elapsed else 0.0,
    )
    out["recorder_lost"] = sent - out["recorder_count"]
    out["bare_lost"] = sent - out["bare_count"]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=5.0, help="endurance seconds at 1 kHz")
    rates = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 5500.0, 6000.0, 7000.0]
    parser.add_argument("--sweep", type=float, nargs="*", default=rates)
    parser.add_argument("--sweep-duration", type=float, default=2.0)
    parser.add_argument("--compressions", nargs="*", default=["zstd", "lz4", "none"])
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Odometry, TOPIC, qos)
    sweep, endurance = [], []
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        workdir = Path(tmp)
        for rate in args.sweep:
            r = run_trial(node, pub, workdir, f"sweep_{int(rate)}", rate, args.sweep_duration)
            sweep.append(r)
            print(f"sweep {rate:7.0f}/s achieved {r['achieved_rate']:7.0f}/s: recorder lost "
                  f"{r['recorder_lost']}, bare lost {r['bare_lost']}", flush=True)  # fmt: skip
        for comp in args.compressions:
            r = run_trial(node, pub, workdir, f"endurance_{comp}", 1000.0, args.duration, comp)
            endurance.append(r)
            print(f"endurance {comp}: {r['recorder_count']}/{r['sent']} recorded", flush=True)
    node.destroy_node()
    rclpy.shutdown()

    def best(side: str) -> float:
        ok = [r["achieved_rate"] for r in sweep if r[f"{side}_lost"] == 0]
        return max(ok) if ok else 0.0

    rec_best, bare_best = best("recorder"), best("bare")
    for r in endurance:
        r["mb_per_s"] = r["file_bytes"] / 1e6 / max(r["recorder_span_s"], 1e-9)
        r["bytes_per_message"] = r["file_bytes"] / max(r["recorder_count"], 1)
        r["recorder_cpu_percent"] = 100 * r["recorder_cpu_s"] / max(r["publish_s"], 1e-9)
    summary = {
        "recorder_zero_loss_rate": rec_best,
        "bare_zero_loss_rate": bare_best,
        "ratio": rec_best / bare_best if bare_best else None,
        "target_ratio": 0.8,
        "target_met": bool(bare_best and rec_best / bare_best >= 0.8),
        "sweep_top_is_limit": bool(sweep and sweep[-1]["recorder_lost"] == 0),
        # Past the zero-loss rate: what share of the bare subscription's messages it gets.
        "overload_ratio": (
            sweep[-1]["recorder_count"] / sweep[-1]["bare_count"]
            if sweep and sweep[-1]["bare_count"]
            else None
        ),
        "endurance_zero_loss": all(r["recorder_lost"] == 0 for r in endurance),
    }
    result = {
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
        "endurance_duration_s": args.duration,
        "summary": summary,
        "sweep": sweep,
        "endurance": endurance,
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(result, indent=2) + "\n")

    print()
    print(f"{'rate/s':>8} {'achieved':>9} {'recorder lost':>14} {'bare lost':>10}")
    for r in sweep:
        print(f"{r['target_rate']:8.0f} {r['achieved_rate']:9.0f} {r['recorder_lost']:14d} "
              f"{r['bare_lost']:10d}")  # fmt: skip
    ratio = f"{summary['ratio']:.0%}" if summary["ratio"] is not None else "n/a"
    limit = " (no loss at the top rate: the real limit is higher)" if summary[
        "sweep_top_is_limit"] else ""  # fmt: skip
    print(f"zero-loss rate: recorder {rec_best:.0f}/s, bare {bare_best:.0f}/s, ratio {ratio}"
          f"{limit}")  # fmt: skip
    if summary["overload_ratio"] is not None:
        top = sweep[-1]
        print(
            f"at {top['achieved_rate']:.0f}/s the recorder got {top['recorder_count']} and the "
            f"bare subscription {top['bare_count']} ({summary['overload_ratio']:.0%})"
        )
    print()
    print(f"{'compression':>11} {'recorded':>15} {'MB/s':>7} {'B/msg':>7} {'rec CPU':>8}")
    for r in endurance:
        print(f"{r['compression']:>11} {r['recorder_count']:>7}/{r['sent']:<7} "
              f"{r['mb_per_s']:7.3f} {r['bytes_per_message']:7.1f} "
              f"{r['recorder_cpu_percent']:7.0f}%")  # fmt: skip
    print(f"\nwrote {args.output}")
    return 0 if summary["endurance_zero_loss"] else 1


if __name__ == "__main__":
    sys.exit(main())
