"""Every file name and dotted module reference in the code's prose resolves, and the prose points at
nothing outside the repository.

Where it looks: the docstrings and comments of every .py file under rotor_dynamics_ros/, bench/ and
test/, and every line of docs/*.md and README.md. URLs and URNs are left out.

What counts as a reference, and when it resolves:
1. A file name ending in `.py`, with or without a directory (`worker.py`, `ros/worker.py`): it resolves
   if a file of the repository has that path or ends with `/` and that path.
2. A dotted name `a.b...` whose first part `a` names a module: rd (rotor_dynamics_ros) or np (numpy);
   rotor_dynamics_ros or rotor_dynamics_msgs; a module or subpackage of rotor_dynamics_ros by its own
   last name (`speed_boundary`, `stability`); a module of test/ or bench/ by its file name; a class of
   the package (`Pipeline`); or any importable top-level module (`scipy`). It resolves if each further
   part is an attribute or a submodule of the one before it; on a module, an attribute of a class of
   that module counts too (`settings.lobe_tol` is the field of a Settings); on a class, a dataclass
   field or an attribute its methods set on self. The check stops after a part that is neither a
   module nor a class (what follows is an instance's). For a test or bench module (read, not
   imported) the second part must be a top-level name of that file.
   A first part that names nothing of the above but has an underscore is taken for a module that is
   gone (the lobe grid's module before it was renamed frequency_grid, say) and does not resolve. Other dotted words (`e.g.`, `self.x`,
   `frf.H`), file names with another extension (`bench_sd.json`), field paths with an index as error
   messages quote them (`tool_change.segments[1].length`) and calibration parameter paths of the
   shipped model (`bearings.front.kx`, calibration.parameters.known_paths) are not module references.
3. Neither the package nor the docs say "issue N" or point into ../shared: they mean nothing to a user.
"""
from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import io
import re
import subprocess
import tokenize
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "rotor_dynamics_ros"
PY_NAME = re.compile(r"(?<![\w./-])([\w./-]*\w\.py)\b")
DOTTED = re.compile(r"(?<![\w./-])([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)")
URL = re.compile(r"(?:[a-z][\w.+-]*://|urn:)\S+")
ALIASES = {"rd": PACKAGE, "np": "numpy"}
# the last part of a file name, not a module attribute
EXTENSIONS = frozenset("py pyc md yaml yml json png svg csv npz npy uff unv mcap db3 txt xml msg cmake tsv "
                       "lock cfg ini toml sh log gz zip html pdf part stamp so h c cpp".split())
OUTSIDE = re.compile(r"\bissues? \d+|\.\./shared|shared/notes", re.IGNORECASE)


@lru_cache(maxsize=1)
def repository_files() -> tuple:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        return tuple(out.split())
    except (OSError, subprocess.CalledProcessError):  # not a git checkout: what is on disk
        skip = {".git", ".venv", "build", "install", "log", "__pycache__"}
        return tuple(str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
                     if p.is_file() and not skip & set(p.relative_to(ROOT).parts))


def prose_lines(path: str) -> list:
    """(line number, text) of the prose of a repository file: every line of a .md file; the
    docstrings and comments of a .py file."""
    text = (ROOT / path).read_text(encoding="utf-8")
    if path.endswith(".md"):
        return list(enumerate(text.splitlines(), 1))
    out = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
                out += [(first.value.lineno + i, line) for i, line in enumerate(first.value.value.splitlines())]
    out += [(tok.start[0], tok.string) for tok in tokenize.generate_tokens(io.StringIO(text).readline)
            if tok.type == tokenize.COMMENT]
    return out


def checked_files() -> list:
    return [f for f in repository_files()
            if (f.endswith(".py") and f.split("/")[0] in (PACKAGE, "bench", "test"))
            or (f.endswith(".md") and (f == "README.md" or re.fullmatch(r"docs/[^/]+\.md", f)))]


# ---------------------------------------------------------------- the index of names
@lru_cache(maxsize=1)
def package_modules() -> dict:
    """{last name: [dotted module names]} of every module and subpackage of the package."""
    out: dict = {}
    for f in repository_files():
        if f.startswith(PACKAGE + "/") and f.endswith(".py"):
            name = f[:-3].replace("/", ".").removesuffix(".__init__")
            if not name.endswith(".__main__"):  # importing it would run it
                out.setdefault(name.rsplit(".", 1)[-1], []).append(name)
    return out


@lru_cache(maxsize=1)
def package_classes() -> dict:
    """{class name: [dotted modules defining it]} over the package (top-level classes)."""
    out: dict = {}
    for f in repository_files():
        if f.startswith(PACKAGE + "/") and f.endswith(".py"):
            module = f[:-3].replace("/", ".").removesuffix(".__init__")
            for node in ast.parse((ROOT / f).read_text(encoding="utf-8")).body:
                if isinstance(node, ast.ClassDef):
                    out.setdefault(node.name, []).append(module)
    return out


@lru_cache(maxsize=1)
def side_modules() -> dict:
    """{file stem: path} of the modules of test/ and bench/ (read, never imported here)."""
    return {Path(f).stem: f for f in repository_files() if f.split("/")[0] in ("test", "bench") and f.endswith(".py")}


@lru_cache(maxsize=None)
def top_level_names(path: str) -> frozenset:
    names = set()
    for node in ast.parse((ROOT / path).read_text(encoding="utf-8")).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            for t in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                names |= {n.id for n in ast.walk(t) if isinstance(n, ast.Name)}
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
    return frozenset(names)


@lru_cache(maxsize=None)
def instance_attributes(cls) -> frozenset:
    """Dataclass fields and the attributes `cls`'s own methods set on self."""
    names = set(getattr(cls, "__dataclass_fields__", ()))
    try:
        tree = ast.parse(inspect.getsource(cls)) if cls.__qualname__ == cls.__name__ else ast.Module([], [])
    except (OSError, TypeError, SyntaxError):
        return frozenset(names)
    names |= {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store)
              and isinstance(n.value, ast.Name) and n.value.id == "self"}
    return frozenset(names)


def _classes_of(module) -> list:
    """The classes defined in `module` (for a package of ours: in any of its modules)."""
    modules = [module]
    if hasattr(module, "__path__"):
        prefix = module.__name__ + "."
        modules += [_import(m) for names in package_modules().values() for m in names if m.startswith(prefix)]
    return [c for m in modules if m is not None for c in vars(m).values()
            if inspect.isclass(c) and c.__module__ == m.__name__]


@lru_cache(maxsize=None)
def _import(name: str):
    try:
        return importlib.import_module(name)
    except Exception:  # noqa: BLE001 - not importable is "does not resolve"
        return None


def _member(obj, name: str):
    """(found, the member if it is a module or class else None)."""
    if inspect.ismodule(obj):
        if hasattr(obj, name):
            value = getattr(obj, name)
        else:
            value = _import(f"{obj.__name__}.{name}")
            if value is None:
                return any(_member(c, name)[0] for c in _classes_of(obj)), None
    elif hasattr(obj, name):
        value = getattr(obj, name)
    else:
        return name in instance_attributes(obj), None
    return True, value if inspect.ismodule(value) or inspect.isclass(value) else None


def _resolves_from(obj, parts) -> bool:
    for part in parts:
        found, nxt = _member(obj, part)
        if not found:
            return False
        if nxt is None:
            return True  # an instance's attribute follows: not checked
        obj = nxt
    return True


@lru_cache(maxsize=1)
def parameter_paths() -> frozenset:
    from rotor_dynamics_ros.calibration.parameters import known_paths
    from rotor_dynamics_ros.model import load_model

    return frozenset(known_paths(load_model()))


def dotted_resolves(token: str):
    """True / False for a module reference (rule 2), None for a dotted word that is none."""
    parts = token.split(".")
    head = parts[0]
    if parts[-1] in EXTENSIONS or token in parameter_paths():
        return None
    if head in side_modules():
        return parts[1] in top_level_names(side_modules()[head])
    roots = ([ALIASES[head]] if head in ALIASES else []) + package_modules().get(head, [])
    if head in (PACKAGE, "rotor_dynamics_msgs"):
        roots.append(head)
    if roots:
        return any(_resolves_from(m, parts[1:]) for m in map(_import, roots) if m is not None)
    if head in package_classes():
        return any(_resolves_from(getattr(m, head), parts[1:]) for m in map(_import, package_classes()[head])
                   if m is not None and hasattr(m, head))
    try:
        spec = importlib.util.find_spec(head)
    except (ImportError, ValueError):
        spec = None
    if spec is not None:
        module = _import(head)
        return module is not None and _resolves_from(module, parts[1:])
    return False if "_" in head.strip("_") else None


def file_resolves(name: str) -> bool:
    name = name.removeprefix("./")
    return any(f == name or f.endswith("/" + name) for f in repository_files())


def dead_references(lines) -> list:
    """'path:line: what' for every reference in `lines` ((path, line number, text)) that does not resolve."""
    dead = []
    for path, number, text in lines:
        text = URL.sub(" ", text)
        for m in PY_NAME.finditer(text):
            if not file_resolves(m.group(1)):
                dead.append(f"{path}:{number}: no file {m.group(1)}")
        for m in DOTTED.finditer(text):
            if text[m.end():m.end() + 1] != "[" and dotted_resolves(m.group(1)) is False:
                dead.append(f"{path}:{number}: {m.group(1)} does not resolve")
    return dead


# ---------------------------------------------------------------- the tests
def test_every_reference_in_docstrings_comments_and_docs_resolves():
    lines = [(f, n, t) for f in checked_files() for n, t in prose_lines(f)]
    assert len(lines) > 5000  # the scope is what the docstring says, not an empty list
    dead = dead_references(lines)
    assert not dead, "dead references:\n" + "\n".join(dead)


def test_no_issue_numbers_or_paths_outside_the_repository_in_the_package_and_docs():
    found = []
    for f in repository_files():
        if f.startswith(PACKAGE + "/") or f == "README.md" or re.fullmatch(r"docs/[^/]+\.md", f):
            try:
                text = (ROOT / f).read_text(encoding="utf-8")
            except UnicodeDecodeError:
                continue
            found += [f"{f}:{n}: {line.strip()}" for n, line in enumerate(text.splitlines(), 1) if OUTSIDE.search(line)]
    assert not found, "say what it means instead:\n" + "\n".join(found)


@pytest.mark.parametrize("text, dead", [
    ("the grid (stability_grid.refine_for_lobes) and ros_node.py", ["stability_grid.refine_for_lobes", "ros_node.py"]),
    ("see stability/speed_boundary.py and speed_boundary.no_such_name", ["speed_boundary.no_such_name"]),
    ("Pipeline.no_such_method, rd.no_such_function, numpy.linalg.no_such", ["Pipeline.no_such_method",
                                                                             "rd.no_such_function", "numpy.linalg.no_such"]),
    ("test_node.no_such_fixture in bench/no_such_bench.py", ["test_node.no_such_fixture", "no_such_bench.py"]),
])
def test_the_check_sees_a_planted_dead_reference(text, dead):
    got = dead_references([("planted.md", 7, text)])
    assert len(got) == len(dead) and all(any(g.startswith("planted.md:7: ") and d in g for g in got) for d in dead), got


def test_the_check_passes_what_resolves():
    text = ("stability/frequency_grid.py: frequency_grid.refine_for_lobes, rd.tool_tip_frf, np.linalg.svd, "
            "settings.lobe_tol, rotor_dynamics_ros.stability.speed_boundary, test_node.rig, e.g. frf.H, "
            "bearings.front.kx, bench_sd.json, https://example.org/x.py, urn:mtconnect.org:MTConnectStreams:2.0")
    assert dead_references([("planted.md", 1, text)]) == []
