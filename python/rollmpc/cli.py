"""Command line: ``rollmpc demo`` (also ``python -m rollmpc demo``)."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from . import scripted


def _demo(args: argparse.Namespace) -> int:
    print("rollmpc demo: 50 mph fishhook steering on the linear prediction model (scripted loop;")
    print("the nonlinear plant that can really roll over is not built yet).")
    rows = []
    for ctrl in (False, True):
        res = scripted.run(controller=ctrl, speed_mph=args.speed_mph)
        rows.append((ctrl, res))
    print(f"{'controller':>10} {'peak |RI| eq.16':>16} {'peak |roll| deg':>16} {'step us median':>15} {'step us max':>12}")
    for ctrl, res in rows:
        med = f"{np.median(res.step_time_s) * 1e6:.0f}" if ctrl else "-"
        mx = f"{np.max(res.step_time_s) * 1e6:.0f}" if ctrl else "-"
        print(f"{'on' if ctrl else 'off':>10} {np.max(np.abs(res.ri_model)):16.3f} "
              f"{np.max(np.abs(res.roll_rad)) * 180 / np.pi:16.2f} {med:>15} {mx:>12}")
    on = rows[1][1]
    solved = sum(s == "solved" for s in on.status)
    print(f"MPC status: {solved}/{len(on.status)} steps solved; RI_max = 0.80")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rollmpc", description="Predictive roll-over prevention (Jalali et al. 2018)")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run the controller off and on and print the key figures")
    d.add_argument("--speed-mph", type=float, default=50.0, help="entry speed [mph]")
    d.set_defaults(func=_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.func is _demo and not (0.0 < args.speed_mph <= 124.0):
        parser.exit(2, f"rollmpc: error: --speed-mph must be in (0, 124], got {args.speed_mph}\n")
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
