"""The repository builds as a ROS 2 workspace with colcon, and `ros2 run` finds every executable.

colcon (colcon-core + colcon-ros from PyPI, in the venv) builds both packages, rotor_dynamics_msgs
(ament_cmake, msg_defs/) and rotor_dynamics_ros (ament_python), into a temporary directory. The
tests then source the generated install/local_setup.sh, as a ROS user would, and resolve each
executable the way `ros2 run PKG EXE` does: `<get_package_prefix(PKG)>/lib/PKG/EXE`. There is no
ros2 CLI on PyPI, so that lookup is reproduced here.

This is the slowest test of the suite (a real CMake build of the interface package, ~20 s on an idle
machine, over 120 s on a loaded one).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# In the project venv, the venv plays the part of /opt/ros/jazzy (the underlay) and the interface
# package needs the PyPI-wheel fix; in a sourced Jazzy environment the build is the plain one.
IN_VENV = sys.prefix != sys.base_prefix
VENV_BIN = Path(sys.executable).parent
VENV = VENV_BIN.parent
PKG = "rotor_dynamics_ros"
MSGS = "rotor_dynamics_msgs"
# The colcon build (module fixture, charged to the first test) took > 120 s on the loaded 2-core
# machine; its own subprocess timeout (600 s) fires first.
pytestmark = pytest.mark.timeout(720)
# Console scripts (docs/design.md, entry points), and the module that provides each.
EXECUTABLES = {
    "rotor-dynamics": "rotor_dynamics_ros/cli/main.py",
    "rotor_dynamics_node": "rotor_dynamics_ros/cli/node.py",
    "rotor_dynamics_lifecycle_node": "rotor_dynamics_ros/cli/node.py",
    "replay": "rotor_dynamics_ros/recording/replay.py",
    "mtconnect_bridge": "rotor_dynamics_ros/cli/bridges.py",
    "opcua_bridge": "rotor_dynamics_ros/cli/bridges.py",
    "chatter_detector": "rotor_dynamics_ros/cli/chatter.py",
}


def _clean_env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    # A jobserver inherited from `make test` would point the nested make at closed descriptors.
    for name in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "PYTHONPATH", "COLCON_PREFIX_PATH"):
        env.pop(name, None)
    if IN_VENV:
        env.update(AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
                   PATH=f"{VENV_BIN}{os.pathsep}{env.get('PATH', '')}")
    elif not env.get("AMENT_PREFIX_PATH"):
        pytest.skip("not in the project venv and no ROS 2 environment sourced (AMENT_PREFIX_PATH unset)")
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def workspace(tmp_path_factory, ros_domain_id):
    """colcon build of both packages; returns (workspace dir, environment after sourcing local_setup.sh)."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    colcon = str(VENV_BIN / "colcon") if IN_VENV else (shutil.which("colcon") or pytest.skip("no colcon"))
    cmd = [colcon, "--log-base", str(ws / "log"), "build",
           # colcon stops descending at a package directory, so the nested msg package is named.
           "--paths", str(ROOT), str(ROOT / "msg_defs"),
           "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
           "--event-handlers", "console_direct-",
           "--cmake-args", f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF"]
    if IN_VENV:
        cmd.append(f"-DCMAKE_PROJECT_INCLUDE={ROOT / 'cmake' / 'pypi_wheels_fix.cmake'}")
    env = _clean_env(ROS_DOMAIN_ID=str(ros_domain_id))
    proc = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"colcon build failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    for pkg in (MSGS, PKG):
        assert f"Finished <<< {pkg}" in proc.stdout, proc.stdout[-2000:]

    # Source the workspace the way a user does (plain sh: colcon's setup.sh breaks under `set -u`).
    dump = subprocess.run(["sh", "-c", f". '{ws / 'install' / 'local_setup.sh'}' && "
                           f"'{sys.executable}' -c 'import json, os; print(json.dumps(dict(os.environ)))'"],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=120)
    assert dump.returncode == 0, dump.stderr
    return ws, json.loads(dump.stdout.strip().splitlines()[-1])


def _run_python(env: dict[str, str], code: str, cwd: Path | None = None) -> str:
    # cwd away from the source tree: `python -c` puts the cwd first on sys.path.
    proc = subprocess.run([sys.executable, "-c", code], cwd=cwd or env["COLCON_PREFIX_PATH"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def _assert_help_exits_zero(exe: str, path: Path, env: dict[str, str], cwd: Path) -> None:
    """Run `<path> --help` as `ros2 run` would exec it. Any failure fails, a missing module first of
    all: a subpackage left out of the install (rotor_dynamics_ros.cli, say) is what this is for."""
    proc = subprocess.run([str(path), "--help"], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    missing = re.search(r"ModuleNotFoundError: No module named '([\w.]+)'", proc.stderr)
    assert not missing, f"{exe} ({path}) cannot import {missing.group(1)}:\n{proc.stderr[-2000:]}"
    assert proc.returncode == 0, f"{path} --help exited {proc.returncode}:\n{proc.stderr[-2000:]}"
    assert "usage:" in proc.stdout.lower()


def test_every_console_script_is_installed_where_ros2_run_looks(workspace):
    ws, _ = workspace
    lib = ws / "install" / PKG / "lib" / PKG
    for exe in EXECUTABLES:
        path = lib / exe
        assert path.is_file(), f"{path} missing"
        assert os.access(path, os.X_OK), f"{path} is not executable"
    # ... and nothing else is declared: setup.py's console_scripts are exactly these.
    installed = sorted(p.name for p in lib.iterdir())
    assert installed == sorted(EXECUTABLES)


def test_ament_index_finds_both_packages(workspace):
    ws, env = workspace
    found = json.loads(_run_python(env, (
        "import json\n"
        "from ament_index_python.packages import get_package_prefix, get_package_share_directory\n"
        f"print(json.dumps({{p: [get_package_prefix(p), get_package_share_directory(p)] for p in ('{PKG}', '{MSGS}')}}))"
    )))
    for pkg in (PKG, MSGS):
        prefix, share = map(Path, found[pkg])
        assert prefix == ws / "install" / pkg
        assert (share / "package.xml").is_file()
    assert (Path(found[PKG][1]) / "config" / "ozsahin2014.yaml").is_file()


def test_workspace_python_packages_come_from_the_install(workspace):
    # The sourced workspace must shadow the venv's own copies, so the tests below test the build.
    ws, env = workspace
    files = json.loads(_run_python(env, (
        "import json, rotor_dynamics_ros, rotor_dynamics_msgs.msg as m\n"
        "m.ToolTipFrf(); m.CuttingRecommendation()\n"  # the C typesupport loads
        "print(json.dumps([rotor_dynamics_ros.__file__, m.__file__]))"
    )))
    for f in files:
        assert Path(f).is_relative_to(ws / "install"), f


def test_installed_package_finds_its_default_model(workspace):
    # config/*.yaml ships as data_files; the installed core must find it outside the source tree.
    ws, env = workspace
    path = Path(_run_python(env, "from rotor_dynamics_ros.model import DEFAULT_MODEL_PATH as p; print(p)"))
    assert path.resolve() == (ws / "install" / PKG / "share" / PKG / "config" / "ozsahin2014.yaml").resolve()
    assert path.is_file()


@pytest.mark.parametrize("exe", sorted(EXECUTABLES))
def test_ros2_run_help_exits_zero(workspace, exe):
    assert (ROOT / EXECUTABLES[exe]).is_file(), f"{exe}: its module {EXECUTABLES[exe]} is missing"
    _, env = workspace
    # What `ros2 run rotor_dynamics_ros <exe>` executes:
    path = _run_python(env, f"from ament_index_python.packages import get_package_prefix as g; "
                            f"print(g('{PKG}') + '/lib/{PKG}/{exe}')")
    _assert_help_exits_zero(exe, Path(path), env, cwd=Path(env["COLCON_PREFIX_PATH"]))


@pytest.mark.skipif(not IN_VENV, reason="only for the project venv made by `make setup`")
@pytest.mark.parametrize("exe", sorted(EXECUTABLES))
def test_ros2_run_lookup_in_the_venv(exe, ros_domain_id):
    # `make setup` registers the editable install in the venv's own ament index (and `make test` runs
    # `make setup` first, so a missing entry or link is the Makefile's regression, not a stale venv).
    index = VENV / "share" / "ament_index" / "resource_index" / "packages" / PKG
    assert index.exists(), f"{index} missing: `make setup` did not register {PKG} in the venv's ament index"
    assert (ROOT / EXECUTABLES[exe]).is_file(), f"{exe}: its module {EXECUTABLES[exe]} is missing"
    env = _clean_env(ROS_DOMAIN_ID=str(ros_domain_id))
    prefix = _run_python(env, f"from ament_index_python.packages import get_package_prefix as g; print(g('{PKG}'))",
                         cwd=VENV)
    assert Path(prefix) == VENV
    link = Path(prefix) / "lib" / PKG / exe
    assert link.exists(), f"{link} missing: `make setup` links every console script there (the colcon test checks the install)"
    _assert_help_exits_zero(exe, link, env, cwd=VENV)


def _pins(path: Path) -> dict:
    from packaging.utils import canonicalize_name

    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, version = line.partition("==")
            out[canonicalize_name(name.split("[")[0])] = version
    return out


@pytest.mark.skipif(not IN_VENV, reason="reads the installed distributions' metadata of the project venv")
def test_constraints_pin_every_transitive_dependency():
    # `pip install -r requirements.txt -c constraints.txt` resolves to the lock only if every package the
    # pinned ones require (markers for this interpreter) is pinned too, at a version they accept.
    from importlib import metadata

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    lock, direct = _pins(ROOT / "constraints.txt"), _pins(ROOT / "requirements.txt")
    problems = [f"requirements.txt {n}=={v}, constraints.txt {lock.get(n)}" for n, v in direct.items() if lock.get(n) != v]
    for name, version in lock.items():
        try:
            dist = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            problems.append(f"{name}=={version} is pinned but not installed")
            continue
        if dist.version != version:
            problems.append(f"{name}: installed {dist.version}, pinned {version}")
            continue
        for text in dist.requires or ():
            req = Requirement(text)
            if req.marker is not None and not req.marker.evaluate({"extra": ""}):
                continue
            pinned = lock.get(canonicalize_name(req.name))
            if pinned is None or not req.specifier.contains(pinned, prereleases=True):
                problems.append(f"{name} requires {req}; constraints.txt pins {pinned}")
    assert problems == []
