"""Open-loop brake patterns on one cell: can braking alone hold it?

    python tools/brake_patterns.py commonroad_paper_equinox fishhook 50 [--patterns outer_front,...]

Each pattern brakes its wheels at the baseline's largest request (`RscParams.brake_max`, 3 kN·m)
from the moment the accelerometer's |a_y| passes A_Y_ON and the car rolls toward the turn, with
the driver's drive torque cut, through the car's own actuator path: the `"brakes"` layout, the ESC
brake dynamics and the slip control (the braked wheels with the roll intervention's slip target).
The patterns are the `rsc` baseline (`rollmpc.loop.rsc`) with its thresholds at zero and an
unlimited build rate, its `rear_share` and `inner_share` choosing the wheels: `outer_front`,
`outer_both` (the outer rear as much), `all` four wheels, both `fronts`. Prints per pattern the first lift [s], whether a
wheel rose two inches, the peak true RI, the time a wheel was up and the exit speed.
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


def pattern_params(name: str) -> RscParams:
    """The baseline as an open-loop pattern: full request wherever it is engaged."""
    rear, inner = PATTERNS[name]
    return RscParams(roll_on=0.0, lead=0.0, a_y_on=A_Y_ON, kp=1e12, precharge=0.0, precharge_margin=0.0,
                     build_rate=1e12, release_rate=1e12, rear_share=rear, inner_share=inner)


def run_pattern(plant: str, maneuver: str, speed_mph: float, name: str) -> dict:
    """One cell run with the brake pattern ``name`` (a key of PATTERNS) as its controller."""
    if name not in PATTERNS:
        raise ValueError(f"unknown brake pattern {name!r}; known: {', '.join(PATTERNS)}")
    cell = va.Cell(plant, maneuver, speed_mph, "rsc", va.swa_03g(plant))
    r = va.simulate_cell(cell, rsc=pattern_params(name))
    return {"pattern": name, "first_lift_s": va.first_lift_s(r), "two_inch_lift": bool(r.two_inch_lift),
            "peak_ri": float(np.nanmax(np.abs(r.ri_true))), "lifted_s": va.lifted_s(r),
            "exit_mph": float(r.u[-1] / MPH)}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plant", choices=va.all_plant_names())
    ap.add_argument("maneuver", choices=list(va.MANEUVERS))
    ap.add_argument("speed_mph", type=float)
    ap.add_argument("--patterns", default=",".join(PATTERNS))
    args = ap.parse_args(argv)
    print(f"{args.plant} {args.maneuver} {args.speed_mph:g} mph, brakes at {RscParams().brake_max:g} N·m "
          f"from |a_y| > {A_Y_ON:g} m/s²:")
    print("| pattern | first lift s | two-inch lift | peak true RI | wheel up s | exit mph |")
    print("|---|---|---|---|---|---|")
    for name in args.patterns.split(","):
        o = run_pattern(args.plant, args.maneuver, args.speed_mph, name)
        lift = "—" if o["first_lift_s"] is None else f"{o['first_lift_s']:.2f}"
        print(f"| {name} | {lift} | {'yes' if o['two_inch_lift'] else 'no'} | {o['peak_ri']:.3f} | "
              f"{o['lifted_s']:.2f} | {o['exit_mph']:.1f} |")


if __name__ == "__main__":
    main()
