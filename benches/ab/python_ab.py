"""Two builds of the extension in one process, their controllers stepped alternately after the
same steps of our plant (docs/performance.md, "Keyword arguments, and what code pages cost").
Two runs of ``python benches/python_step.py`` minutes apart decide nothing on a VM whose speed
drifts; here both builds see the same minutes. Build each with

    CARGO_TARGET_DIR=/tmp/tgt_a cargo build --release -p rollmpc-py   # then the other code, /tmp/tgt_b

and run

    python benches/ab/python_ab.py /tmp/tgt_a/release/lib_core.so /tmp/tgt_b/release/lib_core.so [PASSES]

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
import time
from pathlib import Path

import numpy as np

import rollmpc
from rollmpc.maneuvers import MPH, Fishhook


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
        tune = rollmpc.MpcTuning.paper_simulation()
        pts = rollmpc.simulate(Fishhook(speed=50 * MPH), mpc_tuning=tune, seed=0).mpc_inputs
        pp = rollmpc.PlantParams.paper_equinox()
        plant = rollmpc.Plant(pp, 22.0)
        plant.set_inputs(30.0)
        mpcs = {tag: m.RolloverMpc(pp.prediction_params(), tune) for tag, m in builds.items()}
        walls = {key: [] for tag in mpcs for key in (tag, tag + " again")}
        for rep in range(passes):
            for mpc in mpcs.values():
                mpc.reset()
            for k, p in enumerate(pts):
                st, drv = tuple(float(x) for x in p[:6]), np.array(p[6:10])
                order = ("A", "B") if (k + rep) % 2 == 0 else ("B", "A")
                for tag in order:
                    for _ in range(20):
                        plant.step()
                    t0 = time.perf_counter()
                    mpcs[tag].step(*st, drv, None, False, None)
                    walls[tag].append(time.perf_counter() - t0)
                for tag in order:
                    t0 = time.perf_counter()
                    mpcs[tag].step(*st, drv, None, False, None)
                    walls[tag + " again"].append(time.perf_counter() - t0)
    print(f"A: {lib_a}\nB: {lib_b}")
    for key, acc in walls.items():
        w = np.array(acc) * 1e6
        print(f"  {key:8s} p50 {np.median(w):6.1f} us, p90 {np.percentile(w, 90):6.1f} us, "
              f"p99 {np.percentile(w, 99):6.1f} us (n={len(w)})")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 3)
