"""``--vehicle FILE.toml`` on the command line: the file's tables replace the defaults."""
import json

import pytest

from rollmpc import MpcTuning, PlantParams, VehicleParams, files
from cli_helpers import run_cli  # noqa: E402

TIMING = ("mpc_step_us_median", "mpc_step_us_max")


run = run_cli


def figures(r):
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout.strip().splitlines()[-1])
    return {k: v for k, v in d.items() if k not in TIMING}


@pytest.mark.slow
def test_a_file_with_the_default_car_gives_the_default_run(tmp_path):
    # the lane change's car (C.G. 0.647 m) written out and read back: the same run, bit for bit
    p = tmp_path / "car.toml"
    files.write(p, plant=PlantParams.paper_equinox(0.647))
    base = figures(run("dlc", "--json", "--out", tmp_path / "a"))
    assert figures(run("dlc", "--json", "--vehicle", p, "--out", tmp_path / "b")) == base


@pytest.mark.slow
def test_the_mpc_table_changes_the_controller(tmp_path):
    p = tmp_path / "tuning.toml"
    files.write(p, mpc=MpcTuning.paper_double_lane_change().replace(ri_max=0.45))
    base = figures(run("dlc", "--json", "--out", tmp_path / "a"))
    tight = figures(run("dlc", "--json", "--vehicle", p, "--out", tmp_path / "b"))
    # the file's tuning is the one that ran (run.json), and RI_max 0.45 instead of 0.65 holds the
    # true RI lower
    (setup,) = json.loads((tmp_path / "b" / "run.json").read_text())["runs"].values()
    assert setup["mpc"]["ri_max"] == 0.45
    assert tight["peak_abs_ri_true"] < base["peak_abs_ri_true"]


def test_a_bad_file_is_one_line_naming_the_key(tmp_path):
    p = tmp_path / "bad.toml"
    VehicleParams.paper_equinox().to_toml(p)
    p.write_text(p.read_text().replace("k_phi", "k_roll"))
    r = run("fishhook", "--vehicle", p, "--swa-deg", 100)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "unknown key 'k_roll'" in r.stderr and "Traceback" not in r.stderr


def test_validate_needs_a_plant_table(tmp_path):
    p = tmp_path / "v.toml"
    VehicleParams.paper_equinox().to_toml(p)
    r = run("validate", "--vehicle", p)
    assert r.returncode == 2 and "needs a [plant] table" in r.stderr


@pytest.mark.slow
def test_validate_and_montecarlo_run_a_file_car(tmp_path):
    p = tmp_path / "heavy.toml"
    files.write(p, plant=PlantParams.paper_equinox().replace(m=2400.0, m_s=2190.0))
    r = run("validate", "--vehicle", p, "--maneuvers", "fishhook", "--json", "--out", tmp_path / "v")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout.strip().splitlines()[-1])
    # 2 speeds × (off, linear, brush, rsc, default)
    assert {c["plant"] for c in d["cells"]} == {"file_heavy"} and len(d["cells"]) == 10
    r = run("montecarlo", "--vehicle", p, "--runs", 1, "--workers", 1, "--out", tmp_path / "m")
    assert r.returncode == 0, r.stderr
    assert f"uncertain plant around {p}" in r.stdout


def test_montecarlo_draws_around_the_nominal():
    from rollmpc.studies import montecarlo as mc
    heavy = PlantParams.paper_equinox().replace(m=2400.0, m_s=2190.0, h_cg=0.8)
    d = mc.draw(0, 3)
    assert d.plant().h_cg == d.h_cg                     # the default: exactly as before
    p = d.plant(heavy)
    assert p.m == pytest.approx(2400.0 * d.mass_scale) and p.h_cg == pytest.approx(0.8 + d.h_cg - 0.747)


@pytest.mark.slow
def test_a_library_car_without_a_plant_table_is_simulated_as_itself(tmp_path):
    """`testlog --vehicle commonroad_vw_vanagon`: the library file has only a [vehicle] table; the
    log is recorded on the CommonRoad Vanagon (not silently on our Equinox), its run.json says
    so, and the sweep's amplitude comes from the van's own SISM (0.25 g: about 14°, not 25°)."""
    pytest.importorskip("vehiclemodels")
    log = tmp_path / "van.csv"
    d = figures(run("testlog", "step", "--vehicle", "commonroad_vw_vanagon", "--out", log, "--json"))
    assert d["plant"] == "commonroad_vw_vanagon" and 10.0 < d["amplitude_deg"] < 18.0
    meta = json.loads(log.with_suffix(".run.json").read_text())
    assert next(iter(meta["runs"].values()))["plant"]["kind"] == "CommonRoadVehicle"
    # a speed the van's model cannot run: one line, exit 2
    r = run("testlog", "sweep", "--vehicle", "commonroad_vw_vanagon", "--speed-mph", 120, "--out", tmp_path / "x.csv")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "commonroad_vw_vanagon" in r.stderr, r.stderr


@pytest.mark.slow
def test_a_file_without_a_plant_table_says_what_it_simulates(tmp_path):
    p = tmp_path / "model_only.toml"
    files.write(p, vehicle=VehicleParams.paper_equinox())
    r = run("sism", "--vehicle", p, "--json")
    assert r.returncode == 0
    assert "has no [plant] table: simulating this package's Equinox" in r.stderr


@pytest.mark.slow
def test_a_file_that_names_a_base_runs_as_the_base_changed(tmp_path):
    """A vehicle file with `base = "paper_equinox"` and one key: `rollmpc sism --vehicle F` runs
    the base car with that key changed (the C.G. at 0.9 m: its SWA_0.3g moves), and a file
    whose base is a CommonRoad car runs on that car, no "no [plant]" notice."""
    base = figures(run("sism", "--vehicle", "paper_equinox", "--json"))
    f = tmp_path / "tall.toml"
    f.write_text('base = "paper_equinox"\n\n[plant]\nh_cg = 0.9\n')
    tall = figures(run("sism", "--vehicle", f, "--json"))
    assert tall["swa_03g_deg"] != base["swa_03g_deg"]
    pytest.importorskip("vehiclemodels")
    g = tmp_path / "van.toml"
    g.write_text('base = "commonroad_vw_vanagon"\n\n[vehicle]\nk_phi = 1.1e5\n')
    r = run("sism", "--vehicle", g, "--json")
    assert r.returncode == 0 and "no [plant]" not in r.stderr, r.stderr
    assert abs(figures(r)["swa_03g_deg"] - 16.15) < 0.5   # the van's own SISM (docs/validation.md)
