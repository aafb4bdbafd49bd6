# SPDX-License-Identifier: Apache-2.0
"""ament_python build of lbcs_ros; also a plain setuptools package for `pip install -e .`."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "lbcs_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench", "bench.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py") + glob("launch/*.launch.xml")),
        (f"share/{PACKAGE}/rviz", glob("rviz/*.rviz")),
        (f"share/{PACKAGE}/foxglove", glob("foxglove/*.json")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
    ],
    install_requires=["setuptools", "numpy", "numba", "pyyaml", "matplotlib", "pillow", "scipy",
                      "mcap", "mcap-ros2-support"],
    # colcon test runs pytest (test/, lint included) for a package with this test extra.
    extras_require={"test": ["pytest"]},
    # numba caches the compiled kernels beside the sources: they must be files, not a zip.
    zip_safe=False,
    maintainer="lbcs_ros maintainers",
    maintainer_email="maintainers@lbcs-ros.org",
    description="Lyapunov-based switched landmark navigation for ROS 2",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "lbcs = lbcs_ros.cli.main:main",
            "simulator = lbcs_ros.ros.nodes.simulator:main",
            "landmark_detector = lbcs_ros.ros.nodes.landmark_detector:main",
            "controller = lbcs_ros.ros.nodes.controller:main",
            "recorder = lbcs_ros.ros.nodes.recorder:main",
            "player = lbcs_ros.ros.nodes.player:main",
        ],
    },
)
