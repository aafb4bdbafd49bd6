"""`lbcs demo`: the paper's Example 9.4 through the three nodes, as separate processes."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from lbcs_ros.core import ScenarioError, load_scenario

DEFAULT = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "example_9_4.yaml"


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo", help="run a scenario through simulator, landmark_detector and controller",
        description="Start the simulator, landmark_detector and controller nodes as separate "
        "processes on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST), run the scenario "
        "to the end, and print its switching record and summary. Exit 0 when the target "
        "was reached.")
    p.add_argument("scenario", type=Path, nargs="?", default=DEFAULT,
                   help="scenario YAML (default: Example 9.4)")
    p.add_argument("--realtime", action="store_true",
                   help="real-time clock instead of lockstep")
    p.add_argument("--time-scale", type=float, default=10.0,
                   help="with --realtime: simulated seconds per wall second (default 10)")
    p.add_argument("--timeout", type=float, default=110.0,
                   help="give up after this many wall seconds (default 110)")
    p.add_argument("--logs", type=Path, help="keep the nodes' logs in this folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"lbcs demo: {args.scenario}: {exc}", file=sys.stderr)
        return 2
    if args.realtime and not args.time_scale > 0:
        print("lbcs demo: --time-scale: must be > 0", file=sys.stderr)
        return 2
    # ROS is needed from here on only; `lbcs simulate` works without it.
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from lbcs_ros.cli.simulate import report
    from lbcs_ros.core.record import assemble_run
    from lbcs_ros.nodes import processes
    from lbcs_ros.nodes.monitor import RunMonitor

    env = processes.loopback_env()
    log_dir = args.logs or Path(tempfile.mkdtemp(prefix="lbcs_demo_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    extra = {"simulator": {"time_scale": args.time_scale}} if args.realtime else None
    params = processes.pipeline_params(args.scenario.resolve(), not args.realtime, extra)
    clock = f"real time x{args.time_scale:g}" if args.realtime else "lockstep"
    print(f"lbcs demo: {scenario.name} through 3 node processes ({clock}), "
          f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, logs in {log_dir}", flush=True)

    os.environ.update(env)  # the in-process monitor joins the same domain, on loopback
    rclpy.init()
    monitor = RunMonitor()
    executor = SingleThreadedExecutor()
    executor.add_node(monitor)
    started = time.monotonic()
    nodes = [processes.start_node(name, params[name], log_dir, env)
             for name in ("landmark_detector", "controller")]
    try:
        # The monitor must hear the run from step 0: the simulator starts once it does.
        while not monitor.connected() and time.monotonic() - started < args.timeout:
            executor.spin_once(timeout_sec=0.05)
        params["simulator"]["wait_for_subscribers"] = 3  # detector, controller, monitor
        nodes.append(processes.start_node("simulator", params["simulator"], log_dir, env))
        simulator = nodes[-1]
        while simulator.popen.poll() is None and time.monotonic() - started < args.timeout:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):  # the last messages still in flight
            executor.spin_once(timeout_sec=0.02)
    except KeyboardInterrupt:
        print("lbcs demo: interrupted", file=sys.stderr)
    finally:
        codes = processes.stop(nodes)
        executor.shutdown()
        monitor.destroy_node()
        rclpy.try_shutdown()
    elapsed = time.monotonic() - started
    if "simulator" not in codes or not monitor.streams.odom:
        print(f"lbcs demo: the pipeline did not finish in {args.timeout:g} s "
              f"(exit codes {codes}); see {log_dir}", file=sys.stderr)
        return 1
    system = scenario.build_system()
    last = monitor.streams.odom[-1]
    status = "reached" if system.in_target((last[1], last[2], last[3])) else "timeout"
    result = assemble_run(system, monitor.streams, status, "lockstep" if not args.realtime
                          else "realtime", scenario.world())
    print(report(scenario, result))
    print(f"wall time        {elapsed:.1f} s for {len(result)} odometry messages")
    return 0 if result.reached else 1
