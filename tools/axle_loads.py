"""Each axle's load and RI where a wheel of the controlled car first lifts (> 1 mm).

    python tools/axle_loads.py commonroad_ford_escort sine_with_dwell 45 [--controller default] [--curve]
        [--set FIELD=VALUE] [--at SECONDS]

Runs one cell of the validation matrix (rt sensors, the slip control, the derived model) and
prints, at the first lift and every 0.04 s after it (five rows): the whole car's RI (eq. 15),
each axle's own RI ΔF_z,axle / F_z,axle, the front axle's share of the load (static beside it),
the rear axle's share of the lateral load transfer (1 − χ_f beside it), the longitudinal
acceleration a_x and the share of the load m·a_x·h/L moves quasi-statically (h the whole
car's C.G. height), the controller's and the brakes' torques, and the MPC's own RI (its first
predicted step). `--curve`: the default on the car's own SISM curve (the brush tyre,
`tools/axle_curve.py`); `--set FIELD=VALUE` changes the default's MpcTuning (after `--curve`);
`--at SECONDS`: the rows from that time instead of the first lift (a run where no wheel lifts).
docs/theory.md §11 ("The Escort's inner rear wheel", "With the car's own tyre curve") quotes it.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from rollmpc.studies import validation as va
from rollmpc.units import G

# this folder's tools: the car's own tyre curve and the --set parser of the matrix variants
from axle_curve import controller_for


def axle_rows(plant: str, maneuver: str, speed_mph: float, controller: str = "default", every_s: float = 0.04,
              rows: int = 5, tune=None, model=None, at_s: float | None = None) -> tuple[dict, list[dict]]:
    """(the car's static figures, the rows at the first lift and after it, or from ``at_s`` [s]
    if given); no rows if no wheel lifts and no ``at_s``. ``tune``, ``model``: the controller's
    MpcTuning and VehicleParams in place of the cell's (default: its tuning, the plant's derived
    model)."""
    model = model or va.controller_model(plant)
    r = va.simulate_cell(va.Cell(plant, maneuver, speed_mph, controller, va.swa_03g(plant), None, model), tune)
    wheelbase = model.l_f + model.l_r
    h = (model.m_s * model.h_cg + (model.m - model.m_s) * model.r_e) / model.m   # the whole car's C.G.
    static = {"front_share": model.l_r / wheelbase, "rear_transfer_share": 1.0 - model.chi_front,
              "shift_per_ax": h / (wheelbase * G)}
    t_lift = va.first_lift_s(r) if at_s is None else at_s
    if t_lift is None:
        return static, []
    dt = float(r.t[1] - r.t[0])
    out = []
    for i in int(np.searchsorted(r.t, t_lift)) + np.arange(rows) * int(round(every_s / dt)):
        if i >= len(r.t):
            break
        fz = np.asarray(r.fz[i])
        front, rear = fz[0] + fz[1], fz[2] + fz[3]
        ri_r = (fz[3] - fz[2]) / rear
        out.append({"t": float(r.t[i]), "ri": float(r.ri_true[i]), "ri_front": float((fz[1] - fz[0]) / front),
                    "ri_rear": float(ri_r), "front_share": float(front / (front + rear)),
                    "rear_transfer_share": float(ri_r * rear / (r.ri_true[i] * (front + rear))),
                    "a_x": float(r.a_x[i]), "lift_mm": (1000 * np.asarray(r.lift[i])).round(1).tolist(),
                    "torque_sum": float(np.sum(r.adjustment[i]) + np.sum(r.driver_torque[i])),
                    "ri_model": float(np.ravel(r.ri_predicted[i])[0]),
                    "brake_sum": float(np.sum(r.brake[i]))})
    return static, out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plant")
    ap.add_argument("maneuver", choices=list(va.MANEUVERS))
    ap.add_argument("speed_mph", type=float)
    ap.add_argument("--controller", default="default")
    ap.add_argument("--curve", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--at", type=float, default=None, metavar="SECONDS")
    args = ap.parse_args(argv)
    tune = model = None
    if args.curve or args.set:
        if args.controller != "default":
            sys.exit("--curve, --set: the default controller's model and tuning only")
        model, tune = controller_for(args.plant, va.tuning("default"), args.curve, args.set)
    static, rows = axle_rows(args.plant, args.maneuver, args.speed_mph, args.controller, tune=tune, model=model,
                             at_s=args.at)
    label = ", ".join((["the car's curve"] if args.curve else []) + args.set)
    print(f"{args.plant} {args.maneuver} {args.speed_mph:g} mph, {args.controller}{f' ({label})' if label else ''}: static front share "
          f"{static['front_share']:.3f}, 1 - chi_f {static['rear_transfer_share']:.3f}")
    if not rows:
        print("  no wheel lifts")
    for w in rows:
        print(f"  t {w['t']:.3f} s: RI {w['ri']:+.3f}, front {w['ri_front']:+.3f}, rear {w['ri_rear']:+.3f}; front share "
              f"{w['front_share']:.3f} (a_x {w['a_x']:+.2f} m/s2 moves {static['shift_per_ax'] * -w['a_x']:+.3f}); rear "
              f"share of the transfer {w['rear_transfer_share']:.3f}; torques {w['torque_sum'] / 1000:+.2f} kN*m, brakes "
              f"{w['brake_sum'] / 1000:+.2f} kN*m; the MPC's RI (first predicted step) {w['ri_model']:+.3f}; lift {w['lift_mm']} mm")


if __name__ == "__main__":
    main()
