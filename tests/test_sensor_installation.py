"""Realistic sensors (mounting point, latency, differentiated velocity, drift, quantisation) and
what the estimator does with them. Tolerances are derived from the sensor's numbers, never from
the estimator's output."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import rollmpc
from rollmpc.loop.sensors import DEG, SensorParams, Sensors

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


def _estimate_through(veh, sp, seed=0, t_end=5.0):
    """The scipy roll reference (a 0.3 s rise to a steady 6 m/s² turn at 20 m/s, 5 s) sampled by
    `Sensors(sp)` at 1 kHz truth, the estimator told the installation (for_sensors); returns
    (t, estimate − truth) at the IMU samples."""
    ts, ay, phi, phid, phidd = roll_reference(veh, t_end=t_end)
    u = 20.0
    tune = rollmpc.EstimatorTuning.paper_simulation().for_sensors(veh, sp)
    est = rollmpc.RollEstimator(veh, tune)
    s = Sensors(sp, seed=seed)
    r_prev, gps, t_last, out = 0.0, None, 0.0, []
    for k, t in enumerate(ts):
        r = ay[k] / u
        tr = truth(t, a_y=ay[k], roll=phi[k], roll_rate=phid[k], roll_accel=phidd[k], yaw_rate=r,
                   yaw_accel=(r - r_prev) / 0.001 if k else 0.0, u=u)
        r_prev = r
        s.observe(tr)
        if s.gps_due(t) or gps is None:
            gps = s.gps(tr)
        if s.imu_due(t):
            m = s.imu(tr)
            e = est.update(max(t - t_last, 0.01) if k else 0.01, m["roll_rate"], m["a_y"], m["yaw_rate"],
                           gps["u"], gps["v"], gps["u_dot"], gps["v_dot"])
            t_last = t
            out.append((t, e - phi[k]))
    t, err = np.array(out).T
    return t, err, tune


def _one(name):
    """The consumer installation with only `name` of its imperfections (the rest exact)."""
    full = SensorParams.consumer()
    exact = full.noiseless().replace(imu_height=0.0, imu_x=0.0, gps_latency=0.0, gps_rate_hz=100.0,
                                     velocity_rate_source="ins")
    groups = {
        "accel_bias": dict(accel_bias=full.accel_bias),
        "yaw_rate_bias": dict(yaw_rate_bias=full.yaw_rate_bias),
        "roll_rate_bias": dict(roll_rate_bias=full.roll_rate_bias),
        "mounting": dict(imu_height=full.imu_height, imu_x=full.imu_x),
        "late_differentiated_gps": dict(gps_latency=full.gps_latency, gps_rate_hz=full.gps_rate_hz,
                                        velocity_rate_source="differentiated", velocity_rate_tau=full.velocity_rate_tau),
        "quantisation": dict(accel_lsb=full.accel_lsb, gyro_lsb=full.gyro_lsb, velocity_lsb=full.velocity_lsb),
    }
    return exact.replace(**groups[name])


def _steady_bound(veh, sp, tune):
    """The steady error each imperfection can cause through eq. 1 (weight 1 − Γ_l) and eq. 3
    (weight Γ_l) in a steady turn, from the sensor's numbers: a_y bias b_a → b_a/g and
    (m_s·h_R/k_φ)·b_a; yaw-gyro bias b_r → u·b_r/g through r·u; roll-gyro bias b_p → b_p/η₂ +
    (b_φ/k_φ)·b_p; LSBs → half an LSB through the same paths. Mounting and GPS lag cause none
    once the turn is steady."""
    g1 = 1.0 - tune.gamma_l
    ks2 = veh.m_s * (veh.h_cg - veh.h_roll_axis) / veh.k_phi
    ba = sp.accel_bias + 0.5 * sp.accel_lsb
    bias = g1 * (ba / G + 20.0 * (sp.yaw_rate_bias + 0.5 * sp.gyro_lsb) / G) + tune.gamma_l * ks2 * ba
    bp = sp.roll_rate_bias + 0.5 * sp.gyro_lsb
    bias += bp / tune.eta2 + veh.b_phi / veh.k_phi * bp
    return bias


@pytest.mark.parametrize("name", ["accel_bias", "yaw_rate_bias", "roll_rate_bias", "mounting",
                                  "late_differentiated_gps", "quantisation"])
def test_each_imperfection_alone_against_the_scipy_roll(veh, name):
    """Steady part of the turn (t ≥ 4 s, 3 s after the rise: the roll mode has settled): the error stays within the bound the sensor's own
    numbers give (`_steady_bound`) plus 0.03° for the reference's sampling and the roll mode's last ~1 %; in the transient
    within 1.5° (the consumer target's max error)."""
    sp = _one(name)
    t, err, tune = _estimate_through(veh, sp)
    steady = np.abs(err[t >= 4.0]).max()
    assert steady <= _steady_bound(veh, sp, tune) + 0.03 * DEG, (name, steady / DEG, _steady_bound(veh, sp, tune) / DEG)
    assert np.abs(err).max() <= 1.5 * DEG, (name, np.abs(err).max() / DEG)


def test_all_imperfections_together_against_the_scipy_roll(veh):
    """The whole consumer installation, noise included: the steady error within the sum of the
    bounds plus three standard deviations of the noise through eq. 1 (σ_a/g·(1 − Γ_l)) and eq. 3,
    and the transient within 1.5°."""
    sp = SensorParams.consumer()
    t, err, tune = _estimate_through(veh, sp, seed=3)
    ks2 = veh.m_s * (veh.h_cg - veh.h_roll_axis) / veh.k_phi
    noise = 3 * ((1 - tune.gamma_l) * sp.accel_noise / G + tune.gamma_l * ks2 * sp.accel_noise
                 + sp.roll_rate_noise / tune.eta2)
    drift = (1 - tune.gamma_l) * sp.accel_drift * math.sqrt(5.0) / G + tune.gamma_l * ks2 * sp.accel_drift * math.sqrt(5.0)
    bound = _steady_bound(veh, sp, tune) + noise + 3 * drift + 0.02 * DEG
    assert np.abs(err[t >= 4.0]).max() <= bound, (np.abs(err[t >= 4.0]).max() / DEG, bound / DEG)
    assert np.abs(err).max() <= 1.5 * DEG
