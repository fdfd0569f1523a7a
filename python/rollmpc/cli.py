"""Command line (docs/theory.md §10): ``rollmpc demo|sism|fishhook|nhtsa|dlc|flick`` (also
``python -m rollmpc``). Each writes PNG figures and CSV time series under ``--out``; ``--json``
prints the key figures as one JSON object on the last line. Units at this edge: mph, km/h, deg.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from rollmpc.studies import experiments as ex
from rollmpc.pool import Interrupted
from rollmpc.studies.maneuvers import DEG

MAX_KMH = 200.0


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        self.exit(2, f"rollmpc: error: {message}\n")


class UserError(Exception):
    """A bad argument found after parsing: reported in one line with exit code 2."""




def _bounded(kind, lo, hi, what: str, unit: str = ""):
    """An argparse type: a number of `kind` in [lo, hi], else one line naming the range."""
    span = f"[{lo}, {hi}]" if kind is int else f"[{lo:g}, {hi:g}]"
    noun = "an integer" if kind is int else "a number"

    def parse(text: str):
        try:
            v = kind(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{what} must be {noun} in {span}{unit}, got {text!r}") from None
        if not (isinstance(v, int) or math.isfinite(v)) or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{what} must be in {span}{unit}, got {text}")
        return v
    parse.__name__ = what   # argparse names the type in its own messages
    return parse


MAX_WORKERS = max(1, os.cpu_count() or 1)
# Speeds from walking pace (the controller is inactive below 2 m/s) to 200 km/h.
_speed_mph = _bounded(float, 1.0, round(MAX_KMH / 1.609344, 1), "speed", " mph")
_speed_kmh = _bounded(float, 1.0, MAX_KMH, "speed", " km/h")
_h_cg = _bounded(float, 0.25, 1.5, "h_cg", " m")
_seed = _bounded(int, 0, 2**32 - 1, "seed")
_swa_deg = _bounded(float, 1.0, 720.0, "fishhook amplitude", " deg")
_runs = _bounded(int, 1, 100_000, "runs")
_workers = _bounded(int, 1, MAX_WORKERS, "workers", " (the CPU count)")
_amplitude = _bounded(float, 1.0, 270.0, "amplitude", " deg")
_imu_height = _bounded(float, -2.0, 2.0, "imu-height", " m")
_imu_x = _bounded(float, -3.0, 3.0, "imu-x", " m")


def _library() -> list[str]:
    from rollmpc.vehicles import names
    return names()


def _out_dir(path: str | None, default: str) -> Path:
    """The output folder: ``--out`` if given (its parent must exist, so a mistyped path does not
    grow a tree of folders), else ``default`` under ``out/``, which is created as needed — on a
    fresh checkout ``rollmpc demo`` must just work."""
    if path is None:
        Path(default).parent.mkdir(parents=True, exist_ok=True)
        path = default
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"--out {path}: exists and is not a folder")
    if not p.exists():
        if not p.absolute().parent.is_dir():
            raise UserError(f"--out {path}: its parent folder {p.absolute().parent} does not exist")
        try:
            p.mkdir()
        except OSError as e:
            raise UserError(f"--out {path}: cannot create it ({e.strerror})") from None
    probe = p / ".rollmpc-write-test"
    try:
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UserError(f"--out {path}: not writable ({e.strerror})") from None
    return p


def _clean(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, float)):
            out[k] = float(v) if math.isfinite(v) else None
        elif isinstance(v, (np.integer,)):
            out[k] = int(v)
        elif isinstance(v, (np.bool_,)):
            out[k] = bool(v)
        else:
            out[k] = v
    return out


def _progress(desc: str, total: int, quiet: bool):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc=desc, file=sys.stderr, disable=quiet, leave=False)


def _write_run(run, out: Path, stem: str, other=None) -> dict:
    """The run's CSV, figure and key figures (``<stem>.json``); its setup is kept for run.json."""
    run.to_csv(out / f"{stem}.csv")
    run.plot(out / f"{stem}.png", other=other)
    kf = run.key_figures()
    (out / f"{stem}.json").write_text(json.dumps(_clean(kf), indent=1))
    _SETUPS[stem] = run.setup
    return kf


# setups of the runs written by this command, and its arguments, for run.json
_SETUPS: dict = {}
_ARGV: list | None = None


def _write_provenance(out: Path, args, extra: dict | None = None, name: str = "run.json") -> None:
    """``run.json`` (or ``name``): what produced the folder — rollmpc's version, the command line, the options,
    the --vehicle file's text, the platform, and each run's setup (plant, controller's model,
    tunings, sensors, seed)."""
    import platform
    from importlib import metadata
    try:
        version = metadata.version("rollmpc")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a source tree
        version = "unknown"
    opts = {k: v for k, v in vars(args).items() if k != "func"}
    vehicle_file = None
    if getattr(args, "vehicle", None):
        from rollmpc.vehicles import resolve
        path = resolve(args.vehicle)
        vehicle_file = {"path": str(path), "text": path.read_text()}
    # the command as typed (``rollmpc ...`` and ``python -m rollmpc ...`` are the same program)
    doc = {"rollmpc": version, "command": ["rollmpc", *(_ARGV if _ARGV is not None else sys.argv[1:])], "options": opts, "vehicle_file": vehicle_file,
           "platform": {"python": platform.python_version(), "numpy": np.__version__,
                        "system": platform.platform(), "machine": platform.machine()},
           "runs": dict(_SETUPS), **(extra or {})}
    (out / name).write_text(json.dumps(doc, indent=1, default=str))


def _done(args, figures: dict, lines: list[str], out: Path) -> int:
    """A command's end: its figures (JSON with --json) or lines, run.json beside its outputs."""
    _emit(args, figures, lines)
    _write_provenance(out, args)
    return 0


def _emit(args, figures: dict, lines: list[str]) -> None:
    if args.json:
        print(json.dumps(_clean(figures) if "runs" not in figures else figures, default=float))
    else:
        for line in lines:
            print(line)


def _params(args, simulates: bool = True) -> dict:
    """The tables of ``--vehicle`` (a parameter file or a library name, :mod:`rollmpc.vehicles`);
    {} without it. An explicit ``--sensors`` wins over the file's [sensors]. A file without a
    [plant] table: a library car this package simulates (the CommonRoad ones), named or the file's
    base, runs as that plant;
    any other, for a command that ``simulates``, says on stderr which plant it simulates — never a
    silent substitute."""
    if not getattr(args, "vehicle", None):
        return {}
    from rollmpc import files, vehicles
    try:
        tables = files.load_all(vehicles.resolve(args.vehicle))
    except (ValueError, TypeError) as e:
        raise UserError(f"--vehicle {args.vehicle}: {e}") from None
    if "plant" not in tables and simulates:
        # a library car this package simulates, named or the file's base (or its base's)
        plant = None
        try:
            for name in [args.vehicle, *files.bases(vehicles.resolve(args.vehicle))]:
                plant = vehicles.library_plant(name)
                if plant is not None:
                    break
        except ImportError as e:
            raise UserError(f"--vehicle {args.vehicle}: {e}") from None
        if plant is not None:
            tables["plant"] = plant
        else:
            print(f"rollmpc: --vehicle {args.vehicle} has no [plant] table: simulating this package's Equinox "
                  f"(PlantParams.paper_equinox), the file's [vehicle] as the controller's model", file=sys.stderr)
    if getattr(args, "h_cg", None) is not None and "plant" in tables:
        raise UserError(f"--h-cg and the [plant] table of --vehicle {args.vehicle} both set the C.G.: give one")
    if "plant" in tables:
        from rollmpc.loop.actuators import check_realisable
        from rollmpc.params import MpcTuning
        layout = (tables.get("mpc") or MpcTuning.paper_simulation()).actuators
        try:
            check_realisable(layout, tables["plant"])
        except ValueError as e:
            raise UserError(f"--vehicle {args.vehicle}: {e}") from None
    if args.sensors is not None:
        tables.pop("sensors", None)
    return tables


def _sensors(args) -> str:
    return args.sensors or "rt"


def _swa(args, params: dict):
    if getattr(args, "swa_deg", None):
        return args.swa_deg * DEG / 6.5
    res = ex.sism(h_cg=ex.SIM_HCG if args.h_cg is None else args.h_cg, seed=args.seed, params=params)
    return res.swa


def cmd_sism(args) -> int:
    params = _params(args)
    out = _out_dir(args.out, "out/sism")
    res = ex.sism(h_cg=args.h_cg or ex.SIM_HCG, seed=args.seed, params=params)
    res.left.to_csv(out / "sism_left.csv")
    res.right.to_csv(out / "sism_right.csv")
    _SETUPS.update(sism_left=res.left.setup, sism_right=res.right.setup)
    from rollmpc.report import plot_sism
    plot_sism(res, out / "sism.png")
    kf = res.key_figures()
    (out / "sism.json").write_text(json.dumps(_clean(kf), indent=1))
    return _done(args, kf, [f"SWA_0.3g left {kf['swa_03g_left_deg']:.2f} deg, right {kf['swa_03g_right_deg']:.2f} deg, "
                     f"average {kf['swa_03g_deg']:.2f} deg (paper 26.76 / 26.51); fishhook amplitude "
                     f"{kf['swa_fishhook_deg']:.1f} deg", f"wrote {out}"], out)


def _run_line(kf: dict) -> str:
    pred = kf["peak_abs_ri_predicted"]
    pred = f" (predicted {pred:.3f})" if pred is not None and math.isfinite(pred) else ""
    return (f"peak |RI| {kf['peak_abs_ri_true']:.3f}{pred}, peak roll "
            f"{kf['peak_abs_roll_deg']:.1f} deg, two-inch lift {'yes' if kf['two_inch_lift'] else 'no'}, rolled over "
            f"{'yes' if kf['rolled_over'] else 'no'}, roll estimate RMS {kf['roll_est_rms_deg']:.2f} deg "
            f"(max {kf['roll_est_max_err_deg']:.2f}), sideslip {kf['peak_abs_sideslip_deg']:.1f} deg, "
            f"MPC step median {kf['mpc_step_us_median']:.0f} us")


def _slip(args) -> dict:
    """simulate()'s slip_control for --no-slip-control (the bare plant); the default: the car's."""
    return {} if args.slip_control else {"slip_control": None}


def cmd_fishhook(args) -> int:
    params = _params(args)
    out = _out_dir(args.out, "out/fishhook")
    swa = _swa(args, params)
    d = 1 if args.direction == "left" else -1
    run = ex.fishhook(args.speed_mph, 6.5 * swa, d, args.controller, args.h_cg or ex.SIM_HCG, args.seed,
                      sensors=_sensors(args), params=params, **_slip(args))
    stem = f"fishhook_{args.speed_mph:g}mph_{args.direction}_{'on' if args.controller else 'off'}"
    kf = _write_run(run, out, stem)
    kf["swa_fishhook_deg"] = 6.5 * swa / DEG
    return _done(args, kf, [f"fishhook {args.speed_mph:g} mph {args.direction}, controller {'on' if args.controller else 'off'}: "
                     + _run_line(kf), f"wrote {out / stem}.csv/.png"], out)


def cmd_nhtsa(args) -> int:
    params = _params(args)
    out = _out_dir(args.out, "out/nhtsa")
    swa = _swa(args, params)
    speeds = (35.0, 40.0, 45.0, 47.5, 50.0)
    runs = []
    log = out / "runs.jsonl"
    log.write_text("")
    bar = _progress("nhtsa", 2 * len(speeds), False)
    try:
        for mph in speeds:
            for direction, d in (("left", 1), ("right", -1)):
                run = ex.fishhook(mph, 6.5 * swa, d, args.controller, args.h_cg or ex.SIM_HCG, args.seed,
                                  sensors=_sensors(args), params=params, **_slip(args))
                stem = f"fishhook_{mph:g}mph_{direction}_{'on' if args.controller else 'off'}"
                kf = _clean(_write_run(run, out, stem))
                kf.update(speed_mph=mph, direction=direction, controller=args.controller)
                runs.append(kf)
                with open(log, "a") as fh:
                    fh.write(json.dumps(kf) + "\n")
                if bar is not None:
                    bar.update(1)
    except KeyboardInterrupt:
        print(f"rollmpc: interrupted; {len(runs)} finished runs kept in {out}", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    res = {"swa_fishhook_deg": 6.5 * swa / DEG, "runs": runs}
    (out / "nhtsa.json").write_text(json.dumps(res, indent=1))
    lines = [f"fishhook amplitude {6.5 * swa / DEG:.1f} deg, controller {'on' if args.controller else 'off'}"]
    for r in runs:
        lines.append(f"  {r['speed_mph']:4g} mph {r['direction']:>5}: two-inch lift {'YES' if r['two_inch_lift'] else 'no '}"
                     f"  rolled over {'YES' if r['rolled_over'] else 'no '}  peak |RI| {r['peak_abs_ri_true']:.3f}"
                     f"  peak roll {r['peak_abs_roll_deg']:5.1f} deg")
    return _done(args, res, lines + [f"wrote {out}"], out)


def cmd_dlc(args) -> int:
    params = _params(args)
    out = _out_dir(args.out, "out/dlc")
    run = ex.double_lane_change(args.speed_kmh, args.controller, args.h_cg or ex.EXP_HCG, args.seed,
                                       sensors=_sensors(args), params=params, **_slip(args))
    stem = f"dlc_{args.speed_kmh:g}kmh_{'on' if args.controller else 'off'}"
    kf = _write_run(run, out, stem)
    return _done(args, kf, [f"double lane change {args.speed_kmh:g} km/h, controller {'on' if args.controller else 'off'}: "
                     + _run_line(kf) + f", cone hits {run.cone_hits}", f"wrote {out / stem}.csv/.png"], out)


def cmd_flick(args) -> int:
    params = _params(args)
    out = _out_dir(args.out, "out/flick")
    run = ex.flick(args.speed_kmh, args.controller, args.h_cg or ex.EXP_HCG, args.seed, sensors=_sensors(args),
                   params=params, **_slip(args))
    stem = f"flick_{args.speed_kmh:g}kmh_{'on' if args.controller else 'off'}"
    kf = _write_run(run, out, stem)
    return _done(args, kf, [f"flick {args.speed_kmh:g} km/h, controller {'on' if args.controller else 'off'}: " + _run_line(kf),
                     f"wrote {out / stem}.csv/.png"], out)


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
    out = _out_dir(args.out, "out/validate")
    models = args.models.split(",") if args.models else ["derived"]
    for m_ in models:
        if m_ not in ("derived", "fitted"):
            raise UserError(f"--models: unknown controller model {m_!r}; known: derived, fitted")
    fitting = {p_: True for p_ in plants} if "fitted" in models else None
    n = len(va.cells(plants, mans, speeds, {p_: 0.0 for p_ in plants}, None, layouts, sensors=tuple(sensor_axis),
                     fitted=fitting))
    bar = _progress("validate", n, False)
    try:
        res = va.run(plants, mans, speeds, workers=args.workers,
                     progress=(lambda: bar.update(1)) if bar is not None else None, custom=custom, layouts=layouts,
                     sensors=tuple(sensor_axis), models=tuple(models), dask_scheduler=args.dask_scheduler,
                     **_slip(args))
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
        (out / "validation.json").write_text(json.dumps({"cells": e.rows, "interrupted": True}, indent=1, default=float))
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
               + ("" if args.slip_control else " --no-slip-control"))
    (out / "validation.md").write_text(va.markdown(res, command))
    from rollmpc.report import plot_matrix
    plot_matrix(res, out, va.RI_MAX)
    (out / "validation.json").write_text(json.dumps(res, indent=1, default=float))
    lines = [f"validation matrix: {len(res['cells'])} cells, {'pass' if res['pass'] else 'FAIL'}"]
    lines += [f"  failed: {f}" for f in res["failed"]]
    return _done(args, res, lines + [f"wrote {out / 'validation.md'}"], out)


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
    _SETUPS[out.stem] = run.setup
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
    base, imu = VehicleParams.paper_equinox(), None
    if args.base:
        try:
            tables = files.load_all(vehicles.resolve(args.base))
        except (ValueError, TypeError) as e:
            raise UserError(f"--base {args.base}: {e}") from None
        if "vehicle" not in tables:
            raise UserError(f"--base {args.base}: no [vehicle] table (the base the fit starts from)")
        base = tables["vehicle"]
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
    files.write(out, vehicle=res.vehicle)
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
    lines.append(f"wrote {out}")
    _emit(args, doc, lines)
    return 0


def cmd_fmu(args) -> int:
    from rollmpc import fmu
    tables = _params(args, simulates=False)
    if "plant" in tables and "vehicle" not in tables:
        tables["vehicle"] = tables["plant"].prediction_params()
    out = Path(args.out)
    try:
        guid, description, resource = fmu.model_files(tables.get("vehicle"), tables.get("mpc"), tables.get("estimator"))
        fmu.write_fmu(out, description, resource)
    except (ValueError, RuntimeError) as e:
        raise UserError(str(e)) from None
    if args.json:
        print(json.dumps({"fmu": str(out), "guid": guid, "fmi_version": "2.0", "platform": fmu.PLATFORM,
                          "bytes": out.stat().st_size}))
    else:
        print(f"wrote {out} (FMI 2.0 co-simulation, {fmu.PLATFORM}, guid {guid})")
    return 0


def cmd_demo(args) -> int:
    from rollmpc.report import write_report
    params = _params(args)
    out = _out_dir(args.out, "out/demo")
    t0 = time.perf_counter()
    bar = _progress("demo", 10, False)
    step = (lambda: bar.update(1)) if bar is not None else (lambda: None)
    sres = ex.sism(seed=args.seed, params=params)
    step()
    pairs = {}
    sens = _sensors(args)
    fh = [ex.fishhook(50.0, 6.5 * sres.swa, 1, c, seed=args.seed, sensors=sens, params=params, **_slip(args))
          for c in (False, True)]
    step(); step()
    dl = [ex.double_lane_change(controller=c, seed=args.seed, sensors=sens, params=params, **_slip(args))
          for c in (False, True)]
    step(); step()
    fl = [ex.flick(controller=c, seed=args.seed, sensors=sens, params=params, **_slip(args)) for c in (False, True)]
    step(); step()
    # beside what cars ship: the production-style roll stability control on the same runs
    from rollmpc.loop.rsc import RscParams
    rsc = [ex.fishhook(50.0, 6.5 * sres.swa, 1, True, seed=args.seed, sensors=sens, params=params, rsc=RscParams(),
                       **_slip(args)),
           ex.double_lane_change(controller=True, seed=args.seed, sensors=sens, params=params, rsc=RscParams(), **_slip(args)),
           ex.flick(controller=True, seed=args.seed, sensors=sens, params=params, rsc=RscParams(), **_slip(args))]
    step(); step(); step()
    baselines = {}
    for (name, runs, hcg), base in zip((("fishhook 50 mph", fh, ex.SIM_HCG), ("double lane change 55 km/h", dl, ex.EXP_HCG),
                                        ("flick 45 km/h", fl, ex.EXP_HCG)), rsc):
        if "plant" in params:
            hcg = getattr(params["plant"], "h_cg", None) or params["plant"].prediction_params().h_cg
        key = f"{name} (C.G. {hcg:.3f} m, RI_max {runs[1].ri_max:.2f})"
        pairs[key], baselines[key] = runs, base
    if bar is not None:
        bar.close()
    path = write_report(out, sres, pairs, time.perf_counter() - t0, baselines)
    figures = {name: {("on" if r.controller else "off"): _clean(r.key_figures()) for r in runs}
               for name, runs in pairs.items()}
    for name, r in baselines.items():
        figures[name]["rsc"] = _clean(r.key_figures())
    figures["sism"] = _clean(sres.key_figures())
    (out / "demo.json").write_text(json.dumps(figures, indent=1))
    for name, runs in pairs.items():
        for r in runs:
            _SETUPS[f"{name}, controller {'on' if r.controller else 'off'}"] = r.setup
        _SETUPS[f"{name}, rsc"] = baselines[name].setup
    lines = [f"SWA_0.3g {sres.swa / DEG:.2f} deg (paper 26.6), fishhook amplitude {6.5 * sres.swa / DEG:.1f} deg"]
    for name, (off, on) in pairs.items():
        a, b = off.key_figures(), on.key_figures()
        lines.append(f"{name}: peak |RI| off {a['peak_abs_ri_true']:.3f} / on {b['peak_abs_ri_true']:.3f} "
                     f"(rsc {baselines[name].key_figures()['peak_abs_ri_true']:.3f}); "
                     f"rolled over off {'yes' if a['rolled_over'] else 'no'} / on {'yes' if b['rolled_over'] else 'no'}; "
                     f"peak roll off {a['peak_abs_roll_deg']:.1f} / on {b['peak_abs_roll_deg']:.1f} deg")
    lines.append(f"report: {path}")
    if args.json:
        print(json.dumps(figures))
    else:
        print("\n".join(lines))
    _write_provenance(out, args)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rollmpc", description="Predictive roll-over prevention (Jalali et al. 2018): "
                                             "the paper's simulations and experiments")
    from rollmpc import __version__
    p.add_argument("--version", action="version", version=f"rollmpc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def common(sp, hcg_help, sensor_axis=False):
        sp.add_argument("--out", help="output folder, created if its parent exists (default: out/<command>, created as needed)")
        sp.add_argument("--json", action="store_true", help="print the key figures as one JSON object")
        sp.add_argument("--seed", type=_seed, default=0, help="sensor-noise seed, 0 to 2^32-1")
        sp.add_argument("--h-cg", type=_h_cg, default=None, help=hcg_help)
        if sensor_axis:
            sp.add_argument("--sensors", default=None, metavar="PRESET[,PRESET...]",
                            help="the sensors axis: comma-separated presets (perfect, rt, consumer); the first "
                                 "for every controller, the others for the default (default: rt)")
        else:
            sp.add_argument("--sensors", choices=("perfect", "rt", "consumer"), default=None,
                            help="sensor preset (SensorParams): perfect (the paper's comparisons), rt (RT3000-class "
                                 "GPS/INS, the default), consumer (ESC-grade IMU in the console, low-cost GNSS); "
                                 "wins over a [sensors] table of --vehicle")
        sp.add_argument("--vehicle", default=None, metavar="FILE.toml",
                        help="parameter file (or a library name: " + ", ".join(_library()) + "): [plant] the "
                             "simulated car, [vehicle] the controller's model, [mpc], [estimator], [sensors] "
                             "replace the command's defaults")

    def slip_flag(sp):
        sp.add_argument("--slip-control", action=argparse.BooleanOptionalAction, default=True,
                        help="the car's wheel-slip control (ABS / traction control) in the actuator path "
                             "(rollmpc.loop.actuators.SlipControl; default on; --no-slip-control: the bare plant)")

    d = sub.add_parser("demo", help="fishhook 50 mph, double lane change and flick, controller off and on; a report")
    common(d, "unused (the demo uses the paper's C.G. heights)")
    slip_flag(d)
    d.set_defaults(func=cmd_demo)
    s = sub.add_parser("sism", help="slowly increasing steer at 50 mph: SWA at 0.3 g")
    common(s, f"sprung-mass C.G. height [m] (default {ex.SIM_HCG})")
    s.set_defaults(func=cmd_sism)
    for name, func, helptext in (("fishhook", cmd_fishhook, "one NHTSA fishhook"),
                                 ("nhtsa", cmd_nhtsa, "the NHTSA sweep: 35-50 mph, both directions")):
        f = sub.add_parser(name, help=helptext)
        common(f, f"sprung-mass C.G. height [m] (default {ex.SIM_HCG})")
        if name == "fishhook":
            f.add_argument("--speed-mph", type=_speed_mph, default=50.0, help="entry speed [mph]")
            f.add_argument("--direction", choices=("left", "right"), default="left", help="first steer direction")
        f.add_argument("--controller", action=argparse.BooleanOptionalAction, default=True, help="MPC on/off")
        slip_flag(f)
        f.add_argument("--swa-deg", type=_swa_deg, default=None,
                       help="fishhook amplitude [deg], 1 to 720 (default 6.5 x SISM)")
        f.set_defaults(func=func)
    mcp = sub.add_parser("montecarlo", help="the 50 mph fishhook over an uncertain plant, controller off and on")
    common(mcp, f"unused (drawn per run around {ex.SIM_HCG} m)")
    mcp.add_argument("--runs", type=_runs, default=100, help="number of plant draws, 1 to 100000")
    mcp.add_argument("--workers", type=_workers, default=MAX_WORKERS, help="local worker processes, 1 to the CPU count")
    mcp.add_argument("--dask-scheduler", default=None, help="run on this Dask scheduler (pip install 'rollmpc[dask]')")
    mcp.set_defaults(func=cmd_montecarlo)
    va = sub.add_parser("validate", help="plants x maneuvers x controller {off, linear, brush, rsc, default}: docs/validation.md and its pictures")
    common(va, "unused (each plant has its own)", sensor_axis=True)
    va.add_argument("--quick", action="store_true", help="the CI subset (two plants, the fishhook)")
    va.add_argument("--plants", default=None, help="comma-separated plant names (default: all)")
    va.add_argument("--maneuvers", default=None, help="comma-separated: fishhook, j_turn, sine_with_dwell (default: all)")
    va.add_argument("--workers", type=_workers, default=MAX_WORKERS, help="local worker processes, 1 to the CPU count")
    va.add_argument("--layouts", default=None, help="comma-separated actuator layouts for the default controller: "
                                                     "in_wheel_awd, in_wheel_awd_brakes (the default controller's own), brakes, rear_tv, "
                                                     "front_motor, rear_motor")
    va.add_argument("--models", default=None, metavar="MODEL[,MODEL...]",
                    help="controller models: derived (published numbers; the nominal for our variants), fitted (each "
                         "plant's own test logs through identify, for the default controller); default: derived")
    va.add_argument("--dask-scheduler", default=None,
                    help="run the cells on this Dask scheduler (pip install 'rollmpc[dask]'; refused after 10 s without an answer)")
    slip_flag(va)
    va.set_defaults(func=cmd_validate)
    tl = sub.add_parser("testlog", help="record an identification test (sism, sweep, step) on the plant with "
                                        "realistic sensors, controller off, as a CSV log")
    tl.add_argument("kind", choices=("sism", "sweep", "step"))
    tl.add_argument("--out", required=True, metavar="LOG.csv", help="the log file (its folder must exist)")
    tl.add_argument("--json", action="store_true", help="print the log's summary as one JSON object")
    tl.add_argument("--seed", type=_seed, default=0, help="sensor-noise seed, 0 to 2^32-1")
    tl.add_argument("--sensors", choices=("perfect", "rt", "consumer"), default=None,
                    help="sensor preset (default rt, or the [sensors] table of --vehicle)")
    tl.add_argument("--vehicle", default=None, metavar="FILE.toml", help="[plant]: the car to record (default the paper's Equinox)")
    tl.add_argument("--speed-mph", type=_speed_mph, default=50.0, help="speed, held [mph]")
    tl.add_argument("--direction", choices=("left", "right"), default="left")
    tl.add_argument("--amplitude-deg", type=_amplitude, default=None,
                    help="handwheel amplitude of sweep/step [deg], 1 to 270 (default: from the car's own SISM, "
                         "the angle of --a-y-target-g)")
    tl.add_argument("--a-y-target-g", type=_bounded(float, 0.05, 0.4, "a_y_target_g", " g"), default=0.25,
                    help="the sweep's and step's steady lateral acceleration [g] when no amplitude is given "
                         "(default 0.25: in the tyres' linear range, below identify's 0.4 g window)")
    tl.set_defaults(func=cmd_testlog, h_cg=None)
    idp = sub.add_parser("identify", help="fit the prediction model's unknowns (cornering and roll stiffness, roll "
                                          "damping, h_R, I_xx, l_s) to test logs")
    idp.add_argument("logs", nargs="+", metavar="LOG.csv")
    idp.add_argument("--base", default=None, metavar="BASE.toml",
                     help="[vehicle]: start and everything not fitted (default the paper's Equinox); its [sensors] "
                          "table gives the accelerometer's mounting where the logs' run.json does not")
    idp.add_argument("--out", required=True, metavar="FITTED.toml", help="the fitted vehicle, a [vehicle] table")
    idp.add_argument("--json", action="store_true", help="print the fitted fields, ci95 and held as JSON")
    idp.add_argument("--report", default=None, metavar="DIR", help="measured against fitted per signal, and the table")
    idp.add_argument("--imu-height", type=_imu_height, default=None,
                     help="accelerometer height above the roll axis [m] (default: the logs' run.json, else "
                          "--base's [sensors], else 0 with a warning)")
    idp.add_argument("--imu-x", type=_imu_x, default=None,
                     help="accelerometer distance ahead of the C.G. [m]")
    idp.add_argument("--with-roll", action="store_true", help="also fit the logs' roll_rad (a measured roll angle)")
    idp.set_defaults(func=cmd_identify)
    fm = sub.add_parser("fmu", help="the estimator and MPC as an FMI 2.0 co-simulation FMU (docs/integration.md)")
    fm.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write")
    fm.add_argument("--vehicle", default=None, metavar="FILE.toml",
                    help="parameter file (or a library name): [vehicle] (else derived from [plant]), [mpc], "
                         "[estimator] become the FMU's parameter start values (default: the paper's presets)")
    fm.add_argument("--json", action="store_true", help="print the path, GUID and size as JSON")
    fm.set_defaults(func=cmd_fmu, sensors=None, h_cg=None)
    for name, func, speed in (("dlc", cmd_dlc, 55.0), ("flick", cmd_flick, 45.0)):
        f = sub.add_parser(name, help=f"the paper's {'double lane change' if name == 'dlc' else 'flick'} experiment")
        common(f, f"sprung-mass C.G. height [m] (default {ex.EXP_HCG})")
        f.add_argument("--speed-kmh", type=_speed_kmh, default=speed, help="entry speed [km/h]")
        f.add_argument("--controller", action=argparse.BooleanOptionalAction, default=True, help="MPC on/off")
        slip_flag(f)
        f.set_defaults(func=func)
    return p


def main(argv: list[str] | None = None) -> int:
    global _ARGV
    _ARGV = list(argv) if argv is not None else sys.argv[1:]
    _SETUPS.clear()
    parser = build_parser()
    args = parser.parse_args(argv)
    # argparse drops a lone "--" value (--speed-kmh=--) without calling the type: check again
    for name, check in (("speed_mph", _speed_mph), ("speed_kmh", _speed_kmh), ("h_cg", _h_cg), ("seed", _seed),
                        ("swa_deg", _swa_deg), ("runs", _runs), ("workers", _workers), ("amplitude_deg", _amplitude),
                        ("imu_height", _imu_height), ("imu_x", _imu_x)):
        value = getattr(args, name, None)
        # a lone "--" reaches here unparsed (a str or an empty list)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            try:
                setattr(args, name, check(str(value)))
            except (argparse.ArgumentTypeError, ValueError):
                print(f"rollmpc: error: argument --{name.replace('_', '-')}: invalid value {value!r}", file=sys.stderr)
                return 2
    try:
        return args.func(args)
    except UserError as e:
        print(f"rollmpc: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rollmpc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
