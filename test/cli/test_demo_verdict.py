# SPDX-License-Identifier: Apache-2.0
"""`lbcs demo` ends its summary with the simulator's own verdict (a collision)."""

from __future__ import annotations

from conftest import SCENARIOS

from lbcs_ros.scenario import load_scenario


def test_demo_reports_the_simulators_collision() -> None:
    from lbcs_ros.cli.demo import apply_verdict, simulator_verdict
    from lbcs_ros.cli.simulate import report

    log = ("[INFO] [1.2] [simulator]: finished at t = 1.06 s: collided with obstacles[3]; "
           "pose (14.2337, 27.1691, 0.0000), distance 10.9826\n")
    verdict = simulator_verdict(log)
    assert verdict == (1.06, "collided with obstacles[3]", 14.2337, 27.1691)
    scenario = load_scenario(SCENARIOS / "example_8_2.yaml", {"integration.t_final": 0.05})
    run = scenario.run()
    apply_verdict(run, *verdict)
    assert run.status == "collision" and run.collision.obstacle == 3
    assert "result           collided" in report(scenario, run, quiet=True)


def test_demo_reports_a_moving_obstacles_collision_with_its_kind() -> None:
    from lbcs_ros.cli.demo import apply_verdict, simulator_verdict
    from lbcs_ros.cli.simulate import report

    scenario = load_scenario(SCENARIOS / "moving_known.yaml", {"integration.t_final": 0.05})
    q = len(scenario.obstacles)
    for kind, whose in (("struck", "struck: it reached the robot"), ("the robot's",
                                                                     "the robot's")):
        log = (f"[INFO] [1.2] [simulator]: finished at t = 1.06 s: collided with "
               f"moving_obstacles[1] ({kind}); pose (14.2337, 27.1691, 0.0000), distance 1\n")
        verdict = simulator_verdict(log)
        assert verdict == (1.06, f"collided with moving_obstacles[1] ({kind})", 14.2337,
                           27.1691)
        run = scenario.run()
        apply_verdict(run, *verdict, q)
        assert run.status == "collision" and run.collision.obstacle == q + 1
        text = report(scenario, run, quiet=True)
        assert f"collision        moving_obstacles[1] at t = 1.06 s, (14.23, 27.17), {whose}" \
            in text
        expected = "1 the robot's, 0 struck" if kind != "struck" else "0 the robot's, 1 struck"
        assert f"collisions: {expected}" in text
