"""Prediction model and discretisation against the independent numpy/scipy reference.

Tolerance: 1e-9 relative to the largest entry of each matrix (matrix-wise), docs/theory.md §4.
"""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import rollmpc
from reference import close, discretise, explicit_model, slip_angles

op_points = st.tuples(
    st.floats(3.0, 45.0),      # u [m/s]
    st.floats(-3.0, 3.0),      # v [m/s]
    st.floats(-1.0, 1.0),      # r [rad/s]
    st.floats(-0.4, 0.4),      # δ [rad]
    st.floats(0.002, 0.05),    # T_s [s]
)


@settings(max_examples=300, deadline=None)
@given(op_points)
def test_continuous_model_matches_reference(veh, op):
    u, v, r, d, _ = op
    E, A, B, C = rollmpc.continuous_model(veh, u, v, r, d)
    Ac_ref, Bc_ref, C_ref = explicit_model(veh, u, v, r, d)
    ok, err = close(np.linalg.solve(E, A), Ac_ref)
    assert ok, f"E^-1 A rel err {err:.2e}"
    ok, err = close(np.linalg.solve(E, B), Bc_ref)
    assert ok, f"E^-1 B rel err {err:.2e}"
    ok, err = close(C, C_ref)
    assert ok, f"C rel err {err:.2e}"
    # the structure of docs/theory.md §4: E has ones where the states integrate plainly
    assert E[0, 0] == veh.i_z and E[5, 5] == 1.0 and E[4, 5] == veh.b_phi


@settings(max_examples=300, deadline=None)
@given(op_points)
def test_discretisation_matches_scipy_expm(veh, op):
    u, v, r, d, ts = op
    Ad, Bd, C = rollmpc.prediction_model(veh, u, v, r, d, ts)
    Ac_ref, Bc_ref, _ = explicit_model(veh, u, v, r, d)
    Ad_ref, Bd_ref = discretise(Ac_ref, Bc_ref, ts)
    ok, err = close(Ad, Ad_ref)
    assert ok, f"A_d rel err {err:.2e}"
    ok, err = close(Bd, Bd_ref)
    assert ok, f"B_d rel err {err:.2e}"


def test_slip_rate_sign_against_finite_differences(veh):
    """k_iv < 0 (docs/theory.md §4): E⁻¹A's slip rows equal d/dt of α(v, r) by central differences."""
    u, v, r, d = 20.0, 0.4, 0.3, 0.06
    E, A, _, _ = rollmpc.continuous_model(veh, u, v, r, d)
    Ac = np.linalg.solve(E, A)
    h = 1e-6
    af = lambda vv, rr: slip_angles(veh, u, vv, rr, d)  # noqa: E731
    dafdv = (af(v + h, r)[0] - af(v - h, r)[0]) / (2 * h)
    dafdr = (af(v, r + h)[0] - af(v, r - h)[0]) / (2 * h)
    dardv = (af(v + h, r)[1] - af(v - h, r)[1]) / (2 * h)
    dardr = (af(v, r + h)[1] - af(v, r - h)[1]) / (2 * h)
    assert dafdv < 0 and dardv < 0
    np.testing.assert_allclose(Ac[2], dafdr * Ac[0] + dafdv * Ac[1], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(Ac[3], dardr * Ac[0] + dardv * Ac[1], rtol=1e-7, atol=1e-9)


def test_steady_state_roll_matches_eq3(veh):
    """The roll rows give φ_ss = m_s h_R a_y / (k_φ − m_s g h_R) for a held lateral acceleration."""
    E, A, _, _ = rollmpc.continuous_model(veh, 20.0, 0.0, 0.0, 0.0)
    Ac = np.linalg.solve(E, A)
    ay = 5.0
    # φ̈ = 0, φ̇ = 0: Ac[4,5]·φ + (m_s h_R / J)·a_y = 0
    J = veh.i_xx + veh.m_s * veh.h_r**2
    phi = -(veh.m_s * veh.h_r * ay / J) / Ac[4, 5]
    expected = veh.m_s * veh.h_r * ay / (veh.k_phi - veh.m_s * rollmpc.GRAVITY * veh.h_r)
    assert phi == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("bad, field", [
    (dict(u=0.0), "u"), (dict(u=-5.0), "u"), (dict(v=float("nan")), "v"),
    (dict(yaw_rate=float("inf")), "yaw_rate"), (dict(steer=float("nan")), "steer"), (dict(ts=0.0), "ts"),
])
def test_prediction_model_bad_input(veh, bad, field):
    args = dict(u=20.0, v=0.0, yaw_rate=0.0, steer=0.0, ts=0.02) | bad
    with pytest.raises(ValueError, match=field):
        rollmpc.prediction_model(veh, **args)
