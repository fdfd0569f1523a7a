"""The identification table of docs/theory.md §11 ("Identification from test logs").

Run: python tools/identify_table.py   (about 40 s; deterministic: seed 3)
     python tools/identify_table.py --own-car   (each plant from its own logs; about 3 min)
Each plant of tests/test_identify.py: SISM and sweep logs with the rt sensors, the fit started from
the test's wrong unknowns; the error of each fitted field against PlantParams.prediction_params().
"""
import sys
from pathlib import Path
from tempfile import TemporaryDirectory

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from test_identify import PLANTS, RT_MOUNT, start_from  # noqa: E402

from rollmpc import SensorParams, simulate  # noqa: E402
from rollmpc.studies import identify as idf  # noqa: E402
from rollmpc.studies.maneuvers import SineSweep, Sism  # noqa: E402

FIELDS = ("c_alpha_f", "c_alpha_r", "k_phi", "b_phi", "i_xx", "h_roll_axis", "l_s")

if __name__ == "__main__" and "--own-car" not in sys.argv:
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


def equivalent_table():
    """``--own-car``: each plant's controller model from its own test logs (validation.fitted_model:
    SISM, sweep, steps both ways, rt), the equivalent quantities the controller uses against the
    car's own — the static roll gain dφ/da_y and the RI gain dRI/d(a_y,meas/g) read off the true
    roll and the true RI (wheel loads) in the steps' steady turns — and the derived model's."""
    import numpy as np

    from rollmpc.studies import validation as va
    from rollmpc.pool import pool_map

    def gains(v):
        return v.m_s * v.h_r / (v.k_phi - v.m_s * 9.81 * v.h_r), 2 * v.h_r / v.l_s

    rows = pool_map(_own_car_row, ["equinox", "equinox_mass_up", "equinox_hcg_up", "commonroad_ford_escort",
                                   "commonroad_bmw_320i", "commonroad_vw_vanagon"], 2)
    def rel(x, ref):
        return f"{100 * (x / ref - 1):+.0f} %"

    print("| plant | roll gain [°/(m/s²)]: car / derived / fitted | RI gain: car / derived / fitted | "
          "C_αf [kN/rad]: car / derived / fitted | C_αr [kN/rad]: car / derived / fitted | held |")
    print("|---|---|---|---|---|---|")
    for name, car_roll, car_ri, car_cf, car_cr, fit in rows:
        d, f = va.controller_model(name), fit.vehicle
        (gd, rd), (gf, rf) = gains(d), gains(f)
        deg = 180 / np.pi
        print(f"| {name} | {car_roll * deg:.3f} / {gd * deg:.3f} ({rel(gd, car_roll)}) / {gf * deg:.3f} ({rel(gf, car_roll)}) | "
              f"{car_ri:.3f} / {rd:.3f} ({rel(rd, car_ri)}) / {rf:.3f} ({rel(rf, car_ri)}) | "
              f"{car_cf / 1e3:.0f} / {d.c_alpha_f / 1e3:.0f} ({rel(d.c_alpha_f, car_cf)}) / {f.c_alpha_f / 1e3:.0f} ({rel(f.c_alpha_f, car_cf)}) | "
              f"{car_cr / 1e3:.0f} / {d.c_alpha_r / 1e3:.0f} ({rel(d.c_alpha_r, car_cr)}) / {f.c_alpha_r / 1e3:.0f} ({rel(f.c_alpha_r, car_cr)}) | "
              f"{', '.join(fit.held) or '—'} |")


def _own_car_row(name):
    import warnings

    import numpy as np

    from rollmpc import SensorParams, simulate
    from rollmpc.studies import identify as idf
    from rollmpc.studies import validation as va
    from rollmpc.studies.maneuvers import StepSteer
    warnings.simplefilter("ignore")
    spec = va.plant_spec(name)
    fit = va.fitted_model(name)
    # the car's own gains: a perfect-sensor step each way, the steady part (the last 2 s); the
    # axle stiffnesses the same way, each axle's force from the steady-state balance
    # (F_f = m·a·l_r/L, F_r = m·a·l_f/L) over its slip angle, the derived model's geometry
    geo = va.controller_model(name)
    xs, roll, ri, fa, fr = [], [], [], [], []
    amp = idf.log_amplitude(spec, StepSteer().speed)
    for d in (1, -1):
        r = simulate(StepSteer(amplitude=amp, direction=d), plant=spec, controller=False,
                     sensor_params=SensorParams.perfect().noiseless())
        k = r.t >= r.t[-1] - 2.0
        a_meas = r.a_y[k] * np.cos(r.roll[k]) + 9.81 * np.sin(r.roll[k])
        xs.append((r.a_y[k], a_meas))
        roll.append(r.roll[k])
        ri.append(r.ri_true[k])
        lf, lr, m = geo.l_f, geo.l_r, geo.m
        alpha_f = r.delta[k] - (r.v[k] + lf * r.yaw_rate[k]) / r.u[k]
        alpha_r = -(r.v[k] - lr * r.yaw_rate[k]) / r.u[k]
        fa.append((m * r.a_y[k] * lr / (lf + lr), alpha_f))
        fr.append((m * r.a_y[k] * lf / (lf + lr), alpha_r))
    a = np.concatenate([x[0] for x in xs])
    am = np.concatenate([x[1] for x in xs])
    phi, rix = np.concatenate(roll), np.concatenate(ri)
    def slope(pairs):
        y, x = (np.concatenate([p[i] for p in pairs]) for i in (0, 1))
        return float(y @ x / (x @ x))

    return (name, float(phi @ a / (a @ a)), float(rix @ (am / 9.81) / ((am / 9.81) @ (am / 9.81))),
            slope(fa), slope(fr), fit)


if __name__ == "__main__" and "--own-car" in sys.argv:
    equivalent_table()
