"""Realistic sensors (mounting point, latency, differentiated velocity, drift, quantisation) and
what the estimator does with them. Tolerances are derived from the sensor's numbers, never from
the estimator's output."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import rollmpc
from rollmpc.sensors import DEG, SensorParams, Sensors

G = 9.81


def truth(t=0.0, **kw):
    base = dict(t=t, a_x=0.0, a_y=0.0, yaw_rate=0.0, roll=0.0, roll_rate=0.0, u=20.0, v=0.0, u_dot=0.0, v_dot=0.0,
                roll_accel=0.0, yaw_accel=0.0)
    base.update(kw)
    return base


def test_presets_are_named_and_perfect_is_the_first_waves():
    assert SensorParams.perfect().replace(name="custom") == SensorParams()
    for name in ("perfect", "rt", "consumer"):
        assert SensorParams.preset(name).name == name
    assert SensorParams.consumer().imu_height == 0.4
    with pytest.raises(ValueError, match="unknown sensor preset 'cheap'"):
        SensorParams.preset("cheap")
    with pytest.raises(ValueError, match="gps_latency"):
        SensorParams(gps_latency=-0.1)


def test_accelerometer_feels_the_lever_arms():
    """A point h above the roll axis and x ahead of the C.G.: a_y·cos φ + x·ṙ·cos φ − h·φ̈ + g·sin φ,
    exactly (noise and biases off)."""
    p = SensorParams.consumer().noiseless()
    s = Sensors(p)
    tr = truth(a_y=5.0, roll=0.06, roll_accel=2.0, yaw_accel=1.5, yaw_rate=0.4)
    m = s.imu(tr)
    want = (5.0 + p.imu_x * 1.5) * math.cos(0.06) - p.imu_height * 2.0 + G * math.sin(0.06)
    assert m["a_y"] == pytest.approx(want, abs=1e-12)
    assert m["a_x"] == pytest.approx(-p.imu_x * 0.4 ** 2, abs=1e-12)


def test_gps_is_late_and_its_derivative_follows_a_ramp():
    """Velocity ramp v = 0.5·t at 1 kHz truth, a 10 Hz GNSS 0.1 s late: the reported v is the
    truth of 0.1 s before (to one plant step), and the differentiated, smoothed v̇ converges to
    0.5 m/s² (first-order smoothing of a constant: exact after its transient)."""
    p = SensorParams.consumer().noiseless()
    s = Sensors(p)
    out = []
    for k in range(3001):
        t = k * 0.001
        tr = truth(t, v=0.5 * t, v_dot=0.5)
        s.observe(tr)
        if s.gps_due(t):
            out.append((t, s.gps(tr)))
    t, g = out[-1]
    assert g["v"] == pytest.approx(0.5 * (t - p.gps_latency), abs=0.5 * 0.001 + 1e-9)
    assert g["v_dot"] == pytest.approx(0.5, rel=1e-3)


def test_quantisation_and_drift():
    p = SensorParams.consumer()
    s = Sensors(p, seed=2)
    vals = [s.imu(truth(k * 0.01, a_y=1.0))["a_y"] for k in range(2000)]
    # every reading is a multiple of the LSB
    assert np.allclose(np.round(np.array(vals) / p.accel_lsb) * p.accel_lsb, vals, atol=1e-12)
    # the drift is a random walk: over 20 s its std is accel_drift·√20 ≈ 0.009 m/s²; the mean
    # stays within bias ± 5 such stds (and the white noise's share)
    assert abs(np.mean(vals) - 1.0 - p.accel_bias) < 5 * p.accel_drift * math.sqrt(20) + 0.01


def roll_reference(veh, t_end=3.0, dt=0.001):
    """An independent roll simulation (scipy): the sprung mass of the model's roll equation,
    (I_xx + m_s h_R²)·φ̈ + b_φ·φ̇ + (k_φ − m_s g h_R)·φ = m_s·h_R·a_y, for a lateral acceleration
    that rises to 6 m/s² in 0.3 s and holds, in a steady turn (v̇ = 0, r·u = a_y)."""
    hr = veh.h_cg - veh.h_roll_axis
    inertia = veh.i_xx + veh.m_s * hr * hr

    def a_y(t):
        return 6.0 * min(max((t - 0.5) / 0.3, 0.0), 1.0)

    def f(t, x):
        phi, phid = x
        return [phid, (veh.m_s * hr * a_y(t) - veh.b_phi * phid - (veh.k_phi - veh.m_s * G * hr) * phi) / inertia]

    ts = np.arange(0.0, t_end, dt)
    sol = solve_ivp(f, (0, t_end), [0.0, 0.0], t_eval=ts, rtol=1e-10, atol=1e-12, max_step=dt)
    phi, phid = sol.y
    phidd = np.array([f(t, x)[1] for t, x in zip(ts, sol.y.T)])
    return ts, np.array([a_y(t) for t in ts]), phi, phid, phidd


def test_lever_arm_is_compensated_against_a_scipy_roll_simulation(veh):
    """An accelerometer h = 0.4 m above the roll axis reads −h·φ̈ more (up to 0.4·max|φ̈| ≈ 0.5
    m/s² here, 3° through eq. 1). Told imu_height = h, the estimator removes at least two
    thirds of the extra error the mounting causes over an accelerometer on the axis; the
    accelerometer on the axis stays within 0.5° of the scipy truth in this transient."""
    ts, ay, phi, phid, phidd = roll_reference(veh)
    h = 0.4

    def run(mount, told):
        est = rollmpc.RollEstimator(veh, rollmpc.EstimatorTuning.paper_simulation().replace(imu_height=told))
        errs = []
        for k in range(0, len(ts), 10):      # 100 Hz IMU
            meas = ay[k] * math.cos(phi[k]) - mount * phidd[k] + G * math.sin(phi[k])
            e = est.update(0.01, phid[k], meas, ay[k] / 20.0, 20.0, 0.0, 0.0, 0.0)
            errs.append(e - phi[k])
        return np.max(np.abs(errs))

    on_axis, told, blind = run(0.0, 0.0), run(h, h), run(h, 0.0)
    assert on_axis < 0.5 * DEG, on_axis / DEG
    assert blind > on_axis + 0.2 * DEG     # the mounting matters in this transient
    assert told - on_axis < (blind - on_axis) / 3, (on_axis / DEG, told / DEG, blind / DEG)


def test_blend_engages_in_a_transient_and_rests_in_steady_driving(veh):
    """Γ₂ (eq. 4) passes its mid-point within the 0.5 s window of a 0.3 s rise of a_y to 6 m/s²
    and returns to Γ_l when a_y is steady."""
    tune = rollmpc.EstimatorTuning.paper_simulation()
    est = rollmpc.RollEstimator(veh, tune)
    ts, ay, phi, phid, phidd = roll_reference(veh, t_end=4.0)
    g2 = []
    for k in range(0, len(ts), 10):
        est.update(0.01, phid[k], ay[k] + G * math.sin(phi[k]), ay[k] / 20.0, 20.0, 0.0, 0.0, 0.0)
        g2.append(est.gamma2)
    g2 = np.array(g2)
    mid = 0.5 * (tune.gamma_u + tune.gamma_l)
    assert g2[int(0.5 / 0.01):int(1.3 / 0.01)].max() > mid
    assert g2[-1] == pytest.approx(tune.gamma_l, abs=0.01)


def test_roll_gyro_bias_does_not_make_the_observer_drift(veh):
    """Straight driving, 0.3°/s roll-gyro bias (an ESC sensor's) for 60 s: the estimate stays
    bounded near b·(1/η₂ + b_φ/k_φ) — below 0.1° — instead of integrating 18°."""
    est = rollmpc.RollEstimator(veh, rollmpc.EstimatorTuning.paper_simulation())
    b = 0.3 * DEG
    for _ in range(6000):
        phi = est.update(0.01, b, 0.0, 0.0, 20.0, 0.0, 0.0, 0.0)
    assert abs(phi) < 0.1 * DEG, phi / DEG


def test_low_speed_is_reported_degraded_not_silently_wrong(veh):
    """Below min_speed the estimator uses eq. 3 alone and says so; a noisy v̇ at walking pace
    (here 2 m/s² of GPS noise) does not move the estimate (eq. 1 would give 12°)."""
    est = rollmpc.RollEstimator(veh, rollmpc.EstimatorTuning.paper_simulation())
    rng = np.random.default_rng(0)
    for _ in range(200):
        phi = est.update(0.01, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, float(rng.normal(0, 2.0)))
    assert "low_speed" in est.degraded
    assert abs(phi) < 0.01 * DEG
