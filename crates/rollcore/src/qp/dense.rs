//! A dense primal-dual interior-point solver (Mehrotra predictor-corrector) for the condensed
//! roll-over QP:  min ½ zᵀHz + gᵀz  s.t.  A z ≤ b,  lb ≤ z ≤ ub,  H diagonal.
//!
//! Each iteration factors the small reduced matrix H + Aᵀ·W·A + W_box (n = 5·N_c, 15 at the
//! paper's sizes) by an in-place Cholesky of its packed lower triangle; the soft rows come in ±
//! pairs ±φ_k + ĉ_p (ĉ_p: the pair's coefficient s on its block's torques and −1 on its ε), so
//! Aᵀ·W·A is formed per pair from the outer products of Φ's rows, computed once per solve and
//! shared by the pairs of one prediction step. Every buffer is allocated at construction:
//! a solve allocates nothing and takes a deterministic number of iterations for the same input.
//! Variables are scaled like the clarabel path (torques in kN·m).

use crate::condense::{block_of, CondensedQp};
use crate::model::NU;
use super::{scales, to_si, QpSolver, QpStatus};

const START_SLACK: f64 = 0.1;
const START_MU: f64 = 0.1;
const START_MARGIN: f64 = 0.1;
/// Largest number of stored outer-product entries (8 B each): 13 rows × 120 at the paper's sizes.
const OUTER_BUDGET: usize = 1 << 16;

/// Outcome of a dense solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DenseStatus {
    Solved,
    MaxIterations,
    /// The reduced matrix lost positive definiteness or an iterate went non-finite.
    NumericalError,
}

pub struct DenseQp {
    n: usize,
    /// Every row: soft, bounds, differential (`CondensedQp::n_rows`).
    m: usize,
    n_p: usize,
    n_c: usize,
    /// Soft-row pairs (`CondensedQp::n_pairs`) and their torque coefficient s (scaled).
    n_pairs: usize,
    pair_s: Vec<f64>,
    /// Differential rows (`CondensedQp::diff`): variable pairs and the bound (scaled).
    diff: Vec<[usize; 2]>,
    diff_bound: f64,
    /// Σ over the pairs of a step of (w₊ + w₋): the weight of that step's φφᵀ.
    step_w: Vec<f64>,
    max_iter: u32,
    tol: f64,
    d: Vec<f64>,
    // scaled problem
    h: Vec<f64>,
    g: Vec<f64>,
    phi: Vec<f64>, // N_p × n row-major: the forced response in scaled variables
    hv: Vec<f64>,  // right-hand sides h of G z ≤ h: soft rows (2 n_pairs), upper, −lower
    lo: Vec<f64>,
    hi: Vec<f64>,
    // iterate: z, slacks and multipliers of [soft rows (2 n_pairs); upper (n); lower (n)]
    z: Vec<f64>,
    s: Vec<f64>,
    lam: Vec<f64>,
    // work
    rd: Vec<f64>,
    rp: Vec<f64>,
    rc: Vec<f64>,
    w: Vec<f64>,
    /// K, then its Cholesky factor: packed lower triangle, row-major.
    k: Vec<f64>,
    /// Packed outer products φ_k φ_kᵀ of the rows of Φ, refreshed per solve (empty beyond
    /// OUTER_BUDGET entries: K is then formed row by row).
    outer: Vec<f64>,
    rhs: Vec<f64>,
    dz: Vec<f64>,
    ds: Vec<f64>,
    dl: Vec<f64>,
    ds_aff: Vec<f64>,
    dl_aff: Vec<f64>,
    gz: Vec<f64>,
    inv_s: Vec<f64>,
    inv_diag: Vec<f64>,
    /// Solution in SI units after a solve.
    pub x: Vec<f64>,
    /// Multipliers in SI units: soft rows, then upper bounds, then lower bounds (as clarabel's).
    pub duals: Vec<f64>,
}

impl DenseQp {
    pub fn new(qp: &CondensedQp, max_iter: u32) -> Self {
        let n = qp.n_vars();
        let n_p = qp.n_p;
        let m = qp.n_rows();
        let tri = n * (n + 1) / 2;
        let v = |len| vec![0.0; len];
        Self {
            n,
            m,
            n_p,
            n_c: qp.n_c,
            n_pairs: qp.n_pairs,
            pair_s: v(qp.n_pairs),
            diff: qp.diff.clone(),
            diff_bound: 0.0,
            step_w: v(n_p),
            max_iter,
            tol: 1e-9,
            d: scales(n),
            h: v(n),
            g: v(n),
            phi: v(n_p * n),
            hv: v(m),
            lo: v(n),
            hi: v(n),
            z: v(n),
            s: v(m),
            lam: v(m),
            rd: v(n),
            rp: v(m),
            rc: v(m),
            w: v(m),
            k: v(tri),
            outer: if n_p * tri <= OUTER_BUDGET { v(n_p * tri) } else { Vec::new() },
            rhs: v(n),
            dz: v(n),
            ds: v(m),
            dl: v(m),
            ds_aff: v(m),
            dl_aff: v(m),
            gz: v(m),
            inv_s: v(m),
            inv_diag: v(n),
            x: v(n),
            duals: v(m),
        }
    }

    /// Prediction step of soft-row pair p.
    #[inline]
    fn step_of(&self, p: usize) -> usize {
        p % self.n_p
    }

    /// eps column of prediction step k.
    #[inline]
    fn eps_col(&self, k: usize) -> usize {
        NU * block_of(k, self.n_c) + 4
    }

    /// Row k of Φ is zero past the columns of move block(k): the length of its non-zero prefix.
    #[inline]
    fn row_len(&self, k: usize) -> usize {
        NU * (block_of(k, self.n_c) + 1)
    }

    /// ĉ_p·v: the pair's s times its block's torques, less its ε.
    #[inline]
    fn c_dot(&self, p: usize, v: &[f64]) -> f64 {
        let e = self.eps_col(self.step_of(p));
        let s = self.pair_s[p];
        let t = if s != 0.0 { s * v[e - 4..e].iter().sum::<f64>() } else { 0.0 };
        t - v[e]
    }

    /// G·v for G = [Φ + Ĉ; −Φ + Ĉ; I; −I; D; −D] (scaled; D the differential rows).
    fn g_mul(&self, v: &[f64], out: &mut [f64]) {
        let (n, npr) = (self.n, self.n_pairs);
        for p in 0..npr {
            let k = self.step_of(p);
            let len = self.row_len(k);
            let row = &self.phi[k * n..k * n + len];
            let f: f64 = row.iter().zip(&v[..len]).map(|(a, b)| a * b).sum();
            let c = self.c_dot(p, v);
            out[p] = f + c;
            out[npr + p] = -f + c;
        }
        let (up, rest) = out[2 * npr..].split_at_mut(n);
        let (lo, dr) = rest.split_at_mut(n);
        for ((u, l), x) in up.iter_mut().zip(lo).zip(&v[..n]) {
            *u = *x;
            *l = -x;
        }
        let nd = self.diff.len();
        for (q, &[a, b]) in self.diff.iter().enumerate() {
            dr[q] = v[a] - v[b];
            dr[nd + q] = v[b] - v[a];
        }
    }

    /// out = Gᵀ·y.
    fn gt_mul(&self, y: &[f64], out: &mut [f64]) {
        let (n, npr) = (self.n, self.n_pairs);
        let (up, rest) = y[2 * npr..].split_at(n);
        let (lo, dr) = rest.split_at(n);
        for (o, (u, l)) in out[..n].iter_mut().zip(up.iter().zip(lo)) {
            *o = u - l;
        }
        let nd = self.diff.len();
        for (q, &[a, b]) in self.diff.iter().enumerate() {
            let dy = dr[q] - dr[nd + q];
            out[a] += dy;
            out[b] -= dy;
        }
        for p in 0..npr {
            let k = self.step_of(p);
            let (yp, ym) = (y[p], y[npr + p]);
            let len = self.row_len(k);
            let row = &self.phi[k * n..k * n + len];
            let dy = yp - ym;
            for (o, r) in out[..len].iter_mut().zip(row) {
                *o += r * dy;
            }
            let e = self.eps_col(k);
            let s = self.pair_s[p];
            if s != 0.0 {
                for o in &mut out[e - 4..e] {
                    *o += s * (yp + ym);
                }
            }
            out[e] -= yp + ym;
        }
    }

    /// K = H + Gᵀ·W·G, then its Cholesky factor in place. False if not PD.
    ///
    /// K and its factor are kept as a packed lower triangle, row by row (row i at i(i+1)/2).
    /// Row k of Φ is zero past `row_len(k)` columns, so its outer product φφᵀ fills only the
    /// first row_len(k)·(row_len(k)+1)/2 packed entries: with the products precomputed per solve
    /// (`outer`), the soft rows' part Σ (w₊+w₋)·φφᵀ is one contiguous multiply-add per row.
    fn factor(&mut self) -> bool {
        let (n, np, npr) = (self.n, self.n_p, self.n_pairs);
        self.k.fill(0.0);
        // φ_kφ_kᵀ once per prediction step, weighted by Σ (w₊ + w₋) over the step's pairs
        self.step_w.fill(0.0);
        for p in 0..npr {
            self.step_w[p % np] += self.w[p] + self.w[npr + p];
        }
        for k in 0..np {
            let sum = self.step_w[k];
            let len = self.row_len(k);
            let tri = len * (len + 1) / 2;
            if self.outer.is_empty() {
                let row = &self.phi[k * n..k * n + len];
                for i in 0..len {
                    let ri = sum * row[i];
                    let off = i * (i + 1) / 2;
                    for (kij, rj) in self.k[off..off + i + 1].iter_mut().zip(&row[..=i]) {
                        *kij += ri * rj;
                    }
                }
            } else {
                let at = k * self.k.len();
                let outer = &self.outer[at..at + tri];
                for (kij, o) in self.k[..tri].iter_mut().zip(outer) {
                    *kij += sum * o;
                }
            }
        }
        // per pair, with ĉ = s·1_T − e: (w₊ + w₋)·ĉĉᵀ + (w₊ − w₋)·(φĉᵀ + ĉφᵀ)
        for p in 0..npr {
            let k = p % np;
            let (wp, wm) = (self.w[p], self.w[npr + p]);
            let (sum, diff) = (wp + wm, wm - wp);
            let len = self.row_len(k);
            // the ε part: (w₋ − w₊)·(φ eᵀ + e φᵀ) and (w₊ + w₋)·e eᵀ (φ is zero in its own ε
            // column: row e of K takes φ[..e], column e takes φ[e+1..])
            let e = self.eps_col(k);
            let oe = e * (e + 1) / 2;
            let row = &self.phi[k * n..k * n + len];
            for (kk, r) in self.k[oe..oe + e.min(len)].iter_mut().zip(row) {
                *kk += diff * r;
            }
            for (i, r) in row.iter().enumerate().skip(e + 1) {
                self.k[i * (i + 1) / 2 + e] += diff * r;
            }
            self.k[oe + e] += sum;
            let s = self.pair_s[p];
            if s != 0.0 {
                // the torque part: (w₊ − w₋)·s·(φ 1ᵀ + 1 φᵀ) over the block's torques T, then
                // (w₊ + w₋)·(s²·1 1ᵀ − s·(1 eᵀ + e 1ᵀ)); the block's torques are e−4..e
                let c = -diff * s;
                for t in e - 4..e {
                    for (j, r) in row.iter().enumerate() {
                        let (a, b) = if j >= t { (j, t) } else { (t, j) };
                        self.k[a * (a + 1) / 2 + b] += c * r;
                    }
                    self.k[t * (t + 1) / 2 + t] += c * row[t];
                    let ot = t * (t + 1) / 2;
                    for kk in &mut self.k[ot + e - 4..=ot + t] {
                        *kk += sum * s * s;
                    }
                    self.k[oe + t] -= sum * s;
                }
            }
        }
        // differential rows: (w₊ + w₋)·(e_a − e_b)(e_a − e_b)ᵀ
        let (b0, nd) = (2 * npr + 2 * n, self.diff.len());
        for (q, &[a, b]) in self.diff.iter().enumerate() {
            let wsum = self.w[b0 + q] + self.w[b0 + nd + q];
            let (hi, lo) = if a > b { (a, b) } else { (b, a) };
            self.k[a * (a + 1) / 2 + a] += wsum;
            self.k[b * (b + 1) / 2 + b] += wsum;
            self.k[hi * (hi + 1) / 2 + lo] -= wsum;
        }
        // Cholesky, row by row: L[i][j] = (K[i][j] − L[i][..j]·L[j][..j]) / L[j][j]
        for i in 0..n {
            let oi = i * (i + 1) / 2;
            self.k[oi + i] += self.h[i] + self.w[2 * npr + i] + self.w[2 * npr + n + i];
            let (done, rest) = self.k.split_at_mut(oi);
            let ri = &mut rest[..=i];
            for j in 0..i {
                let oj = j * (j + 1) / 2;
                let lj = &done[oj..oj + j];
                let dot: f64 = ri[..j].iter().zip(lj).map(|(x, y)| x * y).sum();
                ri[j] = (ri[j] - dot) * self.inv_diag[j];
            }
            let d = ri[i] - ri[..i].iter().map(|v| v * v).sum::<f64>();
            if !(d > 0.0 && d.is_finite()) {
                return false;
            }
            ri[i] = d.sqrt();
            self.inv_diag[i] = 1.0 / ri[i];
        }
        true
    }

    /// Solves K·x = rhs in place with the factor.
    fn back_solve(&mut self) {
        let n = self.n;
        for i in 0..n {
            let oi = i * (i + 1) / 2;
            let dot: f64 = self.k[oi..oi + i].iter().zip(&self.rhs[..i]).map(|(a, b)| a * b).sum();
            self.rhs[i] = (self.rhs[i] - dot) * self.inv_diag[i];
        }
        // Lᵀx = y by columns of Lᵀ, i.e. the contiguous rows of L
        for i in (0..n).rev() {
            let oi = i * (i + 1) / 2;
            let xi = self.rhs[i] * self.inv_diag[i];
            self.rhs[i] = xi;
            for (x, l) in self.rhs[..i].iter_mut().zip(&self.k[oi..oi + i]) {
                *x -= l * xi;
            }
        }
    }

    /// Newton direction for the current r_d, r_p and r_c (factor already done).
    fn direction(&mut self) {
        // rhs = −r_d − Gᵀ(W r_p − S⁻¹ r_c)
        let terms = self.w.iter().zip(&self.rp).zip(self.rc.iter().zip(&self.inv_s));
        for (gz, ((w, rp), (rc, inv))) in self.gz.iter_mut().zip(terms) {
            *gz = w * rp - rc * inv;
        }
        let mut tmp = std::mem::take(&mut self.rhs);
        self.gt_mul(&self.gz, &mut tmp);
        for (t, rd) in tmp.iter_mut().zip(&self.rd) {
            *t = -rd - *t;
        }
        self.rhs = tmp;
        self.back_solve();
        self.dz.copy_from_slice(&self.rhs);
        let mut gdz = std::mem::take(&mut self.gz);
        self.g_mul(&self.dz, &mut gdz);
        for ((ds, dl), ((rp, g), ((rc, l), inv))) in self
            .ds
            .iter_mut()
            .zip(&mut self.dl)
            .zip(self.rp.iter().zip(&gdz).zip(self.rc.iter().zip(&self.lam).zip(&self.inv_s)))
        {
            *ds = -rp - g;
            *dl = -(rc + l * *ds) * inv;
        }
        self.gz = gdz;
    }

    fn max_step(&self, ds: &[f64], dl: &[f64]) -> f64 {
        // divide only where the ratio would shorten the step
        let mut a: f64 = 1.0;
        for ((s, l), (ds, dl)) in self.s.iter().zip(&self.lam).zip(ds.iter().zip(dl)) {
            if ds * a < -s {
                a = -s / ds;
            }
            if dl * a < -l {
                a = -l / dl;
            }
        }
        a
    }

    /// Loads `qp` (SI), solves, and leaves the SI solution in `x`. Returns the status and the
    /// number of iterations.
    pub fn solve(&mut self, qp: &CondensedQp) -> (DenseStatus, u32) {
        let (n, np) = (self.n, self.n_p);
        let m = self.m;
        for j in 0..n {
            let d = self.d[j];
            self.h[j] = qp.h_diag[j] * d * d;
            self.g[j] = qp.g[j] * d;
            self.lo[j] = qp.lb[j] / d;
            self.hi[j] = qp.ub[j] / d;
        }
        for k in 0..np {
            for j in 0..n {
                self.phi[k * n + j] = qp.phi[(k, j)] * self.d[j];
            }
        }
        let npr = self.n_pairs;
        self.hv[..2 * npr].copy_from_slice(qp.b.as_slice());
        for (ps, qs) in self.pair_s.iter_mut().zip(&qp.pair_s) {
            *ps = qs * super::TORQUE_SCALE;
        }
        for j in 0..n {
            self.hv[2 * npr + j] = self.hi[j];
            self.hv[2 * npr + n + j] = -self.lo[j];
        }
        // differential rows act on torques: in the torques' unit
        self.diff_bound = qp.diff_bound / self.d[0];
        let nd = self.diff.len();
        self.hv[2 * npr + 2 * n..2 * npr + 2 * n + 2 * nd].fill(self.diff_bound);
        if !self.outer.is_empty() {
            for k in 0..np {
                let len = self.row_len(k);
                let row = &self.phi[k * n..k * n + len];
                let all = self.k.len();
                let out = &mut self.outer[k * all..(k + 1) * all];
                let mut at = 0;
                for i in 0..len {
                    for j in 0..=i {
                        out[at] = row[i] * row[j];
                        at += 1;
                    }
                }
            }
        }
        // start: the unconstrained minimiser −g/h (H is diagonal) pulled inside the box, slacks
        // at least START_SLACK, multipliers START_MU/s: a point near the central path. The margin
        // from the box is at most START_MARGIN: a start 5 % into ε's wide range [0, slack_max]
        // left every soft row far from binding, and the iterates then reached the active set
        // badly centred (9–10 iterations, and Mehrotra cycling with longer steps); with the cap,
        // 6–7 on the recorded traces and a mean of 7.4 over 15 000 random states.
        for j in 0..n {
            let (lo, hi) = (self.lo[j], self.hi[j]);
            let margin = (0.05 * (hi - lo)).min(START_MARGIN);
            self.z[j] = (-self.g[j] / self.h[j]).clamp(lo + margin, hi - margin);
        }
        let mut gz = std::mem::take(&mut self.gz);
        self.g_mul(&self.z, &mut gz);
        let start = self.s.iter_mut().zip(&mut self.lam);
        for ((s, l), (h, gzi)) in start.zip(self.hv.iter().zip(&gz)) {
            *s = (h - gzi).max(START_SLACK);
            *l = START_MU / *s;
        }
        self.gz = gz;
        let gnorm = self.g.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1.0);
        let mut status = DenseStatus::MaxIterations;
        let mut iters = 0;
        for it in 0..self.max_iter {
            iters = it;
            // residuals
            let mut tmp = std::mem::take(&mut self.rd);
            self.gt_mul(&self.lam, &mut tmp);
            for (t, ((h, z), g)) in tmp.iter_mut().zip(self.h.iter().zip(&self.z).zip(&self.g)) {
                *t += h * z + g;
            }
            self.rd = tmp;
            let mut gz = std::mem::take(&mut self.gz);
            self.g_mul(&self.z, &mut gz);
            let mut mu = 0.0;
            let mut rp_max: f64 = 0.0;
            let rows = self.rp.iter_mut().zip(gz.iter().zip(&self.hv));
            for ((rp, (gzi, h)), (s, l)) in rows.zip(self.s.iter().zip(&self.lam)) {
                *rp = gzi + s - h;
                rp_max = rp_max.max(rp.abs());
                mu += s * l;
            }
            self.gz = gz;
            mu /= m as f64;
            let rd_max = self.rd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !(mu.is_finite() && rd_max.is_finite() && rp_max.is_finite()) {
                status = DenseStatus::NumericalError;
                break;
            }
            // Converged: dual residual 1e-8 relative, primal 1e-9, complementarity 1e-10 (all in
            // the scaled units; the duality gap m·μ is then below 6e-9 in objective units).
            if rd_max <= 10.0 * self.tol * gnorm && rp_max <= self.tol && mu <= 1e-1 * self.tol {
                status = DenseStatus::Solved;
                break;
            }
            // Near the end the normal equations lose digits (W spans ~16 decades): an iterate
            // that is already accurate to 1e-6/1e-7/1e-9 is accepted rather than lost.
            let acceptable = rd_max <= 1e3 * self.tol * gnorm && rp_max <= 1e2 * self.tol && mu <= self.tol;
            let weights = self.inv_s.iter_mut().zip(&mut self.w);
            for ((inv, w), (s, l)) in weights.zip(self.s.iter().zip(&self.lam)) {
                *inv = 1.0 / s;
                *w = l * *inv;
            }
            if !self.factor() {
                status = if acceptable { DenseStatus::Solved } else { DenseStatus::NumericalError };
                break;
            }
            // predictor
            for (rc, (s, l)) in self.rc.iter_mut().zip(self.s.iter().zip(&self.lam)) {
                *rc = s * l;
            }
            self.direction();
            let a_aff = self.max_step(&self.ds, &self.dl);
            let mut mu_aff = 0.0;
            for ((s, l), (ds, dl)) in self.s.iter().zip(&self.lam).zip(self.ds.iter().zip(&self.dl)) {
                mu_aff += (s + a_aff * ds) * (l + a_aff * dl);
            }
            mu_aff /= m as f64;
            let sigma = (mu_aff / mu).powi(3).min(1.0);
            // the affine direction is kept for the corrector's second-order term; direction()
            // overwrites ds and dl entirely
            std::mem::swap(&mut self.ds, &mut self.ds_aff);
            std::mem::swap(&mut self.dl, &mut self.dl_aff);
            // corrector
            let rows = self.rc.iter_mut().zip(self.s.iter().zip(&self.lam));
            for ((rc, (s, l)), (da, la)) in rows.zip(self.ds_aff.iter().zip(&self.dl_aff)) {
                *rc = s * l + da * la - sigma * mu;
            }
            self.direction();
            let a = (0.99 * self.max_step(&self.ds, &self.dl)).min(1.0);
            if a < 1e-10 {
                status = if acceptable { DenseStatus::Solved } else { DenseStatus::NumericalError };
                break;
            }
            for (z, dz) in self.z.iter_mut().zip(&self.dz) {
                *z += a * dz;
            }
            for ((s, l), (ds, dl)) in self.s.iter_mut().zip(&mut self.lam).zip(self.ds.iter().zip(&self.dl)) {
                *s += a * ds;
                *l += a * dl;
            }
            iters = it + 1;
        }
        to_si(&self.d, 2 * npr, &self.z, &self.lam, &mut self.x, &mut self.duals);
        (status, iters)
    }
}

impl QpSolver for DenseQp {
    fn solve_qp(&mut self, qp: &CondensedQp) -> (QpStatus, u32) {
        let (st, it) = self.solve(qp);
        let st = match st {
            DenseStatus::Solved => QpStatus::Solved,
            DenseStatus::MaxIterations => QpStatus::Failed(super::QpFailure::MaxIterations),
            DenseStatus::NumericalError => QpStatus::Failed(super::QpFailure::NumericalError),
        };
        (st, it)
    }
    fn x(&self) -> &[f64] {
        &self.x
    }
    fn duals(&self) -> Vec<f64> {
        self.duals.clone()
    }
}
