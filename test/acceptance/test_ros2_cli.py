# SPDX-License-Identifier: Apache-2.0
"""The real ros2 tools on the colcon-built package: launch, run, param, topic echo /tf.

They need the ros2 CLI, launch_ros and tf2_msgs: a ROS 2 install, or the official sources
in ../shared/ros2-tools put into the venv by scripts/ros2_tools.sh (CI does). Where neither
is present, the `ros2` fixture (test/conftest.py) skips them with that reason.
"""

from __future__ import annotations

import importlib.metadata
import re
import time
from pathlib import Path

import yaml
from conftest import ROOT, Ros2Cli

from lbcs_ros.bag import BagReader
from lbcs_ros.runtime.topics import CONTROLLER, DETECTOR, SIMULATOR, TOPICS

SCENARIO = ROOT / "config" / "scenarios" / "example_9_4.yaml"
SHIPPED_BAG = ROOT / "bags" / "example_9_4"
# tf2_msgs/msg/TFMessage on Jazzy and Kilted (rosbags' hash_rihs01 gives the same).
TF_MESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
STARTUP = {"simulator": "car from", "landmark_detector": "rule over", "controller": "car laws",
           "recorder": "recording to"}


def executables() -> list[str]:
    dist = importlib.metadata.distribution("lbcs_ros")
    return sorted(ep.name for ep in dist.entry_points if ep.group == "console_scripts")


def tf_and_odom(bag: Path) -> tuple[list, list, str]:
    """(/tf messages, /odom messages, /tf type hash) of a bag, read with rosbags."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        by_topic: dict[str, list] = {"/tf": [], "/odom": []}
        conns = [c for c in reader.connections if c.topic in by_topic]
        assert {c.topic for c in conns} == set(by_topic), [c.topic for c in reader.connections]
        tf_type = next(c.msgtype for c in conns if c.topic == "/tf")
        assert tf_type == "tf2_msgs/msg/TFMessage"
        for conn, _, raw in reader.messages(connections=conns):
            by_topic[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    meta = BagReader(bag).open().topics["/tf"]
    return by_topic["/tf"], by_topic["/odom"], meta.type_description_hash


def once_per_stamp(odom: list) -> list:
    """Odometry once per stamp: a lockstep simulator republishes odom k when no command came
    in time (a node still starting: CI saw 690 odoms for 688 steps); the copy must equal it."""
    first: dict[tuple[int, int], object] = {}
    for o in odom:
        key = (o.header.stamp.sec, o.header.stamp.nanosec)
        if key in first:
            assert o.pose.pose.position == first[key].pose.pose.position, key
        first.setdefault(key, o)
    return list(first.values())


def assert_tf_equals_odom(tf: list, odom: list) -> None:
    """One odom -> base_link per odometry stamp (/tf does not repeat one: tf2 would warn
    TF_REPEATED_DATA), same stamp, same pose to 1e-9."""
    odom = once_per_stamp(odom)
    assert len(odom) > 100 and len(tf) == len(odom), (len(tf), len(odom))
    for t, o in zip(tf, odom, strict=True):
        (tr,) = t.transforms
        assert (tr.header.frame_id, tr.child_frame_id) == (o.header.frame_id, o.child_frame_id)
        assert (tr.header.frame_id, tr.child_frame_id) == ("odom", "base_link")
        assert (tr.header.stamp.sec, tr.header.stamp.nanosec) == (
            o.header.stamp.sec, o.header.stamp.nanosec)
        p, q = o.pose.pose.position, o.pose.pose.orientation
        a, r = tr.transform.translation, tr.transform.rotation
        got = (a.x, a.y, a.z, r.x, r.y, r.z, r.w)
        want = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
        assert max(abs(g - w) for g, w in zip(got, want, strict=True)) <= 1e-9, (got, want)


def test_ros2_launch_lockstep_to_the_target_with_tf_in_the_bag(ros2: Ros2Cli,
                                                               tmp_path: Path) -> None:
    """Example 9.4 in lockstep through the real `ros2 launch`: it ends by itself with 0."""
    bag = tmp_path / "bag"
    done = ros2.run("launch", "lbcs_ros", "sim.launch.py", "lockstep:=true", f"bag:={bag}",
                    f"scenario:={SCENARIO}", timeout=240)
    out = done.stdout + done.stderr
    assert done.returncode == 0, out[-4000:]
    assert "finished at t = 68.7 s: reached the target" in out, out[-4000:]
    for node in ("simulator", "landmark_detector", "controller", "recorder"):
        assert f"process[{node}-" in out and "ERROR" not in out, out[-4000:]
    tf, odom, tf_hash = tf_and_odom(bag)
    assert_tf_equals_odom(tf, odom)
    assert len(once_per_stamp(odom)) == 688  # steps 0..687: 68.7 s at dt 0.1, each recorded
    assert tf_hash == TF_MESSAGE_HASH


def test_ros2_run_every_executable(ros2: Ros2Cli, tmp_path: Path) -> None:
    """Each console script as `ros2 run lbcs_ros X`; Ctrl-C (to the group) ends it with 0."""
    names = executables()
    assert {"lbcs", "simulator", "landmark_detector", "controller", "recorder",
            "player"} <= set(names)
    for name in names:
        if name == "lbcs":
            done = ros2.run("run", "lbcs_ros", "lbcs", "--help")
            assert done.returncode == 0 and "simulate" in done.stdout, done.stderr
    nodes = {}
    for name in STARTUP:
        params = ["-p", f"scenario:={SCENARIO}"] if name != "recorder" else [
            "-p", f"output:={tmp_path / 'bag'}"]
        if name == "simulator":  # start at once, alone: real time, /tf from step 0
            params += ["-p", "wait_for_subscribers:=0", "-p", "publish_map_odom_tf:=true"]
        nodes[name] = ros2.start("run", "lbcs_ros", name, "--ros-args", *params, name=name)
    player = ros2.start("run", "lbcs_ros", "player", "--ros-args", "-p",
                        f"bag:={SHIPPED_BAG}", "-p", "rate:=200.0", "-r", "__ns:=/replay",
                        name="player")
    for name, proc in nodes.items():
        ros2.wait_for(proc, STARTUP[name])
    assert player.wait(timeout=60) == 0, ros2.logs()
    assert "played" in ros2.log(player)

    echo = ros2.run("topic", "echo", "--once", "--no-daemon", "/tf", "tf2_msgs/msg/TFMessage",
                    timeout=60)
    assert echo.returncode == 0, echo.stderr
    (transform,) = yaml.safe_load(echo.stdout.split("---")[0])["transforms"]
    assert transform["header"]["frame_id"] == "odom"
    assert transform["child_frame_id"] == "base_link"
    static = ros2.run("topic", "echo", "--once", "--no-daemon", "--qos-durability",
                      "transient_local", "--qos-reliability", "reliable", "/tf_static",
                      "tf2_msgs/msg/TFMessage", timeout=60)
    assert static.returncode == 0, static.stderr
    (identity,) = yaml.safe_load(static.stdout.split("---")[0])["transforms"]
    assert (identity["header"]["frame_id"], identity["child_frame_id"]) == ("map", "odom")
    assert identity["transform"]["rotation"]["w"] == 1.0
    for _ in range(20):  # the CLI's own node discovers the graph from scratch
        info = ros2.run("topic", "info", "--verbose", "--no-daemon", "/tf")
        if info.returncode == 0:
            break
        time.sleep(0.5)
    assert "Type: tf2_msgs/msg/TFMessage" in info.stdout, info.stdout + info.stderr
    assert f"Topic type hash: {TF_MESSAGE_HASH}" in info.stdout, info.stdout
    for node in (SIMULATOR, DETECTOR, CONTROLLER):
        assert_graph_matches_the_table(ros2, node)
    for name, proc in nodes.items():
        assert ros2.stop(proc) == 0, f"{name}\n{ros2.log(proc)}"


def node_endpoints(ros2: Ros2Cli, node: str) -> dict[str, set[tuple[str, str]]]:
    """`ros2 node info`: {"Publishers": {(topic, type)}, "Subscribers": ...} of a node."""
    for _ in range(20):  # the CLI's own node discovers the graph from scratch
        done = ros2.run("node", "info", "--no-daemon", f"/{node}")
        if done.returncode == 0 and "Subscribers:" in done.stdout:
            break
        time.sleep(0.5)
    out: dict[str, set[tuple[str, str]]] = {}
    section = ""
    for line in done.stdout.splitlines():
        if line.strip().endswith(":") and not line.startswith("    "):
            section = line.strip()[:-1]
            out[section] = set()
        elif section and ": " in line:
            topic, msgtype = line.strip().split(": ", 1)
            out[section].add((topic, msgtype))
    return out


def assert_graph_matches_the_table(ros2: Ros2Cli, node: str) -> None:
    """The running node's topics are the table's (lbcs_ros.runtime.topics), and no others."""
    for attempt in range(20):
        # A fresh CLI node can list a node before it has discovered all of its endpoints
        # (CI saw the controller's four publishers missing once): a missing topic is asked
        # again, a topic that is not in the table fails at once.
        endpoints = node_endpoints(ros2, node)
        missing_any = False
        for section, column in (("Publishers", "publishers"), ("Subscribers", "subscribers")):
            graph = {(t, m) for t, m in endpoints.get(section, set())
                     if t not in ("/rosout", "/parameter_events")}
            table = {(t.name, m) for t in TOPICS if node in getattr(t, column)
                     for m in t.msgtypes}
            assert graph <= table, f"{node} {section} not in the table: {graph - table}"
            present = {t for t, _ in graph}
            missing = {t.name for t in TOPICS if node in getattr(t, column)
                       and t.name not in present and not t.only_with}
            if missing and attempt == 19:
                raise AssertionError(f"{node} {section} missing: {missing}")
            missing_any = missing_any or bool(missing)
        if not missing_any:
            return
        time.sleep(0.5)


def _param(ros2: Ros2Cli, *args: str) -> str:
    # --timeout: how long the CLI's node waits to discover the controller.
    done = ros2.run("param", *args, "--no-daemon", "--timeout", "20")
    return done.stdout + done.stderr


def test_ros2_param_set_get_describe_dump_and_load_back(ros2: Ros2Cli, tmp_path: Path) -> None:
    def controller(*extra: str) -> object:
        proc = ros2.start("run", "lbcs_ros", "controller", "--ros-args", "-p",
                          f"scenario:={SCENARIO}", *extra, name=f"controller{len(extra)}")
        ros2.wait_for(proc, STARTUP["controller"])
        return proc

    first = controller()
    assert "Set parameter successful" in _param(ros2, "set", "/controller", "gains.lambda",
                                                "0.07")
    assert "0.07" in _param(ros2, "get", "/controller", "gains.lambda")
    refused = _param(ros2, "set", "/controller", "integration.dt", "0.2")
    assert "read-only" in refused and "successful" not in refused, refused
    described = _param(ros2, "describe", "/controller", "integration.dt")
    assert "Read only: true" in described and "start-up only" in described, described
    # A refusal's limits are in the descriptor: ros2 param describe shows them.
    ranged = _param(ros2, "describe", "/controller", "v_max")
    assert "Min value: 0.0" in ranged and "Read only: true" not in ranged, ranged
    out_of_range = _param(ros2, "set", "/controller", "v_max", "-1")
    assert "successful" not in out_of_range and "v_max" in out_of_range, out_of_range
    dumped = ros2.run("param", "dump", "/controller", "--no-daemon", "--timeout", "20")
    assert dumped.returncode == 0, dumped.stderr
    dump = tmp_path / "controller.yaml"
    dump.write_text(dumped.stdout)
    params = yaml.safe_load(dumped.stdout)["/controller"]["ros__parameters"]
    assert params["gains"]["lambda"] == 0.07 and params["integration"]["dt"] == 0.1
    assert ros2.stop(first) == 0

    controller("--params-file", str(dump))  # a fresh process from the dump
    assert "0.07" in _param(ros2, "get", "/controller", "gains.lambda")


def launch_arguments(ros2: Ros2Cli, launch_file: str) -> set[str]:
    shown = ros2.run("launch", "lbcs_ros", launch_file, "--show-args")
    assert shown.returncode == 0, shown.stderr
    return set(re.findall(r"^    '(\w+)':$", shown.stdout, flags=re.MULTILINE))


def test_xml_launch_file_is_the_python_ones_twin(ros2: Ros2Cli, tmp_path: Path) -> None:
    """sim.launch.xml: the same arguments; lockstep to the target, every step recorded."""
    names = launch_arguments(ros2, "sim.launch.xml")
    assert names == launch_arguments(ros2, "sim.launch.py")
    assert {"scenario", "lockstep", "record", "exit_on_finish", "rviz"} <= names
    bag = tmp_path / "bag"
    done = ros2.run("launch", "lbcs_ros", "sim.launch.xml", "lockstep:=true", f"bag:={bag}",
                    timeout=240)
    out = done.stdout + done.stderr
    assert done.returncode == 0, out[-4000:]
    assert "finished at t = 68.7 s: reached the target" in out, out[-4000:]
    tf, odom, _ = tf_and_odom(bag)
    assert len(once_per_stamp(odom)) == 688
    assert_tf_equals_odom(tf, odom)


def test_ros2_run_lbcs_demo_records_tf(ros2: Ros2Cli, tmp_path: Path) -> None:
    """`ros2 run lbcs_ros lbcs demo` from the colcon install: its default scenario is found in
    share/lbcs_ros, and its bag holds /tf equal to odom at every step."""
    bag = tmp_path / "demo"
    done = ros2.run("run", "lbcs_ros", "lbcs", "demo", "--record", str(bag), timeout=180)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "reached the target" in done.stdout
    tf, odom, _ = tf_and_odom(bag)
    assert_tf_equals_odom(tf, odom)
