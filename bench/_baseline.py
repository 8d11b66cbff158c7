"""Run a snippet against the package as it was at another commit, for "against today's code in the same run".

    from _baseline import run_at
    fits = run_at('''
    from rotor_dynamics_ros.stability.modal_fit import modal_fit
    RESULT = [t for t in INPUT["speeds"]]
    ''', inputs={"speeds": [0.0, 20000.0]})

run_at(snippet, commit=DEFAULT_COMMIT, inputs=None, timeout_s=1800) extracts `rotor_dynamics_ros/` and
`config/` of `commit` (git archive of the repository this file is in) into a temporary directory, once
per commit and process, and runs `snippet` there in a fresh Python (this interpreter) with PYTHONPATH
pointing at that tree and OPENBLAS_NUM_THREADS=1. The snippet sees INPUT (`inputs`, JSON-decoded) and
must assign RESULT (anything json.dumps takes); run_at returns RESULT, JSON-decoded. What the snippet
prints goes to this process's stderr; an error in it raises RuntimeError with its traceback.

tree_at(commit) gives the extracted directory itself (removed when this process exits).
"""
from __future__ import annotations

import atexit
import json
import os
import shutil
import subprocess
import sys
import tempfile

DEFAULT_COMMIT = "83a9f9b"  # main before the fast modal fit
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_TREES: dict[str, str] = {}

_RUNNER = """
import json, sys
with open(sys.argv[1], encoding="utf-8") as fh:
    INPUT = json.load(fh)
RESULT = None
exec(compile(open(sys.argv[2], encoding="utf-8").read(), "<baseline snippet>", "exec"))
with open(sys.argv[3], "w", encoding="utf-8") as fh:
    json.dump(RESULT, fh)
"""


def tree_at(commit: str = DEFAULT_COMMIT) -> str:
    """Directory holding rotor_dynamics_ros/ and config/ as of `commit` (extracted once per process)."""
    if commit not in _TREES:
        root = tempfile.mkdtemp(prefix=f"baseline_{commit[:12]}_")
        atexit.register(shutil.rmtree, root, True)
        archive = subprocess.run(["git", "-C", REPO, "archive", commit, "rotor_dynamics_ros", "config"],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", root], input=archive, check=True)
        _TREES[commit] = root
    return _TREES[commit]


def run_at(snippet: str, commit: str = DEFAULT_COMMIT, inputs=None, timeout_s: float = 1800.0):
    """RESULT of `snippet` run on the package at `commit` (module docstring), JSON-decoded."""
    root = tree_at(commit)
    with tempfile.TemporaryDirectory(prefix="baseline_run_") as tmp:
        paths = [os.path.join(tmp, name) for name in ("input.json", "snippet.py", "result.json")]
        with open(paths[0], "w", encoding="utf-8") as fh:
            json.dump(inputs, fh)
        with open(paths[1], "w", encoding="utf-8") as fh:
            fh.write(snippet)
        env = dict(os.environ, PYTHONPATH=root, OPENBLAS_NUM_THREADS="1")
        proc = subprocess.run([sys.executable, "-c", _RUNNER, *paths], cwd=root, env=env, timeout=timeout_s,
                              stdout=sys.stderr, stderr=subprocess.PIPE, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"baseline snippet at {commit} failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
        if proc.stderr:
            sys.stderr.write(proc.stderr)
        with open(paths[2], encoding="utf-8") as fh:
            return json.load(fh)
