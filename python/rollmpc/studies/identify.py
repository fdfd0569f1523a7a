"""Identification of the prediction model from test logs: what a user cannot measure directly.

From the IMU, GPS/INS and steer signals of SISM, sine-sweep and step-steer logs this fits the
cornering stiffnesses ``c_alpha_f``, ``c_alpha_r``, the roll stiffness and damping ``k_phi``,
``b_phi``, the C.G. height above the roll axis h_R (written as ``h_roll_axis = h_cg − h_R``) and
the roll inertia ``i_xx``; and ``l_s`` of eq. 16 where the log has the true RI (wheel-force
transducers). Everything else (mass, geometry, C.G. height, motor limits) comes from the base
vehicle: a spec sheet and a scale give them.

Method. The model is the controller's (docs/theory.md §4) in its small-angle form, with the log's
mean speed (the standard tests hold it; the spread is reported), and with the lateral and roll
equations coupled as in a car (the sprung mass's roll moves the C.G. sideways; the paper's model
leaves the coupling out):

    m·(v̇ + u·r) = F_f + F_r + m_s·h_R·φ̈,  I_z·ṙ = L_f·F_f − L_r·F_r,
    (I_xx + m_s·h_R²·(1 − m_s/m))·φ̈ = m_s·h_R·(F_f + F_r)/m + m_s·g·h_R·φ − k_φ·φ − b_φ·φ̇,
    F_f, F_r relaxing to C_αf·(δ − (v + L_f·r)/u) and −C_αr·(v − L_r·r)/u

and its outputs are what the sensors read: r and φ̇ (gyros), v (GPS/INS), and the accelerometer's
a_y = (F_f + F_r)/m + g·φ − h·φ̈ + x·ṙ at the mounting (h above the roll axis, x ahead of the C.G.).
``scipy.optimize.least_squares`` minimises the simulation error of these four signals over every
log (each signal scaled by its RMS), on the samples of the linear range (until |a_y| first passes
``AY_LIMIT``). 95 % intervals come from the Jacobian (σ²·(JᵀJ)⁻¹, σ² from the residuals; the
residuals are correlated in time, so they are optimistic). A parameter whose interval is wider
than ``MAX_REL_CI`` of its value, or that sits at a bound, is not determined by the logs: it is held
at the base value, listed under ``held``, and the rest refitted — never returned as if fitted.

The log: the CSV :meth:`rollmpc.loop.result.RunResult.to_csv` writes (the measured columns
``*_meas_*`` are used where present), or a user's own with at least the columns of
:data:`LOG_COLUMNS` (SI, the unit in the name): ``t_s, u_mps, v_mps, yaw_rate_radps,
roll_rate_radps, a_y_meas_mps2, delta_rad`` (road-wheel steer); optional ``ri_true`` (for l_s) and
``roll_rad`` (a measured roll, used with ``use_roll=True``).

The accelerometer's mounting: ``rollmpc testlog`` writes it (with the car it recorded) into the
log's ``<log>.run.json``; :func:`read_log` reads it from there, :func:`identify` uses it unless told
``imu=`` (a log without it: one warning naming the default, the roll axis). Logs recorded on
different cars, or with different mountings, are an error naming both.

Recording: :func:`record` runs an identification test on any plant (ours, the CommonRoad
vehicles, any :class:`rollmpc.plants.PlantSpec`) with its amplitude from the car's own SISM
(:func:`log_amplitude`: the handwheel angle of ``AY_TEST`` = 0.25 g), so every log stays in the
linear range whatever the car's tyres.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import warnings
from dataclasses import dataclass

import numpy as np

from rollmpc.params import VehicleParams

from rollmpc.units import G
AY_LIMIT = 0.4 * G        # m/s²: the linear range of the tyres the model assumes
MAX_REL_CI = 0.25         # an interval wider than ±25 % of the value: not determined
# Which parameter to hold when the logs leave a direction undetermined, among those in it: the one
# a user knows best without a test — I_xx first (a radius of gyration of 0.6–0.75 m is known to
# ±10 %), then h_R. (The roll equation alone gives three combinations of the four roll unknowns;
# the lateral equation's m_s·h_R·φ̈ term, which the accelerometer and the GPS/INS see, gives the
# fourth: with the logs of SISM and a sweep all are determined.)
HOLD_ORDER = ("i_xx", "h_r", "b_phi", "k_phi", "c_alpha_r", "c_alpha_f")
QUASI_STATIC = 2.0        # m/s³: |da_y/dt| below which (over 1 s) a sample counts as steady for l_s (SISM: 1.5)
RATE_HZ = 100.0           # the fit's sample rate (logs are resampled to it)
AY_TEST = 0.25 * G        # m/s²: the sweep's and the step's steady lateral acceleration (record): below
                          # AY_LIMIT with room for the step's overshoot and the sensors' g·sin φ
MIN_EXCITATION = 0.05 * G  # m/s²: a log whose |a_y| never passes this in its window says nothing
FITTED = ("c_alpha_f", "c_alpha_r", "k_phi", "b_phi", "h_r", "i_xx")

# quantity -> accepted columns, the first present is used (measured before true)
LOG_COLUMNS = {
    "t": ("t_s",),
    "u": ("u_meas_mps", "u_mps"),
    "v": ("v_meas_mps", "v_mps"),
    "yaw_rate": ("yaw_rate_meas_radps", "yaw_rate_radps"),
    "roll_rate": ("roll_rate_meas_radps", "roll_rate_radps"),
    "a_y": ("a_y_meas_mps2",),
    "steer": ("delta_rad",),
}
OPTIONAL_COLUMNS = {"ri": ("ri_true",), "roll": ("roll_rad",)}


@dataclass
class Log:
    """One test log resampled to :data:`RATE_HZ`, the fit window applied."""

    name: str
    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    yaw_rate: np.ndarray
    roll_rate: np.ndarray
    a_y: np.ndarray
    steer: np.ndarray
    ri: np.ndarray | None = None
    roll: np.ndarray | None = None
    # from the log's run.json where it has one: the accelerometer's (height above the roll axis,
    # distance ahead of the C.G.) [m] and the car it was recorded on (its setup's plant fields)
    imu: tuple | None = None
    car: dict | None = None
    # the resampled columns over the whole log, the fit window not applied (t from 0): the tyre
    # curve's points (tyre_curve) lie beyond the linear range the window keeps
    whole: dict | None = None


def read_log(path) -> Log:
    """A log file as a :class:`Log`; a missing column or a non-number is a ValueError naming it."""
    path = os.fspath(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise ValueError(f"log {path!r} does not exist") from None
    if len(rows) < 3:
        raise ValueError(f"log {path}: needs a header and at least two rows")
    header = [h.strip() for h in rows[0]]
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
    except ValueError as e:
        raise ValueError(f"log {path}: not all values are numbers ({e})") from None
    if data.shape[1] != len(header):
        raise ValueError(f"log {path}: {data.shape[1]} values per row for {len(header)} columns")

    def column(names, required=True):
        for n in names:
            if n in header:
                return data[:, header.index(n)]
        if required:
            raise ValueError(f"log {path}: missing column {names[-1]!r} (accepted: {', '.join(names)})")
        return None

    cols = {q: column(names) for q, names in LOG_COLUMNS.items()}
    cols.update({q: column(names, required=False) for q, names in OPTIONAL_COLUMNS.items()})
    t = cols["t"]
    if not np.all(np.diff(t) > 0):
        raise ValueError(f"log {path}: t_s must increase")
    for q, x in cols.items():
        if x is not None and not np.all(np.isfinite(x)):
            raise ValueError(f"log {path}: column for {q} has non-finite values")
    # resample to the fit's rate (the dynamics are below 3 Hz; the logs are 100 Hz–1 kHz)
    tr = np.arange(t[0], t[-1], 1.0 / RATE_HZ)
    res = {q: (np.interp(tr, t, x) if x is not None else None) for q, x in cols.items() if q != "t"}
    # the fit window: the linear range, up to the first |a_y| beyond AY_LIMIT
    over = np.nonzero(np.abs(res["a_y"]) > AY_LIMIT)[0]
    end = int(over[0]) if len(over) else len(tr)
    if end < 2 * RATE_HZ:
        raise ValueError(f"log {path}: less than 2 s in the linear range (|a_y| ≤ {AY_LIMIT:.2f} m/s²)")
    if np.min(res["u"][:end]) < 5.0:
        raise ValueError(f"log {path}: the model needs speed ≥ 5 m/s in the fit window")
    if np.max(np.abs(res["a_y"][:end])) < MIN_EXCITATION:
        raise ValueError(f"log {path}: no excitation (|a_y| never above {MIN_EXCITATION:.2f} m/s² in the fit window)")
    sl = slice(0, end)
    imu, car = _provenance(path)
    return Log(name=os.path.basename(path), t=tr[sl] - tr[0], imu=imu, car=car, whole={"t": tr - tr[0], **res},
               **{q: (x[sl] if x is not None else None) for q, x in res.items()})


def _provenance(path: str):
    """(mounting, car) from ``<log>.run.json`` beside the log (``rollmpc testlog`` writes it), or
    (None, None) without one; a file that is there but unreadable is an error naming it."""
    root, _ = os.path.splitext(path)
    meta = root + ".run.json"
    if not os.path.exists(meta):
        return None, None
    try:
        with open(meta) as fh:
            doc = json.load(fh)
        setup = next(iter(doc["runs"].values()))
        sens = setup["sensors"]
        return (float(sens["imu_height"]), float(sens["imu_x"])), setup.get("plant")
    except (OSError, ValueError, KeyError, TypeError, StopIteration) as e:
        raise ValueError(f"log {path}: its {os.path.basename(meta)} does not say the sensors' mounting ({e!r})") from None


def mounting(logs, imu=None, default=(0.0, 0.0)) -> tuple:
    """The accelerometer's (height above the roll axis, distance ahead of the C.G.) [m] for a fit
    of ``logs``: ``imu`` where given; else the logs' own (``Log.imu``), which must agree; a log
    without one: ``default`` with one warning naming it. Logs of different cars: a ValueError
    naming both."""
    cars = [(lg.name, lg.car) for lg in logs if lg.car is not None]
    for name, car in cars[1:]:
        if car != cars[0][1]:
            raise ValueError(f"logs of different cars mixed: {cars[0][0]} ({_car(cars[0][1])}) and {name} ({_car(car)})")
    if imu is not None:
        return tuple(float(x) for x in imu)
    known = [(lg.name, lg.imu) for lg in logs if lg.imu is not None]
    for name, m in known[1:]:
        if m != known[0][1]:
            raise ValueError(f"logs with different accelerometer mountings: {known[0][0]} {known[0][1]} and {name} {m} "
                             "(give imu= / --imu-height, --imu-x if one is wrong)")
    missing = [lg.name for lg in logs if lg.imu is None]
    if missing:
        if known:
            warnings.warn(f"log {missing[0]} says no accelerometer mounting: the other logs' {known[0][1]} m is used",
                          stacklevel=3)
            return known[0][1]
        warnings.warn(f"log {missing[0]} says no accelerometer mounting: {default[0]:g} m above the roll axis, "
                      f"{default[1]:g} m ahead of the C.G. assumed (give imu= or --imu-height, --imu-x)", stacklevel=3)
        return tuple(default)
    return known[0][1]


def _car(car: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in car.items() if k in ("kind", "vehicle", "m", "h_cg")) or "?"


def log_amplitude(plant, speed: float, a_y_target: float = AY_TEST, direction: int = 1) -> float:
    """The handwheel angle [rad] at which ``plant`` reaches |a_y| = ``a_y_target`` [m/s²] in its
    own SISM at ``speed`` [m/s] (the straight-line fit of SWA_0.3g, :func:`rollmpc.studies.maneuvers.sism_swa_at`,
    read at that level). A car the SISM cannot take to 0.375 g at that speed: ValueError."""
    from rollmpc.studies.maneuvers import Sism, sism_swa_at
    from rollmpc.loop.simulate import simulate
    if not (0.05 * G <= a_y_target <= AY_LIMIT):
        raise ValueError(f"a_y_target must be in [{0.05 * G:.2f}, {AY_LIMIT:.2f}] m/s² (the linear range), got {a_y_target!r}")
    r = simulate(Sism(speed=speed, direction=direction), plant=plant, controller=False, dt=0.002)
    return sism_swa_at(r.handwheel, r.a_y, level_g=a_y_target / G)


def record(kind: str, plant=None, sensors=None, seed: int = 0, speed: float | None = None, direction: int = 1,
           amplitude: float | None = None, a_y_target: float = AY_TEST):
    """An identification test on ``plant`` (default our Equinox; any plant spec), controller off,
    speed held, with ``sensors`` (a SensorParams or a preset name; default ``rt``): ``kind``
    "sism", "sweep" (0.2 → 2 Hz) or "step". The sweep's and the step's handwheel amplitude
    [rad] is ``amplitude`` or, by default, :func:`log_amplitude` at ``a_y_target``. Returns the
    RunResult (``.to_csv`` writes the log) and the amplitude used (None for the SISM)."""
    from rollmpc.studies.maneuvers import MPH, SineSweep, Sism, StepSteer
    from rollmpc.plants.ours.params import PlantParams
    from rollmpc.loop.sensors import SensorParams
    from rollmpc.loop.simulate import simulate
    plant = plant or PlantParams.paper_equinox()
    sp = SensorParams.preset(sensors) if isinstance(sensors, str) else (sensors or SensorParams.rt())
    speed = 50.0 * MPH if speed is None else speed
    if kind == "sism":
        m, amp = Sism(speed=speed, direction=direction), None
    elif kind in ("sweep", "step"):
        amp = amplitude if amplitude is not None else log_amplitude(plant, speed, a_y_target, direction)
        m = (SineSweep if kind == "sweep" else StepSteer)(speed=speed, direction=direction, amplitude=amp)
    else:
        raise ValueError(f"kind must be one of sism, sweep, step, got {kind!r}")
    run = simulate(m, plant=plant, controller=False, sensor_params=sp, seed=seed, dt=0.002 if kind == "sism" else 0.001)
    return run, amp


def _matrices(p: dict, base: VehicleParams, u: float, imu: tuple[float, float]):
    """Continuous (A, B) of x = [v, r, φ, φ̇, F_f, F_r] with input δ, and the outputs' (C, D)
    for [r, v, φ̇, a_y at the accelerometer, φ]. The axle forces follow their steady values
    C_α·α with the tyres' relaxation, Ḟ = (u/σ)·(C_α·α − F): a nuisance parameter here (σ is
    not in the controller's model), without which a sweep through the roll resonance (≈ 1.4 Hz)
    reads the relaxation's phase lag as roll damping."""
    m, ms, iz = base.m, base.m_s, base.i_z
    lf, lr = base.l_f, base.l_r
    cf, cr, k, b, hr, ixx = (p[n] for n in FITTED)
    lam = u / p["relax"]
    # the sprung mass's roll moves the C.G. sideways: m·a_y = ΣF_y + m_s·h_R·φ̈ beside the roll
    # equation, so the roll sees the inertia I_xx + m_s·h_R²·(1 − m_s/m)
    ie = ixx + ms * hr * hr * (1.0 - ms / m)
    # rows over [v, r, φ, φ̇, F_f, F_r, δ]
    fy = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0])
    phidd = (ms * hr * fy / m + np.array([0.0, 0.0, ms * G * hr - k, -b, 0.0, 0.0, 0.0])) / ie
    ay_frame = (fy + ms * hr * phidd) / m
    vdot = ay_frame + np.array([0.0, -u, 0.0, 0.0, 0.0, 0.0, 0.0])
    rdot = np.array([0.0, 0.0, 0.0, 0.0, lf, -lr, 0.0]) / iz
    phid = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    ffd = lam * np.array([-cf / u, -cf * lf / u, 0.0, 0.0, -1.0, 0.0, cf])
    frd = lam * np.array([-cr / u, cr * lr / u, 0.0, 0.0, 0.0, -1.0, 0.0])
    rows = np.vstack([vdot, rdot, phid, phidd, ffd, frd])
    a, bm = rows[:, :6], rows[:, 6:]
    h, x = imu
    ay = ay_frame + np.array([0.0, 0.0, G, 0.0, 0.0, 0.0, 0.0]) - h * phidd + x * rdot
    e = np.eye(7)
    out = np.vstack([e[1], e[0], e[3], ay, e[2]])
    return a, bm, out[:, :6], out[:, 6:]


def simulate_log(p: dict, base: VehicleParams, log: Log, imu=(0.0, 0.0)) -> np.ndarray:
    """The model's [r, v, φ̇, a_y, φ] over the log (rows: samples), from rest, zero-order hold."""
    from scipy.linalg import expm
    u = float(np.mean(log.u))
    a, b, c, d = _matrices(p, base, u, imu)
    dt = 1.0 / RATE_HZ
    ns = a.shape[0]
    aug = np.zeros((ns + 1, ns + 1))
    aug[:ns, :ns], aug[:ns, ns:] = a * dt, b * dt
    e = expm(aug)
    ad, bd = e[:ns, :ns], e[:ns, ns]
    xs = _zoh_response(ad, bd, np.asarray(log.steer, dtype=float))
    return xs @ c.T + np.outer(log.steer, d[:, 0])


def _zoh_response(ad: np.ndarray, bd: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The states x_i of x_{i+1} = ad·x_i + bd·u_i from x_0 = 0 (rows: samples), as the
    convolution of u with the impulse response ad^j·bd. The response by doubling (ad^m times
    its first m samples gives the next m), the convolution by FFT: the least-squares fit calls
    this some 400 times per log, where the sample-by-sample recursion in Python took 8 ms a call
    and this a tenth of it; the two agree to 1e-12 of the response's scale
    (tests/test_identify.py::test_the_fast_log_response_is_the_recursion)."""
    from scipy.signal import fftconvolve
    n = len(u)
    h = np.empty((n, len(bd)))
    h[0] = bd
    m, power = 1, ad
    while m < n:
        k = min(m, n - m)
        h[m:m + k] = h[:k] @ power.T
        power = power @ power
        m += k
    xs = np.zeros_like(h)
    xs[1:] = fftconvolve(h, u[:, None], axes=0)[:n - 1]
    return xs


SMOOTH_N = int(0.2 * RATE_HZ)   # samples of the 0.2 s moving average the derivatives of measured signals take


def _smoothed(x: np.ndarray) -> np.ndarray:
    """``x`` (a measured signal at RATE_HZ) through the 0.2 s moving average, same length: what its
    derivative is taken of (the raw derivative is the sensor's noise)."""
    return np.convolve(x, np.ones(SMOOTH_N) / SMOOTH_N, mode="same")


def _steady(a_y: np.ndarray, window_s: float = 1.0) -> np.ndarray:
    """Samples where |da_y/dt| (of a_y smoothed over 0.2 s: the raw derivative is the sensor's
    noise) stayed below QUASI_STATIC over the last ``window_s``, with |a_y| above 0.5 m/s²."""
    smooth = _smoothed(a_y)
    rate = np.abs(np.gradient(smooth, 1.0 / RATE_HZ))
    n = max(1, int(window_s * RATE_HZ))
    worst = np.array([rate[max(0, i - n):i + 1].max() for i in range(len(rate))])
    return (worst < QUASI_STATIC) & (np.abs(smooth) > 0.5)


CURVE_REACH = 0.8   # a tyre curve fitted no further up than this (largest slip over α_sl): its μ extrapolated
# the disturbance estimate's gain written beside the curve (curve_tuning): with it the brush on each
# plant's measured curve holds every cell of the validation matrix with `rt` and `consumer` sensors,
# without it 8 and 14 fail (docs/theory.md §11, "The disturbance estimate")
CURVE_DISTURBANCE_GAIN = 0.5
# and each axle's RI bounded with the measured a_x: on the curve the whole car's RI is predicted
# right, and what still lifts a wheel is the axle the turn's braking empties; over the matrix it
# cut the time a wheel is up from 18.1 s to 5.7 s (`rt`; `consumer` 20.1 to 8.0) at 5 points more
# yaw-rate loss (docs/theory.md §11, "Each axle bounded, on the car's curve")
CURVE_RI_CONSTRAINT = "axle_measured"


def tyre_curve(logs, vehicle: VehicleParams) -> dict | None:
    """Each axle's brush curve (:mod:`rollmpc.studies.tyre_curve`) from the logs that go beyond the
    linear range (|a| > AY_LIMIT somewhere: a SISM taken far enough), over their whole length up
    to the peak lateral acceleration (beyond it the car no longer turns steadily) and, where the
    log has the true RI, before a wheel lifts (|RI| ≥ 0.99). The car's lateral acceleration is
    u·r + v̇ from the GPS/INS velocity and the gyro (the accelerometer's carries g·sin φ), ṙ the
    derivative of the gyro's yaw rate, both smoothed over 0.2 s; ``vehicle``'s m, L_f, L_r, I_z
    give the axle forces. {"front": fit, "rear": fit, "logs": names, "mu_measured": each axle's
    reach ≥ CURVE_REACH}, or None when no log leaves the linear range."""
    from rollmpc.studies import tyre_curve as tc
    k = SMOOTH_N
    dt = 1.0 / RATE_HZ
    parts, used = [], []
    for lg in logs:
        w = lg.whole
        if w is None:
            continue
        v, r = _smoothed(w["v"]), _smoothed(w["yaw_rate"])
        a = w["u"] * r + np.gradient(v, dt)
        idx = np.arange(len(a))
        inside = (idx > k) & (idx < len(a) - k)
        if not np.any(inside & (np.abs(a) > AY_LIMIT)):
            continue
        peak = int(np.argmax(np.where(inside, np.abs(a), 0.0)))
        keep = inside & (idx <= peak) & (np.abs(a) > MIN_EXCITATION)
        if w.get("ri") is not None:
            lifted = np.nonzero(np.abs(w["ri"]) >= 0.99)[0]
            if len(lifted):
                keep &= idx < lifted[0]
        parts.append((tc.axle_points(vehicle, w["u"], v, r, np.gradient(r, dt), w["steer"], a), keep))
        used.append(lg.name)
    if not parts:
        return None
    points = {axle: tuple(np.concatenate([p[axle][j] for p, _ in parts]) for j in (0, 1)) for axle in tc.AXLES}
    fits = tc.fit_axles(vehicle, points, np.concatenate([keep for _, keep in parts]))
    return {**fits, "logs": used, "mu_measured": all(fits[a]["reach"] >= CURVE_REACH for a in tc.AXLES)}


RELAX0 = 0.4   # m, the start of the relaxation length (a car tyre's is 0.3–0.6 m)


def steady_roll_gain(logs):
    """The car's static roll gain dφ/da_y [rad/(m/s²)] from the quasi-static samples of ``logs``
    (a step steer's hold; a SISM on a car whose a_y rises slowly enough), model-free: in a steady
    turn eq. 1 holds with v̇ from the GPS/INS velocity, φ = (a_y,meas − u·r − v̇)/g, and that roll
    against a = u·r + v̇ is a line whose slope is the gain. With turns both ways (each ≥ 0.5 s)
    the line's intercept takes the accelerometer's bias; turns one way only: through the origin
    (a bias b then errs by b/(g·a): `rt`'s 0.01 m/s² 0.3 % at 3 m/s²). (gain, its relative 95 %
    half-interval), or None with less than 1 s of steady turning."""
    xs, ys = [], []
    k = SMOOTH_N
    for lg in logs:
        v = _smoothed(lg.v)
        a = lg.u * lg.yaw_rate + np.gradient(v, 1.0 / RATE_HZ)
        # the steady samples of l_s's regression, less the smoothing's edges
        idx = np.arange(len(a))
        turning = _steady(lg.a_y) & (idx > k) & (idx < len(a) - k)
        xs.append(a[turning])
        ys.append((lg.a_y[turning] - a[turning]) / G)
    x, y = np.concatenate(xs), np.concatenate(ys)
    if len(x) < RATE_HZ:
        return None
    both = min((x > 0).sum(), (x < 0).sum()) >= 0.5 * RATE_HZ
    a_mat = np.column_stack([x, np.ones_like(x)]) if both else x[:, None]
    coef, *_ = np.linalg.lstsq(a_mat, y, rcond=None)
    r = y - a_mat @ coef
    cov = np.linalg.inv(a_mat.T @ a_mat) * float(r @ r) / max(len(y) - a_mat.shape[1], 1)
    gain = float(coef[0])
    if not gain > 0:
        return None
    return gain, float(1.96 * math.sqrt(cov[0, 0]) / gain)


def _direct_share(with_ri, p: dict, base: VehicleParams, changes: dict, imu):
    """λ of ``RiOutput::LoadTransfer`` (``VehicleParams.ri_direct_share``) from the true RI of
    the logs, every sample of the fit window (the transients are what sets it apart from eq. 16):
    RI = λ·e + (1 − λ)·s with e = eq. 16, (2·h_R/l_s)·a_y,meas/g, and s the suspension's share
    2·(k_φ·φ + b_φ·φ̇)/(m_s·g·l_s), the fitted k_φ, b_φ, h_R, l_s; φ̇ the gyro's, φ the log's roll
    where it has one, else the fitted model's simulation of the log. A regression through the
    origin in (e − s, RI − s). (λ, its 95 % half-interval), or None without a log with RI."""
    if not with_ri:
        return None
    k, b = changes.get("k_phi", base.k_phi), changes.get("b_phi", base.b_phi)
    hr = base.h_cg - changes.get("h_roll_axis", base.h_roll_axis)
    l_s = changes.get("l_s", base.l_s)
    xs, ys = [], []
    for lg in with_ri:
        phi = lg.roll if lg.roll is not None else simulate_log(p, base, lg, imu)[:, 4]
        e = 2 * hr * lg.a_y / (G * l_s)
        s = 2 * (k * phi + b * lg.roll_rate) / (base.m_s * G * l_s)
        xs.append(e - s)
        ys.append(lg.ri - s)
    x, y = np.concatenate(xs), np.concatenate(ys)
    if not float(x @ x) > 0:
        return None
    lam = float(x @ y / (x @ x))
    r = y - lam * x
    se = math.sqrt(float(r @ r) / max(len(x) - 1, 1) / float(x @ x))
    return lam, 1.96 * se


def _values(base: VehicleParams) -> dict:
    return {"c_alpha_f": base.c_alpha_f, "c_alpha_r": base.c_alpha_r, "k_phi": base.k_phi, "b_phi": base.b_phi,
            "h_r": base.h_r, "i_xx": base.i_xx, "relax": RELAX0}


@dataclass
class Identification:
    """What :func:`identify` found: the fitted vehicle, the fitted values with their 95 %
    intervals, what the logs could not determine, and the fit's error per signal."""

    vehicle: VehicleParams
    fitted: dict
    ci95: dict
    held: list
    rms: dict
    logs: list
    speed_spread: dict
    # fitted quantities the controller's model does not have (the tyres' relaxation length)
    nuisance: dict
    # the accelerometer's mounting the fit used (height above the roll axis, ahead of the C.G.) [m]
    imu: tuple = (0.0, 0.0)
    # each axle's brush curve from the logs beyond the linear range (tyre_curve), or None
    tyre_curve: dict | None = None

    def curve_model(self):
        """The controller on the car's own tyre curve: (the fitted vehicle with C_αf, C_αr the
        curve's slopes, the MpcTuning changes ``tyre_model="brush"``, ``mu``), e.g.
        ``simulate(..., controller_model=v, mpc_tuning=tune.replace(**changes))``. ValueError
        when no log went beyond the linear range."""
        from rollmpc.studies import tyre_curve as tc
        if self.tyre_curve is None:
            raise ValueError(f"tyre_curve: none of the logs ({', '.join(lg.name for lg in self.logs)}) goes beyond "
                             f"|a_y| {AY_LIMIT:.2f} m/s² (a SISM taken into the tyres' nonlinear range gives it)")
        return tc.curve_model(self.vehicle, self.tyre_curve)

    def curve_changes(self):
        """The controller this car's logs recommend where they hold its tyre curve: (the curve's
        vehicle, :meth:`curve_model`, and the MpcTuning changes of the brush on the curve with the
        disturbance estimate, ``disturbance_gain`` :data:`CURVE_DISTURBANCE_GAIN`, and each axle's
        RI bounded with the measured longitudinal acceleration, ``ri_constraint``
        :data:`CURVE_RI_CONSTRAINT`): the matrix's ``curve`` model (``rollmpc validate --models
        curve``). ValueError as :meth:`curve_model`."""
        vehicle, changes = self.curve_model()
        return vehicle, {**changes, "disturbance_gain": CURVE_DISTURBANCE_GAIN, "ri_constraint": CURVE_RI_CONSTRAINT}

    def curve_tuning(self, base=None):
        """:meth:`curve_changes` applied to ``base`` (default ``MpcTuning.paper_simulation()``):
        (vehicle, MpcTuning), what ``rollmpc identify --curve`` writes."""
        from rollmpc.params import MpcTuning
        vehicle, changes = self.curve_changes()
        return vehicle, (base if base is not None else MpcTuning.paper_simulation()).replace(**changes)

    def model_values(self) -> dict:
        """Every model quantity of the fit (vehicle fields and the nuisance ones)."""
        return {**_values(self.vehicle), "relax": self.nuisance["relaxation_length_m"]}

    def to_json(self) -> dict:
        return {**self.fitted, "ci95": self.ci95, "held": self.held, "rms": self.rms, "imu": list(self.imu),
                "logs": [lg.name for lg in self.logs], "speed_spread": self.speed_spread, "nuisance": self.nuisance,
                "tyre_curve": self.tyre_curve}


SIGNALS = ("yaw_rate", "v", "roll_rate", "a_y")


def identify(logs, base: VehicleParams | None = None, imu=None, use_roll: bool = False,
             hold=()) -> Identification:
    """Fits the model to ``logs`` (paths or :class:`Log`) from ``base`` (default: the paper's
    Equinox) as the start and for everything not fitted; ``imu`` = (height above the roll axis,
    distance ahead of the C.G.) [m] of the accelerometer, default the logs' own (:func:`mounting`);
    ``hold``: fields to keep at the base value from the start (VehicleParams names, e.g. "i_xx")."""
    from scipy.optimize import least_squares
    base = base or VehicleParams.paper_equinox()
    logs = [lg if isinstance(lg, Log) else read_log(lg) for lg in logs]
    if not logs:
        raise ValueError("identify needs at least one log")
    p0 = _values(base)
    signals = SIGNALS + (("roll",) if use_roll else ())
    meas = []
    for lg in logs:
        cols = [lg.yaw_rate, lg.v, lg.roll_rate, lg.a_y] + ([lg.roll] if use_roll else [])
        if any(c is None for c in cols):
            raise ValueError(f"log {lg.name}: use_roll needs a roll_rad column")
        meas.append(np.column_stack(cols))
    scale = np.sqrt(np.mean(np.vstack(meas) ** 2, axis=0)) + 1e-9

    names = {"h_roll_axis": "h_r"}
    unknown = [h for h in hold if names.get(h, h) not in FITTED]
    if unknown:
        raise ValueError(f"hold: {unknown[0]!r} is not a fitted field ({', '.join(f if f != 'h_r' else 'h_roll_axis' for f in FITTED)})")
    held: list[str] = [names.get(h, h) for h in hold]
    imu = mounting(logs, imu)
    # the static roll gain seen by the body, where the logs have steady turning: k_φ then follows
    # from h_R (k_φ = m_s·h_R·(1/gain + g)) instead of being a free parameter — on a car built
    # unlike the model (unsprung masses, tyre compliance) the dynamic fit trades k_φ against h_R
    # and I_xx and misses the gain by 25 %, the quasi-static kinematics do not
    roll_gain = None if "k_phi" in held else steady_roll_gain(logs)
    if roll_gain is not None and roll_gain[1] > MAX_REL_CI:
        roll_gain = None

    def k_from_gain(hr):
        return base.m_s * hr * (1.0 / roll_gain[0] + G)

    free = [n for n in FITTED if n not in held and not (n == "k_phi" and roll_gain)] + ["relax"]
    while True:
        def residuals(z):
            p = dict(p0)
            p.update({n: p0[n] * zi for n, zi in zip(free, z)})
            if roll_gain:
                p["k_phi"] = k_from_gain(p["h_r"])
            out = []
            for lg, mm in zip(logs, meas):
                sim = simulate_log(p, base, lg, imu)[:, :mm.shape[1]]
                out.append(((sim - mm) / scale).ravel())
            return np.concatenate(out)

        res = least_squares(residuals, np.ones(len(free)), bounds=(0.2, 5.0), x_scale=1.0, method="trf")
        n_obs, n_par = res.fun.size, len(free)
        s2 = 2 * res.cost / max(n_obs - n_par, 1)
        jtj = res.jac.T @ res.jac
        try:
            cov = np.linalg.inv(jtj) * s2
            half = 1.96 * np.sqrt(np.clip(np.diag(cov), 0, None)) / np.maximum(np.abs(res.x), 1e-12)
        except np.linalg.LinAlgError:
            half = np.full(n_par, np.inf)
        at_bound = (res.x <= 0.2 + 1e-6) | (res.x >= 5.0 - 1e-6)
        bad = np.where((half > MAX_REL_CI) | at_bound | ~np.isfinite(half))[0]
        if len(bad) == 0 or len(free) == 1:
            break
        # the least determined direction of the scaled problem and the parameters in it
        w, vec = np.linalg.eigh(jtj)
        bad_names = {free[i] for i in bad}
        weak = {free[i] for i in np.nonzero(np.abs(vec[:, 0]) > 0.3)[0]} | bad_names
        pick = next((n for n in HOLD_ORDER if n in weak), None)
        if pick is None or bad_names == {"relax"}:
            pick = "relax"        # only the nuisance relaxation length is undetermined: keep its start
        held.append(free.pop(free.index(pick)))
    if len(bad):
        held.append(free.pop(int(bad[0])))
        res = None
    fitted_p = dict(p0)
    fitted, ci = {}, {}
    if res is not None:
        for i, n in enumerate(free):
            v = p0[n] * res.x[i]
            fitted_p[n] = v
            if n == "relax":      # the nuisance parameter: reported, not a vehicle field
                continue
            lo, hi = v * (1 - half[i]), v * (1 + half[i])
            name = "h_roll_axis" if n == "h_r" else n
            if n == "h_r":
                v, lo, hi = base.h_cg - v, base.h_cg - hi, base.h_cg - lo
            fitted[name] = float(v)
            ci[name] = [float(lo), float(hi)]
        if roll_gain:
            # k_φ from the steady roll gain and the fitted h_R; its interval from both
            fitted_p["k_phi"] = k = k_from_gain(fitted_p["h_r"])
            g_part = roll_gain[1] * (1.0 / roll_gain[0]) / (1.0 / roll_gain[0] + G)
            h_part = half[free.index("h_r")] if "h_r" in free else 0.0
            rel = math.hypot(g_part, h_part)
            fitted["k_phi"], ci["k_phi"] = float(k), [float(k * (1 - rel)), float(k * (1 + rel))]
    held = ["h_roll_axis" if n == "h_r" else n for n in held if n != "relax"]
    changes = {("h_roll_axis" if n == "h_r" else n): (base.h_cg - fitted_p[n] if n == "h_r" else fitted_p[n])
               for n in FITTED if n in free or (n == "k_phi" and "k_phi" in fitted)}
    # l_s from the true RI where the log has it: eq. 16 reads RI = (2·h_R/l_s)·a_y,meas/g in the
    # linear range (a_y,meas carries g·φ), a regression through the origin
    # (steady samples only: in a transient the true RI leads and lags eq. 16, docs/theory.md §11)
    with_ri = [lg for lg in logs if lg.ri is not None]
    steady = [_steady(lg.a_y) for lg in with_ri]
    if with_ri and sum(int(s.sum()) for s in steady) > RATE_HZ:
        hr = fitted_p["h_r"]
        x = np.concatenate([2 * hr * lg.a_y[s] / G for lg, s in zip(with_ri, steady)])
        y = np.concatenate([lg.ri[s] for lg, s in zip(with_ri, steady)])
        inv = float(x @ y / (x @ x))
        r = y - inv * x
        se = math.sqrt(float(r @ r) / max(len(x) - 1, 1) / float(x @ x))
        l_s = 1.0 / inv
        half_ls = 1.96 * se / abs(inv)
        if half_ls <= MAX_REL_CI:
            changes["l_s"] = l_s
            fitted["l_s"] = l_s
            ci["l_s"] = [l_s / (1 + half_ls), l_s / (1 - half_ls) if half_ls < 1 else float("inf")]
        else:
            held.append("l_s")
    else:
        held.append("l_s")
    lam = _direct_share(with_ri, fitted_p, base, changes, imu)
    if lam is not None and 0.0 <= lam[0] <= 1.0 and lam[1] <= MAX_REL_CI * max(lam[0], 0.1):
        changes["ri_direct_share"] = fitted["ri_direct_share"] = lam[0]
        ci["ri_direct_share"] = [lam[0] - lam[1], lam[0] + lam[1]]
    else:
        held.append("ri_direct_share")
    vehicle = dataclasses.replace(base, **changes)
    rms = {}
    for lg, mm in zip(logs, meas):
        sim = simulate_log(fitted_p, base, lg, imu)
        rms[lg.name] = {s: float(np.sqrt(np.mean((sim[:, i] - mm[:, i]) ** 2))) for i, s in enumerate(signals)}
    spread = {lg.name: float((np.max(lg.u) - np.min(lg.u)) / np.mean(lg.u)) for lg in logs}
    return Identification(vehicle, fitted, ci, held, rms, logs, spread, {"relaxation_length_m": fitted_p["relax"]},
                          tuple(imu), tyre_curve(logs, vehicle))


def write_report(result: Identification, folder, imu=(0.0, 0.0)) -> None:
    """Measured against fitted per signal and log (PNG), and the parameter table (report.md)."""
    from pathlib import Path

    from rollmpc.report import pyplot, save_figure
    folder = Path(folder)
    plt = pyplot()
    p = result.model_values()
    labels = {"yaw_rate": "yaw rate [rad/s]", "v": "v [m/s]", "roll_rate": "roll rate [rad/s]", "a_y": "a_y meas [m/s²]"}
    lines = ["# Identification", "", "| parameter | fitted | 95 % interval |", "|---|---|---|"]
    for k, v in result.fitted.items():
        lo, hi = result.ci95[k]
        lines.append(f"| {k} | {v:.6g} | {lo:.6g} – {hi:.6g} |")
    lines += ["", f"Held at the base value (not determined by the logs): {', '.join(result.held) or 'none'}.", ""]
    cv = result.tyre_curve
    if cv is not None:
        lines += ["## Tyre curve", "", f"Each axle's brush curve from {', '.join(cv['logs'])} (beyond the linear range; "
                  f"the peak {'measured' if cv['mu_measured'] else 'extrapolated: the test stayed below it'}); "
                  "`Identification.curve_model()` puts it in the controller.", "",
                  "| axle | C [N/rad] | μ | slip reached / α_sl | RMS / F_z |", "|---|---|---|---|---|"]
        lines += [f"| {a} | {cv[a]['c']:.6g} | {cv[a]['mu']:.3f} | {cv[a]['reach']:.2f} | {cv[a]['rms']:.3f} |"
                  for a in ("front", "rear")]
        lines.append("")
    for i, lg in enumerate(result.logs):
        sim = simulate_log(p, result.vehicle, lg, imu)
        fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
        for j, (s, ax) in enumerate(zip(SIGNALS, axes)):
            ax.plot(lg.t, getattr(lg, s), color="0.5", lw=0.8, label="measured")
            ax.plot(lg.t, sim[:, j], lw=1.0, label="fitted model")
            ax.set_ylabel(labels[s], fontsize=8)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        axes[0].set_title(lg.name)
        axes[-1].set_xlabel("t [s]")
        save_figure(fig, folder / f"log{i}.png")
        rms = ", ".join(f"{s} {v:.3g}" for s, v in result.rms[lg.name].items())
        lines += [f"## {lg.name}", "", f"RMS error: {rms}", "", f"![{lg.name}](log{i}.png)", ""]
    (folder / "report.md").write_text("\n".join(lines) + "\n")
