//! The condensed QP's solvers behind one interface (docs/theory.md §5):
//!
//!   min ½ zᵀHz + gᵀz   s.t.   A z ≤ b (the soft RI rows),   lb ≤ z ≤ ub,   H diagonal,
//!   and, with an open differential, |z_l − z_r| ≤ B per move block (`CondensedQp::diff`),
//!
//! as `CondensedQp` holds it in SI units. Each solver works on the same scaled problem (torques
//! in kN·m, `scales`) and reports its solution and multipliers in SI through `to_si`, the
//! multipliers in one order: soft rows, then the n upper bounds, then the n lower bounds, then
//! the differential rows (z_l − z_r ≤ B for every pair, then z_r − z_l ≤ B).
//!
//! - `active_set`: a dual active-set method (Goldfarb–Idnani), hot-started from the previous
//!   step's working set: the default's first choice.
//! - `dense`: a dense primal-dual interior point (Mehrotra).
//! - `clarabel`: the clarabel interior-point solver, the reference and last fallback.

pub mod active_set;
pub mod clarabel;
pub mod dense;


use crate::condense::CondensedQp;
use crate::model::NU;

/// Torque unit inside the solvers [N·m]. With r_T = 2e-8 beside r₂ε = 3 the raw problem spans
/// ten decades; in kN·m every variable is of order one.
pub const TORQUE_SCALE: f64 = 1000.0;

/// Unit of each decision variable in the solvers: kN·m for torques, 1 for the slack.
pub fn scales(n: usize) -> Vec<f64> {
    scales_with(n, TORQUE_SCALE)
}

/// As `scales` with another torque unit [N·m] (clarabel's settings study: 1, unscaled).
pub fn scales_with(n: usize, torque_unit: f64) -> Vec<f64> {
    (0..n).map(|j| if j % NU < 4 { torque_unit } else { 1.0 }).collect()
}

/// Solution and multipliers of the scaled problem (ẑ = z/d, rows: soft, upper, lower, then the
/// differential rows, all of `duals`' length) in SI. The box and differential rows are in
/// solver units (torques), so their multipliers scale by 1/d.
pub(crate) fn to_si(d: &[f64], n_soft: usize, z: &[f64], lam: &[f64], x: &mut [f64], duals: &mut [f64]) {
    let n = d.len();
    for j in 0..n {
        x[j] = z[j] * d[j];
        duals[n_soft + j] = lam[n_soft + j] / d[j];
        duals[n_soft + n + j] = lam[n_soft + n + j] / d[j];
    }
    duals[..n_soft].copy_from_slice(&lam[..n_soft]);
    // differential rows act on torques only (d[0] is a torque's unit)
    for (du, l) in duals[n_soft + 2 * n..].iter_mut().zip(&lam[n_soft + 2 * n..]) {
        *du = l / d[0];
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// Solved to the solver's tolerances.
    Solved,
    /// clarabel's reduced-accuracy solution.
    AlmostSolved,
    /// Anything else.
    Failed(QpFailure),
}

/// Why a solve gave no usable answer. The names are clarabel's outcomes (the dense and the
/// active-set solvers report theirs in the same terms); `as_str` is the status string of the
/// Python and C APIs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpFailure {
    Unsolved,
    PrimalInfeasible,
    DualInfeasible,
    AlmostPrimalInfeasible,
    AlmostDualInfeasible,
    MaxIterations,
    MaxTime,
    NumericalError,
    InsufficientProgress,
    CallbackTerminated,
}

impl QpFailure {
    pub fn as_str(&self) -> &'static str {
        match self {
            QpFailure::Unsolved => "unsolved",
            QpFailure::PrimalInfeasible => "primal_infeasible",
            QpFailure::DualInfeasible => "dual_infeasible",
            QpFailure::AlmostPrimalInfeasible => "almost_primal_infeasible",
            QpFailure::AlmostDualInfeasible => "almost_dual_infeasible",
            QpFailure::MaxIterations => "max_iterations",
            QpFailure::MaxTime => "max_time",
            QpFailure::NumericalError => "numerical_error",
            QpFailure::InsufficientProgress => "insufficient_progress",
            QpFailure::CallbackTerminated => "callback_terminated",
        }
    }
}

/// A solver of the condensed QP. Implementations allocate at construction only.
pub trait QpSolver {
    /// Solves `qp`; returns the outcome and the iterations taken.
    fn solve_qp(&mut self, qp: &CondensedQp) -> (QpStatus, u32);
    /// The solution of the last solve, SI.
    fn x(&self) -> &[f64];
    /// Its multipliers, SI: soft rows, upper bounds, lower bounds (a new vector: for checks
    /// and the bindings, not the step's path).
    fn duals(&self) -> Vec<f64>;
}

/// One solver of each kind, allocated once for a tuning: the MPC's first choice and fallbacks
/// (`RolloverMpc`), and the timed re-solves of `QpRunner`.
pub struct Solvers {
    pub active: active_set::ActiveSetQp,
    pub dense: dense::DenseQp,
    pub clarabel: clarabel::ClarabelQp,
}

impl Solvers {
    /// `qp` fixes the shapes (and clarabel's sparsity pattern: see `condense::pattern_qp`).
    pub fn new(tune: &crate::params::MpcTuning, qp: &CondensedQp) -> crate::error::Result<Self> {
        Ok(Self {
            active: active_set::ActiveSetQp::new(qp, tune.max_iter),
            dense: dense::DenseQp::new(qp, tune.max_iter),
            clarabel: clarabel::ClarabelQp::new(tune, qp)?,
        })
    }

    /// The multipliers of `kind`'s last solve (SI).
    pub fn duals_of(&self, kind: crate::params::SolverKind) -> Vec<f64> {
        use crate::params::SolverKind;
        match kind {
            SolverKind::ActiveSet => self.active.duals(),
            SolverKind::Dense => self.dense.duals(),
            SolverKind::Clarabel => self.clarabel.duals(),
        }
    }

    pub fn get(&mut self, kind: crate::params::SolverKind) -> &mut dyn QpSolver {
        use crate::params::SolverKind;
        match kind {
            SolverKind::ActiveSet => &mut self.active,
            SolverKind::Dense => &mut self.dense,
            SolverKind::Clarabel => &mut self.clarabel,
        }
    }
}

/// Re-solves a QP the MPC built with any solver, timed: for comparisons of the solvers on the
/// same problems (benches/compare.py through the bindings). The active set keeps its working
/// set from call to call (hot), as in the MPC.
pub struct QpRunner {
    solvers: Solvers,
}

impl QpRunner {
    pub fn new(veh: &crate::params::VehicleParams, tune: &crate::params::MpcTuning) -> crate::error::Result<Self> {
        let qp = crate::condense::pattern_qp(veh, tune)?;
        Ok(Self { solvers: Solvers::new(tune, &qp)? })
    }

    /// Solves `qp` (which must come from an MPC of the same tuning) with `kind`: (status,
    /// iterations, wall time [s], SI solution).
    pub fn solve(&mut self, qp: &CondensedQp, kind: crate::params::SolverKind) -> (QpStatus, u32, f64, &[f64]) {
        let solver = self.solvers.get(kind);
        let t0 = std::time::Instant::now();
        let (st, it) = solver.solve_qp(qp);
        let dt = t0.elapsed().as_secs_f64();
        (st, it, dt, solver.x())
    }

    /// The active set's next solve starts cold.
    pub fn forget(&mut self) {
        self.solvers.active.forget();
    }
}
