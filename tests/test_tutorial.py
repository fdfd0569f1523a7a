"""docs/tutorial.md runs as written: its Python blocks, in order, in one namespace."""
import re
from pathlib import Path

DOC = Path(__file__).parent.parent / "docs" / "tutorial.md"


def test_tutorial_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)               # the tutorial writes its files here
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) == 4
    ns: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"tutorial block {i + 1}", "exec"), ns)
    assert (tmp_path / "my_car.toml").exists() and (tmp_path / "step_steer.png").stat().st_size > 1000
