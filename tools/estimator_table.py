"""The roll estimate on cars built unlike the controller's model, for docs/theory.md ("Roll estimate
on a car unlike its model"): the fishhook at 6.5 × each plant's SWA_0.3g, controller on (the
default), the estimator in the loop, `rt` and `consumer` sensors, with the paper's observer gain
(η₂ = 38.5 1/s) and with `EstimatorTuning.for_sensors`'s (η₂ from the gyro's error budget, the
gate). Prints a markdown table of RMS / max error [deg] and the peak true RI.

    python tools/estimator_table.py
"""
import numpy as np

from rollmpc.studies import validation as va
from rollmpc.studies.experiments import sensing
from rollmpc.studies.maneuvers import DEG
from rollmpc.params import EstimatorTuning
from rollmpc.pool import pool_map
from rollmpc.loop.simulate import simulate

CASES = (("equinox", 50.0), ("commonroad_vw_vanagon", 32.0), ("commonroad_bmw_320i", 50.0),
         ("commonroad_ford_escort", 50.0))


def one(job):
    plant, mph, sensors, gain, swa = job
    model = va.controller_model(plant)
    kw = sensing(sensors, EstimatorTuning.paper_simulation(), model)
    if gain == "paper":
        kw["estimator_tuning"] = kw["estimator_tuning"].replace(eta2=EstimatorTuning.paper_simulation().eta2)
    r = simulate(va.maneuver("fishhook", swa, mph), plant=va.plant_spec(plant), controller=True,
                 mpc_tuning=va.tuning("default"), controller_model=model, **kw)
    e = (r.roll_est - r.roll) / DEG
    return (plant, mph, sensors, gain, float(np.sqrt(np.mean(e ** 2))), float(np.max(np.abs(e))),
            float(np.max(np.abs(r.ri_true))), bool(r.two_inch_lift))


def main():
    swa = {p: va.swa_03g(p) for p, _ in CASES}
    jobs = [(p, mph, s, g, swa[p]) for p, mph in CASES for s in ("rt", "consumer") for g in ("paper", "budget")]
    rows = {(r[0], r[2], r[3]): r for r in pool_map(one, jobs, 2)}
    print("| plant, fishhook | sensors | η₂ 38.5 (the paper's): RMS / max ° | peak RI | η₂ from the budget, gated: RMS / max ° | peak RI |")
    print("|---|---|---|---|---|---|")
    for p, mph in CASES:
        for s in ("rt", "consumer"):
            a, b = rows[(p, s, "paper")], rows[(p, s, "budget")]
            lift = lambda r: " (2-inch lift)" if r[7] else ""
            print(f"| {p} {mph:g} mph | `{s}` | {a[4]:.2f} / {a[5]:.2f} | {a[6]:.2f}{lift(a)} | "
                  f"{b[4]:.2f} / {b[5]:.2f} | {b[6]:.2f}{lift(b)} |")


if __name__ == "__main__":
    main()
