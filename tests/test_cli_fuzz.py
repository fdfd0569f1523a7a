"""Every numeric option of every command, for any string: a valid run goes (here a stub stands
in for the command), anything else exits 2 with one line that names the option and its range.
Derandomised hypothesis (conftest); a few cases as real subprocesses."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli_helpers import run_cli
from rollmpc import cli

OPTIONS = {
    "fishhook": ["--speed-mph", "--seed", "--h-cg", "--swa-deg"],
    "nhtsa": ["--seed", "--h-cg", "--swa-deg"],
    "dlc": ["--speed-kmh", "--seed", "--h-cg"],
    "flick": ["--speed-kmh", "--seed", "--h-cg"],
    "sism": ["--seed", "--h-cg"],
    "montecarlo": ["--runs", "--workers", "--seed"],
    "validate": ["--workers", "--seed"],
    "testlog": ["--seed", "--speed-mph", "--amplitude-deg"],
    "identify": ["--imu-height", "--imu-x"],
}
CMDS = {"fishhook": "cmd_fishhook", "nhtsa": "cmd_nhtsa", "dlc": "cmd_dlc", "flick": "cmd_flick",
        "sism": "cmd_sism", "montecarlo": "cmd_montecarlo", "validate": "cmd_validate", "testlog": "cmd_testlog",
        "identify": "cmd_identify"}
# the arguments a command needs besides the option under test
REQUIRED = {"testlog": ["step", "--out", "log.csv"], "identify": ["log.csv", "--out", "fitted.toml"]}
texts = st.one_of(st.text(max_size=12), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.integers(-10**12, 10**12).map(str), st.sampled_from(["--", "", "nan", "inf", "-0", "1e5", "0x10"]))


# the fixtures are reset by hand in each example (monkeypatch.undo, capsys read)
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cmd=st.sampled_from(sorted(OPTIONS)), data=st.data(), text=texts)
def test_any_string_in_any_numeric_option(monkeypatch, capsys, cmd, data, text):
    opt = data.draw(st.sampled_from(OPTIONS[cmd]))
    ran = []
    monkeypatch.setattr(cli, CMDS[cmd], lambda args: ran.append(args) or 0)
    try:
        code = cli.main([cmd, *REQUIRED.get(cmd, []), f"{opt}={text}"])
    except SystemExit as e:      # argparse's own exit (e.g. a value argparse reads as an option)
        code = e.code
    finally:
        monkeypatch.undo()
    err = capsys.readouterr().err
    if code == 0:
        assert ran and not err          # a valid value: the command ran
        value = getattr(ran[0], opt[2:].replace("-", "_"))
        assert value == value and value not in (float("inf"), float("-inf"))
    else:
        assert code == 2 and not ran
        lines = err.strip().splitlines()
        assert len(lines) == 1 and opt in lines[0], err


@pytest.mark.parametrize("argv", [["fishhook", "--seed", "-1"], ["fishhook", "--swa-deg", "nan"],
                                  ["fishhook", "--swa-deg", "1e5"], ["montecarlo", "--workers", "100000", "--runs", "1"],
                                  ["fishhook", "--speed-mph", "abc"], ["flick", "--speed-kmh=--"]])
def test_the_reported_cases_as_subprocesses(argv):
    p = run_cli(*argv, timeout=60)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "_speed" not in p.stderr   # no internal names
