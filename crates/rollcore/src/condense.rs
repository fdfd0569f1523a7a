//! The condensed QP of paper §3.2–3.4 and Appendix C (SPEC §5), in SI units.
//!
//! Decision variables z = [u_0, …, u_{N_c−1}], u_i = [T_fl, T_fr, T_rl, T_rr, ε]; moves after the
//! control window repeat u_{N_c−1} (eq. 19). The problem is
//!
//! ```text
//! min ½ zᵀ H z + gᵀ z   s.t.   A z ≤ b,   lb ≤ z ≤ ub
//! ```
//!
//! with H diagonal, 2·N_p rows `±y_k − ε_k ≤ RI_max` (eq. 20, 23b) and the box of eq. 21.

use nalgebra::{DMatrix, DVector, RowVector6, Vector6};

use crate::model::{DiscreteModel, NU};
use crate::params::MpcTuning;
use crate::params::VehicleParams;

/// Which condensed move a prediction step k (0-based, y_{k+1}) uses.
#[inline]
pub fn block_of(k: usize, n_c: usize) -> usize {
    k.min(n_c - 1)
}

/// Condensed QP data, allocated once for a tuning and refilled in place.
#[derive(Debug, Clone)]
pub struct CondensedQp {
    pub n_p: usize,
    pub n_c: usize,
    /// Diagonal of H (5·N_c).
    pub h_diag: DVector<f64>,
    pub g: DVector<f64>,
    /// Inequality rows (2·N_p × 5·N_c): first +y rows, then −y rows.
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub lb: DVector<f64>,
    pub ub: DVector<f64>,
    /// Free response S_x·x₀ of the RI over the horizon (N_p).
    pub y_free: DVector<f64>,
    /// Forced response: y = y_free + phi·z (N_p × 5·N_c).
    pub phi: DMatrix<f64>,
    /// Markov parameters C·A_d^l·B_d, l = 0..N_p−1 (torque columns).
    markov: Vec<[f64; 4]>,
    /// Per-wheel motor limits (min, max) [N·m] replacing the vehicle's t_min/t_max, e.g. a dead
    /// motor (0, 0). None: the vehicle's limits on every wheel.
    pub motor_limits: Option<([f64; 4], [f64; 4])>,
    /// Per-wheel torque the tyres can carry on top of a lateral force [N·m] (see
    /// `MpcTuning::friction_share_front`): each wheel's torque stays within
    /// [min(T_drv, −cap), max(T_drv, cap)] as well as the motor limits. None: motor limits only.
    pub friction_caps: Option<[f64; 4]>,
}

impl CondensedQp {
    pub fn new(tuning: &MpcTuning) -> Self {
        let (n_p, n_c) = (tuning.n_p, tuning.n_c);
        let n = NU * n_c;
        Self {
            n_p,
            n_c,
            h_diag: DVector::zeros(n),
            g: DVector::zeros(n),
            a: DMatrix::zeros(2 * n_p, n),
            b: DVector::zeros(2 * n_p),
            lb: DVector::zeros(n),
            ub: DVector::zeros(n),
            y_free: DVector::zeros(n_p),
            phi: DMatrix::zeros(n_p, n),
            markov: vec![[0.0; 4]; n_p],
            motor_limits: None,
            friction_caps: None,
        }
    }

    pub fn n_vars(&self) -> usize {
        NU * self.n_c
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
        let mut ca: RowVector6<f64> = model.c;
        let mut offset = model.y0;
        for k in 0..n_p {
            let h = ca * model.b;
            self.markov[k] = [h[0], h[1], h[2], h[3]];
            offset += (ca * model.e)[0];
            ca *= model.a;
            self.y_free[k] = (ca * x0)[0] + offset;
        }
        self.phi.fill(0.0);
        for k in 0..n_p {
            for i in 0..=block_of(k, n_c) {
                let mut coef = [0.0; 4];
                if i + 1 < n_c {
                    coef = self.markov[k - i];
                } else {
                    // Held last move: sum of the Markov parameters from step N_c−1 to k.
                    for l in 0..=(k - i) {
                        for (cw, m) in coef.iter_mut().zip(self.markov[l].iter()) {
                            *cw += m;
                        }
                    }
                }
                for (wheel, cw) in coef.iter().enumerate() {
                    self.phi[(k, NU * i + wheel)] = *cw;
                }
            }
        }

        // ±y_k − ε_k ≤ RI_max (C.13–C.15).
        self.a.fill(0.0);
        for k in 0..n_p {
            let eps_col = NU * block_of(k, n_c) + 4;
            for j in 0..self.n_vars() {
                let p = self.phi[(k, j)];
                self.a[(k, j)] = p;
                self.a[(n_p + k, j)] = -p;
            }
            self.a[(k, eps_col)] = -1.0;
            self.a[(n_p + k, eps_col)] = -1.0;
            self.b[k] = tune.ri_max - self.y_free[k];
            self.b[n_p + k] = tune.ri_max + self.y_free[k];
        }
    }

    /// Predicted RI over the horizon for the decision vector z, written into `out` (N_p).
    pub fn predict_into(&self, z: &[f64], out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate().take(self.n_p) {
            let mut y = self.y_free[k];
            for (j, zj) in z.iter().enumerate() {
                y += self.phi[(k, j)] * zj;
            }
            *o = y;
        }
    }

    /// Objective ½ zᵀHz + gᵀz (without the constant of eq. 22).
    pub fn objective(&self, z: &[f64]) -> f64 {
        z.iter()
            .enumerate()
            .map(|(j, zj)| 0.5 * self.h_diag[j] * zj * zj + self.g[j] * zj)
            .sum()
    }
}
