"""Fuzzing at scale: the hypothesis targets of test/fuzz_targets.py (model parser, YAML
loader, FRF readers, ToolChange conversion, parameter checks), >= 10 000 generated cases in all.
Prints a table and writes bench/results/fuzz.json.

    PYTHONPATH=. .venv/bin/python bench/bench_fuzz.py [--cases 12500] [--seed 14]

Unlike the suite's fixed-seed set (test/test_fuzz.py), a failing case does not stop the run: each
distinct failure (exception type and where it was raised) is counted and its first case kept, so that
every one can become a regression test (test/test_fuzz_regressions.py).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "test")]
# hypothesis's caches (constants, unicode tables) under build/, not ./.hypothesis (as test/conftest.py)
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", str(ROOT / "build" / "hypothesis"))

from hypothesis import HealthCheck, given, seed, settings  # noqa: E402

from fuzz_targets import TARGETS  # noqa: E402


def run_target(name: str, cases: int, rng_seed: int) -> dict:
    strategy, check = TARGETS[name]
    outcomes = {"accepted": 0, "refused": 0, "failed": 0}
    failures: dict = {}

    @seed(rng_seed)
    @settings(max_examples=cases, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(strategy)
    def run(case):
        try:
            outcomes[check(case)] += 1
        except Exception as exc:  # a property broken: count it, keep the first case of each kind
            outcomes["failed"] += 1
            frame = traceback.extract_tb(exc.__traceback__)[-1]
            key = f"{type(exc).__name__} at {Path(frame.filename).name}:{frame.lineno}"
            if key not in failures:
                failures[key] = {"count": 0, "message": str(exc)[:300], "case": repr(case)[:600]}
            failures[key]["count"] += 1

    t0 = time.perf_counter()
    run()
    return {"cases": sum(outcomes.values()), **outcomes, "seconds": time.perf_counter() - t0,
            "distinct_failures": failures}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=12500, help="cases in all, split over the targets")
    parser.add_argument("--seed", type=int, default=14)
    args = parser.parse_args()
    per = -(-args.cases // len(TARGETS))
    results = {name: run_target(name, per, args.seed) for name in sorted(TARGETS)}
    print(f"{'target':<14} {'cases':>7} {'accepted':>9} {'refused':>8} {'failed':>7} {'distinct':>9} {'s':>7}")
    for name, r in results.items():
        print(f"{name:<14} {r['cases']:>7} {r['accepted']:>9} {r['refused']:>8} {r['failed']:>7} "
              f"{len(r['distinct_failures']):>9} {r['seconds']:>7.1f}")
        for key, f in r["distinct_failures"].items():
            print(f"    {key} x{f['count']}: {f['message'][:120]}\n        case {f['case'][:200]}")
    total = sum(r["cases"] for r in results.values())
    print(f"total {total} cases, {sum(r['failed'] for r in results.values())} failed")
    out = {"seed": args.seed, "total_cases": total, "targets": results, "python": platform.python_version(),
           "hypothesis": __import__("hypothesis").__version__}
    (ROOT / "bench" / "results").mkdir(parents=True, exist_ok=True)
    (ROOT / "bench" / "results" / "fuzz.json").write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
