# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures: every ROS test runs on loopback in a domain of its own."""

from __future__ import annotations

import contextlib
import functools
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"
PACKAGE = "lbcs_ros"
# The official ros2cli/launch sources that CI copies beside the clone (scripts/ros2_tools.sh).
ROS2_TOOLS = Path(os.environ.get("LBCS_ROS2_TOOLS", ROOT.parent / "shared" / "ros2-tools"))

TESTS = Path(__file__).resolve().parent
# The helpers that tests of several folders import (`from fuzzing import run_fuzz`).
sys.path.insert(0, str(TESTS / "support"))

# `ros_free` is decided by folder: a test needs no ROS (no rclpy, no messages, no node
# process) exactly when it lives in one of these layers' folders. Both venvs install the same
# requirements/base.txt, so .ci/run runs these once, on Jazzy, and runs the rest (test/ros,
# test/acceptance, and any file at the top of test/) on Kilted too (`-m "not ros_free"`).
# A test of a ROS-free layer that needs a message class or a node goes to test/ros.
ROS_FREE_FOLDERS = frozenset({"core", "io", "scenario", "maps", "perception", "planning",
                              "runtime", "bag", "viz", "sweep", "cli", "repo"})


def ros_free_path(path: Path) -> bool:
    """Whether `path` (a file or folder under test/) is in a ROS-free folder."""
    try:
        parts = path.resolve().relative_to(TESTS).parts
    except ValueError:
        return False
    return bool(parts) and parts[0] in ROS_FREE_FOLDERS and (len(parts) > 1 or path.is_dir())


def pytest_configure(config: pytest.Config) -> None:
    # The tests Ctrl-C their children as a terminal would. A suite started in the background
    # of a non-interactive shell (`.ci/run ... &`, as scripts do) inherits SIGINT ignored,
    # and every child with it: `lbcs simulate` then ran to the end and exited 0. A terminal's
    # foreground process never has it ignored, so neither do the tests' children.
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    config.addinivalue_line("markers", "ros_free: needs no ROS (CI runs it on one distro only); "
                            "set by folder (test/conftest.py: ROS_FREE_FOLDERS), never by hand")
    config.addinivalue_line("markers", "one_distro: a ROS test of our own logic end to end, whose "
                            "distro-dependent parts other tests cover on both distros; CI runs "
                            "it on Jazzy only")


# Under `-m "not ros_free"` the ROS-free folders are not even walked: every test in them would
# be deselected, and importing the sweep, plot and fuzz modules (dask, matplotlib, hypothesis
# strategies) is a good part of Kilted's collection.
def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    terms = [t.strip() for t in config.getoption("markexpr", "").split(" and ")]
    if "not ros_free" in terms and ros_free_path(collection_path):
        return True
    return None


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects by the marks
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if ros_free_path(item.path):
            if "ros_env" in getattr(item, "fixturenames", ()):
                raise pytest.UsageError(f"{item.nodeid}: in a ROS-free folder but starts ROS "
                                        "(ros_env): move it to test/ros")
            item.add_marker(pytest.mark.ros_free)
        elif item.get_closest_marker("ros_free"):
            folders = ", ".join(f"test/{f}" for f in sorted(ROS_FREE_FOLDERS))
            raise pytest.UsageError(f"{item.nodeid}: marked ros_free outside the ROS-free "
                                    f"folders (ros_free is decided by folder: {folders})")


# A run's base domain comes from the environment (scripts/ros_env.sh picks a free one, or the
# caller chose it); each test that asks for `ros_env` gets the next domain from there that no
# participant on this machine uses (another pipeline, another developer's suite: their bound
# ports in /proc/net/udp), so neither a straggler of the last test nor a stranger hears it.
# An explicit ROS_DOMAIN_ID is where the search starts, not a promise: busy ones are skipped.
_BASE = int(os.environ.get("ROS_DOMAIN_ID", str(1 + os.getpid() % 50)))
_NEXT = [_BASE]


# Domains where a participant without a claim was seen (another pipeline, not a test of
# ours), with when it was last seen. A pipeline run again and again on one domain leaves it
# free for a moment between two runs, and a test that took it then would hear the next run
# (seen: another cmd_vel reader matched a lockstep controller, which answered once more).
# Such a domain is left alone for STRANGER_MEMORY s after it was last seen busy.
_STRANGERS: dict[int, float] = {}
STRANGER_MEMORY = 300.0


def _strangers() -> set[int]:
    """The domains a stranger held within STRANGER_MEMORY s (this sighting included)."""
    from lbcs_ros.ros import dds

    ports = {s.port for s in dds.udp_sockets()}  # read once: the domains come from these
    now = time.monotonic()
    for domain in dds.domains_in_use(ports):
        if dds.claim_port(domain) not in ports:
            _STRANGERS[domain] = now
    return {d for d, seen in _STRANGERS.items() if now - seen < STRANGER_MEMORY}


def _next_domain_id() -> tuple[int, socket.socket]:
    """A free domain (wrapping in 1..100) and its claim, held while the test runs."""
    from lbcs_ros.ros import dds

    skip = _strangers()
    if len(skip) > (dds.LAST_DOMAIN - dds.FIRST_DOMAIN) // 2:
        skip = set()  # a crowded machine: any free domain, as before
    while True:
        domain = dds.pick_domain(_NEXT[0], skip)
        _NEXT[0] = domain + 1
        held = dds.claim(domain)
        if held is not None:
            return domain, held
        skip.add(domain)  # another picker claimed it between the look and the bind


@pytest.fixture
def ros_env(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, str]]:
    """An environment for rclpy processes: loopback-only DDS and a free ROS_DOMAIN_ID.

    The same variables are set in this process (for in-process rclpy) and returned as a
    dict for subprocesses: those of `lbcs_ros.ros.dds.localhost_env` (the Fast DDS
    profile config/fastdds_localhost.xml), as scripts/ros_env.sh sets them.
    """
    from lbcs_ros.ros import dds

    domain, held = _next_domain_id()
    wanted = dds.localhost_env()
    for name in (*dds.FOREIGN_DISCOVERY, *dds.PROFILE_VARIABLES,
                 "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        if name in wanted:
            monkeypatch.setenv(name, wanted[name])
        else:
            monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    try:
        yield dict(os.environ)
    finally:
        held.close()


class RosHarness:
    """An in-process rclpy node for a test, plus the node processes it started."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from lbcs_ros.ros import processes

        self.env = env
        self.log_dir = log_dir
        self._processes = processes
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("lbcs_test", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.started: list[Any] = []

    def start(self, executable: str, params: dict[str, Any], name: str | None = None,
              remaps: dict[str, str] | None = None, params_file: Path | None = None) -> Any:
        proc = self._processes.start_node(executable, params, self.log_dir, self.env,
                                          remaps=remaps, name=name, params_file=params_file)
        self.started.append(proc)
        return proc

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.text()[-3000:]}" for p in self.started)

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 60.0,
                   what: str = "condition", resend: Callable[[], None] | None = None,
                   every: float = 1.0) -> None:
        """Spin until predicate() holds; the timeout is a liveness bound, not a measurement.

        `resend` (called every `every` s while waiting) sends the question again: a node's
        publisher can match this node's subscription later than the subscription matches it,
        and an answer sent in between is lost.
        """
        start = time.monotonic()
        deadline, again = start + timeout, start + every
        while not predicate():
            now = time.monotonic()
            if now > deadline:
                raise AssertionError(f"timed out waiting for {what}\n{self.logs()}")
            if resend is not None and now > again:
                resend()
                again = now + every
            self.executor.spin_once(timeout_sec=0.02)

    def call(self, client: Any, request: Any, what: str, attempts: int = 6,
             wait: float = 5.0) -> Any:
        """A service call that is sent again when no answer comes.

        service_is_ready() can hold before the server's response writer has matched this
        client (seen on Kilted: "failed to send response (timeout)"), so a first request
        may go unanswered; a later one is answered once discovery has caught up.
        """
        self.spin_until(client.service_is_ready, what=f"the {what} service")
        for _ in range(attempts):
            future = client.call_async(request)
            deadline = time.monotonic() + wait
            while not future.done() and time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=0.02)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
        raise AssertionError(f"no answer from the {what} service\n{self.logs()}")

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> dict[str, int]:
        codes = self._processes.stop(self.started)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        return codes


@pytest.fixture
def ros(ros_env: dict[str, str], tmp_path: Path) -> Iterator[RosHarness]:
    """rclpy in this process (its own context) and node processes, all in one fresh domain."""
    pytest.importorskip("rclpy")
    harness = RosHarness(ros_env, tmp_path)
    try:
        yield harness
    finally:
        harness.close()


# --- the real ros2 command-line tools -------------------------------------------------------

_TOOLS_PROBE = "import launch_ros, ros2cli, tf2_msgs.msg"


def _tools_work(env: dict[str, str]) -> bool:
    if shutil.which("ros2", path=env.get("PATH")) is None:
        return False
    probe = subprocess.run([sys.executable, "-c", _TOOLS_PROBE], env=env, capture_output=True)
    return probe.returncode == 0


@functools.cache
def ros2_tools_env() -> dict[str, str] | str:
    """The environment in which `ros2`, launch_ros and tf2_msgs work, or why there is none.

    That is this process's (a ROS 2 install sourced, or scripts/ros_env.sh with the tools in
    the venv), else the venv's ros2-tools/activate sourced on top of it.
    """
    env = dict(os.environ)
    if _tools_work(env):
        return env
    activate = Path(sys.prefix) / "ros2-tools" / "activate"
    if activate.is_file():
        dump = subprocess.run(["bash", "-c", f'source "{activate}" && env -0'], env=env,
                              capture_output=True, check=True).stdout
        env = dict(item.split("=", 1) for item in dump.decode().split("\0") if "=" in item)
        if _tools_work(env):
            return env
    if (ROS2_TOOLS / "install.sh").is_file():
        return (f"FAIL: {ROS2_TOOLS} is there but its tools are not in {sys.prefix}: run "
                f"scripts/ros2_tools.sh {sys.prefix}, then source scripts/ros_env.sh")
    return ("no ros2 CLI, launch_ros and tf2_msgs (neither a ROS 2 install sourced nor "
            "../shared/ros2-tools beside the clone; see scripts/ros2_tools.sh)")


def require_ros2_tools() -> dict[str, str]:
    """The tools' environment; skips (no ROS 2 and no ../shared) or fails (not installed)."""
    env = ros2_tools_env()
    if isinstance(env, str):
        if env.startswith("FAIL: "):
            pytest.fail(env[6:])
        pytest.skip(env)
    return env


def _ignore_in_copy(directory: str, names: list[str]) -> set[str]:
    ignored = set(shutil.ignore_patterns("__pycache__", ".pytest_cache", ".ruff_cache",
                                         ".hypothesis")(directory, names))
    if Path(directory).resolve() == ROOT:  # local state, not package sources
        ignored |= {n for n in names if n in {"build", "install", "log", ".git", "out", "bags"}
                    or n.startswith(".venv")}
    return ignored


def colcon() -> str | None:
    here = Path(sys.prefix) / "bin" / "colcon"  # the venv's, even when it is not activated
    return str(here) if here.exists() else shutil.which("colcon")


@pytest.fixture(scope="session")
def colcon_ws(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """This checkout built with `colcon build` in a workspace of its own (once per run)."""
    exe = colcon()
    if exe is None:
        pytest.skip("colcon is not installed (pip install -r requirements/base.txt)")
    ws = tmp_path_factory.mktemp("colcon_ws")
    shutil.copytree(ROOT, ws / "src" / PACKAGE, ignore=_ignore_in_copy)
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix, COLCON_HOME=str(ws / ".colcon"))
    listed = subprocess.run([exe, "list"], cwd=ws, env=env, capture_output=True, text=True,
                            check=True)
    (ws / "colcon_list.txt").write_text(listed.stdout)
    built = subprocess.run([exe, "build", "--event-handlers", "console_cohesion+"], cwd=ws,
                           env=env, capture_output=True, text=True, timeout=600)
    assert built.returncode == 0, f"colcon build failed:\n{built.stdout}\n{built.stderr}"
    return ws


def workspace_env(base: dict[str, str], ws: Path) -> dict[str, str]:
    """`base` with the colcon-installed package in front (what install/setup.bash does)."""
    install = ws / "install" / PACKAGE
    site = next((install / "lib").glob("python3*/site-packages"))
    env = dict(base)
    for name, value in (("AMENT_PREFIX_PATH", install), ("PYTHONPATH", site)):
        env[name] = os.pathsep.join([str(value), *filter(None, [env.get(name)])])
    return env


class Ros2Cli:
    """The real `ros2` command in a fresh domain, with the colcon-built package found.

    `start` puts each command in a process group of its own: `ros2 run` and `ros2 launch`
    hand Ctrl-C to their children only through the group, so `stop` signals the group.
    """

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        self.env = env
        self.log_dir = log_dir
        self.started: list[tuple[subprocess.Popen[bytes], Path]] = []

    def run(self, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["ros2", *args], env=self.env, capture_output=True, text=True,
                              timeout=timeout, stdin=subprocess.DEVNULL)

    def start(self, *args: str, name: str) -> subprocess.Popen[bytes]:
        log = self.log_dir / f"{name}.log"
        with log.open("wb") as out:
            proc = subprocess.Popen(["ros2", *args], env=self.env, stdout=out,
                                    stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    start_new_session=True)
        self.started.append((proc, log))
        return proc

    def log(self, proc: subprocess.Popen[bytes]) -> str:
        path = next(p for q, p in self.started if q is proc)
        return path.read_text(errors="replace")

    def logs(self) -> str:
        return "\n".join(f"--- {p.args}\n{log.read_text(errors='replace')[-3000:]}"
                         for p, log in self.started)

    def wait_for(self, proc: subprocess.Popen[bytes], text: str, timeout: float = 120.0) -> None:
        """Until `text` is in the process's output; a liveness bound, not a measurement."""
        deadline = time.monotonic() + timeout
        while text not in self.log(proc):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"no {text!r} from {proc.args}\n{self.logs()}")
            time.sleep(0.1)

    def stop(self, proc: subprocess.Popen[bytes], grace: float = 20.0) -> int:
        """SIGINT to the process group (a terminal's Ctrl-C), then SIGKILL if it hangs."""
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGINT)
        try:
            return proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise AssertionError(f"{proc.args} ignored SIGINT\n{self.logs()}") from None

    def close(self) -> None:
        for proc, _ in self.started:
            if proc.poll() is None:
                with contextlib.suppress(AssertionError):
                    self.stop(proc, grace=5.0)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)  # stragglers of the group


@pytest.fixture(scope="session")
def ros2_tools() -> dict[str, str]:
    """The one place that decides whether the ros2 CLI tests run, skip or fail."""
    return require_ros2_tools()


@pytest.fixture
def ros2(ros2_tools: dict[str, str], ros_env: dict[str, str], colcon_ws: Path,
         tmp_path: Path) -> Iterator[Ros2Cli]:
    """The real ros2 CLI; skips with the reason where neither ROS 2 nor ../shared is here."""
    tools = ros2_tools
    from lbcs_ros.ros import dds

    domain = {k: ros_env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                                      "PYTHONUNBUFFERED", *dds.PROFILE_VARIABLES)
              if k in ros_env}
    cli = Ros2Cli(workspace_env(dict(tools, **domain), colcon_ws), tmp_path)
    try:
        yield cli
    finally:
        cli.close()
