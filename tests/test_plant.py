"""The nonlinear plant against physics: statics, steady-state cornering formulas, the tipping
threshold, convergence in the step, actuators, bad input (issue 4)."""
import math

import numpy as np
import pytest

import rollmpc
from rollmpc.studies.maneuvers import DEG, MPH, Fishhook, SpeedHold
from rollmpc.plants.ours.plant import IFY, IPHI, ITH, Plant
from rollmpc.plants.ours.params import PlantParams
from rollmpc.loop.simulate import eq16, simulate

G = 9.81


# one worker for the module (its module-scoped fixtures computed once under pytest -n)
pytestmark = pytest.mark.xdist_group("plant")


@pytest.fixture(scope="module")
def pp():
    return PlantParams.paper_equinox()


def hold(plant, seconds, handwheel=0.0, torque=(0.0,) * 4, brake=(0.0,) * 4):
    for _ in range(int(round(seconds / plant.dt))):
        plant.set_inputs(handwheel, torque, brake)
        plant.step()
    return plant.truth()


def test_at_rest_loads_sum_to_weight_and_split_by_axles(pp):
    pl = Plant(pp, 0.0)
    tr = pl.truth()
    fz = np.array(tr["fz"])
    assert fz.sum() == pytest.approx(pp.m * G, rel=1e-12)
    front = pp.m * G * pp.l_r / (pp.l_f + pp.l_r)
    assert fz[0] + fz[1] == pytest.approx(front, rel=1e-12)
    assert fz[0] == pytest.approx(fz[1]) and fz[2] == pytest.approx(fz[3])
    tr = hold(pl, 2.0)
    for key in ("x", "y", "psi", "u", "v", "yaw_rate", "roll", "theta"):
        assert abs(tr[key]) < 1e-9, (key, tr[key])


def steady_turn(pp, speed, handwheel, seconds=6.0):
    pl = Plant(pp, speed)
    ctl = SpeedHold(speed)
    for _ in range(int(seconds / pl.dt)):
        tq = ctl.torque(pl.dt, pl.s[3]) / 4
        pl.set_inputs(handwheel, (tq,) * 4)
        pl.step()
    return pl.truth()


def test_small_angle_cornering_matches_linear_theory(pp):
    """Yaw-rate gain vs the linear bicycle model (5 %), steady roll vs eq. 3 (5 %), steady load
    transfer ratio vs the quasi-static formula (5 %)."""
    veh = pp.prediction_params()
    u, hw = 20.0, 15 * DEG
    tr = steady_turn(pp, u, hw)
    delta = hw / pp.steering_ratio
    L = veh.l_f + veh.l_r
    k_us = pp.m * veh.l_r / L / veh.c_alpha_f - pp.m * veh.l_f / L / veh.c_alpha_r
    r_lin = u * delta / (L + k_us * u * u)
    assert tr["yaw_rate"] == pytest.approx(r_lin, rel=0.05)
    ay = tr["a_y"]
    assert 0.15 * G < ay < 0.3 * G
    phi_ss = pp.m_s * pp.h_r * ay / (pp.k_phi - pp.m_s * G * pp.h_r)
    assert tr["roll"] == pytest.approx(phi_ss, rel=0.05)
    ltr = 2.0 / pp.track * (pp.h_total * ay / G + pp.m_s / pp.m * pp.h_r * tr["roll"])
    assert tr["ri"] == pytest.approx(ltr, rel=0.05)


def test_eq16_holds_beyond_the_linear_range(pp):
    """l_s is derived from the small-angle quasi-static load transfer (prediction_params); at
    0.6 g, where the tyres and the roll are no longer linear, eq. 16 from the plant's own roll
    and lateral acceleration must still read the true RI within 0.03 (the paper's Fig. 15
    shows eq. 16 on the measured RI to a few hundredths)."""
    from rollmpc.studies.maneuvers import Sism
    veh = pp.prediction_params()
    r = simulate(Sism(direction=1), pp, controller=False, dt=0.002)
    k = int(np.argmin(np.abs(r.a_y - 0.6 * G)))
    assert abs(r.a_y[k] - 0.6 * G) < 0.05
    assert abs(eq16(veh, r.roll[k], r.a_y[k]) - r.ri_true[k]) < 0.03


def tilt_table(pp, a_lat, ramp=3.0, hold_s=3.0):
    """A 'tilt table': the lateral tyre forces are frozen (relaxation lengths huge) and ramped to
    m·a_lat; returns the largest tip angle and whether it rolled over."""
    pl = Plant(pp.replace(relax_y=1e12, relax_x=1e12), 0.0, dt=0.002)
    peak = 0.0
    n = int((ramp + hold_s) / pl.dt)
    for k in range(n):
        f = pp.m * a_lat * min(1.0, k * pl.dt / ramp) / 4
        pl.s[IFY:IFY + 4] = f
        pl.step()
        peak = max(peak, abs(pl.s[ITH]))
        if pl.rolled_over:
            break
    return peak, pl.rolled_over


def test_tipping_threshold_of_a_steady_lateral_acceleration(pp):
    """Quasi-statically the inner wheels lift where the load transfer equals the weight:
    2/w·(h·a/g + (m_s/m)·h_R·φ(a)) = 1. Below it nothing lifts, above it the vehicle tips over;
    the roll of the sprung mass puts that threshold below the static stability factor."""
    g_phi = pp.roll_gain()
    a_star = G / (2.0 / pp.track * (pp.h_total + pp.m_s / pp.m * pp.h_r * g_phi * G))
    assert a_star / G < pp.static_stability_factor
    peak, rolled = tilt_table(pp, 0.97 * a_star)
    assert peak == 0.0 and not rolled
    peak, rolled = tilt_table(pp, 1.03 * a_star)
    assert rolled


def test_loads_carry_the_weight_and_ri_stays_at_one_through_the_roll_over(pp):
    """While every wheel is down the normal loads carry the weight (within 4 %: the sprung
    mass's heave and roll accelerations move them a little); once a side has left the ground in
    a roll-over, RI is ±1 to the end — it must not fall back to eq. 15's 0/0 when the body is on
    its side."""
    r = simulate(Fishhook(amplitude=173 * DEG, speed=50 * MPH), pp, controller=False)
    assert r.rolled_over
    down = r.lift.max(axis=1) == 0.0
    assert down.sum() > 1000
    np.testing.assert_allclose(r.fz[down].sum(axis=1), pp.m * G, rtol=0.04)
    k = int(np.argmax(np.abs(r.ri_true) >= 1.0))
    assert k > 0 and np.all(np.abs(r.ri_true[k:]) == 1.0)


def test_energy_of_the_roll_plane_is_conserved_without_damping(pp):
    """Tipping with no damping and no tyre forces (the contact slides freely sideways): kinetic
    energy of the frame and the two-link roll chain plus potential energy stays constant (RK4 at
    1 ms: within 1e-6 relative)."""
    q = pp.replace(b_phi=0.0, relax_y=1e12, relax_x=1e12, rolling_resistance=0.0)
    pl = Plant(q, 0.0)
    pl.side = 1
    pl.s[ITH] = 0.05
    pl.s[IPHI] = 0.02

    def energy():
        s = pl.s
        th, phi, thd, phid = s[ITH], s[IPHI], s[ITH + 1], s[IPHI + 1]
        hw, hu, hra, hr = 0.5 * pl.w, q.h_unsprung, q.h_roll_axis, q.h_r
        kk = hw * (-hr * math.sin(phi)) + hra * hr * math.cos(phi)
        mtt = q.m_u * (hw**2 + hu**2) + q.i_unsprung + q.m_s * (hw**2 + hra**2 + hr**2 + 2 * kk) + q.i_xx
        mtp = q.m_s * (kk + hr**2) + q.i_xx
        mpp = q.m_s * hr**2 + q.i_xx
        T = 0.5 * mtt * thd**2 + mtp * thd * phid + 0.5 * mpp * phid**2
        # lateral translation of the frame and its coupling with the chain (y components of J)
        ju_y = -hu * math.cos(th) - hw * math.sin(th)
        jr_y = -hra * math.cos(th) - hw * math.sin(th)
        je_y = -hr * math.cos(th + phi)
        v = s[4]
        T += 0.5 * q.m * v**2 + v * ((q.m_u * ju_y + q.m_s * (jr_y + je_y)) * thd + q.m_s * je_y * phid)
        zu = hw * math.sin(th) + hu * math.cos(th)
        zs = hw * math.sin(th) + hra * math.cos(th) + hr * math.cos(th + phi)
        return T + G * (q.m_u * zu + q.m_s * zs) + 0.5 * q.k_phi * phi**2

    e0 = energy()
    energies, tips = [], []
    for _ in range(2000):
        pl.step()
        if pl.side == 0:          # landed: the plastic impact takes energy, as it should
            break
        energies.append(energy())
        tips.append(pl.s[ITH])
    assert len(energies) > 100 and max(tips) - min(tips) > 0.03   # a real excursion on two wheels
    assert np.max(np.abs(np.array(energies) - e0)) <= 1e-6 * abs(e0)


@pytest.mark.slow
def test_halving_the_step_changes_a_fishhook_by_less_than_2_percent(pp):
    fh = lambda: Fishhook(amplitude=173 * DEG, speed=40 * MPH)  # noqa: E731
    a = simulate(fh(), pp, controller=False, dt=0.001)
    b = simulate(fh(), pp, controller=False, dt=0.0005)
    for key in ("peak_abs_roll_deg", "peak_abs_ri_true"):
        ka, kb = a.key_figures()[key], b.key_figures()[key]
        assert abs(ka - kb) <= 0.02 * abs(kb), (key, ka, kb)


def test_actuators_act_the_right_way(pp):
    base = hold(Plant(pp, 20.0), 1.0)["u"]
    assert hold(Plant(pp, 20.0), 1.0, torque=(500.0,) * 4)["u"] > base + 0.5
    assert hold(Plant(pp, 20.0), 1.0, brake=(-800.0,) * 4)["u"] < base - 0.5
    # right wheels drive, left wheels brake: the car yaws left (r > 0, ISO 8855)
    tr = hold(Plant(pp, 20.0), 1.0, torque=(-400.0, 400.0, -400.0, 400.0))
    assert tr["yaw_rate"] > 0.02
    tr = hold(Plant(pp, 20.0), 1.0, torque=(400.0, -400.0, 400.0, -400.0))
    assert tr["yaw_rate"] < -0.02
    # motor limits and lag: a 5000 N·m command gives t_max after a few time constants
    pl = Plant(pp, 20.0)
    tr = hold(pl, 0.1, torque=(5000.0,) * 4)
    assert tr["motor_torque"][0] == pytest.approx(pp.t_max, rel=1e-3)


def test_left_turn_conventions(pp):
    tr = steady_turn(pp, 20.0, 30 * DEG, seconds=3.0)
    assert tr["yaw_rate"] > 0 and tr["a_y"] > 0 and tr["roll"] > 0 and tr["ri"] > 0
    assert tr["fz"][1] > tr["fz"][0] and tr["fz"][3] > tr["fz"][2]   # right wheels carry more


def test_bad_input_raises_value_error_naming_it(pp):
    pl = Plant(pp, 20.0)
    with pytest.raises(ValueError, match="torque_cmd"):
        pl.set_inputs(0.0, (0.0, float("nan"), 0.0, 0.0))
    with pytest.raises(ValueError, match="brake_torque"):
        pl.set_inputs(0.0, (0.0,) * 4, (10.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="handwheel"):
        pl.set_inputs(float("inf"))
    with pytest.raises(ValueError, match="speed"):
        Plant(pp, -5.0)
    with pytest.raises(ValueError, match="dt"):
        Plant(pp, 10.0, dt=0.0)
    with pytest.raises(ValueError, match="warp_factor"):
        pp.replace(warp_factor=9.0)
    with pytest.raises(ValueError, match="k_phi"):
        pp.replace(k_phi=-1.0)
    with pytest.raises(ValueError, match="i_xx"):
        pp.replace(i_xx=float("nan"))


def test_prediction_params_are_the_rust_preset(pp):
    """The controller's preset is the plant's derived model: they cannot silently disagree."""
    derived = pp.prediction_params()
    preset = rollmpc.VehicleParams.paper_equinox()
    for f in ("m", "m_s", "i_z", "i_xx", "k_phi", "b_phi", "l_f", "l_r", "w_f", "w_r", "h_cg", "h_roll_axis",
              "l_s", "r_e", "c_alpha_f", "c_alpha_r", "t_max", "t_min"):
        assert getattr(derived, f) == pytest.approx(getattr(preset, f), rel=1e-5), f
    assert 1.5e5 <= derived.c_alpha_f <= 2.5e5 and 1.5e5 <= derived.c_alpha_r <= 2.5e5
