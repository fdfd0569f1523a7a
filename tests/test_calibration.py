"""Calibration of the plant against the paper (issue 4): SISM, the uncontrolled fishhook pattern
(`rollmpc nhtsa --no-controller`: the command line's sweep is the pattern's runs), the
experiment's drifting car, eq. 16 against the true RI."""
import json

import numpy as np
import pytest
from cli_helpers import run_cli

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


@pytest.fixture(scope="module")
def nhtsa(swa, tmp_path_factory):
    """`rollmpc nhtsa --no-controller --json` at 6.5 × this module's SWA_0.3g: (the process, its
    JSON, the amplitude [deg])."""
    amp_deg = 6.5 * 0.5 * (swa[1] + swa[-1])
    r = run_cli("nhtsa", "--no-controller", "--swa-deg", repr(amp_deg), "--out", tmp_path_factory.mktemp("n") / "n",
                "--json")
    return r, json.loads(r.stdout.strip().splitlines()[-1]) if r.returncode == 0 else None, amp_deg


@pytest.mark.parametrize("direction", ["left", "right"])
def test_uncontrolled_fishhook_pattern_of_the_paper(nhtsa, direction):
    """C.G. 0.747 m: no two-inch lift at 35, 40, 45 mph; two-inch lift and roll-over at 47.5, 50."""
    r, d, _ = nhtsa
    assert r.returncode == 0, r.stderr
    runs = {x["speed_mph"]: x for x in d["runs"] if x["direction"] == direction}
    assert sorted(runs) == [35.0, 40.0, 45.0, 47.5, 50.0]
    for mph, fails in ((35, False), (40, False), (45, False), (47.5, True), (50, True)):
        k = runs[mph]
        assert k["two_inch_lift"] == fails, (mph, k)
        assert k["rolled_over"] == fails, (mph, k)
        if fails:
            assert k["peak_abs_roll_deg"] >= 59.0


def test_the_nhtsa_sweep_json_has_every_run_and_key(nhtsa):
    from test_cli_runs import KEYS
    r, d, amp_deg = nhtsa
    assert r.returncode == 0, r.stderr
    assert d["swa_fishhook_deg"] == pytest.approx(amp_deg)
    assert len(d["runs"]) == 10
    for x in d["runs"]:
        assert {"speed_mph", "direction", "controller", *KEYS} <= x.keys() and x["controller"] in (False, "off")


@pytest.mark.parametrize("direction", [1, -1])
def test_experiment_cg_drifts_instead_of_rolling(swa, direction):
    amp = 6.5 * 0.5 * (swa[1] + swa[-1]) * DEG
    r = simulate(Fishhook(amplitude=amp, speed=50 * MPH, direction=direction), PlantParams.paper_equinox(0.647),
                 controller=False)
    assert not r.rolled_over and not r.two_inch_lift
