"""Every figure README.md states in "What it reproduces", read from README.md itself and asserted
against a run at the precision README prints it (half a unit of its last digit, plus the stated
slack): a change that moves a figure fails here until the README moves with it. The runs are
`rollmpc demo`'s, run here once on the command line (the SISM, then the fishhook at 6.5 × its
SWA_0.3g, the lane change and the flick, controller off and on, `rt` sensors: its demo.json),
whose report this module checks too, and the same three maneuvers with `consumer` sensors. The
uncontrolled NHTSA pattern is tests/test_calibration.py's."""
from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np
import pytest

from rollmpc.studies import experiments as ex

from cli_helpers import run_cli
from figures import SWA_03G_DEG

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("readme_figures")]

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def row(label: str) -> list[str]:
    """The numbers of README's "What it reproduces" row starting with `label`, "here" column, as
    printed (strings: their decimals give the precision)."""
    for line in README.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith(label):
            return re.findall(r"\d+(?:\.\d+)?", cells[2])
    raise AssertionError(f"README.md has no row {label!r}")


def close(value: float, printed: str, slack: float = 0.0) -> bool:
    """`value` rounds to `printed` (half a unit of its last digit, + slack)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(value - float(printed)) <= 0.5 * 10.0**-decimals + slack + 1e-12


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """`rollmpc demo` on the command line: (its CompletedProcess, its output folder, the wall time)."""
    out = tmp_path_factory.mktemp("demo") / "demo"
    t0 = time.time()
    r = run_cli("demo", "--out", out)
    return r, out, time.time() - t0


@pytest.fixture(scope="module")
def runs(demo):
    """Each run's key figures (`RunResult.key_figures()`; demo.json's for the demo's runs) by
    (maneuver, controller, sensors), and the SISM's SWA_0.3g left and right [deg]."""
    r, out, _ = demo
    assert r.returncode == 0, r.stderr
    d = json.loads((out / "demo.json").read_text())
    fishhook, dlc, flick = (next(v for k, v in d.items() if k.startswith(name))
                            for name in ("fishhook 50 mph", "double lane change", "flick"))
    sism = d["sism"]
    out = {"sism": (sism["swa_03g_left_deg"], sism["swa_03g_right_deg"])}
    amp = np.radians(sism["swa_fishhook_deg"])
    for name, runs_of in (("fishhook", fishhook), ("dlc", dlc), ("flick", flick)):
        for controller, key in ((True, "on"), (False, "off")):
            out[(name, controller, "rt")] = runs_of[key]
    out[("fishhook", True, "consumer")] = ex.fishhook(50.0, amp, 1, True, sensors="consumer").key_figures()
    out[("dlc", True, "consumer")] = ex.double_lane_change(controller=True, sensors="consumer").key_figures()
    out[("flick", True, "consumer")] = ex.flick(controller=True, sensors="consumer").key_figures()
    return out


def test_demo_writes_a_report_quickly(demo):
    r, out, wall_s = demo
    assert r.returncode == 0, r.stderr
    assert wall_s < 180
    report = (out / "report.md").read_text()
    assert "| peak_abs_ri_true |" in report and "![" in report
    assert "report:" in r.stdout
    # the paper's figures one by one, each with the paper's claim and this run's figure
    for fig in ("Fig. 4 ", "Fig. 5 ", "Fig. 6–7", "Fig. 8 ", "Fig. 9 ", "Fig. 12", "Fig. 13", "Fig. 14", "Fig. 15",
                "Fig. 16", "Fig. 17", "Fig. 18", "Fig. 19", "Fig. 20", "Fig. 21"):
        row = next(line for line in report.splitlines() if line.startswith(f"| {fig}"))
        assert row.count("|") == 4, row          # three cells: no stray pipe inside a cell
    assert (out / "run1_path.png").stat().st_size > 5000
    assert "cone_hits" in report
    # the controller-off column does not claim a prediction
    pred = next(line for line in report.splitlines() if line.startswith("| peak_abs_ri_predicted |"))
    assert pred.split("|")[2].strip() == "-"


def test_sism(runs):
    left, right = runs["sism"]
    (here,) = row("SWA_0.3g at 50 mph")
    assert here == f"{SWA_03G_DEG:.2f}"  # the other tests' fishhook amplitude (tests/figures.py)
    assert close(left, here) and close(right, here)


def test_controlled_fishhook(runs):
    k = runs[("fishhook", True, "rt")]
    roll, ri, sideslip, exit_mph = row("controlled fishhook 50 mph")[-4:]
    assert close(k["peak_abs_roll_deg"], roll)
    assert close(k["peak_abs_ri_true"], ri)
    assert close(k["peak_abs_sideslip_deg"], sideslip)
    assert close(k["exit_speed_mph"], exit_mph)
    assert not k["two_inch_lift"] and not k["rolled_over"]


@pytest.mark.parametrize("name,label", [("dlc", "DLC 55 km/h"), ("flick", "flick 45 km/h")])
def test_lane_change_and_flick(runs, name, label):
    nums = row(label)
    off, on = nums[-2:]
    assert close(runs[(name, False, "rt")]["peak_abs_ri_true"], off)
    assert close(runs[(name, True, "rt")]["peak_abs_ri_true"], on)


def test_roll_estimate(runs):
    rt_rms, rt_max, co_rms, co_max = row("roll estimate in the loop")[-4:]
    for sens, rms, mx in (("rt", rt_rms, rt_max), ("consumer", co_rms, co_max)):
        ks = [runs[(m, True, sens)] for m in ("fishhook", "dlc", "flick")]
        worst_rms = max(k["roll_est_rms_deg"] for k in ks)
        worst_max = max(k["roll_est_max_err_deg"] for k in ks)
        # "≤": the worst of the three within the bound, and the bound not loose by more than its
        # last digit (a bound far above the runs would say nothing)
        assert worst_rms <= float(rms) + 0.005 and close(worst_rms, rms, 0.01), (sens, worst_rms)
        assert worst_max <= float(mx) + 0.005 and close(worst_max, mx, 0.01), (sens, worst_max)


def test_not_reproduced_sideslip(runs):
    text = README[README.index("Not reproduced"):]
    flick = re.search(r"flick (\d+\.\d+)° → (\d+\.\d+)°", text).groups()
    dlc = re.search(r"DLC (\d+\.\d+)° → (\d+\.\d+)°", text).groups()
    for name, (off, on) in (("flick", flick), ("dlc", dlc)):
        assert close(runs[(name, False, "rt")]["peak_abs_sideslip_deg"], off)
        assert close(runs[(name, True, "rt")]["peak_abs_sideslip_deg"], on)
