"""The same MPC step with the stacks a controls engineer would otherwise pick, beside rollmpc, on
the recorded operating points (benches/data), all measured in one run.

    pip install '.[bench]' && python benches/compare.py [--markdown docs/performance_table.md]

The reference step here is written in numpy/scipy (scipy.linalg.expm, vectorised condensing) and
solved by DAQP, OSQP, clarabel's Python package and quadprog, and in CasADi (the model,
discretisation and condensing as one SX function, solved by its bundled qpOASES, hot-started);
both implement the paper's options (no steer preview, the four motors only), and rollmpc runs
with the same options here; each answer is checked against
rollmpc's (first move within 1 N·m, objective within 1e-6 relative plus 1e-8 absolute, clarabel's gap tolerance), with the variables scaled to
kN·m (as rollmpc does) and, to show why that matters, unscaled.
"""
from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.linalg import expm

import rollmpc
from rollmpc.plants.ours.params import PlantParams

G = 9.81
DATA = Path(__file__).parent / "data"


def load(name, reference=True):
    """The trace's vehicle, tuning and points; `reference`: with the paper's options (below)."""
    path = DATA / f"{name}.csv"
    header = path.read_text().splitlines()[0]
    kv = dict(x.split("=") for x in header[1:].split())
    pts = np.loadtxt(path, delimiter=",", skiprows=2)
    veh = PlantParams.paper_equinox(float(kv["h_cg"])).prediction_params()
    # the paper's options, which the reference stacks here implement: no steer preview, the
    # four motors only, eq. 16 (rollmpc's QP is then the same to rounding: tests/test_compare.py)
    tune = getattr(rollmpc.MpcTuning, kv["tuning"])()
    if reference:
        tune = tune.replace(steer_preview=0.0, actuators="in_wheel_awd", ri_output="eq16")
    return veh, tune, pts


def numpy_qp(p, t, pt, prev):
    """Model (docs/theory.md §4), discretisation (eq. B.6) and condensed QP (App. C) in numpy/scipy."""
    u, v, r, roll, rr, d = pt[:6]
    drv = pt[6:10]
    c, s = np.cos(d), np.sin(d)
    hr = p.h_cg - p.h_roll_axis
    Df, Dr = u + (v + p.l_f * r) ** 2 / u, u + (v - p.l_r * r) ** 2 / u
    E = np.eye(6)
    E[0, 0] = p.i_z
    E[2, :2] = [p.l_f / Df, 1 / Df]
    E[3, :2] = [-p.l_r / Dr, 1 / Dr]
    E[4, 4:] = [p.i_xx + p.m_s * hr**2, p.b_phi]
    A = np.zeros((6, 6))
    A[0, 2:4] = [p.c_alpha_f * p.l_f * c, -p.c_alpha_r * p.l_r]
    A[1, :4] = [-u, 0, p.c_alpha_f * c / p.m, p.c_alpha_r / p.m]
    A[4, 2:4] = [p.c_alpha_f * c * p.m_s * hr / p.m, p.c_alpha_r * p.m_s * hr / p.m]
    A[4, 5] = p.m_s * G * hr - p.k_phi
    A[5, 4] = 1.0
    B = np.zeros((6, 5))
    B[0, :4] = np.array([2 * p.l_f * s - p.w_f * c, 2 * p.l_f * s + p.w_f * c, -p.w_r, p.w_r]) / (2 * p.r_e)
    k = 2 * hr / (p.m * p.l_s * G)
    C = np.array([0, 0, k * p.c_alpha_f * c, k * p.c_alpha_r, 0, 2 * hr / p.l_s])
    M = np.zeros((11, 11))
    M[:6, :6] = np.linalg.solve(E, A) * t.ts
    M[:6, 6:] = np.linalg.solve(E, B) * t.ts
    Ed = expm(M)
    Ad, Bd = Ed[:6, :6], Ed[:6, 6:]
    L = p.l_f + p.l_r
    lim = t.friction_limit * p.m * G * np.array([p.l_r / L / p.c_alpha_f, p.l_f / L / p.c_alpha_r])
    af, ar = d - np.arctan((v + p.l_f * r) / u), -np.arctan((v - p.l_r * r) / u)
    if t.friction_limit > 0:  # 0: the slip angles are not clipped (as rollcore's model_state)
        af, ar = np.clip(af, -lim[0], lim[0]), np.clip(ar, -lim[1], lim[1])
    x0 = np.array([r, v, af, ar, rr, roll])
    n_p, n_c = t.n_p, t.n_c
    # rows C A^k, k = 0..N_p
    CA = np.empty((n_p + 1, 6))
    CA[0] = C
    for i in range(1, n_p + 1):
        CA[i] = CA[i - 1] @ Ad
    h = CA[:n_p] @ Bd[:, :4]                  # Markov parameters, (N_p, 4)
    yfree = CA[1:] @ x0
    kk = np.arange(n_p)[:, None]
    Phi = np.zeros((n_p, 5 * n_c))
    for i in range(n_c - 1):
        lag = kk[:, 0] - i
        Phi[lag >= 0, 5 * i:5 * i + 4] = h[lag[lag >= 0]]
    csum = np.cumsum(h, axis=0)
    last = n_c - 1
    lag = kk[:, 0] - last
    Phi[lag >= 0, 5 * last:5 * last + 4] = csum[lag[lag >= 0]]
    blk = np.minimum(np.arange(n_p), n_c - 1)
    Aeps = np.zeros((n_p, 5 * n_c))
    Aeps[np.arange(n_p), 5 * blk + 4] = -1.0
    Ain = np.vstack([Phi + Aeps, -Phi + Aeps])
    bin_ = np.concatenate([t.ri_max - yfree, t.ri_max + yfree])
    mult = np.ones(n_c)
    mult[-1] = n_p - n_c + 1
    rw = np.array([t.r_t] * 4 + [t.r2_eps])
    tw = np.array([t.t_t] * 4 + [t.t_eps])
    vv = np.append(drv, 0.0)
    w = np.array([0, 0, 0, 0, t.r1_eps])
    H = np.repeat(mult, 5) * np.tile(rw + tw, n_c)
    g = np.repeat(mult, 5) * np.tile(w - rw * vv - tw * prev, n_c)
    lb = np.tile(np.append(np.full(4, p.t_min), 0.0), n_c)
    ub = np.tile(np.append(np.full(4, p.t_max), t.slack_max), n_c)
    return H, g, Ain, bin_, lb, ub


def casadi_qp(p, t):
    """The same model, discretisation and condensed QP as ``numpy_qp``, built as one CasADi SX
    function of the operating point and the previous move, in kN·m (as rollmpc scales it).
    Returns (function (point[10], prev[5]) -> (g, A, b), H's diagonal, lb, ub). CasADi's SX has no
    matrix exponential (its ``expm`` needs the SLICOT plugin, not in the PyPI wheel): the ZOH
    here is scaling and squaring (2⁻⁶, |M|·2⁻⁶ ≤ 0.03 at min_speed) of a 10-term Taylor series,
    within 1e-15 of scipy's expm on these points."""
    import casadi as ca

    pt, prev = ca.SX.sym("pt", 10), ca.SX.sym("prev", 5)
    u, v, r, roll, rr, d = (pt[i] for i in range(6))
    c, s = ca.cos(d), ca.sin(d)
    hr = p.h_cg - p.h_roll_axis
    Df, Dr = u + (v + p.l_f * r) ** 2 / u, u + (v - p.l_r * r) ** 2 / u
    E = ca.SX.eye(6)
    E[0, 0] = p.i_z
    E[2, 0], E[2, 1], E[3, 0], E[3, 1] = p.l_f / Df, 1 / Df, -p.l_r / Dr, 1 / Dr
    E[4, 4], E[4, 5] = p.i_xx + p.m_s * hr**2, p.b_phi
    A = ca.SX.zeros(6, 6)
    A[0, 2], A[0, 3] = p.c_alpha_f * p.l_f * c, -p.c_alpha_r * p.l_r
    A[1, 0], A[1, 2], A[1, 3] = -u, p.c_alpha_f * c / p.m, p.c_alpha_r / p.m
    A[4, 2], A[4, 3] = p.c_alpha_f * c * p.m_s * hr / p.m, p.c_alpha_r * p.m_s * hr / p.m
    A[4, 5], A[5, 4] = p.m_s * G * hr - p.k_phi, 1.0
    B = ca.SX.zeros(6, 5)
    for w, arm in enumerate([2 * p.l_f * s - p.w_f * c, 2 * p.l_f * s + p.w_f * c, -p.w_r, p.w_r]):
        B[0, w] = arm / (2 * p.r_e)
    k = 2 * hr / (p.m * p.l_s * G)
    C = ca.horzcat(0, 0, k * p.c_alpha_f * c, k * p.c_alpha_r, 0, 2 * hr / p.l_s)
    Einv = ca.inv(E)  # SX has no linear solve; E is 6×6 with 6 off-diagonal entries
    M = ca.SX.zeros(11, 11)
    M[:6, :6], M[:6, 6:] = Einv @ A * t.ts, Einv @ B * t.ts
    term = Ed = ca.SX.eye(11)
    for j in range(1, 11):
        term = term @ (M / 64.0) / j
        Ed = Ed + term
    for _ in range(6):
        Ed = Ed @ Ed
    Ad, Bd = Ed[:6, :6], Ed[:6, 6:10]
    af, ar = d - ca.atan((v + p.l_f * r) / u), -ca.atan((v - p.l_r * r) / u)
    if t.friction_limit > 0:
        L = p.l_f + p.l_r
        lim = t.friction_limit * p.m * G * np.array([p.l_r / L / p.c_alpha_f, p.l_f / L / p.c_alpha_r])
        af, ar = ca.fmin(ca.fmax(af, -lim[0]), lim[0]), ca.fmin(ca.fmax(ar, -lim[1]), lim[1])
    x0 = ca.vertcat(r, v, af, ar, rr, roll)
    n_p, n_c = t.n_p, t.n_c
    CA = [C]
    for _ in range(n_p):
        CA.append(CA[-1] @ Ad)
    h = [CA[i] @ Bd * 1000.0 for i in range(n_p)]  # Markov parameters per kN·m
    zero = ca.SX.zeros(1, 4)
    rows = []
    for kk in range(n_p):
        blocks = []
        for i in range(n_c):
            if kk < i:
                blk = zero
            elif i < n_c - 1:
                blk = h[kk - i]
            else:  # the last move holds to the end of the horizon
                blk = sum(h[: kk - i + 1], zero)
            blocks += [blk, ca.SX(0.0)]
        rows.append(ca.horzcat(*blocks))
    Phi = ca.vertcat(*rows)
    blk = np.minimum(np.arange(n_p), n_c - 1)
    Aeps = np.zeros((n_p, 5 * n_c))
    Aeps[np.arange(n_p), 5 * blk + 4] = -1.0
    yfree = ca.vertcat(*[CA[i + 1] @ x0 for i in range(n_p)])
    mult = np.ones(n_c)
    mult[-1] = n_p - n_c + 1
    rw, tw = np.array([t.r_t] * 4 + [t.r2_eps]), np.array([t.t_t] * 4 + [t.t_eps])
    dsc = np.array([1000.0] * 4 + [1.0])
    gblk = (np.array([0, 0, 0, 0, t.r1_eps]) - rw * ca.vertcat(pt[6:10], 0.0) - tw * prev) * dsc
    fn = ca.Function("rollmpc_qp", [pt, prev], [ca.vertcat(*[mult[i] * gblk for i in range(n_c)]),
                                                 ca.vertcat(Phi + Aeps, -Phi + Aeps),
                                                 ca.vertcat(t.ri_max - yfree, t.ri_max + yfree)])
    H = np.repeat(mult, 5) * np.tile((rw + tw) * dsc * dsc, n_c)
    lb = np.tile(np.append(np.full(4, p.t_min / 1000.0), 0.0), n_c)
    ub = np.tile(np.append(np.full(4, p.t_max / 1000.0), t.slack_max), n_c)
    return fn, H, lb, ub


class CasadiStack:
    """The step as a CasADi user would write it: ``casadi_qp``'s function, then qpOASES through
    ``casadi.conic`` (qpOASES's own hot start: CasADi keeps its solver between calls, and the
    last primal and dual solution is passed as x0, lam_x0, lam_a0). HPIPM is not here: its
    ``casadi.conic`` plugin takes an optimal-control structure only ([x0 u0 x1 …] with the
    dynamics as equality rows), and refuses the condensed QP, also posed as one stage with a
    dummy state ("specified structure of A does not correspond to what the interface can
    handle", casadi 3.7–3.8)."""

    def __init__(self, veh, tune):
        import casadi as ca

        self.fn, self.h, self.lb, self.ub = casadi_qp(veh, tune)
        self.qp = ca.conic("rollmpc", "qpoases", {"h": ca.Sparsity.diag(len(self.h)), "a": self.fn.sparsity_out(1)},
                           {"printLevel": "none", "error_on_fail": False})
        self.last = None

    def build(self, pt, prev):
        return self.fn(pt[:10], prev)

    def solve(self, g, A, b):
        args = dict(h=np.diag(self.h), g=g, a=A, lba=-np.inf, uba=b, lbx=self.lb, ubx=self.ub)
        if self.last is not None:
            args.update(x0=self.last["x"], lam_x0=self.last["lam_x"], lam_a0=self.last["lam_a"])
        sol = self.qp(**args)
        if not self.qp.stats()["success"]:
            self.last = None
            return None
        self.last = sol
        return np.array(sol["x"]).ravel() * np.where(np.arange(len(self.h)) % 5 < 4, 1000.0, 1.0)


def solve_daqp(H, g, A, b, lb, ub):
    import daqp
    x, _, flag, _ = daqp.solve(np.diag(H), g, A, np.concatenate([ub, b]), np.concatenate([lb, np.full(len(b), -1e30)]),
                               np.zeros(len(ub) + len(b), dtype=np.int32))
    return x if flag >= 1 else None


def solve_osqp(H, g, A, b, lb, ub):
    import osqp
    n = len(g)
    P = sp.diags(H).tocsc()
    Aall = sp.vstack([sp.csc_matrix(A), sp.eye(n)]).tocsc()
    l = np.concatenate([np.full(len(b), -np.inf), lb])
    u = np.concatenate([b, ub])
    prob = osqp.OSQP()
    prob.setup(P, g, Aall, l, u, verbose=False, eps_abs=1e-9, eps_rel=1e-9, polishing=True, max_iter=20000)
    res = prob.solve()
    return res.x if str(res.info.status).lower().startswith("solved") else None


def solve_clarabel_py(H, g, A, b, lb, ub):
    import clarabel
    n = len(g)
    P = sp.diags(H).tocsc()
    Aall = sp.vstack([sp.csc_matrix(A), sp.eye(n), -sp.eye(n)]).tocsc()
    bb = np.concatenate([b, ub, -lb])
    st = clarabel.DefaultSettings()
    st.verbose = False
    s = clarabel.DefaultSolver(P, g, Aall, bb, [clarabel.NonnegativeConeT(len(bb))], st)
    sol = s.solve()
    return np.array(sol.x) if str(sol.status) == "Solved" else None


def solve_quadprog(H, g, A, b, lb, ub):
    import quadprog
    n = len(g)
    Cm = np.vstack([-A, np.eye(n), -np.eye(n)]).T
    return quadprog.solve_qp(np.diag(H), -g, Cm, np.concatenate([-b, lb, -ub]))[0]


SOLVERS = {"DAQP": solve_daqp, "OSQP": solve_osqp, "clarabel (Python)": solve_clarabel_py, "quadprog": solve_quadprog}


def scaled(fn, H, g, A, b, lb, ub):
    d = np.where(np.arange(len(g)) % 5 < 4, 1000.0, 1.0)
    z = fn(H * d * d, g * d, A * d, b, lb / d, ub / d)
    return None if z is None else z * d


def note_agreement(a, z, z_ref, obj):
    """Adds one answer to a solver's tally a = [failed, disagreeing, max Δ first move [N·m], max Δ
    objective]: the objective's difference relative, with an absolute floor of clarabel's gap
    tolerance 1e-8 (where nothing is active the optimum is the driver torque, objective ≈ 0)."""
    if z is None:
        a[0] += 1
        return
    dmove = float(np.max(np.abs(z[:4] - z_ref[:4])))
    dabs = abs(obj(z) - obj(z_ref))
    a[2], a[3] = max(a[2], dmove), max(a[3], min(dabs / max(abs(obj(z_ref)), 1e-300), dabs / 1e-2))
    a[1] += bool(dmove > 1.0 or dabs > 1e-6 * abs(obj(z_ref)) + 1e-8)


def pct(x, q):
    return float(np.percentile(np.asarray(x) * 1e6, q))


def solver_table() -> tuple[str, str]:
    """The QPs the MPC built on the recorded traces (``RolloverMpc.last_qp``, exactly) solved by
    rollmpc's active set (hot, as in the MPC, and cold), its dense interior point, clarabel, and
    DAQP (hot: one ``daqp.Model`` updated step by step, which keeps its working set; cold:
    ``daqp.solve``). Solve times are each solver's own (Rust ``Instant`` for rollmpc, DAQP's
    ``solve_time``); "Python call" adds the call from Python. qpOASES: no package on PyPI reaches
    it as a package of its own; CasADi's bundled qpOASES is in ``main``'s table."""
    import daqp
    rec = {}
    n_points = 0

    def note(key, t_solver, t_call, iters, z, z_ref):
        r = rec.setdefault(key, {"solve": [], "call": [], "iters": [], "dmove": 0.0, "failed": 0})
        r["solve"].append(t_solver)
        r["call"].append(t_call)
        r["iters"].append(iters)
        if z is None:
            r["failed"] += 1
        else:
            r["dmove"] = max(r["dmove"], float(np.max(np.abs(np.asarray(z)[:4] - z_ref[:4]))))

    for trace in ("fishhook_50mph", "dlc_55kmh"):
        veh, tune, pts = load(trace, reference=False)
        mpc = rollmpc.RolloverMpc(veh, tune)
        hot, cold = rollmpc._core.QpRunner(veh, tune), rollmpc._core.QpRunner(veh, tune)
        model = None
        n_points += len(pts)
        for pt in pts:
            mpc.step(*pt[:6], pt[6:10])
            H, g, A, b, lb, ub = mpc.last_qp()
            h = np.diag(H).copy() if H.ndim == 2 else H
            _, _, _, z_ref = hot.solve(mpc, "clarabel")
            for key, runner, kind in (("rollmpc active set, hot", hot, "active_set"),
                                      ("rollmpc active set, cold", cold, "active_set"),
                                      ("rollmpc dense interior point", hot, "dense"),
                                      ("rollmpc clarabel", hot, "clarabel")):
                if runner is cold:
                    cold.forget()
                t0 = time.perf_counter()
                st, it, dt, z = runner.solve(mpc, kind)
                call = time.perf_counter() - t0
                note(key, dt, call, it, z if st == "solved" else None, z_ref)
            # DAQP on the same problem in kN·m (as rollmpc scales it)
            d = np.where(np.arange(len(g)) % 5 < 4, 1000.0, 1.0)
            Hs, gs, As = np.diag(h * d * d), g * d, A * d
            bu, bl = np.concatenate([ub / d, b]), np.concatenate([lb / d, np.full(len(b), -1e30)])
            t0 = time.perf_counter()
            if model is None:
                model = daqp.Model()
                model.setup(Hs, gs, As, bu, bl, np.zeros(len(bu), dtype=np.int32))
            else:
                model.update(H=Hs, f=gs, A=As, bupper=bu, blower=bl)
            x, _, flag, info = model.solve()
            call = time.perf_counter() - t0
            note("DAQP, hot (Model reused)", info["solve_time"], call, info["iterations"], x * d if flag >= 1 else None, z_ref)
            t0 = time.perf_counter()
            x, _, flag, info = daqp.solve(Hs, gs, As, bu, bl, np.zeros(len(bu), dtype=np.int32))
            call = time.perf_counter() - t0
            note("DAQP, cold (daqp.solve)", info["solve_time"], call, info["iterations"], x * d if flag >= 1 else None, z_ref)
    base = np.median(rec["rollmpc active set, hot"]["solve"])
    base99 = pct(rec["rollmpc active set, hot"]["solve"], 99)
    doc = [f"The {n_points} QPs the MPC built on the recorded traces (its own options), one run; each solver's own "
           "solve time over rollmpc's active set (hot) in the same run:", "",
           "| QP solver | p50 / active set | p99 / active set | mean iterations | failed | max Δ first move vs clarabel N·m |",
           "|---|---|---|---|---|---|"]
    for key, r in rec.items():
        doc.append(f"| {key} | {np.median(r['solve']) / base:.2f} | {pct(r['solve'], 99) / base99:.2f} | "
                   f"{np.mean(r['iters']):.1f} | {r['failed']} | {r['dmove']:.2g} |")
    lines = [f"The {n_points} QPs the MPC built on the recorded traces, one run (`python benches/compare.py`):", "",
             "| QP solver | solve p50 µs | solve p99 µs | p50 / active set (hot) | Python call p50 µs | mean iterations | failed | max Δ first move vs clarabel N·m |",
             "|---|---|---|---|---|---|---|---|"]
    for key, r in rec.items():
        lines.append(f"| {key} | {pct(r['solve'], 50):.2f} | {pct(r['solve'], 99):.2f} | {np.median(r['solve']) / base:.2f} | "
                     f"{pct(r['call'], 50):.1f} | {np.mean(r['iters']):.1f} | {r['failed']} | {r['dmove']:.2g} |")
    lines.append("")
    # the printed table, and its ratios-only form for --markdown
    return "\n".join(lines), "\n".join(doc)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--markdown", help="write the table as markdown to this file")
    ap.add_argument("--solvers-only", action="store_true", help="only the table of QP solvers on the same QPs")
    args = ap.parse_args()
    table, table_doc = solver_table()
    print(table)
    if args.solvers_only:
        return
    rows = {}
    agree = {}
    n_points = 0
    for trace in ("fishhook_50mph", "dlc_55kmh"):
        veh, tune, pts = load(trace)
        mpc = rollmpc.RolloverMpc(veh, tune)
        mpc_cl = rollmpc.RolloverMpc(veh, tune.replace(solver="clarabel"))
        cas = CasadiStack(veh, tune)
        prev = None
        n_points += len(pts)
        for pt in pts:
            t0 = time.perf_counter()
            out = mpc.step(*pt[:6], pt[6:10])
            wall = time.perf_counter() - t0
            rows.setdefault("rollmpc.RolloverMpc.step (Python call)", []).append(wall)
            rows.setdefault("rollmpc step, Rust time (solve_time_s)", []).append(out.solve_time_s)
            rows.setdefault("Python call overhead", []).append(wall - out.solve_time_s)
            t0 = time.perf_counter()
            out_cl = mpc_cl.step(*pt[:6], pt[6:10])
            rows.setdefault("rollmpc step, solver='clarabel' (Python call)", []).append(time.perf_counter() - t0)
            assert np.max(np.abs(out_cl.torque - out.torque)) < 0.5
            z_ref = mpc.last_solution()[0]
            pv = np.append(pt[6:10], 0.0) if prev is None else prev
            t0 = time.perf_counter()
            H, g, A, b, lb, ub = numpy_qp(veh, tune, pt, pv)
            rows.setdefault("numpy/scipy model + condensing", []).append(time.perf_counter() - t0)
            obj = lambda z: 0.5 * np.sum(H * z * z) + g @ z  # noqa: E731
            t0 = time.perf_counter()
            gc, Ac, bc = cas.build(pt, pv)
            rows.setdefault("CasADi model + condensing (SX function)", []).append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            zc = cas.solve(gc, Ac, bc)
            rows.setdefault("QP solve: CasADi qpOASES, hot", []).append(time.perf_counter() - t0)
            rows.setdefault("CasADi step (model + condensing + qpOASES)", []).append(
                rows["CasADi model + condensing (SX function)"][-1] + rows["QP solve: CasADi qpOASES, hot"][-1])
            note_agreement(agree.setdefault("CasADi qpOASES, hot", [0, 0, 0.0, 0.0]), zc, z_ref, obj)
            for name, fn in SOLVERS.items():
                for scale in (True, False):
                    key = f"{name}{'' if scale else ', unscaled'}"
                    t0 = time.perf_counter()
                    try:
                        z = scaled(fn, H, g, A, b, lb, ub) if scale else fn(H, g, A, b, lb, ub)
                    except Exception:  # noqa: BLE001 - a solver error counts as a failure
                        z = None
                    rows.setdefault(f"QP solve: {key}", []).append(time.perf_counter() - t0)
                    note_agreement(agree.setdefault(key, [0, 0, 0.0, 0.0]), z, z_ref, obj)
            prev = z_ref[:5].copy() if out.status in ("solved", "almost_solved") else np.append(pt[6:10], 0.0)
    base = np.median(rows["rollmpc.RolloverMpc.step (Python call)"])
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    lines = [f"{n_points} recorded MPC steps (controlled fishhook 50 mph + DLC 55 km/h), one run, {cpu}, "
             f"Python {platform.python_version()}", "",
             "| stage / solver | p50 µs | p99 µs | p50 / rollmpc step | failed | disagree | max Δ first move N·m | max Δ objective (rel.) |",
             "|---|---|---|---|---|---|---|---|"]
    for key, t in rows.items():
        solver = key.removeprefix("QP solve: ")
        a = agree.get(solver)
        extra = f"{a[0]} | {a[1]} | {a[2]:.2g} | {a[3]:.2g}" if a else "| | |"
        if not a:
            extra = " | | | "
        lines.append(f"| {key} | {pct(t, 50):.1f} | {pct(t, 99):.1f} | {np.median(t) / base:.2f} | {extra} |")
    text = "\n".join(lines) + "\n\n" + table
    print(text)
    if args.markdown:
        # the ratios only: a wall time on a shared VM says little, a ratio in one run carries over
        base99 = pct(rows["rollmpc.RolloverMpc.step (Python call)"], 99)
        doc = [f"{n_points} recorded MPC steps (controlled fishhook 50 mph + DLC 55 km/h), one run; the paper's "
               "options (no steer preview, motors only) for every stack; time over rollmpc's step called from Python:", "",
               "| stage / solver | p50 / rollmpc step | p99 / rollmpc step | failed | disagree | max Δ first move N·m | max Δ objective (rel.) |",
               "|---|---|---|---|---|---|---|"]
        for key, t in rows.items():
            a = agree.get(key.removeprefix("QP solve: "))
            extra = f"{a[0]} | {a[1]} | {a[2]:.2g} | {a[3]:.2g}" if a else " | | | "
            doc.append(f"| {key} | {np.median(t) / base:.2f} | {pct(t, 99) / base99:.2f} | {extra} |")
        Path(args.markdown).write_text("\n".join(doc) + "\n\n" + table_doc + "\n")


if __name__ == "__main__":
    main()
