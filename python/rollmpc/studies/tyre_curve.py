"""Each axle's lateral force curve as a car shows it in a quasi-steady test, and the brush curve
through it (docs/theory.md §11, "With the car's own tyre curve").

In a slowly increasing steer (SISM) the car is in a steady turn at every moment, so the whole
car's balance gives each axle's lateral force, F_f + F_r = m·a and L_f·F_f − L_r·F_r = I_z·ṙ (a
the lateral acceleration of the C.G. in the road plane, u·r + v̇), against the axle's kinematic
slip angle α_f = δ − atan((v + L_f·r)/u), α_r = −atan((v − L_r·r)/u). Through those points the
prediction model's brush (Fiala) axle curve (rollcore's ``tyre::brush``: initial slope C, peak
μ·F_z at the static axle load F_z, saturated from α_sl = 3·μ·F_z/C) is fitted by least squares.
``reach`` = the largest |α| over α_sl says how far up the curve the test went: near 1 the peak is
measured, well below it μ is an extrapolation of the curve's bend.

The car's truth (`tools/axle_curve.py`) and a measured log (:func:`rollmpc.studies.identify.tyre_curve`)
take the same path through :func:`fit_axles`.
"""
from __future__ import annotations

import numpy as np

from rollmpc.units import G

AXLES = ("front", "rear")


def brush(c: float, f_max: float, alpha):
    """The brush axle force [N] at slip angles alpha [rad] for initial slope c [N/rad] and peak
    f_max [N] (rollcore's ``tyre::brush``, vectorised)."""
    a = np.asarray(alpha, dtype=float)
    a_sl = 3.0 * f_max / c
    x = np.minimum(np.abs(a), a_sl)
    f = c * x * (1.0 - x / a_sl + x ** 2 / (3.0 * a_sl ** 2))
    return np.sign(a) * np.where(np.abs(a) < a_sl, f, f_max)


def fit_brush(alpha, force, f_z: float, c0: float) -> dict:
    """The brush curve through (alpha [rad], force [N]) at axle load f_z [N], started from slope
    c0 [N/rad] and μ 1: {"c" [N/rad], "mu", "rms" (the residual's RMS over f_z), "reach" (the
    largest |alpha| over α_sl), "peak_ratio" (the largest |force| over f_z)}."""
    from scipy.optimize import least_squares
    alpha, force = np.asarray(alpha, float), np.asarray(force, float)
    fit = least_squares(lambda p: (brush(p[0] * c0, p[1] * f_z, alpha) - force) / f_z, [1.0, 1.0],
                        bounds=([0.2, 0.2], [5.0, 3.0]))
    c, mu = float(fit.x[0] * c0), float(fit.x[1])
    return {"c": c, "mu": mu, "rms": float(np.sqrt(np.mean(fit.fun ** 2))),
            "reach": float(np.max(np.abs(alpha)) / (3.0 * mu * f_z / c)), "peak_ratio": float(np.max(np.abs(force)) / f_z)}


def kinematic_slip(model, u, v, yaw_rate, delta):
    """Each axle's kinematic slip angle [rad], the prediction model's (α_f = δ − atan((v + L_f·r)/u),
    α_r = −atan((v − L_r·r)/u)), from the car's u, v [m/s], yaw rate [rad/s] and road-wheel steer
    [rad] (numbers or arrays) and the model's L_f, L_r: (α_f, α_r)."""
    return delta - np.arctan((v + model.l_f * yaw_rate) / u), -np.arctan((v - model.l_r * yaw_rate) / u)


def axle_points(model, u, v, yaw_rate, yaw_accel, delta, a_lat) -> dict:
    """Each axle's (slip angle [rad], lateral force [N]) per sample from the car's signals
    (arrays [m/s], [m/s], [rad/s], [rad/s²], road-wheel steer [rad], [m/s²]) and the model's m,
    L_f, L_r, I_z (a VehicleParams): {"front": (alpha, force), "rear": (alpha, force)}."""
    m, l_f, l_r, i_z = model.m, model.l_f, model.l_r, model.i_z
    wb = l_f + l_r
    f_f = (m * a_lat * l_r + i_z * yaw_accel) / wb
    f_r = (m * a_lat * l_f - i_z * yaw_accel) / wb
    a_f, a_r = kinematic_slip(model, u, v, yaw_rate, delta)
    return {"front": (a_f, f_f), "rear": (a_r, f_r)}


def static_axle_loads(model) -> tuple[float, float]:
    """(front, rear) static axle loads [N] of the model."""
    wb = model.l_f + model.l_r
    return model.m * G * model.l_r / wb, model.m * G * model.l_f / wb


def fit_axles(model, points: dict, keep) -> dict:
    """:func:`fit_brush` per axle over the samples ``keep`` (a boolean mask) of
    :func:`axle_points`' ``points``, slip angles below 1 mrad left out (their force is the
    balance's noise): {"front": fit, "rear": fit}."""
    out = {}
    for axle, f_z, c0 in zip(AXLES, static_axle_loads(model), (model.c_alpha_f, model.c_alpha_r)):
        a, f = points[axle]
        sel = keep & (np.abs(a) > 1e-3)
        out[axle] = fit_brush(a[sel], f[sel], f_z, c0)
    return out


def curve_model(model, curves: dict):
    """The controller on the car's own curve: (``model`` with C_αf, C_αr the fitted slopes, the
    MpcTuning changes of the brush on it: ``tyre_model`` "brush", ``mu`` the two axles' mean)."""
    return (model.replace(c_alpha_f=curves["front"]["c"], c_alpha_r=curves["rear"]["c"]),
            {"tyre_model": "brush", "mu": 0.5 * (curves["front"]["mu"] + curves["rear"]["mu"])})
