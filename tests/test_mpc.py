"""The MPC step: always feasible, quiet when safe, opposes the yaw, predicts by rollout, and
rejects bad input with ValueError naming the field."""
import inspect
import threading

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

import rollmpc


@pytest.mark.parametrize("seed", range(60))
def test_always_feasible_far_outside_normal_driving(veh, tune, seed):
    rng = np.random.default_rng(1000 + seed)
    u = rng.uniform(3, 45)
    st = dict(v=rng.uniform(-5, 5), yaw_rate=rng.uniform(-1.5, 1.5), roll=rng.uniform(-2.4, 2.4),
              roll_rate=rng.uniform(-3, 3), steer=rng.uniform(-0.5, 0.5))
    drv = rng.uniform(-2500, 2500, 4)          # even beyond what the motors can give
    brake = -rng.uniform(0, 3000, 4) * (rng.uniform(size=4) < 0.5)
    mpc = rollmpc.RolloverMpc(veh, tune)
    x0 = rollmpc.initial_state(veh, u, st["v"], st["yaw_rate"], st["roll"], st["roll_rate"], st["steer"])
    out = mpc.step(u, **st, driver_torque=drv, brake_torque=brake)
    assert out.status == "solved", (out, x0)
    # the default layout's box: the motors, and the hydraulic brakes below them (docs/theory.md §11)
    assert np.all(out.torque >= veh.t_min - veh.brake_max + brake - 1e-9) and np.all(out.torque <= veh.t_max + brake + 1e-9)
    assert out.slack >= 0.0
    assert np.all(np.isfinite(out.ri_predicted)) and np.all(np.isfinite(out.torque))


def test_feasible_at_ri_three(veh, tune):
    """A state whose eq. 16 RI is about 3: the slack absorbs what torque cannot."""
    mpc = rollmpc.RolloverMpc(veh, tune)
    out = mpc.step(25.0, -2.0, 1.2, 2.4, 0.5, 0.45, np.zeros(4))
    _, _, C = rollmpc.prediction_model(veh, 25.0, -2.0, 1.2, 0.45, tune.ts)
    assert float(C[0] @ mpc.last_state()) > 2.5
    assert out.status == "solved"
    assert out.slack > 1.0


@pytest.mark.parametrize("seed", range(20))
def test_inactive_when_safe(veh, tune, seed):
    rng = np.random.default_rng(seed)
    u = rng.uniform(5, 35)
    mpc = rollmpc.RolloverMpc(veh, tune)
    st = dict(v=rng.uniform(-0.2, 0.2), yaw_rate=rng.uniform(-0.1, 0.1), roll=rng.uniform(-0.01, 0.01),
              roll_rate=rng.uniform(-0.05, 0.05), steer=rng.uniform(-0.02, 0.02))
    for _ in range(3):
        out = mpc.step(u, **st, driver_torque=np.zeros(4))
        assert out.status == "solved"
        assert np.max(np.abs(out.ri_predicted)) < 0.5 * tune.ri_max
        assert np.all(np.abs(out.torque_adjustment) < 1.0), out.torque_adjustment


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_adjustment_opposes_the_yaw_rate(veh, tune, sign):
    """Left turn (sign +1: r > 0, RI > 0 by docs/theory.md §1) and its mirror, RI above RI_max;
    eq. 16 as the output (the paper's, whose row the torques reach within the horizon)."""
    tune = tune.replace(ri_output="eq16")
    u, v, r, roll, steer = 22.0, -0.3 * sign, 0.45 * sign, 0.12 * sign, 0.12 * sign
    drv = np.full(4, 200.0)
    mpc = rollmpc.RolloverMpc(veh, tune)
    out = mpc.step(u, v, r, roll, 0.0, steer, drv)
    assert out.status == "solved"
    H, g, A, b, lb, ub = mpc.last_qp()
    n_p = tune.n_p
    y_free = tune.ri_max - b[:n_p]                 # + rows: b = RI_max − y_free
    phi = A[:n_p].copy()
    phi[:, 4::5] = 0.0                             # torque part of the forced response
    y_driver = y_free + phi @ np.tile(np.append(drv, 0.0), tune.n_c)
    assert np.max(sign * y_driver) > tune.ri_max, "the test state must violate RI_max"
    _, _, Bc, _ = rollmpc.continuous_model(veh, u, v, r, steer)
    yaw_moment = float(Bc[0, :4] @ out.torque_adjustment)   # M_Fx of eq. 10 [N·m] (E·ẋ row 1)
    assert sign * yaw_moment < -100.0, yaw_moment
    assert np.max(sign * out.ri_predicted) < np.max(sign * y_driver) - 0.01


def test_prediction_is_an_explicit_rollout(veh, tune):
    """The step's prediction is the rollout of the affine model at the unclamped slip angles
    (the first step has no steer preview: no previous steer)."""
    tune = tune.replace(tyre_model="brush")   # the affine case; the linear one has e = 0, y0 = 0
    mpc = rollmpc.RolloverMpc(veh, tune)
    st = (21.0, -0.4, 0.5, 0.1, 0.2, 0.14)
    out = mpc.step(*st, [300.0, 300.0, 300.0, 300.0])
    z, *_ = mpc.last_solution()
    u, v, r, roll, roll_rate, steer = st
    x = mpc.last_state()
    raw = rollmpc.initial_state(veh, u, v, r, roll, roll_rate, steer)
    np.testing.assert_array_equal(x, raw)   # no clamp by default (friction_limit 0)
    Ad, Bd, C, e, y0 = rollmpc.affine_prediction_model(veh, tune, u, v, r, steer, raw[2], raw[3])
    assert abs(y0) > 0.01   # the front axle is past its linear range here: the model is affine
    ys = []
    for k in range(tune.n_p):
        i = min(k, tune.n_c - 1)
        x = Ad @ x + Bd @ z[5 * i:5 * i + 5] + e
        ys.append(float(C[0] @ x) + y0)
    np.testing.assert_allclose(out.ri_predicted, ys, rtol=0, atol=1e-12)


def test_linear_tyre_is_the_papers_model(veh, tune):
    lin = tune.replace(tyre_model="linear")
    Ad, Bd, C, e, y0 = rollmpc.affine_prediction_model(veh, lin, 21.0, -0.4, 0.5, 0.14, 0.1, 0.05)
    A2, B2, C2 = rollmpc.prediction_model(veh, 21.0, -0.4, 0.5, 0.14, lin.ts)
    np.testing.assert_array_equal(Ad, A2)
    np.testing.assert_array_equal(Bd, B2)
    assert np.all(e == 0) and y0 == 0


def test_low_speed_is_inactive(veh, tune):
    mpc = rollmpc.RolloverMpc(veh, tune)
    out = mpc.step(1.0, 0.0, 0.5, 0.1, 0.0, 0.3, [50.0, 50.0, 50.0, 50.0])
    assert out.status == "inactive"
    np.testing.assert_array_equal(out.torque_adjustment, np.zeros(4))
    np.testing.assert_array_equal(out.torque, [50.0] * 4)


def test_reproducible_bit_for_bit(veh, tune):
    def run():
        mpc = rollmpc.RolloverMpc(veh, tune)
        outs = []
        for k in range(30):
            o = mpc.step(22.0, -0.2, 0.3 + 0.01 * k, 0.05 + 0.003 * k, 0.1, 0.1, [100.0] * 4)
            outs.append(np.concatenate([o.torque, [o.slack], o.ri_predicted]))
        return np.array(outs)
    np.testing.assert_array_equal(run(), run())


@pytest.mark.parametrize("solver", ["active_set", "dense"])
def test_step_from_threads(veh, tune, solver):
    """Steps of separate controllers in threads agree: with the GIL held through the active set's
    short step and released around the interior point's."""
    tune = tune.replace(solver=solver)
    results = {}

    def work(i):
        mpc = rollmpc.RolloverMpc(veh, tune)
        results[i] = [mpc.step(22.0, -0.3, 0.45, 0.12, 0.0, 0.12, [0.0] * 4).torque for _ in range(50)]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(1, 4):
        np.testing.assert_array_equal(np.array(results[0]), np.array(results[i]))


GOOD = dict(u=20.0, v=0.0, yaw_rate=0.1, roll=0.01, roll_rate=0.0, steer=0.02, driver_torque=[0.0] * 4)


@pytest.mark.parametrize("field", ["u", "v", "yaw_rate", "roll", "roll_rate", "steer"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_state_raises_value_error(veh, tune, field, value):
    mpc = rollmpc.RolloverMpc(veh, tune)
    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        mpc.step(**(GOOD | {field: value}))
    assert mpc.step(**GOOD).status == "solved"   # nothing lost


@pytest.mark.parametrize("torque, exc, msg", [
    ([0.0] * 3, ValueError, "driver_torque must have 4 elements, got 3"),
    ([0.0] * 5, ValueError, "driver_torque must have 4 elements, got 5"),
    ([0.0, float("nan"), 0.0, 0.0], ValueError, "driver_torque"),
    ("abcd", TypeError, "driver_torque"),
    (None, TypeError, "driver_torque"),
    # float64 arrays, which the bindings read in place
    (np.zeros(3), ValueError, "driver_torque must have 4 elements, got 3"),
    (np.zeros(10)[::2], ValueError, "driver_torque must have 4 elements, got 5"),
    (np.zeros((2, 2)), TypeError, "driver_torque must be a sequence of 4 numbers"),
    (np.array([0.0, np.nan, 0.0, 0.0]), ValueError, "driver_torque"),
    (np.array([0.0, np.inf, 0.0, 0.0])[::-1], ValueError, "driver_torque"),
])
def test_bad_torque_arrays(veh, tune, torque, exc, msg):
    mpc = rollmpc.RolloverMpc(veh, tune)
    with pytest.raises(exc, match=msg):
        mpc.step(**(GOOD | {"driver_torque": torque}))
    assert mpc.step(**GOOD).status == "solved"   # nothing lost


@pytest.mark.parametrize("field", ["driver_torque", "brake_torque"])
@pytest.mark.parametrize("make", [
    lambda x: list(x),
    lambda x: tuple(x),
    lambda x: np.array(x),                                  # float64, read in place
    lambda x: np.repeat(np.array(x), 2)[::2],               # float64 with a stride of 16 bytes
    lambda x: np.array(x)[::-1][::-1],                      # negative strides, then back
    lambda x: np.array(x, dtype=np.float32),                # not float64: the sequence path
    lambda x: np.array(x, dtype=np.int64),
    lambda x: np.array(x, dtype=">f8" if np.little_endian else "<f8"),   # float64, other byte order
], ids=["list", "tuple", "f64", "strided", "reversed-twice", "f32", "int", "f64-swapped"])
def test_every_form_of_a_torque_gives_the_same_step(veh, tune, field, make):
    """The bindings read a 1-D float64 array in place and anything else through the sequence
    protocol: both must give the same numbers, so the same step bit for bit (a float64 array of
    the other byte order takes the sequence path too). (Whole numbers of N·m, exact in float32
    and int64 too.)"""
    vals = [-120.0, -35.0, -80.0, -10.0] if field == "brake_torque" else [40.0, -12.0, 100.0, 7.0]
    ref_mpc, mpc = rollmpc.RolloverMpc(veh, tune), rollmpc.RolloverMpc(veh, tune)
    for k in range(3):
        state = dict(GOOD, u=20.0 + k, steer=0.02 + 0.01 * k)
        a = ref_mpc.step(**(state | {field: vals}))
        b = mpc.step(**(state | {field: make(vals)}))
        assert a.status == b.status == "solved"
        np.testing.assert_array_equal(a.torque_adjustment, b.torque_adjustment)
        np.testing.assert_array_equal(a.ri_predicted, b.ri_predicted)


def test_simulate_positional_calls_match_the_signatures(veh, tune):
    """`simulate` passes the controller's and the estimator's arguments by position (keywords
    cost several µs a call, docs/performance.md): the order it relies on is the bindings', and a
    positional call is the keyword call bit for bit. Fails if a parameter is inserted or moved."""
    step = list(inspect.signature(rollmpc.RolloverMpc.step).parameters)[1:]
    assert step == ["u", "v", "yaw_rate", "roll", "roll_rate", "steer", "driver_torque", "brake_torque",
                    "strict", "lateral_accel", "longitudinal_accel"]
    update = list(inspect.signature(rollmpc.RollEstimator.update).parameters)[1:]
    assert update == ["dt", "roll_rate", "a_y", "yaw_rate", "u", "v", "u_dot", "v_dot", "road_bank", "strict"]
    est_tune = rollmpc.EstimatorTuning.paper_simulation()
    kw_mpc, pos_mpc = rollmpc.RolloverMpc(veh, tune), rollmpc.RolloverMpc(veh, tune)
    kw_est, pos_est = rollmpc.RollEstimator(veh, est_tune), rollmpc.RollEstimator(veh, est_tune)
    drv = np.array([40.0, -12.0, 100.0, 7.0])
    for k in range(4):
        st = (20.0 + k, 0.3, 0.4 + 0.05 * k, 0.03, 0.1, 0.04)
        a = kw_mpc.step(*st, drv, strict=False, lateral_accel=6.5, longitudinal_accel=-2.0)
        b = pos_mpc.step(*st, drv, None, False, 6.5, -2.0)
        assert a.status == b.status == "solved"
        np.testing.assert_array_equal(a.torque_adjustment, b.torque_adjustment)
        np.testing.assert_array_equal(a.ri_predicted, b.ri_predicted)
        meas = (0.01, 0.1, 6.5, 0.4, 20.0, 0.3, 0.1, 0.2)
        kw_est.update(*meas, strict=False)
        pos_est.update(*meas, 0.0, False)
        assert kw_est.roll == pos_est.roll
    assert kw_mpc.friction_estimate == pos_mpc.friction_estimate


def test_the_measured_longitudinal_accel_reaches_the_axle_rows(veh, tune):
    """ri_constraint="axle_measured": braking (a_x < 0) unloads the rear axle, so the plan at a
    high RI differs from the static split's; no a_x, a NaN or an absurd one is the static split
    (the sample is skipped, never an error, strict or not); the whole-car bound ignores it."""
    def plan(t, a_x, strict=True):
        out = rollmpc.RolloverMpc(veh, t).step(22.0, -0.3, 0.45, 0.12, 0.0, 0.12, [0.0] * 4, None, strict, None, a_x)
        assert out.status == "solved"
        return out.torque
    axle = tune.replace(ri_constraint="axle_measured")
    still = plan(axle, None)
    for a_x in (0.0, float("nan"), 1e9):
        np.testing.assert_array_equal(plan(axle, a_x), still)
        np.testing.assert_array_equal(plan(axle, a_x, strict=False), still)
    assert np.max(np.abs(plan(axle, -6.0) - still)) > 1.0
    np.testing.assert_array_equal(plan(tune, -6.0), plan(tune, None))


def test_positive_brake_torque_raises(veh, tune):
    mpc = rollmpc.RolloverMpc(veh, tune)
    with pytest.raises(ValueError, match="brake_torque"):
        mpc.step(**GOOD, brake_torque=[0.0, 0.0, 10.0, 0.0])


def test_numpy_inputs_accepted(veh, tune):
    mpc = rollmpc.RolloverMpc(veh, tune)
    out = mpc.step(np.float64(20.0), 0.0, 0.1, 0.01, 0.0, 0.02, np.zeros(4, dtype=np.float32), np.zeros(4))
    assert out.status == "solved"
    assert out.torque.shape == (4,) and out.ri_predicted.shape == (tune.n_p,)
    assert isinstance(out.status, str) and isinstance(out.iterations, int) and out.solve_time_s > 0


@pytest.mark.parametrize("solver", ["active_set", "dense"])
def test_solvers_and_clarabel_agree_on_the_recorded_points(veh, solver):
    """The default active set (hot-started step to step, as in the loop) and the dense interior
    point against clarabel over the recorded fishhook: first move within 0.5 N·m, objective within
    1e-6 relative, predicted RI within 1e-5 (clarabel stops at its gap and feasibility tolerances,
    1e-8 in its scaled units, which leaves the RI about 1e-6 off where the box's edges bind: 1.4e-6
    seen), no fallback."""
    from pathlib import Path
    pts = np.loadtxt(Path(__file__).parent.parent / "benches" / "data" / "fishhook_50mph.csv", delimiter=",", skiprows=2)
    t = rollmpc.MpcTuning.paper_simulation()
    assert t.solver == "active_set"
    mine, clar = rollmpc.RolloverMpc(veh, t.replace(solver=solver)), rollmpc.RolloverMpc(veh, t.replace(solver="clarabel"))
    for p in pts:
        a, b = mine.step(*p[:6], p[6:10]), clar.step(*p[:6], p[6:10])
        assert a.status == "solved" and b.status == "solved"
        assert np.max(np.abs(a.torque - b.torque)) < 0.5
        np.testing.assert_allclose(a.ri_predicted, b.ri_predicted, atol=1e-5)
        H, g = mine.last_qp()[:2]
        obj = lambda z: 0.5 * z @ H @ z + g @ z  # noqa: E731
        za, zb = mine.last_solution()[0], clar.last_solution()[0]
        assert abs(obj(za) - obj(zb)) <= 1e-6 * abs(obj(zb)) + 1e-8
    assert mine.fallback_count == 0


def test_unknown_solver_name_is_a_value_error(tune, veh):
    with pytest.raises(ValueError, match="solver"):
        tune.replace(solver="qpoases")


_f = lambda a, b: st.floats(a, b, allow_nan=False)  # noqa: E731


@settings(max_examples=2000, deadline=None)
@given(u=_f(4.0, 40.0), v=_f(-2.0, 2.0), r=_f(-0.8, 0.8), roll=_f(-0.15, 0.15), rr=_f(-0.8, 0.8),
       steer=_f(-0.15, 0.15), drv=st.lists(_f(-900.0, 900.0), min_size=4, max_size=4),
       brake=st.lists(_f(-1500.0, 0.0), min_size=4, max_size=4), lane_change=st.booleans())
# a state where clarabel, the reference, stops at its reduced accuracy (its torques within 1e-4 N·m
# of the default solver's, slack 1.2e-8): hypothesis found it
@example(u=39.0, v=1.8939035454483868, r=0.4925122358754983, roll=0.0, rr=-0.19999999999999996,
         steer=-0.14881645160342297, drv=[-1.0, 0.0, -800.4259183872957, 0.0],
         brake=[-1.0, 0.0, -800.4259183872957, 0.0], lane_change=False)
def test_dense_matches_clarabel_on_random_states(veh, u, v, r, roll, rr, steer, drv, brake, lane_change):
    """Issue 7's checks from Python over 2000 hypothesis states: the default solver itself solves
    (no clarabel fallback), objective within 1e-6 relative of clarabel's, first move within
    1 N·m (clarabel's own accuracy: at its gap tolerance 1e-8 a torque's cost r_T·T² leaves it
    up to about 0.7 N·m off; hypothesis found 0.56 N·m at u = 34.8 m/s), constraint violation below 1e-7 (SI units, N·m and RI). The absolute floor of the
    objective check is clarabel's own gap tolerance, 1e-8: where nothing binds the optimum is
    about 0 and clarabel stops up to 1e-8 above it (hypothesis found one at 3.8e-9, the dense
    solver's at 4.3e-10). The reference may stop at its reduced accuracy ("almost_solved") on a
    rare state, as in the Rust twin of this test (crates/rollcore/tests/dense_vs_clarabel.rs): its
    answer is still held to the tolerances below."""
    t = rollmpc.MpcTuning.paper_double_lane_change() if lane_change else rollmpc.MpcTuning.paper_simulation()
    dense, clar = rollmpc.RolloverMpc(veh, t), rollmpc.RolloverMpc(veh, t.replace(solver="clarabel"))
    a = dense.step(u, v, r, roll, rr, steer, drv, brake)
    b = clar.step(u, v, r, roll, rr, steer, drv, brake)
    assert a.status == "solved" and b.status in ("solved", "almost_solved")
    H, g, A, bb, lb, ub = dense.last_qp()
    za, zb = dense.last_solution()[0], clar.last_solution()[0]
    obj = lambda z: 0.5 * z @ H @ z + g @ z  # noqa: E731
    assert abs(obj(za) - obj(zb)) <= 1e-6 * abs(obj(zb)) + 1e-8
    assert np.max(np.abs(a.torque - b.torque)) <= 1.0
    viol = max(np.max(A @ za - bb), np.max(lb - za), np.max(za - ub))
    assert viol < 1e-7


def test_qp_runner_resolves_the_mpcs_qp_with_every_solver(veh, tune):
    """QpRunner (benches/compare.py's door to the Rust solvers) solves exactly the QP the MPC
    built: every solver's first move within 0.5 N·m of the MPC's, the active set's hot solve as
    exact as its cold one, a timing that is a time."""
    mpc = rollmpc.RolloverMpc(veh, tune)
    runner = rollmpc._core.QpRunner(veh, tune)
    out = mpc.step(22.0, -0.3, 0.45, 0.12, 0.0, 0.12, np.zeros(4))
    assert out.status == "solved" and np.max(np.abs(out.torque_adjustment)) > 100.0
    for solver in ("active_set", "dense", "clarabel", "active_set"):
        status, iters, seconds, z = runner.solve(mpc, solver)
        assert status == "solved" and iters >= 0 and 0.0 < seconds < 1.0
        assert np.max(np.abs(z[:4] - out.torque)) < 0.5, solver
    with pytest.raises(ValueError, match="solver"):
        runner.solve(mpc, "simplex")
    other = rollmpc.RolloverMpc(veh, tune.replace(n_p=20))
    with pytest.raises(ValueError, match="n_p"):
        runner.solve(other, "dense")
