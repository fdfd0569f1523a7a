//! The active set's factor: the Cholesky factor of M = N_S,Fᵀ·H_F⁻¹·N_S,F (the general rows of
//! the working set over the free variables), its solves and its rank-one updates when a
//! variable is fixed or freed (the formulas in `super`'s head).

use super::*;

impl ActiveSetQp {
    /// The Cholesky factor of M over the free variables, each entry of M formed where the
    /// factorisation needs it; false if M is singular.
    pub(super) fn factor(&mut self) -> bool {
        self.factor_from(0)
    }

    /// Rows `from..q` of the factor, the rows above kept (after an append, the last row only:
    /// the same operations as a full factorisation, so the same bits).
    pub(super) fn factor_from(&mut self, from: usize) -> bool {
        let (n, q) = (self.n, self.q);
        for i in from..q {
            for k in 0..=i {
                let (ri, rk) = (&self.s_rows[i * n..(i + 1) * n], &self.s_rows[k * n..(k + 1) * n]);
                let mut s: f64 = ri.iter().zip(rk).zip(&self.hf).map(|((a, b), h)| a * b * h).sum();
                for t in 0..k {
                    s -= self.ll[i * n + t] * self.ll[k * n + t];
                }
                if i == k {
                    if !(s > PIVOT_TOL) {
                        return false;
                    }
                    self.ll[i * n + i] = s.sqrt();
                    self.linv[i] = 1.0 / self.ll[i * n + i];
                } else {
                    self.ll[i * n + k] = s * self.linv[k];
                }
            }
        }
        true
    }

    /// x = M⁻¹·x in place (x: q long) with the factor.
    pub(super) fn chol_solve(&self, x: &mut [f64]) {
        let (n, q) = (self.n, self.q);
        for i in 0..q {
            let mut s = x[i];
            for t in 0..i {
                s -= self.ll[i * n + t] * x[t];
            }
            x[i] = s * self.linv[i];
        }
        for i in (0..q).rev() {
            let mut s = x[i];
            for t in i + 1..q {
                s -= self.ll[t * n + i] * x[t];
            }
            x[i] = s * self.linv[i];
        }
    }

    /// The factor of M ± c·cᵀ from the factor of M, in O(q²) (the rotations of the textbook
    /// rank-one update), with c in `w` (overwritten), acting on rows and columns `k0..q` (c is
    /// zero above k0). False if a downdate's pivot falls below PIVOT_TOL: the caller refactors.
    pub(super) fn rank_one(&mut self, k0: usize, downdate: bool) -> bool {
        let (n, q) = (self.n, self.q);
        let sign = if downdate { -1.0 } else { 1.0 };
        for k in k0..q {
            let lkk = self.ll[k * n + k];
            let xk = self.w[k];
            if xk == 0.0 {
                continue;
            }
            let d = lkk * lkk + sign * xk * xk;
            if !(d > PIVOT_TOL) {
                return false;
            }
            let r = d.sqrt();
            let (c, s) = (r / lkk, xk / lkk);
            self.ll[k * n + k] = r;
            self.linv[k] = 1.0 / r;
            let cinv = 1.0 / c;
            for i in k + 1..q {
                let l = (self.ll[i * n + k] + sign * s * self.w[i]) * cinv;
                self.ll[i * n + k] = l;
                self.w[i] = c * self.w[i] - s * l;
            }
        }
        true
    }

    /// The factor after variable j's term h_j⁻¹·c·cᵀ (c_i = S_ij) left M (j fixed, `downdate`) or
    /// joined it (j freed); refactors where the downdate cannot.
    pub(super) fn update_for_variable(&mut self, j: usize, downdate: bool) -> bool {
        let (n, q) = (self.n, self.q);
        let sq = self.hinv[j].sqrt();
        for i in 0..q {
            self.w[i] = sq * self.s_rows[i * n + j];
        }
        self.rank_one(0, downdate) || self.factor()
    }
}
