"""ament_python package rotor_dynamics_ros (see package.xml for the ROS dependencies)."""
import glob
import re
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "rotor_dynamics_ros"
HERE = Path(__file__).resolve().parent


def _version() -> str:
    # One source of truth: rotor_dynamics_ros/__init__.py (importing it here would need numpy).
    text = (HERE / PACKAGE / "__init__.py").read_text(encoding="utf-8")
    return re.search(r'^__version__\s*=\s*"([^"]+)"', text, re.M).group(1)


setup(
    name=PACKAGE,
    version=_version(),
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        # ament index marker: `ros2 run` and get_package_prefix() find the package through it.
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", sorted(glob.glob("config/*.yaml") + glob.glob("config/*.xml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rotor_dynamics_ros maintainers",
    maintainer_email="rotor-dynamics@example.com",
    description="Tool-tip FRFs of a spinning spindle-holder-tool assembly and chatter-free milling depths.",
    license="Apache-2.0",
    python_requires=">=3.11",
    tests_require=["pytest", "hypothesis"],
    entry_points={
        "console_scripts": [
            "rotor-dynamics = rotor_dynamics_ros.cli.main:main",
            "rotor_dynamics_node = rotor_dynamics_ros.cli.node:main",
            "rotor_dynamics_lifecycle_node = rotor_dynamics_ros.cli.node:main_lifecycle",
            "replay = rotor_dynamics_ros.recording.replay:main",
            "mtconnect_bridge = rotor_dynamics_ros.cli.bridges:main_mtconnect",
            "opcua_bridge = rotor_dynamics_ros.cli.bridges:main_opcua",
            "chatter_detector = rotor_dynamics_ros.cli.chatter:main",
        ],
    },
)
