//! The step's model (docs/theory.md §4): the state x₀ at the measured operating point, the
//! discrete model with the tuning's tyre, preview and RI output, the friction caps of the
//! torques, and the condensed QP of one operating point (`condensed_qp`, the Python API's).

use super::{check_torques, MpcInput, MAX_TORQUE};
use crate::condense::CondensedQp;
use crate::error::{finite_input, Result};
use crate::model::{initial_state, lateral_roll_coupling};
use crate::params::{MpcTuning, RiOutput, VehicleParams};
use crate::tyre::{AxleTyres, TyreModel};

/// The model state x₀ of a step: the measured operating point, the slip angles clamped only when
/// `friction_limit` > 0 (`lim` = `slip_limits(veh, friction_limit)`).
pub fn model_state(veh: &VehicleParams, tune: &MpcTuning, lim: (f64, f64), inp: &MpcInput) -> nalgebra::Vector6<f64> {
    let mut x0 = initial_state(veh, inp.u, inp.v, inp.yaw_rate, inp.roll, inp.roll_rate, inp.steer);
    if tune.friction_limit > 0.0 {
        x0[2] = x0[2].clamp(-lim.0, lim.0);
        x0[3] = x0[3].clamp(-lim.1, lim.1);
    }
    x0
}

/// The discrete model of a step at forward speed `u` and steer `steer`, with v, r and the
/// slip angles from x₀: the tuning's tyre at x₀'s slip angles with friction `mu` (and, for
/// `BrushAx`, the axle loads at longitudinal acceleration `a_x` [m/s²]), the steer moving at
/// `steer_rate` [rad/s] over the horizon. Written into `model` (on the step's path
/// the model is built where it stays: no copy of it on the way).
#[allow(clippy::too_many_arguments)]
pub fn step_model(
    veh: &VehicleParams,
    tune: &MpcTuning,
    mu: (f64, f64),
    u: f64,
    steer: f64,
    x0: &nalgebra::Vector6<f64>,
    steer_rate: f64,
    a_x: f64,
    model: &mut crate::model::DiscreteModel,
) -> Result<()> {
    let tyres = model_tyres(veh, tune, mu, x0[2], x0[3], a_x);
    let couple = tune.roll_coupling.then(|| lateral_roll_coupling(veh));
    let op = crate::model::OperatingPoint { u, v: x0[1], yaw_rate: x0[0], steer, steer_rate };
    crate::model::discrete_model_into(veh, &op, &tyres, couple, tune.ts, model)?;
    ri_output_row(veh, tune, model);
    Ok(())
}

/// The tuning's RI output (`MpcTuning::ri_output`) in place of eq. 16's row of `model`: eq. 16
/// blended with the suspension's share by the direct share λ, the suspension output λ = 0 (its
/// row to the bit: 0·x + y = y), eq. 16 as it is.
pub fn ri_output_row(veh: &VehicleParams, tune: &MpcTuning, model: &mut crate::model::DiscreteModel) {
    let lam = match tune.ri_output {
        RiOutput::Eq16 => return,
        RiOutput::Suspension => 0.0,
        RiOutput::LoadTransfer => veh.ri_direct_share,
    };
    let k = 2.0 / (veh.m_s * crate::params::G * veh.l_s);
    let springs = nalgebra::RowVector6::new(0.0, 0.0, 0.0, 0.0, k * veh.b_phi, k * veh.k_phi);
    model.c = model.c * lam + springs * (1.0 - lam);
    model.y0 *= lam;
}

/// Smallest friction cap [N·m]: a lifted wheel's box keeps this width, since a box of zero
/// width (lower = upper bound) stalls the interior points (clarabel reported insufficient
/// progress on such a state); 10 N·m on a wheel in the air moves nothing.
pub const MIN_FRICTION_CAP: f64 = 10.0;

/// The per-wheel torque caps of `MpcTuning::friction_share_front/_rear` at the model's current
/// RI (C·x₀ + y₀) and the longitudinal load transfer of the torques applied last step
/// (`applied_torque`, their sum [N·m]: a_x = ΣT/(m·R_e) moves h·ΣT/(L·R_e) between the axles —
/// hard braking unloads the rear, whose cap must shrink with it): the axle loads so shifted,
/// the left side unloaded by RI, the right loaded; an axle with share 0 is capped by the
/// motors only.
pub fn friction_caps(
    veh: &VehicleParams,
    tune: &MpcTuning,
    mu: (f64, f64),
    model: &crate::model::DiscreteModel,
    x0: &nalgebra::Vector6<f64>,
    applied_torque: f64,
) -> Option<[f64; 4]> {
    let (kf, kr) = (tune.friction_share_front, tune.friction_share_rear);
    if !(kf > 0.0 || kr > 0.0) {
        return None;
    }
    let ri = ((model.c * x0)[0] + model.y0).clamp(-1.0, 1.0);
    let (fzf0, fzr0) = crate::tyre::static_axle_loads(veh);
    let shift = if applied_torque.is_finite() { veh.h_cg * applied_torque / (veh.wheelbase() * veh.r_e) } else { 0.0 };
    let (fzf, fzr) = ((fzf0 - shift).clamp(0.0, fzf0 + fzr0), (fzr0 + shift).clamp(0.0, fzf0 + fzr0));
    let (left, right) = (1.0 - ri, 1.0 + ri);
    let cap = |k: f64, fz_axle: f64, mu: f64, share: f64| {
        if k > 0.0 {
            (k * mu * 0.5 * fz_axle * share * veh.r_e).max(MIN_FRICTION_CAP)
        } else {
            MAX_TORQUE
        }
    };
    Some([cap(kf, fzf, mu.0, left), cap(kf, fzf, mu.0, right), cap(kr, fzr, mu.1, left), cap(kr, fzr, mu.1, right)])
}

/// Largest steer rate the preview continues [rad/s]: 1000°/s at the handwheel with a 14:1 ratio.
pub const MAX_STEER_RATE: f64 = 1.25;

/// 1 − e^(−T/τ) of `preview_rate` (T = N_p·T_s, τ = `steer_preview`): a constant of the
/// tuning, kept by the controller so that the step calls no `exp`.
pub(super) fn preview_decay(tune: &MpcTuning) -> f64 {
    1.0 - (-(tune.n_p as f64 * tune.ts) / tune.steer_preview).exp()
}

/// The constant steer rate over the horizon [rad/s] that gives the same steer at its end as
/// `rate` fading with the time constant τ: rate·τ·(1 − e^(−T/τ))/T, with `decay` =
/// `preview_decay(tune)`.
pub(super) fn preview_rate(tune: &MpcTuning, decay: f64, rate: f64) -> f64 {
    let tau = tune.steer_preview;
    if !(tau > 0.0) || !rate.is_finite() {
        return 0.0;
    }
    // finite here, so max/min give clamp's result without its out-of-line call
    let rate = rate.max(-MAX_STEER_RATE).min(MAX_STEER_RATE);
    let horizon = tune.n_p as f64 * tune.ts;
    rate * tau * decay / horizon
}

/// The steer rate [rad/s] the model continues over the horizon for the driver's last steer rate
/// `rate` [rad/s] (the preview of `MpcTuning::steer_preview`: `rate` limited to ±MAX_STEER_RATE,
/// faded into the constant rate that ends the horizon at the same steer; 0 without preview).
pub fn preview_steer_rate(tune: &MpcTuning, rate: f64) -> f64 {
    preview_rate(tune, preview_decay(tune), rate)
}

/// The axle tyre lines of the tuning's tyre model at the model's initial slip angles, with
/// the axles' peak friction `mu` (front, rear); `BrushAx` at the axle loads of the longitudinal
/// acceleration `a_x` [m/s²] (the others ignore it).
pub fn model_tyres(veh: &VehicleParams, tune: &MpcTuning, mu: (f64, f64), af0: f64, ar0: f64, a_x: f64) -> AxleTyres {
    match tune.tyre_model {
        TyreModel::Linear => AxleTyres::linear(veh),
        TyreModel::Brush => AxleTyres::brush(veh, mu, crate::tyre::static_axle_loads(veh), af0, ar0),
        TyreModel::BrushAx => AxleTyres::brush(veh, mu, crate::tyre::axle_loads(veh, a_x), af0, ar0),
    }
}

/// The condensed QP at an operating point (docs/theory.md §10 `condensed_qp`); the model is evaluated at
/// u, v = `x0[1]`, r = `x0[0]` and the given steer.
#[allow(clippy::too_many_arguments)]
pub fn condensed_qp(
    veh: &VehicleParams,
    tune: &MpcTuning,
    u: f64,
    x0: &[f64; 6],
    steer: f64,
    driver: &[f64; 4],
    prev: &[f64; 5],
    brake: &[f64; 4],
) -> Result<CondensedQp> {
    veh.validate()?;
    tune.validate()?;
    for &x in x0 {
        finite_input("x0", x)?;
    }
    check_torques("driver_torque", driver)?;
    check_torques("brake_torque", brake)?;
    for &x in prev {
        finite_input("previous_move", x)?;
    }
    let x = nalgebra::Vector6::from_column_slice(x0);
    let mut model = crate::model::DiscreteModel::zeros();
    step_model(veh, tune, (tune.mu, tune.mu), u, steer, &x, 0.0, 0.0, &mut model)?;
    let mut qp = CondensedQp::new(tune);
    let applied: f64 = prev[..4].iter().sum();
    qp.friction_caps = friction_caps(veh, tune, (tune.mu, tune.mu), &model, &x, applied);
    qp.update(veh, tune, &model, &x, driver, prev, brake);
    Ok(qp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{continuous_model, couple_lateral_roll};

    /// The coupled model satisfies the two equations it comes from, uneliminated: the lateral
    /// m·(v̇ + u·r) = ΣF_y + m_s·h_R·φ̈ and the roll (I_xx + m_s·h_R²)·φ̈ + b_φ·φ̇ =
    /// m_s·h_R·(v̇ + u·r) + (m_s·g·h_R − k_φ)·φ, at an arbitrary state (1e-9 relative).
    #[test]
    fn lateral_roll_coupling_satisfies_both_equations() {
        let veh = VehicleParams::paper_equinox();
        let (u, v, r, d) = (21.0, -0.4, 0.35, 0.08);
        let mut cm = continuous_model(&veh, u, v, r, d).unwrap();
        couple_lateral_roll(&veh, &mut cm);
        let x = initial_state(&veh, u, v, r, 0.05, 0.3, d);
        let xd = cm.e.try_inverse().unwrap() * (cm.a * x);
        let h = veh.h_r();
        let fy = veh.c_alpha_f * d.cos() * x[2] + veh.c_alpha_r * x[3];
        let lat = veh.m * (xd[1] + u * x[0]) - fy - veh.m_s * h * xd[4];
        assert!(lat.abs() < 1e-9 * fy.abs().max(1.0), "lateral residual {lat}");
        let roll = (veh.i_xx + veh.m_s * h * h) * xd[4] + veh.b_phi * x[4]
            - veh.m_s * h * (xd[1] + u * x[0]) - (veh.m_s * crate::params::G * h - veh.k_phi) * x[5];
        assert!(roll.abs() < 1e-9 * (veh.k_phi * x[5]).abs().max(1.0), "roll residual {roll}");
    }

    /// Braking moves load from the rear axle to the front: the rear caps shrink and the front
    /// ones grow by h·ΣT/(L·R_e), against a direct evaluation of the axle loads.
    #[test]
    fn friction_caps_follow_the_longitudinal_load_transfer() {
        let veh = VehicleParams::paper_equinox();
        // the caps are an option (off in the preset): the shares they had as the default
        let tune = MpcTuning { friction_share_front: 1.0, friction_share_rear: 0.5, ..MpcTuning::paper_simulation() };
        let x0 = initial_state(&veh, 22.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut model = crate::model::DiscreteModel::zeros();
        step_model(&veh, &tune, (1.0, 1.0), 22.0, 0.0, &x0, 0.0, 0.0, &mut model).unwrap();
        let still = friction_caps(&veh, &tune, (1.0, 1.0), &model, &x0, 0.0).unwrap();
        let braking = friction_caps(&veh, &tune, (1.0, 1.0), &model, &x0, -6000.0).unwrap();
        let (fzf, fzr) = crate::tyre::static_axle_loads(&veh);
        let shift = veh.h_cg * 6000.0 / (veh.wheelbase() * veh.r_e);
        let want_front = tune.friction_share_front * 0.5 * (fzf + shift) * veh.r_e;
        let want_rear = tune.friction_share_rear * 0.5 * (fzr - shift) * veh.r_e;
        assert!((braking[0] - want_front).abs() < 1e-9 * want_front, "{braking:?}");
        assert!((braking[2] - want_rear).abs() < 1e-9 * want_rear, "{braking:?}");
        assert!(braking[2] < still[2] && braking[0] > still[0]);
    }

    /// The RI outputs against a direct evaluation at a state: eq. 16 as
    /// (2·h_R/l_s)·(ΣF_y/(m·g) + φ), the suspension's share 2·(k_φ·φ + b_φ·φ̇)/(m_s·g·l_s), and
    /// the load transfer λ·one + (1 − λ)·the other, for λ = 1 (eq. 16), 0.3 and 0 (1e-12).
    #[test]
    fn ri_outputs_are_eq16_the_springs_and_their_blend() {
        let (u, d) = (22.0, 0.04);
        let base = VehicleParams::paper_equinox();
        let x0 = initial_state(&base, u, -0.2, 0.3, 0.06, 0.25, d);
        let y = |veh: &VehicleParams, out: RiOutput| {
            let tune = MpcTuning { ri_output: out, tyre_model: TyreModel::Linear, steer_preview: 0.0, ..MpcTuning::paper_simulation() };
            let mut model = crate::model::DiscreteModel::zeros();
            step_model(veh, &tune, (1.0, 1.0), u, d, &x0, 0.0, 0.0, &mut model).unwrap();
            (model.c * x0)[0] + model.y0
        };
        let g = crate::params::G;
        let fy = base.c_alpha_f * d.cos() * x0[2] + base.c_alpha_r * x0[3];
        let eq16 = 2.0 * base.h_r() / base.l_s * (fy / (base.m * g) + x0[5]);
        let springs = 2.0 * (base.k_phi * x0[5] + base.b_phi * x0[4]) / (base.m_s * g * base.l_s);
        assert!((y(&base, RiOutput::Eq16) - eq16).abs() < 1e-12, "eq16");
        assert!((y(&base, RiOutput::Suspension) - springs).abs() < 1e-12, "suspension");
        for lam in [1.0, 0.3, 0.0] {
            let veh = VehicleParams { ri_direct_share: lam, ..base };
            let want = lam * eq16 + (1.0 - lam) * springs;
            assert!((y(&veh, RiOutput::LoadTransfer) - want).abs() < 1e-12, "load transfer at λ = {lam}");
        }
        assert!(VehicleParams { ri_direct_share: 1.2, ..base }.validate().is_err());
        assert!(VehicleParams { ri_direct_share: f64::NAN, ..base }.validate().is_err());
    }
}
