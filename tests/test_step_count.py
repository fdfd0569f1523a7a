"""The step's instruction count cannot regress unnoticed: callgrind counts the MPC step over the
recorded traces and the random states (benches/step_count.py) and the p99 stays under a bound
10 % above the figures docs/performance.md states ("The step, counted"). Counted, not clocked:
the same binary and inputs give the same counts on any x86-64 host, whatever else it runs."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

import step_count

# p99 of the whole step's instructions, as `python benches/step_count.py` prints them
P99 = {"recorded traces": 31_448, "random states": 48_813}
# every stage is counted: the stages' sum is the step (tools/step_instructions.py's totals)
P50 = {"recorded traces": 19_680, "random states": 27_811}

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("cargo")]


@pytest.fixture(scope="module")
def binary():
    if shutil.which("valgrind") is None:
        pytest.fail("valgrind is needed (Debian's package `valgrind`; .ci/run installs it)")
    return step_count.bench_binary()


@pytest.mark.parametrize("name", sorted(P99))
def test_step_instructions_p99_does_not_regress(binary, name):
    if name == "recorded traces":
        counts = step_count.stage_counts(binary, random=False)
        s = step_count.summary(counts)
        assert s["steps"] == 873
        # no stage is empty: a renamed function would silently move its cost to the next stage
        for stage in step_count.STAGES:
            assert s[stage]["p50"] > 500, (stage, s[stage])
    else:  # the whole step only (its stage dumps would triple the time; the stages are checked above)
        steps = step_count.step_totals(binary, random=True)
        assert len(steps) == 10_000
        s = {"step": {"p50": float(np.percentile(steps, 50)), "p99": float(np.percentile(steps, 99))}}
    assert s["step"]["p99"] <= 1.10 * P99[name], (
        f"{name}: step p99 {s['step']['p99']:.0f} instructions, more than 10 % above {P99[name]}")
    # a large drop is news too: the docs' figures would be stale
    assert s["step"]["p99"] >= 0.80 * P99[name], s["step"]
    assert abs(s["step"]["p50"] - P50[name]) <= 0.10 * P50[name], s["step"]


# the estimator's update, gate closed (the cached transition) and open, p50 (docs/performance.md)
ESTIMATOR_P50 = {"closed": 1_361, "open": 13_254}


def test_estimator_instructions_do_not_regress(binary):
    counts = step_count.estimator_counts(binary)
    for gate, ref in ESTIMATOR_P50.items():
        c = counts[gate]
        assert len(c) == 2000, gate
        p50 = float(np.percentile(c, 50))
        assert 0.8 * ref <= p50 <= 1.10 * ref, (gate, p50, ref)
