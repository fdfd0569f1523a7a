"""Every output folder says what made it (run.json), and that is enough to make it again; CSV
columns carry their units; fishhook, dlc and flick write their key figures as JSON."""
import dataclasses
import json

import numpy as np
import pytest

from rollmpc import EstimatorTuning, MpcTuning, PlantParams, SensorParams, VehicleParams, files, simulate
from rollmpc.studies.maneuvers import Fishhook
from rollmpc.loop.result import UNITS, RunResult
from cli_helpers import run_cli  # noqa: E402

TIMING = {"mpc_step_us_median", "mpc_step_us_max"}


run = run_cli


def _rebuild(setup: dict, maneuver_cls):
    def make(cls, d):
        return files.from_dict(cls, {k: v for k, v in d.items() if k != "kind"})
    kw = dict(plant=make(PlantParams, setup["plant"]), controller_model=make(VehicleParams, setup["controller_model"]),
              mpc_tuning=make(MpcTuning, setup["mpc"]), estimator_tuning=make(EstimatorTuning, setup["estimator"]),
              sensor_params=make(SensorParams, setup["sensors"]), seed=setup["seed"], dt=setup["dt_s"],
              use_estimate=setup["use_estimate"])
    init = {f.name for f in dataclasses.fields(maneuver_cls) if f.init}
    return maneuver_cls(**{k: v for k, v in setup["maneuver"].items() if k in init}), kw


@pytest.mark.slow
def test_run_json_reproduces_the_run(tmp_path):
    out = tmp_path / "fh"
    r = run("fishhook", "--speed-mph", 45, "--swa-deg", 160, "--sensors", "consumer", "--seed", 7, "--out", out)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "run.json").read_text())
    assert doc["command"][1:] == ["fishhook", "--speed-mph", "45", "--swa-deg", "160", "--sensors", "consumer",
                                  "--seed", "7", "--out", str(out)]
    assert doc["rollmpc"] and doc["platform"]["python"] and doc["options"]["seed"] == 7
    (stem, setup), = doc["runs"].items()
    maneuver, kw = _rebuild(setup, Fishhook)
    again = simulate(maneuver, **kw).key_figures()
    written = json.loads((out / f"{stem}.json").read_text())
    for k, v in again.items():
        if k not in TIMING:
            assert written[k] == (None if isinstance(v, float) and not np.isfinite(v) else v), k


@pytest.mark.slow
def test_dlc_writes_its_key_figures_and_setup(tmp_path):
    out = tmp_path / "dlc"
    r = run("dlc", "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "run.json").read_text())
    (stem, setup), = doc["runs"].items()
    assert setup["plant"]["h_cg"] == 0.647 and setup["mpc"]["ri_max"] == 0.65
    kf = json.loads((out / f"{stem}.json").read_text())
    printed = json.loads(r.stdout.strip().splitlines()[-1])
    assert kf["peak_abs_ri_true"] == printed["peak_abs_ri_true"]


def test_csv_columns_carry_units(tmp_path):
    res = simulate(Fishhook(amplitude=2.0, speed=20.0), controller=False)
    res.to_csv(tmp_path / "r.csv")
    header = (tmp_path / "r.csv").read_text().splitlines()[0].split(",")
    for col in ("t_s", "u_mps", "roll_rad", "roll_rate_radps", "a_y_meas_mps2", "fz_fl_N", "torque_cmd_rr_Nm",
                "lift_rl_m", "ri_true", "yaw_rate_meas_radps", "v_meas_mps"):
        assert col in header, col
    # every array field of the result has a unit entry (a new channel without one fails here)
    arrays = [f.name for f in dataclasses.fields(RunResult)
              if isinstance(getattr(res, f.name), np.ndarray) and len(getattr(res, f.name)) == len(res.t)
              and f.name != "mpc_t"]
    assert set(arrays) <= set(UNITS)
    data = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, header.index("roll_rad")], res.roll, rtol=1e-8, atol=1e-12)
