//! Every QP of the recorded traces (benches/data, as the controller builds them with no previous
//! move) and of the bench's random states (every 5th of 10 000), solved by the active set and by clarabel at
//! tight tolerances (1e-12, iterative refinement): the active set solves all, and its first
//! moves are within 0.5 N·m of clarabel's (the MPC's own tolerance at its defaults is about
//! 0.7 N·m of torque cost at clarabel's gap tolerance). The bench's points, not the solver
//! tests' own: `cargo bench`'s figures are for QPs the solver gets right.

use rollcore::model::{slip_limits, DiscreteModel};
use rollcore::mpc::{friction_caps, model_state, pattern_qp, step_model};
use rollcore::qp::active_set::ActiveSetQp;
use rollcore::qp::clarabel::{ClarabelConfig, ClarabelQp};
use rollcore::qp::QpStatus;
use rollcore::{MpcInput, MpcTuning, VehicleParams};

#[allow(dead_code, unused_macros)]
#[macro_use]
mod bench_common {
    use std::hint::black_box;
    include!("../../../benches/common.rs");
    pub fn states() -> Vec<[f64; 10]> {
        random_states()
    }
}

/// A recorded trace: its C.G. height, l_s and tuning from the header, as the bench reads it.
fn trace(file: &str) -> (VehicleParams, MpcTuning, Vec<MpcInput>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../benches/data").join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let field = |key: &str| -> String {
        header.split_whitespace().find_map(|kv| kv.strip_prefix(&format!("{key}=")).map(str::to_string)).unwrap()
    };
    let tune = match field("tuning").as_str() {
        "paper_simulation" => MpcTuning::paper_simulation(),
        "paper_double_lane_change" => MpcTuning::paper_double_lane_change(),
        other => panic!("unknown tuning {other}"),
    };
    let veh = VehicleParams {
        h_cg: field("h_cg").parse().unwrap(),
        l_s: field("l_s").parse().unwrap(),
        ..VehicleParams::paper_equinox()
    };
    lines.next();
    let pts = lines.map(|l| mpc_input!(rollcore, l.split(',').map(|x| x.parse().unwrap()).collect::<Vec<f64>>())).collect();
    (veh, tune, pts)
}

/// (active-set failures, clarabel failures, largest |Δ first move| [N·m]).
fn agree(veh: &VehicleParams, tune: &MpcTuning, pts: &[MpcInput]) -> (usize, usize, f64) {
    let lim = slip_limits(veh, tune.friction_limit);
    let mut qp = pattern_qp(veh, tune).unwrap();
    let mut active = ActiveSetQp::new(&qp, tune.max_iter);
    let tight = ClarabelConfig { tol: 1e-12, iterative_refinement: true, ..ClarabelConfig::default() };
    let mut cl = ClarabelQp::with_config(tune, &qp, tight).unwrap();
    let (mut failed, mut cl_failed, mut d_move) = (0, 0, 0.0f64);
    let mut m = DiscreteModel::zeros();
    for p in pts {
        let x0 = model_state(veh, tune, lim, p);
        step_model(veh, tune, (tune.mu, tune.mu), p.u, p.steer, &x0, 0.0, 0.0, &mut m).unwrap();
        qp.friction_caps = friction_caps(veh, tune, (tune.mu, tune.mu), &m, &x0, 0.0);
        qp.update(veh, tune, &m, &x0, &p.driver_torque, &[0.0; 5], &p.brake_torque);
        let info = cl.solve(&qp);
        if active.solve(&qp).0 != QpStatus::Solved {
            failed += 1;
            continue;
        }
        if !matches!(info.status, clarabel::solver::SolverStatus::Solved | clarabel::solver::SolverStatus::AlmostSolved) {
            cl_failed += 1;
            continue;
        }
        for w in 0..4 {
            d_move = d_move.max((cl.x[w] - active.x[w]).abs());
        }
    }
    (failed, cl_failed, d_move)
}

#[test]
fn the_active_set_agrees_with_clarabel_on_the_recorded_traces() {
    for file in ["fishhook_50mph.csv", "dlc_55kmh.csv"] {
        let (veh, tune, pts) = trace(file);
        let (failed, cl_failed, d_move) = agree(&veh, &tune, &pts);
        assert_eq!((failed, cl_failed), (0, 0), "{file}");
        assert!(d_move < 0.5, "{file}: first moves {d_move} N·m apart");
    }
}

#[test]
fn the_active_set_agrees_with_clarabel_on_the_random_states() {
    // every 5th state: 2 000 tight clarabel solves keep this under 30 s in a debug build
    // (`cargo bench`'s binary solves them all; the solver tests cover other random points)
    let pts: Vec<MpcInput> = bench_common::states().iter().step_by(5).map(|p| mpc_input!(rollcore, p)).collect();
    let (failed, cl_failed, d_move) = agree(&VehicleParams::paper_equinox(), &MpcTuning::paper_simulation(), &pts);
    assert_eq!(failed, 0);
    assert_eq!(cl_failed, 0);
    assert!(d_move < 0.5, "first moves {d_move} N·m apart");
}
