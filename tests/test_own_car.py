"""A car built unlike the controller's model (docs/theory.md, "Roll estimate on a car unlike its
model"): the CommonRoad multibody vans and saloons beside our plant, the roll estimate in the
closed loop, the observer's gate for a gyro that fails."""
import math

import numpy as np
import pytest

import rollmpc
from rollmpc.experiments import sensing
from rollmpc.maneuvers import DEG, MPH, Fishhook, Sism
from rollmpc.params import EstimatorTuning, VehicleParams
from rollmpc.sensors import SensorParams
from rollmpc.simulate import simulate

pytest.importorskip("vehiclemodels")
from rollmpc.plants.commonroad import CommonRoadVehicle  # noqa: E402

pytestmark = pytest.mark.xdist_group("own_car")

# the targets for the estimate, controller on, estimator in the loop [deg]: RMS, max
TARGETS = {"rt": (0.5, 1.5), "consumer": (0.8, 2.5)}


def test_commonroad_reports_the_roll_axis_point():
    """The adapter's v, a_y are those of the body point on the roll axis below the sprung C.G.
    (as our plant's frame, and as the sensors' mounting is measured from): the roll of the van in
    a fishhook then follows eq. 3 with the published-derived model's own inertia term
    (I_xx + m_s·h_R²)/k_φ. A least-squares fit of the true roll on [a_y + g·φ, φ̇, φ̈] (no
    sensors) gives that coefficient within 15 % and the static one, m_s·h_R/k_φ, within 5 %;
    with the model's v, a_y (the sprung C.G.'s) the inertia coefficient came out as I_xx/k_φ
    alone, 64 % lower."""
    van = CommonRoadVehicle(3)
    veh = van.prediction_params()
    r = simulate(Fishhook(amplitude=6.5 * 16.1 * DEG, speed=30 * MPH), plant=van, controller=False)
    ok = np.max(r.lift, axis=1) < 1e-4             # all wheels down: eq. 3's domain
    phidd = np.gradient(r.roll_rate, r.t)
    a_meas = r.a_y * np.cos(r.roll) + 9.81 * np.sin(r.roll)
    a = np.column_stack([a_meas, r.roll_rate, phidd])[ok]
    c, *_ = np.linalg.lstsq(a, r.roll[ok], rcond=None)
    k_s2 = veh.m_s * veh.h_r / veh.k_phi
    k_i = (veh.i_xx + veh.m_s * veh.h_r ** 2) / veh.k_phi
    assert abs(c[0] / k_s2 - 1) < 0.05, (c, k_s2)
    assert abs(-c[2] / k_i - 1) < 0.15, (c, k_i)


def _fishhook(plant, speed_mph, swa_deg, sensors, seed=0):
    model = plant.prediction_params()
    return simulate(Fishhook(amplitude=6.5 * swa_deg * DEG, speed=speed_mph * MPH), plant=plant, controller=True,
                    controller_model=model, seed=seed, **sensing(sensors, EstimatorTuning.paper_simulation(), model))


def _errors(r):
    e = (r.roll_est - r.roll) / DEG
    return float(np.sqrt(np.mean(e ** 2))), float(np.max(np.abs(e)))


@pytest.mark.parametrize("sensors", ["rt", "consumer"])
@pytest.mark.parametrize("plant", ["equinox", "vw_vanagon", "bmw_320i"])
def test_estimate_meets_its_targets_on_every_kind_of_car(plant, sensors):
    """The 50 mph fishhook on our Equinox, 32 mph on the Vanagon, 50 mph on the BMW (each plant's
    SWA_0.3g at 50 mph, rounded), controller on, the estimator in the loop: the estimate within
    the targets (`rt` ≤ 0.5° RMS and 1.5° max; `consumer` 0.8° and 2.5°). With the paper's
    observer gain (η₂ 38.5 1/s) the Vanagon's `rt` estimate was 0.56°/2.6° and the consumer's
    0.49°/2.1°; on our plant 0.17°/0.75° and 0.21°/0.95°, which must not get worse by 0.05°."""
    spec, speed, swa = {"equinox": (rollmpc.PlantParams.paper_equinox(0.747), 50.0, 26.42),
                        "vw_vanagon": (CommonRoadVehicle(3), 32.0, 16.15),
                        "bmw_320i": (CommonRoadVehicle(2), 50.0, 16.11)}[plant]
    r = _fishhook(spec, speed, swa, sensors)
    rms, peak = _errors(r)
    lim_rms, lim_max = TARGETS[sensors]
    if plant == "equinox":
        lim_rms, lim_max = {"rt": (0.17 + 0.05, 0.75 + 0.05), "consumer": (0.21 + 0.05, 0.95 + 0.05)}[sensors]
    assert rms <= lim_rms and peak <= lim_max, (plant, sensors, rms, peak)
    assert not r.two_inch_lift and not r.rolled_over


def _steady_turn_with_gyro(tune, veh, fault):
    """A steady 6 m/s² turn at 20 m/s fed straight to the estimator (exact signals, the roll eq. 3
    gives), then from t = 2 s the roll-rate gyro `fault`: ("stuck", value) or ("bias", value)."""
    est = rollmpc.RollEstimator(veh, tune)
    phi = veh.m_s * veh.h_r * 6.0 / (veh.k_phi - veh.m_s * 9.81 * veh.h_r)
    a_meas = 6.0 + 9.81 * math.sin(phi)
    out = []
    for k in range(600):
        t = 0.01 * k
        # a stuck gyro reads its value, a biased one the true rate (0 in the steady turn) plus it
        p = fault[1] if t >= 2.0 else 0.0
        est.update(0.01, p, a_meas, 6.0 / 20.0, 20.0, 0.0, 0.0, 0.0, 0.0, False)
        out.append((t, est.roll - phi, est.eta2_now))
    return np.array(out).T


@pytest.mark.parametrize("fault, max_err_deg, min_eta", [(("stuck", 10 * DEG), 3.0, 10.0), (("bias", 1.0 * DEG), 1.5, 2.0)])
def test_a_failing_gyro_opens_the_gate(fault, max_err_deg, min_eta):
    """With `rt`'s slow observer gain (0.56 1/s) a roll-rate gyro stuck at 10°/s would integrate
    to 7.8° of error within a second and a 1°/s bias step would leave 1.8°; the gate (a
    low-passed |φ̄_s − φ̄̂| between 0.7° and 1.5°) raises η₂ toward the fast gain: the stuck gyro's
    error stays below 3° (measured 2.8°), the bias step's below 1.5° (1.15°). Before the fault
    the gain is the tuning's and the estimate exact. The gate cannot tell a failing gyro from a
    roll model's transient error by size, only by persistence: lower thresholds cost the
    Vanagon's healthy estimate (docs/theory.md, "Roll estimate on a car unlike its model")."""
    veh = VehicleParams.paper_equinox()
    tune = EstimatorTuning.paper_simulation().for_sensors(veh, SensorParams.rt())
    assert tune.eta2 < 1.0
    t, err, eta = _steady_turn_with_gyro(tune, veh, fault)
    assert np.all(eta[t < 2.0] == tune.eta2)
    assert np.abs(err[t < 2.0]).max() < 0.01 * DEG
    assert eta.max() > min_eta
    assert np.abs(err).max() < max_err_deg * DEG, np.abs(err).max() / DEG
    # the slow gain alone, for scale: the same fault without the gate, 4 s after it began
    loose = tune.eta2
    assert fault[1] / loose * (1 - math.exp(-loose * 4.0)) > np.abs(err).max()


def test_paper_tuning_keeps_its_gain():
    """The paper's tuning (η₂ 38.5, the fast gain itself): the gate changes nothing."""
    veh = VehicleParams.paper_equinox()
    tune = EstimatorTuning.paper_simulation()
    t, err, eta = _steady_turn_with_gyro(tune, veh, ("stuck", 10 * DEG))
    assert np.all(eta == tune.eta2)
