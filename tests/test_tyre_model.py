"""The brush tyre of the prediction model and the affine model built on it, against an
independent numpy/scipy reference (docs/theory.md, "Tyre model of the prediction")."""
import numpy as np
import pytest
from scipy.linalg import expm

import rollmpc

G = 9.81


@pytest.fixture
def tune():
    """The brush tyre option (the default tuning keeps the paper's linear tyre), with eq. 16 as the
    output: the reference below builds eq. 16's row (the tuning's output row on top of it,
    `mpc::ri_output_row`, is checked by test_mpc's rollout and test_qp's reference)."""
    return rollmpc.MpcTuning.paper_simulation().replace(tyre_model="brush", ri_output="eq16")


def brush(c, fmax, a):
    """Fiala brush: C·α − C²|α|α/(3F) + C³α³/(27F²) up to 3F/C, F beyond (written as the
    textbook polynomial, not the project's factored form)."""
    a_sl = 3 * fmax / c
    if abs(a) >= a_sl:
        return fmax * np.sign(a)
    return c * a - c * c * abs(a) * a / (3 * fmax) + c ** 3 * a ** 3 / (27 * fmax * fmax)


def reference_affine(veh, tune, u, v, r, steer, af, ar, steer_rate):
    """E ẋ = A x + B u + d rebuilt from the equations of motion with each axle force replaced by
    its tangent line at (af, ar); discretised by scipy's expm of the augmented matrix."""
    L = veh.l_f + veh.l_r
    fz = (veh.m * G * veh.l_r / L, veh.m * G * veh.l_f / L)
    lines = []
    for c, f, a in ((veh.c_alpha_f, fz[0] * tune.mu, af), (veh.c_alpha_r, fz[1] * tune.mu, ar)):
        h = 1e-7
        slope = (brush(c, f, a + h) - brush(c, f, a - h)) / (2 * h)
        lines.append((slope, brush(c, f, a) - slope * a))
    (cf, df), (cr, dr) = lines
    # a saturated axle has slope 0, which VehicleParams rejects: 1e-9 N/rad is numerically 0 here
    E, A, B, C = rollmpc.continuous_model(veh.replace(c_alpha_f=max(cf, 1e-9), c_alpha_r=max(cr, 1e-9)), u, v, r, steer)
    cs = np.cos(steer)
    hr = veh.h_cg - veh.h_roll_axis
    fy = df * cs + dr
    d = np.array([df * veh.l_f * cs - dr * veh.l_r, fy / veh.m, steer_rate, 0.0, fy * veh.m_s * hr / veh.m, 0.0])
    Ei = np.linalg.inv(E)
    M = np.zeros((12, 12))
    M[:6, :6] = Ei @ A
    M[:6, 6:11] = Ei @ B
    M[:6, 11] = Ei @ d
    X = expm(M * tune.ts)
    y0 = 2 * hr / (veh.m * veh.l_s * G) * fy
    return X[:6, :6], X[:6, 6:11], C, X[:6, 11], y0


@pytest.mark.parametrize("af,ar,rate", [(0.0, 0.0, 0.0), (0.04, 0.01, 0.3), (-0.12, -0.05, -0.8), (0.3, 0.2, 0.0)])
def test_affine_model_matches_the_reference(veh, tune, af, ar, rate):
    got = rollmpc.affine_prediction_model(veh, tune, 21.0, -0.4, 0.5, 0.1, af, ar, steer_rate=rate)
    want = reference_affine(veh, tune, 21.0, -0.4, 0.5, 0.1, af, ar, rate)
    # 1e-6 relative: the reference's slope is a central difference (h = 1e-7 rad)
    for g_, w_ in zip(got[:4], want[:4]):
        np.testing.assert_allclose(g_, w_, rtol=1e-6, atol=1e-9 * max(1.0, np.max(np.abs(w_))))
    assert got[4] == pytest.approx(want[4], rel=1e-6, abs=1e-12)


def test_brush_force_saturates_where_the_linear_tyre_does_not(veh, tune):
    """Past both axles' sliding slip (20°) the model's force is μ·F_z, a constant."""
    a = np.radians(20.0)
    *_, y_brush = rollmpc.affine_prediction_model(veh, tune, 22.0, 0.0, 0.0, a, a, a)
    *_, y_lin = rollmpc.affine_prediction_model(veh, tune.replace(tyre_model="linear"), 22.0, 0.0, 0.0, a, a, a)
    assert y_lin == 0.0
    L = veh.l_f + veh.l_r
    hr = veh.h_cg - veh.h_roll_axis
    # saturated axles: slope 0, so the whole force is in the offset
    want = 2 * hr / (veh.m * veh.l_s * G) * (veh.m * G * veh.l_r / L * np.cos(a) + veh.m * G * veh.l_f / L)
    assert y_brush == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("a_x", [-6.0, 0.0, 2.5])
def test_the_brush_ax_tyre_saturates_at_the_shifted_axle_loads(veh, tune, a_x):
    """Past the sliding slip the brush_ax axle gives μ times its load with m·a_x·h/L moved from
    the front to the rear (braking loads the front); "brush" ignores a_x (1e-9 relative)."""
    a = np.radians(20.0)
    ax = tune.replace(tyre_model="brush_ax")
    *_, y = rollmpc.affine_prediction_model(veh, ax, 22.0, 0.0, 0.0, a, a, a, a_x=a_x)
    *_, y_static = rollmpc.affine_prediction_model(veh, tune, 22.0, 0.0, 0.0, a, a, a, a_x=a_x)
    L = veh.l_f + veh.l_r
    hr = veh.h_cg - veh.h_roll_axis
    shift = veh.m * a_x * veh.h_cg / L
    f_front, f_rear = veh.m * G * veh.l_r / L - shift, veh.m * G * veh.l_f / L + shift
    want = 2 * hr / (veh.m * veh.l_s * G) * tune.mu * (f_front * np.cos(a) + f_rear)
    assert y == pytest.approx(want, rel=1e-9)
    static = 2 * hr / (veh.m * veh.l_s * G) * tune.mu * veh.m * G * (veh.l_r / L * np.cos(a) + veh.l_f / L)
    assert y_static == pytest.approx(static, rel=1e-9)


def test_bad_tyre_model_is_named():
    with pytest.raises(ValueError, match="tyre_model"):
        rollmpc.MpcTuning.paper_simulation().replace(tyre_model="magic")
    with pytest.raises(ValueError, match="friction_share_rear"):
        rollmpc.MpcTuning.paper_simulation().replace(friction_share_rear=1.5)


@pytest.mark.slow
def test_the_linear_tyre_is_where_the_horizon_over_predicts():
    """docs/theory.md §11, "Where the over-prediction comes from" (`python tools/prediction_gap.py
    equinox fishhook 50`): on our plant's 50 mph fishhook, while the default acts, its predicted
    |RI| at the horizon's end is above what the car then does by a median of 0.35 with the linear
    tyre (the first step only 0.07 above), and by 0.10 with the brush tyre; the steer preview
    changes it by less than 0.03. The model's own RI output map (rollcore's C·x₀ + y₀) at the
    plant's true state is 0.07 above it with the linear tyre — the first step's gap: λ·eq. 16
    reads the linear tyre's force at the true slip angles — and 0.015 with the brush. On the
    Escort (50 mph fishhook) the linear tyre's last step is 0.19 above and its output map at the
    true state within 0.02 of the car (the derived spring spacing); the brush's last step 0.25
    below, and the car lifts a wheel (peak true RI 1.0). Bounds: the printed medians ± 0.03."""
    from prediction_gap import gaps, replay, rollout_gaps
    from rollmpc.studies import validation as va
    base = va.tuning("default")
    lin_run = replay("equinox", "fishhook", 50.0, base)
    lin = gaps("equinox", "fishhook", 50.0, base, replayed=lin_run)
    brush = gaps("equinox", "fishhook", 50.0, base.replace(tyre_model="brush"))
    still = gaps("equinox", "fishhook", 50.0, base.replace(steer_preview=0.0))
    assert 0.32 < lin["last_median"] < 0.38 and 0.04 < lin["first_median"] < 0.10, lin
    assert 0.04 < lin["output_map_median"] < 0.10, lin
    assert 0.07 < brush["last_median"] < 0.13 and abs(brush["output_map_median"]) < 0.03, brush
    assert abs(still["last_median"] - lin["last_median"]) < 0.03, still
    # the gap is the model's, not the plan's (`--states`): the frozen model rolled out from the
    # true state with the torques the wheels got (motors plus brakes) ends the horizon +0.37 in
    # RI, +1.94° in roll, +0.21 rad/s in yaw rate above the car, within 0.03 of the MPC's own
    # RI prediction (+0.35)
    roll = rollout_gaps("equinox", "fishhook", 50.0, base, replayed=lin_run)
    assert 0.34 < roll["ri"] < 0.40 and 1.7 < roll["roll_deg"] < 2.2 and 0.18 < roll["yaw_rate"] < 0.24, roll
    assert abs(roll["ri"] - roll["mpc_ri"]) < 0.03, roll
    pytest.importorskip("vehiclemodels")
    esc_lin = gaps("commonroad_ford_escort", "fishhook", 50.0, base)
    esc_brush = gaps("commonroad_ford_escort", "fishhook", 50.0, base.replace(tyre_model="brush"))
    assert 0.16 < esc_lin["last_median"] < 0.22 and abs(esc_lin["output_map_median"]) < 0.02, esc_lin
    assert -0.28 < esc_brush["last_median"] < -0.22 and esc_brush["peak_true_ri"] > 0.99, esc_brush


def test_the_brush_fit_recovers_a_curve_and_its_reach():
    """rollmpc.studies.tyre_curve's least squares (tools/axle_curve.py's, identify's): points of a
    brush curve give back its C and μ, and the reach says how far up the curve the points went
    (the module's vectorised brush beside the textbook polynomial above)."""
    from rollmpc.studies.tyre_curve import brush as tool_brush, fit_brush
    c, fz, mu = 1.7e5, 7.5e3, 0.93
    alpha = np.linspace(-0.02, 0.09, 60)
    force = np.array([brush(c, mu * fz, a) for a in alpha])
    np.testing.assert_allclose(tool_brush(c, mu * fz, alpha), force, rtol=1e-12, atol=1e-9)
    f = fit_brush(alpha, force, fz, 1.2e5)
    assert f["c"] == pytest.approx(c, rel=1e-6) and f["mu"] == pytest.approx(mu, rel=1e-6) and f["rms"] < 1e-8
    assert f["reach"] == pytest.approx(0.09 / (3 * mu * fz / c), rel=1e-6)


@pytest.mark.slow
def test_with_the_cars_own_tyre_curve_our_plant_is_held_at_ri_max():
    """docs/theory.md §11, "With the car's own tyre curve" (`python tools/axle_curve.py equinox
    commonroad_bmw_320i --run`): our plant's SISM takes its front axle past the brush curve's
    saturation (reach > 1, μ 0.85–0.95 with the load transfer), the BMW lifts a wheel with its
    axles at most 0.7 of the way there and their initial slope 30-45 % above the derived C_α; with
    the brush on our plant's own curve the default holds the 50 mph fishhook at RI_max (0.75–0.85,
    the linear tyre 0.62)."""
    from axle_curve import axle_curves
    from rollmpc.studies import validation as va
    ours = axle_curves("equinox")
    assert ours["lift_t"] is None and ours["front"]["reach"] > 1.0 and 0.85 < ours["front"]["mu"] < 0.95, ours
    model = va.controller_model("equinox").replace(c_alpha_f=ours["front"]["c"], c_alpha_r=ours["rear"]["c"])
    tune = va.tuning("default").replace(tyre_model="brush", mu=0.5 * (ours["front"]["mu"] + ours["rear"]["mu"]))
    r = va.simulate_cell(va.Cell("equinox", "fishhook", 50.0, "default", va.swa_03g("equinox"), None, model), tune)
    assert 0.75 < np.max(np.abs(r.ri_true)) < 0.85 and not r.two_inch_lift
    pytest.importorskip("vehiclemodels")
    bmw = axle_curves("commonroad_bmw_320i")
    assert bmw["lift_t"] is not None
    for i, axle in enumerate(("front", "rear")):
        assert bmw[axle]["reach"] < 0.7 and 1.3 < bmw[axle]["c"] / bmw["c_derived"][i] < 1.45, bmw


@pytest.mark.slow
def test_the_disturbance_estimate_holds_the_paper_car_on_its_curve():
    """docs/theory.md §11, "The disturbance estimate": on the paper's car in the multibody
    equations with the brush on its own SISM curve the 50 mph fishhook's two-inch lift
    (`python tools/axle_curve.py commonroad_paper_equinox --run`) goes with
    `disturbance_gain = 0.3` (a wheel still up for a while, not two inches), and the MPC's own
    horizon-end RI is within 0.05 of the car's in median, against 0.13 or more below it
    without."""
    pytest.importorskip("vehiclemodels")
    from axle_curve import controller_for
    from prediction_gap import gaps, replay
    from rollmpc.studies import validation as va
    model, tune = controller_for("commonroad_paper_equinox", va.tuning("default"), True, [])
    rep = replay("commonroad_paper_equinox", "fishhook", 50.0, tune, model)
    without = gaps("commonroad_paper_equinox", "fishhook", 50.0, tune, model, rep)
    assert rep[1].two_inch_lift and without["last_median"] < -0.13, without
    est = tune.replace(disturbance_gain=0.3)
    rep = replay("commonroad_paper_equinox", "fishhook", 50.0, est, model)
    with_ = gaps("commonroad_paper_equinox", "fishhook", 50.0, est, model, rep)
    assert not rep[1].two_inch_lift, with_
    assert abs(with_["last_median"]) < 0.05, with_


@pytest.mark.slow
def test_each_axle_bounded_on_its_curve_keeps_the_escorts_rear_wheel_down():
    """docs/theory.md §11, "Each axle bounded, on the car's curve": with the brush on the Escort's
    own curve and the disturbance estimate, the whole car's bound holds its 45 mph J-turn near
    RI_max while the turn's braking lifts its inner rear wheel for about 2 s; each axle's bound with
    the measured a_x (what `rollmpc identify --curve` writes) keeps every wheel down, the whole car
    lower (0.68 against 0.83)."""
    pytest.importorskip("vehiclemodels")
    from axle_curve import controller_for
    from rollmpc.studies import validation as va
    plant = "commonroad_ford_escort"
    model, tune = controller_for(plant, va.tuning("default"), True, ["disturbance_gain=0.5"])
    out = {}
    for bound in ("car", "axle_measured"):
        r = va.simulate_cell(va.Cell(plant, "j_turn", 45.0, "default", va.swa_03g(plant), None, model),
                             tune.replace(ri_constraint=bound))
        out[bound] = (float(np.max(np.abs(r.ri_true))), va.lifted_s(r), bool(r.two_inch_lift))
    (ri_car, up_car, two_car), (ri_axle, up_axle, two_axle) = out["car"], out["axle_measured"]
    assert not two_car and not two_axle, out
    assert up_car > 1.0 and 0.75 < ri_car < 0.90, out
    assert up_axle < 0.1 and 0.60 < ri_axle < ri_car - 0.1, out
