"""The command line: the demo runs and reports; bad arguments give one line and exit 2."""
import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "rollmpc", *args], capture_output=True, text=True, timeout=300)


def test_demo_runs_and_the_controller_lowers_ri():
    r = run("demo")
    assert r.returncode == 0, r.stderr
    lines = {l.split()[0]: l.split() for l in r.stdout.splitlines() if l.strip().startswith(("off", "on"))}
    assert float(lines["on"][1]) < float(lines["off"][1])
    assert "steps solved" in r.stdout


def test_bad_speed_is_one_line_exit_2():
    r = run("demo", "--speed-mph", "-5")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "--speed-mph" in r.stderr


def test_unknown_command_exit_2():
    r = run("warp")
    assert r.returncode == 2 and "Traceback" not in r.stderr
