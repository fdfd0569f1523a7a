"""The run's channels, recorded one plant step at a time into arrays allocated for the whole
run (the state the step's inputs act on), and handed to :class:`~rollmpc.loop.result.RunResult`."""
from __future__ import annotations

import math

import numpy as np

from rollmpc.units import G

#: channels with one value a step
SCALARS = (
    "t", "handwheel", "delta", "u", "v", "yaw_rate", "roll", "roll_rate", "phi", "theta",
    "roll_est", "a_x", "a_y", "a_y_meas", "ri_true", "ri_eq16", "ri_predicted", "sideslip",
    "x", "y", "psi", "slack", "est_degraded", "gamma2", "eta2", "u_meas", "v_meas", "u_dot_meas", "v_dot_meas",
    "yaw_rate_meas", "roll_rate_meas")
#: channels with one value per wheel (fl, fr, rl, rr) a step
PER_WHEEL = ("fz", "lift", "torque_cmd", "adjustment", "driver_torque", "brake", "motor")
#: the plant's truth recorded as it is
_TRUTH = ("u", "v", "yaw_rate", "roll", "roll_rate", "phi", "theta", "a_x", "a_y", "sideslip", "x", "y", "psi")


def eq16(veh, roll: float, a_y: float) -> float:
    """RI approximation of eq. 16 from a roll angle [rad] and a roll-corrected a_y [m/s²]."""
    k = 2.0 * veh.h_r / veh.l_s
    return k * math.sin(roll) + k / G * a_y * math.cos(roll)


class Recorder:
    """NaN-filled arrays for ``n`` steps; :meth:`step` writes step k, :meth:`arrays` the first k."""

    def __init__(self, n: int):
        self.ch = {k: np.full(n, np.nan) for k in SCALARS}
        self.four = {k: np.full((n, 4), np.nan) for k in PER_WHEEL}

    def step(self, k, *, t, hw, steering_ratio, truth, est, meas, gps, veh, out, cmd, adj, drv, brake, motor) -> None:
        ch, four = self.ch, self.four
        ch["t"][k], ch["handwheel"][k], ch["delta"][k] = t, hw, hw / steering_ratio
        for key in _TRUTH:
            ch[key][k] = truth[key]
        ch["roll_est"][k] = est.roll
        ch["gamma2"][k] = est.gamma2
        ch["eta2"][k] = est.eta2_now
        ch["est_degraded"][k] = len(est.degraded) > 0
        ch["a_y_meas"][k] = meas["a_y"]
        ch["yaw_rate_meas"][k], ch["roll_rate_meas"][k] = meas["yaw_rate"], meas["roll_rate"]
        ch["u_meas"][k], ch["v_meas"][k] = gps["u"], gps["v"]
        ch["u_dot_meas"][k], ch["v_dot_meas"][k] = gps["u_dot"], gps["v_dot"]
        ch["ri_true"][k] = truth["ri"]
        ch["ri_eq16"][k] = eq16(veh, truth["roll"], truth["a_y"])
        if out is not None:
            ch["ri_predicted"][k] = out.ri_predicted[0]
            ch["slack"][k] = out.slack
        four["fz"][k], four["lift"][k] = truth["fz"], truth["lift"]
        four["torque_cmd"][k], four["adjustment"][k], four["driver_torque"][k] = cmd, adj, drv
        four["brake"][k], four["motor"][k] = brake, motor

    def arrays(self, k_done: int) -> dict:
        """Every channel's first ``k_done`` steps, by name."""
        sl = slice(0, k_done)
        return {**{k: v[sl] for k, v in self.ch.items()}, **{k: v[sl] for k, v in self.four.items()}}
