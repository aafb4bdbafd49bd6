# SPDX-License-Identifier: Apache-2.0
"""Packaging: the repo builds as an ament_python package with colcon, package.xml is valid,
and the pip install exposes the console scripts (in the venv's bin/ as well)."""

from __future__ import annotations

import importlib.metadata
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE = "lbcs_ros"
EXECUTABLES = ["lbcs", "simulator", "landmark_detector", "controller"]
EXEC_DEPENDS = {
    "rclpy",
    "geometry_msgs",
    "nav_msgs",
    "visualization_msgs",
    "std_msgs",
    "rosgraph_msgs",
    "python3-numpy",
    "python3-numba",
    "python3-yaml",
    "tf2_msgs",
    "launch_ros",
    "launch_xml",
}
def test_colcon_sees_an_ament_python_package(colcon_ws: Path) -> None:
    rows = [line.split("\t") for line in (colcon_ws / "colcon_list.txt").read_text().splitlines()]
    assert rows == [[PACKAGE, f"src/{PACKAGE}", "(ros.ament_python)"]], rows


def test_colcon_build_installs_executables_and_index(colcon_ws: Path) -> None:
    install = colcon_ws / "install" / PACKAGE
    for name in EXECUTABLES:
        exe = install / "lib" / PACKAGE / name
        assert exe.is_file(), f"{exe} missing"
        assert os.access(exe, os.X_OK), f"{exe} is not executable"
    assert (install / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file()
    assert (install / "share" / PACKAGE / "package.xml").is_file()
    for shipped in ("launch/sim.launch.py", "rviz/lbcs_ros.rviz",
                    "foxglove/lbcs_ros.foxglove.json", "config/lbcs_ros.yaml",
                    "config/fastdds_localhost.xml"):
        assert (install / "share" / PACKAGE / shipped).is_file(), f"{shipped} not installed"


def test_package_xml() -> None:
    catkin_package = pytest.importorskip("catkin_pkg.package")
    pkg = catkin_package.parse_package(str(REPO / "package.xml"))
    pkg.validate()  # raises InvalidPackage, e.g. for a malformed maintainer email
    assert pkg.name == PACKAGE
    assert pkg.package_format == 3
    assert pkg.get_build_type() == "ament_python"
    assert pkg.maintainers
    for person in pkg.maintainers:
        # colcon silently treats a package with an invalid email as plain Python.
        assert person.email and re.fullmatch(r"[^@\s]+@[^@\s]+\.[A-Za-z]{2,}", person.email)
        person.validate()
    missing = EXEC_DEPENDS - {dep.name for dep in pkg.exec_depends}
    assert not missing, f"exec_depend missing from package.xml: {sorted(missing)}"
    assert (REPO / "resource" / PACKAGE).is_file()
    assert {url.type for url in pkg.urls} == {"website", "repository", "bugtracker"}
    assert all(url.url.startswith("https://") for url in pkg.urls)
    (licence,) = pkg.licenses
    assert licence == "Apache-2.0" and licence.file == "LICENSE"


def test_licence_file_and_changelog() -> None:
    text = (REPO / "LICENSE").read_text()
    assert text.split()[:4] == ["Apache", "License", "Version", "2.0,"]
    assert "TERMS AND CONDITIONS FOR USE, REPRODUCTION, AND DISTRIBUTION" in text
    assert 'license="Apache-2.0"' in (REPO / "setup.py").read_text()
    catkin_changelog = pytest.importorskip("catkin_pkg.changelog")
    changelog = catkin_changelog.get_changelog_from_path(str(REPO / "CHANGELOG.rst"))
    versions = [version for version, _, _ in changelog.foreach_version()]
    catkin_package = pytest.importorskip("catkin_pkg.package")
    assert catkin_package.parse_package(str(REPO / "package.xml")).version in versions


def _installed_dist() -> importlib.metadata.Distribution:
    try:
        return importlib.metadata.distribution(PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        pytest.skip(f"{PACKAGE} is not pip-installed here (scripts/setup_env.sh does it)")


def test_console_scripts_entry_points() -> None:
    dist = _installed_dist()
    scripts = {ep.name: ep for ep in dist.entry_points if ep.group == "console_scripts"}
    everywhere = {ep.name: ep for ep in importlib.metadata.entry_points(group="console_scripts")}
    for name in EXECUTABLES:
        assert name in scripts, f"console script {name!r} not declared"
        assert scripts[name].module.startswith(f"{PACKAGE}."), scripts[name]
        assert everywhere[name].value == scripts[name].value, "shadowed by another package"


def test_console_scripts_land_in_venv_bin() -> None:
    # setup.cfg sends scripts to lib/lbcs_ros for colcon (`setup.py install`); pip ignores
    # that and writes them to <venv>/bin, so `lbcs` works without ROS sourced.
    _installed_dist()
    if sys.prefix == sys.base_prefix:
        pytest.skip("not running in a virtualenv")
    for name in EXECUTABLES:
        assert os.access(Path(sys.prefix) / "bin" / name, os.X_OK), f"{name} not in venv bin/"


def test_colcon_test_runs_the_lint_tests(colcon_ws: Path) -> None:
    """`colcon test` finds pytest through setup.py's test extra and runs test/repo/test_lint.py
    (ruff and the SPDX lines)."""
    from conftest import colcon

    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix, COLCON_HOME=str(colcon_ws / ".colcon"))
    tested = subprocess.run(
        [colcon(), "test", "--packages-select", PACKAGE, "--event-handlers", "console_cohesion+",
         "--pytest-args", "test/repo/test_lint.py"],
        cwd=colcon_ws, env=env, capture_output=True, text=True, timeout=300)
    assert tested.returncode == 0, tested.stdout + tested.stderr
    results = subprocess.run([colcon(), "test-result", "--all"], cwd=colcon_ws, env=env,
                             capture_output=True, text=True)
    assert re.search(r"Summary: [1-9]\d* tests?, 0 errors, 0 failures, 0 skipped",
                     results.stdout), results.stdout


@pytest.mark.parametrize("store", ["ROS2_JAZZY", "ROS2_KILTED"])
def test_vendored_tf2_msgs_is_the_official_definition(store: str) -> None:
    """vendor/tf2_msgs (built by scripts/build_tf2_msgs.sh) defines TFMessage as the distro
    does: rosbags refuses a type of the same name with another definition."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    typestore = get_typestore(getattr(Stores, store))
    text = (REPO / "vendor" / "tf2_msgs" / "msg" / "TFMessage.msg").read_text()
    typestore.register(get_types_from_msg(text, "tf2_msgs/msg/TFMessage"))
    assert typestore.hash_rihs01("tf2_msgs/msg/TFMessage") == (
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087")
    vendored = catkin_package_of(REPO / "vendor" / "tf2_msgs" / "package.xml")
    assert vendored.name == "tf2_msgs" and vendored.licenses == ["BSD"]
    assert (REPO / "vendor" / "tf2_msgs" / "LICENSE").read_text().startswith(
        "BSD 3-Clause License")


def catkin_package_of(path: Path):
    catkin_package = pytest.importorskip("catkin_pkg.package")
    return catkin_package.parse_package(str(path))
