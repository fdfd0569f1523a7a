"""What the yaw-rate loss compares: the uncontrolled car's peak yaw rate against the rate its path
turns at that moment, and the controlled car's — the figures of docs/theory.md §11, "What the
yaw-rate loss measures".

    python tools/yaw_reference.py PLANT MANEUVER MPH [--set FIELD=VALUE ...]

One cell (`rollmpc validate`'s plant, maneuver and speed, `rt` sensors, the derived model, slip
control) run uncontrolled and with the default controller (``--set`` replaces fields of its
MpcTuning, as in tools/matrix_variant.py). Per run: the peak |yaw rate| [rad/s], when, the speed
there and the path's turn rate |a_y|/u [rad/s] there (a car that yaws faster than its path turns
is swinging its body, not turning its path), the path's peak turn rate over the run and up to
the uncontrolled car's first lift (> 1 mm), the peak true RI and the exit speed.
"""
from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from rollmpc.params import MpcTuning
from rollmpc.studies import validation as va

# the --set parser of the matrix variants (this folder): the same FIELD=VALUE parsing and checks
from matrix_variant import _pairs  # noqa: E402


def figures(r, t_lift: float | None) -> dict:
    """One run's yaw and path figures (the module docstring); ``t_lift`` the uncontrolled car's
    first lift [s] or None."""
    turn = np.abs(r.a_y) / np.maximum(np.abs(r.u), 1.0)
    i = int(np.nanargmax(np.abs(r.yaw_rate)))
    upto = r.t <= t_lift if t_lift is not None else np.ones(len(r.t), bool)
    return {"peak_yaw_rate": float(abs(r.yaw_rate[i])), "at_s": float(r.t[i]), "u_there": float(r.u[i]),
            "path_turn_there": float(turn[i]), "path_turn_peak": float(np.nanmax(turn)),
            "path_turn_peak_to_lift": float(np.nanmax(turn[upto])) if upto.any() else float("nan"),
            "peak_ri": float(np.nanmax(np.abs(r.ri_true))), "exit_mps": float(r.u[-1])}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plant", choices=va.all_plant_names())
    ap.add_argument("maneuver", choices=va.MANEUVERS)
    ap.add_argument("mph", type=float)
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    args = ap.parse_args(argv)
    tune = MpcTuning.paper_simulation().replace(
        **_pairs(args.set, "--set", {f.name for f in dataclasses.fields(MpcTuning)}))
    swa = va.swa_03g(args.plant)
    off = va.simulate_cell(va.Cell(args.plant, args.maneuver, args.mph, "off", swa))
    t_lift = va.first_lift_s(off)
    on = va.simulate_cell(va.Cell(args.plant, args.maneuver, args.mph, "default", swa), tune)
    rows = {"off": figures(off, t_lift), "default": figures(on, t_lift)}
    print(f"{args.plant} {args.maneuver} {args.mph:g} mph; the uncontrolled car's first lift: "
          + (f"{t_lift:.3f} s" if t_lift is not None else "none"))
    print("| run | peak yaw rate rad/s | at s | u there m/s | path turn rate there rad/s | path turn rate peak "
          "(to the lift) rad/s | peak true RI | exit m/s |")
    print("|---|---|---|---|---|---|---|---|")
    for name, f in rows.items():
        print(f"| {name} | {f['peak_yaw_rate']:.3f} | {f['at_s']:.2f} | {f['u_there']:.1f} | {f['path_turn_there']:.3f} | "
              f"{f['path_turn_peak']:.3f} ({f['path_turn_peak_to_lift']:.3f}) | {f['peak_ri']:.3f} | {f['exit_mps']:.1f} |")
    loss = 1.0 - rows["default"]["peak_yaw_rate"] / rows["off"]["peak_yaw_rate"]
    print(f"yaw-rate loss over the run {100 * loss:.0f} %")


if __name__ == "__main__":
    main()
