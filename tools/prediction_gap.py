"""How far the MPC's RI prediction is from what the car then does, over the horizon.

    python tools/prediction_gap.py equinox fishhook 50 [--set tyre_model=brush] [--controller default] [--curve]
        [--fitted] [--states] [--steps T0,T1]

Runs one cell of the validation matrix (rt sensors, the slip control, the controller's derived
model), replays the recorded controller inputs through a fresh MPC of the same tuning (the step
is deterministic, so it makes the same predictions), and for every step where the controller acts
(an adjustment above 50 N·m) compares the predicted |RI| at each step j of the horizon with the
plant's true |RI| at t + (j+1)·T_s. Prints the medians of predicted − true at the first and the
last step of the horizon (p90 beside the last), the largest horizon prediction against what came
in its window, and the model's RI output map applied to the plant's true state one step ahead
(C·x₀ + y₀ of rollcore's prediction model, ``_core.affine_prediction_model``, at
``_core.initial_state`` of the true u, v, r, φ, φ̇, δ: (1 − λ)·k·(k_φ·φ + b_φ·φ̇) + λ·eq. 16 with
the model's own tyre forces, k = 2/(m_s·g·l_s)) less the true RI: what of the first step's gap
the output map makes, whatever the prediction of the state. `--curve`: the controller's model on
the car's own SISM curve (the brush tyre, `tools/axle_curve.py`), before any `--set`. `--states`:
the frozen model rolled out from the car's true state with the torques the car then got
(:func:`rollout_gaps`): the model's own error over the horizon in RI, roll and yaw rate, without
the plan's; `--steps T0,T1` prints that rollout at every acting step from T0 to T1 s beside the
car and the MPC's own prediction, its adjustment and slack. `--fitted`: the controller's model
from the car's own test logs (`validation.fitted_model`, as the matrix's `fitted` cells; with
`--curve` on its SISM log's curve, the matrix's `curve` cells). docs/theory.md §11
("Where the over-prediction comes from") quotes it.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from rollmpc import _core
from rollmpc.studies import validation as va
from rollmpc.studies.tyre_curve import kinematic_slip

# this folder's tools: the car's own tyre curve and the --set parser of the matrix variants
from axle_curve import controller_for

#: an adjustment [N·m] above which a step counts as the controller acting
ACTING_NM = 50.0


def replay(plant: str, maneuver: str, speed_mph: float, tune, model=None) -> tuple:
    """The cell run once with ``tune`` and ``model`` (the controller's VehicleParams; default the
    plant's derived model), its controller inputs replayed through a fresh MPC: (model, the run,
    [(t0, MpcOutput) of every step where the controller acts]). :func:`gaps` and
    :func:`rollout_gaps` read the same replay."""
    model = model or va.controller_model(plant)
    r = va.simulate_cell(va.Cell(plant, maneuver, speed_mph, "default", va.swa_03g(plant), None, model), tune)
    mpc = _core.RolloverMpc(model, tune)
    acting = []
    # the measured a_x the loop passes for these options: the car's own here (the rt sensors')
    for t0, inp in zip(r.mpc_t, r.mpc_inputs):
        a_x = float(np.interp(t0, r.t, r.a_x)) if tune.uses_longitudinal_accel else None
        out = mpc.step(*inp[:6], list(inp[6:10]), None, False, None, a_x)
        if np.max(np.abs(out.torque_adjustment)) > ACTING_NM:
            acting.append((t0, out))
    return model, r, acting


def gaps(plant: str, maneuver: str, speed_mph: float, tune, model=None, replayed=None) -> dict:
    """The figures printed by main(), as a dict (predicted − true, |RI|); ``model``: the
    controller's VehicleParams (default: the plant's derived model); ``replayed``: :func:`replay`'s
    result for these arguments, when the caller has it."""
    model, r, acting = replayed or replay(plant, maneuver, speed_mph, tune, model)
    ri = np.abs(r.ri_true)
    rows = []
    for t0, out in acting:
        pred = np.abs(np.asarray(out.ri_predicted))
        true = np.interp(t0 + tune.ts * np.arange(1, len(pred) + 1), r.t, ri)
        i = min(int(np.searchsorted(r.t, t0 + tune.ts)), len(r.t) - 1)
        u, v, yaw, steer = r.u[i], r.v[i], r.yaw_rate[i], r.delta[i]
        x0 = _core.initial_state(model, u, v, yaw, r.roll[i], r.roll_rate[i], steer)
        _, _, c, _, y0 = _core.affine_prediction_model(model, tune, u, v, yaw, steer, x0[2], x0[3])
        mapped = float((c @ x0)[0]) + y0
        rows.append((t0, pred.max(), true.max(), pred[0] - true[0], pred[-1] - true[-1],
                     abs(mapped) - ri[i]))
    a = np.array(rows).reshape(-1, 6)
    k_max = int(np.argmax(a[:, 1])) if len(a) else 0
    return {
        "peak_true_ri": float(ri.max()), "acting_steps": len(a),
        "first_median": float(np.median(a[:, 3])) if len(a) else float("nan"),
        "last_median": float(np.median(a[:, 4])) if len(a) else float("nan"),
        "last_p90": float(np.percentile(a[:, 4], 90)) if len(a) else float("nan"),
        "largest_t": float(a[k_max, 0]) if len(a) else float("nan"),
        "largest_pred": float(a[k_max, 1]) if len(a) else float("nan"),
        "largest_true": float(a[k_max, 2]) if len(a) else float("nan"),
        "output_map_median": float(np.median(a[:, 5])) if len(a) else float("nan"),
    }


def preview_rates(tune, steers) -> np.ndarray:
    """The steer rate [rad/s] the MPC's model continues over the horizon at each of its steps, from
    the steers [rad] it was given: the last sample's rate through rollcore's preview
    (``_core.preview_steer_rate``: limited, and faded with τ = ``steer_preview`` into the constant
    rate that ends the horizon at the same steer); 0 without preview and at the first step."""
    rates = np.zeros(len(steers))
    if len(steers) > 1:
        rates[1:] = [_core.preview_steer_rate(tune, x) for x in np.diff(steers) / tune.ts]
    return rates


def rollout_rows(plant: str, maneuver: str, speed_mph: float, tune, model=None, replayed=None) -> list[dict]:
    """The model's own error over the horizon, without the plan, at each step where the controller
    acts: the frozen affine model the MPC builds (``_core.affine_prediction_model`` at the car's
    true state, the steer preview the MPC's, :func:`preview_rates`) rolled out over the horizon with the
    wheel torques the car then got (the motors' applied torque plus the hydraulic brake), the slack 0.
    Per step, at the horizon's end: t0 [s], the car's |RI| now and then, the rollout's and the
    MPC's own |RI| (with its planned torques), predicted − true |RI|, |roll| [°], |yaw rate|
    [rad/s] and each axle's |slip angle| [°] (the car's kinematic one, the model's state), the
    car's and the rollout's yaw rate [rad/s], the step's adjustment [N·m] and slack.
    ``replayed``: as for :func:`gaps`."""
    model, r, acting = replayed or replay(plant, maneuver, speed_mph, tune, model)
    wheel = r.motor + r.brake   # what the wheels got (torque_cmd is the request: the brakes' share is in it)
    steer_rate = dict(zip(r.mpc_t, preview_rates(tune, r.mpc_inputs[:, 5])))
    ri = np.abs(r.ri_true)
    rows = []
    for t0, out in acting:
        n = len(out.ri_predicted)
        i = min(int(np.searchsorted(r.t, t0)), len(r.t) - 1)
        x = _core.initial_state(model, r.u[i], r.v[i], r.yaw_rate[i], r.roll[i], r.roll_rate[i], r.delta[i])
        a, b, c, e, y0 = _core.affine_prediction_model(model, tune, r.u[i], r.v[i], r.yaw_rate[i], r.delta[i], x[2],
                                                       x[3], steer_rate[t0], a_x=float(r.a_x[i]))
        for k in range(n):
            j = min(int(np.searchsorted(r.t, t0 + k * tune.ts)), len(r.t) - 1)
            x = a @ x + b @ np.append(wheel[j], 0.0) + e
        j = min(int(np.searchsorted(r.t, t0 + n * tune.ts)), len(r.t) - 1)
        a_f, a_r = kinematic_slip(model, r.u[j], r.v[j], r.yaw_rate[j], r.delta[j])
        rolled = abs(float((c @ x)[0]) + y0)
        rows.append({"t0": float(t0), "ri_now": float(ri[i]), "ri_then": float(ri[j]), "rollout_ri": rolled,
                     "mpc_ri_end": float(abs(out.ri_predicted[-1])),
                     "ri": rolled - ri[j], "roll_deg": float(np.degrees(abs(x[5]) - abs(r.roll[j]))),
                     "yaw_rate": float(abs(x[0]) - abs(r.yaw_rate[j])), "mpc_ri": float(abs(out.ri_predicted[-1]) - ri[j]),
                     "alpha_f_deg": float(np.degrees(abs(x[2]) - abs(a_f))),
                     "alpha_r_deg": float(np.degrees(abs(x[3]) - abs(a_r))),
                     "yaw_car": float(r.yaw_rate[j]), "yaw_model": float(x[0]),
                     "adjustment": np.asarray(out.torque_adjustment, dtype=float), "slack": float(out.slack)})
    return rows


def rollout_gaps(plant: str, maneuver: str, speed_mph: float, tune, model=None, replayed=None) -> dict:
    """Medians over :func:`rollout_rows` at the horizon's end of predicted − true: |RI|, |roll|
    [°], |yaw rate| [rad/s], each axle's |slip angle| [°], and the MPC's own |RI| prediction beside
    it (with its planned torques)."""
    rows = rollout_rows(plant, maneuver, speed_mph, tune, model, replayed)
    keys = ("ri", "roll_deg", "yaw_rate", "mpc_ri", "alpha_f_deg", "alpha_r_deg")
    med = {k: float(np.median([row[k] for row in rows])) if rows else float("nan") for k in keys}
    return {"steps": len(rows), **med}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plant")
    ap.add_argument("maneuver", choices=list(va.MANEUVERS))
    ap.add_argument("speed_mph", type=float)
    ap.add_argument("--controller", default="default")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--curve", action="store_true")
    ap.add_argument("--states", action="store_true")
    ap.add_argument("--steps", metavar="T0,T1", help="the rollout of every acting step from T0 to T1 s")
    ap.add_argument("--fitted", action="store_true", help="the model from the car's test logs (rollmpc identify)")
    args = ap.parse_args(argv)
    tune = va.tuning(args.controller)
    if tune is None:
        sys.exit("--controller: off has no prediction")
    if args.fitted:
        # the matrix's fitted and curve cells' models (validation.fitted_model: four test logs)
        fit = va.fitted_model(args.plant)
        model, changes = fit.curve_model() if args.curve else (fit.vehicle, {})
        tune = controller_for(args.plant, tune.replace(**changes), False, args.set)[1]
    else:
        model, tune = controller_for(args.plant, tune, args.curve, args.set)
    replayed = replay(args.plant, args.maneuver, args.speed_mph, tune, model)
    g = gaps(args.plant, args.maneuver, args.speed_mph, tune, replayed=replayed)
    label = ", ".join((["fitted"] if args.fitted else []) + (["the car's curve"] if args.curve else []) + args.set) or "as is"
    print(f"{args.plant} {args.maneuver} {args.speed_mph:g} mph, {args.controller} ({label}): peak true RI "
          f"{g['peak_true_ri']:.3f}, {g['acting_steps']} acting steps")
    print(f"  predicted - true |RI|: first step median {g['first_median']:+.3f}; last step median "
          f"{g['last_median']:+.3f} (p90 {g['last_p90']:+.3f})")
    print(f"  largest horizon prediction {g['largest_pred']:.3f} at t = {g['largest_t']:.2f} s; the car's largest "
          f"in that window {g['largest_true']:.3f}")
    print(f"  the model's RI output map at the true state one step ahead - true |RI|: median "
          f"{g['output_map_median']:+.3f}")
    if args.states:
        s = rollout_gaps(args.plant, args.maneuver, args.speed_mph, tune, replayed=replayed)
        print(f"  the frozen model rolled out from the true state with the torques the car got, at the "
              f"horizon's end, predicted - true (medians over {s['steps']} steps): |RI| {s['ri']:+.3f} (the MPC's "
              f"own, with its plan: {s['mpc_ri']:+.3f}), |roll| {s['roll_deg']:+.2f} deg, |yaw rate| "
              f"{s['yaw_rate']:+.3f} rad/s, |slip angle| front {s['alpha_f_deg']:+.2f} deg, rear {s['alpha_r_deg']:+.2f} deg "
              f"(the car's kinematic ones)")

    if args.steps:
        t_from, t_to = (float(x) for x in args.steps.split(","))
        print("| t0 s | car's RI now | car's RI at the horizon's end | rollout's | MPC's own | car's yaw rate | "
              "rollout's | adjustment fl fr rl rr N·m | slack |\n|---|---|---|---|---|---|---|---|---|")
        for row in rollout_rows(args.plant, args.maneuver, args.speed_mph, tune, replayed=replayed):
            if t_from <= row["t0"] <= t_to:
                print(f"| {row['t0']:.2f} | {row['ri_now']:.3f} | {row['ri_then']:.3f} | {row['rollout_ri']:.3f} | "
                      f"{row['mpc_ri_end']:.3f} | {row['yaw_car']:+.3f} | {row['yaw_model']:+.3f} | "
                      f"{' '.join(f'{a:+.0f}' for a in row['adjustment'])} | {row['slack']:.3f} |")


if __name__ == "__main__":
    main()
