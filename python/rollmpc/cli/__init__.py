"""Command line (docs/theory.md §10): ``rollmpc demo|sism|fishhook|nhtsa|dlc|flick`` (also
``python -m rollmpc``). Each writes PNG figures and CSV time series under ``--out``; ``--json``
prints the key figures as one JSON object on the last line. Units at this edge: mph, km/h, deg.
"""
from __future__ import annotations

import argparse
import sys

from rollmpc.studies import experiments as ex

from rollmpc.cli.common import MAX_WORKERS, Provenance, UserError, _Parser, _amplitude, _bounded, _h_cg, _imu_height, _imu_x, _library, _runs, _seed, _speed_kmh, _speed_mph, _swa_deg, _workers
from rollmpc.cli.fmu import cmd_fmu
from rollmpc.cli.logs import cmd_identify, cmd_testlog
from rollmpc.cli.runs import cmd_demo, cmd_dlc, cmd_fishhook, cmd_flick, cmd_nhtsa, cmd_sism
from rollmpc.cli.studies import cmd_montecarlo, cmd_validate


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
        sp.add_argument("--slip", action="append", default=[], metavar="FIELD=VALUE",
                        help="a field of the wheel-slip control, repeatable: kappa_max, release_s, reapply_s, "
                             "roll_kappa_max (the slip a front wheel braked for roll may reach)")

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
                         "plant's own test logs through identify, for the default controller), curve (the fitted "
                         "model on the tyre curve its SISM log shows: the brush tyre, with the disturbance estimate and "
                         "each axle's RI bound, as identify --curve writes it); default: derived")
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
                                          "damping, h_R, I_xx, l_s) to test logs, and each axle's tyre curve "
                                          "where a log (a SISM) leaves the linear range")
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
    idp.add_argument("--curve", action="store_true",
                     help="write the controller on the car's tyre curve (a SISM log beyond the linear range): "
                          "[vehicle] with the curve's cornering stiffnesses and [mpc] (--base's, else the default) "
                          "with the brush tyre on it, the disturbance estimate and each axle's RI bound with the "
                          "measured a_x (docs/theory.md §11)")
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
    parser = build_parser()
    args = parser.parse_args(argv)
    args.provenance = Provenance(list(argv) if argv is not None else sys.argv[1:])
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
