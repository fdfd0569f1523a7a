"""Identification of the prediction model from test logs (rollmpc.studies.identify, rollmpc testlog /
identify): recovery on our plant with realistic sensors, held parameters, the fitted file in the
loop, bad logs."""
import json

import numpy as np
import pytest

from rollmpc import PlantParams, SensorParams, VehicleParams, simulate
from rollmpc.studies import identify as idf
from rollmpc.studies.maneuvers import SineSweep, Sism
from cli_helpers import run_cli  # noqa: E402
from figures import FISHHOOK_AMPLITUDE

PLANTS = {
    "equinox": PlantParams.paper_equinox(),
    "heavier_taller": PlantParams.paper_equinox().replace(m=2497.0, m_s=2266.0, i_z=5159.0, i_xx=990.0, h_cg=0.80),
    "lower": PlantParams.paper_equinox().replace(h_cg=0.69),
}
RT_MOUNT = (SensorParams.rt().imu_height, SensorParams.rt().imu_x)


# one worker for the module (its module-scoped fixtures computed once under pytest -n)
pytestmark = pytest.mark.xdist_group("identify")


def start_from(truth: VehicleParams) -> VehicleParams:
    """What a user starts from: the spec sheet right, the unknowns wrong (cornering stiffness
    ±25 %, roll stiffness −25 %, damping +40 %, roll axis 10 cm high, I_xx +10 %)."""
    return truth.replace(c_alpha_f=1.25 * truth.c_alpha_f, c_alpha_r=0.8 * truth.c_alpha_r, k_phi=0.75 * truth.k_phi,
                         b_phi=1.4 * truth.b_phi, h_roll_axis=truth.h_roll_axis + 0.1, i_xx=1.1 * truth.i_xx)


@pytest.fixture(scope="module")
def fits(tmp_path_factory):
    out = {}
    for name, plant in PLANTS.items():
        d = tmp_path_factory.mktemp(name)
        logs = []
        for m, dt in ((Sism(), 0.002), (SineSweep(), 0.001)):
            r = simulate(m, plant, controller=False, sensor_params=SensorParams.rt(), seed=3, dt=dt)
            path = d / f"{m.name}.csv"
            r.to_csv(path)
            logs.append(path)
        truth = plant.prediction_params()
        base = start_from(truth)
        out[name] = (truth, base, idf.identify(logs, base, imu=RT_MOUNT))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PLANTS))
def test_cornering_and_roll_stiffness_are_recovered(fits, name):
    """Issue 16's targets: C_αf, C_αr within ±10 % of the plant's (PlantParams.prediction_params),
    k_φ and b_φ within ±15 %, from SISM and sweep logs with the rt sensors; I_xx and h_R, which the
    coupled lateral-roll equations make identifiable, within ±15 % too."""
    truth, base, res = fits[name]
    for field, tol in (("c_alpha_f", 0.10), ("c_alpha_r", 0.10), ("k_phi", 0.15), ("b_phi", 0.15), ("i_xx", 0.15)):
        assert field in res.fitted, (field, res.held)
        assert res.fitted[field] == pytest.approx(getattr(truth, field), rel=tol), (field, res.fitted)
        lo, hi = res.ci95[field]
        assert lo < res.fitted[field] < hi
    assert res.vehicle.h_r == pytest.approx(truth.h_r, rel=0.15)
    # the load transfer's direct share from the logs' true RI (our plant's: 0.15 with its own
    # model, 0.21-0.26 with the matrix's four-log fits, docs/theory.md "Roll-over index")
    assert 0.1 < res.fitted["ri_direct_share"] < 0.35, res.fitted
    lo, hi = res.ci95["ri_direct_share"]
    assert lo < res.fitted["ri_direct_share"] < hi


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PLANTS))
def test_the_identification_table_is_these_fits(fits, name):
    """docs/theory.md's identification table (`python tools/identify_table.py`, the same logs and
    start) shows these fits: each field's error against the plant's, at its printed precision
    (0.1 %), and the held fields."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parent.parent / "docs" / "theory.md").read_text()
    line = next(ln for ln in text.splitlines()
                if ln.startswith(f"| {name} | ") and re.match(r"^\| \S+ \| [+-]\d+\.\d %", ln))
    cells = [c.strip() for c in line.strip().strip("|").split("|")][1:]
    truth, base, res = fits[name]
    fields = ("c_alpha_f", "c_alpha_r", "k_phi", "b_phi", "i_xx", "h_roll_axis", "l_s")
    for field, printed in zip(fields, cells):
        if printed == "held":
            assert field in res.held, (field, res.held)
            continue
        if field == "h_roll_axis":
            err = 100 * ((truth.h_cg - res.fitted[field]) / truth.h_r - 1)
        else:
            err = 100 * (res.fitted[field] / getattr(truth, field) - 1)
        value = float(re.search(r"[+-]\d+\.\d", printed).group(0))
        assert abs(err - value) <= 0.05 + 1e-9, (field, err, printed)
    assert cells[len(fields)].replace(" ", "") == ",".join(res.held)


def test_held_fields_stay_at_the_base(fits, tmp_path):
    truth, base, res = fits["heavier_taller"]
    for field in res.held:
        assert field not in res.fitted and getattr(res.vehicle, field) == getattr(base, field)
    assert set(res.ci95) == set(res.fitted)
    # eq. 16 depends on h_R/l_s only: the fitted l_s keeps the plant's ratio
    assert "l_s" in res.fitted
    assert res.vehicle.h_r / res.vehicle.l_s == pytest.approx(truth.h_r / truth.l_s, rel=0.10)
    # a field the user holds is never returned as fitted
    logs = [lg for lg in res.logs]
    held = idf.identify(logs, base, imu=RT_MOUNT, hold=("i_xx",))
    assert "i_xx" in held.held and "i_xx" not in held.fitted and held.vehicle.i_xx == base.i_xx
    with pytest.raises(ValueError, match="not a fitted field"):
        idf.identify(logs, base, hold=("m",))


def test_the_fitted_model_in_the_loop_meets_the_fishhook_target(fits):
    """Issue 16: the MPC configured from the fitted file: 50 mph fishhook, no two-inch lift,
    true RI ≤ 0.80 (the same targets as with the derived parameters)."""
    from rollmpc.studies import experiments as ex
    truth, base, res = fits["equinox"]
    r = ex.fishhook(50.0, FISHHOOK_AMPLITUDE, 1, True, controller_model=res.vehicle)
    kf = r.key_figures()
    assert not kf["two_inch_lift"] and kf["peak_abs_ri_true"] <= 0.80, kf


@pytest.mark.slow
def test_the_tyre_curve_of_a_measured_sism_is_the_cars(fits):
    """identify's tyre curve (rollmpc.studies.identify.tyre_curve) from the `rt` SISM log: each
    axle's brush C within 3 % and μ within 0.02 of the fit through the car's own truth
    (tools/axle_curve.py, the same SISM without sensors); the front axle measured past its
    saturation (reach > 1), so μ is measured, not extrapolated. The sweep alone stays in the
    linear range: no curve, and curve_model says why."""
    import dataclasses
    from axle_curve import axle_curves
    truth, base, res = fits["equinox"]
    cv, ref = res.tyre_curve, axle_curves("equinox")
    assert cv is not None and cv["logs"] == ["sism.csv"]
    for axle in ("front", "rear"):
        assert cv[axle]["c"] == pytest.approx(ref[axle]["c"], rel=0.03), (axle, cv[axle], ref[axle])
        assert abs(cv[axle]["mu"] - ref[axle]["mu"]) <= 0.02, (axle, cv[axle], ref[axle])
    assert cv["front"]["reach"] > 1.0
    model, changes = res.curve_model()
    assert (model.c_alpha_f, model.c_alpha_r) == (cv["front"]["c"], cv["rear"]["c"]) and model.k_phi == res.vehicle.k_phi
    assert changes == {"tyre_model": "brush", "mu": 0.5 * (cv["front"]["mu"] + cv["rear"]["mu"])}
    # the matrix's curve model and identify --curve: the same with the disturbance estimate
    assert res.curve_changes() == (model, {**changes, "disturbance_gain": idf.CURVE_DISTURBANCE_GAIN,
                                           "ri_constraint": "axle_measured"})
    sweep = [lg for lg in res.logs if lg.name != "sism.csv"]
    assert idf.tyre_curve(sweep, res.vehicle) is None
    with pytest.raises(ValueError, match="beyond"):
        dataclasses.replace(res, logs=sweep, tyre_curve=None).curve_model()


run = run_cli


@pytest.mark.slow
def test_testlog_and_identify_on_the_command_line(tmp_path):
    log = tmp_path / "step.csv"
    r = run("testlog", "step", "--out", log, "--json")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "step.run.json").exists()
    header = log.read_text().splitlines()[0].split(",")
    for col in ("t_s", "u_meas_mps", "yaw_rate_meas_radps", "a_y_meas_mps2", "delta_rad", "ri_true"):
        assert col in header
    fitted = tmp_path / "fitted.toml"
    r = run("identify", log, "--out", fitted, "--json", "--imu-height", 0.25, "--report", tmp_path / "rep")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert {"ci95", "held"} <= d.keys() and set(d["ci95"]) == {k for k in d if k in d["ci95"]}
    v = VehicleParams.from_toml(fitted)
    for k in d["ci95"]:
        assert getattr(v, k) == pytest.approx(d[k])
    assert (tmp_path / "rep" / "report.md").exists() and (tmp_path / "rep" / "log0.png").exists()


def test_a_log_without_a_column_is_one_line_naming_it(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("t_s,u_mps,v_mps\n0,20,0\n0.01,20,0\n0.02,20,0\n")
    r = run("identify", p, "--out", tmp_path / "f.toml")
    assert r.returncode == 2 and "missing column" in r.stderr and "yaw_rate_radps" in r.stderr
    assert r.stderr.count("\n") == 1


def test_a_users_minimal_log_is_read(tmp_path):
    # the documented minimal columns only, 100 Hz, no RI: l_s cannot be fitted
    res = simulate(SineSweep(sweep_time=8.0), PlantParams.paper_equinox(), controller=False,
                   sensor_params=SensorParams.perfect())
    k = slice(None, None, 10)
    cols = {"t_s": res.t[k], "u_mps": res.u[k], "v_mps": res.v[k], "yaw_rate_radps": res.yaw_rate[k],
            "roll_rate_radps": res.roll_rate[k], "a_y_meas_mps2": res.a_y_meas[k], "delta_rad": res.delta[k]}
    p = tmp_path / "mine.csv"
    np.savetxt(p, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="")
    with pytest.warns(UserWarning, match="says no accelerometer mounting: 0 m above the roll axis"):
        fit = idf.identify([p], PlantParams.paper_equinox().prediction_params())
    assert "l_s" in fit.held
    assert fit.fitted["c_alpha_f"] == pytest.approx(PlantParams.paper_equinox().prediction_params().c_alpha_f, rel=0.10)


@pytest.mark.slow
def test_testlog_then_identify_with_no_flags(tmp_path):
    """The workflow as a new user runs it: `testlog sism`, `testlog sweep` (its amplitude from the
    car's own SISM), `identify` with no flags — the accelerometer's mounting comes from the logs'
    run.json (the `rt` preset's 0.25 m; assuming the roll axis gave k_φ +22 %): k_φ within ±10 %
    of the plant's, the cornering stiffnesses within ±10 %."""
    logs = []
    for kind in ("sism", "sweep"):
        log = tmp_path / f"{kind}.csv"
        r = run("testlog", kind, "--out", log, "--json")
        assert r.returncode == 0, r.stderr
        logs.append(log)
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert d["plant"] == "equinox" and d["imu_height_m"] == 0.25 and 15.0 < d["amplitude_deg"] < 30.0
    fitted = tmp_path / "fitted.toml"
    r = run("identify", *logs, "--out", fitted, "--json")
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
    doc = json.loads(r.stdout.strip().splitlines()[-1])
    assert doc["imu"] == [0.25, 0.0]
    truth = PlantParams.paper_equinox().prediction_params()
    for field in ("k_phi", "c_alpha_f", "c_alpha_r"):
        assert doc[field] == pytest.approx(getattr(truth, field), rel=0.10), (field, doc[field])
    # the SISM went beyond the linear range: its tyre curve is in the JSON and the lines
    cv = doc["tyre_curve"]
    assert cv["logs"] == ["sism.csv"] and cv["front"]["reach"] > 1.0 and 0.85 < cv["front"]["mu"] < 0.95, cv
    # --curve writes the controller on that curve: [vehicle] with its slopes, [mpc] the default
    # tuning with the brush on it, the disturbance estimate and each axle's RI bound; read back as a
    # vehicle file reads
    from rollmpc import files
    from rollmpc.params import MpcTuning
    tuned = tmp_path / "tuned.toml"
    r = run("identify", *logs, "--out", tuned, "--curve")
    assert r.returncode == 0 and "disturbance_gain 0.5" in r.stdout and "ri_constraint axle_measured" in r.stdout, r.stderr
    t = files.load_all(tuned)
    assert (t["vehicle"].c_alpha_f, t["vehicle"].c_alpha_r) == pytest.approx((cv["front"]["c"], cv["rear"]["c"]))
    assert t["vehicle"].k_phi == pytest.approx(doc["k_phi"])
    assert t["mpc"] == MpcTuning.paper_simulation().replace(
        tyre_model="brush", mu=t["mpc"].mu, disturbance_gain=idf.CURVE_DISTURBANCE_GAIN, ri_constraint="axle_measured")
    assert t["mpc"].mu == pytest.approx(0.5 * (cv["front"]["mu"] + cv["rear"]["mu"]))
    # a log that stays in the linear range has no curve: one line, exit 2, nothing written
    r = run("identify", logs[1], "--out", tmp_path / "none.toml", "--curve")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--curve" in r.stderr and "beyond" in r.stderr, r.stderr
    assert not (tmp_path / "none.toml").exists()


def _tamper(src_log, dst_log, **plant):
    """A copy of a log and its run.json with the recorded car's fields changed."""
    import shutil
    shutil.copy(src_log, dst_log)
    meta = json.loads(src_log.with_suffix(".run.json").read_text())
    setup = next(iter(meta["runs"].values()))
    setup["plant"].update(plant)
    dst_log.with_suffix(".run.json").write_text(json.dumps(meta))


@pytest.mark.slow
def test_bad_log_sets_are_one_line_naming_the_logs(tmp_path):
    """Logs of different cars, logs that disagree on the mounting, a base whose [sensors]
    contradicts the logs, a log without excitation: one line each, exit 2, nothing written."""
    from rollmpc import files
    a = tmp_path / "a.csv"
    assert run("testlog", "step", "--out", a, "--amplitude-deg", 20).returncode == 0
    b = tmp_path / "b.csv"
    _tamper(a, b, m=1500.0)
    out = tmp_path / "f.toml"
    r = run("identify", a, b, "--out", out)
    assert r.returncode == 2 and "different cars" in r.stderr and "a.csv" in r.stderr and "b.csv" in r.stderr
    c = tmp_path / "c.csv"
    _tamper(a, c)
    meta = json.loads(c.with_suffix(".run.json").read_text())
    next(iter(meta["runs"].values()))["sensors"]["imu_height"] = 0.4
    c.with_suffix(".run.json").write_text(json.dumps(meta))
    r = run("identify", a, c, "--out", out)
    assert r.returncode == 2 and "different accelerometer mountings" in r.stderr
    base = tmp_path / "base.toml"
    files.write(base, vehicle=VehicleParams.paper_equinox(), sensors=SensorParams.consumer())
    r = run("identify", a, "--base", base, "--out", out)
    assert r.returncode == 2 and "contradicts" in r.stderr and "(0.4, 0.2)" in r.stderr
    quiet = simulate(SineSweep(amplitude=0.2 * np.pi / 180, sweep_time=4.0), PlantParams.paper_equinox(),
                     controller=False, sensor_params=SensorParams.perfect())
    q = tmp_path / "quiet.csv"
    quiet.to_csv(q)
    r = run("identify", q, "--out", out, "--imu-height", 0)
    assert r.returncode == 2 and "no excitation" in r.stderr and "quiet.csv" in r.stderr
    for p in (r,):
        assert p.stderr.count("\n") == 1
    assert not out.exists()


def test_the_fast_log_response_is_the_recursion():
    """The fit's log response (doubling + FFT convolution) is x_{i+1} = A_d x_i + B_d u_i sample by
    sample, to 1e-12 of the response's scale, for a lightly damped stable system and an input with
    steps (a step steer's) and noise (a sweep's)."""
    rng = np.random.default_rng(7)
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    ad = q @ np.diag([0.999, 0.995, -0.9, 0.5, 0.2, 0.0]) @ q.T
    bd = rng.normal(size=6)
    u = np.concatenate([np.zeros(50), np.ones(3000), rng.normal(size=2000)])
    x, xs = np.zeros(6), np.empty((len(u), 6))
    for i, ui in enumerate(u):
        xs[i] = x
        x = ad @ x + bd * ui
    fast = idf._zoh_response(ad, bd, u)
    assert fast.shape == xs.shape and np.all(fast[0] == 0.0)
    assert np.max(np.abs(fast - xs)) <= 1e-12 * np.max(np.abs(xs))
