"""The validation matrix with the default controller changed: the tables of docs/theory.md §11
that compare one setting against another (the steer preview's τ, the slip control's threshold,
the RI output, …) are made by this.

    python tools/matrix_variant.py --set steer_preview=0.05 [--set ri_output=suspension]
        [--slip kappa_max=0.08] [--no-slip-control] [--plants equinox,commonroad_ford_escort]
        [--maneuvers fishhook] [--layouts brakes,rear_tv] [--rsc] [--models derived,curve] [--sensors rt,consumer] [--quick]
        [--workers 2] [--json F]

`--set FIELD=VALUE` replaces a field of the default's MpcTuning (numbers, booleans and names as
in a vehicle file's [mpc] table); `--slip FIELD=VALUE` a field of every cell's wheel-slip control
(`rollmpc.loop.actuators.SlipControl`: kappa_max, release_s, reapply_s). The paper's controller
(`linear`) runs beside it with the same slip control, as the matrix's reference; `--layouts`
adds the variant on those actuator layouts (`default/<layout>`), `--rsc` the production-style
baseline with the same slip control; `--models` the matrix's controller-model axis
(`rollmpc validate --models`), the `--set` changes applied on top of a `curve` cell's own (its
brush on the measured curve and the disturbance estimate), so that `--set tyre_model=brush_ax`
runs those cells with that tyre on the same curve and `--set disturbance_gain=0` without the
estimate; `--sensors` the sensors axis (the first preset for every cell, the
others for the default controller's cells again). Prints the
summary row of each (the columns of docs/validation.md's summary), its figures where the
uncontrolled car lifts a wheel (`validation.targets`), then the cells where the variant's peak true RI differs from the paper's controller by more than 0.02 or a wheel lifted.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from rollmpc.cli.common import UserError, _slip
from rollmpc.studies import validation as va
from rollmpc.loop.actuators import SlipControl
from rollmpc.params import MpcTuning


def _value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def _pairs(items, what: str, allowed) -> dict:
    out = {}
    for item in items:
        if "=" not in item:
            sys.exit(f"{what}: expected FIELD=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        if k not in allowed:
            sys.exit(f"{what}: unknown field {k!r}; known: {', '.join(sorted(allowed))}")
        out[k] = _value(v)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--slip", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--no-slip-control", action="store_true")
    ap.add_argument("--plants")
    ap.add_argument("--maneuvers")
    ap.add_argument("--layouts", default="")
    ap.add_argument("--rsc", action="store_true")
    ap.add_argument("--models", default="derived")
    ap.add_argument("--sensors", default="rt", help="the sensors axis (rollmpc validate --sensors); the first for every cell")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    fields = {f.name for f in dataclasses.fields(MpcTuning)}
    changes = _pairs(args.set, "--set", fields)
    try:  # the CLI's own --slip parser: the same checks and messages as `rollmpc validate --slip`
        slip_control = _slip(argparse.Namespace(slip=args.slip, slip_control=not args.no_slip_control))
    except UserError as e:
        sys.exit(str(e))
    slip_control = slip_control.get("slip_control", SlipControl())
    slip = dict(item.split("=", 1) for item in args.slip)
    variant = MpcTuning.paper_simulation().replace(**changes)  # validates the values
    base_tuning = va.tuning

    def tuning(controller: str):
        if controller == "default":
            return variant
        if controller.startswith("default/"):
            return variant.replace(actuators=controller.split("/", 1)[1])
        return base_tuning(controller)

    base_simulate = va.simulate_cell

    def simulate_cell(cell, tune=None):
        # a curve cell: its own changes (the brush on its curve), then the variant's on top
        if tune is None and cell.model_name == "curve" and cell.controller == "default":
            tune = variant.replace(**dict(cell.tune_changes)).replace(**changes)
            cell = dataclasses.replace(cell, tune_changes=())
        return base_simulate(cell, tune)

    # the workers fork from this process (rollmpc.pool), so they see the variant too
    va.tuning, va.simulate_cell = tuning, simulate_cell
    va.CONTROLLERS = ("off", "linear", "default") + (("rsc",) if args.rsc else ())
    layouts = tuple(x for x in args.layouts.split(",") if x)
    if args.quick:
        plants, mans, speeds = va.QUICK["plants"], va.QUICK["maneuvers"], va.QUICK["speeds"]
    else:
        plants = args.plants.split(",") if args.plants else va.all_plant_names()
        mans = args.maneuvers.split(",") if args.maneuvers else list(va.MANEUVERS)
        speeds = va.default_speeds(plants)
    try:
        res = va.run(plants, mans, speeds, workers=args.workers, slip_control=slip_control, layouts=layouts,
                     models=tuple(args.models.split(",")), sensors=tuple(args.sensors.split(",")))
    except ValueError as e:
        sys.exit(str(e))
    label = ", ".join(f"{k}={v}" for k, v in {**changes, **{f"slip.{k}": v for k, v in slip.items()}}.items()) or "as is"
    print(f"default with {label}; slip control {'off' if slip_control is None else dataclasses.asdict(slip_control)}")
    print("| controller | cells | failed | spins | 2-inch lifts | a wheel lifted | largest peak β ° | "
          "RI > 0.90 where off lifts | > linear + 0.02 where linear holds |")
    print("|---|---|---|---|---|---|---|---|---|")
    for lab in res["summary"]:
        s = res["summary"][lab]
        above = "—" if s["above_linear_0.02"] is None else s["above_linear_0.02"]
        print(f"| {lab} | {s['cells']} | {s['failed']} | {s['spins']} | {s['two_inch_lifts']} | {s['wheel_lifted']} | "
              f"{s['peak_sideslip_deg']:.1f} | {s['ri_above_ri_max_0.10']} | {above} |")
    print("Where the uncontrolled car lifts a wheel (docs/validation.md's targets table):")
    for lab, m in va.targets(res["cells"]).items():
        w = m.get("not_better_why")
        vs = (f", better than rsc {m['better_than_rsc']}/{m['cells']} (not: {w['lower_ri']} lower RI at more loss, "
              f"{w['less_loss']} less loss at higher RI, {w['neither']} neither)" if "better_than_rsc" in m else "")
        print(f"  {lab}: {m['cells']} cells, peak RI median {m['ri_median']:.3f} ({m['ri_min']:.2f}-{m['ri_max']:.2f}), "
              f"within 0.10 of RI_max {m['ri_within_0.10']}, yaw-rate loss median {100 * m['yaw_loss_median']:.0f} % "
              f"(to the lift {100 * m['yaw_loss_to_lift_median']:.0f} %), path deviation to the lift median "
              f"{m['path_dev_median_m']:.2f} m{vs}")
    for r in res["cells"]:
        if r["controller"].startswith("default") and (r.get("ri_minus_linear", 0) > 0.02 or r["lifted_wheel_s"] > 0):
            print(f"  {r['controller']} {r['plant']} {r['maneuver']} {r['speed_mph']:g} mph: peak RI {r['peak_abs_ri_true']:.3f} "
                  f"({r.get('ri_minus_linear', float('nan')):+.3f} against linear), lifted {r['lifted_wheel_s']:.2f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1, default=str)


if __name__ == "__main__":
    main()
