//! The estimator's part of the bench: its update timed (gate closed, then open) and replayed for
//! callgrind (`--estimator`).

use super::*;

/// A 100 Hz IMU sample of a slow weave.
pub(crate) fn est_input(k: u32) -> EstimatorInput {
    EstimatorInput {
        dt: 0.01,
        roll_rate: 0.05 * (f64::from(k) * 0.01).sin(),
        a_y: 5.0 * (f64::from(k) * 0.003).sin(),
        yaw_rate: 0.2,
        u: 20.0,
        v: 0.1,
        ..EstimatorInput::default()
    }
}

pub(crate) fn estimator_stats() {
    let veh = VehicleParams::paper_equinox();
    let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
    let mut t = Vec::with_capacity(20000);
    for k in 0..20000u32 {
        let inp = est_input(k);
        let t0 = Instant::now();
        black_box(est.update(&inp).unwrap());
        t.push(t0.elapsed().as_secs_f64());
    }
    println!("estimator:");
    report("estimator update (fixed dt)", t);
    // the gate open (a slow η₂ and a gyro biased against the turn: a fresh discretisation of the
    // observer each sample), in the same run as the cached path above
    let tune = EstimatorTuning { eta2: 0.56, ..EstimatorTuning::paper_simulation() };
    let mut est = RollEstimator::new(&veh, tune).unwrap();
    let biased = |k: u32| EstimatorInput { roll_rate: est_input(k).roll_rate - 0.2, a_y: 5.0, ..est_input(k) };
    for k in 0..600u32 {
        est.update(&biased(k)).unwrap();
    }
    let mut t = Vec::with_capacity(20000);
    let mut open = 0usize;
    for k in 600..20600u32 {
        let inp = biased(k);
        let t0 = Instant::now();
        black_box(est.update(&inp).unwrap());
        t.push(t0.elapsed().as_secs_f64());
        open += usize::from(est.eta2_now > tune.eta2);
    }
    println!("  (gate open in {open} of {} samples)", t.len());
    report("estimator update, gate open", t);
}

/// One estimator update with the gate closed (the cached transition) / open (a fresh
/// discretisation), out of line so that callgrind can count each (`--estimator`).
#[inline(never)]
pub(crate) fn est_closed(est: &mut RollEstimator, inp: &EstimatorInput) {
    black_box(est.update(inp).unwrap());
}

#[inline(never)]
pub(crate) fn est_open(est: &mut RollEstimator, inp: &EstimatorInput) {
    black_box(est.update(inp).unwrap());
}

/// `--estimator`: 2 000 updates with the gate closed, then 2 000 with it open (the inputs of
/// `estimator_stats`), for callgrind (benches/step_count.py).
pub(crate) fn estimator_replay() {
    let veh = VehicleParams::paper_equinox();
    let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
    for k in 0..2000u32 {
        est_closed(&mut est, &est_input(k));
    }
    let tune = EstimatorTuning { eta2: 0.56, ..EstimatorTuning::paper_simulation() };
    let mut est = RollEstimator::new(&veh, tune).unwrap();
    let biased = |k: u32| EstimatorInput { roll_rate: est_input(k).roll_rate - 0.2, a_y: 5.0, ..est_input(k) };
    for k in 0..600u32 {
        est.update(&biased(k)).unwrap();
    }
    let mut open = 0;
    for k in 600..2600u32 {
        est_open(&mut est, &biased(k));
        open += usize::from(est.eta2_now > tune.eta2);
    }
    println!("gate open in {open} of 2000 samples");
}
