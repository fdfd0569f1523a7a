"""The studies over many runs: ``rollmpc montecarlo|validate``."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from rollmpc.pool import Interrupted
from rollmpc.cli.common import UserError, _done, _out_dir, _params, _progress, _slip


def cmd_montecarlo(args) -> int:
    import csv

    from rollmpc.studies import montecarlo as mc
    from rollmpc.plants.ours.params import PlantParams
    params = _params(args)
    if "plant" in params and not isinstance(params["plant"], PlantParams):
        raise UserError(f"--vehicle {args.vehicle}: montecarlo draws around this package's plant (a [plant] table); "
                        f"{params['plant'].name} is not one")
    out = _out_dir(args.out, "out/montecarlo")
    bar = _progress("montecarlo", args.runs, False)

    def write_csv(rows):
        with open(out / "montecarlo.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)

    try:
        rows = mc.run(args.runs, args.seed, args.workers, args.dask_scheduler,
                      progress=(lambda: bar.update(1)) if bar is not None else None,
                      nominal=params.get("plant"), model=params.get("vehicle"))
    except Interrupted as e:
        if bar is not None:
            bar.close()
        kept = sorted(e.rows, key=lambda r: r["run"])
        if kept:
            write_csv(kept)
        print(f"rollmpc: interrupted; workers stopped, {len(kept)} of {args.runs} finished runs kept"
              + (f" in {out / 'montecarlo.csv'}" if kept else ""), file=sys.stderr)
        return 128 + e.signum
    if bar is not None:
        bar.close()
    write_csv(rows)
    from rollmpc.report import plot_montecarlo
    plot_montecarlo(rows, out / "montecarlo.png")
    res = mc.summary(rows)
    (out / "montecarlo.json").write_text(json.dumps(res, indent=1, default=float))
    lines = [f"{res['runs']} runs of the 50 mph fishhook, uncertain plant"
             + (f" around {args.vehicle}" if params.get("plant") else "") + f", nominal controller (seed {args.seed}):"]
    for tag in ("off", "on"):
        lo, hi = res[f"pass_rate_{tag}_ci95"]
        lines.append(f"  controller {tag:>3}: pass rate (no two-inch lift) {res[f'pass_rate_{tag}']:.2f} "
                     f"[95 % CI {lo:.2f}-{hi:.2f}], rolled over {res[f'rolled_over_{tag}']}")
    lines.append("  worst controlled runs (peak |RI|, lift): " + "; ".join(
        f"run {r['run']}: RI {r['peak_abs_ri_on']:.3f} lift {'yes' if r['two_inch_lift_on'] else 'no'} "
        f"(mass x{r['mass_scale']:.2f}, h_cg {r['h_cg']:.3f} m, mu {r['friction']:.2f}, C_alpha x{r['stiffness_scale']:.2f}, "
        f"I_xx x{r['i_xx_scale']:.2f})" for r in res["worst_controlled"]))
    return _done(args, res, lines + [f"wrote {out}"], out)


def cmd_validate(args) -> int:
    from rollmpc.studies import validation as va
    params = _params(args)
    known_p, known_m = va.all_plant_names(), list(va.MANEUVERS)
    custom = {}
    if params:
        if "plant" not in params:
            raise UserError(f"--vehicle {args.vehicle}: validate needs a [plant] table (the car to simulate)")
        if args.quick or args.plants:
            raise UserError("--vehicle replaces the matrix's plants: not with --quick or --plants")
        name = "file_" + Path(args.vehicle).stem
        custom = {name: (params["plant"], params.get("vehicle") or params["plant"].prediction_params())}
        args.plants = name
        known_p = known_p + [name]
    if args.quick:
        plants, mans, speeds = va.QUICK["plants"], va.QUICK["maneuvers"], va.QUICK["speeds"]
    else:
        plants = args.plants.split(",") if args.plants else known_p
        mans = args.maneuvers.split(",") if args.maneuvers else known_m
        speeds = va.default_speeds(plants)
    for p_ in plants:
        if p_ not in known_p:
            raise UserError(f"--plants: unknown plant {p_!r}; known: {', '.join(known_p)}")
    for m_ in mans:
        if m_ not in known_m:
            raise UserError(f"--maneuvers: unknown maneuver {m_!r}; known: {', '.join(known_m)}")
    from rollmpc.loop.actuators import LAYOUTS
    layouts = args.layouts.split(",") if args.layouts else []
    for lay in layouts:
        if lay not in LAYOUTS:
            raise UserError(f"--layouts: unknown layout {lay!r}; known: {', '.join(LAYOUTS)}")
    from rollmpc.loop.sensors import SensorParams
    sensor_axis = args.sensors.split(",") if args.sensors else [va.SENSORS]
    for s_ in sensor_axis:
        try:
            SensorParams.preset(s_)
        except ValueError as e:
            raise UserError(f"--sensors: {e}") from None
    if args.dask_scheduler:
        # the scheduler answers before anything runs or is written
        from rollmpc.pool import dask_client
        try:
            dask_client(args.dask_scheduler).close()
        except (OSError, ImportError) as e:
            raise UserError(f"--dask-scheduler: {e}") from None
    slip_kw = _slip(args)
    out = _out_dir(args.out, "out/validate")
    models = args.models.split(",") if args.models else ["derived"]
    for m_ in models:
        if m_ not in va.MODELS:
            raise UserError(f"--models: unknown controller model {m_!r}; known: {', '.join(va.MODELS)}")
    fitting = {p_: True for p_ in plants} if "fitted" in models else None
    curving = {p_: (None, {}) for p_ in plants} if "curve" in models else None
    n = len(va.cells(plants, mans, speeds, {p_: 0.0 for p_ in plants}, None, layouts, sensors=tuple(sensor_axis),
                     fitted=fitting, curve=curving))
    bar = _progress("validate", n, False)
    try:
        res = va.run(plants, mans, speeds, workers=args.workers,
                     progress=(lambda: bar.update(1)) if bar is not None else None, custom=custom, layouts=layouts,
                     sensors=tuple(sensor_axis), models=tuple(models), dask_scheduler=args.dask_scheduler,
                     **slip_kw)
    except OSError as e:
        # a scheduler lost after the check above; any other OSError is not the scheduler's
        if not args.dask_scheduler:
            raise
        if bar is not None:
            bar.close()
        raise UserError(f"--dask-scheduler: {e}") from None
    except Interrupted as e:
        if bar is not None:
            bar.close()
        (out / "validation.json").write_text(json.dumps({"cells": va.without_traces(e.rows), "interrupted": True},
                                                        indent=1, default=float))
        print(f"rollmpc: interrupted; workers stopped, {len(e.rows)} of {n} finished cells kept in "
              f"{out / 'validation.json'}", file=sys.stderr)
        return 128 + e.signum
    if bar is not None:
        bar.close()
    command = ("rollmpc validate" + (" --quick" if args.quick else "") + (f" --vehicle {args.vehicle}" if params else "")
               + (f" --plants {args.plants}" if args.plants and not params else "")
               + (f" --maneuvers {args.maneuvers}" if args.maneuvers else "")
               + (f" --layouts {args.layouts}" if args.layouts else "")
               + (f" --sensors {args.sensors}" if args.sensors else "")
               + (f" --models {args.models}" if args.models else "")
               + ("" if args.slip_control else " --no-slip-control")
               + "".join(f" --slip {x}" for x in args.slip))
    (out / "validation.md").write_text(va.markdown(res, command))
    from rollmpc.report import plot_matrix
    plot_matrix(res, out, va.RI_MAX)
    (out / "validation.json").write_text(json.dumps(res, indent=1, default=float))
    lines = [f"validation matrix: {len(res['cells'])} cells, {'pass' if res['pass'] else 'FAIL'}"]
    lines += [f"  failed: {f}" for f in res["failed"]]
    return _done(args, res, lines + [f"wrote {out / 'validation.md'}"], out)
