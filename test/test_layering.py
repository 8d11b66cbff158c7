"""The core is ROS-free: importing any core module must not import rclpy or rotor_dynamics_msgs.

Each module is imported in a fresh interpreter, so one module's imports cannot hide another's.
The list of core modules is the one in docs/design.md ("Layers and imports"); modules that do not
exist yet are skipped.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIR = ROOT / "rotor_dynamics_ros"

# docs/design.md: "Core (ROS-free ...)" plus pipeline.py ("Node pipeline (pipeline.py, core)").
CORE_MODULES = ("model", "timoshenko", "coupling", "bearings", "assembly", "fem", "modes", "stability",
                "frf_io", "pipeline")
FORBIDDEN = ("rclpy", "rotor_dynamics_msgs")

_PROBE = r"""
import importlib, json, sys
try:
    importlib.import_module(sys.argv[1])
except ModuleNotFoundError as exc:
    if not (exc.name or "").startswith("rotor_dynamics_ros."):
        raise
    print(json.dumps({"missing": exc.name}))
    sys.exit(0)
print(json.dumps({"loaded": sorted(m for m in sys.modules if m.split('.')[0] in sys.argv[2:])}))
"""


def _ros_modules_loaded_by(module: str) -> list[str]:
    """Names of rclpy/rotor_dynamics_msgs (sub)modules in sys.modules after importing `module` alone.

    Skips the test when `module` imports a sibling module of the package that is not written yet.
    """
    proc = subprocess.run([sys.executable, "-c", _PROBE, module, *FORBIDDEN], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"importing {module} failed:\n{proc.stderr}"
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    if "missing" in result:
        missing_file = PACKAGE_DIR / (result["missing"].split(".", 1)[1].replace(".", "/") + ".py")
        assert not missing_file.exists(), f"importing {module}: {result['missing']} exists but was not found"
        pytest.skip(f"{module} needs {result['missing']}, which does not exist yet")
    return result["loaded"]


def test_core_list_matches_design_doc():
    text = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    core_line = next(line for line in text.splitlines() if line.lstrip("- ").startswith("**Core**"))
    # The Core bullet may wrap; take it up to the next bullet.
    start = text.index(core_line)
    end = text.find("\n- ", start + 1)
    listed = set(re.findall(r"`(\w+)\.py`", text[start:end]))
    assert listed, "no core modules found in docs/design.md"
    assert listed <= set(CORE_MODULES), f"design.md lists core modules this test misses: {listed - set(CORE_MODULES)}"
    assert "pipeline.py, core" in text


def test_probe_detects_rclpy():
    # Positive control: the probe must see rclpy when a module does import it.
    assert "rclpy" in _ros_modules_loaded_by("rclpy")


def test_package_init_is_ros_free():
    assert _ros_modules_loaded_by("rotor_dynamics_ros") == []


@pytest.mark.parametrize("name", CORE_MODULES)
def test_core_module_does_not_import_ros(name):
    if not (PACKAGE_DIR / f"{name}.py").exists():
        pytest.skip(f"rotor_dynamics_ros/{name}.py does not exist yet")
    loaded = _ros_modules_loaded_by(f"rotor_dynamics_ros.{name}")
    assert loaded == [], f"rotor_dynamics_ros.{name} (core) imports {loaded}; only adapters may"
