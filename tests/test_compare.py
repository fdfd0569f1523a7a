"""benches/compare.py's reference step (numpy/scipy, written apart from rollcore) builds the same
condensed QP as rollmpc's step with the paper's options, on every recorded operating point: the
peers it times solve rollmpc's problem, not a neighbour of it."""
from __future__ import annotations

import numpy as np
import pytest

import compare

import rollmpc


@pytest.mark.parametrize("trace", ["fishhook_50mph", "dlc_55kmh"])
def test_reference_qp_is_rollmpcs(trace):
    veh, tune, pts = compare.load(trace)
    mpc = rollmpc.RolloverMpc(veh, tune)
    prev, worst = None, np.zeros(6)
    for pt in pts:
        out = mpc.step(*pt[:6], pt[6:10])
        pv = np.append(pt[6:10], 0.0) if prev is None else prev
        ref = compare.numpy_qp(veh, tune, pt, pv)
        ours = list(mpc.last_qp())
        ours[0] = np.diag(ours[0]) if ours[0].ndim == 2 else ours[0]
        # relative to each part's largest entry: scipy's expm against rollcore's ZOH (1e-12)
        worst = np.maximum(worst, [np.abs(a - b).max() / (np.abs(b).max() + 1e-30) for a, b in zip(ref, ours)])
        z = mpc.last_solution()[0]
        prev = z[:5].copy() if out.status in ("solved", "almost_solved") else np.append(pt[6:10], 0.0)
    assert worst.max() < 1e-9, dict(zip("H g A b lb ub".split(), worst))
