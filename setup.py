"""ament_python packaging: works with colcon, `pip install .` and `pip install -e .`."""

import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "blade_rig_sim"
#: The one place the version is written: package.xml (ROS needs it there).
VERSION = re.search(r"<version>([^<]+)</version>", Path("package.xml").read_text()).group(1)

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    package_data={f"{PACKAGE}.live": ["dashboard/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")
         + glob("config/*.json")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    # what `pip install .` needs to run blade-rig; make pins them (requirements.txt)
    install_requires=[
        "ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces", "numpy", "scipy", "numba",
        "PyYAML", "matplotlib", "rosbags", "mcap", "zstandard", "lz4", "tqdm", "dask",
        "distributed", "websockets", "control", "fmpy", "pythonfmu", "pythonfmu3",
        "defusedxml",
    ],
    zip_safe=False,
    maintainer="blade_rig_sim developers",
    maintainer_email="dev@blade-rig-sim.local",
    description="Tang & Dowell helicopter blade section as a ROS 2 wind-tunnel rig",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "blade-rig = blade_rig_sim.tools.cli:main",
            "rig_node = blade_rig_sim.ros.node:main",
            "pitch_controller = blade_rig_sim.ros.controller:main",
            "flutter_suppressor = blade_rig_sim.ros.suppressor:main",
            "fmu_controller = blade_rig_sim.ros.fmu_controller:main",
        ],
        "pytest11": ["blade_rig = blade_rig_sim.testing.plugin"],
    },
)
