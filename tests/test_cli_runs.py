"""The command line of docs/theory.md §10 end to end: JSON keys, files, bad input, interrupted sweeps."""
import json
import os
import signal
import time

import pytest
from cli_helpers import run_cli, start_cli  # noqa: E402

KEYS = ("peak_abs_ri_true peak_abs_ri_predicted peak_abs_roll_deg two_inch_lift rolled_over roll_est_rms_deg "
        "roll_est_max_err_deg peak_abs_sideslip_deg exit_speed_mph mpc_step_us_median mpc_step_us_max").split()


run = run_cli


def last_json(r):
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_fishhook_json_and_files(tmp_path):
    out = tmp_path / "fh"
    r = run("fishhook", "--speed-mph", 40, "--swa-deg", 172, "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    d = last_json(r)
    for k in KEYS:
        assert k in d
    assert isinstance(d["two_inch_lift"], bool) and d["rolled_over"] is False
    assert (out / "fishhook_40mph_left_on.csv").stat().st_size > 1000
    assert (out / "fishhook_40mph_left_on.png").stat().st_size > 1000


@pytest.mark.slow
def test_sism_json(tmp_path):
    r = run("sism", "--out", tmp_path / "s", "--json")
    assert r.returncode == 0, r.stderr
    d = last_json(r)
    assert abs(d["swa_03g_deg"] - 26.6) < 0.15 * 26.6
    assert {"swa_03g_left_deg", "swa_03g_right_deg"} <= d.keys()


@pytest.mark.slow
def test_dlc_and_flick_json(tmp_path):
    for cmd in ("dlc", "flick"):
        r = run(cmd, "--out", tmp_path / cmd, "--json")
        assert r.returncode == 0, r.stderr
        d = last_json(r)
        for k in KEYS:
            assert k in d
        if cmd == "dlc":
            assert isinstance(d["cone_hits"], int) and 0 <= d["cone_hits"] <= 40


def test_without_a_controller_nothing_is_called_predicted(tmp_path):
    r = run("fishhook", "--no-controller", "--speed-mph", 40, "--swa-deg", 150, "--out", tmp_path / "f")
    assert r.returncode == 0, r.stderr
    assert "predicted" not in r.stdout
    d = json.loads((tmp_path / "f" / "fishhook_40mph_left_off.json").read_text())
    assert d["peak_abs_ri_predicted"] is None and d["peak_abs_ri_eq16"] > 0


@pytest.mark.parametrize("args, needle", [
    (["fishhook", "--speed-mph", "0"], "speed"),
    (["fishhook", "--speed-mph", "-10"], "speed"),
    (["dlc", "--speed-kmh", "250"], "speed"),
    (["flick", "--speed-kmh", "nan"], "speed"),
    (["warp"], "invalid choice"),
    (["fishhook", "--h-cg", "5"], "h_cg"),
])
def test_bad_arguments_one_line_exit_2(args, needle):
    r = run(*args)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr


def test_bad_output_folders(tmp_path):
    r = run("flick", "--out", tmp_path / "missing" / "deeper")
    assert r.returncode == 2 and "does not exist" in r.stderr and "Traceback" not in r.stderr
    f = tmp_path / "file"
    f.write_text("x")
    r = run("flick", "--out", f)
    assert r.returncode == 2 and "not a folder" in r.stderr
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    try:
        if os.access(ro, os.W_OK):   # root ignores permission bits; /proc is unwritable for all
            ro = "/proc/rollmpc-out"
        r = run("flick", "--out", ro)
        assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    finally:
        os.chmod(tmp_path / "ro", 0o700)


@pytest.mark.slow
def test_interrupted_sweep_keeps_finished_runs(tmp_path):
    out = tmp_path / "n"
    p = start_cli("nhtsa", "--swa-deg", "171.7", "--out", out)
    log = out / "runs.jsonl"
    t0 = time.time()
    while time.time() - t0 < 120:
        if log.exists() and log.read_text().count("\n") >= 2:
            break
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "finished runs kept" in err and "Traceback" not in err
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    assert len(lines) >= 2
    for x in lines:
        stem = f"fishhook_{x['speed_mph']:g}mph_{x['direction']}_on"
        assert (out / f"{stem}.csv").exists()


def test_default_output_folder_is_created_on_a_fresh_checkout(tmp_path):
    """README's first command runs `rollmpc demo` in a fresh clone, where no out/ exists yet:
    the default folder out/<command> is created (flick: the shortest run that writes files)."""
    r = run("flick", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "flick").is_dir() and any((tmp_path / "out" / "flick").iterdir())


@pytest.mark.slow
def test_validate_quick_passes_and_writes_the_matrix(tmp_path):
    """The CI subset of the validation matrix (docs/validation.md), with the consumer sensors as
    its sensors axis: with the default controller no spin, and no two-inch lift where the
    uncontrolled car lifts; the roll estimate within its targets in every controlled cell (`rt`
    0.5° RMS and 1.5° max, `consumer` 0.8° and 2.5°)."""
    import json as _json
    p = run_cli("validate", "--quick", "--sensors", "rt,consumer", "--json", "--out", tmp_path, timeout=600)
    assert p.returncode == 0, p.stderr
    res = _json.loads(p.stdout)
    cells = res["cells"]
    assert {c["controller"] for c in cells} == {"off", "linear", "brush", "rsc", "default"}
    assert {c["sensors"] for c in cells if c["controller"] == "default"} == {"rt", "consumer"}
    assert res["estimate_misses"] == [] and all(c["estimate_within_target"] for c in cells if c["controller"] != "off")
    for c in cells:
        for key in ("plant", "maneuver", "speed_mph", "peak_abs_ri_true", "two_inch_lift", "lifted_wheel_s",
                    "rolled_over", "peak_abs_roll_deg", "peak_abs_sideslip_deg"):
            assert key in c
    default = [c for c in cells if c["controller"] == "default"]
    assert all(not c["spin"] and not c["two_inch_lift"] for c in default), default
    # the default is never worse than the paper's controller by more than 0.02 in peak RI
    assert all(c["ri_minus_linear"] <= 0.02 for c in default), default
    # the uncontrolled cars do lift in these cells (else the test would prove nothing)
    assert all(c["two_inch_lift"] for c in cells if c["controller"] == "off")
    assert res["pass"] is True
    assert (tmp_path / "validation.md").exists()
    assert all((tmp_path / f).stat().st_size > 5000 for f in ("validation_grid.png", "validation_scatter.png"))
    # the quick cells are cells of the full matrix: docs/validation.md must show the same figures
    # (a change that moves them fails here until the matrix is regenerated by its command)
    from rollmpc.studies.validation import label
    from validation_doc import cell_rows, close
    doc = {(r["plant"], r["maneuver"], float(r["mph"]), r["controller"]): r for r in cell_rows()}
    for c in cells:
        row = doc[(c["plant"], c["maneuver"], c["speed_mph"], label(c["controller"], c["sensors"], c["model"]))]
        rms, mx = row["estimate RMS / max °"].replace("**miss**", "").split("/")
        for value, printed in ((c["peak_abs_ri_true"], row["peak RI"]), (c["lifted_wheel_s"], row["lifted s"]),
                               (c["peak_abs_roll_deg"], row["peak roll °"]), (c["peak_abs_sideslip_deg"], row["peak β °"]),
                               (c["exit_speed_mph"], row["exit mph"]), (c["est_rms_deg"], rms), (c["est_max_deg"], mx)):
            assert close(value, printed), (c["plant"], c["controller"], c["sensors"], value, printed)
    # beside what cars ship: on the Vanagon the production-style baseline (tuned on our plant)
    # lets a wheel lift where the default lifts none, at a higher peak RI
    van = {c["controller"]: c for c in cells if c["plant"] == "commonroad_vw_vanagon" and c["sensors"] == "rt"}
    assert van["rsc"]["lifted_wheel_s"] > 0.5 and van["default"]["lifted_wheel_s"] == 0.0, van
    assert van["default"]["peak_abs_ri_true"] < van["rsc"]["peak_abs_ri_true"] - 0.1
    # and its summary: the default passes every quick cell with both sensor sets
    assert res["fails_by_controller"]["default"] == 0 and res["fails_by_controller"]["default [consumer]"] == 0
    assert res["summary"]["default"]["two_inch_lifts"] == 0 and res["summary"]["default"]["spins"] == 0


def test_validate_unknown_plant_is_one_line_exit_2():
    p = run_cli("validate", "--plants", "tesla", timeout=None)
    assert p.returncode == 2
    assert "unknown plant 'tesla'" in p.stderr and len(p.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("args,says", [
    (["--slip", "foo=1"], "unknown field 'foo'; known: kappa_max, release_s, reapply_s, roll_kappa_max"),
    (["--slip", "roll_kappa_max=0.05"], "roll_kappa_max must be >= kappa_max (0.12), got 0.05"),
    (["--slip", "kappa_max=abc"], "kappa_max must be a number, got 'abc'"),
    (["--slip", "kappa_max"], "expected FIELD=VALUE, got 'kappa_max'"),
    (["--no-slip-control", "--slip", "kappa_max=0.1"], "the slip control is off"),
])
def test_validate_bad_slip_setting_is_one_line_exit_2_and_writes_nothing(tmp_path, args, says):
    out = tmp_path / "v"
    p = run_cli("validate", "--quick", "--out", out, *args, timeout=None)
    assert p.returncode == 2, p.stderr
    assert says in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not out.exists()


@pytest.mark.parametrize("cmd", ["demo", "fishhook", "nhtsa", "dlc", "flick"])
def test_a_run_command_with_a_bad_slip_setting_writes_nothing(tmp_path, cmd):
    out = tmp_path / "o"
    p = run_cli(cmd, "--out", out, "--slip", "roll_kappa_max=0.05", timeout=None)
    assert p.returncode == 2 and "roll_kappa_max must be >= kappa_max" in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and not out.exists()


@pytest.mark.slow
def test_no_slip_control_runs_the_bare_plant_and_says_so(tmp_path):
    """--no-slip-control: the run's setup in run.json has no slip control; by default it has the
    car's (rollmpc.loop.actuators.SlipControl's settings)."""
    import json as _json
    setups = {}
    for flag in ("--slip-control", "--no-slip-control", "--slip=roll_kappa_max=0.25"):
        out = tmp_path / flag.strip("-").replace("=", "_")
        p = run_cli("flick", "--no-controller", flag, "--out", out, "--json", timeout=300)
        assert p.returncode == 0, p.stderr[-500:]
        doc = _json.loads((out / "run.json").read_text())
        (setups[flag],) = doc["runs"].values()
    assert setups["--slip-control"]["slip_control"]["kappa_max"] == 0.12
    assert setups["--no-slip-control"]["slip_control"] is None
    changed = setups["--slip=roll_kappa_max=0.25"]["slip_control"]
    assert changed["roll_kappa_max"] == 0.25 and changed["kappa_max"] == 0.12


def test_version_prints_and_exits_0():
    import rollmpc
    r = run_cli("--version", timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"rollmpc {rollmpc.__version__}", (r.stdout, r.stderr)
