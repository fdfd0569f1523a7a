"""rollmpc.studies.validation.summary: the per-controller counts at the top of docs/validation.md, on
hand-made cells whose answers are known."""
import pytest

from rollmpc.studies import validation as va


def _cell(controller, ri, *, off_lifts=True, spin=False, two_inch=False, lifted=0.0, beta=2.0, plant="p", mph=40.0):
    return {"plant": plant, "maneuver": "fishhook", "speed_mph": mph, "controller": controller,
            "peak_abs_ri_true": ri, "spin": spin, "two_inch_lift": two_inch, "rolled_over": False,
            "lifted_wheel_s": (0.5 if off_lifts else 0.0) if controller == "off" else lifted,
            "peak_abs_sideslip_deg": beta, "peak_abs_yaw_rate": 0.5}


def test_summary_counts_each_target():
    rows = [
        # cell A: off lifts; the paper's holds at 0.80; the default 0.95 (> 0.90, > linear + 0.02), a wheel lifted
        _cell("off", 1.0, mph=40.0), _cell("linear", 0.80, mph=40.0),
        _cell("default", 0.95, lifted=0.2, beta=4.0, mph=40.0),
        # cell B: off lifts; the paper's spins (so no "above linear" count there); the default two inches
        _cell("off", 1.0, mph=45.0), _cell("linear", 0.60, spin=True, beta=80.0, mph=45.0),
        _cell("default", 1.0, two_inch=True, lifted=1.0, mph=45.0),
        # cell C: off does not lift: RI above 0.90 does not count, nor fail
        _cell("off", 0.7, off_lifts=False, mph=50.0), _cell("linear", 0.5, mph=50.0),
        _cell("default", 0.93, mph=50.0),
    ]
    s = va.summary(va.verdicts(rows))
    assert set(s) == {"linear", "default"}
    d, lin = s["default"], s["linear"]
    assert d["cells"] == 3 and d["failed"] == 1 and d["two_inch_lifts"] == 1 and d["spins"] == 0
    assert d["wheel_lifted"] == 2 and d["peak_sideslip_deg"] == 4.0
    assert d["ri_above_ri_max_0.10"] == 2            # A and B; not C, where off does not lift
    assert d["above_linear_0.02"] == 2               # A (+0.15) and C (+0.43); B: the paper's spins
    assert lin["failed"] == 1 and lin["spins"] == 1 and lin["above_linear_0.02"] is None
    assert lin["peak_sideslip_deg"] == 80.0


def _lifting_cell(mph, ri_default, loss_default, ri_rsc, loss_rsc, plant="p"):
    """One cell where the uncontrolled car lifts, as hand-made traces: the off car drives along
    y = 0 and first lifts at 1 s; the default runs 0.3 m to its side with half its yaw rate up to
    then; rsc on the off car's path; the peak yaw rates give the losses asked for."""
    import numpy as np
    t = np.arange(0.0, 2.0, 0.01)
    off_r = np.where(t < 1.0, 0.4 * t, 0.8)          # peak 0.4 by the lift (0.8 after it)
    out = []
    for c, ri, peak, y, r in (("off", 1.0, 0.8, 0.0 * t, off_r),
                              ("default", ri_default, 0.8 * (1 - loss_default), 0.3 + 5.0 * (t > 1.0), 0.5 * off_r),
                              ("rsc", ri_rsc, 0.8 * (1 - loss_rsc), 0.0 * t, off_r)):
        out.append(dict(_cell(c, ri, mph=mph, plant=plant), peak_abs_yaw_rate=peak, exit_speed_mph=30.0,
                        first_lift_s=1.0 if c == "off" else None, _trace=(t, 20.0 * t, y, r)))
    return out


def test_the_targets_for_each_witness():
    """targets_by_family: our plant's variants and the independent plants apart, each with its
    own comparison with rsc, and the markdown's table of them; one family alone adds no table."""
    rows = va.verdicts(_lifting_cell(50.0, 0.60, 0.4, 0.80, 0.3, plant="equinox")
                       + _lifting_cell(47.5, 0.62, 0.45, 0.78, 0.35, plant="equinox_mu0.8")
                       + _lifting_cell(35.0, 0.78, 0.1, 0.90, 0.2, plant="commonroad_vw_vanagon"))
    fam = va.targets_by_family(rows)
    assert list(fam) == ["our plant's variants", "the independent plants"]
    ours, theirs = fam["our plant's variants"]["default"], fam["the independent plants"]["default"]
    assert ours["cells"] == 2 and ours["better_than_rsc"] == 0 and ours["ri_median"] == pytest.approx(0.61)
    assert theirs["cells"] == 1 and theirs["better_than_rsc"] == 1 and theirs["yaw_loss_median"] == pytest.approx(0.1)
    assert va.targets(rows)["default"]["better_than_rsc"] == 1
    md = "\n".join(va._targets_by_family(rows))
    assert "our plant's variants: equinox, equinox_mu0.8" in md and "the independent plants: commonroad_vw_vanagon" in md
    assert "| default | 2 | 0.610 (0.60–0.62) | 0 | 42 % | 0/2 | 1 | 0.780 (0.78–0.78) | 1 | 10 % | 1/1 |" in md
    assert va._targets_by_family([r for r in rows if r["plant"] == "equinox"]) == []


def test_targets_up_to_the_lift_and_against_rsc():
    """targets(): the figures where the uncontrolled car lifts, on hand-made traces whose answers
    are known — the off car drives along y = 0 and first lifts at 1 s; a controlled run 0.3 m to
    its side with half its yaw rate up to then (loss 50 %, deviation 0.3 m; what it does after
    the lift does not count); and the comparison with rsc cell by cell."""
    import numpy as np
    t = np.arange(0.0, 2.0, 0.01)
    rows = _lifting_cell
    # A: the default lower RI at less loss (better); B: lower RI at more loss (not better)
    done = va.verdicts(rows(40.0, 0.75, 0.2, 0.85, 0.3) + rows(45.0, 0.70, 0.4, 0.85, 0.3))
    assert all("_trace" not in r for r in done)
    d = [r for r in done if r["controller"] == "default"]
    assert d[0]["yaw_rate_loss_to_lift"] == pytest.approx(0.5, abs=1e-12)
    assert d[0]["path_deviation_to_lift_m"] == pytest.approx(0.3, abs=1e-9)
    assert d[0]["yaw_rate_loss"] == pytest.approx(0.2)
    tg = va.targets(done)
    assert tg["default"]["cells"] == 2 and tg["default"]["better_than_rsc"] == 1
    assert tg["default"]["ri_median"] == pytest.approx(0.725) and tg["default"]["ri_within_0.10"] == 1
    assert tg["default"]["not_better_than_rsc"] == ["p fishhook 45 mph (RI 0.70 vs 0.85, yaw-rate loss 40 vs 30 %)"]
    assert tg["default"]["not_better_why"] == {"lower_ri": 1, "less_loss": 0, "neither": 0, "neither_ri": 0.0,
                                               "neither_loss": 0.0}
    # D: neither figure better (a higher RI at more loss): counted as such, with its margins
    why = va.targets(va.verdicts(rows(40.0, 0.88, 0.35, 0.85, 0.3)))["default"]["not_better_why"]
    assert (why["lower_ri"], why["less_loss"], why["neither"]) == (0, 0, 1)
    assert why["neither_ri"] == pytest.approx(0.03) and why["neither_loss"] == pytest.approx(0.05)
    assert "better_than_rsc" not in tg["rsc"] and tg["rsc"]["yaw_loss_to_lift_median"] == pytest.approx(0.0)
    # C: the same figures as B, but rsc lifts two inches there: a pass beats a failure
    c = rows(50.0, 0.70, 0.4, 0.85, 0.3)
    c[2].update(two_inch_lift=True)
    assert va.targets(va.verdicts(c))["default"]["better_than_rsc"] == 1
    # a cell where the uncontrolled car does not lift has none of these figures
    quiet = va.verdicts([dict(_cell("off", 0.6, off_lifts=False), first_lift_s=None, _trace=(t, t, t, t)),
                         dict(_cell("default", 0.5), first_lift_s=None, _trace=(t, t, t, t))])
    assert quiet[1]["yaw_rate_loss_to_lift"] is None and va.targets(quiet) == {}


def test_the_axes_label_their_cells():
    """The sensors axis runs every controller with the first preset and the default again with
    each further one; the fitted-model axis the default once more, with the fitted model; the
    summary keeps them apart and reports the estimate's worst cell and the cells outside the
    estimate targets (`rt` 0.5° RMS / 1.5° max, `consumer` 0.8° / 2.5°)."""
    cs = va.cells(["p"], ["fishhook"], {"p": [40.0]}, {"p": 0.1}, sensors=("rt", "consumer"), fitted={"p": "model"})
    names = [(c.controller, c.sensors, c.model_name) for c in cs]
    assert names == [("off", "rt", "derived"), ("linear", "rt", "derived"), ("brush", "rt", "derived"),
                     ("rsc", "rt", "derived"), ("default", "rt", "derived"), ("default", "consumer", "derived"), ("default", "rt", "fitted")]
    assert cs[-1].model == "model"
    rows = [dict(_cell("off", 1.0), sensors="rt", model="derived", est_rms_deg=9.0, est_max_deg=20.0),
            dict(_cell("default", 0.8), sensors="rt", model="derived", est_rms_deg=0.2, est_max_deg=0.6),
            dict(_cell("default", 0.8), sensors="consumer", model="derived", est_rms_deg=0.9, est_max_deg=1.0),
            dict(_cell("default", 0.85), sensors="rt", model="fitted", est_rms_deg=0.3, est_max_deg=1.6)]
    s = va.summary(va.verdicts(rows))
    assert set(s) == {"default", "default [consumer]", "default [fitted]"}
    assert s["default [consumer]"]["estimate_misses"] == 1 and s["default [consumer]"]["est_rms_worst_deg"] == 0.9
    assert s["default [fitted]"]["estimate_misses"] == 1 and s["default"]["estimate_misses"] == 0
    assert s["default"]["est_max_worst_cell"] == "p fishhook 40 mph"


def test_the_curve_axis_runs_the_default_on_the_cars_curve(monkeypatch):
    """The "curve" model: one more default cell per maneuver and speed, with the curve's vehicle
    and the brush's tuning changes, which reach the controller's tuning (and only the default's);
    an unknown model is a ValueError naming it and the choices."""
    changes = {"tyre_model": "brush", "mu": 0.9}
    cs = va.cells(["equinox"], ["fishhook"], {"equinox": [40.0]}, {"equinox": 0.1}, curve={"equinox": ("veh", changes)})
    assert [(c.controller, c.model_name) for c in cs][-1] == ("default", "curve")
    assert cs[-1].model == "veh" and dict(cs[-1].tune_changes) == changes
    assert all(not c.tune_changes for c in cs[:-1])
    seen = {}
    monkeypatch.setattr(va, "simulate", lambda *a, **kw: seen.setdefault(kw["controller_model"], kw["mpc_tuning"]))
    monkeypatch.setattr(va, "sensing", lambda *a: {})
    model = va.controller_model("equinox").replace(c_alpha_f=1.3e5)
    va.simulate_cell(va.Cell("equinox", "fishhook", 40.0, "default", 0.1, None, model, None, "rt", "curve",
                             tuple(changes.items())))
    assert seen[model].tyre_model == "brush" and seen[model].mu == 0.9
    assert seen[model].ri_max == va.tuning("default").ri_max        # the rest is the default's
    with pytest.raises(ValueError, match="unknown controller model 'spline'; known: derived, fitted, curve"):
        va.run(["equinox"], ["fishhook"], {"equinox": [40.0]}, models=("derived", "spline"))


def test_the_matrix_pictures_are_drawn(tmp_path):
    """plot_matrix draws the grid and the scatter from a matrix's cells (hand-made, two plants of
    different speeds, rsc beside the default), and validation.md embeds both."""
    from rollmpc.report import plot_matrix
    rows = []
    for plant, speeds in (("p", (40.0, 45.0)), ("q", (30.0, 35.0))):
        for mph in speeds:
            for c, ri in (("off", 1.0), ("linear", 0.8), ("rsc", 0.85), ("default", 0.7)):
                rows.append(dict(_cell(c, ri, plant=plant, mph=mph, two_inch=c == "off", lifted=0.1 if c == "rsc" else 0.0),
                                 sensors="rt", model="derived", yaw_rate_loss=0.0 if c == "off" else 0.3))
    files = plot_matrix({"cells": rows, "sensors": ["rt"]}, tmp_path, va.RI_MAX)
    assert [f.name for f in files] == ["validation_grid.png", "validation_scatter.png"]
    assert all(f.stat().st_size > 5000 for f in files)
    from validation_doc import DOC
    text = DOC.read_text()
    assert "(validation_grid.png)" in text and "(validation_scatter.png)" in text
    assert all((DOC.parent / f.name).stat().st_size > 5000 for f in files)


@pytest.mark.slow
def test_the_matrix_on_a_dask_cluster_is_the_local_matrix(monkeypatch):
    """validate --dask-scheduler: the same rows from a local Dask cluster as from the local run
    (the Vanagon's 35 mph fishhook, uncontrolled, the paper's controller and the default: the
    cells are built here and run there, whichever controller)."""
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(va, "CONTROLLERS", ("off", "linear", "default"))
    args = (["commonroad_vw_vanagon"], ["fishhook"], {"commonroad_vw_vanagon": [35.0]})
    local = va.run(*args, workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        remote = va.run(*args, dask_scheduler=cluster.scheduler_address)
    assert remote["cells"] == local["cells"] and remote["summary"] == local["summary"]


def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path):
    import subprocess
    import sys
    import time
    t0 = time.time()
    p = subprocess.run([sys.executable, "-m", "rollmpc", "validate", "--quick", "--dask-scheduler", "tcp://127.0.0.1:9",
                        "--out", str(tmp_path / "v")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "--dask-scheduler" in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert time.time() - t0 < 60 and not any((tmp_path / "v").glob("*"))
