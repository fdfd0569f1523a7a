"""Each axle's lateral force curve as the car shows it in a SISM, and the brush curve through it.

    python tools/axle_curve.py equinox commonroad_bmw_320i [--measured] [--run [--derived] [--set FIELD=VALUE]] [--workers 2]

Runs the slowly increasing steer (50 mph, 13.5°/s of handwheel, uncontrolled) on each plant and,
up to the first lifted wheel, takes each axle's lateral force from the quasi-steady balance of the
whole car (F_f + F_r = m·a_y, L_f·F_f − L_r·F_r = I_z·ṙ; the derived model's m, L_f, L_r, I_z)
against its kinematic slip angle (α_f = δ − atan((v + L_f·r)/u), α_r = −atan((v − L_r·r)/u)).
Through those points it fits the axle brush curve of the prediction model (docs/theory.md §11, "The
brush tyre option": initial slope C, peak μ·F_z at the static axle load) by least squares
(rollmpc.studies.tyre_curve, which `rollmpc identify` uses on measured logs), and
prints it beside the derived model's C_α. `slip reached / α_sl` says how far up the curve the
car went before a wheel lifted (α_sl = 3·μ·F_z/C, where the brush saturates): near 1 the peak is
measured, well below it μ is an extrapolation. `--measured` takes the curves from what a test
measures instead of the car's truth: `rollmpc testlog sism` (`rt` sensors) through
`rollmpc.studies.identify.tyre_curve`, the way `rollmpc identify` reports them.

`--run` then runs the default controller with the brush tyre on that curve (the derived model with
C_αf, C_αr replaced, MpcTuning.mu the mean of the two axles' μ) over the validation matrix's cells
of those plants (three maneuvers, two speeds) and prints each cell's peak true RI, time with a wheel
lifted and yaw-rate loss, and the targets' figures (`validation.targets`): how the controller
does when its tyre is the car's. `--derived` runs the same cells with the derived model as it is
(the default's linear tyre: the baseline); `--set FIELD=VALUE` changes the default's MpcTuning
further (e.g. `ri_constraint=axle_measured`). docs/theory.md §11 ("With the car's own tyre
curve") quotes it.
"""
from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from rollmpc.loop.simulate import simulate
from rollmpc.params import MpcTuning
from rollmpc.studies import tyre_curve as tc
from rollmpc.studies import validation as va
from rollmpc.studies.maneuvers import MPH, Sism

# the --set parser of the matrix variants (this folder)
from matrix_variant import _pairs  # noqa: E402


def axle_curves(plant: str, speed_mph: float = 50.0) -> dict:
    """The SISM's axle points (the car's truth, up to the first lifted wheel) and their brush
    fits: {"front": fit, "rear": fit, "lift_t": s or None, "c_derived": (C_αf, C_αr)}."""
    model = va.controller_model(plant)
    r = simulate(Sism(speed=speed_mph * MPH), plant=va.plant_spec(plant), controller=False)
    t_lift = va.first_lift_s(r)
    keep = (r.t > 1.0) & (r.t < (t_lift if t_lift is not None else np.inf))
    points = tc.axle_points(model, r.u, r.v, r.yaw_rate, np.gradient(r.yaw_rate, r.t), r.delta, r.a_y)
    return {"lift_t": t_lift, "c_derived": (model.c_alpha_f, model.c_alpha_r), **tc.fit_axles(model, points, keep)}


def measured_curves(plant: str, speed_mph: float = 50.0, sensors: str = "rt", seed: int = 0) -> dict:
    """The same curves from what a test would measure: `rollmpc testlog sism` on the plant
    (``sensors``, the log written and read back as a user's) through
    :func:`rollmpc.studies.identify.tyre_curve` with the derived model, beside the truth's lift."""
    import tempfile
    from pathlib import Path
    from rollmpc.studies import identify as idf
    model = va.controller_model(plant)
    run, _ = idf.record("sism", va.plant_spec(plant), sensors, seed=seed, speed=speed_mph * MPH)
    with tempfile.TemporaryDirectory() as d:
        run.to_csv(Path(d) / "sism.csv")
        cv = idf.tyre_curve([idf.read_log(Path(d) / "sism.csv")], model)
    return {**cv, "lift_t": va.first_lift_s(run),
            "c_derived": (model.c_alpha_f, model.c_alpha_r)}


def curve_model(plant: str, curves: dict | None = None, base=None):
    """The controller's model on the car's own curve (:func:`rollmpc.studies.tyre_curve.curve_model`
    on ``base`` or the derived VehicleParams). ``curves``: :func:`axle_curves`'s result (run here
    when not given)."""
    return tc.curve_model(base or va.controller_model(plant), curves or axle_curves(plant))


def controller_for(plant: str, tune: MpcTuning, curve: bool, sets) -> tuple:
    """The tools' `--curve` and `--set FIELD=VALUE`: (the controller's VehicleParams, None for
    the derived model unless ``curve``; ``tune`` on the car's own curve if ``curve``, then with the
    ``sets`` applied, checked against MpcTuning's fields)."""
    model = None
    if curve:
        model, brush = curve_model(plant)
        tune = tune.replace(**brush)
    return model, tune.replace(**_pairs(sets, "--set", {f.name for f in dataclasses.fields(MpcTuning)}))


def _run(curves: dict, workers: int, derived: bool, changes: dict) -> None:
    orig_model, orig_sim = va.controller_model, va.simulate_cell

    def model(name):
        return orig_model(name) if derived else curve_model(name, curves[name], orig_model(name))[0]

    def sim(cell, tune=None):
        tune = tune or va.tuning(cell.controller)
        if tune is not None and cell.controller == "default":
            if not derived:
                tune = tune.replace(**curve_model(cell.plant, curves[cell.plant], orig_model(cell.plant))[1])
            tune = tune.replace(**changes)
        return orig_sim(cell, tune)

    # the workers fork from this process (rollmpc.pool): they see the replacements
    va.controller_model, va.simulate_cell = model, sim
    va.CONTROLLERS = ("off", "default")
    plants = list(curves)
    res = va.run(plants, list(va.MANEUVERS), va.default_speeds(plants), workers=workers)
    print("| plant | maneuver | mph | peak true RI | wheel lifted s | two-inch lift | yaw-rate loss |")
    print("|---|---|---|---|---|---|---|")
    for c in res["cells"]:
        if c["controller"] == "default":
            loss = c.get("yaw_rate_loss")
            print(f"| {c['plant']} | {c['maneuver']} | {c['speed_mph']:g} | {c['peak_abs_ri_true']:.3f} | "
                  f"{c['lifted_wheel_s']:.2f} | {'yes' if c['two_inch_lift'] else 'no'} | "
                  f"{'—' if loss is None else f'{100 * loss:.0f} %'} |")
    for lab, m in va.targets(res["cells"]).items():
        print(lab, "where off lifts:", {k: (round(v, 3) if isinstance(v, float) else v)
                                         for k, v in m.items() if not isinstance(v, list)})


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plants", nargs="+", choices=va.all_plant_names())
    ap.add_argument("--run", action="store_true")
    ap.add_argument("--derived", action="store_true")
    ap.add_argument("--measured", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    changes = _pairs(args.set, "--set", {f.name for f in dataclasses.fields(MpcTuning)})
    print("| plant | axle | C_α derived kN/rad | C fitted kN/rad | μ fitted | peak F/F_z | slip reached / α_sl | "
          "RMS / F_z | first lift s |")
    print("|---|---|---|---|---|---|---|---|---|")
    curves = {}
    for p in args.plants:
        cv = curves[p] = measured_curves(p) if args.measured else axle_curves(p)
        for i, axle in enumerate(("front", "rear")):
            f = cv[axle]
            lift = "—" if cv["lift_t"] is None else f"{cv['lift_t']:.2f}"
            print(f"| {p} | {axle} | {cv['c_derived'][i] / 1e3:.0f} | {f['c'] / 1e3:.0f} | {f['mu']:.3f} | "
                  f"{f['peak_ratio']:.3f} | {f['reach']:.2f} | {f['rms']:.3f} | {lift} |")
    if args.run:
        what = "the derived model as it is" if args.derived else "the brush tyre on each plant's curve"
        print(f"\nThe default with {what}" + "".join(f", {k}={v}" for k, v in changes.items()) + ":")
        _run(curves, args.workers, args.derived, changes)


if __name__ == "__main__":
    main()
