//! The condensed QP handed to clarabel, built once and updated in place each step.
//!
//! Torques enter the solver in kN·m: with r_T = 2e-8 beside r₂ε = 3 the raw problem spans ten
//! decades, which interior-point and first-order solvers alike handle badly (docs/theory.md §5).
//! The sparsity pattern is fixed by (N_p, N_c), so every update only rewrites values.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::condense::{block_of, CondensedQp};
use crate::error::{Result, RollError};
use crate::model::NU;
use crate::params::MpcTuning;
use super::{scales_with, to_si, QpFailure, QpSolver, QpStatus, TORQUE_SCALE};

/// The clarabel settings that matter here; `Default` is what the MPC uses. The timing study of
/// `cargo bench` varies them one at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClarabelConfig {
    /// Gap and feasibility tolerances (absolute and relative).
    pub tol: f64,
    pub equilibrate: bool,
    pub iterative_refinement: bool,
    /// Torque unit of the decision variables [N·m] (1: unscaled).
    pub torque_scale: f64,
}

impl Default for ClarabelConfig {
    /// Iterative refinement is off: on the scaled 15-variable problem it changes the first move by
    /// at most 0.002 N·m over the recorded fishhook and lane change and costs 35 % of the solve
    /// time.
    fn default() -> Self {
        Self { tol: 1e-8, equilibrate: true, iterative_refinement: false, torque_scale: TORQUE_SCALE }
    }
}

#[derive(Debug, Clone, Copy)]
enum Src {
    /// Entry (row, col) of the condensed inequality matrix.
    Ineq(usize, usize),
    /// A constant ±1 of the box rows.
    Box(f64),
}

pub struct ClarabelQp {
    solver: DefaultSolver<f64>,
    n: usize,
    n_ineq: usize,
    scale: Vec<f64>,
    src: Vec<Src>,
    a_nz: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    /// Solution in SI units after [`ClarabelQp::solve`].
    pub x: Vec<f64>,
    /// Multipliers in SI units after a solve: the soft RI rows (`CondensedQp::n_soft`), then the n upper-bound rows,
    /// then the n lower-bound rows, so that H·x + g + Aᵀλ + μ_ub − μ_lb = 0.
    pub duals: Vec<f64>,
}

/// Outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveInfo {
    pub status: SolverStatus,
    pub iterations: u32,
}

impl ClarabelQp {
    /// Builds the solver for the pattern of `qp` (values taken from it as the first data).
    pub fn new(tune: &MpcTuning, qp: &CondensedQp) -> Result<Self> {
        Self::with_config(tune, qp, ClarabelConfig::default())
    }

    /// As `new`, with other solver settings (for the timing study).
    pub fn with_config(tune: &MpcTuning, qp: &CondensedQp, cfg: ClarabelConfig) -> Result<Self> {
        let n = qp.n_vars();
        let (n_pairs, n_c) = (qp.n_pairs, qp.n_c);
        let n_ineq = qp.n_soft();
        let scale = scales_with(n, cfg.torque_scale);

        // Column-major pattern: RI rows the variable can touch, then its two box rows.
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        let mut src = Vec::new();
        colptr.push(0);
        for j in 0..n {
            let (blk, comp) = (j / NU, j % NU);
            for half in 0..2 {
                for p in 0..n_pairs {
                    let k = qp.pair_step(p);
                    let touches = if comp < 4 {
                        k >= blk
                    } else {
                        block_of(k, n_c) == blk
                    };
                    if touches {
                        rowval.push(half * n_pairs + p);
                        src.push(Src::Ineq(half * n_pairs + p, j));
                    }
                }
            }
            rowval.push(n_ineq + j);
            src.push(Src::Box(1.0));
            rowval.push(n_ineq + n + j);
            src.push(Src::Box(-1.0));
            // differential rows: +1 on the pair's first variable in z_a − z_b ≤ B, −1 in its mirror
            let nd = qp.n_diff();
            for (q, &[a, b]) in qp.diff.iter().enumerate() {
                if j == a || j == b {
                    let sign = if j == a { 1.0 } else { -1.0 };
                    rowval.push(n_ineq + 2 * n + q);
                    src.push(Src::Box(sign));
                    rowval.push(n_ineq + 2 * n + nd + q);
                    src.push(Src::Box(-sign));
                }
            }
            colptr.push(rowval.len());
        }
        let m = qp.n_rows();
        let mut this_nz = vec![0.0; src.len()];
        fill_nz(&src, &scale, qp, &mut this_nz);
        let a = CscMatrix::new(m, n, colptr, rowval, this_nz.clone());
        let p = CscMatrix::new(
            n,
            n,
            (0..=n).collect(),
            (0..n).collect(),
            (0..n).map(|j| qp.h_diag[j] * scale[j] * scale[j]).collect(),
        );
        let mut q = vec![0.0; n];
        let mut b = vec![0.0; m];
        fill_qb(n, n_ineq, &scale, qp, &mut q, &mut b);
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(tune.max_iter)
            .tol_gap_abs(cfg.tol)
            .tol_gap_rel(cfg.tol)
            .tol_feas(cfg.tol)
            .equilibrate_enable(cfg.equilibrate)
            .iterative_refinement_enable(cfg.iterative_refinement)
            .build()
            .map_err(|e| RollError::SolverSetup(format!("{e:?}")))?;
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| RollError::SolverSetup(format!("{e:?}")))?;
        Ok(Self {
            solver,
            n,
            n_ineq,
            scale,
            src,
            a_nz: this_nz,
            q,
            b,
            x: vec![0.0; n],
            duals: vec![0.0; m],
        })
    }

    /// Loads the current data of `qp` and solves. `x` holds the SI solution afterwards
    /// (whatever the status; callers decide whether to use it).
    pub fn solve(&mut self, qp: &CondensedQp) -> SolveInfo {
        fill_nz(&self.src, &self.scale, qp, &mut self.a_nz);
        fill_qb(self.n, self.n_ineq, &self.scale, qp, &mut self.q, &mut self.b);
        let updated = self
            .solver
            .update_A(&self.a_nz)
            .and_then(|_| self.solver.update_q(&self.q))
            .and_then(|_| self.solver.update_b(&self.b));
        if updated.is_err() {
            // Only reachable if the settings allowed presolve; reported as a numerical failure.
            return SolveInfo {
                status: SolverStatus::NumericalError,
                iterations: 0,
            };
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        to_si(&self.scale, self.n_ineq, &sol.x, &sol.z, &mut self.x, &mut self.duals);
        SolveInfo {
            status: sol.status,
            iterations: sol.iterations,
        }
    }
}

fn fill_nz(src: &[Src], scale: &[f64], qp: &CondensedQp, nz: &mut [f64]) {
    for (v, s) in nz.iter_mut().zip(src.iter()) {
        *v = match *s {
            Src::Ineq(r, c) => qp.soft_row(r, c) * scale[c],
            Src::Box(sign) => sign,
        };
    }
}

fn fill_qb(n: usize, n_ineq: usize, scale: &[f64], qp: &CondensedQp, q: &mut [f64], b: &mut [f64]) {
    for j in 0..n {
        q[j] = qp.g[j] * scale[j];
        b[n_ineq + j] = qp.ub[j] / scale[j];
        b[n_ineq + n + j] = -qp.lb[j] / scale[j];
    }
    b[..n_ineq].copy_from_slice(qp.b.as_slice());
    // the differential rows act on torques (scale[0] is a torque's unit)
    b[n_ineq + 2 * n..].fill(qp.diff_bound / scale[0]);
}

impl QpSolver for ClarabelQp {
    fn solve_qp(&mut self, qp: &CondensedQp) -> (QpStatus, u32) {
        let info = self.solve(qp);
        (qp_status(info.status), info.iterations)
    }
    fn x(&self) -> &[f64] {
        &self.x
    }
    fn duals(&self) -> Vec<f64> {
        self.duals.clone()
    }
}

/// clarabel's outcome as this crate's (`Solved` and `AlmostSolved` are not failures).
pub fn qp_status(s: SolverStatus) -> QpStatus {
    match s {
        SolverStatus::Solved => QpStatus::Solved,
        SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
        SolverStatus::Unsolved => QpStatus::Failed(QpFailure::Unsolved),
        SolverStatus::PrimalInfeasible => QpStatus::Failed(QpFailure::PrimalInfeasible),
        SolverStatus::DualInfeasible => QpStatus::Failed(QpFailure::DualInfeasible),
        SolverStatus::AlmostPrimalInfeasible => QpStatus::Failed(QpFailure::AlmostPrimalInfeasible),
        SolverStatus::AlmostDualInfeasible => QpStatus::Failed(QpFailure::AlmostDualInfeasible),
        SolverStatus::MaxIterations => QpStatus::Failed(QpFailure::MaxIterations),
        SolverStatus::MaxTime => QpStatus::Failed(QpFailure::MaxTime),
        SolverStatus::NumericalError => QpStatus::Failed(QpFailure::NumericalError),
        SolverStatus::InsufficientProgress => QpStatus::Failed(QpFailure::InsufficientProgress),
        SolverStatus::CallbackTerminated => QpStatus::Failed(QpFailure::CallbackTerminated),
    }
}
