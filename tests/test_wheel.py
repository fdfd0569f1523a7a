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
    assert abs(float(ri) - 0.617) < 0.0015 and str(venv) in where


def test_the_sdist_holds_the_whole_build(tmp_path):
    """`maturin sdist` packs what a build from source needs and nothing of a local build: the
    three crates with their sources and build scripts, the workspace's Cargo.toml and Cargo.lock
    (the workspace resolves from them offline), the C header, pyproject, the Python package with
    its stubs, py.typed and vehicle files, README and LICENSE; no target/ or out/."""
    import tarfile
    subprocess.run(["maturin", "sdist", "-o", str(tmp_path)], cwd=ROOT, check=True, capture_output=True, text=True)
    (sdist,) = tmp_path.glob("rollmpc-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
        tar.extractall(tmp_path / "x", filter="data")
    want = {"Cargo.toml", "Cargo.lock", "pyproject.toml", "README.md", "LICENSE",
            "crates/rollcore/src/lib.rs", "crates/rollcore/README.md", "crates/rollmpc-ffi/build.rs",
            "crates/rollmpc-ffi/include/rollmpc.h",
            "crates/rollmpc-ffi/release_lib.rs", "crates/rollmpc-ffi/outer_cargo_env.txt", "crates/rollmpc-py/build.rs", "crates/rollmpc-py/src/lib.rs",
            "python/rollmpc/_core.pyi", "python/rollmpc/py.typed", "python/rollmpc/cli/__init__.py"}
    want |= {f"python/rollmpc/vehicles/{p.name}" for p in (ROOT / "python/rollmpc/vehicles").glob("*.toml")}
    assert want <= names, sorted(want - names)
    assert not any(n.startswith(("target/", "out/")) or n.endswith(".so") for n in names)
    (top,) = (tmp_path / "x").iterdir()
    r = subprocess.run(["cargo", "metadata", "--locked", "--offline", "--format-version", "1"], cwd=top,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    members = {p["name"] for p in json.loads(r.stdout)["packages"] if p["source"] is None}
    assert members == {"rollcore", "rollmpc-ffi", "rollmpc-py"}
