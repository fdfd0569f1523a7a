"""docs/tutorial.md runs as written: its Python blocks, in order, in one namespace."""
import re
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).parent.parent / "docs" / "tutorial.md"


@pytest.mark.slow
def test_tutorial_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)               # the tutorial writes its files here
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) == 6
    ns: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"tutorial block {i + 1}", "exec"), ns)
    assert (tmp_path / "my_car.toml").exists() and (tmp_path / "step_steer.png").stat().st_size > 1000
    # section 1: the file with a base holds only the keys that differ from it
    assert "base = \"paper_equinox\"" in (tmp_path / "my_plant.toml").read_text()
    assert len((tmp_path / "my_plant.toml").read_text().splitlines()) < 12
    # section 5: the van's fitted model holds the fishhook the uncontrolled van fails, its roll
    # estimate within the rt targets (0.5° RMS, 1.5° max), its roll gain the car's
    assert (tmp_path / "my_van.toml").exists()
    assert ns["off"].two_inch_lift and not ns["on"].two_inch_lift
    # the fitted model's peak RI near the spec-sheet model's (docs/validation.md, `default [fitted]`:
    # within 0.06 in every cell; here +0.052)
    ri_on, ri_derived = (np.max(np.abs(ns[k].ri_true)) for k in ("on", "derived"))
    assert abs(ri_on - ri_derived) <= 0.06, (ri_on, ri_derived)
    err = ns["err"]
    assert np.sqrt(np.mean(err ** 2)) <= 0.5 and np.max(np.abs(err)) <= 1.5
    v = ns["fit"].vehicle
    assert v.m_s * v.h_r / (v.k_phi - v.m_s * 9.81 * v.h_r) == pytest.approx(0.0115, rel=0.05)
