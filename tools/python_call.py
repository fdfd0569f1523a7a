"""RolloverMpc.step called from Python N times on the recorded lane change, for counting the
binding's instructions:

    valgrind --tool=callgrind --toggle-collect='*__pymethod_step__*' python tools/python_call.py N
    valgrind --tool=callgrind --toggle-collect='*RolloverMpc::step_tolerant*' python tools/python_call.py N

`--keywords` passes `strict` and `lateral_accel` as keywords instead. The difference between two
N, divided by their difference, is a call's count: the first includes the binding, the second only
the Rust step (run valgrind on the interpreter itself, not a pyenv
shim; PYTHONHASHSEED=0 for the same counts twice).
"""
import sys

import numpy as np

import rollmpc
from compare import load

if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    veh, tune, pts = load("dlc_55kmh")
    mpc = rollmpc.RolloverMpc(veh, tune)
    # the arguments as simulate passes them: Python floats and a float64 array, all by position
    # (keywords are matched by name, which costs time)
    args = [(tuple(float(x) for x in p[:6]), np.ascontiguousarray(p[6:10])) for p in pts[:n]]
    keywords = "--keywords" in sys.argv
    for st, drv in args:
        if keywords:
            mpc.step(*st, drv, strict=False, lateral_accel=None)
        else:
            mpc.step(*st, drv, None, False, None)
