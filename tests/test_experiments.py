"""The paper's results reproduced on the real closed loop (issue 5, docs/theory.md §9)."""

import numpy as np
import pytest

from rollmpc.studies import experiments as ex
from figures import FISHHOOK_AMPLITUDE

# one worker for the module (its module-scoped fixtures computed once under pytest -n)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("experiments")]

AMPLITUDE = FISHHOOK_AMPLITUDE   # 6.5 x the plant's SWA_0.3g (tests/figures.py, pinned by test_readme_figures)


def yaw_moment(run):
    """M_Fx of eq. 10 of the torque adjustments [N·m], per sample."""
    from rollmpc.plants.ours.params import PlantParams
    p = PlantParams.paper_equinox()
    d = run.delta
    c, s = np.cos(d), np.sin(d)
    lev = np.stack([(2 * p.l_f * s - p.w_f * c), (2 * p.l_f * s + p.w_f * c),
                    -p.w_r * np.ones_like(d), p.w_r * np.ones_like(d)], axis=1) / (2 * p.r_e)
    return np.sum(lev * run.adjustment, axis=1)


@pytest.fixture(scope="module", params=[1, -1], ids=["left", "right"])
def controlled_fishhook(request):
    return ex.fishhook(50.0, AMPLITUDE, request.param, controller=True)


def test_controlled_fishhook_at_50_mph(controlled_fishhook):
    r = controlled_fishhook
    kf = r.key_figures()
    assert not r.two_inch_lift and not r.rolled_over, kf
    assert kf["peak_abs_roll_deg"] <= 8.0, kf
    assert kf["peak_abs_ri_true"] <= 0.90, kf
    assert kf["mpc_steps_solved"] == kf["mpc_steps"]
    # the controller acts, and its yaw moment opposes the yaw rate
    mz = yaw_moment(r)
    active = np.abs(mz) > 200.0
    assert active.sum() > 100
    opposing = np.sign(mz[active]) != np.sign(r.yaw_rate[active])
    assert opposing.mean() >= 0.9, opposing.mean()


def test_estimator_in_the_loop_fishhook(controlled_fishhook):
    kf = controlled_fishhook.key_figures()
    assert kf["roll_est_rms_deg"] <= 0.3 and kf["roll_est_max_err_deg"] <= 1.0, kf


@pytest.fixture(scope="module")
def dlc():
    return {c: ex.double_lane_change(controller=c) for c in (False, True)}


@pytest.fixture(scope="module")
def flick():
    return {c: ex.flick(controller=c) for c in (False, True)}


# The thresholds, derived rather than read off today's output:
# - uncontrolled, the paper's experiments exceed their RI_max (Fig. 15, Fig. 19): off > RI_max;
# - controlled, the validation matrix's rule (docs/validation.md): peak true RI ≤ RI_max + 0.10;
# - and the controller must lower the peak by a margin (0.05) far above the seed-to-seed scatter
#   of the sensors (< 0.002 over seeds 0, 7, 8, 9 for both runs).
MARGIN = 0.05


def _ri_held(runs: dict, ri_max: float):
    """The key figures (off, on) after the three RI checks above, and the estimator's in both."""
    off, on = runs[False].key_figures(), runs[True].key_figures()
    assert runs[True].ri_max == ri_max
    assert off["peak_abs_ri_true"] > ri_max, off
    assert on["peak_abs_ri_true"] <= ri_max + 0.10, on
    assert on["peak_abs_ri_true"] <= off["peak_abs_ri_true"] - MARGIN
    for kf in (off, on):
        assert kf["roll_est_rms_deg"] <= 0.3 and kf["roll_est_max_err_deg"] <= 1.0, kf
    return off, on


def test_double_lane_change(dlc):
    off, on = _ri_held(dlc, 0.65)
    # The paper's car drifted less with the controller; ours, braking the outer front wheel,
    # drifts more (1.96° -> 2.4°, README "Not reproduced"), but stays far from a spin.
    assert on["peak_abs_sideslip_deg"] <= 7.0, on
    for kf in (off, on):
        assert not kf["rolled_over"]


def test_flick(flick):
    _ri_held(flick, 0.60)


def test_closed_loop_is_reproducible_bit_for_bit():
    a = ex.flick(controller=True, seed=7)
    b = ex.flick(controller=True, seed=7)
    c = ex.flick(controller=True, seed=8)
    for name in ("roll", "roll_est", "adjustment", "ri_true"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.roll_est, c.roll_est)
