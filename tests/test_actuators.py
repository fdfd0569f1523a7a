"""Actuator layouts (rollmpc.loop.actuators, MpcTuning.actuators): the QP's bounds follow the layout,
the split sends each torque where it can go, the hydraulic brakes lag as specified, and the brake
layouts hold the 50 mph fishhook on our plant."""
import numpy as np
import pytest

import rollmpc
from rollmpc.loop.actuators import BrakeActuator, BrakeDynamics, split
from figures import FISHHOOK_AMPLITUDE

VEH = rollmpc.VehicleParams.paper_equinox()


def bounds(layout, drv, **changes):
    tune = rollmpc.MpcTuning.paper_simulation().replace(actuators=layout, friction_share_front=0.0,
                                                         friction_share_rear=0.0, **changes)
    x0 = rollmpc.initial_state(VEH, 22.0, 0.0, 0.3, 0.05, 0.0, 0.05)
    H, g, A, b, lb, ub = rollmpc.condensed_qp(VEH, tune, 22.0, x0, 0.05, np.asarray(drv, float), np.zeros(5))
    return lb[:4], ub[:4]


def test_the_qp_bounds_follow_the_layout():
    drv = [300.0, 300.0, 300.0, 300.0]
    lb, ub = bounds("in_wheel_awd", drv)
    np.testing.assert_allclose(lb, [-1800] * 4)
    np.testing.assert_allclose(ub, [1800] * 4)
    # brakes: the driver's torque is the most a wheel gets; brake_max below it the least at the
    # front; the rear wheels, with no motor, keep the driver's torque unless asked to brake
    lb, ub = bounds("brakes", drv)
    np.testing.assert_allclose(ub, drv)
    np.testing.assert_allclose(lb, [300 - VEH.brake_max] * 2 + [300] * 2)
    lb, ub = bounds("brakes", drv, rear_roll_braking=True)
    np.testing.assert_allclose(lb, np.asarray(drv) - VEH.brake_max)
    # rear torque vectoring: the front as brakes, the rear motors driving (not below the
    # driver's torque); with rear_roll_braking the rear motors plus brakes
    lb, ub = bounds("rear_tv", drv)
    np.testing.assert_allclose(ub, [300, 300, 1800, 1800])
    np.testing.assert_allclose(lb, [300 - VEH.brake_max] * 2 + [300] * 2)
    lb, ub = bounds("rear_tv", drv, rear_roll_braking=True)
    np.testing.assert_allclose(lb, [300 - VEH.brake_max] * 2 + [-1800 - VEH.brake_max] * 2)
    # the in-wheel layouts brake at every wheel whatever it says
    for flag in (False, True):
        np.testing.assert_allclose(bounds("in_wheel_awd_brakes", drv, rear_roll_braking=flag)[0], [-1800 - VEH.brake_max] * 4)


def test_an_unknown_layout_is_named():
    with pytest.raises(ValueError, match="actuators"):
        rollmpc.MpcTuning.paper_simulation().replace(actuators="front_diff")


def test_the_split_and_the_qp_box_share_the_layouts():
    # the actuator path reads the layouts from rollcore: a wheel the split gives a motor is one
    # the QP may drive above the driver's torque, and an axle motor's wheels share one motor torque
    from rollmpc import _core
    from rollmpc.loop.actuators import DIFFERENTIAL, LAYOUTS, has_motor
    assert set(LAYOUTS) == set(next(k for f, k, *_ in _core.fields("mpc") if f == "actuators"))
    drv = [300.0] * 4
    for layout in LAYOUTS:
        motors, diff, brake_led = _core.actuator_layout(layout)
        ub = bounds(layout, drv)[1]
        assert [has_motor(layout, w) for w in range(4)] == list(motors) == [u > 300.0 for u in ub], layout
        assert brake_led == (not all(motors)) and DIFFERENTIAL.get(layout) == diff, layout
    with pytest.raises(ValueError, match="front_diff"):
        _core.actuator_layout("front_diff")


def test_the_split_sends_each_torque_where_it_can_go():
    drv = np.array([100.0, 100.0, 100.0, 100.0])
    cmd = np.array([-900.0, 100.0, -2500.0, 800.0])
    m, b = split("in_wheel_awd", drv, cmd, [-1800] * 4)
    np.testing.assert_array_equal(m, cmd) and np.testing.assert_array_equal(b, 0)
    m, b = split("brakes", drv, cmd, [-1800] * 4)
    np.testing.assert_array_equal(m, drv)
    np.testing.assert_array_equal(b, [-1000.0, 0.0, -2600.0, 0.0])      # the positive request is impossible
    m, b = split("rear_tv", drv, cmd, [-1800] * 4)
    np.testing.assert_array_equal(m, [100.0, 100.0, -1800.0, 800.0])
    np.testing.assert_array_equal(b, [-1000.0, 0.0, -700.0, 0.0])
    np.testing.assert_allclose(m + b, np.minimum(cmd, np.where([1, 1, 0, 0], drv, cmd)))
    # a brake reaches no further than brake_max (a narrowed motor is not made up beyond it)
    m, b = split("in_wheel_awd_brakes", drv, [-5000.0, 0.0, 0.0, 0.0], [-900.0, -1800, -1800, -1800], brake_max=3000.0)
    assert (m[0], b[0]) == (-900.0, -3000.0)


def test_the_open_differential_gives_both_wheels_one_motor_torque():
    """front_motor / rear_motor: the axle's two motor torques are one (the larger wheel's), the
    brakes make the difference, the wheel totals are the controller's; the other axle as brakes."""
    drv = np.array([100.0, 100.0, 100.0, 100.0])
    cmd = np.array([-900.0, 600.0, -2500.0, 80.0])
    m, b = split("front_motor", drv, cmd, [-1800] * 4, brake_max=3000.0)
    np.testing.assert_array_equal(m, [600.0, 600.0, 100.0, 100.0])
    np.testing.assert_array_equal(b, [-1500.0, 0.0, -2600.0, -20.0])
    np.testing.assert_allclose(m + b, cmd)
    m, b = split("rear_motor", drv, cmd, [-1800] * 4, brake_max=3000.0)
    np.testing.assert_array_equal(m[2:], [80.0, 80.0])
    np.testing.assert_allclose(m + b, [-900.0, 100.0, -2500.0, 80.0])   # the front: brakes only
    # both wheels below the motor's least torque: the motor at its least, the brakes the rest
    m, b = split("front_motor", drv, [-2500.0, -2000.0, 100.0, 100.0], [-1800] * 4, brake_max=3000.0)
    np.testing.assert_array_equal(m[:2], [-1800.0, -1800.0])
    np.testing.assert_array_equal(b[:2], [-700.0, -200.0])


def test_the_qp_holds_the_differential_rows():
    """The box of a motor wheel is [t_min − brake_max, t_max]; its pair differs by at most brake_max
    (the QP's differential rows: the Rust tests check all three solvers against each other on them)."""
    lb, ub = bounds("front_motor", [300.0] * 4)
    np.testing.assert_allclose(ub, [1800, 1800, 300, 300])
    np.testing.assert_allclose(lb, [-1800 - VEH.brake_max] * 2 + [300] * 2)
    lb, ub = bounds("front_motor", [300.0] * 4, rear_roll_braking=True)
    np.testing.assert_allclose(lb, [-1800 - VEH.brake_max] * 2 + [300 - VEH.brake_max] * 2)


@pytest.mark.parametrize("layout", ["front_motor", "rear_motor"])
def test_the_axle_motors_hold_the_50_mph_fishhook(layout):
    """One motor per axle through an open differential, with the brakes' dynamics, on our plant:
    no two-inch lift, true RI ≤ 0.85, no spin; the axle's two motor torques are one at every step and the wheel
    torques differ by no more than brake_max."""
    from rollmpc.studies import experiments as ex
    from rollmpc.loop.actuators import DIFFERENTIAL
    tune = rollmpc.MpcTuning.paper_simulation().replace(actuators=layout)
    r = ex.fishhook(50.0, FISHHOOK_AMPLITUDE, 1, True, mpc_tuning=tune)
    kf = r.key_figures()
    assert not kf["two_inch_lift"] and kf["peak_abs_ri_true"] <= 0.85 and kf["peak_abs_sideslip_deg"] <= 10.0, kf
    l, rr = DIFFERENTIAL[layout]
    assert np.max(np.abs(r.torque_cmd[:, l] - r.torque_cmd[:, rr])) <= VEH.brake_max + 1e-6
    assert np.min(r.brake[:, [l, rr]]) < -200.0                          # the brakes made the difference
    other = [w for w in range(4) if w not in (l, rr)]
    assert np.all(r.torque_cmd[:, other] - r.driver_torque[:, other] <= 1e-6)


def test_the_motor_rate_limit_binds():
    """PlantParams.motor_rate: a motor stepped from 0 to 1800 N·m ramps at the limit (5 kN·m/s:
    0.1 s gives 500 N·m) where the default (never binding) follows the 10 ms lag."""
    out = {}
    for rate in (5000.0, None):
        pp = rollmpc.PlantParams.paper_equinox()
        pp = pp.replace(motor_rate=rate) if rate else pp
        plant = rollmpc.Plant(pp, 20.0, dt=0.001)
        plant.set_inputs(0.0, (1800.0, 0.0, 0.0, 0.0))
        for _ in range(100):
            plant.step()
        out[rate] = plant.s[rollmpc.plants.ours.plant.ITM]
    assert abs(out[5000.0] - 500.0) <= 5.0, out
    assert out[None] >= 1790.0, out
    with pytest.raises(ValueError, match="motor_rate"):
        rollmpc.PlantParams.paper_equinox().replace(motor_rate=0.0)


def test_the_brakes_lag_as_specified():
    """Dead time, then a first-order lag limited in rate: nothing for 10 ms, 95 % by 100 ms for a
    small step (lag-bound), a large step rate-limited at 20 kN·m/s."""
    dt = 0.001
    act = BrakeActuator(BrakeDynamics(), dt)
    out = np.array([act.step([-200.0, -3000.0, 0.0, 0.0]) for _ in range(200)])
    t = (np.arange(200) + 1) * dt
    assert np.all(out[t <= 0.0100 + 1e-9] == 0.0)
    k95 = int(np.argmax(out[:, 0] <= -0.95 * 200.0))
    assert 0.08 <= t[k95] <= 0.105
    rate = -np.diff(out[:, 1]) / dt
    assert rate.max() <= 2.0e4 + 1e-6 and rate.max() >= 0.99 * 2.0e4
    assert np.all(out <= 0.0)
    inst = BrakeActuator(BrakeDynamics.instant(), dt)
    np.testing.assert_array_equal(inst.step([-500.0, 0, 0, 0]), [-500.0, 0, 0, 0])
    with pytest.raises(ValueError, match="tau"):
        BrakeDynamics(tau=-1.0)


@pytest.mark.parametrize("layout", ["brakes", "rear_tv"])
def test_the_brake_layouts_hold_the_50_mph_fishhook(layout):
    """Issue 18's targets on our plant, with the brakes' dynamics: no two-inch lift, true RI ≤ 0.85,
    no spin (sideslip ≤ 10°); the drive torque is the driver's (no controllable motor at the front)."""
    from rollmpc.studies import experiments as ex
    tune = rollmpc.MpcTuning.paper_simulation().replace(actuators=layout)
    r = ex.fishhook(50.0, FISHHOOK_AMPLITUDE, 1, True, mpc_tuning=tune)
    kf = r.key_figures()
    assert not kf["two_inch_lift"] and kf["peak_abs_ri_true"] <= 0.85 and kf["peak_abs_sideslip_deg"] <= 10.0, kf
    assert np.all(r.brake <= 0.0) and np.min(r.brake) < -200.0          # the brakes did the work
    if layout == "brakes":  # the rear wheels, without a motor, are not braked for roll
        assert np.max(np.abs(r.torque_cmd[:, 2:] - r.driver_torque[:, 2:])) <= 1e-6 and np.all(r.brake[:, 2:] == 0.0)
    front_adj = r.torque_cmd[:, :2] - r.driver_torque[:, :2]
    assert np.all(front_adj <= 1e-6)                                     # never more than the driver's torque
    # what the wheels got is recorded beside the request: the motors' torque (at the front the
    # driver's drive at most, never a motor brake) and the brakes' lagged, slip-controlled torque
    assert np.all(r.motor[:, :2] >= -1e-9) and np.all(r.motor[:, :2] <= r.driver_torque[:, :2] + 1e-6)
    assert np.max(np.abs(r.motor + r.brake - r.torque_cmd)) > 100.0     # the brakes' lag: not the request
    assert {f"motor_{w}_Nm" for w in ("fl", "fr", "rl", "rr")} <= set(r.series())


class _Coast:
    """50 ms of straight coasting: enough to build the loop and take a few steps."""
    speed, duration, name = 20.0, 0.05, "coast"

    def inputs(self, t, dt, truth):
        return 0.0, 0.0


def test_a_layout_the_plant_cannot_realise_is_one_error_at_construction(tmp_path):
    from cli_helpers import run_cli
    no_motors = rollmpc.PlantParams.paper_equinox().replace(t_min=0.0, t_max=0.0)
    with pytest.raises(ValueError, match=r"in_wheel_awd_brakes.*equinox.*t_min = t_max = 0"):
        rollmpc.simulate(_Coast(), no_motors)
    # the same car with the layout it has: runs
    run = rollmpc.simulate(_Coast(), no_motors, mpc_tuning=rollmpc.MpcTuning.paper_simulation().replace(actuators="brakes"))
    assert len(run.t) > 10
    # and from a vehicle file through the CLI: one line, exit 2
    f = tmp_path / "conventional.toml"
    rollmpc.files.write(f, plant=no_motors)
    r = run_cli("fishhook", "--vehicle", f, "--out", tmp_path / "o", timeout=300)
    assert r.returncode == 2, r.stderr[-500:]
    assert "in_wheel_awd_brakes" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.parametrize("layout", ["in_wheel_awd_brakes", "front_motor"])
def test_a_rate_limited_motor_still_holds_ri_max(layout):
    """Why the prediction leaves the motors' rate limit out: on our plant's 50 mph fishhook a motor
    ramping at 5 kN·m/s (1800 N·m in 0.36 s, slower than any traction motor) raises the peak true
    RI by at most 0.05 (measured 0.617 → 0.627 with the default layout; front_motor 0.691 → 0.652)
    and the MPC still holds it below RI_max without a lift: the next step sees the torque the
    motor reached."""
    from rollmpc.studies.maneuvers import MPH, Fishhook
    from rollmpc.studies import validation as V
    tune = rollmpc.MpcTuning.paper_simulation().replace(actuators=layout)
    peak = {}
    for rate in (1.0e6, 5.0e3):
        pp = rollmpc.PlantParams.paper_equinox(0.747).replace(motor_rate=rate)
        model = pp.prediction_params()
        r = rollmpc.simulate(Fishhook(amplitude=FISHHOOK_AMPLITUDE, speed=50 * MPH, direction=1), plant=pp,
                             mpc_tuning=tune, controller_model=model,
                             **V.sensing(V.SENSORS, rollmpc.EstimatorTuning.paper_simulation(), model))
        assert not r.two_inch_lift
        peak[rate] = float(np.nanmax(np.abs(r.ri_true)))
    assert abs(peak[5.0e3] - peak[1.0e6]) <= 0.05 and peak[5.0e3] <= 0.80, peak


# --- wheel-slip control (rollmpc.loop.actuators.SlipControl) -------------------------------------

from rollmpc.loop.actuators import SlipControl, SlipModulator  # noqa: E402


@pytest.mark.parametrize("field,value", [("kappa_max", 0.0), ("release_s", -0.01), ("reapply_s", float("nan")),
                                         ("kappa_max", True)])
def test_slip_control_rejects_bad_settings_by_name(field, value):
    with pytest.raises(ValueError, match=f"SlipControl.{field}"):
        SlipControl(**{field: value})


def test_the_modulator_releases_past_the_slip_threshold_and_reapplies():
    """A braked wheel past −κ_max loses its brake within release_s and gets it back within
    reapply_s once the slip is back; a driven wheel past +κ_max likewise its motor torque; a
    torque the slip does not oppose (braking a wheel that spins forward) is left alone."""
    sc, dt = SlipControl(kappa_max=0.1, release_s=0.02, reapply_s=0.1), 0.001
    mod = SlipModulator(sc, dt)
    motor, brake = np.array([0.0, 500.0, 0.0, 200.0]), np.array([-1500.0, 0.0, -800.0, 0.0])
    kappa = [-0.3, 0.3, 0.3, 0.05]
    for _ in range(20):
        m, b = mod.step(kappa, motor, brake)
    assert b[0] == pytest.approx(0.0, abs=1e-9) and m[1] == pytest.approx(0.0, abs=1e-9)
    assert b[2] == -800.0 and m[3] == 200.0          # slip not against the torque: untouched
    for k in range(100):
        m, b = mod.step([0.0] * 4, motor, brake)
        if k == 49:
            assert -1500.0 < b[0] < 0.0               # halfway back
    assert b[0] == pytest.approx(-1500.0) and m[1] == pytest.approx(500.0)


def test_a_front_wheel_braked_for_roll_may_slip_to_the_roll_target():
    """roll_kappa_max: a front wheel the roll controller brakes keeps its brake up to that slip
    and is released past it; a rear wheel braked for roll, and a front wheel braked but not for
    roll, are released past kappa_max as before."""
    sc, dt = SlipControl(kappa_max=0.12, roll_kappa_max=0.3, release_s=0.02, reapply_s=0.1), 0.001
    brake, motor = np.full(4, -1000.0), np.zeros(4)
    roll = np.array([True, False, True, True])
    for kappa, kept in ((-0.2, [True, False, False, False]), (-0.35, [False, False, False, False])):
        mod = SlipModulator(sc, dt)
        for _ in range(30):
            m, b = mod.step([kappa] * 4, motor, brake, roll)
        assert [bool(x == -1000.0) for x in b] == kept, (kappa, b)
        assert all(x == -1000.0 or abs(x) < 1e-9 for x in b)
    # without the roll mask every wheel has kappa_max
    mod = SlipModulator(sc, dt)
    for _ in range(30):
        m, b = mod.step([-0.2] * 4, motor, brake)
    assert np.all(np.abs(b) < 1e-9)
    with pytest.raises(ValueError, match="SlipControl.roll_kappa_max"):
        SlipControl(roll_kappa_max=0.1)
    with pytest.raises(ValueError, match="SlipControl.roll_kappa_max"):
        SlipControl(roll_kappa_max="0.3")


@pytest.mark.parametrize("plant_kind", ["ours", "commonroad"])
def test_slip_control_keeps_a_hard_braked_wheel_from_locking(plant_kind):
    """Straight-line braking at 25 m/s with 2.5 kN·m on every wheel: without slip control the
    wheels lock (κ → −1); through the modulator the slip stays near κ_max (cycling; measured
    −0.13 on both plants against −1.0) and the car decelerates at least as hard as on locked
    wheels (the tyre's peak is above its sliding friction). Both plants report the slip in
    ``truth()['kappa']``."""
    if plant_kind == "ours":
        spec = rollmpc.PlantParams.paper_equinox()
    else:
        pytest.importorskip("vehiclemodels")
        from rollmpc.plants.commonroad import CommonRoadVehicle
        spec = CommonRoadVehicle(3)  # the VW Vanagon
    dt, sc = 0.001, SlipControl()
    res = {}
    for on in (False, True):
        plant, mod = spec.build(25.0, dt), SlipModulator(sc, dt)
        worst, truth = 0.0, plant.truth()
        for k in range(1500):
            motor, brake = np.zeros(4), np.full(4, -2500.0)
            if on:
                motor, brake = mod.step(truth["kappa"], motor, brake)
            plant.set_inputs(0.0, motor, brake)
            plant.step()
            truth = plant.truth()
            if k > 300:
                worst = min(worst, min(truth["kappa"]))
        res[on] = (worst, truth["u"])
    assert res[False][0] < -0.9, res                  # locked without
    assert res[True][0] > -0.35, res                  # held near the threshold with
    assert res[True][1] < 25.0 - 0.4 * 9.81 * 1.5, res  # and still braking at more than 0.4 g
    # near the peak of the tyre's curve it stops at least as well as on locked, sliding wheels
    assert res[True][1] <= res[False][1] + 0.1, res


@pytest.mark.slow
def test_the_paper_controller_spins_the_bare_plant_and_not_the_car_with_slip_control():
    """The matrix's quick cell on our plant (50 mph fishhook, the paper's controller as printed):
    on the bare plant (``slip_control=None``) the motors' torque holds the RI by spinning the car
    (sideslip far past 10°); through the car's wheel-slip control, the default actuator path,
    the same controller keeps the sideslip small (docs/theory.md §11, "Wheel-slip control in the
    actuator path")."""
    from dataclasses import replace
    from rollmpc.studies import validation as va
    cell = va.Cell("equinox", "fishhook", 50.0, "linear", va.swa_03g("equinox"))
    bare = va.run_cell(replace(cell, slip_control=None))
    car = va.run_cell(cell)
    assert bare["spin"] and bare["peak_abs_sideslip_deg"] > 10.0, bare
    assert not car["spin"] and car["peak_abs_sideslip_deg"] < 10.0, car
    assert not car["two_inch_lift"] and not car["rolled_over"], car


@pytest.mark.slow
def test_a_brake_only_car_brakes_its_front_for_roll():
    """docs/theory.md §11, the brake-led layouts: the default controller on four brakes
    (`default/brakes`) in the Escort's 45 mph J-turn brakes the front for roll, with the roll
    intervention's slip target, and leaves the rear wheels to the driver: a wheel up 0.14 s at a
    peak true RI of 0.76. With the ABS's slip target on the braked wheel (roll_kappa_max =
    kappa_max = 0.12) a wheel stays up 1.54 s (RI 0.93); braking the rear wheels as well
    (rear_roll_braking) 1.62 s (RI 0.82). None lifts two inches or spins."""
    pytest.importorskip("vehiclemodels")
    from dataclasses import replace
    from rollmpc.studies import validation as va
    cell = va.Cell("commonroad_ford_escort", "j_turn", 45.0, "default/brakes", va.swa_03g("commonroad_ford_escort"))
    runs = {"default": va.run_cell(cell),
            "abs_target": va.run_cell(replace(cell, slip_control=SlipControl(roll_kappa_max=0.12))),
            "rear_brakes": va.run_cell(replace(cell, tune_changes=(("rear_roll_braking", True),)))}
    for r in runs.values():
        assert not r["two_inch_lift"] and not r["spin"] and not r["rolled_over"], r
    mine = runs["default"]
    assert mine["lifted_wheel_s"] <= 0.3 and mine["peak_abs_ri_true"] <= 0.80, mine
    for name in ("abs_target", "rear_brakes"):
        assert runs[name]["lifted_wheel_s"] >= 1.0 and runs[name]["peak_abs_ri_true"] >= mine["peak_abs_ri_true"] + 0.05, (name, runs[name])


@pytest.mark.slow
def test_a_rear_torque_vectoring_car_takes_no_torque_off_its_rear_for_roll():
    """docs/theory.md §11, the brake-led layouts: on `rear_tv` the Escort's 50 mph fishhook lifts
    two inches when the MPC may brake the rear wheels (rear_roll_braking), and passes without a
    two-inch lift or a spin when it does not (the default: the rear motors only drive, never below
    the driver's torque)."""
    pytest.importorskip("vehiclemodels")
    from dataclasses import replace
    from rollmpc.studies import validation as va
    cell = va.Cell("commonroad_ford_escort", "fishhook", 50.0, "default/rear_tv", va.swa_03g("commonroad_ford_escort"))
    mine = va.run_cell(cell)
    braking = va.run_cell(replace(cell, tune_changes=(("rear_roll_braking", True),)))
    assert braking["two_inch_lift"], braking
    assert not mine["two_inch_lift"] and not mine["spin"] and not mine["rolled_over"], mine
    assert mine["peak_abs_ri_true"] <= 0.90, mine


def test_a_held_brake_pattern_is_never_released():
    """tools/brake_patterns --hold: from the first sample past a_y_on the request is the full
    torque and stays there as the roll and the lateral acceleration turn the other way; without
    --hold it follows the roll toward the turn."""
    from brake_patterns import pattern_params
    from rollmpc.loop.rsc import Rsc
    held, free = Rsc(pattern_params("outer_front", 0.3, True)), Rsc(pattern_params("outer_front", 0.3, False))
    for c in (held, free):
        c.step(0.02, 0.1, 3.0, 0.01)
        assert c.torque == pytest.approx(c.p.brake_max)
        c.step(0.0, -0.1, 0.1, 0.01)                 # through the reversal, below a_y_on
        c.step(-0.01, -0.1, -0.2, 0.01)
    assert held.torque == pytest.approx(held.p.brake_max) and free.torque == 0.0


@pytest.mark.slow
def test_no_brake_pattern_holds_the_paper_cars_fishhook():
    """docs/theory.md §11, "Actuator layouts and the brakes" (`python tools/brake_patterns.py
    commonroad_paper_equinox fishhook 50`): braking at 3 kN·m from |a_y| > 2 m/s², open loop
    through the car's brakes and slip control, lifts the rebuilt paper car two inches in its
    50 mph fishhook whichever wheels brake (the outer front alone latest, all four soonest), while
    the outer front alone holds the Escort's 45 mph fishhook with no two-inch lift; braking from
    |a_y| > 0.3 m/s² and never releasing lifts the paper car two inches too."""
    pytest.importorskip("vehiclemodels")
    from brake_patterns import PATTERNS, run_pattern
    runs = {p: run_pattern("commonroad_paper_equinox", "fishhook", 50.0, p) for p in PATTERNS}
    assert all(o["two_inch_lift"] for o in runs.values()), runs
    assert runs["all"]["first_lift_s"] < runs["outer_front"]["first_lift_s"], runs
    # nor from the steer's first 20 ms, held to the end (`--a-y-on 0.3 --hold`)
    held = {p: run_pattern("commonroad_paper_equinox", "fishhook", 50.0, p, a_y_on=0.3, hold=True)
            for p in ("outer_front", "all")}
    assert all(o["two_inch_lift"] for o in held.values()), held
    escort = run_pattern("commonroad_ford_escort", "fishhook", 45.0, "outer_front")
    assert not escort["two_inch_lift"] and escort["peak_ri"] < 1.0, escort
    with pytest.raises(ValueError, match="unknown brake pattern 'rear'"):
        run_pattern("commonroad_ford_escort", "fishhook", 45.0, "rear")
