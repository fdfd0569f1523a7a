"""Soak: random maneuvers in the closed loop for a while (default 10 minutes); reports NaN-free
torque commands and the resident set size at the start and the end (flat memory).

    python benches/soak.py [--minutes 10] [--seed 0]
"""
import argparse
import resource
import time

import numpy as np

from rollmpc.studies.maneuvers import DEG, KMH, MPH, DoubleLaneChange, Fishhook, Flick
from rollmpc.params import EXP_HCG, SIM_HCG
from rollmpc.plants.ours.params import PlantParams
from rollmpc.loop.simulate import simulate


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def random_maneuver(rng):
    kind = rng.integers(3)
    if kind == 0:
        return Fishhook(amplitude=rng.uniform(60, 200) * DEG, speed=rng.uniform(30, 55) * MPH,
                        direction=int(rng.choice([-1, 1])))
    if kind == 1:
        return DoubleLaneChange(speed=rng.uniform(40, 75) * KMH, sharpness=rng.uniform(0.35, 0.8))
    return Flick(speed=rng.uniform(35, 60) * KMH, first=rng.uniform(60, 150) * DEG, second=rng.uniform(120, 300) * DEG)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    t_end = time.time() + 60 * a.minutes
    runs = nan_runs = 0
    statuses = {}
    simulate(random_maneuver(rng), PlantParams.paper_equinox(rng.uniform(EXP_HCG, SIM_HCG)))   # warm-up
    rss0 = rss_mb()
    while time.time() < t_end:
        r = simulate(random_maneuver(rng), PlantParams.paper_equinox(rng.uniform(EXP_HCG, SIM_HCG)),
                     seed=int(rng.integers(1 << 30)))
        runs += 1
        nan_runs += int(not np.all(np.isfinite(r.torque_cmd)))
        for s in r.mpc_status:
            statuses[s] = statuses.get(s, 0) + 1
    rss1 = rss_mb()
    print(f"{runs} runs in {a.minutes:g} min: runs with a non-finite torque command: {nan_runs}; "
          f"MPC statuses {statuses}; RSS {rss0:.1f} MB at the start, {rss1:.1f} MB at the end")
