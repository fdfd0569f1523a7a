"""A car built unlike the controller's model (docs/theory.md, "Roll estimate on a car unlike its
model"): the CommonRoad multibody vans and saloons beside our plant, the roll estimate in the
closed loop, the observer's gate for a gyro that fails."""
import math
import re
from pathlib import Path

import numpy as np
import pytest

import rollmpc
from rollmpc.studies.maneuvers import DEG, MPH, Fishhook
from rollmpc.params import EstimatorTuning, VehicleParams
from rollmpc.loop.sensors import SensorParams
from rollmpc.studies import validation as va
from rollmpc.loop.simulate import simulate

pytest.importorskip("vehiclemodels")
from rollmpc.plants.commonroad import CommonRoadVehicle  # noqa: E402

import estimator_table  # noqa: E402

pytestmark = pytest.mark.xdist_group("own_car")

# the targets for the estimate, controller on, estimator in the loop [deg]: RMS, max
TARGETS = {"rt": (0.5, 1.5), "consumer": (0.8, 2.5)}


@pytest.mark.slow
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


THEORY = Path(__file__).resolve().parent.parent / "docs" / "theory.md"


def _estimator_table() -> dict:
    """docs/theory.md's table of `python tools/estimator_table.py`: (plant, sensors) → the
    budget column's printed RMS, max and peak RI."""
    out = {}
    for line in THEORY.read_text().splitlines():
        m = re.match(r"^\| (\S+) \d+(?:\.\d+)? mph \| `(\w+)` \| [^|]+ \| [^|]+ \| (\d+\.\d+) / (\d+\.\d+) \| (\d+\.\d+)", line)
        if m:
            out[(m.group(1), m.group(2))] = m.group(3, 4, 5)
    return out


@pytest.fixture(scope="module")
def swa():
    return {p: va.swa_03g(p) for p, _ in estimator_table.CASES}


@pytest.mark.slow
@pytest.mark.parametrize("sensors", ["rt", "consumer"])
@pytest.mark.parametrize("plant,mph", estimator_table.CASES)
def test_estimate_meets_its_targets_on_every_kind_of_car(swa, plant, mph, sensors):
    """The fishhook at 6.5 × each plant's SWA_0.3g (50 mph on our Equinox, the BMW and the
    Escort, 32 mph on the Vanagon), the default controller, the estimator in the loop with
    `for_sensors`' gain: the estimate within the targets (`rt` ≤ 0.5° RMS and 1.5° max;
    `consumer` 0.8° and 2.5°), no two-inch lift, and the figures docs/theory.md's table prints
    (`python tools/estimator_table.py`), at their printed precision. (The Escort with `consumer`
    sensors lifted two inches while the MPC got the GNSS's velocity 0.1 s late at 10 Hz; with the
    estimator's v̂ it holds.)"""
    _, _, _, _, rms, peak, ri, lift = estimator_table.one((plant, mph, sensors, "budget", swa[plant]))
    lim_rms, lim_max = TARGETS[sensors]
    assert rms <= lim_rms and peak <= lim_max, (plant, sensors, rms, peak)
    assert not lift
    doc_rms, doc_max, doc_ri = _estimator_table()[(plant, sensors)]
    for value, printed in ((rms, doc_rms), (peak, doc_max), (ri, doc_ri)):
        assert abs(value - float(printed)) <= 0.005 + 1e-9, (plant, sensors, value, printed)


def _steady_turn_with_gyro(tune, veh, fault):
    """A steady 6 m/s² left turn at 20 m/s fed straight to the estimator (exact signals, the roll
    eq. 3 gives), then from t = 2 s the roll-rate gyro `fault`: ("stuck", value) or ("bias",
    value) — in the steady turn the true rate is 0, so both read `value`."""
    est = rollmpc.RollEstimator(veh, tune)
    phi = veh.m_s * veh.h_r * 6.0 / (veh.k_phi - veh.m_s * 9.81 * veh.h_r)
    a_meas = 6.0 + 9.81 * math.sin(phi)
    out = []
    for k in range(600):
        t = 0.01 * k
        p = fault[1] if t >= 2.0 else 0.0
        est.update(0.01, p, a_meas, 6.0 / 20.0, 20.0, 0.0, 0.0, 0.0, 0.0, False)
        out.append((t, est.roll - phi, est.eta2_now))
    return np.array(out).T


def _rt_tuning():
    veh = VehicleParams.paper_equinox()
    return veh, EstimatorTuning.paper_simulation().for_sensors(veh, SensorParams.rt())


@pytest.mark.parametrize("bias_deg_s, max_deg", [(-1.0, 1.8), (-3.0, 1.8), (-10.0, 3.0)])
def test_a_gyro_bias_against_the_turn_opens_the_gate(bias_deg_s, max_deg):
    """`rt`'s slow observer gain (0.56 1/s) alone would leave a bias b as b/η₂ (1.8° per °/s).
    A bias that takes the estimate below the stationary value (less roll than eq. 3 explains)
    opens the gate between 0.7° and 1.5°: the error stays below 1.8° for 1 and 3 °/s (measured 1.15°
    and 1.76°), below 3° for 10 °/s (2.8°; 18° without the gate), the gain
    rose above the tuning's; before the fault the estimate is exact with the tuning's gain."""
    veh, tune = _rt_tuning()
    assert tune.eta2 < 1.0
    t, err, eta = _steady_turn_with_gyro(tune, veh, ("bias", bias_deg_s * DEG))
    assert np.all(eta[t < 2.0] == tune.eta2) and np.abs(err[t < 2.0]).max() < 0.01 * DEG
    assert eta.max() > 3.0
    assert np.abs(err).max() < max_deg * DEG, np.abs(err).max() / DEG
    assert abs(bias_deg_s) * DEG / tune.eta2 * (1 - math.exp(-4.0 * tune.eta2)) > np.abs(err).max()


@pytest.mark.parametrize("bias_deg_s, max_deg", [(1.0, 1.9), (3.0, 4.5), (10.0, 7.0)])
def test_more_roll_than_the_model_is_left_to_the_gyro_up_to_the_wide_gate(bias_deg_s, max_deg):
    """The other direction: a gyro that says more roll than eq. 3, on the turn's side, is what a
    car softer than its model or on two wheels shows, so the gate opens only between 3° and 6°
    (the price, pinned here: a +1°/s bias leaves its b/η₂ = 1.8°, +3°/s up to 4.4°, +10°/s up to
    6.8°, settling below 4°; without the gate it would be 5.4° and 18°)."""
    veh, tune = _rt_tuning()
    t, err, eta = _steady_turn_with_gyro(tune, veh, ("bias", bias_deg_s * DEG))
    assert np.abs(err).max() < max_deg * DEG, np.abs(err).max() / DEG
    assert abs(err[-1]) < 4.0 * DEG


def test_a_stuck_gyro_is_caught_by_its_signal():
    """A roll-rate gyro stuck at 10°/s while the lateral acceleration ramps from 2 to 7 m/s²
    (over 2 s, 20 m/s): its reading repeats bit for bit, the tolerant update reports "roll_rate"
    within 0.2 s and runs the observer as without a gyro (the fast gain, no integration): the
    estimate stays within 0.5° of eq. 3's roll, where integrating the stuck reading at the slow
    gain would have drifted by degrees."""
    veh, tune = _rt_tuning()
    est = rollmpc.RollEstimator(veh, tune)
    ks = veh.m_s * veh.h_r / (veh.k_phi - veh.m_s * 9.81 * veh.h_r)
    flagged, worst = None, 0.0
    for k in range(400):
        t = 0.01 * k
        a = 2.0 + 5.0 * min(max(t - 1.0, 0.0) / 2.0, 1.0)
        phi = ks * a
        rate = 10 * DEG if t >= 1.0 else 0.0
        est.update(0.01, rate, a + 9.81 * math.sin(phi), a / 20.0, 20.0, 0.0, 0.0, 0.0, 0.0, False)
        if flagged is None and "roll_rate" in est.degraded:
            flagged = t
        if t >= 1.3:
            worst = max(worst, abs(est.roll - phi))
    assert flagged is not None and flagged - 1.0 <= 0.2, flagged
    assert est.eta2_now >= 38.5
    assert worst < 0.5 * DEG, worst / DEG


def test_paper_tuning_keeps_its_gain():
    """The paper's tuning (η₂ 38.5, the fast gain itself): the gate changes nothing."""
    veh = VehicleParams.paper_equinox()
    tune = EstimatorTuning.paper_simulation()
    t, err, eta = _steady_turn_with_gyro(tune, veh, ("stuck", 10 * DEG))
    assert np.all(eta == tune.eta2)


def _load_transfer_fit(spec, model, logs=(("step", 1),)):
    """λ of the load-transfer output from identification logs (default a step steer; rt, the
    log's true roll and RI) with the model's k_φ, b_φ, h_R, l_s, and the RMS error of eq. 16, the
    suspension's share and the blend against the true RI over the logs' linear range."""
    from rollmpc.studies import identify as idf
    ys, es, ss = [], [], []
    for i, (kind, d) in enumerate(logs):
        r, _ = idf.record(kind, spec, "rt", i + 1, direction=d)
        m = np.abs(r.a_y) <= idf.AY_LIMIT
        hr, ks = model.h_r, 2.0 / (model.m_s * 9.81 * model.l_s)
        ys.append(r.ri_true[m])
        es.append(2 * hr / model.l_s * (r.a_y[m] / 9.81 + r.roll[m]))
        ss.append(ks * (model.k_phi * r.roll[m] + model.b_phi * r.roll_rate[m]))
    y, e, s = (np.concatenate(x) for x in (ys, es, ss))
    lam = float((e - s) @ (y - s) / ((e - s) @ (e - s)))
    rms = [float(np.sqrt(np.mean((y - z) ** 2))) for z in (e, s, lam * e + (1 - lam) * s)]
    return lam, rms


@pytest.mark.slow
@pytest.mark.parametrize("which", ["ours", "multibody"])
def test_the_true_ri_is_the_load_transfer_not_eq16(which):
    """Physics: on our plant and on the paper's car rebuilt as a multibody model (spec sheet's
    numbers), the true RI of identification logs is λ·(eq. 16) + (1 − λ)·(the suspension's share)
    with one λ (roll centres and unsprung masses: 0.1–0.3), to 0.005 RMS and at least 5× nearer
    than eq. 16, which leads the true RI in every transient (a step steer's log; docs/theory.md
    "Roll-over index" has these and the sweep's)."""
    spec = va.plant_spec("equinox") if which == "ours" else CommonRoadVehicle(4)
    lam, (eq16, springs, blend) = _load_transfer_fit(spec, VehicleParams.paper_equinox())
    assert 0.1 < lam < 0.3, lam
    assert blend < 0.005 and blend * 5 < eq16 and blend <= springs, (eq16, springs, blend)


@pytest.mark.slow
def test_the_paper_car_in_a_multibody_model_holds_with_its_fitted_model():
    """The issue's prediction case: the paper's car rebuilt in CommonRoad's equations, 50 mph
    fishhook, default controller. With the spec sheet (Table 1) and eq. 16 one wheel stays lifted
    over a second, with the spec sheet's own λ a quarter of one; with the model fitted from the car's own logs (as docs/validation.md's table prints
    it: the matrix's own identification; the tutorial's test runs that workflow on the Vanagon;
    its λ among the fields, so the output is the car's load transfer) no wheel lifts 0.1 s, the
    peak RI is the matrix row's within 0.02, and the yaw rate keeps within 25 % of the
    uncontrolled car's."""
    from validation_doc import cell_rows, fitted_fields
    spec = CommonRoadVehicle(4)
    swa = va.swa_03g("commonroad_paper_equinox", spec)
    fields = fitted_fields("commonroad_paper_equinox")
    assert 0.05 < fields["ri_direct_share"] < 0.4, fields
    fitted = spec.prediction_params().replace(**fields)
    rows = {}
    for name, ctl, model in (("off", "off", None), ("spec", "default", spec.prediction_params()),
                             ("spec eq16", "default", spec.prediction_params().replace(ri_direct_share=1.0)),
                             ("fitted", "default", fitted)):
        rows[name] = va.run_cell(va.Cell(plant="commonroad_paper_equinox", maneuver="fishhook", speed_mph=50.0,
                                         controller=ctl, swa_rad=swa, spec=spec, model=model))
    assert rows["off"]["two_inch_lift"]
    # eq. 16 (λ = 1) lets a wheel stay up over a second; the spec sheet's own geometry's λ
    # (the default, 0.22) holds it to a quarter of one
    assert rows["spec eq16"]["lifted_wheel_s"] > 1.0, rows["spec eq16"]
    assert 0.0 < rows["spec"]["lifted_wheel_s"] < 0.3 and not rows["spec"]["two_inch_lift"], rows["spec"]
    f = rows["fitted"]
    assert not f["two_inch_lift"] and not f["spin"] and f["lifted_wheel_s"] < 0.1, f
    assert f["peak_abs_yaw_rate"] > 0.75 * rows["off"]["peak_abs_yaw_rate"], f
    doc = next(r for r in cell_rows() if r["plant"] == "commonroad_paper_equinox" and r["maneuver"] == "fishhook"
               and r["mph"] == "50" and r["controller"] == "default [fitted]")
    assert abs(f["peak_abs_ri_true"] - float(doc["peak RI"])) < 0.02, (f, doc)


def test_derived_direct_share_is_the_geometry_and_near_the_fitted_one():
    """λ from a model's own geometry (VehicleParams.derived_direct_share): the formula written
    again here (1e-12), the paper's car 0.22, and within 0.05 of the λ the matrix's
    identification fits from each plant's logs with the true RI (docs/validation.md's fitted
    table) on all 15 plants; the derived models carry it."""
    g = 9.81
    v = VehicleParams.paper_equinox()
    h_r = v.h_cg - v.h_roll_axis
    direct = v.m_s * v.h_roll_axis + (v.m - v.m_s) * v.r_e
    susp = v.m_s * h_r / (1.0 - v.m_s * g * h_r / v.k_phi)
    assert v.derived_direct_share() == pytest.approx(direct / (direct + susp), abs=1e-12)
    assert 0.21 < v.ri_direct_share == v.derived_direct_share() < 0.23
    doc = (Path(__file__).resolve().parents[1] / "docs" / "validation.md").read_text()
    table = doc[doc.index("| plant | c_alpha_f"):].split("\n\n")[0].splitlines()[2:]
    header = doc[doc.index("| plant | c_alpha_f"):].splitlines()[0].split(" | ")
    col = header.index("ri_direct_share")
    assert len(table) == 15
    for row in table:
        cells = [c.strip() for c in row.strip("|").split("|")]
        fitted = float(cells[col].split("→")[1])
        derived = va.plant_spec(cells[0]).prediction_params()
        assert derived.ri_direct_share == pytest.approx(derived.derived_direct_share(), abs=1e-15)
        assert abs(derived.ri_direct_share - fitted) <= 0.05, (cells[0], derived.ri_direct_share, fitted)
