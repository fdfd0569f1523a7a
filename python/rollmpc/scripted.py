"""A scripted closed loop on the prediction model itself (linear tyres, constant speed).

Stand-in used by ``rollmpc demo`` until the nonlinear plant exists: the state is propagated with
the discrete model of eq. 17 re-linearised each sample, the slip angles recomputed from (v, r, δ)
(eq. 13). It shows the controller working on its own model; it says nothing about a real car.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from .params import MpcTuning, VehicleParams

MPH = 0.44704  # m/s per mph
DEG = np.pi / 180.0


@dataclass(frozen=True)
class ScriptedRun:
    """Time series of a scripted run; angles in rad, torques in N·m."""

    t_s: np.ndarray
    steer_rad: np.ndarray
    yaw_rate_rad_s: np.ndarray
    roll_rad: np.ndarray
    ri_model: np.ndarray
    torque_adjustment_nm: np.ndarray
    status: list
    step_time_s: np.ndarray


def fishhook_handwheel_deg(t: np.ndarray, peak_deg: float = 173.1, rate_deg_s: float = 720.0,
                           dwell_s: float = 0.6, hold_s: float = 3.0) -> np.ndarray:
    """Fishhook handwheel angle with a fixed dwell (the roll-rate-triggered dwell needs the plant)."""
    t1 = peak_deg / rate_deg_s
    t2 = t1 + dwell_s
    t3 = t2 + 2.0 * t1
    t4 = t3 + hold_s
    out = np.where(t < t1, rate_deg_s * t, peak_deg)
    out = np.where((t >= t2) & (t < t3), peak_deg - rate_deg_s * (t - t2), out)
    out = np.where((t >= t3) & (t < t4), -peak_deg, out)
    return np.where(t >= t4, np.minimum(-peak_deg + rate_deg_s * (t - t4), 0.0), out)


def run(controller: bool, speed_mph: float = 50.0, steering_ratio: float = 16.0,
        duration_s: float = 4.0, vehicle: VehicleParams | None = None,
        tuning: MpcTuning | None = None) -> ScriptedRun:
    veh = vehicle or VehicleParams.paper_equinox()
    tune = tuning or MpcTuning.paper_simulation()
    mpc = _core.RolloverMpc(veh, tune)
    u = speed_mph * MPH
    n = int(round(duration_s / tune.ts))
    t = np.arange(n) * tune.ts
    steer = fishhook_handwheel_deg(t) * DEG / steering_ratio
    r = v = phi = phid = 0.0
    rec = {k: np.zeros(n) for k in ("r", "phi", "ri", "dt")}
    adj = np.zeros((n, 4))
    status = []
    drv = np.zeros(4)
    for k in range(n):
        torque = drv
        if controller:
            out = mpc.step(u, v, r, phi, phid, steer[k], drv)
            torque = out.torque
            adj[k] = out.torque_adjustment
            status.append(out.status)
            rec["dt"][k] = out.solve_time_s
        a_d, b_d, c = _core.prediction_model(veh, u, v, r, steer[k], tune.ts)
        x = _core.initial_state(veh, u, v, r, phi, phid, steer[k])
        rec["r"][k], rec["phi"][k], rec["ri"][k] = r, phi, float(c[0] @ x)
        x = a_d @ x + b_d @ np.append(torque, 0.0)
        r, v, phid, phi = x[0], x[1], x[4], x[5]
    return ScriptedRun(t, steer, rec["r"], rec["phi"], rec["ri"], adj, status, rec["dt"])
