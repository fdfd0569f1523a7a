"""The closed loop of paper Fig. 3: sensors → estimator at the IMU rate → MPC every T_s (with the
estimated roll angle) → torque adjustments added to the driver's request → plant.

``simulate`` runs one maneuver and returns a :class:`~rollmpc.loop.result.RunResult`.
"""
from __future__ import annotations

import math
import time

import numpy as np

from rollmpc import _core
from rollmpc.params import EstimatorTuning, MpcTuning
from rollmpc.plants import PlantSpec
from rollmpc.plants.ours.params import PlantParams
from rollmpc.loop.result import RunResult
from rollmpc.loop.actuators import (BrakeActuator, BrakeDynamics, SlipControl, SlipModulator, brakes_for_roll,
                                    check_realisable, split)
from rollmpc.loop.faults import Faults
from rollmpc.loop.record import Recorder, eq16  # noqa: F401  (eq16: this module's name for it)
from rollmpc.loop.sensors import SensorParams, Sensors

# the actuator path's default: a car's ABS / traction control (docs/theory.md §11)
DEFAULT_SLIP_CONTROL = SlipControl()
# a GPS/INS velocity later than this (latency plus half a sample) reaches the MPC through the
# estimator's lateral-velocity observer (RollEstimator.v_hat: the IMU bridges its samples), a
# prompter one as it is; `rt` (100 Hz, 3.5 ms: 8.5 ms) as it is, `consumer` (10 Hz, 0.1 s: 0.15 s)
# through v_hat — the raw one, 0.15 s late in a 1.3 Hz maneuver, set up a roll oscillation that
# lifted the Ford Escort two inches (docs/theory.md, "Roll estimate on a car unlike its model")
LATE_VELOCITY = 0.02   # s

def simulate(maneuver, plant_params: PlantParams | None = None, controller: bool = True,
             mpc_tuning: MpcTuning | None = None, estimator_tuning: EstimatorTuning | None = None,
             sensor_params: SensorParams | None = None, seed: int = 0, dt: float = 0.001,
             use_estimate: bool = True, progress=None, controller_model=None, faults=(), plant=None,
             brake_dynamics: BrakeDynamics | None = None,
             slip_control: SlipControl | None = DEFAULT_SLIP_CONTROL, rsc=None) -> RunResult:
    """Run ``maneuver`` (an object with ``speed``, ``duration`` and ``inputs(t, dt, truth)``).

    The controller's model comes from the plant by ``PlantParams.prediction_params()`` unless
    ``controller_model`` (a VehicleParams) is given, e.g. the nominal model of an uncertain plant. With
    ``use_estimate`` False the MPC is fed the true roll angle (for comparisons). ``progress`` is
    called with the fraction done, now and then. ``faults`` (see :mod:`rollmpc.loop.faults`) are
    applied in their time windows; the estimator and the MPC always run in their tolerant
    (never-raising) mode. ``plant`` is a plant spec (:mod:`rollmpc.plants`): our
    :class:`PlantParams` or the CommonRoad adapter's ``CommonRoadVehicle``; it replaces
    ``plant_params``. The controller's torques reach the plant through its actuator layout
    (``mpc_tuning.actuators``, :mod:`rollmpc.loop.actuators`): motors through the plant's motor lag,
    brakes through ``brake_dynamics`` (default: a production ESC hydraulic unit), and each wheel's
    torque through the car's wheel-slip control ``slip_control`` (ABS / traction control on its
    slip, :class:`rollmpc.loop.actuators.SlipControl`; default ``SlipControl()``, as every current car
    has; None: none, the bare plant; a plant whose ``truth()`` has no ``kappa`` runs without it).
    ``rsc`` (a :class:`rollmpc.loop.rsc.RscParams`) runs the production-style roll stability control
    in the MPC's place when ``controller`` is True: the same estimator, sensors and brake path
    (the ``"brakes"`` layout: the driver's torque on the motors, the controller's on the brakes).
    """
    if plant is not None and plant_params is not None:
        raise ValueError("give plant or plant_params, not both")
    pp = plant or plant_params or PlantParams.paper_equinox()
    if not isinstance(pp, PlantSpec):
        raise TypeError(f"plant must be a plant spec (PlantParams, CommonRoadVehicle), got {type(pp).__name__}")
    tune = mpc_tuning or MpcTuning.paper_simulation()
    est_tune = estimator_tuning or EstimatorTuning.paper_simulation()
    sp = sensor_params or SensorParams()
    veh = controller_model or pp.prediction_params()
    plant = pp.build(maneuver.speed, dt)
    sensors = Sensors(sp, seed)
    est = _core.RollEstimator(veh, est_tune)
    from rollmpc.loop.rsc import Rsc, RscParams
    if rsc is not None and not isinstance(rsc, RscParams):
        raise TypeError(f"rsc must be an RscParams or None, got {type(rsc).__name__}")
    baseline = Rsc(rsc) if controller and rsc is not None else None
    mpc = _core.RolloverMpc(veh, tune) if controller and baseline is None else None
    # a solver that fails: the interior points with one iteration (the active set's hot start
    # may finish without a step), clarabel as their fallback capped alike
    faulty = Faults(faults)
    mpc_fail = _core.RolloverMpc(veh, tune.replace(max_iter=1, solver="dense")) if controller and faulty.any_qp_failure \
        else None
    limits_now = None
    n = int(round(maneuver.duration / dt))
    mpc_every = max(1, int(round(tune.ts / dt)))
    rec = Recorder(n)
    layout = ("brakes" if baseline is not None else tune.actuators) if controller else "in_wheel_awd"
    rsc_every = max(1, int(round(rsc.period / dt))) if baseline is not None else 0
    drive_scale = 1.0
    if controller:
        check_realisable(layout, pp)
    brakes = BrakeActuator(brake_dynamics or BrakeDynamics(), dt)
    roll_brakes = brakes_for_roll(layout)
    if slip_control is not None and not isinstance(slip_control, SlipControl):
        raise TypeError(f"slip_control must be a SlipControl or None, got {type(slip_control).__name__}")
    mpc_t, mpc_dt, mpc_iter, mpc_status, mpc_in = [], [], [], [], []
    truth = plant.truth()
    # a plant that reports no wheel slip (``truth()`` without "kappa", e.g. one with its own
    # wheel-slip control or none) runs without ours (rollmpc.plants)
    slip = SlipModulator(slip_control, dt) if slip_control is not None and "kappa" in truth else None
    meas = sensors.imu(truth)
    gps = sensors.gps(truth)
    good_gps = gps
    t_last_imu = 0.0
    # the extension's calls in this loop take every argument by position: pyo3 matches keyword
    # names as strings, which costs about as much as the binding's conversions (`python
    # benches/python_step.py --call-forms`); road_bank 0.0 and brake_torque None are the
    # defaults, strict=False the control loop's mode
    est.update(1.0 / sp.imu_rate_hz, meas["roll_rate"], meas["a_y"], meas["yaw_rate"], gps["u"], gps["v"],
               gps["u_dot"], gps["v_dot"], 0.0, False)
    adj = np.zeros(4)
    late_velocity = sp.gps_latency + 0.5 / sp.gps_rate_hz > LATE_VELOCITY
    out = None
    k_done = 0
    for k in range(n):
        t = plant.t
        hw, drive = maneuver.inputs(t, dt, truth)
        drv = np.full(4, drive)
        # the motors' limits: the first active actuator fault's, or the healthy motors'
        lim = faulty.motor_limits(t, pp.t_min, pp.t_max)
        if lim != limits_now:
            plant_lim, told = lim if lim is not None else (([pp.t_min] * 4, [pp.t_max] * 4),) * 2
            plant.set_motor_limits(*plant_lim)
            if mpc is not None:
                mpc.set_motor_limits(*told)
            limits_now = lim
        # sensors at their own rates (rollmpc.loop.sensors), through the faults; the estimator
        # at the IMU's rate
        sensors.observe(truth)
        if sensors.gps_due(t):
            gps = faulty.gps(t, sensors.gps(truth))
            if all(math.isfinite(x) for x in gps.values()):
                good_gps = gps
        if sensors.imu_due(t):
            sample = faulty.imu(t, sensors.imu(truth))
            if sample is not None:
                meas = sample
                est.update(max(t - t_last_imu, 1e-6) if k else 1.0 / sp.imu_rate_hz, meas["roll_rate"], meas["a_y"],
                           meas["yaw_rate"], gps["u"], gps["v"], gps["u_dot"], gps["v_dot"], 0.0, False)
                t_last_imu = t
        # the MPC every T_s, on the estimated roll (Fig. 3)
        if mpc is not None and k % mpc_every == 0 and not faulty.skip_mpc(t):
            roll_in = est.roll if use_estimate else truth["roll"]
            # GPS lost: the last good velocities (documented in rollmpc.loop.faults)
            step_in = (good_gps["u"], est.v_hat if late_velocity else good_gps["v"], meas["yaw_rate"], roll_in, meas["roll_rate"],
                       hw / pp.steering_ratio)
            ctl = mpc_fail if mpc_fail is not None and faulty.force_qp_failure(t) else mpc
            t0 = time.perf_counter()
            out = ctl.step(*step_in, drv, None, False, meas["a_y"] if tune.estimate_friction else None,
                           meas["a_x"] if tune.uses_longitudinal_accel else None)
            mpc_in.append((*step_in, *drv))
            mpc_dt.append(time.perf_counter() - t0)
            mpc_t.append(t)
            mpc_iter.append(out.iterations)
            mpc_status.append(out.status)
            adj = out.torque_adjustment
        if baseline is not None:
            if k % rsc_every == 0:
                adj, drive_scale = baseline.step(est.roll if use_estimate else truth["roll"], meas["roll_rate"],
                                                 meas["a_y"], rsc_every * dt)
            # the engine's (the motors') torque cut while the baseline brakes
            drv = drv * drive_scale
        # the driver's torque plus the adjustment, through the layout's motors and brakes and
        # the car's slip control (rollmpc.loop.actuators)
        motor_min = limits_now[0][0] if limits_now is not None else [pp.t_min] * 4
        motor_max = limits_now[0][1] if limits_now is not None else [pp.t_max] * 4
        # the adjustment was solved for the driver's torque at the last MPC step: the driver's
        # torque since then may take the sum past what the motors give (the driver's own passes)
        cmd = np.minimum(drv + adj, np.maximum(motor_max, drv))
        motor_cmd, brake_cmd = split(layout, drv, cmd, motor_min, veh.brake_max)
        brake_now = brakes.step(brake_cmd)
        if slip is not None:
            motor_cmd, brake_now = slip.step(truth["kappa"], motor_cmd, brake_now, (adj < 0.0) & (brake_now < 0.0) & roll_brakes)
        plant.set_inputs(hw, motor_cmd, brake_now)
        rec.step(k, t=t, hw=hw, steering_ratio=pp.steering_ratio, truth=truth, est=est, meas=meas, gps=gps, veh=veh,
                 out=out, cmd=cmd, adj=adj, drv=drv, brake=brake_now, motor=motor_cmd)
        plant.step()
        truth = plant.truth()
        k_done = k + 1
        if progress is not None and k % 500 == 0:
            progress(k / n)
        if plant.finished:
            break
    return RunResult(
        maneuver=getattr(maneuver, "name", type(maneuver).__name__), controller=controller,
        speed_entry=maneuver.speed, rolled_over=plant.rolled_over, ri_max=tune.ri_max if controller else float("nan"),
        **rec.arrays(k_done),
        mpc_t=np.array(mpc_t), mpc_step_s=np.array(mpc_dt), mpc_iterations=np.array(mpc_iter, dtype=int),
        mpc_status=np.array(mpc_status, dtype=object),
        mpc_inputs=np.array(mpc_in, dtype=float).reshape(-1, 10),
        plant=pp.name, ended=plant.finished or "", sensors=sp.name,
        setup={"maneuver": _fields(maneuver), "plant": {"kind": type(pp).__name__, **_fields(pp)},
               "controller_model": _fields(veh), "mpc": _fields(tune) if controller else None,
               "estimator": _fields(est_tune), "sensors": _fields(sp), "seed": seed, "dt_s": dt,
               "use_estimate": use_estimate, "faults": [_fields(f) for f in faults],
               "brake_dynamics": _fields(brake_dynamics or BrakeDynamics()),
               "rsc": _fields(rsc) if baseline is not None else None,
               "slip_control": _fields(slip_control) if slip is not None else None},
    )


def _fields(obj) -> dict:
    """A parameter object's fields as plain values (nested dataclasses as dicts), for run.json."""
    import dataclasses
    if not dataclasses.is_dataclass(obj):
        return {"type": type(obj).__name__}
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            v = _fields(v)
        elif isinstance(v, (np.floating, np.integer)):
            v = v.item()
        elif not isinstance(v, (int, float, str, bool, type(None), dict, list, tuple)):
            v = repr(v)
        out[f.name] = v
    return out
