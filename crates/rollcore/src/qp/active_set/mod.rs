//! A dual active-set solver for the condensed QP (docs/theory.md §5), after Goldfarb and Idnani
//! (1983), "A numerically stable dual method for solving strictly convex quadratic programs",
//! Math. Programming 27, 1–33: start from the unconstrained minimiser −H⁻¹g, add the most
//! violated constraint, step in the primal and dual until it is satisfied, dropping a constraint
//! whose multiplier would turn negative. Every iterate is the minimiser over its working set, so
//! the objective rises monotonically and the method ends after finitely many steps; it needs no
//! feasible start, which is what makes a hot start simple.
//!
//! **Representation: range space, bounds eliminated.** H is diagonal and most of a working set
//! W is bounds, each of which only fixes one variable. So W is kept as the fixed variables B (at
//! the bound each holds, σ = +1 lower, −1 upper) and the general rows S (soft and differential
//! rows), and the one matrix factored is M = N_S,Fᵀ·H_F⁻¹·N_S,F of S over the free variables F
//! (|S| × |S|, Cholesky). When W changes the factor is updated, not refactored: an added row
//! appends one row (O(|S|·n)); a variable fixed or freed changes M by h_j⁻¹·c·cᵀ (c its column
//! of S), a rank-one downdate or update by rotations (O(|S|²)); a dropped row leaves the rows
//! below it a rank-one update of their trailing block. A downdate whose pivot would fall below
//! the tolerance refactors from scratch (which then decides whether M is singular). (1.5 %
//! fewer instructions on the random states than refactoring, the same iterations.) The minimiser over W and its multipliers:
//!
//! ```text
//! z_B = the bounds,   M·u_S = b_S − N_S,Bᵀ·z_B + N_S,Fᵀ·H_F⁻¹·g_F,   z_F = H_F⁻¹·(N_S,F·u_S − g_F),
//! u_j = σ_j·(h_j·z_j + g_j − Σ_{i∈S} u_i·n_ij)   for a fixed j,
//! ```
//!
//! and the dual method's step for an added constraint p with normal n_p: r_S = M⁻¹·N_S,Fᵀ·H_F⁻¹·n_p,F;
//! z moves along zs_F = H_F⁻¹·(n_p,F − N_S,F·r_S), zs_B = 0; the fixed variables' multipliers along
//! r_j = σ_j·(n_pj − Σ_i r_i·n_ij). The loops over the variables multiply by 1/h_j (0 when fixed)
//! and σ_j (0 when free) rather than test the fixed flag per element. (The first version kept the
//! null-space factors J = L⁻ᵀQ and R of the whole working set and rotated them on every change:
//! slower in interleaved A/B runs, `tools/ab/run.sh`.)
//!
//! **Hot start.** The previous step's working set is taken as equalities in one solve of the
//! system above. The constraints whose multipliers are negative now are let go and the rest
//! solved again until every multiplier is ≥ 0 — the minimiser over what is left is dual
//! feasible, all the dual method needs (traces: 474 → 222 updates against starting cold); if
//! the set is dependent the method starts cold, from the
//! unconstrained minimiser clipped to the box (the clipped bounds fixed) — or, when that point
//! violates a soft row by more than `GUESS_VIOLATION`, from a working set guessed from the soft
//! rows' structure through the same solve as the hot start (`guess`). From any start the
//! dual method goes on alike, with one shortcut: when two or more bounds are violated at once
//! (a soft row just joined and pushed the torques past their limits together) they are fixed
//! in one solve and kept if the multipliers allow (`fix_violated_bounds`, which keeps the
//! objective's strict rise that makes the method end). The working set is kept by
//! constraint identity (the soft row of prediction step k, the bound of variable j), not shifted:
//! with N_c = 3 move blocks the blocks are not a time shift of each other, and at T_s = 20 ms the
//! operating point moves little between steps, so the same constraints stay active.
//!
//! Constraints are taken as nᵢᵀz ≥ bᵢ: the soft rows aᵢᵀz ≤ bᵢ as −aᵢᵀz ≥ −bᵢ, the bounds as
//! −z_j ≥ −ub_j and z_j ≥ lb_j, an open differential's rows ±(z_a − z_b) ≤ B as ∓(z_a − z_b) ≥ −B
//! (indexed after the bounds). The soft rows are read from their structure (`CondensedQp`): row i
//! of pair p at prediction step k is ±Φ_k·x + s_p·ΣT_{block(k)} − ε_{block(k)} ≤ b_i in SI x = D·z,
//! so Φ·x is evaluated once per pair for both of its rows. Variables are scaled as by every solver
//! here (`super::scales`). Every buffer is allocated at construction; a solve allocates nothing
//! and, for the same inputs and the same previous working set, takes the same steps.

use super::QpFailure;

use super::{scales, QpSolver, QpStatus};
use crate::condense::{phi_mul_acc, CondensedQp};
use crate::model::NU;

mod factor;
mod start;
mod working_set;

/// A constraint is violated when its slack is below −FEAS_TOL (scaled units: RI for the soft
/// rows, kN·m and the slack's own unit for the bounds).
const FEAS_TOL: f64 = 1e-10;
/// The hot start is tried when no soft row's bound b moved by more than this since the last
/// solve [RI]. Only the speed depends on it (both starts end at the one minimiser): on the
/// recorded traces at T_s = 20 ms the largest move of b in a step is 0.02 at the median and
/// 0.17 at p99 (the hot start succeeds on nearly every step there), on independent random
/// states 2.5 at the median and 0.7 at p5 (the old working set fails 85 % of the time there).
/// callgrind on `cargo bench --bench mpc_step -- --replay active_set [--random]` with the first
/// version: 0.3, 0.5 and 1.0 within 0.5 % of each other on both; without the gate the random
/// states took 21 % more instructions.
const HOT_START_JUMP: f64 = 1.0;
/// A cold start guesses its working set (`guess`) when the clipped minimiser violates a soft row
/// by more than this [RI]. callgrind per step on the 10 000 random states (`--replay active_set
/// --random`, `--dump-after`): 0.1, 0.15, 0.2, 0.25, 0.3, 0.5 gave 271.7, 273.7, 275.4, 277.1,
/// 280.8, 286.8 M in all and 43.3, 43.4, 43.9, 44.3, 44.5, 46.1 k at p99, but below 0.2 more
/// steps with few changes paid for a guess they did not need (p50 26.4 k at 0.1 and 0.15,
/// 25.7 k at 0.2; 25.0 k without the guess).
const GUESS_VIOLATION: f64 = 0.2;
/// Rounds in which a guessed start fixes the bounds its minimiser violates before it lets go of
/// negative multipliers (1: p90 36.3 k against 34.8 k with 2; 3: no change).
const GUESS_ABSORB: u32 = 2;
/// Below this zsᵀ·n_p a constraint's normal lies in the span of the working set's.
const DEP_TOL: f64 = 1e-12;
/// Below this a pivot of M's Cholesky factor is taken as zero (M singular: W dependent).
const PIVOT_TOL: f64 = 1e-14;

pub struct ActiveSetQp {
    n: usize,
    m_soft: usize,
    /// Every row: soft, bounds, differential (`CondensedQp::n_rows`).
    m: usize,
    max_iter: u32,
    d: Vec<f64>,
    h: Vec<f64>,
    /// 1/h: the loops multiply (a division costs a dozen cycles, which instruction counts hide).
    hinv: Vec<f64>,
    g: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    n_p: usize,
    n_c: usize,
    pair_s: Vec<f64>,
    b: Vec<f64>,
    diff: Vec<[usize; 2]>,
    diff_bound: f64,
    // state
    z: Vec<f64>,
    /// Multiplier of each fixed variable's bound.
    ub: Vec<f64>,
    /// 1/h_j for a free variable, 0 for a fixed one, and σ_j: 0 free, +1 fixed at its lower
    /// bound, −1 at its upper bound (the one record of which variables are fixed). The loops over
    /// the variables multiply by these instead of branching on σ (a data-dependent branch
    /// per element mispredicts, which instruction counts hide).
    hf: Vec<f64>,
    sgn: Vec<f64>,
    /// Σ_i r_i·n_i over the general rows (n): the direction's N_S·r_S, and `eq_solve`'s N_S·u_S.
    nrv: Vec<f64>,
    /// General rows of W: ids, normals (row-major, n each), multipliers.
    s_ids: Vec<usize>,
    s_rows: Vec<f64>,
    s_b: Vec<f64>,
    u: Vec<f64>,
    q: usize,
    is_active: Vec<bool>,
    /// The Cholesky factor of M (lower, row-major, n × n capacity).
    ll: Vec<f64>,
    /// 1 / the factor's diagonal.
    linv: Vec<f64>,
    prev: Vec<usize>,
    prev_len: usize,
    // work
    sv: Vec<f64>,
    phix: Vec<f64>,
    tsum: Vec<f64>,
    xs: Vec<f64>,
    np: Vec<f64>,
    w: Vec<f64>,
    v: Vec<f64>,
    rs: Vec<f64>,
    zs: Vec<f64>,
    rb: Vec<f64>,
    /// `eq_solve`'s factors of the right-hand side's terms.
    eq_a: Vec<f64>,
    eq_b: Vec<f64>,
    /// `fix_violated_bounds`: the variables it fixed, and z, u, ub before it (to restore).
    bulk: Vec<usize>,
    z_save: Vec<f64>,
    u_save: Vec<f64>,
    ub_save: Vec<f64>,
    pub x: Vec<f64>,
    pub hot: bool,
    /// The last solve's `fix_violated_bounds`: attempts kept and refused (for the tests).
    pub bulk_kept: u32,
    pub bulk_refused: u32,
    updates: u32,
    /// `sv` holds the slacks at z (`guess` computed them at the clipped minimiser and kept it).
    fresh: bool,
    /// The last solve started from `guess`'s working set (for the tests).
    pub guessed: bool,
}

/// Prediction step k of soft-row pair p and its move block (pair p is at step p mod N_p; there
/// are N_p or 2·N_p pairs, so no division is needed).
#[inline]
fn pair_at(p: usize, n_p: usize, n_c: usize) -> (usize, usize) {
    let k = if p < n_p { p } else { p - n_p };
    (k, crate::condense::block_of(k, n_c))
}

/// The row of the bound that fixes variable j at side σ (upper bounds from m_soft, lower bounds
/// after them; `ActiveSetQp::as_bound`'s inverse).
#[inline(always)]
fn bound_row(m_soft: usize, n: usize, j: usize, sgn: f64) -> usize {
    m_soft + j + n * usize::from(sgn > 0.0)
}

/// `if c { a } else { b }` without a branch (a conditional move): where W's pattern decides, a
/// branch is missed about as often as taken, and LLVM turns a plain `if` on f64 into one.
#[inline(always)]
fn pick(c: bool, a: f64, b: f64) -> f64 {
    std::hint::select_unpredictable(c, a, b)
}

enum Step {
    Done,
    Fail(QpFailure),
}

/// The outcome of `fix_violated_bounds`.
enum Bulk {
    Kept,
    /// W as it was: take the dual step instead.
    Refused,
    /// W could not be factored again (M singular numerically).
    Failed,
    /// Fewer than two bounds violated: not tried.
    Fewer,
}

impl ActiveSetQp {
    pub fn new(qp: &CondensedQp, max_iter: u32) -> Self {
        let n = qp.n_vars();
        let m_soft = qp.n_soft();
        let m = qp.n_rows();
        let v = |len| vec![0.0; len];
        Self {
            n,
            m_soft,
            m,
            max_iter,
            d: scales(n),
            h: v(n),
            hinv: v(n),
            g: v(n),
            lo: v(n),
            hi: v(n),
            n_p: qp.n_p,
            n_c: qp.n_c,
            pair_s: v(m_soft / 2),
            b: v(m_soft),
            diff: qp.diff.clone(),
            diff_bound: 0.0,
            z: v(n),
            ub: v(n),
            hf: v(n),
            sgn: v(n),
            nrv: v(n),
            s_ids: vec![0; n],
            s_rows: v(n * n),
            s_b: v(n),
            u: v(n),
            q: 0,
            is_active: vec![false; m],
            ll: v(n * n),
            linv: v(n),
            prev: vec![0; n],
            prev_len: 0,
            fresh: false,
            guessed: false,
            sv: v(m),
            phix: v(qp.n_p),
            tsum: v(qp.n_c),
            xs: v(n),
            np: v(n),
            w: v(n),
            v: v(n),
            rs: v(n),
            zs: v(n),
            rb: v(n),
            eq_a: v(n),
            eq_b: v(n),
            bulk: vec![0; n],
            z_save: v(n),
            u_save: v(n),
            ub_save: v(n),
            x: v(n),
            hot: false,
            bulk_kept: 0,
            bulk_refused: 0,
            updates: 0,
        }
    }

    pub fn forget(&mut self) {
        self.prev_len = 0;
    }

    /// Bound constraint i as (variable, σ): σ = −1 upper, +1 lower.
    #[inline]
    fn as_bound(&self, i: usize) -> Option<(usize, i8)> {
        let (ms, n) = (self.m_soft, self.n);
        if i >= ms && i < ms + n {
            Some((i - ms, -1))
        } else if i >= ms + n && i < ms + 2 * n {
            Some((i - ms - n, 1))
        } else {
            None
        }
    }

    #[inline]
    fn pair_at(&self, p: usize) -> (usize, usize) {
        pair_at(p, self.n_p, self.n_c)
    }

    /// Normal (≥ form, scaled) and right-hand side of general constraint i into `np`.
    fn general_normal(&mut self, phi: &[f64], i: usize) -> f64 {
        let (n, ms) = (self.n, self.m_soft);
        self.np[..n].fill(0.0);
        if i < ms {
            let (np2, n_p) = (ms / 2, self.n_p);
            let (p, sign) = if i < np2 { (i, 1.0) } else { (i - np2, -1.0) };
            let (k, blk) = self.pair_at(p);
            let blk = NU * blk;
            // −(±Φ_k + s_p·1_T − e_ε)·D
            for j in 0..n {
                self.np[j] = -sign * phi[j * n_p + k] * self.d[j];
            }
            for w in 0..4 {
                self.np[blk + w] -= self.pair_s[p] * self.d[blk + w];
            }
            self.np[blk + 4] += self.d[blk + 4];
            -self.b[i]
        } else {
            let q = i - ms - 2 * n;
            let nd = self.diff.len();
            let (q, sign) = if q < nd { (q, 1.0) } else { (q - nd, -1.0) };
            let [a, b] = self.diff[q];
            self.np[a] = -sign;
            self.np[b] = sign;
            -self.diff_bound
        }
    }

    /// All slacks at z into `sv`: Φ·x in one pass over Φ's columns, then
    /// both rows of every pair from it, the bounds, the differential rows.
    fn slacks(&mut self, phi: &[f64]) {
        let (n, ms, n_p) = (self.n, self.m_soft, self.n_p);
        let z = &self.z;
        for ((x, d), z) in self.xs.iter_mut().zip(&self.d).zip(z) {
            *x = d * z;
        }
        // every column, also where x is 0: adding ±0 leaves the sums' bits as they were, and a
        // test per column was a branch the predictor missed on every change of W
        self.phix.fill(0.0);
        phi_mul_acc(phi, n_p, &self.xs, &mut self.phix);
        for (b, t) in self.tsum.iter_mut().enumerate() {
            let u = &self.xs[NU * b..NU * b + 4];
            *t = u[0] + u[1] + u[2] + u[3];
        }
        // pair p is at step k = p mod N_p, in move block min(k, N_c − 1): each of the first
        // N_c − 1 steps has a block of its own, the rest share the last one, so the pairs go
        // by runs of one block (its ΣT and ε loaded once, no index computed per pair)
        let np2 = ms / 2;
        let (sv_plus, sv_minus) = self.sv[..ms].split_at_mut(np2);
        let (b_plus, b_minus) = self.b[..ms].split_at(np2);
        let last = self.n_c - 1;
        let mut p = 0;
        while p < np2 {
            let (k, blk) = pair_at(p, n_p, self.n_c);
            let run = if blk < last { 1 } else { n_p - k };
            let (t, e) = (self.tsum[blk], self.xs[NU * blk + 4]);
            let rows = (sv_plus[p..p + run].iter_mut().zip(&mut sv_minus[p..p + run]))
                .zip(b_plus[p..p + run].iter().zip(&b_minus[p..p + run]))
                .zip(self.pair_s[p..p + run].iter().zip(&self.phix[k..k + run]));
            for (((sp, sm), (bp, bm)), (s, y)) in rows {
                let common = s * t - e;
                *sp = bp - (y + common);
                *sm = bm - (common - y);
            }
            p += run;
        }
        let (up, rest) = self.sv[ms..].split_at_mut(n);
        let (lo, dr) = rest.split_at_mut(n);
        for (((up, lo), z), (hi, lb)) in up.iter_mut().zip(lo.iter_mut()).zip(z).zip(self.hi.iter().zip(&self.lo)) {
            *up = hi - z;
            *lo = z - lb;
        }
        let nd = self.diff.len();
        for (q, &[a, b]) in self.diff.iter().enumerate() {
            let t = z[a] - z[b];
            dr[q] = self.diff_bound - t;
            dr[nd + q] = self.diff_bound + t;
        }
    }

    /// The minimiser over W with its multipliers, from scratch (the factor done).
    fn eq_solve(&mut self) {
        // selects, not branches, on whether a variable is fixed (the pattern changes with W):
        // the right-hand side's term row_j·a_j·b_j is (row_j·g_j)·h_j⁻¹ for a free variable and
        // (row_j·(−z_j))·1 for a fixed one, the same operations as before, so the same bits
        let (n, q) = (self.n, self.q);
        // every slice cut to n, so the loops index without bounds checks
        let (a, b) = (&mut self.eq_a[..n], &mut self.eq_b[..n]);
        {
            let (sgn, lo, hi, g, hinv) = (&self.sgn[..n], &self.lo[..n], &self.hi[..n], &self.g[..n], &self.hinv[..n]);
            let z = &mut self.z[..n];
            for j in 0..n {
                let (sg, free) = (sgn[j], sgn[j] == 0.0);
                let zj = pick(sg > 0.0, lo[j], pick(sg < 0.0, hi[j], z[j]));
                z[j] = zj;
                a[j] = pick(free, g[j], -zj);
                b[j] = pick(free, hinv[j], 1.0);
            }
        }
        let mut rhs = std::mem::take(&mut self.v);
        for i in 0..q {
            let row = &self.s_rows[i * n..(i + 1) * n];
            let mut s = self.s_b[i];
            for ((r, a), b) in row.iter().zip(&*a).zip(&*b) {
                s += r * a * b;
            }
            rhs[i] = s;
        }
        self.chol_solve(&mut rhs[..q]);
        self.u[..q].copy_from_slice(&rhs[..q]);
        self.v = rhs;
        // Nᵀu = Σ_i u_i·n_i down the rows (each entry's sum in the order of i, from −0 as
        // `Sum` starts: the bits of a sum per entry over S's column, which read S with a stride)
        let nu = &mut self.nrv[..n];
        nu.fill(-0.0);
        for (row, ui) in self.s_rows[..q * n].chunks_exact(n).zip(&self.u[..q]) {
            for (x, r) in nu.iter_mut().zip(row) {
                *x += ui * r;
            }
        }
        let (sgn, g, hinv, h) = (&self.sgn[..n], &self.g[..n], &self.hinv[..n], &self.h[..n]);
        let (z, ub) = (&mut self.z[..n], &mut self.ub[..n]);
        for j in 0..n {
            let (sg, zj, nu) = (sgn[j], z[j], nu[j]);
            let free = sg == 0.0;
            let (z_free, u_fixed) = ((nu - g[j]) * hinv[j], sg * (h[j] * zj + g[j] - nu));
            z[j] = pick(free, z_free, zj);
            ub[j] = pick(free, ub[j], u_fixed);
        }
    }

    /// The step for constraint p (normal in `np`): zs, r_S (`rs`), r_B (`rb`); returns zsᵀ·n_p.
    fn direction(&mut self) -> f64 {
        let (n, q) = (self.n, self.q);
        for ((w, a), h) in self.w.iter_mut().zip(&self.np).zip(&self.hf) {
            *w = a * h;
        }
        for i in 0..q {
            let row = &self.s_rows[i * n..(i + 1) * n];
            self.rs[i] = row.iter().zip(&self.w).map(|(a, b)| a * b).sum();
        }
        let mut rs = std::mem::take(&mut self.rs);
        self.chol_solve(&mut rs[..q]);
        self.rs = rs;
        self.nrv.fill(0.0);
        for (i, row) in self.s_rows[..q * n].chunks_exact(n).enumerate() {
            let r = self.rs[i];
            for (x, a) in self.nrv.iter_mut().zip(row) {
                *x += r * a;
            }
        }
        let mut ns = 0.0;
        // every slice cut to n first, so the loop indexes without bounds checks
        let (zs, rb) = (&mut self.zs[..n], &mut self.rb[..n]);
        let (nrv, w, hf, np, sgn) = (&self.nrv[..n], &self.w[..n], &self.hf[..n], &self.np[..n], &self.sgn[..n]);
        for j in 0..n {
            let nr = nrv[j];
            // free: zs = (n_p − N r)/h, rb = 0; fixed: zs = 0, rb = σ·(n_p − N r)
            zs[j] = w[j] - nr * hf[j];
            ns += zs[j] * np[j];
            rb[j] = sgn[j] * (np[j] - nr);
        }
        ns
    }

    fn run(&mut self, phi: &[f64], iters: &mut u32) -> Step {
        let m = self.m;
        // once W itself would have to give way, the bounds go one at a time for the rest of the
        // solve (a refused attempt costs a solve and a refactorisation; retried after every
        // step they made the random states' slowest solves)
        let mut try_bulk = true;
        loop {
            if !std::mem::take(&mut self.fresh) {
                self.slacks(phi);
            }
            if try_bulk {
                match self.fix_violated_bounds() {
                    Bulk::Kept => {
                        *iters += 1;
                        self.bulk_kept += 1;
                        continue;
                    }
                    Bulk::Refused => {
                        *iters += 1;
                        self.bulk_refused += 1;
                        try_bulk = false;
                    }
                    Bulk::Failed => return Step::Fail(QpFailure::NumericalError),
                    Bulk::Fewer => {}
                }
            }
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
                return Step::Fail(QpFailure::NumericalError);
            }
            let rhs = self.normal(phi, p);
            let mut u_plus = 0.0;
            loop {
                *iters += 1;
                if *iters > self.max_iter {
                    return Step::Fail(QpFailure::MaxIterations);
                }
                let ns = self.direction();
                // the largest dual step keeping every multiplier ≥ 0: general rows, then bounds
                let mut t1 = f64::INFINITY;
                let mut drop = usize::MAX;
                // the ratio of every candidate formed, ∞ where it cannot block (a select, not a
                // branch: which multipliers fall changes with every step)
                for k in 0..self.q {
                    let (u, r) = (self.u[k], self.rs[k]);
                    let t = pick(r > 0.0, u / r, f64::INFINITY);
                    if t < t1 {
                        t1 = t;
                        drop = k;
                    }
                }
                for (j, (&r, &u)) in self.rb.iter().zip(&self.ub).enumerate() {
                    // rb is 0 for a free variable
                    let t = pick(r > 0.0, u / r, f64::INFINITY);
                    if t < t1 {
                        t1 = t;
                        drop = self.n + j;
                    }
                }
                let slack_p = self.np.iter().zip(&self.z).map(|(a, b)| a * b).sum::<f64>() - rhs;
                let t2 = if ns > DEP_TOL { -slack_p / ns } else { f64::INFINITY };
                let t = t1.min(t2);
                if !t.is_finite() {
                    return Step::Fail(QpFailure::PrimalInfeasible);
                }
                if t2.is_finite() {
                    for (z, s) in self.z.iter_mut().zip(&self.zs) {
                        *z += t * s;
                    }
                }
                for k in 0..self.q {
                    self.u[k] -= t * self.rs[k];
                }
                for (u, r) in self.ub.iter_mut().zip(&self.rb) {
                    *u -= t * r;
                }
                u_plus += t;
                if t2 <= t1 {
                    if !self.add(p, u_plus, rhs) {
                        return Step::Fail(QpFailure::NumericalError);
                    }
                    break;
                }
                let ok = if drop < self.n {
                    self.u[drop] = 0.0;
                    self.drop_general(drop)
                } else {
                    self.drop_bound(drop - self.n)
                };
                if !ok {
                    return Step::Fail(QpFailure::NumericalError);
                }
            }
        }
    }

    pub fn solve(&mut self, qp: &CondensedQp) -> (QpStatus, u32) {
        let n = self.n;
        let (hd, g, lb, ub) = (qp.h_diag.as_slice(), qp.g.as_slice(), qp.lb.as_slice(), qp.ub.as_slice());
        // H's check folded into the loop that scales it (`any`'s early exit kept it a
        // separate, branchy pass); 0 < h < ∞ is `h > 0 && h.is_finite()` (NaN fails both) in
        // two compares, where `is_finite` compiled to a dozen integer operations; every slice
        // cut to n, so the loop indexes without bounds checks (80 instructions a variable
        // before)
        let mut bad_h = false;
        let (dd, hh, hinv, gs, lo, hi) = (&self.d[..n], &mut self.h[..n], &mut self.hinv[..n], &mut self.g[..n], &mut self.lo[..n], &mut self.hi[..n]);
        let (hd, g, lb, ub) = (&hd[..n], &g[..n], &lb[..n], &ub[..n]);
        for k in 0..n {
            let d = dd[k];
            let h = hd[k] * d * d;
            bad_h |= !(h > 0.0 && h < f64::INFINITY);
            hh[k] = h;
            hinv[k] = 1.0 / h;
            gs[k] = g[k] * d;
            lo[k] = lb[k] / d;
            hi[k] = ub[k] / d;
        }
        // Φ read where it is (no copy: 24 cache lines fewer written per step)
        let phi = qp.phi.as_slice();
        self.pair_s.copy_from_slice(&qp.pair_s);
        self.diff_bound = qp.diff_bound / self.d[0];
        let jump = self.b.iter().zip(qp.b.as_slice()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        self.b.copy_from_slice(qp.b.as_slice());
        if bad_h {
            return (QpStatus::Failed(QpFailure::NumericalError), 0);
        }
        let mut iters = 0u32;
        self.updates = 0;
        (self.bulk_kept, self.bulk_refused) = (0, 0);
        (self.hot, self.guessed, self.fresh) = (false, false, false);
        let len = if jump <= HOT_START_JUMP { self.prev_len } else { 0 };
        // each start resets the working set itself (a failed hot start leaves it half built)
        if len > 0 && self.hot_start(phi, len, 0) {
            self.hot = true;
        } else {
            self.cold_start();
            if let Some(len) = self.guess(phi) {
                self.guessed = self.hot_start(phi, len, GUESS_ABSORB);
                if !self.guessed {
                    self.cold_start();
                }
            }
        }
        let status = match self.run(phi, &mut iters) {
            Step::Done => QpStatus::Solved,
            Step::Fail(s) => QpStatus::Failed(s),
        };
        let finite = self.z.iter().all(|v| v.is_finite());
        let status = if status == QpStatus::Solved && !finite { QpStatus::Failed(QpFailure::NumericalError) } else { status };
        // the solution in SI, and the working set for the next hot start (q ≤ n by
        // push_general; a solved set has at most n constraints in all, a failed one is not
        // kept); the multipliers are formed only when asked (`duals`)
        let q = self.q;
        self.prev[..q].copy_from_slice(&self.s_ids[..q]);
        let mut len = q;
        let ms = self.m_soft;
        let (prev, sgn, x, z, d) = (&mut self.prev[..n], &self.sgn[..n], &mut self.x[..n], &self.z[..n], &self.d[..n]);
        for j in 0..n {
            // written at len whether fixed or not (a free variable's entry is overwritten by the
            // next fixed one or lies past the length kept): no branch on the pattern of W
            prev[len.min(n - 1)] = bound_row(ms, n, j, sgn[j]);
            len += usize::from(sgn[j] != 0.0);
            x[j] = z[j] * d[j];
        }
        self.prev_len = if status == QpStatus::Solved && len <= n { len } else { 0 };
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
    /// Formed from the working set the last solve ended with (not written by every solve: the
    /// step's path never reads them): a general row's multiplier, ×1/d₀ for a differential
    /// row, a bound's ×1/d_j.
    fn duals(&self) -> Vec<f64> {
        let ms = self.m_soft;
        let mut duals = vec![0.0; self.m];
        for p in 0..self.q {
            let i = self.s_ids[p];
            duals[i] = if i < ms {
                self.u[p]
            } else {
                self.u[p] / self.d[0]
            };
        }
        for j in 0..self.n {
            if self.sgn[j] != 0.0 {
                duals[self.bound_id(j)] = self.ub[j] / self.d[j];
            }
        }
        duals
    }
}
