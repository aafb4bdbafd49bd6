# SPDX-License-Identifier: Apache-2.0
"""The node executables as a user starts them: signals, bad scenarios, params files, launch."""

from __future__ import annotations

import ast
import importlib.metadata
import importlib.util
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, SCENARIOS, RosHarness

pytest.importorskip("rclpy")

from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.parameter import parameter_value_to_python

from lbcs_ros.ros.processes import NODES, ros_args

SCENARIO = SCENARIOS / "example_9_4.yaml"
STARTUP_LINE = {"simulator": "car from", "landmark_detector": "rule over",
                "controller": "car laws", "recorder": "recording"}


def wait_started(ros: RosHarness, proc, node: str) -> None:
    ros.spin_until(lambda: STARTUP_LINE[node] in proc.text() or proc.popen.poll() is not None,
                   what=f"{node} to start")
    assert proc.popen.poll() is None, proc.text()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("node", NODES)
def test_node_exits_cleanly_on_signal(ros: RosHarness, node: str, sig: int) -> None:
    proc = ros.start(node, {"scenario": str(SCENARIO)})
    wait_started(ros, proc, node)
    proc.popen.send_signal(sig)
    assert proc.popen.wait(timeout=60) == 0, proc.text()
    assert "Traceback" not in proc.text()


def test_a_signal_right_after_start_up_is_a_clean_exit_every_time(ros: RosHarness) -> None:
    """The start-up line comes from the node's constructor, so a signal sent the moment it
    is read lands in the last moments of start-up: the executor and rclpy's shutdown must
    not race it (they did: 1 stop in 4 printed a traceback, some exited 1)."""
    for i in range(12):  # each node, each signal, twice
        node, sig = NODES[i % 3], (signal.SIGINT, signal.SIGTERM)[i // 3 % 2]
        cmd = [sys.executable, "-m", f"lbcs_ros.ros.nodes.{node}",
               *ros_args({"scenario": str(SCENARIO)})]
        proc = subprocess.Popen(cmd, env=ros.env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True)
        seen = ""
        while STARTUP_LINE[node] not in seen and proc.poll() is None:
            seen += proc.stdout.readline()
        proc.send_signal(sig)  # at once, not after a poll interval
        rc = proc.wait(timeout=60)
        out = seen + proc.stdout.read()
        assert rc == 0, out
        assert "Traceback" not in out and "Exception ignored" not in out, out



# A node whose main thread is inside a finalizer when the signal comes, as numba's LLVM
# objects are at times at the end of start-up.
FINALIZER_NODE = """
import sys, time
from rclpy.node import Node
from lbcs_ros.ros.runner import run_node

class Slow:
    def __del__(self):
        time.sleep(0.05)

class Busy(Node):
    def __init__(self):
        super().__init__("busy")
        print("ready", flush=True)
        for _ in range(40):  # 2 s of finalizers, the signal lands in one of them
            Slow()

sys.exit(run_node("busy", Busy))
"""


def test_a_signal_inside_a_finalizer_is_a_clean_exit(ros: RosHarness) -> None:
    """A signal that lands while the main thread runs a `__del__` is recorded, not raised:
    a KeyboardInterrupt there printed "Exception ignored" and a traceback (CI, from numba)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        proc = subprocess.Popen([sys.executable, "-c", FINALIZER_NODE], env=ros.env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, text=True)
        assert proc.stdout.readline().strip() == "ready"
        proc.send_signal(sig)
        rc = proc.wait(timeout=60)
        out = proc.stdout.read()
        assert rc == 0, out
        assert "Traceback" not in out and "Exception ignored" not in out, out


BAD = [
    ("missing", {"scenario": "/no/such/scenario.yaml"}, "cannot read"),
    ("unset", {}, "parameter 'scenario' is not set"),
    ("bad gain", {"gains.lambda": -1.0}, "gains.lambda: must be > 0, got -1"),
    ("bad YAML", None, "not valid YAML"),
]


@pytest.mark.parametrize(("case", "params", "message"), BAD, ids=[b[0] for b in BAD])
@pytest.mark.parametrize("node", NODES)
def test_bad_scenario_is_one_line_and_nonzero_exit(ros: RosHarness, tmp_path: Path, node: str,
                                                   case: str, params: dict | None,
                                                   message: str) -> None:
    if params is None:
        broken = tmp_path / "broken.yaml"
        broken.write_text("model: [car\n")
        params = {"scenario": str(broken)}
    elif case == "bad gain":
        params = {"scenario": str(SCENARIO), **params}
    proc = ros.start(node, params)
    assert proc.popen.wait(timeout=30) == 2
    lines = [line for line in proc.text().splitlines() if line.strip()]
    assert len(lines) == 1, proc.text()
    assert message in lines[0] and node in lines[0]
    assert "Traceback" not in proc.text()


FILE_CASES = [  # the `scenario` parameter read like any input file
    ("controller", "name: caf\u00e9\n".encode("latin-1"), "not UTF-8 text: byte 0xe9 at offset 9"),
    ("simulator", "name: x\n".encode("utf-16"), "not UTF-8 text: byte 0xff at offset 0"),
    # rclpy took the integer and failed with SystemError in the detector
    ("landmark_detector", b"integration: {dt: 1" + b"0" * 400 + b"}\n",
     "integration.dt: integer of 401 characters at line 1 is out of range"),
]


@pytest.mark.parametrize(("node", "content", "message"), FILE_CASES,
                         ids=[f"{c[0]}-{c[2][:20]}" for c in FILE_CASES])
def test_scenario_file_not_utf8_or_with_a_huge_number_is_one_line(
        ros: RosHarness, tmp_path: Path, node: str, content: bytes, message: str) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(content)
    proc = ros.start(node, {"scenario": str(bad)})
    assert proc.popen.wait(timeout=30) == 2
    lines = [line for line in proc.text().splitlines() if line.strip()]
    assert len(lines) == 1, proc.text()
    assert message in lines[0] and str(bad) in lines[0] and node in lines[0], lines[0]


def declared_parameters(ros: RosHarness, node: str) -> dict[str, object]:
    lister = ros.node.create_client(ListParameters, f"/{node}/list_parameters")
    getter = ros.node.create_client(GetParameters, f"/{node}/get_parameters")
    names = ros.call(lister, ListParameters.Request(), f"{node}/list_parameters").result.names
    out: dict[str, object] = {}
    for name in names:
        # One at a time: a parameter declared without a value has no entry in a batch.
        values = ros.call(getter, GetParameters.Request(names=[name]),
                          f"{node}/get_parameters").values
        out[name] = parameter_value_to_python(values[0]) if values else None
    return out


def node_params(node: str, ros: RosHarness) -> dict[str, str]:
    if node == "recorder":  # never into the checkout
        return {"output": str(ros.log_dir / f"bag_{len(ros.started)}")}
    return {"scenario": str(SCENARIO)}


PARAM_FILES = sorted(p for p in (ROOT / "config").glob("*.yaml"))


@pytest.mark.parametrize("path", PARAM_FILES, ids=[p.name for p in PARAM_FILES])
def test_params_files_set_only_declared_parameters(ros: RosHarness, path: Path) -> None:
    data = yaml.safe_load(path.read_text())
    for node, section in data.items():
        assert node in (*NODES, "recorder"), f"{path.name}: {node} is no node of this package"
        proc = ros.start(node, node_params(node, ros), params_file=path,
                         name=f"{node}_{path.stem}")
        wait_started(ros, proc, node)
        declared = declared_parameters(ros, node)
        for name, value in section["ros__parameters"].items():
            assert name in declared, f"{path.name}: {node} has no parameter {name}"
            assert declared[name] == value, f"{path.name}: {node}.{name}"
        proc.popen.send_signal(signal.SIGINT)
        assert proc.popen.wait(timeout=60) == 0


def launch_nodes() -> list[tuple[str, set[str]]]:
    """(executable, parameter names) of every Node(...) in launch/sim.launch.py, by reading it."""
    tree = ast.parse((ROOT / "launch" / "sim.launch.py").read_text())
    found = []
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", None) == "Node":
            kw = {k.arg: k.value for k in call.keywords}
            if ast.literal_eval(kw["package"]) != "lbcs_ros":
                continue  # rviz2
            executable = ast.literal_eval(kw["executable"])
            names = set()
            for item in kw["parameters"].elts:
                if isinstance(item, ast.Dict):
                    names |= {ast.literal_eval(k) for k in item.keys}
            found.append((executable, names))
    return found


def test_launch_file_names_existing_executables_and_parameters(ros: RosHarness) -> None:
    scripts = {ep.name for ep in importlib.metadata.entry_points(group="console_scripts")
               if ep.value.startswith("lbcs_ros.")}
    nodes = launch_nodes()
    assert {e for e, _ in nodes} == {*NODES, "recorder"}
    for executable, names in nodes:
        assert executable in scripts
        proc = ros.start(executable, node_params(executable, ros))
        wait_started(ros, proc, executable)
        missing = names - set(declared_parameters(ros, executable))
        assert not missing, f"{executable} does not declare {missing}"


def test_launch_file_imports(ros2_tools: dict[str, str]) -> None:
    """launch_ros is no wheel: the ros2_tools fixture finds it (or says why it skips)."""
    if "launch_ros" not in sys.modules and importlib.util.find_spec("launch_ros") is None:
        pytest.fail("launch_ros works in a subprocess but not here: source scripts/ros_env.sh")
    spec = importlib.util.spec_from_file_location("sim_launch", ROOT / "launch" / "sim.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert len(module.generate_launch_description().entities) >= 3


def test_simulator_without_tf2_msgs_warns_once_and_runs(ros_env: dict[str, str]) -> None:
    """tf2_msgs has no wheel: hidden here as on a venv without it; the run goes on."""
    hide = ("import sys; sys.modules['tf2_msgs'] = sys.modules['tf2_msgs.msg'] = None; "
            "from lbcs_ros.ros.nodes.simulator import main; main()")
    cmd = [sys.executable, "-c", hide, *ros_args({
        "scenario": str(SCENARIO), "wait_for_subscribers": 0, "exit_on_finish": True,
        "time_scale": 1000.0, "integration.t_final": 3.0})]
    done = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=60)
    out = done.stdout + done.stderr
    assert done.returncode == 1, out  # did not reach the target by t_final
    assert "finished at t = 3 s" in out, out
    warnings = [line for line in out.splitlines() if "running without /tf" in line]
    assert len(warnings) == 1 and "tf2_msgs is not installed" in warnings[0], out


@pytest.mark.parametrize("node", ["player", "recorder"])
def test_bag_nodes_start_without_the_core(ros_env: dict[str, str], node: str) -> None:
    """The bag nodes compute nothing: importing them must not bring in the core and numba
    (half a second of CPU at each start; the node runner imported them for all nodes)."""
    probe = (f"import sys, lbcs_ros.ros.nodes.{node}; "
             "print(sorted(m for m in ('numba', 'lbcs_ros.core') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]", done.stdout


def test_stamped_default_follows_the_distro_as_nav2() -> None:
    from lbcs_ros.ros.cmd_vel import stamped_by_default

    assert [stamped_by_default(d) for d in ("humble", "jazzy", "kilted", "lyrical", "rolling")] \
        == [False, False, True, True, True]
    assert stamped_by_default("") is False  # unknown: Twist, as before


@pytest.mark.parametrize("node", ["simulator", "controller"])
def test_stamped_takes_nav2s_parameter_name(ros: RosHarness, node: str) -> None:
    from lbcs_ros.ros.cmd_vel import stamped_by_default

    default = ros.start(node, {"scenario": str(SCENARIO)})
    nav2 = ros.start(node, {"scenario": str(SCENARIO), "enable_stamped_cmd_vel": True},
                     remaps={"__node": f"{node}_nav2"}, name=f"{node}_nav2")
    for proc in (default, nav2):
        wait_started(ros, proc, node)
    values = declared_parameters(ros, node)
    assert values["stamped"] is values["enable_stamped_cmd_vel"] is stamped_by_default()
    values = declared_parameters(ros, f"{node}_nav2")
    assert values["stamped"] is values["enable_stamped_cmd_vel"] is True
    ends = (ros.node.get_publisher_names_and_types_by_node if node == "controller"
            else ros.node.get_subscriber_names_and_types_by_node)

    def cmd_vel_type() -> list[str]:
        from rclpy.node import NodeNameNonExistentError

        try:
            return dict(ends(f"{node}_nav2", "/")).get("/cmd_vel", [])
        except NodeNameNonExistentError:  # its log line came before its discovery did
            return []

    ros.spin_until(lambda: bool(cmd_vel_type()), what=f"{node}_nav2 in the graph")
    assert cmd_vel_type() == ["geometry_msgs/msg/TwistStamped"]


@pytest.mark.parametrize("node", ["simulator", "controller"])
def test_stamped_and_its_nav2_name_must_agree(ros: RosHarness, node: str) -> None:
    proc = ros.start(node, {"scenario": str(SCENARIO), "stamped": True,
                            "enable_stamped_cmd_vel": False})
    assert proc.popen.wait(timeout=30) == 2
    lines = [line for line in proc.text().splitlines() if line.strip()]
    assert len(lines) == 1 and "'stamped' and 'enable_stamped_cmd_vel' disagree" in lines[0], \
        proc.text()
