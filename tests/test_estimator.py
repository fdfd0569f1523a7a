"""Roll-angle estimator (paper §2, App. A; docs/theory.md §3) against physics and an independent scipy
reference. Tolerances are stated per test."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import rollmpc

G = 9.81
DEG = np.pi / 180


# one worker for the module (its module-scoped fixtures computed once under pytest -n)
pytestmark = pytest.mark.xdist_group("estimator")


@pytest.fixture
def est_tune():
    return rollmpc.EstimatorTuning.paper_simulation()


def stationary_reference(veh, tune, a_y, v_dot, r, u, sigma):
    """φ_s of eq. 1, 3, 4 written out independently (eq. 3 with the roll-corrected a_y)."""
    phi1 = np.arcsin(np.clip((a_y - v_dot - r * u) / G, -1, 1))
    phi2 = veh.m_s * veh.h_r * a_y / veh.k_phi
    tau = 1 / (np.sqrt(2 * np.pi) * (tune.gamma_u - tune.gamma_l))
    g2 = tune.gamma_u - (tune.gamma_u - tune.gamma_l) * np.exp(-tune.xi * sigma / (2 * tau**2))
    return (1 - g2) * phi1 + g2 * phi2, g2


@pytest.mark.parametrize("gammas", [(0.05, 0.3), (0.9, 1.0)])
def test_eq3_with_the_roll_corrected_accel_is_the_closed_form(veh, est_tune, gammas):
    """Eq. 3 with a_y = a_meas − g·φ has the closed form φ = m_s·h_R·a_meas/k_φ. With the yaw rate
    chosen so that eq. 1 gives the same angle (r·u = a_meas − g·sin φ), the estimator must settle
    on it whatever the blend weight (1e-9 rad)."""
    a_meas, u = 6.0, 20.0
    phi = veh.m_s * veh.h_r * a_meas / veh.k_phi
    r = (a_meas - G * np.sin(phi)) / u
    est = rollmpc.RollEstimator(veh, est_tune.replace(gamma_l=gammas[0], gamma_u=gammas[1]))
    for _ in range(600):
        got = est.update(0.01, 0.0, a_meas, r, u, 0.0, 0.0, 0.0)
    assert abs(got - phi) < 1e-9


@pytest.mark.parametrize("gammas", [(0.05, 0.3), (0.4, 0.9), (0.0, 1.0), (0.9, 1.0)])
@pytest.mark.parametrize("a_y", [-6.0, 1.5, 7.0])
def test_steady_state_is_the_stationary_value(veh, est_tune, gammas, a_y):
    """Constant inputs, zero roll rate: φ̂ → φ_s within 1e-6 rad (Γ₂ = Γ_l: no excitation)."""
    tune = est_tune.replace(gamma_l=gammas[0], gamma_u=gammas[1])
    est = rollmpc.RollEstimator(veh, tune)
    u, r = 20.0, 0.2 * np.sign(a_y)
    for _ in range(400):
        phi = est.update(0.01, 0.0, a_y, r, u, 0.0, 0.0, 0.0)
    want, g2 = stationary_reference(veh, tune, a_y, 0.0, r, u, 0.0)
    assert est.gamma2 == pytest.approx(gammas[0], abs=1e-12) and g2 == pytest.approx(gammas[0])
    assert abs(phi - want) < 1e-6
    assert abs(est.phi_bar_hat - est.phi_bar_s) < 1e-6
    assert est.phi_bar_s == pytest.approx(tune.f2 / tune.f1 * want, abs=1e-6)


def test_blend_weight_rises_with_excitation_and_stays_in_bounds(veh, est_tune):
    """Γ₂ = Γ_l when quiet, rises monotonically with the variance of |a_y|, tends to Γ_u."""
    weights = []
    for amp in [0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 40.0]:
        est = rollmpc.RollEstimator(veh, est_tune)
        g2s = []
        for k in range(est_tune.n_a * 2):
            a = amp * (k % 2)   # |a_y| alternates 0 / amp: variance amp²/4
            est.update(0.01, 0.0, a, 0.0, 20.0, 0.0, 0.0, 0.0)
            g2s.append(est.gamma2)
            assert est_tune.gamma_l - 1e-15 <= est.gamma2 <= est_tune.gamma_u + 1e-15
        _, g_ref = stationary_reference(veh, est_tune, 0, 0, 0, 20, amp**2 / 4)
        assert g2s[-1] == pytest.approx(g_ref, rel=1e-9)
        weights.append(g2s[-1])
    assert weights[0] == pytest.approx(est_tune.gamma_l)
    # strictly rising until it saturates at Γ_u (to 1e-9: the exponential is below 1e-12 there)
    assert all(b > a or abs(b - est_tune.gamma_u) < 1e-9 for a, b in zip(weights, weights[1:]))
    assert weights[-1] == pytest.approx(est_tune.gamma_u, abs=1e-6)


def estimator_F(t):
    return np.array([[-t.f1, 0, 0], [t.eta2, 0, -t.eta2], [t.eta1, t.f2, -(t.f1 + t.eta1)]])


@pytest.mark.parametrize("preset", ["paper_simulation", "paper_experiment"])
@pytest.mark.parametrize("dt", [5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2])
def test_discrete_error_dynamics_are_stable(preset, dt):
    """Spectral radius of the exact transition < 1 for dt in [0.5 ms, 50 ms]; it equals
    expm(F·dt) (scipy) to 1e-12; explicit Euler at 20 ms would not be stable."""
    t = getattr(rollmpc.EstimatorTuning, preset)()
    phi, g0, g1 = rollmpc.estimator_transition(t, dt)
    F = estimator_F(t)
    np.testing.assert_allclose(phi, expm(F * dt), atol=1e-12)
    assert np.max(np.abs(np.linalg.eigvals(phi))) < 1.0
    # the observer error matrix A_e of App. A (A.2) is Hurwitz
    Ae = np.array([[0, -t.eta2], [t.f2, -(t.f1 + t.eta1)]])
    assert np.all(np.linalg.eigvals(Ae).real < 0)
    if dt == 2e-2:
        assert np.max(np.abs(np.linalg.eigvals(np.eye(3) + F * dt))) > 1.0


def test_first_order_hold_is_exact_for_linear_inputs(est_tune):
    """For inputs varying linearly over dt, the transition equals a tight ODE integration."""
    dt = 0.02
    phi, g0, g1 = rollmpc.estimator_transition(est_tune, dt)
    F = estimator_F(est_tune)
    Gm = np.array([[est_tune.f2, 0], [0, 1], [0, 0]])
    x0, w0, w1 = np.array([0.01, 0.02, 0.015]), np.array([0.03, 0.1]), np.array([0.05, -0.2])
    sol = solve_ivp(lambda t, x: F @ x + Gm @ (w0 + (w1 - w0) * t / dt), (0, dt), x0, method="DOP853",
                    rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(phi @ x0 + g0 @ w0 + g1 @ (w1 - w0), sol.y[:, -1], atol=1e-11)


# --- synthetic fishhook: φ(t) from the roll dynamics (eq. 2) ---------------------------------

def smooth_step(t, t0, t1):
    s = np.clip((t - t0) / (t1 - t0), 0, 1)
    return s * s * (3 - 2 * s)


def ay_inertial(t):
    """Fishhook-like lateral acceleration of the C.G. [m/s²]: +7, counter-steer to −7, back to 0."""
    return 7.0 * smooth_step(t, 1.0, 1.35) - 14.0 * smooth_step(t, 1.9, 2.5) + 7.0 * smooth_step(t, 5.5, 6.0)


@pytest.fixture(scope="module")
def truth():
    veh = rollmpc.VehicleParams.paper_equinox()
    J = veh.i_xx + veh.m_s * veh.h_r**2

    def rhs(t, x):
        # eq. 2 with the exact trigonometry: roll moment of a_y and of gravity about the roll axis
        phi, phid = x
        a = ay_inertial(t)
        return [phid, (veh.m_s * veh.h_r * (a * np.cos(phi) + G * np.sin(phi)) - veh.k_phi * phi - veh.b_phi * phid) / J]

    sol = solve_ivp(rhs, (0, 8.0), [0.0, 0.0], method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True,
                    max_step=0.005)
    return veh, sol


def sensors(truth, rate, noise, seed=0, u=22.0):
    veh, sol = truth
    t = np.arange(0, 8.0, 1 / rate)
    phi, phid = sol.sol(t)
    a_in = ay_inertial(t)
    rng = np.random.default_rng(seed)
    n = len(t)
    z = (lambda s: rng.normal(0, s, n)) if noise else (lambda s: np.zeros(n))
    bias = 0.05 * DEG if noise else 0.0
    return dict(
        t=t, phi=phi,
        roll_rate=phid + z(0.1 * DEG) + bias,                 # 0.1°/s white, 0.05°/s bias
        a_y=a_in + G * np.sin(phi) + z(0.05),                 # accelerometer with gravity, 0.05 m/s²
        yaw_rate=a_in / u + z(0.1 * DEG),                     # steady turning: a_y = r·u, 0.1°/s noise
        v_dot=z(0.05),                                        # GPS-derived v̇, 0.05 m/s² noise
        u=u,
    )


def run_estimator(veh, tune, s, rate):
    est = rollmpc.RollEstimator(veh, tune)
    out = np.empty(len(s["t"]))
    for k in range(len(s["t"])):
        out[k] = est.update(1 / rate, s["roll_rate"][k], s["a_y"][k], s["yaw_rate"][k], s["u"], 0.0, 0.0, s["v_dot"][k])
    return out


@pytest.mark.parametrize("rate", [100, 1000])
@pytest.mark.parametrize("seed", [0, 1])
def test_accuracy_on_a_synthetic_fishhook(truth, rate, seed):
    """Noisy sensors: RMS error ≤ 0.3°, peak ≤ 1.0° (issue 3). The window N_a is 0.5 s."""
    veh, _ = truth
    tune = rollmpc.EstimatorTuning.paper_simulation().replace(n_a=int(0.5 * rate))
    s = sensors(truth, rate, noise=True, seed=seed)
    err = (run_estimator(veh, tune, s, rate) - s["phi"]) / DEG
    assert np.max(np.abs(s["phi"])) / DEG > 4.0     # a real roll excursion
    assert np.sqrt(np.mean(err**2)) <= 0.3, np.sqrt(np.mean(err**2))
    assert np.max(np.abs(err)) <= 1.0, np.max(np.abs(err))


def test_rate_invariance(truth):
    """The same signals at 100 Hz and 1 kHz (same 0.5 s window) agree within 0.1°."""
    veh, _ = truth
    base = rollmpc.EstimatorTuning.paper_simulation()
    est = {}
    for rate in (100, 1000):
        s = sensors(truth, rate, noise=False)
        est[rate] = run_estimator(veh, base.replace(n_a=int(0.5 * rate)), s, rate)
    diff = est[100] - est[1000][::10]
    assert np.max(np.abs(diff)) / DEG <= 0.1, np.max(np.abs(diff)) / DEG


GOOD = dict(dt=0.01, roll_rate=0.01, a_y=2.0, yaw_rate=0.1, u=20.0, v=0.0, u_dot=0.0, v_dot=0.0)


@pytest.mark.parametrize("field", list(GOOD))
@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_bad_input_raises_and_changes_nothing(veh, est_tune, field, value):
    est = rollmpc.RollEstimator(veh, est_tune)
    for _ in range(5):
        est.update(**GOOD)
    before = (est.roll, est.phi_bar_s, est.phi_bar_hat, est.n_updates, est.gamma2)
    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        est.update(**(GOOD | {field: value}))
    assert (est.roll, est.phi_bar_s, est.phi_bar_hat, est.n_updates, est.gamma2) == before
    # and it carries on exactly as an estimator that never saw the bad sample
    ref = rollmpc.RollEstimator(veh, est_tune)
    for _ in range(6):
        ref.update(**GOOD)
    assert est.update(**GOOD) == ref.roll


@pytest.mark.parametrize("dt", [0.0, -0.01])
def test_non_positive_dt_raises(veh, est_tune, dt):
    est = rollmpc.RollEstimator(veh, est_tune)
    with pytest.raises(ValueError, match="dt"):
        est.update(**(GOOD | {"dt": dt}))
    assert est.n_updates == 0


def test_asin_argument_is_clipped_with_a_flag(veh, est_tune):
    est = rollmpc.RollEstimator(veh, est_tune)
    phi = est.update(0.01, 0.0, 30.0, 0.0, 20.0, 0.0, 0.0, 0.0)   # (a_y − v̇ − r u)/g = 3
    assert est.clipped and est.clip_count == 1
    assert np.isfinite(phi) and est.phi_s1 == pytest.approx(np.pi / 2)
    est.update(0.01, 0.0, 2.0, 0.0, 20.0, 0.0, 0.0, 0.0)
    assert not est.clipped and est.clip_count == 1


def test_reset_and_bad_tuning(veh, est_tune):
    est = rollmpc.RollEstimator(veh, est_tune)
    est.update(**GOOD)
    est.reset()
    assert est.n_updates == 0 and est.roll == 0.0
    for field, value in [("f1", 0.0), ("eta2", -1.0), ("gamma_u", 0.01), ("n_a", 1), ("xi", float("nan"))]:
        with pytest.raises(ValueError, match=rf"\b{field}\b"):
            est_tune.replace(**{field: value})
    e = rollmpc.EstimatorTuning.paper_experiment()
    assert (e.f1, e.f2, e.eta1, e.eta2) == (218.0, 165.0, 10.6, 52.0)
    s = rollmpc.EstimatorTuning.paper_simulation()
    assert (s.f1, s.f2, s.eta1, s.eta2) == (183.0, 152.0, 9.4, 38.5)
