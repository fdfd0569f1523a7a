"""Sensors: seeded, at their own rates, with the stated noise and bias, gravity through roll."""
import math

import numpy as np
import pytest

from rollmpc.loop.sensors import DEG, SensorParams, Sensors

TRUTH = dict(a_x=0.5, a_y=4.0, yaw_rate=0.3, roll=0.05, roll_rate=0.1, u=20.0, v=-0.4, u_dot=0.2, v_dot=0.1)


def test_same_seed_same_samples_other_seed_other_samples():
    a, b, c = Sensors(seed=3), Sensors(seed=3), Sensors(seed=4)
    sa = [a.imu(TRUTH)["a_y"] for _ in range(10)]
    assert sa == [b.imu(TRUTH)["a_y"] for _ in range(10)]
    assert sa != [c.imu(TRUTH)["a_y"] for _ in range(10)]


def test_noise_bias_and_gravity_through_roll():
    p = SensorParams()
    s = Sensors(p, seed=1)
    ay = np.array([s.imu(TRUTH)["a_y"] for _ in range(20000)])
    expected = TRUTH["a_y"] * math.cos(TRUTH["roll"]) + 9.81 * math.sin(TRUTH["roll"]) + p.accel_bias
    assert np.mean(ay) == pytest.approx(expected, abs=4 * p.accel_noise / math.sqrt(len(ay)))
    assert np.std(ay) == pytest.approx(p.accel_noise, rel=0.05)
    rr = np.array([s.imu(TRUTH)["roll_rate"] for _ in range(20000)])
    assert np.mean(rr) - TRUTH["roll_rate"] == pytest.approx(0.05 * DEG, abs=0.01 * DEG)


def test_rates():
    s = Sensors(SensorParams(imu_rate_hz=200.0, gps_rate_hz=20.0))
    imu = gps = 0
    for k in range(1000):          # 1 s at 1 kHz
        t = k * 0.001
        if s.imu_due(t):
            s.imu(TRUTH)
            imu += 1
        if s.gps_due(t):
            s.gps(TRUTH)
            gps += 1
    assert (imu, gps) == (200, 20)


def test_noiseless_is_exact_and_bad_params_raise():
    s = Sensors(SensorParams().noiseless())
    g = s.gps(TRUTH)
    assert (g["u"], g["v"], g["v_dot"]) == (TRUTH["u"], TRUTH["v"], TRUTH["v_dot"])
    with pytest.raises(ValueError, match="imu_rate_hz"):
        SensorParams(imu_rate_hz=0.0)
    with pytest.raises(ValueError, match="accel_noise"):
        SensorParams(accel_noise=-1.0)
