"""Open-loop brake patterns on one cell: can braking alone hold it?

    python tools/brake_patterns.py commonroad_paper_equinox fishhook 50 [--patterns outer_front,...]
        [--a-y-on M/S2] [--hold]

Each pattern brakes its wheels at the baseline's largest request (`RscParams.brake_max`, 3 kN·m)
from the moment the accelerometer's |a_y| passes A_Y_ON and the car rolls toward the turn, with
the driver's drive torque cut, through the car's own actuator path: the `"brakes"` layout, the ESC
brake dynamics and the slip control (the braked wheels with the roll intervention's slip target).
The patterns are the `rsc` baseline (`rollmpc.loop.rsc`) with its thresholds at zero and an
unlimited build rate, its `rear_share` and `inner_share` choosing the wheels: `outer_front`,
`outer_both` (the outer rear as much), `all` four wheels, both `fronts`. Prints per pattern the first lift [s], whether a
wheel rose two inches, the peak true RI, the time a wheel was up and the exit speed. `--a-y-on`:
the lateral acceleration [m/s²] from which the patterns brake (A_Y_ON); `--hold`: once applied the
brakes stay at their request to the end of the run (never released as the roll turns), the
strongest braking the pattern can give from that moment.
docs/theory.md §11 ("Actuator layouts and the brakes") quotes it; test
`tests/test_actuators.py::test_no_brake_pattern_holds_the_paper_cars_fishhook`.
"""
from __future__ import annotations

import argparse

import numpy as np

from rollmpc.loop.rsc import RscParams
from rollmpc.studies import validation as va
from rollmpc.studies.maneuvers import MPH

A_Y_ON = 2.0   # [m/s²] where every pattern starts braking
#: pattern → (RscParams.rear_share, RscParams.inner_share)
PATTERNS = {"outer_front": (0.0, 0.0), "outer_both": (1.0, 0.0), "all": (1.0, 1.0), "fronts": (0.0, 1.0)}


def pattern_params(name: str, a_y_on: float = A_Y_ON, hold: bool = False) -> RscParams:
    """The baseline as an open-loop pattern: full request wherever it is engaged; ``hold``: the
    request is its precharge over the whole roll range and is never released (a release rate of
    1e-9 N·m/s)."""
    rear, inner = PATTERNS[name]
    full = RscParams().brake_max
    return RscParams(roll_on=0.0, lead=0.0, a_y_on=a_y_on, kp=1e12, precharge=full if hold else 0.0,
                     precharge_margin=100.0 if hold else 0.0, build_rate=1e12,
                     release_rate=1e-9 if hold else 1e12, rear_share=rear, inner_share=inner)


def run_pattern(plant: str, maneuver: str, speed_mph: float, name: str, a_y_on: float = A_Y_ON,
                hold: bool = False) -> dict:
    """One cell run with the brake pattern ``name`` (a key of PATTERNS) as its controller."""
    if name not in PATTERNS:
        raise ValueError(f"unknown brake pattern {name!r}; known: {', '.join(PATTERNS)}")
    cell = va.Cell(plant, maneuver, speed_mph, "rsc", va.swa_03g(plant))
    r = va.simulate_cell(cell, rsc=pattern_params(name, a_y_on, hold))
    return {"pattern": name, "first_lift_s": va.first_lift_s(r), "two_inch_lift": bool(r.two_inch_lift),
            "peak_ri": float(np.nanmax(np.abs(r.ri_true))), "lifted_s": va.lifted_s(r),
            "exit_mph": float(r.u[-1] / MPH)}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plant", choices=va.all_plant_names())
    ap.add_argument("maneuver", choices=list(va.MANEUVERS))
    ap.add_argument("speed_mph", type=float)
    ap.add_argument("--patterns", default=",".join(PATTERNS))
    ap.add_argument("--a-y-on", type=float, default=A_Y_ON, metavar="M/S2")
    ap.add_argument("--hold", action="store_true")
    args = ap.parse_args(argv)
    if not args.a_y_on >= 0.0:
        ap.error(f"--a-y-on must be >= 0 m/s², got {args.a_y_on!r}")
    print(f"{args.plant} {args.maneuver} {args.speed_mph:g} mph, brakes at {RscParams().brake_max:g} N·m "
          f"from |a_y| > {args.a_y_on:g} m/s²{', held to the end' if args.hold else ''}:")
    print("| pattern | first lift s | two-inch lift | peak true RI | wheel up s | exit mph |")
    print("|---|---|---|---|---|---|")
    for name in args.patterns.split(","):
        o = run_pattern(args.plant, args.maneuver, args.speed_mph, name, args.a_y_on, args.hold)
        lift = "—" if o["first_lift_s"] is None else f"{o['first_lift_s']:.2f}"
        print(f"| {name} | {lift} | {'yes' if o['two_inch_lift'] else 'no'} | {o['peak_ri']:.3f} | "
              f"{o['lifted_s']:.2f} | {o['exit_mph']:.1f} |")


if __name__ == "__main__":
    main()
