//! Where the active set starts: empty (`reset`), from the clipped unconstrained minimiser
//! (`cold_start`), from a working set guessed from the soft rows' structure (`guess`), or from
//! the previous step's working set (`hot_start`; the module head of `super` says how).

use super::*;

impl ActiveSetQp {
    /// The empty working set at the unconstrained minimiser.
    pub(super) fn reset(&mut self) {
        for j in 0..self.n {
            self.z[j] = -self.g[j] * self.hinv[j];
            self.free(j);
        }
        self.is_active.fill(false);
        self.q = 0;
    }

    /// The unconstrained minimiser clipped to the box, every clipped variable fixed at its bound.
    /// H is diagonal, so with no general row in W this is the minimiser over those bounds, each
    /// multiplier σ_j·(h_j·z_j + g_j) > 0: a dual-feasible start that saves the dual method one
    /// step per bound (7 % fewer instructions on the random states).
    pub(super) fn cold_start(&mut self) {
        self.reset();
        // every variable written through selects (`fix` and `bound_id` as values): which are
        // clipped differs from state to state, and a branch on it was missed as often as not
        let (n, ms) = (self.n, self.m_soft);
        for j in 0..n {
            let (z, lo, hi) = (self.z[j], self.lo[j], self.hi[j]);
            let (below, above) = (z < lo, z > hi);
            let sg = f64::from(u8::from(below)) - f64::from(u8::from(above));
            let at = pick(below, lo, pick(above, hi, z));
            let fixed = below || above;
            self.z[j] = at;
            self.sgn[j] = sg;
            self.hf[j] = pick(fixed, 0.0, self.hinv[j]);
            self.ub[j] = pick(fixed, sg * (self.h[j] * at + self.g[j]), 0.0);
            self.is_active[ms + j] = above;
            self.is_active[ms + n + j] = below;
        }
    }

    /// A working set for a cold start (after `cold_start`) from the soft rows' structure, into
    /// `prev` for `hot_start`; None (and the slacks at the clipped minimiser kept) when no soft
    /// row is violated by more than GUESS_VIOLATION. The slowest cold solves were states the
    /// torques cannot bring under the limit: all rows of one side violated at the clipped
    /// minimiser, and at the optimum one row per move block binding with its ε > 0, the torques
    /// of one side at the bound that eases the row, ε ≥ 0 elsewhere — which the dual method
    /// reached one constraint at a time, adding rows it later dropped (18–25 changes). The
    /// guess: each block whose most violated row exceeds the threshold contributes that row (ε
    /// free) and those of its torques the clipped start holds at the bound on the side that
    /// raises the row's nᵀz (σ_j·n_j < 0); any other block its ε ≥ 0. Only the speed depends on
    /// it: `hot_start` makes any set a dual-feasible start.
    pub(super) fn guess(&mut self, phi: &[f64]) -> Option<usize> {
        self.slacks(phi);
        let (n, ms, n_c) = (self.n, self.m_soft, self.n_c);
        let np2 = ms / 2;
        if self.sv[..ms].iter().fold(0.0f64, |a, &b| a.min(b)) > -GUESS_VIOLATION {
            self.fresh = true;
            return None;
        }
        // the most violated soft row of each move block beyond the threshold (`bulk` and
        // `z_save` as scratch: its index and slack)
        for b in 0..n_c {
            self.bulk[b] = usize::MAX;
            self.z_save[b] = -GUESS_VIOLATION;
        }
        for i in 0..ms {
            let p = if i < np2 { i } else { i - np2 };
            let (_, blk) = self.pair_at(p);
            let s = self.sv[i];
            if s < self.z_save[blk] {
                self.z_save[blk] = s;
                self.bulk[blk] = i;
            }
        }
        let mut len = 0;
        for b in 0..n_c {
            let i = self.bulk[b];
            if i == usize::MAX {
                self.prev[len] = bound_row(ms, n, NU * b + 4, 1.0);
                len += 1;
                continue;
            }
            self.prev[len] = i;
            len += 1;
            self.general_normal(phi, i);
            for j in NU * b..NU * b + 4 {
                if self.np[j] * self.sgn[j] < 0.0 {
                    self.prev[len] = bound_row(ms, n, j, self.sgn[j]);
                    len += 1;
                }
            }
        }
        Some(len)
    }

    /// The previous working set (or `guess`'s) as equalities in one solve, from the empty set;
    /// false if it is dependent now or not dual feasible. In the first `absorb` rounds the bounds
    /// the minimiser violates join before any multiplier is looked at (a guess fixes only the
    /// torques it is sure of).
    pub(super) fn hot_start(&mut self, phi: &[f64], len: usize, absorb: u32) -> bool {
        self.reset();
        let n = self.n;
        for idx in 0..len {
            let i = self.prev[idx];
            if let Some((j, sg)) = self.as_bound(i) {
                if self.sgn[j] != 0.0 {
                    return false;
                }
                self.fix(j, sg);
            } else {
                let rhs = self.general_normal(phi, i);
                if !self.push_general(i, rhs, 0.0) {
                    return false;
                }
            }
            self.is_active[i] = true;
        }
        if !self.factor() {
            return false;
        }
        // The constraints of the old set whose multipliers are negative now are let go and the
        // rest solved again, until every multiplier is ≥ 0: the minimiser over what is left is
        // a dual-feasible start like any other (Goldfarb–Idnani need no more), and keeps the
        // part of the old set that still holds instead of starting cold. All negative ones go
        // in one round, not the most negative alone: one solve per round instead of one per
        // constraint (the hot starts on the random states let go of up to 5 in a row).
        let mut absorb = absorb;
        for _ in 0..=len + absorb as usize {
            // each round but the last fixes a bound or lets a constraint go; a set that needs
            // more rounds than this is given up (false: the caller starts cold)
            self.eq_solve();
            if absorb > 0 {
                absorb -= 1;
                let mut any = false;
                for j in 0..n {
                    let (z, lo, hi) = (self.z[j], self.lo[j], self.hi[j]);
                    if self.sgn[j] == 0.0 && (z < lo - FEAS_TOL || z > hi + FEAS_TOL) {
                        self.hold(j, if z < lo { 1 } else { -1 });
                        any = true;
                        if !self.update_for_variable(j, true) {
                            return false;
                        }
                    }
                }
                if any {
                    continue;
                }
                absorb = 0;
            }
            let q = self.q;
            let negative = |u: &f64| *u < -FEAS_TOL;
            let fixed_negative = (0..n).any(|j| self.sgn[j] != 0.0 && negative(&self.ub[j]));
            if !fixed_negative && !self.u[..q].iter().any(negative) {
                for u in self.u[..q].iter_mut() {
                    *u = u.max(0.0);
                }
                for j in 0..n {
                    if self.sgn[j] != 0.0 {
                        self.ub[j] = self.ub[j].max(0.0);
                    }
                }
                return true;
            }
            // bounds first, then the general rows from the last, so that the indices hold
            for j in 0..n {
                if self.sgn[j] != 0.0 && negative(&self.ub[j]) && !self.drop_bound(j) {
                    return false;
                }
            }
            for p in (0..q).rev() {
                if negative(&self.u[p]) && !self.drop_general(p) {
                    return false;
                }
            }
        }
        false
    }
}
