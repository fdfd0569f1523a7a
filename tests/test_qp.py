"""Condensed QP against the paper's full-form reference; KKT conditions and a second solver.

Tolerances: QP data 1e-9 relative (matrix-wise). KKT: primal feasibility 1e-6 (RI units and
N·m), complementarity |λ·s| ≤ 1e-6 per row (objective units, unit-invariant; the objectives here
are 0.01–10), stationarity residual ≤ 1e-6 of the largest term. Second
solver (quadprog, dense active set) on the first move: torques within 1e-6 N·m (both are exact on
their working sets: the largest difference seen is 1.7e-11 N·m), slack within 1e-5.
"""
import numpy as np
import pytest
import quadprog
from hypothesis import given, settings, strategies as st

import rollmpc
from reference import close, condensed

torque = st.floats(-1800.0, 1800.0)
states = st.fixed_dictionaries(dict(
    u=st.floats(4.0, 40.0), v=st.floats(-2.0, 2.0), r=st.floats(-0.8, 0.8),
    roll=st.floats(-0.15, 0.15), roll_rate=st.floats(-0.8, 0.8), steer=st.floats(-0.25, 0.25),
    drv=st.lists(torque, min_size=4, max_size=4), prev=st.lists(torque, min_size=4, max_size=4),
    prev_eps=st.floats(0.0, 1.0), brake=st.lists(st.floats(-1500.0, 0.0), min_size=4, max_size=4),
))
tunings = st.sampled_from(["paper_simulation", "paper_double_lane_change", "paper_flick"])


@settings(max_examples=200, deadline=None)
@given(states, tunings)
def test_condensed_qp_matches_reference(veh, s, tname):
    # the reference condenses the paper's model: linear tyre, the motor limits as the only box
    tune = getattr(rollmpc.MpcTuning, tname)().replace(tyre_model="linear", friction_share_front=0.0, friction_share_rear=0.0)
    x0 = rollmpc.initial_state(veh, s["u"], s["v"], s["r"], s["roll"], s["roll_rate"], s["steer"])
    prev = np.append(s["prev"], s["prev_eps"])
    got = rollmpc.condensed_qp(veh, tune, s["u"], x0, s["steer"], s["drv"], prev, s["brake"])
    ref = condensed(veh, tune, s["u"], x0, s["steer"], np.array(s["drv"]), prev, np.array(s["brake"]))
    for name, a, b in zip("H g A b lb ub".split(), got, ref[:6]):
        assert a.shape == b.shape, name
        ok, err = close(a, b)
        assert ok, f"{name}: rel err {err:.2e}"
    H = got[0]
    assert np.count_nonzero(H - np.diag(np.diag(H))) == 0, "H must be diagonal"
    assert got[2].shape == (2 * tune.n_p, 5 * tune.n_c)


def test_control_window_shapes(veh):
    tune = rollmpc.MpcTuning.paper_simulation().replace(n_p=7, n_c=7)
    H, g, A, b, lb, ub = rollmpc.condensed_qp(veh, tune, 20.0, np.zeros(6), 0.0, np.zeros(4), np.zeros(5))
    assert H.shape == (35, 35) and A.shape == (14, 35)
    # N_c = N_p: every move weighted once
    np.testing.assert_allclose(np.diag(H)[:5], np.diag(H)[-5:])


def random_state(rng, scale=1.0):
    return dict(u=rng.uniform(6, 35), v=rng.uniform(-1.5, 1.5) * scale, yaw_rate=rng.uniform(-0.7, 0.7) * scale,
                roll=rng.uniform(-0.12, 0.12) * scale, roll_rate=rng.uniform(-0.6, 0.6) * scale,
                steer=rng.uniform(-0.2, 0.2) * scale)


def solve_quadprog(H, g, A, b, lb, ub):
    d = np.where(np.arange(len(g)) % 5 < 4, 1000.0, 1.0)  # kN·m for conditioning
    G = d[:, None] * H * d[None, :]
    a = -d * g
    Cm = np.vstack([-A * d[None, :], np.eye(len(g)), -np.eye(len(g))]).T
    bb = np.concatenate([-b, lb / d, -ub / d])
    zs = quadprog.solve_qp(G, a, Cm, bb)[0]
    return zs * d


@pytest.mark.parametrize("seed", range(40))
def test_solution_is_kkt_and_matches_second_solver(veh, tune, seed):
    rng = np.random.default_rng(seed)
    s = random_state(rng, scale=1.0 + 1.5 * (seed % 2))
    drv = rng.uniform(-600, 600, 4)
    brake = np.where(rng.uniform(size=4) < 0.3, -rng.uniform(0, 1000, 4), 0.0)
    mpc = rollmpc.RolloverMpc(veh, tune)
    out = mpc.step(s["u"], s["v"], s["yaw_rate"], s["roll"], s["roll_rate"], s["steer"], drv, brake)
    assert out.status == "solved", out
    H, g, A, b, lb, ub = mpc.last_qp()
    z, lam, mu_lb, mu_ub = mpc.last_solution()
    # primal feasibility
    assert np.all(A @ z - b <= 1e-6)
    assert np.all(z >= lb) and np.all(z <= ub)
    # dual feasibility and complementarity
    for mult, slack in ((lam, b - A @ z), (mu_lb, z - lb), (mu_ub, ub - z)):
        assert np.all(mult >= -1e-9)
        assert np.all(np.abs(mult * slack) <= 1e-6), np.max(np.abs(mult * slack))
    # stationarity
    terms = [H @ z, g, A.T @ lam, mu_ub - mu_lb]
    res = sum(terms)
    big = max(np.max(np.abs(t)) for t in terms)
    assert np.max(np.abs(res)) <= 1e-6 * big, (np.max(np.abs(res)), big)
    # second solver on the same QP
    zq = solve_quadprog(H, g, A, b, lb, ub)
    assert np.max(np.abs(z[:4] - zq[:4])) <= 1e-6, (z[:5], zq[:5])
    assert abs(z[4] - zq[4]) <= 1e-5
    # the applied torque is the first move, the adjustment eq. 24
    np.testing.assert_allclose(out.torque, z[:4])
    np.testing.assert_allclose(out.torque_adjustment, z[:4] - drv)
    assert out.slack == pytest.approx(z[4])
