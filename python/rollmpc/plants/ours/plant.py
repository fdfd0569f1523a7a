"""Nonlinear vehicle plant that can really roll over (docs/theory.md §7): the simulator standing in for
the paper's CarSim model.

Planar motion (u, v, r) with four wheel spins, Magic Formula tyres with first-order force
relaxation, sprung-mass roll φ about a roll axis, and a unilateral tip θ of the whole vehicle
about its outer contact line. The roll plane is a Lagrangian two-link chain — the axle frame
pivoting about the outer contact line (θ), the sprung mass about the roll axis (φ) — carried by
a frame whose lateral acceleration a_y = v̇ + r·u is the third coordinate, driven by the sum of
the lateral tyre forces. While all wheels touch, θ = 0 and the inner contact force follows from
the θ equation; when it would turn negative, the inner wheels lift and θ is free; when they land
the impact is plastic. Normal loads are never negative; the true RI is eq. 15.

Integration: classical fixed-step RK4, 1 ms by default (results converge when it is halved:
see the tests); the contact mode is switched between steps. Deterministic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rollmpc.plants.ours.params import GRAVITY, PlantParams
from rollmpc.plants.ours.tyre import forces_of

G = GRAVITY
NS = 26
IX, IY, IPSI, IU, IV, IR, IPHI, IPHID, ITH, ITHD = range(10)
IW, IFX, IFY, ITM = 10, 14, 18, 22
V_FLOOR = 0.5     # m/s: slip and relaxation below walking pace are evaluated at this speed
OMEGA_EPS = 0.5   # rad/s: brake and rolling-resistance torques fade in around zero wheel speed


def _check_vec4(name: str, x) -> tuple[float, float, float, float]:
    try:
        arr = [float(v) for v in x]
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a sequence of 4 numbers, got {x!r}") from None
    if len(arr) != 4:
        raise ValueError(f"{name} must have 4 elements, got {len(arr)}")
    for v in arr:
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {arr!r}")
    return arr[0], arr[1], arr[2], arr[3]


@dataclass
class RollPlane:
    """Roll-plane accelerations and contact loads of one evaluation."""

    a_y: float        # frame lateral acceleration v̇ + r·u [m/s²]
    phidd: float      # sprung roll acceleration [rad/s²]
    thetadd: float    # tip acceleration [rad/s²]
    n_left: float     # left side normal load [N]
    n_right: float    # right side normal load [N]
    lift_left: bool = False    # on the ground, the left wheels would need a pull to stay down
    lift_right: bool = False


class Plant:
    """The vehicle. ``step`` advances one integration step; ``truth`` reports the ground truth."""

    def __init__(self, params: PlantParams, speed: float, dt: float = 0.001):
        if not isinstance(params, PlantParams):
            raise TypeError(f"params must be a PlantParams, got {type(params).__name__}")
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 0.0 <= speed <= 200 / 3.6):
            raise ValueError(f"speed must be in [0, 55.6] m/s, got {speed!r}")
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0.0 < dt <= 0.01):
            raise ValueError(f"dt must be in (0, 0.01] s, got {dt!r}")
        self.p = params
        self.dt = float(dt)
        self._precompute()
        self.t = 0.0
        self.side = 0            # 0: all wheels on the ground; +1 / −1: tipping right / left
        self.rolled_over = False
        s = np.zeros(NS)
        s[IU] = speed
        s[IW:IW + 4] = speed / params.r_e
        self.s = s
        self.delta = 0.0
        self.handwheel = 0.0
        self.cmd = (0.0, 0.0, 0.0, 0.0)
        self.brake = (0.0, 0.0, 0.0, 0.0)
        self.motor_min = (params.t_min,) * 4
        self.motor_max = (params.t_max,) * 4
        self._full = None   # (state, full derivative) of the last ground-contact check

    def _precompute(self) -> None:
        p = self.p
        self.L = p.wheelbase
        self.w = p.track
        self.m_u = p.m_u
        self.pos = ((p.l_f, 0.5 * p.w_f), (p.l_f, -0.5 * p.w_f), (-p.l_r, 0.5 * p.w_r), (-p.l_r, -0.5 * p.w_r))
        self.tyres = (p.tyre_front(), p.tyre_front(), p.tyre_rear(), p.tyre_rear())
        self._tyre_forces = tuple(forces_of(t) for t in self.tyres)
        self.static = p.static_wheel_loads()

    # --- physics ---------------------------------------------------------------------------
    def roll_plane(self, phi, phid, theta, thetad, side, fy_sum) -> RollPlane:
        p = self.p
        m, ms, mu = p.m, p.m_s, self.m_u
        hu, hra, hr = p.h_unsprung, p.h_roll_axis, p.h_r
        ixx, iu, k, b = p.i_xx, p.i_unsprung, p.k_phi, p.b_phi
        hw = 0.5 * self.w
        jss = ms * hr * hr + ixx
        if side == 0:
            cp, sp = math.cos(phi), math.sin(phi)
            # [[m, m_yφ], [m_yφ, M_φφ]]·[a_y, φ̈] = [ΣF_y − c_y, Q_φ]
            myphi = -ms * hr * cp
            r1 = fy_sum - ms * hr * sp * phid * phid
            r2 = ms * G * hr * sp - k * phi - b * phid
            det = m * jss - myphi * myphi
            ay = (r1 * jss - myphi * r2) / det
            phidd = (m * r2 - myphi * r1) / det
            mytheta = -mu * hu - ms * (hra + hr * cp)
            loads = []
            for sig in (1.0, -1.0):
                kk = sig * hw * (-hr * sp) + hra * hr * cp
                kd = -sig * hw * hr * cp - hra * hr * sp
                mtp = ms * (kk + hr * hr) + ixx
                q_th = -G * (mu * sig * hw + ms * (sig * hw - hr * sp))
                n_in = (mytheta * ay + mtp * phidd + ms * kd * phid * phid - q_th) / (sig * 2.0 * hw)
                loads.append(n_in)
            n_l, n_r = loads
            # between steps, before the mode switch, a side may ask for a pull: the ground
            # cannot pull, so that side carries nothing for this evaluation
            if n_l < 0.0:
                n_l, n_r = 0.0, n_l + n_r
            elif n_r < 0.0:
                n_l, n_r = n_l + n_r, 0.0
            return RollPlane(ay, phidd, 0.0, n_l, n_r, loads[0] < 0.0, loads[1] < 0.0)
        sig = float(side)
        ct, st = math.cos(theta), math.sin(theta)
        cte, ste = math.cos(theta + phi), math.sin(theta + phi)
        cp, sp = math.cos(phi), math.sin(phi)
        ju = (-hu * ct - sig * hw * st, -hu * st + sig * hw * ct)
        jr = (-hra * ct - sig * hw * st, -hra * st + sig * hw * ct)
        je = (-hr * cte, -hr * ste)
        du = (sig * hw * ct - hu * st, sig * hw * st + hu * ct)
        dr = (sig * hw * ct - hra * st, sig * hw * st + hra * ct)
        de = (-hr * ste, hr * cte)
        kk = sig * hw * (-hr * sp) + hra * hr * cp
        kd = -sig * hw * hr * cp - hra * hr * sp
        mtt = mu * (hw * hw + hu * hu) + iu + ms * (hw * hw + hra * hra + hr * hr + 2.0 * kk) + ixx
        mtp = ms * (kk + hr * hr) + ixx
        myt = mu * ju[0] + ms * (jr[0] + je[0])
        myp = ms * je[0]
        thd2, tpd2 = thetad * thetad, (thetad + phid) ** 2
        cy = -mu * thd2 * du[0] - ms * thd2 * dr[0] - ms * tpd2 * de[0]
        cth = 2.0 * ms * kd * thetad * phid + ms * kd * phid * phid
        cph = -ms * kd * thd2
        q_th = -G * (mu * ju[1] + ms * (jr[1] + je[1]))
        q_ph = -G * ms * je[1] - k * phi - b * phid
        mm = np.array([[m, myt, myp], [myt, mtt, mtp], [myp, mtp, jss]])
        rhs = np.array([fy_sum - cy, q_th - cth, q_ph - cph])
        ay, thdd, phdd = np.linalg.solve(mm, rhs)
        zu = ju[1] * thdd - thd2 * du[1]
        zs = (jr[1] + je[1]) * thdd + je[1] * phdd - thd2 * dr[1] - tpd2 * de[1]
        n_out = m * G + mu * zu + ms * zs
        if side > 0:
            return RollPlane(float(ay), float(phdd), float(thdd), 0.0, float(n_out))
        return RollPlane(float(ay), float(phdd), float(thdd), float(n_out), 0.0)

    def wheel_loads(self, rp: RollPlane, a_x: float) -> tuple[float, float, float, float]:
        """Per-wheel normal loads from the side totals, the static axle split, the longitudinal
        transfer and the front share χ_f of the lateral transfer; never negative."""
        p = self.p
        total = rp.n_left + rp.n_right
        dlong = p.m * a_x * p.h_total / self.L
        nf = total * p.l_r / self.L - dlong
        nr = total * p.l_f / self.L + dlong
        dlat = rp.n_right - rp.n_left
        fl = 0.5 * nf - 0.5 * p.chi_front * dlat
        fr = 0.5 * nf + 0.5 * p.chi_front * dlat
        rl = 0.5 * nr - 0.5 * (1.0 - p.chi_front) * dlat
        rr = 0.5 * nr + 0.5 * (1.0 - p.chi_front) * dlat
        # a rigid frame carries one side's load on the other axle when a single wheel unloads
        fl, rl = _share(fl, rl, rp.n_left)
        fr, rr = _share(fr, rr, rp.n_right)
        return fl, fr, rl, rr

    def derivative(self, s: np.ndarray, side: int, full: bool = False):
        p = self.p
        # Python floats, not numpy scalars: the same IEEE operations at a fraction of the cost
        # (each operation on a numpy scalar goes through numpy's dispatch)
        s = s.tolist()
        u, v, r = s[IU], s[IV], s[IR]
        phi, phid, th, thd = s[IPHI], s[IPHID], s[ITH], s[ITHD]
        delta = self.delta
        cd, sd = math.cos(delta), math.sin(delta)
        fx_s, fy_s = s[IFX:IFX + 4], s[IFY:IFY + 4]
        fxb = fyb = mz = 0.0
        for i in range(4):
            x_i, y_i = self.pos[i]
            fx, fy = fx_s[i], fy_s[i]
            if i < 2:
                bx, by = fx * cd - fy * sd, fx * sd + fy * cd
            else:
                bx, by = fx, fy
            fxb += bx
            fyb += by
            mz += x_i * by - y_i * bx
        drag = 0.5 * p.air_density * p.cd_a * u * abs(u)
        a_x = (fxb - drag) / p.m
        rp = self.roll_plane(phi, phid, th, thd, side, fyb)
        fz = self.wheel_loads(rp, a_x)
        ds = [0.0] * NS     # a list while it is filled (numpy's item assignment costs more)
        psi = s[IPSI]
        ds[IX] = u * math.cos(psi) - v * math.sin(psi)
        ds[IY] = u * math.sin(psi) + v * math.cos(psi)
        ds[IPSI] = r
        ds[IU] = a_x + r * v
        ds[IV] = rp.a_y - r * u
        ds[IR] = mz / p.i_z
        ds[IPHI] = phid
        ds[IPHID] = rp.phidd
        ds[ITH] = thd
        ds[ITHD] = rp.thetadd
        targets = []
        for i in range(4):
            x_i, y_i = self.pos[i]
            vx, vy = u - r * y_i, v + r * x_i
            if i < 2:
                vx, vy = vx * cd + vy * sd, -vx * sd + vy * cd
            vref = max(abs(vx), V_FLOOR)
            alpha = -math.atan(vy / vref)
            omega = s[IW + i]
            kappa = (omega * p.r_e - vx) / vref
            fx0, fy0 = self._tyre_forces[i](alpha, kappa, fz[i])
            targets.append((fx0, fy0, alpha, kappa))
            ds[IFX + i] = vref / p.relax_x * (fx0 - fx_s[i])
            ds[IFY + i] = vref / p.relax_y * (fy0 - fy_s[i])
            fade = math.tanh(omega / OMEGA_EPS)
            t_roll = p.rolling_resistance * fz[i] * p.r_e * fade
            ds[IW + i] = (s[ITM + i] + self.brake[i] * fade - t_roll - p.r_e * fx_s[i]) / p.wheel_inertia
            tc = min(max(self.cmd[i], self.motor_min[i]), self.motor_max[i])
            ds[ITM + i] = min(max((tc - s[ITM + i]) / p.motor_tau, -p.motor_rate), p.motor_rate)
        ds = np.array(ds)
        if full:
            return ds, rp, fz, a_x, targets
        return ds

    # --- stepping --------------------------------------------------------------------------
    def set_inputs(self, handwheel: float, torque_cmd=(0.0, 0.0, 0.0, 0.0), brake_torque=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Handwheel angle [rad] (positive steers left), motor torque commands [N·m] (limited
        to the motor range, applied through the motor lag) and hydraulic brake torques [N·m]
        (≤ 0, acting against the wheel's rotation)."""
        hw = float(handwheel)
        if not math.isfinite(hw):
            raise ValueError(f"handwheel must be finite, got {handwheel!r}")
        cmd = _check_vec4("torque_cmd", torque_cmd)
        brk = _check_vec4("brake_torque", brake_torque)
        if any(b > 0 for b in brk):
            raise ValueError(f"brake_torque must be <= 0 (it opposes the rotation), got {list(brk)!r}")
        self.handwheel = hw
        self.delta = hw / self.p.steering_ratio
        self.cmd = cmd
        self.brake = brk
        self._full = None   # the inputs enter the derivative

    def set_motor_limits(self, t_min, t_max) -> None:
        """What each motor can actually deliver [N·m] (a fault: dead, or saturating early)."""
        lo, hi = _check_vec4("t_min", t_min), _check_vec4("t_max", t_max)
        if any(a > b for a, b in zip(lo, hi)):
            raise ValueError(f"t_min must be <= t_max per wheel, got {lo!r} and {hi!r}")
        self.motor_min, self.motor_max = lo, hi
        self._full = None

    def step(self) -> None:
        """One RK4 step of dt with the inputs held; then contact events and the roll-over check."""
        if self.rolled_over:
            return
        self._full = None
        s, h, side = self.s, self.dt, self.side
        k1 = self.derivative(s, side)
        k2 = self.derivative(s + 0.5 * h * k1, side)
        k3 = self.derivative(s + 0.5 * h * k2, side)
        k4 = self.derivative(s + h * k3, side)
        self.s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.t += h
        self._contact_events()
        if abs(self.s[IPHI] + self.s[ITH]) > math.radians(self.p.rollover_limit_deg):
            self.rolled_over = True

    def _contact_events(self) -> None:
        s = self.s
        if self.side == 0:
            self._lift_check()
            return
        sig = self.side
        if sig * s[ITH] <= 0.0:
            # landing: plastic impact of the inner wheels; the impulse acts on θ only, so the
            # generalised momentum of φ is kept: Δφ̇ = −(M_θφ/M_φφ)·Δθ̇.
            p = self.p
            hr, hra, hw = p.h_r, p.h_roll_axis, 0.5 * self.w
            phi = s[IPHI]
            kk = sig * hw * (-hr * math.sin(phi)) + hra * hr * math.cos(phi)
            mtp = p.m_s * (kk + hr * hr) + p.i_xx
            mpp = p.m_s * hr * hr + p.i_xx
            dth = -s[ITHD]
            s[IPHID] += -(mtp / mpp) * dth
            s[ITH] = 0.0
            s[ITHD] = 0.0
            self.side = 0
            self._lift_check()

    def _lift_check(self) -> None:
        full = self.derivative(self.s, 0, full=True)
        rp = full[1]
        if rp.lift_left:
            self.side = 1
        elif rp.lift_right:
            self.side = -1
        else:
            # on the ground, same state and inputs: truth() reuses this evaluation
            self._full = (self.s.copy(), full)

    @property
    def finished(self) -> str | None:
        """"rolled_over" once the body passed ``rollover_limit_deg``, else None."""
        return "rolled_over" if self.rolled_over else None

    # --- outputs ---------------------------------------------------------------------------
    def truth(self) -> dict:
        """Ground truth now: states, loads, RI (eq. 15), wheel lift, roll and tip angles."""
        s = self.s
        cached = self._full
        if cached is not None and self.side == 0 and np.array_equal(cached[0], s):
            ds, rp, fz, a_x, targets = cached[1]
        else:
            ds, rp, fz, a_x, targets = self.derivative(s, self.side, full=True)
        total = rp.n_left + rp.n_right
        th = s[ITH]
        # no load on either side: the body is past its tipping point (or airborne), a wheel
        # side off the ground: RI is ±1 toward the side it tips to, not 0 (eq. 15's 0/0)
        ri = (rp.n_right - rp.n_left) / total if total > 0 else math.copysign(1.0, th if th != 0 else s[IPHI])
        lift = self.w * math.sin(abs(th))
        lifts = (lift if th > 0 else 0.0, lift if th < 0 else 0.0, lift if th > 0 else 0.0, lift if th < 0 else 0.0)
        roll = s[IPHI] + th
        return dict(
            t=self.t, x=s[IX], y=s[IY], psi=s[IPSI], u=s[IU], v=s[IV], yaw_rate=s[IR],
            phi=s[IPHI], theta=th, roll=roll, roll_rate=s[IPHID] + s[ITHD],
            a_x=a_x, a_y=rp.a_y, v_dot=ds[IV], u_dot=ds[IU],
            roll_accel=ds[IPHID] + ds[ITHD], yaw_accel=ds[IR],
            fz=fz, ri=ri, lift=lifts, sideslip=math.atan2(s[IV], max(abs(s[IU]), V_FLOOR)),
            delta=self.delta, handwheel=self.handwheel, motor_torque=tuple(s[ITM:ITM + 4]),
            omega=tuple(s[IW:IW + 4]), fx=tuple(s[IFX:IFX + 4]), fy=tuple(s[IFY:IFY + 4]),
            alpha=tuple(t[2] for t in targets), kappa=tuple(t[3] for t in targets),
            side=self.side, rolled_over=self.rolled_over,
        )


def _share(a: float, b: float, total: float) -> tuple[float, float]:
    """Two wheels of one side carrying `total`: neither goes below zero."""
    if total <= 0.0:
        return 0.0, 0.0
    if a < 0.0:
        return 0.0, total
    if b < 0.0:
        return total, 0.0
    return a, b
