"""Each wheel's commanded torque against the longitudinal force its tyre passes on, around the
first lifted wheel of a CommonRoad car (a diagnostic).

    python tools/wheel_forces.py commonroad_bmw_320i j_turn 50 [--curve] [--set FIELD=VALUE]

Runs one cell of the validation matrix (the default controller, rt sensors, the slip control; with
`--curve` the brush tyre on the car's own SISM curve, `tools/axle_curve.py`) and records the
published model's combined-slip tyre forces per wheel (vehiclemodels'
`formula_longitudinal_comb`, wrapped for the run) at each of the plant's `truth()` calls. Prints,
every 50 ms from 0.1 s before the first lift, per wheel fl, fr, rl, rr: the commanded torque
(the driver's plus the adjustment, motors and brakes) as a force at R_e, the tyre's longitudinal force [N], the share passed on, the wheel load,
and the sum of the wheel forces along the body (the steered front's lateral forces included) over
m against the car's a_x. docs/theory.md §11 ("With the car's own tyre curve") quotes it.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from rollmpc.params import MpcTuning
from rollmpc.plants import commonroad as crm
from rollmpc.studies import validation as va

# this folder's tools
from axle_curve import controller_for


def record(plant: str, maneuver: str, speed_mph: float, tune: MpcTuning, model):
    """(the run, [(t, F_x per wheel in the model's order LF RF LR RR, F_y likewise, truth)])."""
    _, _, tm, _ = crm._models()
    last = {"fx": [], "fy": []}
    lon, lat = tm.formula_longitudinal_comb, tm.formula_lateral_comb

    def lon_c(kappa, alpha, f0_x, p):
        f = lon(kappa, alpha, f0_x, p)
        last["fx"].append(f)
        return f

    def lat_c(kappa, alpha, gamma, mu_y, f_z, f0_y, p):
        f = lat(kappa, alpha, gamma, mu_y, f_z, f0_y, p)
        last["fy"].append(f)
        return f

    log = []
    truth = crm.CommonRoadPlant.truth

    def recorded(self):
        last["fx"].clear()
        last["fy"].clear()
        out = truth(self)
        if len(last["fx"]) >= 4 and len(last["fy"]) >= 4:
            log.append((self.t, np.array(last["fx"][-4:]), np.array(last["fy"][-4:]), out))
        return out

    swa = va.swa_03g(plant)
    tm.formula_longitudinal_comb, tm.formula_lateral_comb = lon_c, lat_c
    crm.CommonRoadPlant.truth = recorded
    try:
        r = va.simulate_cell(va.Cell(plant, maneuver, speed_mph, "default", swa, None, model), tune)
    finally:
        tm.formula_longitudinal_comb, tm.formula_lateral_comb = lon, lat
        crm.CommonRoadPlant.truth = truth
    return r, log


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plant", choices=[p for p in va.all_plant_names() if p.startswith("commonroad_")])
    ap.add_argument("maneuver", choices=list(va.MANEUVERS))
    ap.add_argument("speed_mph", type=float)
    ap.add_argument("--curve", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    args = ap.parse_args(argv)
    model, tune = controller_for(args.plant, va.tuning("default"), args.curve, args.set)
    model = model or va.controller_model(args.plant)
    r, log = record(args.plant, args.maneuver, args.speed_mph, tune, model)
    lifted = np.flatnonzero(np.max(r.lift, axis=1) > va.LIFT_M)
    if not len(lifted):
        sys.exit(f"{args.plant} {args.maneuver} {args.speed_mph:g} mph: no wheel lifts")
    t_lift = float(r.t[lifted[0]])
    m, r_e = model.m, model.r_e
    times = np.array([entry[0] for entry in log])
    print(f"{args.plant} {args.maneuver} {args.speed_mph:g} mph ({'the car’s curve' if args.curve else 'derived model'}"
          + "".join(f", {item}" for item in args.set) + f"): first lift t {t_lift:.3f} s; wheels fl, fr, rl, rr")
    for t in t_lift + np.arange(-0.1, 0.051, 0.05):
        j = int(np.argmin(np.abs(times - t)))
        tt, fx, fy, out = log[j]
        i = min(int(np.searchsorted(r.t, tt)), len(r.t) - 1)
        cmd = np.asarray(r.torque_cmd[i]) / r_e   # the driver's plus the adjustment, motors and brakes
        fx_ours = fx[crm.OURS_TO_MODEL]
        d = out["delta"]
        along = (fx[0] + fx[1]) * math.cos(d) - (fy[0] + fy[1]) * math.sin(d) + fx[2] + fx[3]
        share = [f"{100 * a / c:.0f} %" if abs(c) > 100 else "—" for a, c in zip(fx_ours, cmd)]
        print(f"  t {tt:.3f}: commanded {np.round(cmd).astype(int)} N, passed on {np.round(fx_ours).astype(int)} N "
              f"({', '.join(share)}), F_z {np.round(out['fz']).astype(int)} N; net commanded {cmd.sum() / m:+.2f}, "
              f"wheel forces along the body {along / m:+.2f}, a_x {out['a_x']:+.2f} m/s2")


if __name__ == "__main__":
    main()
