"""Independent numpy/scipy reference of the prediction model and the condensed QP.

Written from the paper (eq. 9–16, App. B, App. C) without looking at the Rust code's structure:
the explicit state equations are written out directly, and the QP is built in the paper's full
form over all N_p moves (C.1–C.15) and only then reduced to the N_c distinct moves by the
selection matrix of eq. 19.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm, block_diag

G = 9.81


def slip_angles(p, u, v, r, delta):
    return delta - np.arctan((v + p.l_f * r) / u), -np.arctan((v - p.l_r * r) / u)


def explicit_model(p, u, v, r, delta):
    """ẋ = A_c x + B_c u written out row by row (not through E)."""
    c, s = np.cos(delta), np.sin(delta)
    hr = p.h_cg - p.h_roll_axis
    cf, cr = p.c_alpha_f, p.c_alpha_r
    # r-dot and v-dot rows (eq. 9, 11, 12)
    rdot = np.array([0.0, 0.0, cf * p.l_f * c, -cr * p.l_r, 0.0, 0.0]) / p.i_z
    vdot = np.array([-u, 0.0, cf * c / p.m, cr / p.m, 0.0, 0.0])
    b_r = np.array([-p.w_f * c / 2 + p.l_f * s, p.w_f * c / 2 + p.l_f * s, -p.w_r / 2, p.w_r / 2, 0.0]) / (p.r_e * p.i_z)
    # slip-angle rates: total derivative of atan((v ± L r)/u) at constant u, δ (eq. 13, 14)
    qf = (v + p.l_f * r) / u
    qr = (v - p.l_r * r) / u
    dafdv, dafdr = -1.0 / (u * (1 + qf**2)), -p.l_f / (u * (1 + qf**2))
    dardv, dardr = -1.0 / (u * (1 + qr**2)), p.l_r / (u * (1 + qr**2))
    af_row = dafdv * vdot + dafdr * rdot
    ar_row = dardv * vdot + dardr * rdot
    # roll (eq. 2) with a_y from eq. 12
    j = p.i_xx + p.m_s * hr**2
    ay = np.array([0.0, 0.0, cf * c / p.m, cr / p.m, 0.0, 0.0])
    phidd = (p.m_s * hr * ay + np.array([0, 0, 0, 0, -p.b_phi, -(p.k_phi - p.m_s * G * hr)])) / j
    phid = np.array([0, 0, 0, 0, 1.0, 0])
    Ac = np.vstack([rdot, vdot, af_row, ar_row, phidd, phid])
    Bc = np.zeros((6, 5))
    Bc[0] = b_r
    Bc[2] = dafdr * b_r
    Bc[3] = dardr * b_r
    C = np.array([[0, 0, 2 * hr * cf * c / (p.m * p.l_s * G), 2 * hr * cr / (p.m * p.l_s * G), 0, 2 * hr / p.l_s]])
    return Ac, Bc, C


def discretise(Ac, Bc, ts):
    n, m = Bc.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = Ac
    M[:n, n:] = Bc
    E = expm(M * ts)
    return E[:n, :n], E[:n, n:]


def output_row(p, t, C):
    """The tuning's RI output from eq. 16's row: λ·(eq. 16) + (1 − λ)·2(k_φ·φ + b_φ·φ̇)/(m_s·g·l_s),
    λ = 1 (eq16), 0 (suspension) or the vehicle's direct share (load_transfer)."""
    lam = {"eq16": 1.0, "suspension": 0.0, "load_transfer": p.ri_direct_share}[t.ri_output]
    k = 2.0 / (p.m_s * G * p.l_s)
    return lam * C + (1.0 - lam) * np.array([[0, 0, 0, 0, k * p.b_phi, k * p.k_phi]])


def condensed(p, t, u, x0, delta, drv, prev, brake=np.zeros(4)):
    """Paper App. C in full (N_p moves), then reduced with u_k = u_{N_c} for k > N_c."""
    Ac, Bc, C = explicit_model(p, u, x0[1], x0[0], delta)
    C = output_row(p, t, C)
    Ad, Bd = discretise(Ac, Bc, t.ts)
    n_p, n_c = t.n_p, t.n_c
    R = np.diag([t.r_t] * 4 + [t.r2_eps])
    T = np.diag([t.t_t] * 4 + [t.t_eps])
    w = np.array([0, 0, 0, 0, t.r1_eps])
    v = np.append(drv, 0.0)
    Rb, Tb = block_diag(*[R] * n_p), block_diag(*[T] * n_p)
    wb, vb, upb = np.tile(w, n_p), np.tile(v, n_p), np.tile(prev, n_p)
    # C.9–C.12
    Sx = np.vstack([C @ np.linalg.matrix_power(Ad, k) for k in range(1, n_p + 1)])
    Su = np.zeros((n_p, 5 * n_p))
    for k in range(n_p):
        for j in range(k + 1):
            Su[k, 5 * j:5 * j + 5] = C @ np.linalg.matrix_power(Ad, k - j) @ Bd
    # eq. 19 as a selection matrix: ū = M z
    M = np.zeros((5 * n_p, 5 * n_c))
    for k in range(n_p):
        i = min(k, n_c - 1)
        M[5 * k:5 * k + 5, 5 * i:5 * i + 5] = np.eye(5)
    # C.7
    Hfull = Rb + Tb
    gfull = wb - Rb @ vb - Tb @ upb
    # C.13–C.15 with the slack selector b̄
    bbar = np.zeros((n_p, 5 * n_p))
    for k in range(n_p):
        bbar[k, 5 * k + 4] = 1.0
    Au = np.vstack([-bbar + Su, -bbar - Su])
    ri = np.full(n_p, t.ri_max)
    yfree = Sx @ x0
    bu = np.concatenate([ri - yfree, ri + yfree])
    H = M.T @ Hfull @ M
    g = M.T @ gfull
    A = Au @ M
    # the layout's box (docs/theory.md §11): the motors, and the brakes below them by default
    assert t.actuators in ("in_wheel_awd", "in_wheel_awd_brakes"), t.actuators
    lo = p.t_min - (p.brake_max if t.actuators == "in_wheel_awd_brakes" else 0.0)
    lb1 = np.append(lo + brake, 0.0)
    ub1 = np.append(p.t_max + brake, t.slack_max)
    return H, g, A, bu, np.tile(lb1, n_c), np.tile(ub1, n_c), Sx, Su @ M


def close(a, b, rel=1e-9):
    """Matrix-wise relative closeness: |a − b| ≤ rel·max|b| elementwise (plus rel·|b|)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.max(np.abs(b)), 1e-300)
    return np.all(np.abs(a - b) <= rel * (scale + np.abs(b))), np.max(np.abs(a - b)) / scale
