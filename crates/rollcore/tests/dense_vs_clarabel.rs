//! The dense interior-point solver and the active-set solver (cold, and hot-started from a
//! neighbouring state's working set) against clarabel on random operating points and the edge
//! cases of the issues: objective within 1e-6 relative (plus 1e-8 absolute), first move within
//! 0.5 N·m, constraint violation below 1e-7 (1e-9 for the active set, whose iterates sit on the
//! constraints).

use rollcore::model::initial_state;
use rollcore::qp::clarabel::ClarabelQp;
use rollcore::qp::active_set::ActiveSetQp;
use rollcore::qp::dense::{DenseQp, DenseStatus};
use rollcore::qp::QpStatus;
use rollcore::{continuous_model, Actuators, CondensedQp, MpcTuning, RiConstraint, VehicleParams};

mod common;
use common::Rng;

use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

/// The active set's bound-fixing shortcut over the checks so far: solves where it was kept,
/// solves where it was refused (W would have had to give way).
static BULK_KEPT: AtomicU32 = AtomicU32::new(0);
static BULK_REFUSED: AtomicU32 = AtomicU32::new(0);
/// Cold solves that started from the active set's guessed working set.
static GUESSED: AtomicU32 = AtomicU32::new(0);

fn violation(qp: &CondensedQp, z: &[f64]) -> f64 {
    let mut v: f64 = 0.0;
    for r in 0..qp.b.len() {
        let az: f64 = (0..z.len()).map(|j| qp.soft_row(r, j) * z[j]).sum();
        v = v.max(az - qp.b[r]);
    }
    for j in 0..z.len() {
        v = v.max(qp.lb[j] - z[j]).max(z[j] - qp.ub[j]);
    }
    for &[a, b] in &qp.diff {
        v = v.max((z[a] - z[b]).abs() - qp.diff_bound);
    }
    v
}

#[allow(clippy::too_many_arguments)]
fn check(veh: &VehicleParams, tune: &MpcTuning, st: [f64; 6], drv: [f64; 4], prev: [f64; 5], brake: [f64; 4]) -> bool {
    check_at(veh, tune, st, drv, prev, brake, 0.0)
}

/// `check` with the measured longitudinal acceleration a_x [m/s²] of the `AxleMeasured` rows.
#[allow(clippy::too_many_arguments)]
fn check_at(veh: &VehicleParams, tune: &MpcTuning, st: [f64; 6], drv: [f64; 4], prev: [f64; 5], brake: [f64; 4], a_x: f64) -> bool {
    let [u, v, r, roll, rr, d] = st;
    let m = continuous_model(veh, u, v, r, d).unwrap().discretise(tune.ts).unwrap();
    let x0 = initial_state(veh, u, v, r, roll, rr, d);
    let mut qp = CondensedQp::new(tune);
    qp.longitudinal_accel = a_x;
    qp.update(veh, tune, &m, &x0, &drv, &prev, &brake);
    let mut cl = ClarabelQp::new(tune, &qp).unwrap();
    let mut de = DenseQp::new(&qp, 100);
    let ci = cl.solve(&qp);
    // the reference may stop at its reduced accuracy on a rare random state (seen on one):
    // its answer is still within the tolerances below
    assert!(matches!(ci.status, clarabel::solver::SolverStatus::Solved | clarabel::solver::SolverStatus::AlmostSolved), "clarabel: {:?}", ci.status);
    let (ds, _) = de.solve(&qp);
    assert_eq!(ds, DenseStatus::Solved, "dense failed at {st:?}");
    let (oc, od) = (qp.objective(&cl.x), qp.objective(&de.x));
    // absolute part: r_T·(0.7 N·m)² ≈ 1e-8, the objective of a torque within the first-move tolerance
    assert!((oc - od).abs() <= 1e-6 * oc.abs() + 1e-8, "objective {od} vs clarabel {oc} at {st:?}");
    for w in 0..4 {
        assert!((cl.x[w] - de.x[w]).abs() <= 0.5, "first move {:?} vs {:?}", &de.x[..4], &cl.x[..4]);
    }
    assert!(violation(&qp, &de.x) < 1e-7, "violation {}", violation(&qp, &de.x));
    // the active set, cold, then hot from the working set of a neighbouring state (20 ms on)
    let mut asq = ActiveSetQp::new(&qp, 500);
    let check_as = |asq: &mut ActiveSetQp, qp: &CondensedQp, what: &str| {
        let (st_as, _) = asq.solve(qp);
        assert_eq!(st_as, QpStatus::Solved, "active set ({what}) failed at {st:?}");
        let oa = qp.objective(&asq.x);
        assert!((oc - oa).abs() <= 1e-6 * oc.abs() + 1e-8, "active set ({what}) objective {oa} vs clarabel {oc} at {st:?}");
        for w in 0..4 {
            assert!((cl.x[w] - asq.x[w]).abs() <= 0.5, "active set ({what}) first move {:?} vs {:?}", &asq.x[..4], &cl.x[..4]);
        }
        assert!(violation(qp, &asq.x) < 1e-9, "active set ({what}) violation {}", violation(qp, &asq.x));
        BULK_KEPT.fetch_add(u32::from(asq.bulk_kept > 0), Relaxed);
        BULK_REFUSED.fetch_add(u32::from(asq.bulk_refused > 0), Relaxed);
        GUESSED.fetch_add(u32::from(asq.guessed), Relaxed);
    };
    check_as(&mut asq, &qp, "cold");
    let mut near = CondensedQp::new(tune);
    let mn = continuous_model(veh, u + 0.2, v * 0.9, r * 0.95, d * 0.9).unwrap().discretise(tune.ts).unwrap();
    near.update(veh, tune, &mn, &initial_state(veh, u + 0.2, v * 0.9, r * 0.95, roll * 0.97, rr * 0.9, d * 0.9), &drv, &prev, &brake);
    asq.forget();
    let _ = asq.solve(&near);
    check_as(&mut asq, &qp, "hot");
    // did a soft row bind?
    (0..qp.b.len()).any(|i| {
        let az: f64 = (0..de.x.len()).map(|j| qp.soft_row(i, j) * de.x[j]).sum();
        qp.b[i] - az < 1e-6
    })
}

/// A random operating point [u, v, r, φ, φ̇, δ] and driver torques, the same ranges for every test.
fn random_state(rng: &mut Rng) -> ([f64; 6], [f64; 4]) {
    let st = [rng.range(4.0, 40.0), rng.range(-2.0, 2.0), rng.range(-0.8, 0.8), rng.range(-0.15, 0.15), rng.range(-0.8, 0.8), rng.range(-0.15, 0.15)];
    let drv = [rng.range(-900.0, 900.0), rng.range(-900.0, 900.0), rng.range(-900.0, 900.0), rng.range(-900.0, 900.0)];
    (st, drv)
}

#[test]
fn random_states_match_clarabel() {
    let veh = VehicleParams::paper_equinox();
    let mut rng = Rng(0x9E3779B97F4A7C15);
    let mut active = 0;
    let axle = MpcTuning { ri_constraint: RiConstraint::Axle, ..MpcTuning::paper_simulation() };
    for tune in [MpcTuning::paper_simulation(), MpcTuning::paper_double_lane_change(), MpcTuning { n_p: 20, n_c: 5, ..MpcTuning::paper_simulation() }, axle] {
        for _ in 0..700 {
            let (st, drv) = random_state(&mut rng);
            let prev = [rng.range(-1800.0, 1800.0), rng.range(-1800.0, 1800.0), rng.range(-1800.0, 1800.0), rng.range(-1800.0, 1800.0), rng.range(0.0, 0.5)];
            let brake = if rng.next() < 0.3 { [-rng.range(0.0, 1500.0), 0.0, -rng.range(0.0, 1500.0), 0.0] } else { [0.0; 4] };
            if check(&veh, &tune, st, drv, prev, brake) {
                active += 1;
            }
        }
    }
    assert!(active > 400, "only {active} cases had an active RI constraint");
    // both outcomes of the shortcut were among the solves checked (other tests add to the
    // counts, never take away)
    let (kept, refused) = (BULK_KEPT.load(Relaxed), BULK_REFUSED.load(Relaxed));
    assert!(kept > 100 && refused > 0, "bound fixing kept in {kept} solves, refused in {refused}");
    // the guessed cold start was among them (its answers checked like every other)
    let guessed = GUESSED.load(Relaxed);
    assert!(guessed > 100, "a guessed start in only {guessed} solves");
}

/// The axle-wise rows (two ± pairs per step with a torque term) on states where the torques'
/// longitudinal load transfer decides which axle binds: hard braking and hard drive.
#[test]
fn axle_rows_match_clarabel() {
    let veh = VehicleParams { chi_front: 0.6, ..VehicleParams::paper_equinox() };
    let tune = MpcTuning { ri_constraint: RiConstraint::Axle, ..MpcTuning::paper_simulation() };
    let mut rng = Rng(0x2545F4914F6CDD1D);
    let mut active = 0;
    for _ in 0..300 {
        let (st, _) = random_state(&mut rng);
        let t = rng.range(-1800.0, 1800.0);
        if check(&veh, &tune, st, [t; 4], [t, t, t, t, 0.0], [0.0; 4]) {
            active += 1;
        }
    }
    assert!(active > 100, "only {active} cases had an active RI constraint");
}

/// The axle rows with the measured a_x (no torque term, per-axle bounds that move with a_x):
/// braking hard and accelerating, the three solvers against clarabel.
#[test]
fn measured_axle_rows_match_clarabel() {
    let veh = VehicleParams { chi_front: 0.6, ..VehicleParams::paper_equinox() };
    let tune = MpcTuning { ri_constraint: RiConstraint::AxleMeasured, ..MpcTuning::paper_simulation() };
    let mut rng = Rng(0x3C6EF372FE94F82B);
    let mut active = 0;
    for _ in 0..300 {
        let (st, drv) = random_state(&mut rng);
        let a_x = rng.range(-8.0, 3.0);
        if check_at(&veh, &tune, st, drv, [0.0; 5], [0.0; 4], a_x) {
            active += 1;
        }
    }
    assert!(active > 100, "only {active} cases had an active RI constraint");
}

/// One motor per axle through an open differential: the rows |T_l − T_r| ≤ brake_max of every
/// move block beside the box. All three solvers agree with each other and with clarabel, no
/// solution breaks the rows (`violation` includes them), and on enough states a row binds — the
/// yaw moment a roll intervention wants is often more than one brake's worth of difference
/// (the rear axle's rows with `rear_roll_braking`: without it the rear wheels keep at least the
/// driver's torque, and their rows seldom bind).
#[test]
fn axle_motor_layouts_match_clarabel() {
    let veh = VehicleParams::paper_equinox();
    let mut rng = Rng(0x5851F42D4C957F2D);
    for actuators in [Actuators::FrontMotor, Actuators::RearMotor] {
        let tune = MpcTuning { actuators, rear_roll_braking: true, ..MpcTuning::paper_simulation() };
        let (mut binding, mut active) = (0, 0);
        for _ in 0..400 {
            let (st, drv) = random_state(&mut rng);
            let [u, v, r, roll, rr, d] = st;
            if check(&veh, &tune, st, drv, [0.0; 5], [0.0; 4]) {
                active += 1;
            }
            // the rows bind at clarabel's solution of the same QP
            let m = continuous_model(&veh, u, v, r, d).unwrap().discretise(tune.ts).unwrap();
            let mut qp = CondensedQp::new(&tune);
            qp.update(&veh, &tune, &m, &initial_state(&veh, u, v, r, roll, rr, d), &drv, &[0.0; 5], &[0.0; 4]);
            assert_eq!(qp.n_diff(), tune.n_c);
            let mut cl = ClarabelQp::new(&tune, &qp).unwrap();
            cl.solve(&qp);
            if qp.diff.iter().any(|&[a, b]| (cl.x[a] - cl.x[b]).abs() > qp.diff_bound - 1.0) {
                binding += 1;
            }
        }
        assert!(active > 150, "{actuators:?}: only {active} cases had an active RI constraint");
        assert!(binding > 20, "{actuators:?}: a differential row bound on only {binding} states");
    }
}

/// Long horizons: beyond its budget of stored outer products the solver forms H + GᵀWG row by
/// row (60 × 1275 entries here) — the same answers.
#[test]
fn long_horizons_match_clarabel() {
    let veh = VehicleParams::paper_equinox();
    let mut rng = Rng(0xD1B54A32D192ED03);
    for tune in [MpcTuning { n_p: 60, n_c: 10, ..MpcTuning::paper_simulation() }, MpcTuning { n_p: 40, n_c: 1, ..MpcTuning::paper_simulation() }] {
        for _ in 0..60 {
            let (st, drv) = random_state(&mut rng);
            check(&veh, &tune, st, drv, [0.0; 5], [0.0; 4]);
        }
    }
}

#[test]
fn edge_cases_match_clarabel() {
    let veh = VehicleParams::paper_equinox();
    let tune = MpcTuning::paper_simulation();
    // all constraints inactive: straight, slow
    assert!(!check(&veh, &tune, [15.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 5], [0.0; 4]));
    // slack active: far beyond what torque can fix
    assert!(check(&veh, &tune, [25.0, -1.0, 0.9, 0.3, 0.5, 0.3], [0.0; 4], [0.0; 5], [0.0; 4]));
    // torque bounds active on every wheel: driver asks beyond the motors, hard turn (an RI row
    // binds too: the turn is beyond RI_max)
    assert!(check(&veh, &tune, [22.0, -0.3, 0.5, 0.12, 0.0, 0.12], [2500.0, -2500.0, 2500.0, -2500.0], [0.0; 5], [0.0; 4]));
    // brake torque shifting the bounds
    assert!(check(&veh, &tune, [22.0, -0.3, 0.5, 0.12, 0.0, 0.12], [0.0; 4], [0.0; 5], [-1200.0, -300.0, -1200.0, -300.0]));
}
