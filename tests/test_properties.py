"""Hypothesis over the public Python functions: any finite or non-finite number, wrong shapes and
types give ValueError/TypeError or a documented status; nothing crashes the interpreter."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import rollmpc

anyf = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6))
plausible = lambda a, b: st.one_of(st.floats(a, b), anyf)  # noqa: E731
junk = st.one_of(st.none(), st.text(max_size=3), st.just(object()),
                 st.lists(anyf, max_size=6).filter(lambda l: len(l) not in (4, 5, 6)))
VEH = rollmpc.VehicleParams.paper_equinox()
TUNE = rollmpc.MpcTuning.paper_simulation()
MPC = rollmpc.RolloverMpc(VEH, TUNE)
EST = rollmpc.RollEstimator(VEH, rollmpc.EstimatorTuning.paper_simulation())


@settings(max_examples=400, deadline=None)
@given(plausible(-5, 60), plausible(-5, 5), plausible(-2, 2), plausible(-1, 1), plausible(-3, 3),
       plausible(-0.5, 0.5), st.lists(plausible(-3000, 3000), min_size=4, max_size=4))
def test_mpc_step_valueerror_or_finite_status(u, v, r, roll, rr, steer, drv):
    # the admissible ranges of the step's inputs (crates/rollcore/src/mpc.rs, MAX_*): inside
    # them the step must not raise, outside it must, naming the input
    ranges = {"u": (u, 100), "v": (v, 100), "yaw_rate": (r, 10), "roll": (roll, math.pi),
              "roll_rate": (rr, 20), "steer": (steer, math.pi / 2)}
    bad = [k for k, (x, lim) in ranges.items() if not (math.isfinite(x) and abs(x) <= lim)]
    bad += ["driver_torque"] * (not all(math.isfinite(x) and abs(x) <= 1e5 for x in drv))
    try:
        out = MPC.step(u, v, r, roll, rr, steer, drv)
    except ValueError as e:
        assert bad and any(k in str(e) for k in bad), (str(e), bad)
        return
    assert not bad
    assert isinstance(out.status, str)
    assert np.all(np.isfinite(out.torque)) and np.all(np.isfinite(out.torque_adjustment))
    if out.status in ("solved", "almost_solved", "solved_by_clarabel"):
        assert np.all(out.torque <= VEH.t_max + 1e-9) and np.all(out.torque >= VEH.t_min - VEH.brake_max - 1e-9)


@settings(max_examples=200, deadline=None)
@given(junk)
def test_mpc_step_wrong_torque_types(bad):
    with pytest.raises((ValueError, TypeError)):
        MPC.step(20.0, 0.0, 0.1, 0.0, 0.0, 0.0, bad)


@settings(max_examples=400, deadline=None)
@given(plausible(1e-4, 0.05), plausible(-1, 1), plausible(-12, 12), plausible(-1, 1), plausible(0, 40),
       plausible(-2, 2), plausible(-5, 5), plausible(-5, 5))
def test_estimator_update_valueerror_or_finite(dt, rr, ay, r, u, v, ud, vd):
    # the estimator's admissible ranges (crates/rollcore/src/estimator.rs, update)
    ranges = {"roll_rate": (rr, 20), "a_y": (ay, 200), "yaw_rate": (r, 10), "u": (u, 100), "v": (v, 100),
              "u_dot": (ud, 200), "v_dot": (vd, 200)}
    bad = [k for k, (x, lim) in ranges.items() if not (math.isfinite(x) and abs(x) <= lim)]
    bad += ["dt"] * (not (math.isfinite(dt) and 0 < dt <= 1))
    try:
        phi = EST.update(dt, rr, ay, r, u, v, ud, vd)
    except ValueError as e:
        assert bad and any(k in str(e) for k in bad), (str(e), bad)
        return
    assert not bad
    assert math.isfinite(phi)


@settings(max_examples=200, deadline=None)
@given(plausible(-5, 60), plausible(-5, 5), plausible(-2, 2), plausible(-0.5, 0.5), plausible(1e-3, 0.1))
def test_prediction_model_valueerror_or_finite(u, v, r, steer, ts):
    finite = all(math.isfinite(x) for x in (u, v, r, steer, ts))
    # surely inside the model's range: the controller's speeds, T_s up to 0.1 s, driving states
    sure = finite and 2.0 <= u <= 100.0 and 0 < ts <= 0.1 and abs(v) <= 5 and abs(r) <= 2 and abs(steer) <= 0.5
    try:
        ad, bd, c = rollmpc.prediction_model(VEH, u, v, r, steer, ts)
    except ValueError as e:
        assert not sure, str(e)
        assert any(k in str(e) for k in ("u", "v", "yaw_rate", "steer", "ts", "operating point")), str(e)
        return
    assert finite and u >= 0.01 and ts > 0
    assert np.all(np.isfinite(ad)) and np.all(np.isfinite(bd))


def _replaced_or_refused(base, field, value):
    """base with field = value, or None when the value is refused by an error that names the field."""
    try:
        return base.replace(**{field: value})
    except (ValueError, TypeError) as e:
        assert field in str(e)
        return None


@settings(max_examples=150, deadline=None)
@given(st.sampled_from([f.name for f in __import__("dataclasses").fields(rollmpc.VehicleParams)]), anyf)
def test_vehicle_params_any_value(field, value):
    p = _replaced_or_refused(VEH, field, value)
    if p is None:
        return
    try:
        rollmpc.RolloverMpc(p, TUNE)   # a valid vehicle builds a controller …
    except ValueError as e:            # … unless its model is beyond discretisation (absurd values)
        assert "operating point" in str(e)


@settings(max_examples=150, deadline=None)
@given(junk, junk)
def test_condensed_qp_wrong_shapes(x0, drv):
    with pytest.raises((ValueError, TypeError)):
        rollmpc.condensed_qp(VEH, TUNE, 20.0, x0, 0.0, drv, np.zeros(5))


bad_speed = st.one_of(st.floats(max_value=0.0), st.floats(min_value=200.0001), st.just(float("nan")),
                      st.just(float("inf")), st.text(alphabet="abc-+e.", min_size=1, max_size=4))


@settings(max_examples=60, deadline=None)
@given(bad_speed, st.sampled_from(["dlc", "flick"]))
def test_cli_bad_numbers_exit_2_with_one_line(value, cmd):
    import contextlib
    import io

    from rollmpc.cli import main
    buf = io.StringIO()
    text = repr(value) if isinstance(value, float) else value
    with contextlib.redirect_stderr(buf):
        try:
            code = main([cmd, f"--speed-kmh={text}", "--out", "/tmp/rollmpc-hypo"])
        except SystemExit as e:
            code = e.code
    err = buf.getvalue()
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


@settings(max_examples=150, deadline=None)
@given(st.sampled_from([f.name for f in __import__("dataclasses").fields(rollmpc.MpcTuning)]),
       st.one_of(anyf, st.text(max_size=3), st.none()))
def test_mpc_tuning_any_value(field, value):
    t = _replaced_or_refused(TUNE, field, value)
    if t is not None:
        rollmpc.RolloverMpc(VEH, t)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from([f.name for f in __import__("dataclasses").fields(rollmpc.EstimatorTuning)]),
       st.one_of(anyf, st.text(max_size=3), st.none()))
def test_estimator_tuning_any_value(field, value):
    t = _replaced_or_refused(rollmpc.EstimatorTuning.paper_simulation(), field, value)
    if t is None:
        return
    est = rollmpc.RollEstimator(VEH, t)
    assert math.isfinite(est.update(0.01, 0.0, 2.0, 0.1, 20.0, 0.0, 0.0, 0.0))
    phi, g0, g1 = rollmpc.estimator_transition(t, 0.01)
    assert np.all(np.isfinite(phi))


@settings(max_examples=200, deadline=None)
@given(plausible(-5, 60), plausible(-5, 5), plausible(-2, 2), plausible(-1, 1), plausible(-3, 3), plausible(-0.5, 0.5))
def test_continuous_model_and_initial_state(u, v, r, roll, rr, steer):
    # the model is defined for finite inputs and u >= 0.01 m/s (eq. 14 divides by u)
    valid = all(math.isfinite(x) for x in (u, v, r, steer)) and u >= 0.01
    try:
        E, A, B, C = rollmpc.continuous_model(VEH, u, v, r, steer)
    except ValueError as e:
        assert not valid, str(e)
    else:
        assert valid
        assert np.all(np.isfinite(E)) and np.all(np.isfinite(A))
    x = rollmpc.initial_state(VEH, u, v, r, roll, rr, steer)   # a formula: returns, never crashes
    assert x.shape == (6,)


@settings(max_examples=100, deadline=None)
@given(anyf, st.one_of(junk, st.lists(anyf, min_size=4, max_size=4)), st.one_of(junk, st.lists(anyf, min_size=4, max_size=4)))
def test_plant_inputs(handwheel, torque, brake):
    from rollmpc.plants.ours.plant import Plant
    from rollmpc.plants.ours.params import PlantParams
    pl = Plant(PlantParams.paper_equinox(), 20.0)
    try:
        pl.set_inputs(handwheel, torque, brake)
    except (ValueError, TypeError) as e:
        assert str(e)
        return
    pl.step()
    assert all(math.isfinite(x) for x in pl.s)


@settings(max_examples=60, deadline=None)
@given(anyf, anyf)
def test_plant_construction(speed, dt):
    from rollmpc.plants.ours.plant import Plant
    from rollmpc.plants.ours.params import PlantParams
    valid = (not isinstance(speed, bool) and isinstance(speed, (int, float)) and math.isfinite(speed)
             and 0.0 <= speed <= 200 / 3.6 and isinstance(dt, (int, float)) and math.isfinite(dt) and 0.0 < dt <= 0.01)
    try:
        pl = Plant(PlantParams.paper_equinox(), speed, dt)
    except (ValueError, TypeError) as e:
        assert not valid and ("speed" in str(e) or "dt" in str(e)), str(e)
        return
    assert valid
    truth = pl.truth()
    assert truth["u"] == pytest.approx(speed) and pl.dt == dt and truth["roll"] == 0.0
