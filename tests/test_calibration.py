"""Calibration of the plant against the paper (issue 4): SISM, the uncontrolled fishhook pattern,
the experiment's drifting car, eq. 16 against the true RI."""
import numpy as np
import pytest

from rollmpc.studies.maneuvers import DEG, MPH, Fishhook, Sism, sism_swa_at
from rollmpc.plants.ours.params import PlantParams
from rollmpc.loop.simulate import simulate

# one worker for the module (its module-scoped fixtures computed once under pytest -n)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("calibration")]


@pytest.fixture(scope="module")
def sism_runs():
    pp = PlantParams.paper_equinox()
    return {d: simulate(Sism(direction=d), pp, controller=False, dt=0.002) for d in (1, -1)}


@pytest.fixture(scope="module")
def swa(sism_runs):
    return {d: sism_swa_at(r.handwheel, r.a_y) / DEG for d, r in sism_runs.items()}


def test_sism_swa_03g_within_15_percent_of_the_paper(swa):
    avg = 0.5 * (swa[1] + swa[-1])
    assert abs(avg - 26.6) <= 0.15 * 26.6, swa
    assert abs(swa[1] - 26.76) <= 0.15 * 26.76 and abs(swa[-1] - 26.51) <= 0.15 * 26.51


def test_eq16_tracks_the_true_ri_in_sism(sism_runs):
    for r in sism_runs.values():
        sel = np.abs(r.a_y) <= 0.375 * 9.81     # the linear-range part that SISM characterises
        err = np.abs(r.ri_eq16[sel] - r.ri_true[sel])
        assert np.max(err) <= 0.05, np.max(err)
        assert np.max(np.abs(r.ri_true[sel])) > 0.3


@pytest.mark.parametrize("direction", [1, -1])
def test_uncontrolled_fishhook_pattern_of_the_paper(swa, direction):
    """C.G. 0.747 m: no two-inch lift at 35, 40, 45 mph; two-inch lift and roll-over at 47.5, 50."""
    amp = 6.5 * 0.5 * (swa[1] + swa[-1]) * DEG
    pp = PlantParams.paper_equinox()
    for mph, fails in ((35, False), (40, False), (45, False), (47.5, True), (50, True)):
        r = simulate(Fishhook(amplitude=amp, speed=mph * MPH, direction=direction), pp, controller=False)
        assert r.two_inch_lift == fails, (mph, r.key_figures())
        assert r.rolled_over == fails, (mph, r.key_figures())
        if fails:
            assert r.key_figures()["peak_abs_roll_deg"] >= 59.0


@pytest.mark.parametrize("direction", [1, -1])
def test_experiment_cg_drifts_instead_of_rolling(swa, direction):
    amp = 6.5 * 0.5 * (swa[1] + swa[-1]) * DEG
    r = simulate(Fishhook(amplitude=amp, speed=50 * MPH, direction=direction), PlantParams.paper_equinox(0.647),
                 controller=False)
    assert not r.rolled_over and not r.two_inch_lift
