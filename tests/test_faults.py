"""Faults in the closed loop (robustness issue): no exception, no NaN in the torque command,
limits respected, no roll-over for any fault where the healthy controller had margin."""
import numpy as np
import pytest

import rollmpc
from rollmpc.loop.faults import campaign
from figures import FISHHOOK_AMPLITUDE

# one worker for the module (its module-scoped fixtures computed once under pytest -n)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("faults")]


@pytest.fixture(scope="module")
def rows():
    return campaign()


def test_every_fault_is_survived(rows):
    healthy = {r["maneuver"]: r for r in rows if r["fault"].startswith("none")}
    assert len(rows) == 2 * 13
    for r in rows:
        assert r["torque_finite"] and r["torque_within_limits"], r["fault"]
        h = healthy[r["maneuver"]]
        if h["peak_abs_ri_true"] < 0.95:          # the healthy controller had margin
            assert not r["rolled_over"] and not r["two_inch_lift"], (r["maneuver"], r["fault"])


def test_degraded_status_is_reported_and_bounded(rows):
    by = {(r["maneuver"], r["fault"]): r for r in rows}
    nan_rr = by[("fishhook 50 mph", "roll rate NaN burst (0.3 s)")]
    assert "degraded" in nan_rr["mpc_statuses"] and 0 < nan_rr["mpc_degraded_s"] <= 0.35
    gps = by[("fishhook 50 mph", "GPS lost (1 s)")]
    assert 0.9 <= gps["estimator_degraded_s"] <= 1.1
    qp = by[("fishhook 50 mph", "forced QP failure (100 ms)")]
    assert "max_iterations" in qp["mpc_statuses"]


def test_dead_motor_gets_no_torque(rows):
    r = next(x for x in rows if x["fault"] == "motor fl dead" and x["maneuver"] == "fishhook 50 mph")["_run"]
    # the dead motor gives nothing: its wheel is never driven, only (by the hydraulic brake) braked
    assert np.all(r.torque_cmd[:, 0] <= 0.0)
    assert np.all(r.brake[:, 0] <= 0.0)
    assert np.max(np.abs(r.adjustment[:, 1:])) > 100.0   # the others carry the yaw moment


def test_tolerant_mpc_holds_then_releases(veh, tune):
    mpc = rollmpc.RolloverMpc(veh, tune)
    good = (22.0, -0.3, 0.45, 0.12, 0.0, 0.12)
    a = mpc.step(*good, [0.0] * 4, strict=False)
    assert a.status == "solved" and np.max(np.abs(a.torque_adjustment)) > 100
    bad = (22.0, -0.3, 0.45, float("nan"), 0.0, 0.12)
    for k in range(5):
        o = mpc.step(*bad, [0.0] * 4, strict=False)
        assert o.status == "degraded"
        np.testing.assert_allclose(o.torque_adjustment, a.torque_adjustment)
    o = mpc.step(*bad, [float("nan"), 0.0, 0.0, 0.0], strict=False)
    assert o.status == "degraded" and np.all(o.torque_adjustment == 0.0) and np.all(np.isfinite(o.torque))
    with pytest.raises(ValueError):
        mpc.step(*bad, [0.0] * 4)            # strict (the default) still raises
    assert mpc.step(*good, [0.0] * 4, strict=False).status == "solved"


def test_tolerant_estimator_replaces_signals(veh):
    est = rollmpc.RollEstimator(veh, rollmpc.EstimatorTuning.paper_simulation())
    for _ in range(200):
        est.update(0.01, 0.0, 5.0, 0.25, 20.0, 0.0, 0.0, 0.0, strict=False)
    phi0 = est.roll
    assert est.degraded == []
    for _ in range(100):
        phi = est.update(0.01, 0.0, 5.0, 0.25, float("nan"), 0.0, 0.0, 0.0, strict=False)
    assert est.degraded == ["gps"] and est.gamma2 == 1.0 and est.degraded_time == pytest.approx(1.0)
    # without GPS it converges to eq. 3's stationary roll
    assert phi == pytest.approx(veh.m_s * veh.h_r * 5.0 / veh.k_phi, rel=1e-3)
    est.update(float("nan"), float("inf"), float("nan"), 0.25, 20.0, 0.0, 0.0, 0.0, strict=False)
    assert set(est.degraded) == {"dt", "roll_rate", "a_y"} and np.isfinite(est.roll)
    assert abs(phi - est.roll) < 0.005      # a_y and roll rate lost: the estimate holds
    assert abs(phi0) < 0.01                 # (with GPS, a_y = r·u meant no roll: eq. 1 dominates)


def test_a_dead_motor_stays_dead_beside_another_fault():
    """Two faults at once: the sensor fault must not give the dead motor its torque back."""
    from rollmpc.loop.faults import fault_set
    from rollmpc.studies.maneuvers import MPH, Fishhook
    from rollmpc.plants.ours.params import PlantParams
    from rollmpc.loop.simulate import simulate
    fs = fault_set(1.0)
    dead = next(f for f in fs if f.kind == "motor_dead")
    r = simulate(Fishhook(amplitude=FISHHOOK_AMPLITUDE, speed=50 * MPH), PlantParams.paper_equinox(), faults=[dead, fs[0]])
    # never driven; braked only by its hydraulic brake
    assert np.all(r.torque_cmd[:, 0] <= 0.0) and not r.rolled_over
