"""The core is ROS-free: importing any core module must not import rclpy or rotor_dynamics_msgs.

Each module is imported in a fresh interpreter, so one module's imports cannot hide another's.
The list of core modules is the one in docs/design.md ("Layers and imports"); modules that do not
exist yet are skipped.
"""
from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIR = ROOT / "rotor_dynamics_ros"

DESIGN = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")


def _layer(title: str) -> tuple[str, ...]:
    """Module names listed in design.md's "Layers and imports" bullet that starts with **title**."""
    start = DESIGN.index(f"- **{title}**")
    end = DESIGN.find("\n- ", start + 1)
    return tuple(re.findall(r"`(\w+)\.py`", DESIGN[start:end]))


CORE_MODULES = _layer("Core")
ADAPTER_MODULES = _layer("Adapters")
ENTRY_MODULES = _layer("Entry points")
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


def _package_imports(path: Path) -> set[str]:
    """Names of the package's own modules that `path` imports (relative or absolute, at any depth)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1 and node.module:
                found.add(node.module.split(".")[0])
            elif node.level == 1:
                found.update(alias.name for alias in node.names)
            elif node.module and node.module.startswith("rotor_dynamics_ros."):
                found.add(node.module.split(".")[1])
            elif node.module == "rotor_dynamics_ros":
                found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("rotor_dynamics_ros."):
                    found.add(alias.name.split(".")[1])
    return found - {"__init__"}


def test_every_module_is_in_exactly_one_layer():
    assert CORE_MODULES and ADAPTER_MODULES and ENTRY_MODULES
    listed = CORE_MODULES + ADAPTER_MODULES + ENTRY_MODULES
    assert len(listed) == len(set(listed)), "a module is listed in two layers of docs/design.md"
    present = {p.stem for p in PACKAGE_DIR.glob("*.py")} - {"__init__"}
    assert present - set(listed) == set(), "modules missing from docs/design.md's layers"
    assert set(listed) - present == set(), "docs/design.md lists modules that do not exist"


@pytest.mark.parametrize("name", CORE_MODULES)
def test_core_imports_only_core(name):
    imported = _package_imports(PACKAGE_DIR / f"{name}.py")
    assert imported <= set(CORE_MODULES), f"core module {name} imports {sorted(imported - set(CORE_MODULES))}"


@pytest.mark.parametrize("name", ADAPTER_MODULES)
def test_adapters_import_no_entry_point(name):
    imported = _package_imports(PACKAGE_DIR / f"{name}.py")
    assert not imported & set(ENTRY_MODULES), f"adapter {name} imports entry points {sorted(imported & set(ENTRY_MODULES))}"


def test_import_scanner_sees_both_import_forms(tmp_path):
    # Positive control for the static check.
    probe = tmp_path / "probe.py"
    probe.write_text("from .assembly import X\nfrom . import node\nimport rotor_dynamics_ros.demo\n"
                     "from rotor_dynamics_ros.replay import main\n")
    assert _package_imports(probe) == {"assembly", "node", "demo", "replay"}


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
