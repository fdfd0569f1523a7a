"""The validation matrix: plants × maneuvers × speeds × controller {off, "linear", "brush", "rsc", "default"}.

Plants: our Equinox, variants of it whose controller model stays the nominal one (a user never
knows their car exactly), and the CommonRoad multibody vehicles (``rollmpc.plants.commonroad``).
Maneuvers: the NHTSA fishhook at each plant's own 6.5 × SWA_0.3g, the NHTSA J-turn (1000°/s to
8 × SWA_0.3g, held), the sine with dwell of FMVSS 126 (0.7 Hz, 500 ms dwell, 6.5 × SWA_0.3g).
Each plant's SWA_0.3g comes from its own SISM at 50 mph. Sensors: the ``rt`` preset, the
estimator told its mounting and error budget (``EstimatorTuning.for_sensors``); a sensors axis
(``sensors=("rt", "consumer")``) runs the default controller(s) again with each further preset (the
controller-off runs, sensor-independent for the car, and the paper's controllers once, with the
first). Every cell reports the roll estimate's RMS and max error against the truth. A
controller-model axis (``models=("derived", "fitted", "curve")``) runs the default controller again
with the model each plant's own test logs give (:func:`fitted_model`: SISM, sweep and step steers
left and right, ``rt`` sensors, :func:`rollmpc.studies.identify.identify` from the derived model as
the spec sheet), and with "curve" on the tyre curve its SISM log shows (the brush tyre on each
axle's measured curve with the disturbance estimate and each axle's RI bounded with the measured
a_x, ``Identification.curve_changes``: what
``rollmpc identify --curve`` writes; docs/theory.md §11).

A cell fails when the car spins (peak sideslip > 10°, or it ends facing back), and, where the
uncontrolled car lifts a wheel, when the controlled one rolls over or lifts two inches.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rollmpc.studies.maneuvers import DEG, MPH, Fishhook, JTurn, Sism, SineWithDwell, sism_swa_at
from rollmpc.loop.actuators import LAYOUTS
from rollmpc.params import EstimatorTuning, MpcTuning
from rollmpc.plants.ours.params import PlantParams
from rollmpc.pool import pool_map
from rollmpc.loop.rsc import RscParams
from rollmpc.loop.simulate import DEFAULT_SLIP_CONTROL, simulate
from rollmpc.studies.experiments import sensing
from rollmpc.plants.ours.tyre import TyreParams

SPIN_DEG = 10.0
SENSORS = "rt"   # every cell with the RT3000-class sensors (rollmpc.loop.sensors) unless a sensors axis is given
# the roll estimate's targets, controller on, estimator in the loop [deg]: (RMS, max) per preset
ESTIMATE_TARGETS = {"rt": (0.5, 1.5), "consumer": (0.8, 2.5)}
RI_MAX = 0.80   # the simulation tuning's (Table 2)
TRACE_DT = 0.01   # s: the path and yaw rate each cell keeps for the comparison up to the lift
LIFT_M = 0.001    # m: a wheel higher than this counts as lifted ("a wheel lifted", the first lift)
# off; "linear": the paper's controller as printed (eq. 12, eq. 16, constant steer, motor limits only);
# "brush": the brush tyre with the default's preview and friction bounds; "default": MpcTuning's
# defaults (the paper's tyre, the steer preview, the friction bounds, motors and brakes:
# docs/theory.md §11); "rsc": the production-style roll stability control (rollmpc.loop.rsc, brakes
# and a torque cut, tuned once on our plant); "default/<layout>" the default on another actuator
# layout (--layouts).
CONTROLLERS = ("off", "linear", "brush", "rsc", "default")
# the controller-model axis: the derived model, the one fitted from the plant's test logs, that one
# on its measured tyre curve (the module docstring)
MODELS = ("derived", "fitted", "curve")
MANEUVERS = ("fishhook", "j_turn", "sine_with_dwell")


def _equinox(**kw) -> PlantParams:
    return PlantParams.paper_equinox().replace(**kw)


def our_plants() -> dict:
    """Our plant and its variants (name → PlantParams); the controller keeps the nominal model."""
    base = TyreParams()
    return {
        "equinox": _equinox(),
        # peak friction 0.8 and 1.1 (longitudinal in proportion)
        "equinox_mu0.8": _equinox(tyre=base.with_(mu_y=0.8, mu_x=0.8 * base.mu_x / base.mu_y)),
        "equinox_mu1.1": _equinox(tyre=base.with_(mu_y=1.1, mu_x=1.1 * base.mu_x / base.mu_y)),
        # the book's small-car load sensitivity of μ_y (−0.145 instead of −0.06)
        "equinox_load_sensitive": _equinox(tyre=base.with_(p_dy2=-0.145)),
        "equinox_equal_mu": _equinox(lambda_mu_rear=1.0),
        "equinox_stiff_carcass": _equinox(lambda_ky_front=0.93 * 1.2, lambda_ky_rear=1.25 * 1.2),
        "equinox_soft_carcass": _equinox(lambda_ky_front=0.93 * 0.8, lambda_ky_rear=1.25 * 0.8),
        # mass and inertias ±10 %, C.G. ±5 cm
        "equinox_mass_up": _equinox(m=2270.0 * 1.1, m_s=2060.0 * 1.1, i_z=4690 * 1.1, i_xx=990.0),
        "equinox_mass_down": _equinox(m=2270.0 * 0.9, m_s=2060.0 * 0.9, i_z=4690 * 0.9, i_xx=810.0),
        "equinox_hcg_up": _equinox(h_cg=0.797),
        "equinox_hcg_down": _equinox(h_cg=0.697),
    }


def commonroad_plants() -> dict:
    from rollmpc.plants.commonroad import CommonRoadVehicle, VEHICLES
    return {f"commonroad_{VEHICLES[v]}": CommonRoadVehicle(v) for v in sorted(VEHICLES)}


def all_plant_names() -> list[str]:
    return list(our_plants()) + ["commonroad_ford_escort", "commonroad_bmw_320i", "commonroad_vw_vanagon",
                                 "commonroad_paper_equinox"]


def plant_spec(name: str):
    ours = our_plants()
    if name in ours:
        return ours[name]
    if name.startswith("commonroad_"):
        crs = commonroad_plants()
        if name in crs:
            return crs[name]
    raise ValueError(f"unknown plant {name!r}; known: {', '.join(all_plant_names())}")


def controller_model(name: str):
    """The controller's VehicleParams for a plant: the nominal Equinox for every variant of ours
    (the C.G. variants keep the nominal C.G. too), the published numbers for CommonRoad's (the
    paper's car in its equations: the spec sheet, Table 1)."""
    spec = plant_spec(name)
    if isinstance(spec, PlantParams):
        return _equinox().prediction_params()
    return spec.prediction_params()


def swa_03g(name: str, spec=None) -> float:
    """SWA_0.3g [rad] of the plant (or of ``spec``) from a left SISM at 50 mph (2 ms steps)."""
    r = simulate(Sism(direction=1), plant=spec or plant_spec(name), controller=False, dt=0.002)
    return sism_swa_at(r.handwheel, r.a_y)


def maneuver(kind: str, swa: float, speed_mph: float, direction: int = 1):
    v = speed_mph * MPH
    if kind == "fishhook":
        return Fishhook(amplitude=6.5 * swa, speed=v, direction=direction)
    if kind == "j_turn":
        return JTurn(amplitude=8.0 * swa, speed=v, direction=direction)
    if kind == "sine_with_dwell":
        return SineWithDwell(amplitude=6.5 * swa, speed=v, direction=direction)
    raise ValueError(f"unknown maneuver {kind!r}; known: {', '.join(MANEUVERS)}")


def tuning(controller: str) -> MpcTuning | None:
    """The MpcTuning of a controller name; "default/<layout>" is the default controller on another
    actuator layout (rollmpc.loop.actuators)."""
    if controller == "off":
        return None
    if "/" in controller:
        name, layout = controller.split("/", 1)
        if name != "default" or layout not in LAYOUTS:
            raise ValueError(f"unknown controller {controller!r}; layouts: {', '.join(LAYOUTS)}")
        return MpcTuning.paper_simulation().replace(actuators=layout)
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; known: {', '.join(CONTROLLERS)}")
    base = MpcTuning.paper_simulation()
    if controller == "rsc":
        # the baseline in the MPC's place (run_cell); the tuning carries RI_max for the reports
        return base
    if controller == "linear":
        return base.replace(tyre_model="linear", steer_preview=0.0, friction_share_front=0.0, friction_share_rear=0.0,
                            ri_constraint="car", actuators="in_wheel_awd", roll_coupling=False, ri_output="eq16")
    if controller == "brush":
        return base.replace(tyre_model="brush")
    return base


@dataclass(frozen=True)
class Cell:
    plant: str
    maneuver: str
    speed_mph: float
    controller: str
    swa_rad: float
    # a plant that is not in the registry (``validate --vehicle FILE``): its spec and the
    # controller's model travel with the cell to the worker
    spec: object = None
    model: object = None
    # the actuator path's wheel-slip control (rollmpc.loop.actuators.SlipControl), None: none
    slip_control: object = DEFAULT_SLIP_CONTROL
    # the sensor preset (rollmpc.loop.sensors.SensorParams.preset)
    sensors: str = SENSORS
    # which controller model: "derived" (published numbers / the nominal), "fitted" (from the
    # plant's own test logs; then ``model`` carries it) or "curve" (the fitted one on its measured
    # tyre curve: ``tune_changes`` the MpcTuning fields of the brush on it)
    model_name: str = "derived"
    tune_changes: tuple = ()


def simulate_cell(cell: Cell, tune: MpcTuning | None = None, rsc: RscParams | None = None):
    """The closed-loop run of one cell (a SimResult): its maneuver at its SWA and speed, its plant,
    controller (``tune`` in place of the controller's tuning, ``rsc`` in place of an ``"rsc"``
    cell's baseline parameters, for the tools that vary them), sensors, controller model and slip
    control."""
    tune = tune or tuning(cell.controller)
    if tune is not None and cell.tune_changes:
        tune = tune.replace(**dict(cell.tune_changes))
    model = cell.model or controller_model(cell.plant)
    return simulate(maneuver(cell.maneuver, cell.swa_rad, cell.speed_mph), plant=cell.spec or plant_spec(cell.plant),
                    controller=tune is not None, mpc_tuning=tune, controller_model=model,
                    slip_control=cell.slip_control, rsc=(rsc or RscParams()) if cell.controller == "rsc" else None,
                    **sensing(cell.sensors, EstimatorTuning.paper_simulation(), model))


def first_lift_s(run) -> float | None:
    """The time [s] a run's wheel first rises above LIFT_M, None if none does."""
    lifted = np.max(run.lift, axis=1) > LIFT_M
    return float(run.t[np.argmax(lifted)]) if lifted.any() else None


def lifted_s(run) -> float:
    """How long [s] some wheel of a run is above LIFT_M."""
    dt = float(run.t[1] - run.t[0]) if len(run.t) > 1 else 0.001
    return float((np.max(run.lift, axis=1) > LIFT_M).sum() * dt)


def run_cell(cell: Cell) -> dict:
    """One cell's figures (a plant that goes non-finite is reported, not raised)."""
    try:
        r = simulate_cell(cell)
    except (ValueError, FloatingPointError, OverflowError) as e:
        return {"plant": cell.plant, "maneuver": cell.maneuver, "speed_mph": cell.speed_mph, "sensors": cell.sensors,
                "model": cell.model_name,
                "controller": cell.controller, "swa_rad": cell.swa_rad, "error": str(e), "ended": "error"}
    dt = float(r.t[1] - r.t[0]) if len(r.t) > 1 else 0.001
    beta = float(np.nanmax(np.abs(r.sideslip)) / DEG) if len(r.t) else float("nan")
    facing_back = bool(len(r.u) and r.u[-1] < 0)
    est_err = (r.roll_est - r.roll) / DEG
    every = max(1, int(round(TRACE_DT / dt)))
    return {
        "plant": cell.plant, "maneuver": cell.maneuver, "speed_mph": cell.speed_mph, "controller": cell.controller,
        "sensors": cell.sensors, "model": cell.model_name,
        "est_rms_deg": float(np.sqrt(np.nanmean(est_err ** 2))) if len(r.t) else float("nan"),
        "est_max_deg": float(np.nanmax(np.abs(est_err))) if len(r.t) else float("nan"),
        "peak_abs_ri_true": float(np.nanmax(np.abs(r.ri_true))),
        "two_inch_lift": bool(r.two_inch_lift), "lifted_wheel_s": lifted_s(r),
        "rolled_over": bool(r.rolled_over), "peak_abs_roll_deg": float(np.nanmax(np.abs(r.roll)) / DEG),
        "peak_abs_sideslip_deg": beta, "spin": bool(beta > SPIN_DEG or facing_back),
        "peak_abs_yaw_rate": float(np.nanmax(np.abs(r.yaw_rate))),
        "exit_speed_mph": float(r.u[-1] / MPH), "ended": r.ended, "first_lift_s": first_lift_s(r),
        # the path and yaw rate every TRACE_DT for verdicts(), which compares a run with the
        # uncontrolled one up to its lift and drops them (not in the tables or the JSON)
        "_trace": (r.t[::every], r.x[::every], r.y[::every], r.yaw_rate[::every]),
    }


def _up_to_lift(run: dict, off: dict) -> tuple[float | None, float | None]:
    """The yaw-rate loss 1 − peak|r| / peak|r|_off and the largest distance [m] of the run's path
    from the uncontrolled run's (to its nearest point of those kept every TRACE_DT), both up to
    the moment the uncontrolled car first lifts a wheel (> 1 mm): what the driver loses while the
    car would still have been on four wheels. None where the uncontrolled car does not lift or a
    trace is missing."""
    t_lift = off.get("first_lift_s")
    if t_lift is None or "_trace" not in run or "_trace" not in off:
        return None, None
    t, x, y, r = (np.asarray(a) for a in run["_trace"])
    to, xo, yo, ro = (np.asarray(a) for a in off["_trace"])
    mine, theirs = t <= t_lift, to <= t_lift
    if not (mine.any() and theirs.any()):
        return None, None
    loss = 1.0 - np.nanmax(np.abs(r[mine])) / np.nanmax(np.abs(ro[theirs]))
    # the distance to the nearest kept point of the off path: at most half their spacing (≤ 0.13 m
    # at 25 m/s and TRACE_DT) above the distance to the path itself where the two nearly
    # coincide, within 1 cm of it from a deviation of 1 m
    px, py = x[mine][:, None], y[mine][:, None]
    d = np.sqrt((px - xo[theirs][None, :]) ** 2 + (py - yo[theirs][None, :]) ** 2).min(axis=1)
    return float(loss), float(np.nanmax(d))


def controllers(layouts=()) -> tuple:
    """The matrix's controllers: CONTROLLERS, and the default on each other layout."""
    own = MpcTuning.paper_simulation().actuators
    return CONTROLLERS + tuple(f"default/{lay}" for lay in layouts if lay != own)


def cells(plants, maneuvers, speeds: dict, swa: dict, custom: dict | None = None,
          layouts=(), slip_control=DEFAULT_SLIP_CONTROL, sensors=(SENSORS,), fitted: dict | None = None,
          curve: dict | None = None) -> list[Cell]:
    """Every cell: each controller with the first sensor preset; the default controller (and its
    other layouts) again with each further preset; with ``fitted`` (plant → fitted VehicleParams)
    the default controller with the first preset and that model; with ``curve`` (plant →
    (VehicleParams, MpcTuning changes), :meth:`Identification.curve_changes`) once more on it."""
    custom = custom or {}
    out = []
    for p in plants:
        for m in maneuvers:
            for s in speeds[p]:
                for i, sens in enumerate(sensors):
                    for c in controllers(layouts):
                        if i == 0 or c == "default" or c.startswith("default/"):
                            out.append(Cell(p, m, s, c, swa[p], *custom.get(p, (None, None)), slip_control, sens))
                spec = custom.get(p, (None, None))[0]
                if fitted and p in fitted:
                    out.append(Cell(p, m, s, "default", swa[p], spec, fitted[p], slip_control, sensors[0], "fitted"))
                if curve and p in curve:
                    model, changes = curve[p]
                    out.append(Cell(p, m, s, "default", swa[p], spec, model, slip_control, sensors[0], "curve",
                                    tuple(sorted(changes.items()))))
    return out


# the test logs of a fitted model: (kind, direction)
FIT_LOGS = (("sism", 1), ("sweep", 1), ("step", 1), ("step", -1))


def fitted_model(name: str, spec=None, seed: int = 0, base=None):
    """The controller model a user gets for plant ``name`` (or ``spec``) from its own test logs
    (``FIT_LOGS`` at 50 mph, `rt` sensors, amplitudes from its SISM at 0.25 g), fitted by
    :func:`rollmpc.studies.identify.identify` from the derived model (:func:`controller_model`; the
    nominal Equinox for our variants; ``base`` for a plant not in the registry) as the spec sheet.
    Returns the Identification."""
    import tempfile
    import warnings
    from pathlib import Path

    from rollmpc.studies import identify as idf
    from rollmpc.loop.sensors import SensorParams
    if base is None:
        base = controller_model(name) if name in all_plant_names() else spec.prediction_params()
    spec = spec or plant_spec(name)
    sp = SensorParams.rt()
    with tempfile.TemporaryDirectory() as d:
        logs = []
        for i, (kind, direction) in enumerate(FIT_LOGS):
            run, _ = idf.record(kind, spec, sp, seed + i, direction=direction)
            path = Path(d) / f"{kind}_{i}.csv"
            run.to_csv(path)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                logs.append(idf.read_log(path))
        return idf.identify(logs, base, imu=(sp.imu_height, sp.imu_x))


def _fit_job(job):
    name, spec, base = job
    res = fitted_model(name, spec, base=base)
    curve = res.curve_changes() if res.tyre_curve is not None else None
    return name, res.vehicle, {"fitted": res.fitted, "held": res.held, "curve": curve,
                               "tyre_curve": {a: {k: res.tyre_curve[a][k] for k in ("c", "mu", "reach")}
                                              for a in ("front", "rear")} if res.tyre_curve else None}


def verdicts(rows: list[dict]) -> list[dict]:
    """Adds per row the yaw-rate loss against the uncontrolled run and the cell's pass/fail (the
    uncontrolled run and the paper's controller of the same plant, maneuver and speed, whatever
    the sensors: the car without a controller does not see them)."""
    off = {(r["plant"], r["maneuver"], r["speed_mph"]): r for r in rows if r["controller"] == "off"}
    lin_rows = {(r["plant"], r["maneuver"], r["speed_mph"]): r for r in rows if r["controller"] == "linear"}
    for r in rows:
        r.setdefault("sensors", SENSORS)
        o = off.get((r["plant"], r["maneuver"], r["speed_mph"]))
        r["yaw_rate_loss"] = (1.0 - r["peak_abs_yaw_rate"] / o["peak_abs_yaw_rate"]
                              if o and r.get("peak_abs_yaw_rate") and o.get("peak_abs_yaw_rate") else float("nan"))
        if r["controller"] != "off":
            r["yaw_rate_loss_to_lift"], r["path_deviation_to_lift_m"] = _up_to_lift(r, o) if o else (None, None)
        if r["controller"] == "off" or "error" in r:
            r["pass"] = None if r["controller"] == "off" else False
            continue
        off_lifts = bool(o and o.get("lifted_wheel_s", 0) > 0)
        ok = not r["spin"]
        if off_lifts:
            ok = ok and not r["rolled_over"] and not r["two_inch_lift"]
        r["pass"] = ok
        # the stricter targets, reported beside the verdict
        r["ri_within_ri_max_0.10"] = (not off_lifts) or r["peak_abs_ri_true"] <= RI_MAX + 0.10
        lim = ESTIMATE_TARGETS.get(r["sensors"])
        r["estimate_within_target"] = (None if lim is None or "est_rms_deg" not in r
                                       else bool(r["est_rms_deg"] <= lim[0] and r["est_max_deg"] <= lim[1]))
        lin = lin_rows.get((r["plant"], r["maneuver"], r["speed_mph"]))
        r["ri_minus_linear"] = r["peak_abs_ri_true"] - lin["peak_abs_ri_true"] if lin and "error" not in lin else float("nan")
    for r in rows:
        r.pop("_trace", None)
    return rows


def without_traces(rows: list[dict]) -> list[dict]:
    """The rows as the JSON keeps them: each cell's path and yaw rate (``_trace``, numpy arrays
    that :func:`verdicts` reads and drops) left out — for rows saved without verdicts (an
    interrupted matrix)."""
    return [{k: v for k, v in r.items() if k != "_trace"} for r in rows]


def run(plants, maneuvers, speeds: dict, workers: int = 1, progress=None, custom: dict | None = None,
        layouts=(), slip_control=DEFAULT_SLIP_CONTROL, sensors=(SENSORS,), models=("derived",),
        dask_scheduler: str | None = None) -> dict:
    """The matrix: SWA per plant, then every cell (on the local pool when workers > 1).
    ``custom``: plants not in the registry, name → (plant spec, controller's VehicleParams);
    ``slip_control``: every cell's actuator path with this wheel-slip control (default: a car's ABS /
    traction control; None: none, the bare plants); ``sensors``: the sensors axis (presets), the
    first for every controller, the others for the default controller(s); ``models``: with
    "fitted", each plant's controller from its own test logs too (:func:`fitted_model`), with "curve"
    on the tyre curve of its SISM log (a plant whose SISM stays linear gets no curve cells);
    ``dask_scheduler``: the fits and the cells on that Dask scheduler instead of the local pool
    (the same rows: every cell is deterministic)."""
    from rollmpc.pool import dask_map

    def mapped(fn, jobs, prog=None):
        return dask_map(fn, jobs, dask_scheduler, prog) if dask_scheduler else pool_map(fn, jobs, workers, prog)
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise ValueError(f"models: unknown controller model {unknown[0]!r}; known: {', '.join(MODELS)}")
    custom = custom or {}
    swa = {p: swa_03g(p, custom.get(p, (None,))[0]) for p in plants}
    fits = {}
    if "fitted" in models or "curve" in models:
        jobs = [(p, *custom.get(p, (None, None))) for p in plants]
        for name, vehicle, info in mapped(_fit_job, jobs):
            fits[name] = (vehicle, info)
    todo = cells(plants, maneuvers, speeds, swa, custom, layouts, slip_control, tuple(sensors),
                 {p: v for p, (v, _) in fits.items()} if "fitted" in models else None,
                 {p: info["curve"] for p, (_, info) in fits.items() if info["curve"]} if "curve" in models else None)
    rows = mapped(run_cell, todo, progress)
    rows = verdicts(rows)
    graded = [r for r in rows if r["controller"] == "default" or r["controller"].startswith("default/")]
    return {"swa_03g_deg": {p: swa[p] / DEG for p in plants}, "cells": rows, "summary": summary(rows),
            "sensors": list(sensors),
            "fitted_models": {p: {"fields": {k: [float(getattr(derived, k)), v] for k, v in info["fitted"].items()},
                                  "held": info["held"], "tyre_curve": info["tyre_curve"]}
                              for p, (_, info) in fits.items()
                              for derived in [custom.get(p, (None, None))[1] or controller_model(p)]},
            "pass": bool(graded) and all(r["pass"] for r in graded),
            "fails_by_controller": {lab: sum(1 for r in rows if _lab(r) == lab and r["pass"] is False)
                                    for lab in dict.fromkeys(_lab(r) for r in rows if r["controller"] != "off")},
            "failed": [f"{r['plant']} {r['maneuver']} {r['speed_mph']:g} mph {_lab(r)}"
                       for r in graded if not r["pass"]],
            "estimate_misses": [f"{r['plant']} {r['maneuver']} {r['speed_mph']:g} mph {_lab(r)}"
                                f" ({r['est_rms_deg']:.2f}° / {r['est_max_deg']:.2f}°)"
                                for r in rows if r["controller"] != "off" and r.get("estimate_within_target") is False]}


def label(controller: str, sensors: str, model: str = "derived") -> str:
    """A controller's name in the tables: with its sensor preset where that is not the matrix's
    first, and "fitted" / "curve" where its model comes from the plant's test logs (and its tyre curve)."""
    tags = ([] if sensors == SENSORS else [sensors]) + ([] if model == "derived" else [model])
    return controller + (f" [{', '.join(tags)}]" if tags else "")


def _lab(r: dict) -> str:
    return label(r["controller"], r.get("sensors", SENSORS), r.get("model", "derived"))


QUICK = {"plants": ["equinox", "commonroad_vw_vanagon"], "maneuvers": ["fishhook"],
         "speeds": {"equinox": [50.0], "commonroad_vw_vanagon": [35.0]}}
FULL_SPEEDS = {"equinox": [47.5, 50.0], "commonroad_vw_vanagon": [30.0, 35.0],
               "commonroad_bmw_320i": [45.0, 50.0], "commonroad_ford_escort": [45.0, 50.0],
               "commonroad_paper_equinox": [47.5, 50.0]}


def default_speeds(plants) -> dict:
    """Full matrix speeds [mph]: for our plants the paper's lowest roll-over speed and the one
    above; for the CommonRoad vehicles the lowest NHTSA-grid speed at which the uncontrolled
    fishhook lifts a wheel and one step above (found by the runs written in docs/validation.md)."""
    return {p: FULL_SPEEDS.get(p, FULL_SPEEDS["equinox"]) for p in plants}


def summary(rows: list[dict]) -> dict:
    """Per controller (not "off") and sensor preset (``label``), over its cells: failed cells,
    spins, two-inch lifts, cells with a wheel lifted at all, the largest peak sideslip [deg],
    cells where the uncontrolled car lifts a wheel and the peak true RI exceeds RI_max + 0.10,
    and cells more than 0.02 above the paper's controller (``linear``) where that one does not
    spin — the targets of docs/validation.md; and the roll estimate's worst cell by RMS and by
    max error [deg] with the number of cells outside its preset's target."""
    lin_spins = {(r["plant"], r["maneuver"], r["speed_mph"]) for r in rows
                 if r["controller"] == "linear" and (r.get("spin") or "error" in r)}
    out = {}
    groups = dict.fromkeys((r["controller"], _lab(r)) for r in rows)
    for c, lab in groups:
        if c == "off":
            continue
        mine = [r for r in rows if _lab(r) == lab]
        ok = [r for r in mine if "error" not in r]
        above = [r for r in ok if c != "linear" and (r["plant"], r["maneuver"], r["speed_mph"]) not in lin_spins
                 and math.isfinite(r.get("ri_minus_linear", float("nan"))) and r["ri_minus_linear"] > 0.02]
        est = [r for r in ok if math.isfinite(r.get("est_rms_deg", float("nan")))]
        worst_rms = max(est, key=lambda r: r["est_rms_deg"], default=None)
        worst_max = max(est, key=lambda r: r["est_max_deg"], default=None)
        out[lab] = {
            "cells": len(mine), "failed": sum(1 for r in mine if r["pass"] is False),
            "errors": len(mine) - len(ok), "spins": sum(1 for r in ok if r["spin"]),
            "two_inch_lifts": sum(1 for r in ok if r["two_inch_lift"]),
            "wheel_lifted": sum(1 for r in ok if r["lifted_wheel_s"] > 0),
            "peak_sideslip_deg": max((r["peak_abs_sideslip_deg"] for r in ok), default=float("nan")),
            "ri_above_ri_max_0.10": sum(1 for r in ok if not r.get("ri_within_ri_max_0.10", True)),
            "above_linear_0.02": None if c == "linear" else len(above),
            "est_rms_worst_deg": worst_rms["est_rms_deg"] if worst_rms else float("nan"),
            "est_rms_worst_cell": _cell_name(worst_rms) if worst_rms else "",
            "est_max_worst_deg": worst_max["est_max_deg"] if worst_max else float("nan"),
            "est_max_worst_cell": _cell_name(worst_max) if worst_max else "",
            "estimate_misses": sum(1 for r in ok if r.get("estimate_within_target") is False)}
    return out


def _median(xs) -> float:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.median(xs)) if xs else float("nan")


def targets(rows: list[dict]) -> dict:
    """The intervention's figures where the uncontrolled car lifts a wheel, per controller
    label (rows after :func:`verdicts`): cells, peak true RI median / min / max and the cells
    within RI_max ± 0.10, yaw-rate loss median and largest (over the run) and median up to
    the uncontrolled car's lift, path deviation up to it (median, largest) [m], exit speed
    median [mph]; and for each label but ``rsc`` its comparison with ``rsc`` cell by cell:
    "better" where it has a lower peak RI at no more yaw-rate loss or less yaw-rate loss at
    no higher peak RI, or passes a cell ``rsc`` fails; and the cells where not."""
    off = {(r["plant"], r["maneuver"], r["speed_mph"]): r for r in rows if r["controller"] == "off"}
    lifts = {k for k, o in off.items() if o.get("lifted_wheel_s", 0) > 0}
    rsc = {(r["plant"], r["maneuver"], r["speed_mph"]): r for r in rows if _lab(r) == "rsc" and "error" not in r}
    out = {}
    for lab in dict.fromkeys(_lab(r) for r in rows if r["controller"] != "off"):
        mine = [r for r in rows if _lab(r) == lab and "error" not in r
                and (r["plant"], r["maneuver"], r["speed_mph"]) in lifts]
        if not mine:
            continue
        ri = [r["peak_abs_ri_true"] for r in mine]
        m = {"cells": len(mine), "ri_median": _median(ri), "ri_min": min(ri), "ri_max": max(ri),
             "ri_within_0.10": sum(1 for x in ri if abs(x - RI_MAX) <= 0.10),
             "yaw_loss_median": _median([r["yaw_rate_loss"] for r in mine]),
             "yaw_loss_max": max((r["yaw_rate_loss"] for r in mine if math.isfinite(r["yaw_rate_loss"])), default=float("nan")),
             "yaw_loss_to_lift_median": _median([r.get("yaw_rate_loss_to_lift") for r in mine]),
             "path_dev_median_m": _median([r.get("path_deviation_to_lift_m") for r in mine]),
             "path_dev_max_m": max((r["path_deviation_to_lift_m"] for r in mine
                                    if r.get("path_deviation_to_lift_m") is not None), default=float("nan")),
             "exit_mph_median": _median([r["exit_speed_mph"] for r in mine])}
        if lab != "rsc" and rsc:
            better, worse = 0, []
            # why a cell is not won: a lower RI bought with more yaw-rate loss, less loss at a
            # higher RI, or neither figure better (with the largest margins of those)
            why = {"lower_ri": 0, "less_loss": 0, "neither": 0, "neither_ri": 0.0, "neither_loss": 0.0}
            for r in mine:
                b = rsc.get((r["plant"], r["maneuver"], r["speed_mph"]))
                if b is None:
                    continue
                ri_a, ri_b, l_a, l_b = r["peak_abs_ri_true"], b["peak_abs_ri_true"], r["yaw_rate_loss"], b["yaw_rate_loss"]
                # a cell rsc fails (two-inch lift, roll-over, spin) and this one passes is won
                # whatever the yaw rate: a failed run's loss is measured up to where it ended
                if (r["pass"] and b["pass"] is False) or (ri_a < ri_b and l_a <= l_b) or (l_a < l_b and ri_a <= ri_b):
                    better += 1
                    continue
                worse.append(f"{_cell_name(r)} (RI {ri_a:.2f} vs {ri_b:.2f}, yaw-rate loss {100 * l_a:.0f} vs {100 * l_b:.0f} %)")
                if ri_a < ri_b:
                    why["lower_ri"] += 1
                elif l_a < l_b:
                    why["less_loss"] += 1
                else:
                    why["neither"] += 1
                    why["neither_ri"] = max(why["neither_ri"], ri_a - ri_b)
                    why["neither_loss"] = max(why["neither_loss"], l_a - l_b)
            m["better_than_rsc"], m["not_better_than_rsc"], m["not_better_why"] = better, worse, why
        out[lab] = m
    return out


def plant_families(plants) -> dict[str, list[str]]:
    """The matrix's plants in two witnesses: our plant's variants (one model family, the one the
    controller's model and ``rsc``'s tuning come from) and the independent plants (CommonRoad's
    multibody cars), so that a median over the matrix, most of whose cells are our plant's, can
    be read for each."""
    ours = set(our_plants())
    return {"our plant's variants": [p for p in plants if p in ours],
            "the independent plants": [p for p in plants if p not in ours]}


def _families_of(rows: list[dict]) -> dict[str, set]:
    """:func:`plant_families` of the rows' plants, the groups with none left out."""
    fams = plant_families(list(dict.fromkeys(r["plant"] for r in rows)))
    return {f: set(ps) for f, ps in fams.items() if ps}


def targets_by_family(rows: list[dict]) -> dict[str, dict]:
    """:func:`targets` over each of :func:`plant_families`' groups (those with rows)."""
    return {f: targets([r for r in rows if r["plant"] in ps]) for f, ps in _families_of(rows).items()}


def _targets_by_family(rows: list[dict]) -> list[str]:
    fam = {f: tg for f, tg in targets_by_family(rows).items() if tg}
    if len(fam) < 2:
        return []
    names = {f: ", ".join(sorted(ps)) for f, ps in _families_of(rows).items()}
    counts = {f: max(m["cells"] for m in tg.values()) for f, tg in fam.items()}
    lines = ["", "The same figures for each witness (" + "; ".join(f"{f}: {names[f]}" for f in fam) + "): of the "
             f"{sum(counts.values())} cells where the uncontrolled car lifts a wheel, "
             + " and ".join(f"{n} on {f}" for f, n in counts.items()) + ".", "",
             "| controller | " + " | ".join(f"{f}: cells | peak RI median (min–max) | within ± 0.10 | yaw-rate loss median | "
                                           "better than rsc" for f in fam) + " |",
             "|---|" + "---|---|---|---|---|" * len(fam)]
    labs = list(dict.fromkeys(lab for tg in fam.values() for lab in tg))
    for lab in labs:
        cells = []
        for tg in fam.values():
            m = tg.get(lab)
            if m is None:
                cells.append("— | — | — | — | —")
                continue
            vs = f"{m['better_than_rsc']}/{m['cells']}" if "better_than_rsc" in m else "—"
            cells.append(f"{m['cells']} | {m['ri_median']:.3f} ({m['ri_min']:.2f}–{m['ri_max']:.2f}) | "
                         f"{m['ri_within_0.10']} | {100 * m['yaw_loss_median']:.0f} % | {vs}")
        lines.append(f"| {lab} | " + " | ".join(cells) + " |")
    return lines


def _cell_name(r: dict) -> str:
    return f"{r['plant']} {r['maneuver']} {r['speed_mph']:g} mph"


def markdown(res: dict, command: str) -> str:
    lines = ["# Validation matrix", "", f"Made by `{command}`. Sensors: " + ", ".join(f"`{x}`" for x in res.get("sensors", [SENSORS]))
             + " (the first for every controller, the others for the default). Each plant's SWA_0.3g from its own SISM at 50 mph; "
             "controller model: the nominal Equinox for our plant's variants, the published numbers for CommonRoad's "
             "vehicles. A cell fails on a spin (peak sideslip > 10° or facing back), and where the uncontrolled car lifts "
             "a wheel, on a roll-over or a two-inch lift.", "",
             f"Overall (the default controller): **{'pass' if res['pass'] else 'FAIL'}**"
             + (f" — failed: {', '.join(res['failed'])}" if res["failed"] else ""), "",
             "Failed cells per controller: " + ", ".join(f"{c} {n}" for c, n in res["fails_by_controller"].items())
             + f" (of {sum(1 for r in res['cells'] if r['controller'] == 'default' and r.get('sensors', SENSORS) == SENSORS and r.get('model', 'derived') == 'derived')} each).", "",
             "Roll estimate, controller on, estimator in the loop (targets: "
             + ", ".join(f"`{k}` ≤ {a:g}° RMS and ≤ {b:g}° max" for k, (a, b) in ESTIMATE_TARGETS.items()) + "): "
             + (f"{len(res.get('estimate_misses', []))} cells outside — " + "; ".join(res["estimate_misses"])
                if res.get("estimate_misses") else "every cell within its target") + ".", "",
             "| controller | cells | failed | spins | 2-inch lifts | a wheel lifted | largest peak β ° | "
             f"RI > {RI_MAX + 0.10:.2f} where off lifts | > linear + 0.02 where linear holds | worst estimate RMS ° | worst estimate max ° |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c, m in summary(res["cells"]).items():
        above = "—" if m["above_linear_0.02"] is None else str(m["above_linear_0.02"])
        lines.append(f"| {c} | {m['cells']} | {m['failed']} | {m['spins']} | {m['two_inch_lifts']} | {m['wheel_lifted']} | "
                     f"{m['peak_sideslip_deg']:.1f} | {m['ri_above_ri_max_0.10']} | {above} | "
                     f"{m['est_rms_worst_deg']:.2f} ({m['est_rms_worst_cell']}) | {m['est_max_worst_deg']:.2f} ({m['est_max_worst_cell']}) |")
    tg = targets(res["cells"])
    if tg:
        lines += ["", f"Where the uncontrolled car lifts a wheel (targets: peak true RI within RI_max ± 0.10 = "
                  f"[{RI_MAX - 0.10:.2f}, {RI_MAX + 0.10:.2f}], median within 0.05 of {RI_MAX:.2f}; yaw-rate loss median "
                  "≤ 25 %; better than `rsc` in ≥ 90 % of the cells: a lower peak RI at no more yaw-rate loss, or less "
                  "yaw-rate loss at no higher RI, or a pass where `rsc` fails). Yaw-rate loss: 1 − peak |r| / the uncontrolled run's, over the run, and "
                  "up to the moment the uncontrolled car first lifts a wheel (> 1 mm); path deviation: the largest distance "
                  f"from the uncontrolled run's path (its points every {1000 * TRACE_DT:g} ms: up to 0.13 m high where the "
                  "paths nearly coincide) up to that moment.", "",
                  "| controller | cells | peak RI median (min–max) | within ± 0.10 | yaw-rate loss median (max) | "
                  "yaw-rate loss to the lift | path deviation to the lift, median (max) m | exit mph median | better than rsc | "
                  "where not: lower RI at more loss / less loss at higher RI / neither (by at most) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for lab, m in tg.items():
            vs = (f"{m['better_than_rsc']}/{m['cells']}" if "better_than_rsc" in m else "—")
            w = m.get("not_better_why")
            vs += (f" | {w['lower_ri']} / {w['less_loss']} / {w['neither']}"
                   + (f" (RI +{w['neither_ri']:.3f}, {100 * w['neither_loss']:.0f} points)" if w["neither"] else "")
                   if w else " | —")
            lines.append(f"| {lab} | {m['cells']} | {m['ri_median']:.3f} ({m['ri_min']:.2f}–{m['ri_max']:.2f}) | "
                         f"{m['ri_within_0.10']} | {100 * m['yaw_loss_median']:.0f} % ({100 * m['yaw_loss_max']:.0f} %) | "
                         f"{100 * m['yaw_loss_to_lift_median']:.0f} % | {m['path_dev_median_m']:.2f} ({m['path_dev_max_m']:.2f}) | "
                         f"{m['exit_mph_median']:.1f} | {vs} |")
        worse = tg.get("default", {}).get("not_better_than_rsc")
        if worse:
            lines += ["", "Where the default is not better than `rsc`: " + "; ".join(worse) + "."]
        lines += _targets_by_family(res["cells"])
    lines += ["", "![peak true RI per cell and controller](validation_grid.png)", "",
              "![peak true RI against yaw-rate loss where the uncontrolled car lifts a wheel](validation_scatter.png)", ""]
    if res.get("fitted_models"):
        fields = list(dict.fromkeys(k for f in res["fitted_models"].values() for k in f["fields"]))
        lines += ["Fitted controller models (`default [fitted]`: each plant's own test logs — "
                  + ", ".join(f"{k} {'left' if d > 0 else 'right'}" for k, d in FIT_LOGS)
                  + ", `rt` sensors — fitted from the derived model): derived → fitted.", "",
                  "| plant | " + " | ".join(fields) + " | held |", "|---|" + "---|" * (len(fields) + 1)]
        for p, f in res["fitted_models"].items():
            cellv = [f"{f['fields'][k][0]:.4g} → {f['fields'][k][1]:.4g}" if k in f["fields"] else "—" for k in fields]
            lines.append(f"| {p} | " + " | ".join(cellv) + f" | {', '.join(f['held']) or '—'} |")
        lines.append("")
        curves = {p: f["tyre_curve"] for p, f in res["fitted_models"].items() if f.get("tyre_curve")}
        if curves and any(r.get("model") == "curve" for r in res["cells"]):
            lines += ["Tyre curves (`default [curve]`: the fitted model with the brush tyre on each axle's curve from "
                      "the SISM log, the disturbance estimate and each axle's RI bound, `Identification.curve_changes`; "
                      "reach below 0.8: μ "
                      "extrapolated):", "",
                      "| plant | front C [N/rad] | front μ | front reach | rear C [N/rad] | rear μ | rear reach |",
                      "|---|---|---|---|---|---|---|"]
            lines += [f"| {p} | " + " | ".join(f"{c[a]['c']:.4g} | {c[a]['mu']:.3f} | {c[a]['reach']:.2f}"
                                               for a in ("front", "rear")) + " |" for p, c in curves.items()]
            lines.append("")
    plants = list(dict.fromkeys(r["plant"] for r in res["cells"]))
    for p in plants:
        lines += [f"## {p} (SWA_0.3g {res['swa_03g_deg'][p]:.2f}°)", "",
                  "| maneuver | mph | controller | peak RI | RI_max − RI | 2-inch lift | lifted s | peak roll ° | peak β ° | yaw-rate loss | to the lift | path dev. m | exit mph | ended | pass | RI − linear | estimate RMS / max ° |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in res["cells"]:
            if r["plant"] != p:
                continue
            if "error" in r:
                lines.append(f"| {r['maneuver']} | {r['speed_mph']:g} | {_lab(r)} | error: {r['error']} |||||||||||||")
                continue
            ps = "—" if r["pass"] is None else ("yes" if r["pass"] else "**no**")
            dl = r.get("ri_minus_linear", float("nan"))
            dl = f"{dl:+.3f}" if r["controller"] in ("brush", "default") and math.isfinite(dl) else ""
            loss = "" if not math.isfinite(r["yaw_rate_loss"]) else f"{100 * r['yaw_rate_loss']:.0f} %"
            ll, pd = r.get("yaw_rate_loss_to_lift"), r.get("path_deviation_to_lift_m")
            ll = f"{100 * ll:.0f} %" if ll is not None else ""
            pd = f"{pd:.2f}" if pd is not None else ""
            est = (f"{r['est_rms_deg']:.2f} / {r['est_max_deg']:.2f}" + (" **miss**" if r.get("estimate_within_target") is False else "")
                   if math.isfinite(r.get("est_rms_deg", float("nan"))) else "")
            margin = "" if r["controller"] == "off" else f"{RI_MAX - r['peak_abs_ri_true']:+.3f}"
            lines.append(f"| {r['maneuver']} | {r['speed_mph']:g} | {_lab(r)} | {r['peak_abs_ri_true']:.3f} | {margin} | "
                         f"{'yes' if r['two_inch_lift'] else 'no'} | {r['lifted_wheel_s']:.2f} | {r['peak_abs_roll_deg']:.1f} | "
                         f"{r['peak_abs_sideslip_deg']:.1f} | {loss} | {ll} | {pd} | {r['exit_speed_mph']:.1f} | {r['ended'] or '—'} | {ps} | {dl} | {est} |")
        lines.append("")
    return "\n".join(lines) + "\n"
