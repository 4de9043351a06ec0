"""ament_python packaging: works with colcon, `pip install .` and `pip install -e .`."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "blade_rig_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="blade_rig_sim developers",
    maintainer_email="dev@blade-rig-sim.local",
    description="Tang & Dowell helicopter blade section as a ROS 2 wind-tunnel rig",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "blade-rig = blade_rig_sim.cli:main",
            "rig_node = blade_rig_sim.node:main",
            "pitch_controller = blade_rig_sim.controller:main",
        ],
    },
)
