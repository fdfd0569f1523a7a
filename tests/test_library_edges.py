"""The library's edges: a bad call names the field and the value; the control loop's tolerant
step never reports an adjustment against an impossible driver request."""
import numpy as np
import pytest

import rollmpc
from rollmpc.studies import experiments as ex
from rollmpc.studies.maneuvers import Fishhook, JTurn, SineWithDwell


def test_ri_max_above_one_is_an_error():
    # |RI| ≤ 1 by eq. 15: RI_max 1.5 would never act
    with pytest.raises(ValueError, match="ri_max"):
        rollmpc.MpcTuning.paper_simulation().replace(ri_max=1.5)
    assert rollmpc.MpcTuning.paper_simulation().replace(ri_max=1.0).ri_max == 1.0


@pytest.mark.parametrize("field", ["m", "k_phi", "h_cg"])
def test_a_bool_is_not_a_number(field):
    with pytest.raises(TypeError, match=f"field {field} must be a real number, got True"):
        rollmpc.VehicleParams.paper_equinox().replace(**{field: True})
    with pytest.raises(TypeError, match="n_p"):
        rollmpc.MpcTuning.paper_simulation().replace(n_p=True)


def test_an_absurd_driver_request_gives_a_sane_adjustment():
    mpc = rollmpc.RolloverMpc(rollmpc.VehicleParams.paper_equinox(), rollmpc.MpcTuning.paper_simulation())
    out = mpc.step(22.0, 0.0, 0.3, 0.05, 0.0, 0.05, [1e9] * 4, strict=False)
    assert out.status == "degraded"
    np.testing.assert_array_equal(out.torque, [1800.0] * 4)          # the motors' limit
    assert np.all(np.abs(out.torque_adjustment) <= 3600.0)            # within the motors' span


@pytest.mark.parametrize("kw, field", [(dict(speed_mph=0), "speed_mph"), (dict(speed_mph=float("nan")), "speed_mph"),
                                       (dict(direction=0), "direction"), (dict(direction="up"), "direction"),
                                       (dict(amplitude=-1.0), "amplitude"), (dict(amplitude=100.0), "amplitude")])
def test_fishhook_arguments_are_checked(kw, field):
    args = dict(speed_mph=50.0, amplitude=3.0)
    args.update(kw)
    with pytest.raises(ValueError, match=field):
        ex.fishhook(**args)


def test_directions_by_name_and_the_maneuvers_check_their_own():
    assert Fishhook(direction="right").direction == -1 and Fishhook(direction="left").direction == 1
    for cls in (Fishhook, JTurn, SineWithDwell):
        with pytest.raises(ValueError, match="direction"):
            cls(direction=2)
    with pytest.raises(ValueError, match="speed_kmh must be in \\[1, 200\\] km/h, got -3"):
        ex.flick(speed_kmh=-3)
    with pytest.raises(ValueError, match="speed_kmh"):
        ex.double_lane_change(speed_kmh=0)


@pytest.mark.parametrize("field,value", [("ri_constraint", "wheel"), ("ri_output", "eq15")])
def test_an_unknown_ri_option_is_named(field, value):
    with pytest.raises(ValueError, match=field):
        rollmpc.MpcTuning.paper_simulation().replace(**{field: value})


def test_chi_front_must_be_a_share():
    with pytest.raises(ValueError, match="chi_front"):
        rollmpc.VehicleParams.paper_equinox().replace(chi_front=1.0)
    assert rollmpc.VehicleParams.paper_equinox().chi_front == 0.55


def test_the_lane_changes_reference_path_hits_no_cone():
    # the cone hits of the closed loop are the driver's tracking, not the course: the path the
    # driver aims at keeps the body inside every lane
    from rollmpc.studies.maneuvers import KMH, DoubleLaneChange
    pp = rollmpc.PlantParams.paper_equinox(0.647)
    m = DoubleLaneChange(speed=55 * KMH, steering_ratio=pp.steering_ratio, wheelbase=pp.wheelbase)
    x = np.linspace(0.0, 140.0, 4000)
    y = np.array([m.reference(xi) for xi in x])
    psi = np.arctan(np.gradient(y, x))
    assert m.cone_hits(x - m.x0(), y, psi) == 0
    # shifted 1 m to the left, the body crosses the first lane's left boundary first
    hits = m.cone_crossings(x - m.x0(), y + 1.0, psi)
    assert (0, 1) in hits and hits[(0, 1)][0] == pytest.approx(0.0, abs=3.0)
