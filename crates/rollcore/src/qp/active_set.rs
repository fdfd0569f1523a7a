//! A dual active-set solver for the condensed QP (docs/theory.md §5), after Goldfarb and Idnani
//! (1983), "A numerically stable dual method for solving strictly convex quadratic programs",
//! Math. Programming 27, 1–33: start from the unconstrained minimiser −H⁻¹g, add the most
//! violated constraint, step in the primal and dual until it is satisfied, dropping a constraint
//! whose multiplier would turn negative. Every iterate is the minimiser over its working set, so
//! the objective rises monotonically and the method ends after finitely many steps; it needs no
//! feasible start, which is what makes a hot start simple:
//!
//! **Hot start.** The previous step's working set W is added first, each constraint with the
//! full step that makes it an equality (the equality-constrained minimiser over W, with its
//! multipliers). If a multiplier is negative the set is not dual feasible: the method starts
//! cold instead, and the dual method goes on as from any cold start. (Taking the old set's
//! violated constraints first after a failed hot start was tried: it took more factor updates
//! on the random states of `cargo bench --bench mpc_step` — 21.7 against 19.0 a solve — and
//! no fewer on the recorded traces; a cold start takes 10.0 there.) The working set is kept by constraint
//! identity (the soft row of prediction step k, the bound of variable j), not shifted: with
//! N_c = 3 move blocks the blocks are not a time shift of each other, and at T_s = 20 ms the
//! operating point moves little between steps, so the same constraints stay active.
//!
//! **Representation.** With H = L·Lᵀ (L diagonal here: H is) and N the normals of the working
//! set, J = L⁻ᵀ·Q and R come from the QR factors of L⁻¹·N: Jᵀ·N = [R; 0]. Adding a constraint
//! appends a column to R after Givens rotations of J's trailing columns; dropping one removes a
//! column of R and restores its triangle by Givens rotations of rows, applied to J's columns too.
//! Nothing is refactored from scratch inside a solve. J is column-major (the rotations and the
//! step z = J₂·d₂ run along contiguous columns).
//!
//! Constraints are taken as nᵢᵀz ≥ bᵢ: the soft rows aᵢᵀz ≤ bᵢ as −aᵢᵀz ≥ −bᵢ, the bounds as
//! −z_j ≥ −ub_j and z_j ≥ lb_j, an open differential's rows ±(z_a − z_b) ≤ B as ∓(z_a − z_b) ≥ −B
//! (indexed after the bounds, added like soft rows in a hot start). Variables are scaled as by every solver here (`super::scales`).
//! Every buffer is allocated at construction; a solve allocates nothing and, for the same inputs
//! and the same previous working set, takes the same steps.

use ::clarabel::solver::SolverStatus;

use super::{scales, to_si, QpSolver, QpStatus};
use crate::condense::CondensedQp;

/// A constraint is violated when its slack is below −FEAS_TOL (scaled units: RI for the soft
/// rows, kN·m and the slack's own unit for the bounds).
const FEAS_TOL: f64 = 1e-10;
/// The hot start is tried when no soft row's bound b moved by more than this since the last
/// solve [RI]. Only the speed depends on it (both starts end at the one minimiser): on the
/// recorded traces at T_s = 20 ms the largest move of b in a step is 0.02 at the median and
/// 0.17 at p99 (the hot start succeeds on nearly every step there), on independent random
/// states 2.5 at the median and 0.7 at p5 (the old working set fails 85 % of the time, and a
/// failed hot start costs about as many factor updates as the cold start it then takes).
/// callgrind on `cargo bench --bench mpc_step -- --replay active_set [--random]`: 0.3, 0.5
/// and 1.0 are within 0.5 % of each other on both; without the gate the random states take
/// 21 % more instructions.
const HOT_START_JUMP: f64 = 1.0;
/// Below this ‖d₂‖² a constraint's normal lies in the span of the working set's.
const DEP_TOL: f64 = 1e-12;

/// The rotation (c, s) taking (a, b) to (h, 0), h = √(a² + b²) > 0. No hypot: these are O(1)
/// numbers, far from overflow, and hypot is slow.
#[inline]
fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let h = (a * a + b * b).sqrt();
    (h, a / h, b / h)
}

pub struct ActiveSetQp {
    n: usize,
    /// Soft rows (2·n_pairs).
    m_soft: usize,
    max_iter: u32,
    d: Vec<f64>,
    // scaled problem
    h: Vec<f64>,
    g: Vec<f64>,
    /// The soft rows by their structure (`CondensedQp`): row i of pair p = i mod n_pairs at
    /// prediction step k is ±Φ_k·x + s_p·ΣT_{block(k)} − ε_{block(k)} ≤ b_i in SI x = D·z, so
    /// the solver keeps Φ (N_p × n, column-major, unscaled) and evaluates every pair's Φ_k·x
    /// once for both of its rows instead of keeping the 2·n_pairs × n matrix A.
    phi: Vec<f64>,
    n_p: usize,
    n_c: usize,
    pair_s: Vec<f64>,
    b: Vec<f64>,
    /// Differential rows (`CondensedQp::diff`) and their bound (scaled).
    diff: Vec<[usize; 2]>,
    diff_bound: f64,
    /// Φ·x at the current z (N_p), and the block sums ΣT_b of x (N_c).
    phix: Vec<f64>,
    tsum: Vec<f64>,
    /// x = D·z, and a soft row's scaled normal.
    xs: Vec<f64>,
    row: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    // state
    z: Vec<f64>,
    j: Vec<f64>, // n × n, column-major
    r: Vec<f64>, // n × n, column-major, upper triangle used
    act: Vec<usize>,
    u: Vec<f64>,
    q: usize,
    is_active: Vec<bool>,
    /// Working set of the last solve, for the next one's hot start.
    prev: Vec<usize>,
    prev_len: usize,
    /// J and R after the bounds of a hot start alone, with the bounds and the H they belong to:
    /// they depend on nothing else (H is fixed by the tuning), so the next step with the same
    /// active bounds copies them instead of rotating them in again.
    cache_ids: Vec<usize>,
    cache_len: usize,
    cache_h: Vec<f64>,
    cache_j: Vec<f64>,
    cache_r: Vec<f64>,
    // work
    /// Slacks of every constraint at z, refreshed once per step of the dual method.
    sv: Vec<f64>,
    dv: Vec<f64>,
    zs: Vec<f64>,
    rv: Vec<f64>,
    keep: Vec<usize>,
    lam: Vec<f64>,
    /// Solution in SI units after a solve.
    pub x: Vec<f64>,
    /// Multipliers in SI units: soft rows, upper bounds, lower bounds.
    pub duals: Vec<f64>,
    /// Whether the last solve started from the previous working set.
    pub hot: bool,
    /// Factor updates (constraints rotated in or out) of the last solve.
    updates: u32,
}

enum Step {
    Done,
    Fail(SolverStatus),
}

impl ActiveSetQp {
    /// `max_iter` caps the dual method's steps in one solve (after the hot start).
    pub fn new(qp: &CondensedQp, max_iter: u32) -> Self {
        let n = qp.n_vars();
        let m_soft = qp.n_soft();
        let m = qp.n_rows();
        let v = |len| vec![0.0; len];
        Self {
            n,
            m_soft,
            max_iter,
            d: scales(n),
            h: v(n),
            g: v(n),
            phi: v(qp.n_p * n),
            n_p: qp.n_p,
            n_c: qp.n_c,
            pair_s: v(m_soft / 2),
            diff: qp.diff.clone(),
            diff_bound: 0.0,
            b: v(m_soft),
            phix: v(qp.n_p),
            tsum: v(qp.n_c),
            xs: v(n),
            row: v(n),
            lo: v(n),
            hi: v(n),
            z: v(n),
            j: v(n * n),
            r: v(n * n),
            act: vec![0; n],
            u: v(n),
            q: 0,
            is_active: vec![false; m],
            prev: vec![0; n],
            prev_len: 0,
            cache_ids: vec![0; n],
            cache_len: usize::MAX,
            cache_h: v(n),
            cache_j: v(n * n),
            cache_r: v(n * n),
            sv: v(m),
            dv: v(n),
            zs: v(n),
            rv: v(n),
            keep: vec![0; n],
            lam: v(m),
            x: v(n),
            duals: v(m),
            hot: false,
            updates: 0,
        }
    }

    /// Forgets the working set: the next solve starts cold (a new run).
    pub fn forget(&mut self) {
        self.prev_len = 0;
    }

    fn m(&self) -> usize {
        self.m_soft + 2 * self.n + 2 * self.diff.len()
    }

    /// Whether constraint i is a bound of one variable.
    #[inline]
    fn is_bound(&self, i: usize) -> bool {
        i >= self.m_soft && i < self.m_soft + 2 * self.n
    }

    /// Differential row i (≥ m_soft + 2n) as (pair, sign): sign·(z_a − z_b) ≤ B.
    #[inline]
    fn diff_row(&self, i: usize) -> (usize, f64) {
        let (q, nd) = (i - self.m_soft - 2 * self.n, self.diff.len());
        if q < nd {
            (q, 1.0)
        } else {
            (q - nd, -1.0)
        }
    }

    /// Slack nᵢᵀz − bᵢ of constraint i at z (≥ 0: satisfied).
    #[inline]
    fn slack(&self, i: usize) -> f64 {
        let n = self.n;
        if i < self.m_soft {
            let (np2, n_p) = (self.m_soft / 2, self.n_p);
            let (p, sign) = if i < np2 { (i, 1.0) } else { (i - np2, -1.0) };
            let k = p % n_p;
            let blk = crate::model::NU * crate::condense::block_of(k, self.n_c);
            let mut y = 0.0;
            for j in 0..n {
                y += self.phi[j * n_p + k] * self.d[j] * self.z[j];
            }
            let t: f64 = (0..4).map(|w| self.d[blk + w] * self.z[blk + w]).sum();
            self.b[i] - (sign * y + self.pair_s[p] * t - self.d[blk + 4] * self.z[blk + 4])
        } else if i < self.m_soft + n {
            let k = i - self.m_soft;
            self.hi[k] - self.z[k]
        } else if i < self.m_soft + 2 * n {
            let k = i - self.m_soft - n;
            self.z[k] - self.lo[k]
        } else {
            let (q, sign) = self.diff_row(i);
            let [a, b] = self.diff[q];
            self.diff_bound - sign * (self.z[a] - self.z[b])
        }
    }

    /// All slacks at z into `sv`: Φ·x in one pass over Φ's contiguous columns, then both rows
    /// of every pair from it.
    fn slacks(&mut self) {
        let (n, ms, n_p) = (self.n, self.m_soft, self.n_p);
        let z = &self.z;
        for ((x, d), z) in self.xs.iter_mut().zip(&self.d).zip(z) {
            *x = d * z;
        }
        self.phix.fill(0.0);
        for (col, x) in self.phi.chunks_exact(n_p).zip(&self.xs) {
            if *x != 0.0 {
                for (y, f) in self.phix.iter_mut().zip(col) {
                    *y += f * x;
                }
            }
        }
        for (b, t) in self.tsum.iter_mut().enumerate() {
            let u = &self.xs[crate::model::NU * b..crate::model::NU * b + 4];
            *t = u[0] + u[1] + u[2] + u[3];
        }
        let np2 = ms / 2;
        for p in 0..np2 {
            let k = p % n_p;
            let blk = crate::condense::block_of(k, self.n_c);
            let common = self.pair_s[p] * self.tsum[blk] - self.xs[crate::model::NU * blk + 4];
            let y = self.phix[k];
            self.sv[p] = self.b[p] - (y + common);
            self.sv[np2 + p] = self.b[np2 + p] - (common - y);
        }
        let (up, rest) = self.sv[ms..].split_at_mut(n);
        let (lo, dr) = rest.split_at_mut(n);
        for k in 0..n {
            up[k] = self.hi[k] - z[k];
            lo[k] = z[k] - self.lo[k];
        }
        let nd = self.diff.len();
        for (q, &[a, b]) in self.diff.iter().enumerate() {
            let t = z[a] - z[b];
            dr[q] = self.diff_bound - t;
            dr[nd + q] = self.diff_bound + t;
        }
    }

    /// dv = Jᵀ·nᵢ.
    fn jt_normal(&mut self, i: usize) {
        let n = self.n;
        if i < self.m_soft {
            self.soft_row(i);
            let row = &self.row;
            for (k, dk) in self.dv.iter_mut().enumerate() {
                let col = &self.j[k * n..(k + 1) * n];
                *dk = -col.iter().zip(row).map(|(c, a)| c * a).sum::<f64>();
            }
        } else if i < self.m_soft + 2 * n {
            let (row, sign) = if i < self.m_soft + n { (i - self.m_soft, -1.0) } else { (i - self.m_soft - n, 1.0) };
            for (k, dk) in self.dv.iter_mut().enumerate() {
                *dk = sign * self.j[k * n + row];
            }
        } else {
            // normal −sign·(e_a − e_b)
            let (q, sign) = self.diff_row(i);
            let [a, b] = self.diff[q];
            for (k, dk) in self.dv.iter_mut().enumerate() {
                *dk = -sign * (self.j[k * n + a] - self.j[k * n + b]);
            }
        }
    }

    /// Soft row i's normal in the scaled variables into `row`: (±Φ_k + s_p·1_T − e_ε)·D.
    fn soft_row(&mut self, i: usize) {
        let (np2, n_p) = (self.m_soft / 2, self.n_p);
        let (p, sign) = if i < np2 { (i, 1.0) } else { (i - np2, -1.0) };
        let k = p % n_p;
        let blk = crate::model::NU * crate::condense::block_of(k, self.n_c);
        for (j, r) in self.row.iter_mut().enumerate() {
            *r = sign * self.phi[j * n_p + k] * self.d[j];
        }
        for w in 0..4 {
            self.row[blk + w] += self.pair_s[p] * self.d[blk + w];
        }
        self.row[blk + 4] -= self.d[blk + 4];
    }

    fn cold_start(&mut self) {
        let n = self.n;
        self.j.fill(0.0);
        self.r.fill(0.0);
        for k in 0..n {
            self.j[k * n + k] = 1.0 / self.h[k].sqrt();
            self.z[k] = -self.g[k] / self.h[k];
        }
        for &i in &self.act[..self.q] {
            self.is_active[i] = false;
        }
        self.q = 0;
    }

    /// The step for constraint i from dv = Jᵀnᵢ: zs = J₂·d₂ (primal), rv = R⁻¹·d₁ (dual);
    /// returns ‖d₂‖² = zsᵀnᵢ.
    fn directions(&mut self) -> f64 {
        let (n, q) = (self.n, self.q);
        self.zs.fill(0.0);
        let mut ns = 0.0;
        for k in q..n {
            let dk = self.dv[k];
            ns += dk * dk;
            if dk != 0.0 {
                let col = &self.j[k * n..(k + 1) * n];
                for (z, c) in self.zs.iter_mut().zip(col) {
                    *z += dk * c;
                }
            }
        }
        for i in (0..q).rev() {
            let mut s = self.dv[i];
            for k in i + 1..q {
                s -= self.r[k * n + i] * self.rv[k];
            }
            self.rv[i] = s / self.r[i * n + i];
        }
        ns
    }

    /// Rotates J's columns k and k+1 by (c, s): the same rotation as the one applied to dv or R.
    fn rotate_j(&mut self, k: usize, c: f64, s: f64) {
        self.rotate_j_pair(k, k + 1, c, s);
    }

    /// Rotates J's columns p < k by (c, s).
    fn rotate_j_pair(&mut self, p: usize, k: usize, c: f64, s: f64) {
        let n = self.n;
        let (left, right) = self.j.split_at_mut(k * n);
        for (x, y) in left[p * n..(p + 1) * n].iter_mut().zip(&mut right[..n]) {
            let (xv, yv) = (*x, *y);
            *x = c * xv + s * yv;
            *y = -s * xv + c * yv;
        }
    }

    /// Moves the iterate by step t along the directions of the last `directions` call: the
    /// primal z by t·zs (when `primal`), the working set's multipliers by −t·rv.
    fn take_step(&mut self, t: f64, primal: bool) {
        if primal {
            for (z, s) in self.z.iter_mut().zip(&self.zs) {
                *z += t * s;
            }
        }
        for p in 0..self.q {
            self.u[p] -= t * self.rv[p];
        }
    }

    /// Appends constraint i (dv = Jᵀnᵢ, directions done) with multiplier u to the working set.
    fn add(&mut self, i: usize, u: f64) {
        let (n, q) = (self.n, self.q);
        // rotate each non-zero of dv[q+1..] straight onto dv[q], J's columns (q, k) alike: one
        // rotation per non-zero (the columns past q need only stay an orthonormal basis, in any
        // order), where a sweep of neighbours fills in every entry between — a bound's dv on a
        // J still near L⁻ᵀ has one non-zero, far down
        for k in q + 1..n {
            let b = self.dv[k];
            if b == 0.0 {
                continue;
            }
            let (h, c, s) = givens(self.dv[q], b);
            self.dv[q] = h;
            self.dv[k] = 0.0;
            self.rotate_j_pair(q, k, c, s);
        }
        self.r[q * n..q * n + q + 1].copy_from_slice(&self.dv[..q + 1]);
        self.act[q] = i;
        self.u[q] = u;
        self.is_active[i] = true;
        self.q = q + 1;
        self.updates += 1;
    }

    /// Removes the working set's constraint at position k.
    fn drop_at(&mut self, k: usize) {
        let (n, q) = (self.n, self.q);
        self.is_active[self.act[k]] = false;
        for p in k..q - 1 {
            self.act[p] = self.act[p + 1];
            self.u[p] = self.u[p + 1];
            self.r.copy_within((p + 1) * n..(p + 1) * n + p + 2, p * n);
        }
        self.r[(q - 1) * n..q * n].fill(0.0);
        // R is now upper Hessenberg from column k: rotate rows (p, p+1) back to a triangle
        for p in k..q - 1 {
            let (a, b) = (self.r[p * n + p], self.r[p * n + p + 1]);
            if a == 0.0 && b == 0.0 {
                continue;
            }
            let (_, c, s) = givens(a, b);
            for col in p..q - 1 {
                let (x, y) = (self.r[col * n + p], self.r[col * n + p + 1]);
                self.r[col * n + p] = c * x + s * y;
                self.r[col * n + p + 1] = -s * x + c * y;
            }
            self.rotate_j(p, c, s);
        }
        for p in 0..q - 1 {
            self.r[p * n + q - 1] = 0.0;
        }
        self.q = q - 1;
        self.updates += 1;
    }

    /// Adds constraint i with the full step that makes it an equality (any sign of step).
    fn add_as_equality(&mut self, i: usize) {
        if self.is_active[i] {
            return;
        }
        self.jt_normal(i);
        let ns = self.directions();
        if ns <= DEP_TOL {
            return;
        }
        let t = -self.slack(i) / ns;
        self.take_step(t, true);
        self.add(i, t);
    }

    /// Adds the constraints `keep[..len]` as equalities, the bounds first (from the cache when
    /// the same bounds were active last time), then the soft rows; false if a multiplier came
    /// out negative (the set is not dual feasible). Starts from `cold_start`'s state.
    fn hot_start(&mut self, len: usize) -> bool {
        let (n, ms) = (self.n, self.m_soft);
        // the bounds of the set, in their order, to the front of keep
        let mut nb = 0;
        for idx in 0..len {
            let i = self.keep[idx];
            if self.is_bound(i) {
                self.keep.copy_within(nb..idx, nb + 1);
                self.keep[nb] = i;
                nb += 1;
            }
        }
        let cached = self.cache_len == nb && self.cache_ids[..nb] == self.keep[..nb] && self.cache_h == self.h;
        if cached {
            self.j.copy_from_slice(&self.cache_j);
            self.r.copy_from_slice(&self.cache_r);
            // the minimiser with these bounds as equalities: the bounded variables at their
            // bounds, the others at −g/h (H is diagonal); multipliers from H z + g = N u
            for p in 0..nb {
                let i = self.keep[p];
                let (k, upper) = if i < ms + n { (i - ms, true) } else { (i - ms - n, false) };
                self.z[k] = if upper { self.hi[k] } else { self.lo[k] };
                let grad = self.h[k] * self.z[k] + self.g[k];
                self.u[p] = if upper { -grad } else { grad };
                self.act[p] = i;
                self.is_active[i] = true;
            }
            self.q = nb;
        } else {
            for idx in 0..nb {
                self.add_as_equality(self.keep[idx]);
            }
            if self.q == nb {
                self.cache_ids[..nb].copy_from_slice(&self.keep[..nb]);
                self.cache_len = nb;
                self.cache_h.copy_from_slice(&self.h);
                self.cache_j.copy_from_slice(&self.j);
                self.cache_r.copy_from_slice(&self.r);
            }
        }
        for idx in nb..len {
            self.add_as_equality(self.keep[idx]);
        }
        let mut ok = true;
        for p in 0..self.q {
            if self.u[p] < -FEAS_TOL {
                ok = false;
            } else if self.u[p] < 0.0 {
                self.u[p] = 0.0;
            }
        }
        ok
    }

    /// The dual method from the current state; counts its steps in `iters`.
    fn run(&mut self, iters: &mut u32) -> Step {
        let m = self.m();
        loop {
            self.slacks();
            // the most violated constraint outside the working set
            let mut p = usize::MAX;
            let mut worst = -FEAS_TOL;
            for (i, (&s, &on)) in self.sv[..m].iter().zip(&self.is_active).enumerate() {
                if !on && s < worst {
                    worst = s;
                    p = i;
                }
            }
            if p == usize::MAX {
                return Step::Done;
            }
            if !worst.is_finite() {
                return Step::Fail(SolverStatus::NumericalError);
            }
            let mut u_plus = 0.0;
            loop {
                *iters += 1;
                if *iters > self.max_iter {
                    return Step::Fail(SolverStatus::MaxIterations);
                }
                self.jt_normal(p);
                let ns = self.directions();
                // the largest dual step keeping every multiplier ≥ 0
                let mut t1 = f64::INFINITY;
                let mut k_drop = usize::MAX;
                for k in 0..self.q {
                    if self.rv[k] > 0.0 {
                        let t = self.u[k] / self.rv[k];
                        if t < t1 {
                            t1 = t;
                            k_drop = k;
                        }
                    }
                }
                let t2 = if ns > DEP_TOL { -self.slack(p) / ns } else { f64::INFINITY };
                let t = t1.min(t2);
                if !t.is_finite() {
                    // no primal step and no multiplier to drop: the constraints contradict
                    return Step::Fail(SolverStatus::PrimalInfeasible);
                }
                self.take_step(t, t2.is_finite());
                u_plus += t;
                if t2 <= t1 {
                    self.add(p, u_plus);
                    break;
                }
                self.u[k_drop] = 0.0;
                self.drop_at(k_drop);
            }
        }
    }

    /// Loads `qp` (SI), solves, and leaves the SI solution in `x`. Returns the status and the
    /// factor updates taken (constraints rotated in or out, the hot start's included; bounds
    /// restored from the cache are not updates). The cap `max_iter` counts the dual method's
    /// steps after the hot start.
    pub fn solve(&mut self, qp: &CondensedQp) -> (QpStatus, u32) {
        let (n, ms) = (self.n, self.m_soft);
        for k in 0..n {
            let d = self.d[k];
            self.h[k] = qp.h_diag[k] * d * d;
            self.g[k] = qp.g[k] * d;
            self.lo[k] = qp.lb[k] / d;
            self.hi[k] = qp.ub[k] / d;
        }
        self.phi.copy_from_slice(qp.phi.as_slice());
        self.pair_s.copy_from_slice(&qp.pair_s);
        // differential rows act on torques: in the torques' unit
        self.diff_bound = qp.diff_bound / self.d[0];
        let jump = self.b.iter().zip(qp.b.as_slice()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        self.b.copy_from_slice(qp.b.as_slice());
        if self.h.iter().any(|h| !(*h > 0.0 && h.is_finite())) {
            return (QpStatus::Failed(SolverStatus::NumericalError), 0);
        }
        let mut iters = 0u32;
        self.updates = 0;
        self.hot = false;
        self.cold_start();
        // a problem far from the last one: its working set would only cost a failed hot start
        let len = if jump <= HOT_START_JUMP { self.prev_len } else { 0 };
        self.keep[..len].copy_from_slice(&self.prev[..len]);
        if len > 0 {
            if self.hot_start(len) {
                self.hot = true;
            } else {
                // not dual feasible: start cold
                self.cold_start();
            }
        }
        let status = match self.run(&mut iters) {
            Step::Done => QpStatus::Solved,
            Step::Fail(s) => QpStatus::Failed(s),
        };
        let finite = self.z.iter().all(|v| v.is_finite());
        let status = if status == QpStatus::Solved && !finite { QpStatus::Failed(SolverStatus::NumericalError) } else { status };
        self.lam.fill(0.0);
        for p in 0..self.q {
            self.lam[self.act[p]] = self.u[p];
        }
        if status == QpStatus::Solved {
            self.prev[..self.q].copy_from_slice(&self.act[..self.q]);
            self.prev_len = self.q;
        } else {
            self.prev_len = 0;
        }
        to_si(&self.d, ms, &self.z, &self.lam, &mut self.x, &mut self.duals);
        (status, self.updates)
    }
}

impl QpSolver for ActiveSetQp {
    fn solve_qp(&mut self, qp: &CondensedQp) -> (QpStatus, u32) {
        self.solve(qp)
    }
    fn x(&self) -> &[f64] {
        &self.x
    }
    fn duals(&self) -> &[f64] {
        &self.duals
    }
}
