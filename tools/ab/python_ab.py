"""Two builds of the extension in one process, their controllers stepped alternately after the
same steps of our plant.
Two runs of ``python benches/python_step.py`` minutes apart decide nothing on a VM whose speed
drifts; here both builds see the same minutes. Build each with

    CARGO_TARGET_DIR=/tmp/tgt_a cargo build --release -p rollmpc-py   # then the other code, /tmp/tgt_b

and run

    python tools/ab/python_ab.py /tmp/tgt_a/release/lib_core.so /tmp/tgt_b/release/lib_core.so [PASSES]

Each library is loaded as the ``_core`` of a package of its own (the init symbol is
``PyInit__core``), so the installed ``rollmpc`` supplies the parameters and the plant. Prints,
per build, the step after 20 plant steps and the same point again right after both controllers
(their lines still in the caches beside the other's), p50 / p90 / p99 in µs.
"""
import importlib.machinery
import importlib.util
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent.parent / "benches"))
from python_step import alternate, plant_and_points, print_walls  # noqa: E402


def load(tag, library, tmp):
    """`library` imported as `<tag>._core` (a copy under `tmp`: one file may be given twice)."""
    pkg = Path(tmp) / tag
    pkg.mkdir()
    so = pkg / ("_core" + importlib.machinery.EXTENSION_SUFFIXES[0])
    shutil.copy(library, so)
    spec = importlib.util.spec_from_file_location(f"{tag}._core", so)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(lib_a, lib_b, passes):
    with tempfile.TemporaryDirectory() as tmp:
        builds = {"A": load("build_a", lib_a, tmp), "B": load("build_b", lib_b, tmp)}
        tune, pts, pp, plant = plant_and_points()
        mpcs = {tag: (m.RolloverMpc(pp.prediction_params(), tune), False) for tag, m in builds.items()}
        walls = alternate(mpcs, plant, pts, passes, again=True)
    print(f"A: {lib_a}\nB: {lib_b}")
    print_walls(walls, 8)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 3)
