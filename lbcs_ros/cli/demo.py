# SPDX-License-Identifier: Apache-2.0
"""`lbcs demo`: a scenario (Example 9.4 by default) through the nodes, as processes.

The simulator, landmark_detector, controller and recorder run as separate processes on
loopback (lbcs_ros.ros.dds: a free domain, DDS bound to 127.0.0.1 only) until the scenario's
end; the recorder writes an MCAP bag, and the switching record and summary are read back
from it. A lockstep run is recorded in simulated time (the recorder's use_sim_time), a
real-time run in wall time. Exit 0 when the target was reached.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from lbcs_ros.cli.args import positive_finite
from lbcs_ros.core import ScenarioError
from lbcs_ros.core.record import VERDICTS, Collision, Run
from lbcs_ros.io.share import share_file
from lbcs_ros.scenario import load_scenario

if TYPE_CHECKING:
    from lbcs_ros.ros.processes import NodeProcess

DEFAULT = share_file("config", "scenarios", "example_9_4.yaml")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo", help="run a scenario through simulator, landmark_detector and controller",
        description=__doc__)
    p.add_argument("scenario", type=Path, nargs="?", default=DEFAULT,
                   help="scenario YAML (default: Example 9.4)")
    p.add_argument("--realtime", action="store_true",
                   help="real-time clock instead of lockstep")
    p.add_argument("--time-scale", type=positive_finite, default=10.0,
                   help="with --realtime: simulated seconds per wall second (default 10)")
    p.add_argument("--timeout", type=positive_finite, default=110.0,
                   help="give up after this many wall seconds (default 110)")
    p.add_argument("--record", type=Path, metavar="BAG",
                   help="bag folder to write (default: a new folder under the logs folder)")
    p.add_argument("--logs", type=Path, help="keep the nodes' logs in this folder")
    p.add_argument("--plan", action="store_true",
                   help="plan the landmarks (the scenario's planning section, enabled), as "
                   "lbcs simulate --plan: the detector publishes the plan on lbcs/plan")
    p.set_defaults(func=run)


_VERDICT = re.compile(r"finished at t = (\S+) s: ([^;]+); pose \((\S+), (\S+), ")
_OBSTACLE = re.compile(VERDICTS["collision"]
                       + r" with (moving_)?obstacles\[(\d+)\](?: \((struck)?[^)]*\))?")


def simulator_verdict(log: str) -> tuple[float, str, float, float] | None:
    """(t, verdict, x, y) of the simulator's "finished at" line: its own account of the run.

    The bag alone cannot tell a collision from a run that stopped short: the simulator
    saw the step that entered the obstacle.
    """
    found = _VERDICT.findall(log)
    if not found:
        return None
    t, what, x, y = found[-1]
    return float(t), what, float(x), float(y)


def apply_verdict(result: Run, t: float, what: str, x: float, y: float,
                  moving_first: int = 0) -> None:
    """The simulator's collision as the run's: obstacles[k], or moving_obstacles[j] (the
    field's row moving_first + j) with its kind, "(struck)" or "(the robot's)"."""
    hit = _OBSTACLE.search(what)
    if hit is not None:
        moving, index, struck = hit.groups()
        result.status = "collision"
        result.collision = Collision(t, x, y, int(index) + (moving_first if moving else 0),
                                     "struck" if struck else "robot")


# rclpy's default line, `[FATAL] [time] [name]: text`; the time may be left out of the format.
_FATAL = re.compile(r"^\[FATAL\] (?:\[[\d.]+\] )?\[([^\]]+)\]: (.+)$", re.M)


def fatal_reason(nodes: Sequence[NodeProcess]) -> str | None:
    """"NODE: reason" of the first node that stopped on a start-up error (its one
    ``[FATAL]`` line, `lbcs_ros.ros.runner.refuse`), else None."""
    for node in nodes:
        if node.popen.returncode == 2:
            found = _FATAL.search(node.text())
            if found is not None:
                return f"{found.group(1)}: {found.group(2).strip()}"
    return None


def plan_overrides(plan: bool) -> dict[str, bool]:
    """--plan as a scenario override (and so as a parameter of every node)."""
    return {"planning.enabled": True} if plan else {}


def run(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario, plan_overrides(args.plan))
    except ScenarioError as exc:
        print(f"lbcs demo: {args.scenario}: {exc}", file=sys.stderr)
        return 2
    for warning in scenario.warnings:
        print(f"lbcs demo: {args.scenario}: warning: {warning}", file=sys.stderr)
    log_dir = args.logs or Path(tempfile.mkdtemp(prefix="lbcs_demo_"))
    try:
        log_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # e.g. --logs /dev/null: it exists, and is no folder
        reason = "exists and is not a folder" if log_dir.exists() else exc.strerror or exc
        print(f"lbcs demo: --logs {log_dir}: {reason}", file=sys.stderr)
        return 2
    from lbcs_ros.bag import BagError
    from lbcs_ros.bag.export import bag_to_run
    from lbcs_ros.cli.simulate import report
    from lbcs_ros.ros import processes

    env = processes.loopback_env()
    bag = (args.record or log_dir / scenario.name).resolve()
    if bag.exists():
        print(f"lbcs demo: --record {bag}: already exists", file=sys.stderr)
        return 2
    extra = {"simulator": {"time_scale": args.time_scale, "wait_for_subscribers": 3,
                           "wait_for_clock_subscribers": 1}}
    params = processes.pipeline_params(args.scenario.resolve(), not args.realtime, extra)
    for name in ("simulator", "landmark_detector", "controller"):
        params[name].update(plan_overrides(args.plan))
    clock = f"real time x{args.time_scale:g}" if args.realtime else "lockstep"
    print(f"lbcs demo: {scenario.name} through 3 node processes and a recorder ({clock}), "
          f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, logs in {log_dir}", flush=True)

    started = time.monotonic()
    # Lockstep: log times on the simulator's /clock, so the bag spans the simulated time.
    recorder = processes.start_node("recorder", {"output": str(bag),
                                                 "use_sim_time": not args.realtime},
                                    log_dir, env)
    nodes = [processes.start_node(name, params[name], log_dir, env)
             for name in ("landmark_detector", "controller")]
    # Waits for detector, controller and recorder (odom, /clock): step 0 is recorded too.
    simulator = processes.start_node("simulator", params["simulator"], log_dir, env)
    nodes.append(simulator)
    try:
        while simulator.popen.poll() is None and time.monotonic() - started < args.timeout:
            time.sleep(0.05)
    except KeyboardInterrupt:
        print("lbcs demo: interrupted", file=sys.stderr)
    finally:
        codes = processes.stop(nodes)
        codes.update(processes.stop([recorder]))  # last: it drains what is still queued
    elapsed = time.monotonic() - started
    fatal = fatal_reason([simulator, *nodes, recorder])
    if fatal is not None:  # a node refused its parameters: that is the user's answer
        print(f"lbcs demo: {fatal} (see {log_dir})", file=sys.stderr)
        return 2
    if simulator.popen.returncode is None or "finished at t" not in simulator.text():
        print(f"lbcs demo: the pipeline did not finish in {args.timeout:g} s "
              f"(exit codes {codes}); see {log_dir}", file=sys.stderr)
        return 1
    try:
        result = bag_to_run(bag)
    except BagError as exc:
        print(f"lbcs demo: {exc}", file=sys.stderr)
        return 1
    result.mode = "realtime" if args.realtime else "lockstep"
    verdict = simulator_verdict(simulator.text())
    if verdict is not None:
        apply_verdict(result, *verdict, len(scenario.obstacles))
    print(report(scenario, result))
    if verdict is not None:
        print(f"simulator        {verdict[1]} at t = {verdict[0]:g} s")
    print(f"wall time        {elapsed:.1f} s for {len(result)} odometry messages")
    print(f"bag              {bag}")
    return 0 if result.reached else 1
