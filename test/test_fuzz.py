"""Fuzzing (issue 14), a fixed-seed small set: hypothesis over the model parser, the YAML loader, the
FRF readers, the ToolChange conversion and the parameter checks (targets and properties:
fuzz_targets.py). bench/bench_fuzz.py runs >= 10 000 cases; what it found is in test_fuzz_regressions.py.
"""
from __future__ import annotations

import pytest

from hypothesis import HealthCheck, given, settings  # noqa: E402

import rotor_dynamics_msgs.msg  # noqa: E402,F401  (the ToolChange targets need the built messages)
from fuzz_targets import TARGETS  # noqa: E402

# derandomize: the same cases every run (a fixed seed); no example database written into the tree
SUITE = settings(max_examples=60, derandomize=True, deadline=None, database=None,
                 suppress_health_check=list(HealthCheck))


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_fuzz_target(name):
    strategy, check = TARGETS[name]
    outcomes = []

    @SUITE
    @given(strategy)
    def run(case):
        outcomes.append(check(case))

    run()
    assert len(outcomes) >= 30 and set(outcomes) <= {"accepted", "refused"}
    # Both sides are exercised: a target that refused every case (or took every one) would test
    # nothing. bench/bench_fuzz.py's 12 500 cases put each outcome at 5 % or more of every target's
    # cases (tool_change: 5.1 % accepted); here the least is 7 of 60.
    for outcome in ("accepted", "refused"):
        assert outcomes.count(outcome) >= 0.05 * len(outcomes), (name, outcome, outcomes.count(outcome), len(outcomes))
