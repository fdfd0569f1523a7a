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

FIELDS = ("c_alpha_f", "c_alpha_r", "k_phi", "b_phi", "i_xx", "h_roll_axis", "l_s")

if __name__ == "__main__":
    print("| plant | C_αf | C_αr | k_φ | b_φ | I_xx | h_roll_axis | l_s | held |")
    print("|---|---|---|---|---|---|---|---|---|")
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
            # h_roll_axis as the error of h_R = h_cg − h_roll_axis (the quantity the model uses)
            def err(k):
                if k not in res.fitted:
                    return "held"
                if k == "h_roll_axis":
                    return f"h_R {100 * ((truth.h_cg - res.fitted[k]) / truth.h_r - 1):+.1f} %"
                return f"{100 * (res.fitted[k] / getattr(truth, k) - 1):+.1f} %"
            cells = [err(k) for k in FIELDS]
            print(f"| {name} | " + " | ".join(cells) + f" | {', '.join(res.held)} |")
