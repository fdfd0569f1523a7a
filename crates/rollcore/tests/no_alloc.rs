//! A counting global allocator proves the per-sample paths allocate nothing after construction.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rollcore::{EstimatorInput, EstimatorTuning, RollEstimator, VehicleParams};

struct Counting;

thread_local! {
    // per thread, so that tests running in parallel do not see each other's allocations
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn estimator_update_allocates_nothing() {
    let veh = VehicleParams::paper_equinox();
    let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
    let before = allocs();
    let mut acc = 0.0;
    for k in 0..2000 {
        // varying dt exercises the re-discretisation path too
        let dt = if k % 3 == 0 { 0.01 } else { 0.005 };
        let inp = EstimatorInput {
            dt,
            roll_rate: 0.01 * (k as f64 * 0.01).sin(),
            a_y: 5.0 * (k as f64 * 0.02).sin(),
            yaw_rate: 0.2,
            u: 20.0,
            v: 0.1,
            ..EstimatorInput::default()
        };
        acc += est.update(&inp).unwrap();
    }
    let after = allocs();
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "estimator allocated {} times in 2000 updates", after - before);
}

/// With the active-set and the dense solvers the whole MPC step allocates nothing after construction.
/// With clarabel it allocates exactly what a bare clarabel solve of the same QP allocates
/// (clarabel 0.11 rebuilds its timer tree in every `solve`, one heap allocation; that is inside
/// the solver crate and not ours to remove).
#[test]
fn gated_and_stuck_gyro_paths_allocate_nothing() {
    // a slow observer gain (as `for_sensors` sets for `rt`) and a gyro that goes wrong: its bias
    // opens the gate (a fresh discretisation each sample), then it sticks while a_y moves (the
    // tolerant update's stuck-gyro path)
    let veh = VehicleParams::paper_equinox();
    let tune = EstimatorTuning { eta2: 0.56, ..EstimatorTuning::paper_simulation() };
    let mut est = RollEstimator::new(&veh, tune).unwrap();
    let before = allocs();
    let mut opened = false;
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        // biased against the turn, with its noise; then stuck
        let roll_rate = if k < 1000 { -0.2 + 1e-4 * (k as f64).sin() } else { 0.05 };
        let inp = EstimatorInput {
            dt: 0.01,
            roll_rate,
            a_y: 6.0 + 2.0 * (t * 0.5).sin(),
            yaw_rate: 0.3,
            u: 20.0,
            ..EstimatorInput::default()
        };
        est.update_tolerant(&inp);
        opened |= k < 1000 && est.eta2_now > tune.eta2 && est.degraded == 0;
    }
    let after = allocs();
    assert!(opened && est.degraded != 0, "the gate opened and the stuck gyro was flagged");
    assert_eq!(after - before, 0, "estimator allocated {} times in 2000 updates", after - before);
}

#[test]
fn mpc_step_allocations() {
    use rollcore::model::initial_state;
    use rollcore::qp::clarabel::ClarabelQp;
    use rollcore::{continuous_model, CondensedQp, MpcInput, MpcTuning, RolloverMpc};
    use rollcore::SolverKind;
    let veh = VehicleParams::paper_equinox();
    let tune = MpcTuning::paper_simulation();
    let inp = |k: usize| MpcInput {
        u: 22.0,
        v: -0.3,
        yaw_rate: 0.45 * (k as f64 * 0.1).sin(),
        roll: 0.1 * (k as f64 * 0.1).sin(),
        roll_rate: 0.0,
        steer: 0.12 * (k as f64 * 0.1).sin(),
        driver_torque: [100.0; 4],
        brake_torque: [0.0; 4],
        lateral_accel: None,
            longitudinal_accel: None,
    };
    for kind in [SolverKind::Dense, SolverKind::ActiveSet] {
        let mut mpc = RolloverMpc::new(veh, MpcTuning { solver: kind, ..tune }).unwrap();
        mpc.step(&inp(0)).unwrap();
        let before = allocs();
        for k in 1..50 {
            assert_eq!(mpc.step(&inp(k)).unwrap().status.as_str(), "solved");
        }
        assert_eq!(allocs() - before, 0, "the {} MPC step allocated", kind.as_str());
        assert_eq!(mpc.fallback_count(), 0);
        // jumps between a calm state and a hard turn: each step's soft-row bounds move by more
        // than the hot start's gate, so the active set starts cold, and on the turn from its
        // guessed working set (the turn's rows violated by far more than its threshold)
        let turn = MpcInput { yaw_rate: 0.6, roll: 0.15, steer: 0.16, driver_torque: [0.0; 4], ..inp(0) };
        let calm = MpcInput { yaw_rate: 0.0, roll: 0.0, steer: 0.0, ..inp(0) };
        let before = allocs();
        for k in 0..20 {
            let out = mpc.step(if k % 2 == 0 { &turn } else { &calm }).unwrap();
            assert_eq!(out.status.as_str(), "solved");
        }
        assert_eq!(allocs() - before, 0, "the {} MPC step allocated on cold starts", kind.as_str());
    }

    let mut mpc = RolloverMpc::new(veh, MpcTuning { solver: SolverKind::Clarabel, ..tune }).unwrap();
    mpc.step(&inp(0)).unwrap();
    let before = allocs();
    for k in 1..50 {
        mpc.step(&inp(k)).unwrap();
    }
    let step_allocs = allocs() - before;

    let mut qp = CondensedQp::new(&tune);
    let mut solve_allocs = 0;
    let mut ours = 0;
    // built and solved once first, like the MPC above (its first step is not counted either)
    let mut solver = Some(ClarabelQp::new(&tune, &qp).unwrap());
    solver.as_mut().unwrap().solve(&qp);
    for k in 1..50 {
        let p = inp(k);
        let b0 = allocs();
        let m = continuous_model(&veh, p.u, p.v, p.yaw_rate, p.steer).unwrap().discretise(tune.ts).unwrap();
        let x0 = initial_state(&veh, p.u, p.v, p.yaw_rate, p.roll, p.roll_rate, p.steer);
        qp.update(&veh, &tune, &m, &x0, &p.driver_torque, &[0.0; 5], &p.brake_torque);
        ours += allocs() - b0;
        let s = solver.get_or_insert_with(|| ClarabelQp::new(&tune, &qp).unwrap());
        let b1 = allocs();
        s.solve(&qp);
        solve_allocs += allocs() - b1;
    }
    assert_eq!(ours, 0, "model, discretisation and condensing allocated {ours} times");
    assert!(solve_allocs <= 49, "clarabel allocated {solve_allocs} times in 49 solves");
    assert_eq!(step_allocs, solve_allocs, "the MPC step allocates beyond clarabel's own");
}
