"""Each wheel's commanded torque against the longitudinal force its tyre passes on, around the
first lifted wheel of a CommonRoad car (a diagnostic).

    python tools/wheel_forces.py commonroad_bmw_320i j_turn 50 [--curve] [--set FIELD=VALUE] [--axles]

Runs one cell of the validation matrix (the default controller, rt sensors, the slip control; with
`--curve` the brush tyre on the car's own SISM curve, `tools/axle_curve.py`) and records the
published model's combined-slip tyre forces per wheel (vehiclemodels'
`formula_longitudinal_comb`, wrapped for the run) at each of the plant's `truth()` calls. Prints,
every 50 ms from 0.1 s before the first lift, per wheel fl, fr, rl, rr: the commanded torque
(the driver's plus the adjustment, motors and brakes) as a force at R_e, the tyre's longitudinal force [N], the share passed on, the wheel load,
and the sum of the wheel forces along the body (the steered front's lateral forces included) over
m against the car's a_x. `--axles` prints instead, every 40 ms from 0.3 s before the first lift
to 0.1 s after it, per axle: its kinematic slip angle (α_f = δ − atan((v + L_f·r)/u),
α_r = −atan((v − L_r·r)/u), the model's), the lateral force the car's tyres give (the sum over
the axle's two wheels, combined slip, along the wheel), the brush on the car's own SISM curve
(`tools/axle_curve.py`) at the static axle load and at the axle's load at that instant, and that
load against the static one, beside the car's a_x: how much of a gap between the car's axle and
its quasi-static curve the axle's load explains. docs/theory.md §11 ("With the car's own tyre
curve") quotes it.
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


def print_axles(plant: str, r, log, t_lift: float, model) -> None:
    """The `--axles` table (the module docstring)."""
    from axle_curve import axle_curves
    from rollmpc.studies import tyre_curve as tc
    curves = axle_curves(plant)
    static = tc.static_axle_loads(model)
    times = np.array([entry[0] for entry in log])
    print("| t s | a_x m/s2 | axle | alpha deg | car's F_y N | brush at static F_z | brush at the axle's F_z | "
          "axle F_z / static |\n|---|---|---|---|---|---|---|---|")
    for t in t_lift + np.arange(-0.3, 0.101, 0.04):
        j = int(np.argmin(np.abs(times - t)))
        tt, _, fy, out = log[j]
        i = min(int(np.searchsorted(r.t, tt)), len(r.t) - 1)
        u, v, yaw, d = out["u"], out["v"], out["yaw_rate"], out["delta"]
        fz = np.asarray(out["fz"])   # fl, fr, rl, rr
        alpha = dict(zip(("front", "rear"), (float(a) for a in tc.kinematic_slip(model, u, v, yaw, d))))
        # the model's tyre order LF RF LR RR (its y axis mirrored, and so its slip angle: the
        # force has our sign)
        force = {"front": fy[0] + fy[1], "rear": fy[2] + fy[3]}
        load = {"front": fz[0] + fz[1], "rear": fz[2] + fz[3]}
        for axle, f_static in zip(("front", "rear"), static):
            c = curves[axle]
            a = alpha[axle]
            b0 = math.copysign(float(tc.brush(c["c"], c["mu"] * f_static, abs(a))), a)
            b1 = math.copysign(float(tc.brush(c["c"], c["mu"] * load[axle], abs(a))), a)
            print(f"| {tt:.2f} | {r.a_x[i]:+.2f} | {axle} | {math.degrees(a):+.2f} | {force[axle]:+.0f} | {b0:+.0f} | "
                  f"{b1:+.0f} | {load[axle] / f_static:.2f} |")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plant", choices=[p for p in va.all_plant_names() if p.startswith("commonroad_")])
    ap.add_argument("maneuver", choices=list(va.MANEUVERS))
    ap.add_argument("speed_mph", type=float)
    ap.add_argument("--curve", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--axles", action="store_true", help="each axle's force against its curve (the docstring)")
    args = ap.parse_args(argv)
    model, tune = controller_for(args.plant, va.tuning("default"), args.curve, args.set)
    model = model or va.controller_model(args.plant)
    r, log = record(args.plant, args.maneuver, args.speed_mph, tune, model)
    t_lift = va.first_lift_s(r)
    if t_lift is None:
        sys.exit(f"{args.plant} {args.maneuver} {args.speed_mph:g} mph: no wheel lifts")
    heading = (f"{args.plant} {args.maneuver} {args.speed_mph:g} mph ({'the car’s curve' if args.curve else 'derived model'}"
               + "".join(f", {item}" for item in args.set) + f"): first lift t {t_lift:.3f} s")
    if args.axles:
        print(heading)
        print_axles(args.plant, r, log, t_lift, model)
        return
    m, r_e = model.m, model.r_e
    times = np.array([entry[0] for entry in log])
    print(heading + "; wheels fl, fr, rl, rr")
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
