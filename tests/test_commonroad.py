"""The CommonRoad multibody adapter (rollmpc.plants.commonroad): conventions, contact, verdicts."""
import math

import numpy as np
import pytest

pytest.importorskip("vehiclemodels")

from rollmpc.studies.maneuvers import MPH, Fishhook  # noqa: E402
from rollmpc.plants import PlantLike, PlantSpec  # noqa: E402
from rollmpc.plants.commonroad import CommonRoadVehicle  # noqa: E402
from rollmpc.loop.record import eq16  # noqa: E402
from rollmpc.loop.simulate import simulate  # noqa: E402

G = 9.81


# one worker for the module (its module-scoped fixtures computed once under pytest -n)
pytestmark = pytest.mark.xdist_group("commonroad")


@pytest.fixture(scope="module")
def van():
    return CommonRoadVehicle(3)


def test_protocol_and_static_equilibrium(van):
    assert isinstance(van, PlantSpec)
    pl = van.build(20.0, 0.001)
    assert isinstance(pl, PlantLike)
    tr = pl.truth()
    p = van.published()
    # at rest on the road the tyres carry the whole weight, left equal to right (0.5 % of m·g)
    assert sum(tr["fz"]) == pytest.approx(p.m * G, rel=5e-3)
    assert tr["fz"][0] == pytest.approx(tr["fz"][1], rel=1e-9)
    assert tr["ri"] == pytest.approx(0.0, abs=1e-9)


def test_left_turn_in_our_conventions(van):
    """A left steer gives r > 0, a_y > 0, the body rolls right (φ > 0), the right wheels are loaded
    (RI > 0): the ISO 8855 conventions of docs/theory.md §1, whatever the model's own."""
    pl = van.build(20.0, 0.001)
    for _ in range(1500):
        pl.set_inputs(math.radians(20.0))
        pl.step()
    tr = pl.truth()
    assert tr["yaw_rate"] > 0.1 and tr["a_y"] > 2.0
    assert tr["roll"] > 0.01 and tr["ri"] > 0.2
    assert tr["fz"][1] > tr["fz"][0] and tr["fz"][3] > tr["fz"][2]
    # steady turn: a_y ≈ u·r (within 5 %: the sideslip rate is small but not zero)
    assert tr["a_y"] == pytest.approx(tr["u"] * tr["yaw_rate"], rel=0.05)


def test_drive_torque_on_the_right_wheels_yaws_left(van):
    pl = van.build(20.0, 0.001)
    for _ in range(300):
        pl.set_inputs(0.0, (-500.0, 500.0, -500.0, 500.0))
        pl.step()
    assert pl.truth()["yaw_rate"] > 0.02


def test_uncontrolled_fishhook_lifts_two_inches_and_ends_the_run(van):
    r = simulate(Fishhook(amplitude=math.radians(6.5 * 16.1), speed=35 * MPH), plant=van, controller=False)
    assert r.ended == "two_inch_lift" and r.two_inch_lift
    assert not r.rolled_over   # the model has no tip-over: the verdict is the lift
    # a lifted wheel carries no load: no negative F_z ever reported
    assert np.all(r.fz >= 0.0)


def test_a_wheel_at_zero_speed_ends_the_run_as_non_finite(van):
    """The published model divides by each wheel centre's longitudinal speed, which it sets to zero
    where the centre moves backwards: a car yawing fast at low speed (a spin, seen in a validation
    run) ends the run with the verdict "non_finite" instead of raising ZeroDivisionError out of the
    simulation."""
    pl = van.build(20.0, 0.001)
    pl.s[3] = 1.0            # longitudinal speed [m/s]
    pl.s[5] = -5.0           # yaw rate [rad/s]: the front-left wheel centre moves backwards
    pl.step()
    assert pl.finished == "non_finite"
    assert math.isnan(pl.truth()["ri"])


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="vehicle"):
        CommonRoadVehicle(7)
    with pytest.raises(ValueError, match="steering_ratio"):
        CommonRoadVehicle(3, steering_ratio=float("nan"))
    with pytest.raises(ValueError, match="speed"):
        CommonRoadVehicle(3).build(-1.0, 0.001)


def test_controller_model_from_published_numbers(van):
    vp = van.prediction_params()
    p = van.published()
    assert vp.m == p.m and vp.l_f == p.a and vp.h_cg == p.h_s
    # the tyre's slope at static load: |p_ky1|·F_z per tyre in this MF version (γ = 0)
    fzf = p.m_s * G * p.b / (p.a + p.b) + p.m_uf * G
    assert vp.c_alpha_f == pytest.approx(abs(p.tire.p_ky1) * fzf, rel=1e-3)


@pytest.mark.parametrize("vehicle", [1, 2, 3])
def test_the_derived_spring_spacing_reads_the_cars_quasi_static_ri(vehicle):
    """l_s of the derived model (VehicleParams.derived_spring_spacing: eq. 16 equated with the
    whole car's moment balance) makes the model's RI output (λ·eq. 16 + (1 − λ)·2·(k_φ·φ +
    b_φ·φ̇)/(m_s·g·l_s), docs/theory.md "Roll-over index") at the car's true roll, roll rate and
    a_y read its true RI within 0.025 in a slow steer ramp (10°/s of handwheel at 50 mph, 2 ms steps) from RI 0.2 to
    0.8 on all three published cars; the mean track, which l_s was before, reads 0.03 to 0.06
    high there (the moment the suspension carries over m_s·g leaves out the unsprung masses')."""
    spec = CommonRoadVehicle(vehicle)
    model = spec.prediction_params()
    p = spec.published()
    h = (model.m_s * model.h_cg + (model.m - model.m_s) * p.R_w) / model.m
    g_phi = model.m_s * model.h_r / (model.k_phi - model.m_s * G * model.h_r)
    w = 0.5 * (p.T_f + p.T_r)
    # the formula written again (docs/theory.md "Roll-over index")
    assert model.l_s == pytest.approx(w * model.h_r * (g_phi + 1 / G) / (h / G + model.m_s / model.m * model.h_r * g_phi),
                                      rel=1e-12)
    assert 1.05 < model.l_s / w < 1.08
    plant = spec.build(50 * MPH, 0.002)
    def output(m, tr):
        springs = 2 * (m.k_phi * tr["roll"] + m.b_phi * tr["roll_rate"]) / (m.m_s * G * m.l_s)
        lam = m.ri_direct_share
        return lam * eq16(m, tr["roll"], tr["a_y"]) + (1 - lam) * springs

    derived, track = [], []
    while plant.t < 8.0:
        plant.set_inputs(math.radians(10.0) * plant.t)
        plant.step()
        tr = plant.truth()
        if 0.2 <= tr["ri"] <= 0.8:
            derived.append(output(model, tr) - tr["ri"])
            track.append(output(model.replace(l_s=w), tr) - tr["ri"])
        if tr["ri"] > 0.8:
            break
    assert len(derived) > 200
    assert np.max(np.abs(derived)) < 0.025, np.max(np.abs(derived))
    assert 0.03 < np.max(track) < 0.07, np.max(track)


def test_the_paper_car_rebuilt_in_the_multibody_equations():
    """Vehicle 4: Table 1 in CommonRoad's equations. Its controller model is the spec sheet; its
    springs in series with the tyres give k_φ 1.44e5 N·m/rad and its dampers b_φ 4.51e3
    N·m·s/rad (split 0.55/0.45); each axle's tyre slope at static load is C_α of the spec sheet
    (1e-9 relative; the published formula's slope is p_ky1·F_z)."""
    from rollmpc.params import VehicleParams
    car = CommonRoadVehicle(4)
    vp = VehicleParams.paper_equinox()
    assert car.name == "commonroad_paper_equinox" and car.prediction_params() == vp
    p = car.published()
    assert (p.m, p.m_s, p.I_z, p.I_Phi_s, p.a, p.b, p.h_s) == (vp.m, vp.m_s, vp.i_z, vp.i_xx, vp.l_f, vp.l_r, vp.h_cg)
    assert 0.5 * (p.h_raf + p.h_rar) == vp.h_roll_axis

    def in_series(k_s, track):
        susp, tyre = k_s * track ** 2 / 2 - 0.0, p.K_zt * track ** 2 / 2
        return 1.0 / (1.0 / susp + 1.0 / tyre)
    k_f, k_r = in_series(p.K_sf, p.T_f), in_series(p.K_sr, p.T_r)
    assert k_f + k_r == pytest.approx(vp.k_phi, rel=1e-9) and k_f / (k_f + k_r) == pytest.approx(vp.chi_front, rel=1e-9)
    assert p.K_sdf * p.T_f ** 2 / 2 + p.K_sdr * p.T_r ** 2 / 2 == pytest.approx(vp.b_phi, rel=1e-9)
    fzf = p.m_s * G * p.b / (p.a + p.b) + p.m_uf * G
    fzr = p.m_s * G * p.a / (p.a + p.b) + p.m_ur * G
    assert abs(p.tire.p_ky1) * fzf == pytest.approx(vp.c_alpha_f, rel=1e-9)
    assert abs(p.tire_rear.p_ky1) * fzr == pytest.approx(vp.c_alpha_r, rel=1e-9)


def test_the_paper_car_understeers_with_its_rear_tyre():
    """The rear tyre reaches the rear wheels (the published model passes one tyre to all four):
    a steady small steer at 20 m/s gives the yaw-rate gain of the linear bicycle with the spec
    sheet's understeer, r/δ = u/(L + K·u²), K = m·(L_r/C_αf − L_f/C_αr)/L (0.74 m at 20 m/s;
    neutral steer would read 27 % higher). Within 8 % (the model's compliances and roll steer)."""
    from rollmpc.params import VehicleParams
    vp = VehicleParams.paper_equinox()
    pl = CommonRoadVehicle(4).build(20.0, 0.002)
    hw = math.radians(10.0)
    pl.set_inputs(hw)
    for _ in range(2000):
        pl.step()
    tr = pl.truth()
    length = vp.l_f + vp.l_r
    k = vp.m * (vp.l_r / vp.c_alpha_f - vp.l_f / vp.c_alpha_r) / length
    want = tr["u"] / (length + k * tr["u"] ** 2)
    assert tr["yaw_rate"] / tr["delta"] == pytest.approx(want, rel=0.08)


@pytest.mark.slow
def test_the_escorts_inner_rear_wheel_lifts_on_a_light_rear_axle():
    """docs/theory.md §11, "The Escort's inner rear wheel" (`python tools/axle_loads.py
    commonroad_ford_escort sine_with_dwell 45`): where the default lets its inner rear wheel lift
    (1 mm) the whole car's RI is below 0.70 and the rear axle's own RI is 1; the rear carries its
    share of the lateral transfer (within 0.05 of 1 − χ_f) on a rear axle emptied by the car's
    deceleration (front share more than 0.10 above static at a_x below −2.5 m/s², of which the
    quasi-static m·a_x·h/L gives 0.05–0.09), while the controller's torques sum to less than
    0.5 kN·m and the brakes are off: the car's own cornering drag, not the controller's braking."""
    from axle_loads import axle_rows
    static, rows = axle_rows("commonroad_ford_escort", "sine_with_dwell", 45.0, rows=1)
    assert rows, "no wheel lifted"
    w = rows[0]
    assert abs(w["ri"]) < 0.70 and abs(w["ri_rear"]) > 0.99 and abs(w["ri_front"]) < 0.6, w
    assert abs(w["rear_transfer_share"] - static["rear_transfer_share"]) < 0.05, (w, static)
    assert w["front_share"] - static["front_share"] > 0.10 and w["a_x"] < -2.5, (w, static)
    assert 0.05 < static["shift_per_ax"] * -w["a_x"] < 0.09, (w, static)
    assert abs(w["torque_sum"]) < 500.0 and w["brake_sum"] == 0.0, w
