//! The working set's changes: a constraint's normal, adding a general row or fixing a bound,
//! dropping either, and the bulk fix of every violated bound (`fix_violated_bounds`) with its
//! undo; each keeps the factors of `factor` current (the module head of `super` says how).

use super::*;

impl ActiveSetQp {
    /// Normal of constraint i (any kind) into `np`; returns its right-hand side.
    pub(super) fn normal(&mut self, phi: &[f64], i: usize) -> f64 {
        if let Some((j, sg)) = self.as_bound(i) {
            self.np.fill(0.0);
            self.np[j] = f64::from(sg);
            if sg > 0 {
                self.lo[j]
            } else {
                -self.hi[j]
            }
        } else {
            self.general_normal(phi, i)
        }
    }

    pub(super) fn add(&mut self, i: usize, u: f64, rhs: f64) -> bool {
        let factored = if let Some((j, sg)) = self.as_bound(i) {
            self.fix(j, sg);
            self.ub[j] = u;
            self.update_for_variable(j, true)
        } else if !self.push_general(i, rhs, u) {
            return false;
        } else {
            self.factor_from(self.q - 1)
        };
        self.is_active[i] = true;
        self.updates += 1;
        factored
    }

    /// Appends general constraint i (its normal in `np`, right-hand side `rhs`) to S with
    /// multiplier u; false if S is full (more general rows than variables: dependent, which
    /// DEP_TOL missed numerically).
    pub(super) fn push_general(&mut self, i: usize, rhs: f64, u: f64) -> bool {
        let (n, q) = (self.n, self.q);
        if q >= n {
            return false;
        }
        self.s_rows[q * n..(q + 1) * n].copy_from_slice(&self.np);
        self.s_ids[q] = i;
        self.s_b[q] = rhs;
        self.u[q] = u;
        self.q = q + 1;
        true
    }

    /// Fixes variable j at its bound σ (+1 lower, −1 upper).
    pub(super) fn fix(&mut self, j: usize, sg: i8) {
        self.hf[j] = 0.0;
        self.sgn[j] = f64::from(sg);
    }

    /// Frees variable j (its bound out of the working set, the multiplier zero).
    pub(super) fn free(&mut self, j: usize) {
        self.hf[j] = self.hinv[j];
        self.sgn[j] = 0.0;
        self.ub[j] = 0.0;
    }

    /// The constraint index of the bound that fixes variable j (`as_bound`'s inverse).
    pub(super) fn bound_id(&self, j: usize) -> usize {
        bound_row(self.m_soft, self.n, j, self.sgn[j])
    }

    /// Row k out of S. The factor's rows below k move up by one without their column k, which
    /// the trailing block then takes back as a rank-one update (that column as c).
    pub(super) fn drop_general(&mut self, k: usize) -> bool {
        let (n, q) = (self.n, self.q);
        self.is_active[self.s_ids[k]] = false;
        for p in k..q - 1 {
            self.s_ids[p] = self.s_ids[p + 1];
            self.s_b[p] = self.s_b[p + 1];
            self.u[p] = self.u[p + 1];
            self.s_rows.copy_within((p + 1) * n..(p + 2) * n, p * n);
            let from = (p + 1) * n;
            self.w[p] = self.ll[from + k];
            self.ll.copy_within(from..from + k, p * n);
            self.ll.copy_within(from + k + 1..from + p + 2, p * n + k);
            self.linv[p] = self.linv[p + 1];
        }
        self.q = q - 1;
        self.updates += 1;
        self.rank_one(k, false) || self.factor()
    }

    /// Variable j's bound σ into W (`fix`, and its constraint active); the factor left to the
    /// caller (`release`'s inverse).
    pub(super) fn hold(&mut self, j: usize, sg: i8) {
        self.fix(j, sg);
        let i = self.bound_id(j);
        self.is_active[i] = true;
    }

    /// Variable j's bound out of W (`free`, and its constraint no longer active); the factor
    /// left to the caller.
    pub(super) fn release(&mut self, j: usize) {
        let i = self.bound_id(j);
        self.is_active[i] = false;
        self.free(j);
    }

    pub(super) fn drop_bound(&mut self, j: usize) -> bool {
        self.release(j);
        self.updates += 1;
        self.update_for_variable(j, false)
    }

    /// Every bound the point violates fixed at once and one solve, instead of a dual step each
    /// (after a soft row joins, its direction pushes most torques past their limits together:
    /// the random states' longest solves were runs of such steps). A
    /// fixed bound whose multiplier comes out negative is let go again, the most negative
    /// first. Kept only if every multiplier of W itself stays ≥ 0: then the point is the
    /// minimiser over W ∪ V with all multipliers ≥ 0 — dual feasible, as the method needs —
    /// and its objective is above the current one (the current point is the unique minimiser
    /// over W and violates every bound of V), so the objective still rises strictly from one
    /// working set to the next and the method still ends. Otherwise W, z and the multipliers
    /// are restored and the caller takes its dual step. Not tried with fewer than two bounds
    /// violated (one is the dual step's own case).
    pub(super) fn fix_violated_bounds(&mut self) -> Bulk {
        let (n, q) = (self.n, self.q);
        // V: the bounds violated, read from the slacks (`slacks`: hi − z, then z − lo); a
        // fixed variable violates neither
        let ms = self.m_soft;
        let (up, lo) = self.sv[ms..ms + 2 * n].split_at(n);
        if up.iter().chain(lo).filter(|s| **s < -FEAS_TOL).count() < 2 {
            return Bulk::Fewer;
        }
        let side = |s: &Self, j: usize| if s.sv[ms + n + j] < -FEAS_TOL { 1 } else { -1 };
        let mut nv = 0;
        for j in 0..n {
            if self.sv[ms + j] < -FEAS_TOL || self.sv[ms + n + j] < -FEAS_TOL {
                self.bulk[nv] = j;
                nv += 1;
            }
        }
        self.z_save.copy_from_slice(&self.z);
        self.u_save[..q].copy_from_slice(&self.u[..q]);
        self.ub_save.copy_from_slice(&self.ub);
        let mut factored = true;
        for t in 0..nv {
            let j = self.bulk[t];
            self.hold(j, side(self, j));
            factored = factored && self.update_for_variable(j, true);
        }
        while factored && nv > 0 {
            self.eq_solve();
            // the most negative multiplier: of W's general rows, W's bounds, or V's bounds
            let (mut most, mut at, mut in_v) = (-FEAS_TOL, usize::MAX, false);
            for p in 0..self.q {
                if self.u[p] < most {
                    (most, at) = (self.u[p], p);
                }
            }
            for j in 0..n {
                if self.sgn[j] != 0.0 && self.ub[j] < most {
                    (most, at) = (self.ub[j], j);
                    in_v = self.bulk[..nv].contains(&j);
                }
            }
            if at == usize::MAX {
                // as after the hot start: the multipliers within the tolerance below 0 are 0
                for u in self.u[..self.q].iter_mut() {
                    *u = u.max(0.0);
                }
                for (u, s) in self.ub.iter_mut().zip(&self.sgn) {
                    *u = pick(*s != 0.0, u.max(0.0), *u);
                }
                self.updates += nv as u32;
                return Bulk::Kept;
            }
            if !in_v {
                break;
            }
            let k = self.bulk[..nv].iter().position(|&j| j == at).unwrap_or(0);
            self.bulk.copy_within(k + 1..nv, k);
            nv -= 1;
            self.release(at);
            factored = self.update_for_variable(at, false);
        }
        // restore W (a fresh factor of it) and its point
        for t in 0..nv {
            self.release(self.bulk[t]);
        }
        let refactored = if nv > 0 || !factored { self.factor() } else { true };
        self.z.copy_from_slice(&self.z_save);
        self.u[..q].copy_from_slice(&self.u_save[..q]);
        self.ub.copy_from_slice(&self.ub_save);
        if refactored {
            Bulk::Refused
        } else {
            Bulk::Failed
        }
    }
}
