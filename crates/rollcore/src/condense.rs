//! The condensed QP of paper §3.2–3.4 and Appendix C (docs/theory.md §5), in SI units.
//!
//! Decision variables z = [u_0, …, u_{N_c−1}], u_i = [T_fl, T_fr, T_rl, T_rr, ε]; moves after the
//! control window repeat u_{N_c−1} (eq. 19). The problem is
//!
//! ```text
//! min ½ zᵀ H z + gᵀ z   s.t.   A z ≤ b,   lb ≤ z ≤ ub
//! ```
//!
//! with H diagonal, the soft RI rows of eq. 20/23b and the box of eq. 21. The soft rows come in
//! ± pairs, one pair per prediction step and bounded quantity:
//!
//! ```text
//! ±y_k + s·ΣT_k − ε_k ≤ B        (ΣT_k: the four torques of move block(k))
//! ```
//!
//! With an axle motor behind an open differential (`Actuators::FrontMotor`, `RearMotor`) each
//! move block adds the pair ±(T_l − T_r) ≤ brake_max on that axle's wheels (the differential
//! rows, `diff`): the two wheels get the motor's torque alike and differ only by their brakes.
//!
//! With `RiConstraint::Car` one pair per step, s = 0, B = RI_max (the paper's eq. 20). With
//! `RiConstraint::Axle` two pairs per step, one per axle: axle a carries the share χ_a of the
//! lateral load transfer y·m·g and the load F_a = m·g·L_other/L ∓ h·ΣT/(L·R_e) (the torques'
//! longitudinal load transfer), and χ_a·m·g·|y| ≤ RI_max·F_a divided by χ_a·m·g gives
//! B = RI_max·L_other/(L·χ_a), s = ±RI_max·h/(L·R_e·χ_a·m·g) (+ front, − rear). With
//! `RiConstraint::AxleMeasured` the same pairs with s = 0 and the load shifted by the measured
//! longitudinal acceleration a_x instead (`CondensedQp::longitudinal_accel`, constant over the
//! horizon): B = RI_max·(L_other/L ∓ h·a_x/(L·g))/χ_a (− front, + rear).

use nalgebra::{DMatrix, DVector, Vector6};

use crate::error::Result;
use crate::model::{continuous_model, initial_state, DiscreteModel, NU};
use crate::params::{Actuators, MpcTuning, RiConstraint, VehicleParams, G};

/// Width of a row of [A | B_T | e | x₀] in `CondensedQp::update`: six states, four torques,
/// the offset, the initial state.
const ROW: usize = 12;

/// The rows of [A | B_T | e | x₀] (row i: A's row i, B's torque columns' entry i, e_i, x₀_i)
/// into `rows`, and C: what `CondensedQp::horizon` combines. Written in place and always
/// inlined, as the code it replaced in `update` was: returned by value, or inlined at LLVM's
/// choice, `update` ran 98 instructions a step more (callgrind, the traces).
#[inline(always)]
fn horizon_input(model: &DiscreteModel, x0: &Vector6<f64>, rows: &mut [[f64; ROW]; 6]) -> [f64; 6] {
    let (ma, mb, me, xs) = (model.a.as_slice(), model.b.as_slice(), model.e.as_slice(), x0.as_slice());
    for (i, row) in rows.iter_mut().enumerate() {
        for j in 0..6 {
            row[j] = ma[6 * j + i];
        }
        for w in 0..4 {
            row[6 + w] = mb[6 * w + i];
        }
        row[10] = me[i];
        row[11] = xs[i];
    }
    [model.c[0], model.c[1], model.c[2], model.c[3], model.c[4], model.c[5]]
}

/// Which condensed move a prediction step k (0-based, y_{k+1}) uses.
#[inline]
pub fn block_of(k: usize, n_c: usize) -> usize {
    k.min(n_c - 1)
}

/// out[k] += Σ_j Φ[k, j]·x[j] for a column-major Φ of `n_p` rows (`out`: n_p long, one column
/// per entry of x), each row's sum taken in column order, as a pass down each column would: the
/// same operations in the same order, so the same bits. Four rows at a time are summed in
/// registers; the pass down each column loaded and stored every entry of `out` once per column
/// (the active set's slacks and the prediction). Out of line: one copy
/// of its code on the step's path for both callers.
#[inline(never)]
pub fn phi_mul_acc(phi: &[f64], n_p: usize, x: &[f64], out: &mut [f64]) {
    let out = &mut out[..n_p];
    let cols = phi.chunks_exact(n_p).zip(x);
    let mut r = 0;
    while r + 4 <= n_p {
        let mut acc = [out[r], out[r + 1], out[r + 2], out[r + 3]];
        for (col, xj) in cols.clone() {
            let c = &col[r..r + 4];
            for i in 0..4 {
                acc[i] += c[i] * xj;
            }
        }
        out[r..r + 4].copy_from_slice(&acc);
        r += 4;
    }
    for (k, o) in out.iter_mut().enumerate().skip(r) {
        let mut s = *o;
        for (col, xj) in cols.clone() {
            s += col[k] * xj;
        }
        *o = s;
    }
}

/// Condensed QP data, allocated once for a tuning and refilled in place.
#[derive(Debug, Clone)]
pub struct CondensedQp {
    pub n_p: usize,
    pub n_c: usize,
    /// Diagonal of H (5·N_c).
    pub h_diag: DVector<f64>,
    pub g: DVector<f64>,
    /// Soft-row pairs: N_p (car) or 2·N_p (axle: front pairs, then rear pairs).
    pub n_pairs: usize,
    /// Coefficient s of each pair on the torques of its move block (0 for the car's RI).
    pub pair_s: Vec<f64>,
    /// Right-hand sides of the inequality rows (2·n_pairs): first the + rows of every pair, then
    /// the − rows. The rows themselves are not stored: `soft_row` forms an entry from Φ and the
    /// pairs (the active set and the dense interior point read that structure; storing the
    /// dense rows cost 49 cache lines written per step for the one solver that reads entries).
    pub b: DVector<f64>,
    pub lb: DVector<f64>,
    pub ub: DVector<f64>,
    /// Free response S_x·x₀ of the RI over the horizon (N_p).
    pub y_free: DVector<f64>,
    /// Forced response: y = y_free + phi·z (N_p × 5·N_c). Its structural zeros (the slack
    /// columns, each move's columns before the move acts) are written once, at `new`, and not
    /// by `update`.
    pub phi: DMatrix<f64>,
    /// Per-wheel motor limits (min, max) [N·m] replacing the vehicle's t_min/t_max, e.g. a dead
    /// motor (0, 0). None: the vehicle's limits on every wheel.
    pub motor_limits: Option<([f64; 4], [f64; 4])>,
    /// Differential rows: variable pairs (l, r), one per move block, with |z_l − z_r| ≤
    /// `diff_bound` [N·m]; empty unless the layout has an open differential. The solvers order
    /// their rows soft (2·n_pairs), upper bounds (n), lower bounds (n), then z_l − z_r ≤ B for
    /// every pair and z_r − z_l ≤ B for every pair.
    pub diff: Vec<[usize; 2]>,
    pub diff_bound: f64,
    /// Per-wheel torque the tyres can carry on top of a lateral force [N·m] (see
    /// `MpcTuning::friction_share_front`): each wheel's torque stays within
    /// [min(T_drv, −cap), max(T_drv, cap)] as well as the motor limits. None: motor limits only.
    pub friction_caps: Option<[f64; 4]>,
    /// The measured longitudinal acceleration [m/s²] whose load transfer the
    /// `RiConstraint::AxleMeasured` rows take (0: the static axle loads); unused otherwise.
    pub longitudinal_accel: f64,
}

impl CondensedQp {
    pub fn new(tuning: &MpcTuning) -> Self {
        let (n_p, n_c) = (tuning.n_p, tuning.n_c);
        let n = NU * n_c;
        let n_pairs = match tuning.ri_constraint {
            RiConstraint::Car => n_p,
            RiConstraint::Axle | RiConstraint::AxleMeasured => 2 * n_p,
        };
        Self {
            n_p,
            n_c,
            h_diag: DVector::zeros(n),
            g: DVector::zeros(n),
            n_pairs,
            pair_s: vec![0.0; n_pairs],
            b: DVector::zeros(2 * n_pairs),
            lb: DVector::zeros(n),
            ub: DVector::zeros(n),
            y_free: DVector::zeros(n_p),
            phi: DMatrix::zeros(n_p, n),
            diff: match tuning.actuators.differential() {
                Some([l, r]) => (0..n_c).map(|i| [NU * i + l, NU * i + r]).collect(),
                None => Vec::new(),
            },
            diff_bound: 0.0,
            motor_limits: None,
            friction_caps: None,
            longitudinal_accel: 0.0,
        }
    }

    pub fn n_vars(&self) -> usize {
        NU * self.n_c
    }

    /// Prediction step (0-based, y_{k+1}) of soft-row pair p.
    #[inline]
    pub fn pair_step(&self, p: usize) -> usize {
        p % self.n_p
    }

    /// Number of soft rows, 2·n_pairs.
    pub fn n_soft(&self) -> usize {
        2 * self.n_pairs
    }

    /// Number of differential pairs (rows: twice that).
    pub fn n_diff(&self) -> usize {
        self.diff.len()
    }

    /// Every inequality row: soft, box (2·n), differential (2·n_diff).
    pub fn n_rows(&self) -> usize {
        self.n_soft() + 2 * self.n_vars() + 2 * self.n_diff()
    }

    /// (s, B) of each pair kind: the car's RI, or the front's and the rear's axle RI.
    fn pair_bounds(veh: &VehicleParams, tune: &MpcTuning, a_x: f64) -> [(f64, f64); 2] {
        match tune.ri_constraint {
            RiConstraint::Car => [(0.0, tune.ri_max); 2],
            RiConstraint::AxleMeasured => {
                let l = veh.wheelbase();
                let (xf, xr) = (veh.chi_front, 1.0 - veh.chi_front);
                let shift = veh.h_cg * a_x / (l * G);
                [(0.0, tune.ri_max * (veh.l_r / l - shift) / xf), (0.0, tune.ri_max * (veh.l_f / l + shift) / xr)]
            }
            RiConstraint::Axle => {
                let l = veh.wheelbase();
                let (xf, xr) = (veh.chi_front, 1.0 - veh.chi_front);
                let shift = tune.ri_max * veh.h_cg / (l * veh.r_e * veh.m * G);
                [(shift / xf, tune.ri_max * veh.l_r / (l * xf)), (-shift / xr, tune.ri_max * veh.l_f / (l * xr))]
            }
        }
    }

    /// How many prediction steps use condensed move i.
    pub fn multiplicity(&self, i: usize) -> f64 {
        if i + 1 < self.n_c {
            1.0
        } else {
            (self.n_p - self.n_c + 1) as f64
        }
    }

    /// Refills every array for the current model, state and requests. Allocates nothing.
    ///
    /// `driver` is v (eq. 18b), `prev` the previous first move u_p, `brake` the hydraulic brake
    /// torque per wheel (≤ 0) that shifts the torque bounds (eq. 21).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        veh: &VehicleParams,
        tune: &MpcTuning,
        model: &DiscreteModel,
        x0: &Vector6<f64>,
        driver: &[f64; 4],
        prev: &[f64; 5],
        brake: &[f64; 4],
    ) {
        let (n_p, n_c) = (self.n_p, self.n_c);
        debug_assert_eq!((n_p, n_c), (tune.n_p, tune.n_c));

        // Cost (eq. 18, C.7) summed over the horizon; u_{N_c−1} appears N_p − N_c + 1 times.
        let rw = [tune.r_t, tune.r_t, tune.r_t, tune.r_t, tune.r2_eps];
        let tw = [tune.t_t, tune.t_t, tune.t_t, tune.t_t, tune.t_eps];
        let v = [driver[0], driver[1], driver[2], driver[3], 0.0];
        let w = [0.0, 0.0, 0.0, 0.0, tune.r1_eps];
        let (mut t_lo, mut t_hi) = self.motor_limits.unwrap_or(([veh.t_min; 4], [veh.t_max; 4]));
        // the layout: a wheel without a controllable motor keeps the driver's torque and can
        // only be braked, down to brake_max below it; a motor wheel with brakes reaches further
        for w in 0..4 {
            if !tune.actuators.has_motor(w) {
                (t_lo[w], t_hi[w]) = (driver[w] - veh.brake_max, driver[w]);
            } else if tune.actuators != Actuators::InWheelAwd {
                t_lo[w] -= veh.brake_max;
            }
            // a brake-led layout's rear wheels take no torque off for roll unless asked to
            // (`MpcTuning::rear_roll_braking`): a rear motor may still drive
            if w >= 2 && tune.actuators.brake_led() && !tune.rear_roll_braking {
                t_lo[w] = t_lo[w].max(driver[w]);
            }
        }
        self.diff_bound = veh.brake_max;
        if let Some(cap) = self.friction_caps {
            for w in 0..4 {
                let lo = t_lo[w].max(driver[w].min(-cap[w]));
                let hi = t_hi[w].min(driver[w].max(cap[w]));
                // a motor fault's range outside the tyre's: the fault's range stands
                if lo <= hi {
                    (t_lo[w], t_hi[w]) = (lo, hi);
                }
            }
        }
        for i in 0..n_c {
            let mult = self.multiplicity(i);
            for c in 0..NU {
                let j = NU * i + c;
                self.h_diag[j] = mult * (rw[c] + tw[c]);
                self.g[j] = mult * (w[c] - rw[c] * v[c] - tw[c] * prev[c]);
                self.lb[j] = if c < 4 { t_lo[c] + brake[c] } else { 0.0 };
                self.ub[j] = if c < 4 { t_hi[c] + brake[c] } else { tune.slack_max };
            }
        }

        // Prediction (C.9–C.12): y_{k+1} = C A^{k+1} x₀ + Σ_{j≤k} C A^{k−j} B u_j.
        // The affine tyre offsets add Σ_{j≤k} C·A^j·e_d + y₀ (zero with the linear tyre).
        // Every step k needs the row c_k = C·A^k times A, the four torque columns of B, e and x₀:
        // c_k·[A | B_T | e | x₀], one combination of the twelve-wide rows of that matrix
        // (`CondensedQp::horizon`), which vectorises along the row.
        let mut rows = [[0.0; ROW]; 6];
        let c = horizon_input(model, x0, &mut rows);
        self.fill_horizon(&rows, c, model.y0);

        // ±y_k + s·ΣT_k − ε_k ≤ B (C.13–C.15; the module's head for s and B).
        let bounds = Self::pair_bounds(veh, tune, self.longitudinal_accel);
        let np2 = self.n_pairs;
        for p in 0..np2 {
            let k = self.pair_step(p);
            let (s, bound) = bounds[p / n_p];
            self.pair_s[p] = s;
            self.b[p] = bound - self.y_free[k];
            self.b[np2 + p] = bound + self.y_free[k];
        }
    }

    /// `horizon` by the kernel the CPU runs: `horizon_avx` where it has AVX, else `horizon_rows`
    /// (always inlined, like `horizon_input`).
    #[inline(always)]
    fn fill_horizon(&mut self, rows: &[[f64; ROW]; 6], c: [f64; 6], y0: f64) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX, checked just now
            return unsafe { self.horizon_avx(rows, c, y0) };
        }
        self.horizon_rows(rows, c, y0)
    }

    /// Φ and y_free from the rows of [A | B_T | e | x₀] (`update`): out_k = c_k·rows holds
    /// c_{k+1} = c_k·A, the Markov parameters c_k·B_w, c_k·e and c_k·x₀, each entry summed over
    /// the rows from the first, the order of a dot product from its first term (so the bits of
    /// the dot products this replaced). Φ is written where it is not structurally zero (the
    /// zeros, the slack columns and the steps before a move, stay from `new`): the Markov
    /// parameters are move 0's columns, move i < N_c−1 repeats them i steps later, the held
    /// last move sums them. y_free[k] = c_{k+1}·x₀ + offset comes from the next step's out.
    #[inline(always)]
    fn horizon(&mut self, rows: &[[f64; ROW]; 6], c: [f64; 6], y0: f64, combine: impl Fn(&[f64; 6], &[[f64; ROW]; 6]) -> [f64; ROW]) {
        let (n_p, n_c) = (self.n_p, self.n_c);
        let last = NU * (n_c - 1);
        let mut held = [0.0; 4];
        let mut offset = y0;
        let mut ca = c;
        // Φ's entry (r, c) at c·N_p + r of its column-major storage
        let phi = self.phi.as_mut_slice();
        for k in 0..=n_p {
            let out = combine(&ca, rows);
            if k > 0 {
                self.y_free[k - 1] = out[11] + offset;
            }
            if k == n_p {
                break;
            }
            for w in 0..4 {
                let h = out[6 + w];
                if n_c > 1 {
                    phi[w * n_p + k] = h;
                    for i in 1..(n_c - 1).min(n_p - k) {
                        phi[(NU * i + w) * n_p + k + i] = h;
                    }
                }
                if k + n_c - 1 < n_p {
                    held[w] += h;
                    phi[(last + w) * n_p + k + n_c - 1] = held[w];
                }
            }
            offset += out[10];
            ca = [out[0], out[1], out[2], out[3], out[4], out[5]];
        }
    }

    /// `horizon` for any target.
    #[inline(never)]
    fn horizon_rows(&mut self, rows: &[[f64; ROW]; 6], c: [f64; 6], y0: f64) {
        self.horizon(rows, c, y0, |ca, rows| {
            let mut out = rows[0].map(|r| ca[0] * r);
            for i in 1..6 {
                for (o, r) in out.iter_mut().zip(&rows[i]) {
                    *o += ca[i] * r;
                }
            }
            out
        })
    }

    /// `horizon` with the twelve-wide combination in six 128-bit registers, AVX's encoding (the
    /// rows read from memory as operands): the products and sums of `horizon_rows` in the same
    /// order, multiplies and adds separate (a fused multiply-add would round once and change the
    /// bits), so the same bits. 128-bit for the reason `model::mul6_avx` is. 2,890 instructions a
    /// step against 4,050 for `horizon_rows` (callgrind, the recorded traces' 873 steps).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline(never)]
    unsafe fn horizon_avx(&mut self, rows: &[[f64; ROW]; 6], c: [f64; 6], y0: f64) {
        use std::arch::x86_64::*;
        self.horizon(rows, c, y0, |ca, rows| {
            let mut acc = [_mm_setzero_pd(); 6];
            for (i, row) in rows.iter().enumerate() {
                let b = _mm_set1_pd(ca[i]);
                for (q, a) in acc.iter_mut().enumerate() {
                    // SAFETY: 2q + 1 ≤ 11, inside the row's 12 entries; unaligned load
                    let p = _mm_mul_pd(b, unsafe { _mm_loadu_pd(row.as_ptr().add(2 * q)) });
                    *a = if i == 0 { p } else { _mm_add_pd(*a, p) };
                }
            }
            let mut out = [0.0; ROW];
            for (q, a) in acc.iter().enumerate() {
                // SAFETY: 2q + 1 ≤ 11, inside out's 12 entries
                unsafe { _mm_storeu_pd(out.as_mut_ptr().add(2 * q), *a) };
            }
            out
        })
    }

    /// Entry (r, c) of the inequality rows: row p (+) and n_pairs + p (−) of pair p at step k
    /// are ±Φ_k + s_p·1 on the torques of k's move block − 1 on its slack.
    pub fn soft_row(&self, r: usize, c: usize) -> f64 {
        let (p, sign) = if r < self.n_pairs { (r, 1.0) } else { (r - self.n_pairs, -1.0) };
        let k = self.pair_step(p);
        let blk = NU * block_of(k, self.n_c);
        let structure = if c < blk || c >= blk + NU {
            0.0
        } else if c == blk + 4 {
            -1.0
        } else {
            self.pair_s[p]
        };
        sign * self.phi[(k, c)] + structure
    }

    /// The inequality rows as a dense matrix (2·n_pairs × 5·N_c; allocates: for checks and
    /// the bindings, not the step).
    pub fn soft_rows(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.n_soft(), self.n_vars(), |r, c| self.soft_row(r, c))
    }

    /// Predicted RI over the horizon for the decision vector z, written into `out` (N_p).
    pub fn predict_into(&self, z: &[f64], out: &mut [f64]) {
        let out = &mut out[..self.n_p];
        out.copy_from_slice(self.y_free.as_slice());
        phi_mul_acc(self.phi.as_slice(), self.n_p, z, out);
    }

    /// Objective ½ zᵀHz + gᵀz (without the constant of eq. 22).
    pub fn objective(&self, z: &[f64]) -> f64 {
        z.iter()
            .enumerate()
            .map(|(j, zj)| 0.5 * self.h_diag[j] * zj * zj + self.g[j] * zj)
            .sum()
    }
}

/// A condensed QP at a valid operating point: it fixes clarabel's sparsity pattern (the values
/// are replaced every step).
pub fn pattern_qp(veh: &VehicleParams, tune: &MpcTuning) -> Result<CondensedQp> {
    let mut qp = CondensedQp::new(tune);
    let model = continuous_model(veh, 20.0, 0.0, 0.0, 0.0)?.discretise(tune.ts)?;
    let x0 = initial_state(veh, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    qp.update(veh, tune, &model, &x0, &[0.0; 4], &[0.0; 5], &[0.0; 4]);
    Ok(qp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{continuous_model, initial_state};

    /// `phi_mul_acc` (four rows at a time) gives the bits of one pass down each column, for
    /// every row count 1–21 (each remainder of four, and the rows one to three alone), with
    /// and without a starting value in `out`, with zeros and signed zeros among the entries;
    /// and it fails when a row's sum is taken in another order (checked by summing one row
    /// backwards: that must differ somewhere, or this test could not tell).
    #[test]
    fn phi_mul_acc_is_the_column_pass_bit_for_bit() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            // entries across 1e-3..1e3 in magnitude, both signs, some exactly ±0
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
            match seed % 11 {
                0 => 0.0,
                1 => -0.0,
                _ => (u - 0.5) * 10f64.powi((seed % 7) as i32 - 3),
            }
        };
        let mut reversed_differs = false;
        for n_p in 1..=21 {
            for n in [1, 5, 15] {
                let phi: Vec<f64> = (0..n * n_p).map(|_| next()).collect();
                let x: Vec<f64> = (0..n).map(|_| next()).collect();
                for start in [false, true] {
                    let init: Vec<f64> = (0..n_p).map(|_| if start { next() } else { 0.0 }).collect();
                    let mut want = init.clone();
                    for (col, xj) in phi.chunks_exact(n_p).zip(&x) {
                        for (o, f) in want.iter_mut().zip(col) {
                            *o += f * xj;
                        }
                    }
                    let mut got = init.clone();
                    phi_mul_acc(&phi, n_p, &x, &mut got);
                    let bits = |v: &[f64]| v.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&got), bits(&want), "n_p {n_p}, n {n}, start {start}");
                    let back = (0..n).rev().fold(init[0], |s, j| s + phi[j * n_p] * x[j]);
                    reversed_differs |= back.to_bits() != want[0].to_bits();
                }
            }
        }
        assert!(reversed_differs, "no row's sum depends on its order: the test cannot tell orders apart");
    }

    /// The AVX horizon gives the portable one's bits (Φ and the free response), for the
    /// car's and the axles' rows and a one-move window; and the dispatched `update` equals them.
    #[test]
    fn horizon_kernels_agree_bit_for_bit() {
        let veh = VehicleParams::paper_equinox();
        for (n_c, ri) in [(3, RiConstraint::Car), (3, RiConstraint::Axle), (1, RiConstraint::Car)] {
            let tune = MpcTuning { n_c, ri_constraint: ri, ..MpcTuning::paper_simulation() };
            let m = continuous_model(&veh, 24.0, 0.7, -0.35, 0.08).unwrap().discretise(tune.ts).unwrap();
            let x0 = initial_state(&veh, 24.0, 0.7, -0.35, 0.08, -0.04, 0.3);
            let mut qp = CondensedQp::new(&tune);
            qp.update(&veh, &tune, &m, &x0, &[10.0; 4], &[0.0; 5], &[0.0; 4]);
            let bits = |q: &CondensedQp| (q.phi.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), q.y_free.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
            let dispatched = bits(&qp);
            let mut rows = [[0.0; ROW]; 6];
            let c = horizon_input(&m, &x0, &mut rows);
            // each kernel into a fresh QP (Φ's structural zeros from `new`, y_free zero)
            let mut fresh = CondensedQp::new(&tune);
            fresh.horizon_rows(&rows, c, m.y0);
            let portable = bits(&fresh);
            assert_eq!(portable, dispatched, "n_c {n_c}");
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                let mut fresh = CondensedQp::new(&tune);
                // SAFETY: AVX detected
                unsafe { fresh.horizon_avx(&rows, c, m.y0) };
                assert_eq!(bits(&fresh), portable, "n_c {n_c}");
            }
            // against nalgebra's products: y_free[k] = C·A^{k+1}·x₀ + Σ_{j≤k} C·A^j·e + y₀, move 0's
            // column of torque w at step k the Markov parameter C·A^k·B_w (relative 1e-12: the
            // sums differ in order only)
            let (mut ak, mut off) = (nalgebra::Matrix6::<f64>::identity(), m.y0);
            let close = |got: f64, want: f64| (got - want).abs() <= 1e-12 * want.abs().max(1.0);
            for k in 0..tune.n_p {
                off += (m.c * ak * m.e)[0];
                if n_c > 1 {
                    for w in 0..4 {
                        let markov = (m.c * ak * m.b.column(w))[0];
                        assert!(close(qp.phi[(k, w)], markov), "n_c {n_c}, Φ({k}, {w}) {} vs {markov}", qp.phi[(k, w)]);
                    }
                }
                ak = m.a * ak;
                let want = (m.c * ak * x0)[0] + off;
                assert!(close(qp.y_free[k], want), "n_c {n_c}, y_free[{k}] {} vs {want}", qp.y_free[k]);
            }
        }
    }

    /// Both rows of axle pair `p` at plan `z`, times χ_a·m·g (`chi_mg`), are ±(that axle's lateral
    /// load transfer χ_a·m·g·y_k) less RI_max times its load (`allowed`), to 1e-9 relative.
    fn assert_pair_is_axle_transfer(qp: &CondensedQp, z: &[f64], y_k: f64, p: usize, chi_mg: f64, allowed: f64) {
        for (row, sign) in [(p, 1.0), (qp.n_pairs + p, -1.0)] {
            let az: f64 = (0..z.len()).map(|j| qp.soft_row(row, j) * z[j]).sum();
            let lhs = (az - qp.b[row]) * chi_mg;
            let direct = chi_mg * sign * y_k - allowed;
            assert!((lhs - direct).abs() <= 1e-9 * direct.abs().max(1.0), "pair {p}, row {row}: {lhs} vs {direct}");
        }
    }

    /// Each axle row, times χ_a·m·g, is that axle's lateral load transfer less RI_max times its
    /// load, the load computed here directly from the static split and the torques' transfer.
    #[test]
    fn axle_rows_are_load_transfer_against_axle_load() {
        let veh = VehicleParams { chi_front: 0.62, ..VehicleParams::paper_equinox() };
        let tune = MpcTuning { ri_constraint: RiConstraint::Axle, ..MpcTuning::paper_simulation() };
        let m = continuous_model(&veh, 22.0, -0.4, 0.45, 0.1).unwrap().discretise(tune.ts).unwrap();
        let x0 = initial_state(&veh, 22.0, -0.4, 0.45, 0.05, 0.2, 0.1);
        let mut qp = CondensedQp::new(&tune);
        qp.update(&veh, &tune, &m, &x0, &[0.0; 4], &[0.0; 5], &[0.0; 4]);
        assert_eq!((qp.n_pairs, qp.b.len()), (2 * tune.n_p, 4 * tune.n_p));
        // a plan with net braking in move 0, net drive after, no slack
        let mut z = vec![0.0; qp.n_vars()];
        for i in 0..tune.n_c {
            for w in 0..4 {
                z[NU * i + w] = if i == 0 { -900.0 + 100.0 * w as f64 } else { 700.0 - 50.0 * w as f64 };
            }
        }
        let mut y = vec![0.0; tune.n_p];
        qp.predict_into(&z, &mut y);
        let (l, mg) = (veh.wheelbase(), veh.m * G);
        for p in 0..qp.n_pairs {
            let k = qp.pair_step(p);
            let blk = NU * block_of(k, tune.n_c);
            let sum_t: f64 = z[blk..blk + 4].iter().sum();
            let (chi, load) = if p < tune.n_p {
                (veh.chi_front, mg * veh.l_r / l - veh.h_cg * sum_t / (l * veh.r_e))
            } else {
                (1.0 - veh.chi_front, mg * veh.l_f / l + veh.h_cg * sum_t / (l * veh.r_e))
            };
            assert_pair_is_axle_transfer(&qp, &z, y[k], p, chi * mg, tune.ri_max * load);
        }
    }

    /// With the measured a_x each axle row, times χ_a·m·g, is that axle's lateral load transfer
    /// less RI_max times its load shifted by m·a_x·h/L, whatever the torques; at a_x = 0 the
    /// static split, and the torque-coupled rows (`Axle`) at zero torque equal it.
    #[test]
    fn measured_axle_rows_take_the_measured_transfer_not_the_torques() {
        let veh = VehicleParams { chi_front: 0.62, ..VehicleParams::paper_equinox() };
        let tune = MpcTuning { ri_constraint: RiConstraint::AxleMeasured, ..MpcTuning::paper_simulation() };
        let m = continuous_model(&veh, 22.0, -0.4, 0.45, 0.1).unwrap().discretise(tune.ts).unwrap();
        let x0 = initial_state(&veh, 22.0, -0.4, 0.45, 0.05, 0.2, 0.1);
        let (l, mg) = (veh.wheelbase(), veh.m * G);
        let mut z = vec![0.0; NU * tune.n_c];
        for (j, zj) in z.iter_mut().enumerate() {
            *zj = if j % NU < 4 { -800.0 + 150.0 * (j % 7) as f64 } else { 0.0 };
        }
        for a_x in [-6.0, 0.0, 2.5] {
            let mut qp = CondensedQp::new(&tune);
            qp.longitudinal_accel = a_x;
            qp.update(&veh, &tune, &m, &x0, &[0.0; 4], &[0.0; 5], &[0.0; 4]);
            assert_eq!(qp.n_pairs, 2 * tune.n_p);
            assert!(qp.pair_s.iter().all(|s| *s == 0.0), "the torques must not enter the rows");
            let mut y = vec![0.0; tune.n_p];
            qp.predict_into(&z, &mut y);
            for p in 0..qp.n_pairs {
                let k = qp.pair_step(p);
                let shift = veh.m * a_x * veh.h_cg / l;
                let (chi, load) = if p < tune.n_p {
                    (veh.chi_front, mg * veh.l_r / l - shift)
                } else {
                    (1.0 - veh.chi_front, mg * veh.l_f / l + shift)
                };
                assert_pair_is_axle_transfer(&qp, &z, y[k], p, chi * mg, tune.ri_max * load);
            }
            if a_x == 0.0 {
                let torques = MpcTuning { ri_constraint: RiConstraint::Axle, ..tune };
                let mut q2 = CondensedQp::new(&torques);
                q2.update(&veh, &torques, &m, &x0, &[0.0; 4], &[0.0; 5], &[0.0; 4]);
                assert_eq!(q2.b, qp.b);
            }
        }
    }
}
