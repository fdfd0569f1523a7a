"""The production-style roll stability control (rollmpc.loop.rsc), the baseline of the matrix: its
law against hand-worked cases, its bad input, and the tuning criterion on our plant."""
import math

import numpy as np
import pytest

from rollmpc.loop.rsc import Rsc, RscParams
from rollmpc.units import DEG_TO_RAD, G


def test_it_brakes_the_outer_wheels_by_its_pd_law_within_its_build_rate():
    p = RscParams()
    c = Rsc(p)
    # a left turn (a_y > 0, φ > 0) 1° past the threshold with the roll still growing
    roll, rate, dt = p.roll_on + 1.0 * DEG_TO_RAD, 0.05, 0.01
    want = p.kp * (roll + p.lead * rate - p.roll_on)
    adj, drive = c.step(roll, rate, 0.6 * G, dt)
    # the first cycle: the build rate bounds the request (1e5 N·m/s · 10 ms)
    assert adj[1] == pytest.approx(-min(want, p.build_rate * dt)) and adj[0] == 0.0 and adj[2] == 0.0
    assert adj[3] == pytest.approx(p.rear_share * adj[1])
    for _ in range(20):
        adj, drive = c.step(roll, rate, 0.6 * G, dt)
    assert adj[1] == pytest.approx(-min(want, p.brake_max)) and drive == 0.0   # torque cut while it brakes
    # the turn the other way: the left wheels
    for _ in range(20):
        adj, _ = c.step(-roll, -rate, -0.6 * G, dt)
    assert adj[0] < 0 and adj[2] < 0 and adj[1] == 0.0 and adj[3] == 0.0


def test_the_inner_wheels_take_their_share_of_their_axles_request():
    """inner_share: 0 brakes the outer wheels only; 1 with rear_share 1 brakes all four alike."""
    roll, rate = RscParams().roll_on + 2.0 * DEG_TO_RAD, 0.1
    for side in (1, -1):
        c = Rsc(RscParams(rear_share=0.5, inner_share=0.4))
        for _ in range(40):
            adj, _ = c.step(side * roll, side * rate, side * 0.6 * G, 0.01)
        outer_f, inner_f, outer_r, inner_r = (1, 0, 3, 2) if side > 0 else (0, 1, 2, 3)
        assert adj[outer_f] == pytest.approx(-c.torque) and c.torque > 0
        assert adj[inner_f] == pytest.approx(0.4 * adj[outer_f]) and adj[outer_r] == pytest.approx(0.5 * adj[outer_f])
        assert adj[inner_r] == pytest.approx(0.4 * adj[outer_r])
    c = Rsc(RscParams(rear_share=1.0, inner_share=1.0))
    for _ in range(40):
        adj, _ = c.step(roll, rate, 0.6 * G, 0.01)
    assert np.all(adj == adj[1]) and adj[1] < 0


def test_it_leaves_the_car_alone_below_its_thresholds_and_on_a_bad_signal():
    p = RscParams()
    c = Rsc(p)
    # much roll but little lateral acceleration (a bank, a bump): nothing
    adj, drive = c.step(6.0 * DEG_TO_RAD, 0.0, 0.1 * G, 0.01)
    assert not adj.any() and drive == 1.0
    # below the precharge band: nothing; inside it: the precharge only, no torque cut
    adj, drive = c.step(p.roll_on - 1.5 * p.precharge_margin, 0.0, 0.6 * G, 0.01)
    assert not adj.any()
    for _ in range(5):
        adj, drive = c.step(p.roll_on - 0.5 * p.precharge_margin, 0.0, 0.6 * G, 0.01)
    assert adj[1] == pytest.approx(-p.precharge) and drive == 1.0
    # a non-finite roll rate asks for nothing: the request is released at its rate
    adj, _ = c.step(p.roll_on, float("nan"), 0.6 * G, 0.001)
    assert -adj[1] == pytest.approx(p.precharge - p.release_rate * 0.001)


@pytest.mark.parametrize("field, value, error", [("kp", -1.0, ValueError), ("period", 0.0, ValueError),
                                                 ("rear_share", 1.5, ValueError), ("inner_share", 1.01, ValueError),
                                                 ("inner_share", -0.1, ValueError), ("lead", float("nan"), ValueError),
                                                 ("torque_cut", 1, TypeError)])
def test_bad_parameters_are_named(field, value, error):
    with pytest.raises(error, match=field):
        RscParams(**{field: value})


def test_simulate_refuses_something_else_as_rsc():
    from rollmpc.studies.maneuvers import Fishhook
    from rollmpc.loop.simulate import simulate
    with pytest.raises(TypeError, match="rsc"):
        simulate(Fishhook(amplitude=1.0, speed=20.0), rsc={"kp": 1.0})


@pytest.mark.slow
def test_tuned_once_on_our_plant_it_holds_the_fishhook_near_ri_max():
    """The tuning criterion (the paper's: RI held at RI_max 0.8 in the 50 mph fishhook): our
    plant, which rolls over uncontrolled, stays on its wheels with the baseline, peak true RI
    within 0.05 of 0.8, its brakes only (the motors carry the driver's torque, cut while it acts)."""
    from rollmpc.studies import experiments as ex
    from figures import FISHHOOK_AMPLITUDE
    off = ex.fishhook(50.0, FISHHOOK_AMPLITUDE, controller=False)
    on = ex.fishhook(50.0, FISHHOOK_AMPLITUDE, rsc=RscParams())
    assert off.rolled_over and not on.rolled_over and not on.two_inch_lift
    assert abs(np.max(np.abs(on.ri_true)) - 0.8) < 0.05
    assert np.min(on.brake) < -1000.0 and on.setup["rsc"]["kp"] == RscParams().kp
