"""What the commands share: argument types with their ranges, the output folder, the run's files and
the provenance of a folder (``run.json``: the command, the options, each run's setup, passed in
``args.provenance``), the parameter tables of ``--vehicle``."""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rollmpc.studies import experiments as ex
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


def _write_run(args, run, out: Path, stem: str, other=None) -> dict:
    """The run's CSV, figure and key figures (``<stem>.json``); its setup is kept for run.json."""
    run.to_csv(out / f"{stem}.csv")
    run.plot(out / f"{stem}.png", other=other)
    kf = run.key_figures()
    (out / f"{stem}.json").write_text(json.dumps(_clean(kf), indent=1))
    args.provenance.setups[stem] = run.setup
    return kf


@dataclass
class Provenance:
    """What run.json records of a command: the arguments as typed and the setup of each run
    written (by ``_write_run`` or a command); ``main`` puts one in ``args.provenance``."""

    argv: list
    setups: dict = field(default_factory=dict)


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
    opts = {k: v for k, v in vars(args).items() if k not in ("func", "provenance")}
    vehicle_file = None
    if getattr(args, "vehicle", None):
        from rollmpc.vehicles import resolve
        path = resolve(args.vehicle)
        vehicle_file = {"path": str(path), "text": path.read_text()}
    # the command as typed (``rollmpc ...`` and ``python -m rollmpc ...`` are the same program)
    doc = {"rollmpc": version, "command": ["rollmpc", *args.provenance.argv], "options": opts, "vehicle_file": vehicle_file,
           "platform": {"python": platform.python_version(), "numpy": np.__version__,
                        "system": platform.platform(), "machine": platform.machine()},
           "runs": dict(args.provenance.setups), **(extra or {})}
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


def _run_line(kf: dict) -> str:
    pred = kf["peak_abs_ri_predicted"]
    pred = f" (predicted {pred:.3f})" if pred is not None and math.isfinite(pred) else ""
    return (f"peak |RI| {kf['peak_abs_ri_true']:.3f}{pred}, peak roll "
            f"{kf['peak_abs_roll_deg']:.1f} deg, two-inch lift {'yes' if kf['two_inch_lift'] else 'no'}, rolled over "
            f"{'yes' if kf['rolled_over'] else 'no'}, roll estimate RMS {kf['roll_est_rms_deg']:.2f} deg "
            f"(max {kf['roll_est_max_err_deg']:.2f}), sideslip {kf['peak_abs_sideslip_deg']:.1f} deg, "
            f"MPC step median {kf['mpc_step_us_median']:.0f} us")


def _slip(args) -> dict:
    """simulate()'s slip_control: None for --no-slip-control (the bare plant), the --slip fields
    changed from the default, or nothing (the car's)."""
    items = getattr(args, "slip", None) or []
    if not args.slip_control:
        if items:
            raise UserError("--slip: the slip control is off (--no-slip-control); give one or the other")
        return {"slip_control": None}
    if not items:
        return {}
    import dataclasses

    from rollmpc.loop.actuators import SlipControl
    known = [f.name for f in dataclasses.fields(SlipControl)]
    changes = {}
    for item in items:
        name, eq, text = item.partition("=")
        if not eq:
            raise UserError(f"--slip: expected FIELD=VALUE, got {item!r}")
        if name not in known:
            raise UserError(f"--slip: unknown field {name!r}; known: {', '.join(known)}")
        try:
            changes[name] = float(text)
        except ValueError:
            raise UserError(f"--slip: {name} must be a number, got {text!r}") from None
    try:
        return {"slip_control": SlipControl(**changes)}
    except ValueError as e:
        raise UserError(f"--slip: {e}") from None


__all__ = ['Provenance', 'MAX_KMH', 'MAX_WORKERS', 'UserError']
