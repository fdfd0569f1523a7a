"""The wheel installs and runs where there is no Rust: `maturin build --release` makes one abi3
wheel (cp39-abi3: every CPython ≥ 3.9), installed here into a fresh virtual environment whose
PATH has no cargo or rustc; there `rollmpc --version`, `rollmpc sism --json`, `rollmpc fmu` and a
short closed loop from Python run."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("cargo")]


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    if shutil.which("maturin") is None:
        pytest.fail("maturin is needed to build the wheel (pip install maturin)")
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(["maturin", "build", "--release", "--locked", "-o", str(out)], cwd=ROOT, check=True,
                   capture_output=True, text=True)
    (wheel,) = out.glob("rollmpc-*.whl")
    assert "-cp39-abi3-" in wheel.name, wheel.name
    env_dir = out / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(env_dir)], check=True)
    subprocess.run([str(env_dir / "bin" / "pip"), "install", "-q", str(wheel)], check=True)
    return env_dir


def run(venv, *args, cwd):
    # a PATH without cargo and rustc: only the venv and the system's binaries
    path = os.pathsep.join([str(venv / "bin"), "/usr/bin", "/bin"])
    env = {"PATH": path, "HOME": os.environ.get("HOME", "/tmp")}
    assert shutil.which("cargo", path=path) is None and shutil.which("rustc", path=path) is None
    return subprocess.run(list(args), cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_the_wheel_runs_without_rust(venv, tmp_path):
    r = run(venv, "rollmpc", "--version", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("rollmpc "), r.stderr
    r = run(venv, "rollmpc", "sism", "--json", "--out", "s", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert abs(json.loads(r.stdout.strip().splitlines()[-1])["swa_03g_deg"] - 26.42) < 0.01
    r = run(venv, "rollmpc", "fmu", "--out", "x.fmu", "--json", cwd=tmp_path)
    assert r.returncode == 0 and (tmp_path / "x.fmu").stat().st_size > 100_000, r.stderr
    code = ("import numpy as np, rollmpc; from rollmpc import experiments as ex; "
            "r = ex.fishhook(50.0, np.radians(171.7), 1, True); "
            "print(r.key_figures()['peak_abs_ri_true'], rollmpc.__file__)")
    r = run(venv, "python", "-c", code, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    ri, where = r.stdout.split()
    assert abs(float(ri) - 0.608) < 0.0015 and str(venv) in where
