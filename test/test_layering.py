"""The house rules of docs/design.md ("Layers and imports"), checked on the source tree.

- Every subpackage (and each top-level module beside __init__.py) is in exactly one layer.
- The core is ROS-free: importing any core module (each in a fresh interpreter, so one module's imports
  cannot hide another's) loads neither rclpy nor rotor_dynamics_msgs. So are the protocol modules of
  the bridges/ adapter (every module there but ros_bridge.py).
- Imports go one way: core ← adapters ← entry points; inside the core and inside the adapters along the
  import graph design.md draws (lines `a ← b ← c`, "c imports b imports a"): a subpackage imports only
  what the graph puts below it, directly or through others. The drawn graph names every subpackage of
  its layer, has no loop, and each of its edges is an import that exists (so it stays the real map).
- There are no import loops, between subpackages or between modules, lazy imports included.
- `import rotor_dynamics_ros` loads neither rclpy, matplotlib nor scipy.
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
PKG = "rotor_dynamics_ros"
PACKAGE_DIR = ROOT / PKG

DESIGN = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")


def _layer(title: str) -> tuple[str, ...]:
    """Subpackages (`name/`) and top-level modules (`<name>.py`) listed in design.md's "Layers and
    imports" bullet **title**, in order."""
    start = DESIGN.index(f"- **{title}**")
    end = DESIGN.find("\n- ", start + 1)
    return tuple(dict.fromkeys(re.findall(r"`(\w+)(?:/|\.py)`", DESIGN[start:end])))


def _drawn(title: str) -> dict[str, set[str]]:
    """The import graph drawn in design.md's bullet **title**: its lines `a ← b, c ← d` (indented, names
    without the trailing `/` or `.py`), as {importer: {what it imports directly}}."""
    start = DESIGN.index(f"- **{title}**")
    end = DESIGN.find("\n- ", start + 1)
    graph: dict[str, set[str]] = {}
    for line in DESIGN[start:end].splitlines():
        if "←" not in line or "`" in line:  # prose may use the arrow too: graph lines have no backticks
            continue
        parts = [[n.strip() for n in p.split(",")] for p in line.strip().split("←")]
        for below, above in zip(parts, parts[1:]):
            for name in below + above:
                graph.setdefault(name, set())
            for a in above:
                graph[a].update(below)
    return graph


def _reach(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """What each node of `graph` reaches (its transitive imports, itself excluded)."""
    out = {}
    for start in graph:
        seen, todo = set(), list(graph[start])
        while todo:
            n = todo.pop()
            if n not in seen:
                seen.add(n)
                todo.extend(graph.get(n, ()))
        out[start] = seen
    return out


CORE = _layer("Core")
ADAPTERS = _layer("Adapters")
ENTRY = _layer("Entry points")
DRAWN = {"core": _drawn("Core"), "adapter": _drawn("Adapters")}
LAYER_OF = {**{s: 0 for s in CORE}, **{s: 1 for s in ADAPTERS}, **{s: 2 for s in ENTRY}}
FORBIDDEN = ("rclpy", "rotor_dynamics_msgs")


def _modules() -> dict[str, Path]:
    """Dotted module name (without the package prefix; '' for the package) -> file."""
    out = {}
    for path in PACKAGE_DIR.rglob("*.py"):
        parts = path.relative_to(PACKAGE_DIR).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, source: str | None = None) -> set[str]:
    """Modules of the package that module `name` imports, at any depth (lazy imports included).

    `from .x import y` counts as importing x, or x.y alone when y is a module.
    """
    path = MODULES.get(name)
    text = source if source is not None else path.read_text(encoding="utf-8")
    is_pkg = path is not None and path.name == "__init__.py"
    here = name.split(".") if name else []
    base = here if is_pkg else here[:-1]
    found = set()
    for node in ast.walk(ast.parse(text)):
        targets = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                mod = ".".join(anchor + ([node.module] if node.module else []))
            elif node.module == PKG or (node.module or "").startswith(PKG + "."):
                mod = node.module[len(PKG) + 1:]
            else:
                continue
            subs = [f"{mod}.{a.name}".lstrip(".") for a in node.names]
            # `from . import modes` imports the module modes, not the package's __init__ (which any
            # submodule's import has loaded already); a name that is no module comes from __init__.
            targets += [t for t in subs if t in MODULES]
            if not all(t in MODULES for t in subs):
                targets.append(mod)
        elif isinstance(node, ast.Import):
            targets += [a.name[len(PKG) + 1:] for a in node.names if a.name.startswith(PKG + ".")]
        found.update(t for t in targets if t in MODULES and t != name)
    return found


def _subpackage(module: str) -> str:
    return module.split(".")[0]


GRAPH = {m: _imports(m) for m in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan), i.e. the import loops."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_subpackage_is_in_exactly_one_layer():
    assert CORE and ADAPTERS and ENTRY
    listed = CORE + ADAPTERS + ENTRY
    assert len(listed) == len(set(listed)), "a subpackage is listed in two layers of docs/design.md"
    present = {p.name for p in PACKAGE_DIR.iterdir() if (p / "__init__.py").is_file()}
    present |= {p.stem for p in PACKAGE_DIR.glob("*.py") if p.name != "__init__.py"}
    assert present - set(listed) == set(), "subpackages or modules missing from docs/design.md's layers"
    assert set(listed) - present == set(), "docs/design.md lists subpackages that do not exist"


def _edges():
    for mod, targets in GRAPH.items():
        for t in targets:
            a, b = _subpackage(mod), _subpackage(t)
            if mod and t and a != b:
                yield mod, t, a, b


LAYER_NAMES = ("core", "adapter", "entry point")


def _wrong_imports(edges, drawn) -> list:
    """The imports among `edges` ((module, target, its subpackage, target's subpackage)) that design.md
    does not allow: up a layer, or inside the core or the adapters along no path of `drawn`."""
    reach = {layer: _reach(g) for layer, g in drawn.items()}
    wrong = []
    for mod, t, a, b in edges:
        if LAYER_OF[b] > LAYER_OF[a]:
            wrong.append(f"{mod} ({LAYER_NAMES[LAYER_OF[a]]}) imports {t}")
        elif LAYER_OF[a] == LAYER_OF[b] < 2 and b not in reach[LAYER_NAMES[LAYER_OF[a]]].get(a, ()):
            wrong.append(f"{mod} imports {t}, but design.md's graph has no path from {a} down to {b}")
    return wrong


def test_imports_go_one_way_and_along_the_drawn_graph():
    assert _wrong_imports(list(_edges()), DRAWN) == []


def test_the_checker_sees_imports_against_the_graph():
    # Positive control: the FEM reference importing the assembly it checks, the stability branch
    # importing the model, the core importing an adapter; an allowed transitive import passes.
    fake = [("fem.nelson", "assembly", "fem", "assembly"), ("stability.zoa", "model.parts", "stability", "model"),
            ("pipeline.pipeline", "ros.node", "pipeline", "ros"), ("pipeline.pipeline", "beam", "pipeline", "beam")]
    wrong = _wrong_imports(fake, DRAWN)
    assert len(wrong) == 3 and all(w.startswith(("fem.nelson", "stability.zoa", "pipeline.pipeline (core)"))
                                   for w in wrong), wrong


@pytest.mark.parametrize("layer, names", [("core", CORE), ("adapter", ADAPTERS)])
def test_the_drawn_graph_is_the_real_one(layer, names):
    graph = DRAWN[layer]
    assert set(graph) == set(names), "design.md's graph and its list of subpackages differ"
    assert _cycles(graph) == [], "design.md draws an import loop"
    real = {(a, b) for _, _, a, b in _edges()}
    unused = sorted(f"{a} ← {b}" for b, below in graph.items() for a in below if (b, a) not in real)
    assert unused == [], "design.md draws imports that no module makes"


def test_no_import_loops_between_modules():
    assert _cycles(GRAPH) == []


def test_no_import_loops_between_subpackages():
    sub_graph: dict[str, set[str]] = {}
    for _, _, a, b in _edges():
        sub_graph.setdefault(a, set()).add(b)
    assert _cycles(sub_graph) == []


def test_loop_finder_sees_a_loop():
    # Positive control: a three-module loop, a self-import, and an acyclic graph.
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"a"}}) == [["a"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_import_scanner_sees_every_import_form():
    # Positive control for the static scan: relative at two depths, absolute, lazy, module-as-name.
    src = ("from ..model import Model\nfrom .timoshenko import Section\nfrom . import modes as _m\n"
           "import rotor_dynamics_ros.stability.zoa\n"
           "def f():\n    from rotor_dynamics_ros.assembly import Assembly\n")
    got = _imports("beam.receptance", src)
    assert {"model", "beam.timoshenko", "beam.modes", "stability.zoa", "assembly"} <= got


_PROBE = r"""
import importlib, json, sys
importlib.import_module(sys.argv[1])
print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in sys.argv[2:])))
"""


def _loaded_by(module: str, *prefixes: str) -> list[str]:
    proc = subprocess.run([sys.executable, "-c", _PROBE, module, *prefixes], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"importing {module} failed:\n{proc.stderr}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_probe_detects_rclpy():
    # Positive control: the probe must see rclpy when a module does import it.
    assert "rclpy" in _loaded_by("rclpy", *FORBIDDEN)


def test_package_import_is_light():
    assert _loaded_by(PKG, *FORBIDDEN, "matplotlib", "scipy") == []


# What the node and the pipeline need at start-up must not load the calibration fit's scipy modules:
# pipeline.settings reads parameter ranges from calibration/, whose eager __init__ once pulled in
# scipy.optimize, scipy.stats and scipy.ndimage, 1.4 s of the node's 2.4 s of imports.
HEAVY_SCIPY = ("scipy.optimize", "scipy.stats", "scipy.ndimage", "scipy.signal")


# The modal fit loads with an SD-answering pipeline, before its first answer: it must stay light too.
@pytest.mark.parametrize("name", ["pipeline", "pipeline.settings", "calibration", "calibration.uncertainty",
                                  "stability.modal_fit"])
def test_start_up_modules_do_not_load_the_fit(name):
    loaded = _loaded_by(f"{PKG}.{name}", "scipy", PKG)
    heavy = [m for m in loaded if m.startswith(HEAVY_SCIPY) or m == f"{PKG}.calibration.fitting"]
    assert heavy == [], f"{PKG}.{name} loads {heavy[:6]}"


def test_the_fit_loads_on_first_use():
    import rotor_dynamics_ros.calibration as calibration

    assert callable(calibration.calibrate) and calibration.calibrate.__module__.endswith("calibration.fitting")
    assert callable(calibration.parameters)  # a function, not the submodule of the same name


CORE_MODULES = sorted(m for m in MODULES if m and _subpackage(m) in CORE)


@pytest.mark.parametrize("name", CORE_MODULES)
def test_core_module_does_not_import_ros(name):
    loaded = _loaded_by(f"{PKG}.{name}", *FORBIDDEN)
    assert loaded == [], f"{PKG}.{name} (core) imports {loaded}; only adapters may"


# The bridges/ adapter keeps its protocol side ROS-free (docs/design.md): only ros_bridge.py may load ROS.
ROS_FREE_ADAPTER_MODULES = sorted(m for m in MODULES if _subpackage(m) == "bridges" and m != "bridges.ros_bridge")


def test_ros_free_adapter_modules_are_listed():
    assert "bridges.mtconnect" in ROS_FREE_ADAPTER_MODULES and "bridges.opcua" in ROS_FREE_ADAPTER_MODULES


@pytest.mark.parametrize("name", ROS_FREE_ADAPTER_MODULES)
def test_bridge_protocol_module_does_not_import_ros(name):
    loaded = _loaded_by(f"{PKG}.{name}", *FORBIDDEN)
    assert loaded == [], f"{PKG}.{name} (a bridge's protocol side) imports {loaded}; only ros_bridge.py may"
