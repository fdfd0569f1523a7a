"""Wall time of rollmpc.RolloverMpc.step called from Python in a hot loop over the recorded
operating points (issue 7 target: p50 ≤ 40 µs). Run: python benches/python_step.py"""
import time

import numpy as np

import rollmpc
from compare import load

if __name__ == "__main__":
    for solver in ("dense", "clarabel"):
        walls, rust = [], []
        for trace in ("fishhook_50mph", "dlc_55kmh"):
            veh, tune, pts = load(trace)
            mpc = rollmpc.RolloverMpc(veh, tune.replace(solver=solver))
            args = [(tuple(p[:6]), np.ascontiguousarray(p[6:10])) for p in pts]
            for _ in range(5):
                mpc.reset()
                for st, drv in args:
                    t0 = time.perf_counter()
                    out = mpc.step(*st, drv)
                    walls.append(time.perf_counter() - t0)
                    rust.append(out.solve_time_s)
        w, r = np.array(walls) * 1e6, np.array(rust) * 1e6
        print(f"solver={solver:8s}: Python call p50 {np.median(w):6.1f} us, p99 {np.percentile(w, 99):6.1f} us; "
              f"Rust time p50 {np.median(r):6.1f} us; overhead p50 {np.median(w - r):4.1f} us (n={len(w)})")
