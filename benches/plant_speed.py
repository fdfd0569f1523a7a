"""Wall time of the pure-Python plant: a 5 s maneuver at the default 1 ms step (issue 4 target:
under 2 s on the 2-core machine). Run: python benches/plant_speed.py"""
import math
import statistics
import time

from rollmpc.plants.ours.plant import Plant
from rollmpc.plants.ours.params import PlantParams


def run_once() -> float:
    pl = Plant(PlantParams.paper_equinox(), 22.35, 0.001)
    t0 = time.perf_counter()
    for k in range(5000):
        pl.set_inputs(math.radians(90.0) * math.sin(2 * math.pi * 0.5 * k * 0.001))
        pl.step()
    return time.perf_counter() - t0


if __name__ == "__main__":
    times = [run_once() for _ in range(5)]
    print(f"5 s maneuver at 1 ms (RK4): median {statistics.median(times):.3f} s, max {max(times):.3f} s wall "
          f"over {len(times)} runs")
