"""A vehicle from its logs: ``rollmpc testlog|identify``."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from rollmpc.studies.maneuvers import DEG
from rollmpc.cli.common import UserError, _emit, _out_dir, _params, _write_provenance


def _log_path(path: str, what: str) -> Path:
    p = Path(path)
    if p.is_dir():
        raise UserError(f"{what} {path}: is a folder, give a file name")
    if not p.absolute().parent.is_dir():
        raise UserError(f"{what} {path}: its folder {p.absolute().parent} does not exist")
    return p


def cmd_testlog(args) -> int:
    from rollmpc.studies import identify as idf
    from rollmpc.studies.maneuvers import MPH
    from rollmpc.plants.ours.params import PlantParams
    from rollmpc.loop.sensors import SensorParams
    params = _params(args)
    out = _log_path(args.out, "--out")
    plant = params.get("plant") or PlantParams.paper_equinox()
    sensors = SensorParams.preset(args.sensors) if args.sensors else params.get("sensors") or SensorParams.rt()
    d = 1 if args.direction == "left" else -1
    try:
        run, amp = idf.record(args.kind, plant, sensors, args.seed, args.speed_mph * MPH, d,
                              None if args.amplitude_deg is None else args.amplitude_deg * DEG,
                              args.a_y_target_g * idf.G)
    except ValueError as e:
        raise UserError(f"testlog {args.kind} on {getattr(plant, 'name', type(plant).__name__)}: {e}") from None
    run.to_csv(out)
    args.provenance.setups[out.stem] = run.setup
    _write_provenance(out.absolute().parent, args, name=out.stem + ".run.json")
    kf = {"log": str(out), "kind": args.kind, "plant": run.plant, "samples": int(len(run.t)),
          "duration_s": float(run.t[-1]), "peak_abs_a_y_mps2": float(np.max(np.abs(run.a_y))), "sensors": sensors.name,
          "amplitude_deg": None if amp is None else amp / DEG,
          "imu_height_m": sensors.imu_height, "imu_x_m": sensors.imu_x}
    how = "" if amp is None else (f", handwheel {amp / DEG:.1f}°" + ("" if args.amplitude_deg is not None
                                                                    else f" (the car's SISM at {args.a_y_target_g:g} g)"))
    _emit(args, kf, [f"testlog {args.kind} on {run.plant}: {len(run.t)} samples over {run.t[-1]:.1f} s{how}, peak |a_y| "
                     f"{kf['peak_abs_a_y_mps2']:.2f} m/s², sensors {sensors.name} (accelerometer {sensors.imu_height:g} m "
                     f"above the roll axis, {sensors.imu_x:g} m ahead of the C.G.)", f"wrote {out}"])
    return 0


def cmd_identify(args) -> int:
    from rollmpc import files, vehicles
    from rollmpc.studies import identify as idf
    from rollmpc.params import VehicleParams
    out = _log_path(args.out, "--out")
    base, imu, base_mpc = VehicleParams.paper_equinox(), None, None
    if args.base:
        try:
            tables = files.load_all(vehicles.resolve(args.base))
        except (ValueError, TypeError) as e:
            raise UserError(f"--base {args.base}: {e}") from None
        if "vehicle" not in tables:
            raise UserError(f"--base {args.base}: no [vehicle] table (the base the fit starts from)")
        base = tables["vehicle"]
        base_mpc = tables.get("mpc")  # the tuning --curve starts from
        if "sensors" in tables:
            imu = (tables["sensors"].imu_height, tables["sensors"].imu_x)
    # the mounting: the flags, else the logs' run.json (which a base [sensors] table must not
    # contradict), else the base's [sensors], else the roll axis with a warning
    import warnings as _w
    try:
        logs = [idf.read_log(p) for p in args.logs]
        with _w.catch_warnings(record=True) as caught:
            _w.simplefilter("always")
            from_logs = idf.mounting(logs, None, default=imu or (0.0, 0.0))
        if args.imu_height is not None or args.imu_x is not None:
            imu = (args.imu_height if args.imu_height is not None else from_logs[0],
                   args.imu_x if args.imu_x is not None else from_logs[1])
        else:
            if any(lg.imu for lg in logs) and imu is not None and tuple(imu) != tuple(from_logs):
                raise UserError(f"--base {args.base}: its [sensors] mounting {tuple(imu)} m contradicts the logs' "
                                f"{tuple(from_logs)} m (recorded by testlog); give --imu-height/--imu-x to choose")
            if caught and imu is None:
                print(f"rollmpc: warning: {caught[0].message}", file=sys.stderr)
            imu = from_logs
        res = idf.identify(logs, base, imu=imu, use_roll=args.with_roll)
    except ValueError as e:
        raise UserError(str(e)) from None
    if args.curve:
        try:
            vehicle, tune = res.curve_tuning(base_mpc)
        except ValueError as e:
            raise UserError(f"--curve: {e}") from None
        files.write(out, vehicle=vehicle, mpc=tune)
        wrote = (f"wrote {out}: [vehicle] with the curve's C, [mpc] the brush on it (mu {tune.mu:.3f}) and the "
                 f"disturbance estimate (disturbance_gain {tune.disturbance_gain:g}), each axle's RI bounded "
                 f"(ri_constraint {tune.ri_constraint})")
    else:
        files.write(out, vehicle=res.vehicle)
        wrote = f"wrote {out}"
    if args.report:
        folder = _out_dir(args.report, "out/identify")
        idf.write_report(res, folder, imu)
    doc = res.to_json()
    lines = [f"fitted {len(res.fitted)} parameters from {len(res.logs)} logs (accelerometer {imu[0]:g} m above the roll "
             f"axis, {imu[1]:g} m ahead of the C.G.):"]
    for k, v in res.fitted.items():
        lo, hi = res.ci95[k]
        lines.append(f"  {k:12s} {v:12.6g}   95 % [{lo:.6g}, {hi:.6g}]")
    lines.append(f"  held at the base value (the logs do not determine them): {', '.join(res.held) or 'none'}")
    cv = res.tyre_curve
    if cv is None:
        lines.append("  tyre curve: none (no log goes beyond the linear range; a SISM taken further gives it)")
    else:
        lines.append(f"  tyre curve (brush, from {', '.join(cv['logs'])}; "
                     f"{'peak measured' if cv['mu_measured'] else 'peak extrapolated: the test stayed below it'}):")
        for axle in ("front", "rear"):
            f = cv[axle]
            lines.append(f"    {axle:5s} C {f['c']:10.6g} N/rad   mu {f['mu']:.3f}   slip reached / alpha_sl {f['reach']:.2f}")
    lines.append(wrote)
    _emit(args, doc, lines)
    return 0
