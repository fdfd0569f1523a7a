"""An interrupted run leaves nothing behind: SIGTERM, Ctrl-C and a killed parent end every worker
of the local pool within seconds; the finished runs are kept and the interruption is said."""
import os
import signal
import time
from pathlib import Path

import pytest
from cli_helpers import start_cli


def processes_with(tag: str) -> list[int]:
    """PIDs whose command line carries `tag` (the run's unique output folder)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if tag in (d / "cmdline").read_bytes().decode(errors="replace"):
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


def start(out: Path):
    p = start_cli("montecarlo", "--runs", "40", "--workers", "2", "--out", out)
    deadline = time.time() + 60
    while len(processes_with(str(out))) < 3 and time.time() < deadline:   # parent + 2 workers
        time.sleep(0.2)
    time.sleep(4.0)     # some runs finish (each ~2 s on this machine)
    return p


def gone_within(tag: str, seconds: float) -> bool:
    deadline = time.time() + seconds
    while time.time() < deadline:
        if not processes_with(tag):
            return True
        time.sleep(0.1)
    return False


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_ends_every_worker_and_keeps_the_finished_runs(tmp_path, sig):
    out = tmp_path / f"mc_{sig.name}"
    p = start(out)
    p.send_signal(sig)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 128 + sig, err
    assert gone_within(str(out), 3.0), processes_with(str(out))
    assert "Traceback" not in err and "Exception ignored" not in err, err
    last = err.strip().splitlines()[-1]
    assert "interrupted" in last and "workers stopped" in last, err
    csv = out / "montecarlo.csv"
    if "kept in" in last:
        rows = csv.read_text().strip().splitlines()[1:]
        assert f"{len(rows)} of 40 finished runs kept" in last


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
def test_a_killed_parent_takes_its_workers_along(tmp_path):
    out = tmp_path / "mc_kill"
    p = start(out)
    os.kill(p.pid, signal.SIGKILL)
    p.communicate(timeout=30)
    assert gone_within(str(out), 3.0), processes_with(str(out))


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
def test_an_interrupted_matrix_keeps_its_finished_cells_as_json(tmp_path):
    """validate stopped by Ctrl-C writes the cells finished so far to validation.json (each
    cell's trace, which the verdicts need, left out: it is not JSON) and exits 130."""
    import json
    out = tmp_path / "v"
    p = start_cli("validate", "--quick", "--workers", "2", "--out", out)
    deadline = time.time() + 60
    while len(processes_with(str(out))) < 3 and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(6.0)     # the SWA runs, then a few cells
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 128 + signal.SIGINT, err
    assert "Traceback" not in err, err
    assert gone_within(str(out), 3.0), processes_with(str(out))
    assert "kept in" in err, err
    data = json.loads((out / "validation.json").read_text())
    assert data["interrupted"] is True and data["cells"], data
    assert all("_trace" not in c for c in data["cells"])
