# SPDX-License-Identifier: Apache-2.0
"""`lbcs simulate`: run a scenario offline and print the switching record and a summary."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from lbcs_ros.core import MODES, Run, ScenarioError, UnreachableError, format_switching_record
from lbcs_ros.core.record import VERDICTS
from lbcs_ros.io.outputs import input_named, write_text_atomically
from lbcs_ros.runtime.scanned_run import run_scanned
from lbcs_ros.scenario import Scenario, load_scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("simulate", help="integrate a scenario without ROS",
                              description="Integrate a scenario file and print the switching "
                              "record S|p, I(S|p) and a summary. Exit 0 when the target was "
                              "reached, 1 when not (or when --plan finds it unreachable), "
                              "2 for bad input.")
    p.add_argument("scenario", type=Path, help="scenario YAML (see config/scenarios/)")
    p.add_argument("--mode", choices=MODES, help="integration mode (default: the file's)")
    p.add_argument("--dt", type=float, help="step size in seconds (default: the file's)")
    p.add_argument("--t-final", type=float, help="end time in seconds (default: the file's)")
    p.add_argument("--max-steps", type=int, metavar="N",
                   help="integration.max_steps: refuse a run of more than N steps (t_final "
                   "/ dt) up front (default: the file's, else 1,000,000)")
    p.add_argument("--plan", action="store_true",
                   help="plan the landmarks (the scenario's planning section, enabled): keep "
                   "its obstacles, start and target, replace its landmarks and rule by a "
                   "planned path's, followed in path order")
    for name in ("accel", "decel"):
        p.add_argument(f"--max-{name}", type=float, metavar="A",
                       help=f"limits.max_{name} (m/s^2, 0 = none; sampled mode only)")
    p.add_argument("--delay-steps", type=int, metavar="D",
                   help="integration.delay_steps: apply command k during step k + D "
                   "(sampled mode only; default 0)")
    p.add_argument("--no-guard", action="store_true",
                   help="guard.enabled: false: hold the sampled commands unchecked")
    p.add_argument("--out", type=Path, help="write the per-step table to this CSV")
    p.add_argument("--plot", type=Path, metavar="FIGURE",
                   help="also draw the run's figures to this PNG or SVG (see lbcs plot)")
    p.add_argument("--quiet", action="store_true", help="print the summary only")
    p.set_defaults(func=run)


def overrides_from(args: argparse.Namespace) -> dict[str, Any]:
    """Command-line settings as scenario overrides, so they are validated like the file."""
    out: dict[str, Any] = {}
    if args.mode is not None:
        out["integration.mode"] = args.mode
    if args.dt is not None:
        out["integration.dt"] = args.dt
    if args.t_final is not None:
        out["integration.t_final"] = args.t_final
    if getattr(args, "max_steps", None) is not None:
        out["integration.max_steps"] = args.max_steps
    if getattr(args, "plan", False):
        out["planning.enabled"] = True
    for name in ("accel", "decel"):
        if getattr(args, f"max_{name}", None) is not None:
            out[f"limits.max_{name}"] = getattr(args, f"max_{name}")
    if getattr(args, "delay_steps", None) is not None:
        out["integration.delay_steps"] = args.delay_steps
    if getattr(args, "no_guard", False):
        out["guard.enabled"] = False
    return out


def run(args: argparse.Namespace) -> int:
    for option, path in (("--out", args.out), ("--plot", args.plot)):
        if path is not None and input_named(path, [args.scenario]) is not None:
            print(f"lbcs simulate: {option} {path}: is the scenario file; name another file",
                  file=sys.stderr)
            return 2
    try:
        scenario = load_scenario(args.scenario, overrides_from(args))
    except UnreachableError as exc:  # a valid scenario whose target cannot be reached
        print(f"lbcs simulate: {args.scenario}: {exc}", file=sys.stderr)
        return 1
    except ScenarioError as exc:
        print(f"lbcs simulate: {args.scenario}: {exc}", file=sys.stderr)
        return 2
    for warning in scenario.warnings:
        print(f"lbcs simulate: {args.scenario}: warning: {warning}", file=sys.stderr)
    try:
        result = run_scanned(scenario)  # without a lidar: scenario.run()
    except ScenarioError as exc:  # e.g. limits with a mode other than sampled
        print(f"lbcs simulate: {args.scenario}: {exc}", file=sys.stderr)
        return 2
    if args.out is not None:
        try:
            write_text_atomically(args.out, result.to_csv)
        except OSError as exc:
            print(f"lbcs simulate: --out {args.out}: {exc.strerror or exc}", file=sys.stderr)
            return 2
    print(report(scenario, result, quiet=args.quiet))
    if args.plot is not None:
        from lbcs_ros.cli.plot import plot_after_simulate
        from lbcs_ros.viz import PlotError

        try:
            plot_after_simulate(result, args.plot)
        except PlotError as exc:
            print(f"lbcs simulate: --plot {args.plot}: {exc}", file=sys.stderr)
            return 2
        print(f"figure           {args.plot}")
    return 0 if result.reached else 1


def is_moving_obstacle(scenario: Scenario, obstacle: int) -> bool:
    """Obstacle `obstacle` of the run's field is one of the moving ones (after the still)."""
    return bool(scenario.moving_obstacles) and obstacle >= len(scenario.obstacles)


def report(scenario: Scenario, result: Run, quiet: bool = False) -> str:
    """The switching record and summary as `lbcs simulate` prints them."""
    s = result.summary()
    integ = scenario.integration
    lines = [f"{scenario.name}: {scenario.model}, {scenario.rule} rule, {result.mode} mode, "
             f"dt {result.dt:g} s, t_final {integ.t_final:g} s"]
    if not quiet:
        lines.append(format_switching_record(result.switching_record(), result.dt))
    lines.append(f"result           {VERDICTS[result.status]}")
    if result.stall is not None:
        st = result.stall
        lines.append(f"stalled          at ({st.x:.4g}, {st.y:.4g}), t = {st.t:g} s, subsystem "
                     f"{st.p} (landmark {st.landmark}): a local minimum of L")
    plan = scenario.landmark_plan
    if plan is not None:
        lines.append(f"plan             {len(plan.landmarks)} landmarks along a "
                     f"{plan.path.length:.4g} m path (margin {plan.margin:g}, spacing "
                     f"{plan.spacing:g}, capture {plan.capture:g})")
        lines += [f"plan check       {v}" for v in plan.violations]
    scan = result.world.get("scan")
    if scan is not None:  # a lidar: the closed loop with the simulated scan
        stalls = sum(1 for r in result.notes.get("replans", []) if "cause" not in r)
        lines.append(f"scan             {scan['scans']} scans, {scan['replans']} replans "
                     f"(plan blocked), {stalls} after stalls, {scan['found']} disks found "
                     f"(of {len(scenario.unknown_obstacles)} unknown obstacles)"
                     + (f", {scan['tracked']} tracks handed to the loop (summed over the "
                        "scans)" if "tracked" in scan else ""))
        lines += [f"replan failed    {f['count']} time(s) from t = {f['first_t']:g} s: "
                  f"{f['reason']}" for f in scan["failed_replans"]]
    elif "replans" in s:  # the path rule: how often it replanned after a stall
        points = ", ".join(f"({r['at'][0]:.3g}, {r['at'][1]:.3g})"
                           for r in result.notes["replans"])
        lines.append(f"replans          {s['replans']}" + (f", from {points}" if points else ""))
    escapes = result.notes.get("escapes")
    if escapes:
        points = ", ".join(f"({x:.3g}, {y:.3g})" for x, y in escapes)
        lines.append(f"escapes          {len(escapes)} virtual landmark(s): {points}")
    q = len(scenario.obstacles)
    if result.collision is not None and is_moving_obstacle(scenario, result.collision.obstacle):
        c = result.collision
        whose = "struck: it reached the robot" if c.kind == "struck" else "the robot's"
        lines.append(f"collision        moving_obstacles[{c.obstacle - q}] at t = {c.t:g} s, "
                     f"({c.x:.4g}, {c.y:.4g}), {whose}")
    elif result.collision is not None:
        c = result.collision
        which = f"obstacles[{c.obstacle}]"
        if "unknown_obstacle" in result.notes:
            which = f"unknown_obstacles[{result.notes['unknown_obstacle']}]"
        elif "found_disk" in result.notes:
            which = f"a disk the scan found (found[{result.notes['found_disk']}])"
        lines.append(f"collision        {which} at t = {c.t:g} s, ({c.x:.4g}, {c.y:.4g})")
    if scenario.moving_obstacles:
        lines.append(f"moving obstacles {len(scenario.moving_obstacles)}; collisions: "
                     f"{s['collisions_robot']} the robot's, {s['collisions_struck']} struck")
    lines += [
        f"final distance   {s['final_distance']:.6g}",
        f"time             {s['time']:g} s ({s['steps']} steps)",
        f"path length      {s['path_length']:.6g}",
        f"closest approach {s['closest_approach']:.6g}",
    ]
    if "held_clearance" in s:  # sampled: over the held motion between the rows too
        g = scenario.guard
        lines.append(f"held clearance   {s['held_clearance']:.6g} (over the motion of each "
                     "held command)")
        lines.append(f"guard            {s['guard_scaled']} commands scaled, "
                     f"{s['guard_stopped']} stopped" + (
                         f" (hold {g.hold(result.dt):g} s, margin {g.margin:g})" if g.enabled
                         else " (off)"))
    lines.append(f"switches         {s['switches']}")
    if scenario.car is not None:
        limit = math.degrees(scenario.car.phi_max)
        lines.append(f"max steering     {s['max_steering_angle']:.4f} rad "
                     f"({math.degrees(s['max_steering_angle']):.1f} deg; phi_max {limit:.1f} deg)")
    return "\n".join(lines)
