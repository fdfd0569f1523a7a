"""The identification table of docs/theory.md §11 ("Identification from test logs").

Run: python benches/identify_table.py   (about 40 s; deterministic: seed 3)
Each plant of tests/test_identify.py: SISM and sweep logs with the rt sensors, the fit started from
the test's wrong unknowns; the error of each fitted field against PlantParams.prediction_params().
"""
import sys
from pathlib import Path
from tempfile import TemporaryDirectory

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from test_identify import PLANTS, RT_MOUNT, start_from  # noqa: E402

from rollmpc import SensorParams, simulate  # noqa: E402
from rollmpc import identify as idf  # noqa: E402
from rollmpc.maneuvers import SineSweep, Sism  # noqa: E402

FIELDS = ("c_alpha_f", "c_alpha_r", "k_phi", "b_phi", "l_s")

if __name__ == "__main__":
    print("| plant | C_αf | C_αr | k_φ | b_φ | l_s | held |")
    print("|---|---|---|---|---|---|---|")
    with TemporaryDirectory() as d:
        for name, plant in PLANTS.items():
            logs = []
            for m, dt in ((Sism(), 0.002), (SineSweep(), 0.001)):
                r = simulate(m, plant, controller=False, sensor_params=SensorParams.rt(), seed=3, dt=dt)
                path = Path(d) / f"{name}_{m.name}.csv"
                r.to_csv(path)
                logs.append(path)
            truth = plant.prediction_params()
            res = idf.identify(logs, start_from(truth), imu=RT_MOUNT)
            cells = [f"{100 * (res.fitted[k] / getattr(truth, k) - 1):+.1f} %" if k in res.fitted else "held"
                     for k in FIELDS]
            print(f"| {name} | " + " | ".join(cells) + f" | {', '.join(res.held)} |")
