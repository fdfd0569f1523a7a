//! Timing of the MPC step and its stages (criterion; `cargo bench` from the repository root).
//!
//! Operating points: a scripted sweep through the constraint-active region (a hard left turn
//! with rising roll), until the closed-loop recordings of the experiments exist.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use rollcore::model::initial_state;
use rollcore::{
    continuous_model, CondensedQp, EstimatorInput, EstimatorTuning, MpcInput, MpcTuning, RollEstimator,
    RolloverMpc, VehicleParams,
};

fn points() -> Vec<MpcInput> {
    (0..50)
        .map(|k| {
            let s = k as f64 / 49.0;
            MpcInput {
                u: 22.35,
                v: -0.5 * s,
                yaw_rate: 0.6 * s,
                roll: 0.14 * s,
                roll_rate: 0.3 * (1.0 - s),
                steer: 0.15 * s,
                driver_torque: [0.0; 4],
                brake_torque: [0.0; 4],
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let veh = VehicleParams::paper_equinox();
    let tune = MpcTuning::paper_simulation();
    let pts = points();

    c.bench_function("model_and_discretisation", |b| {
        let mut i = 0;
        b.iter(|| {
            let p = &pts[i % pts.len()];
            i += 1;
            black_box(continuous_model(&veh, p.u, p.v, p.yaw_rate, p.steer).unwrap().discretise(tune.ts).unwrap())
        })
    });

    c.bench_function("condensing", |b| {
        let mut qp = CondensedQp::new(&tune);
        let p = &pts[40];
        let m = continuous_model(&veh, p.u, p.v, p.yaw_rate, p.steer).unwrap().discretise(tune.ts).unwrap();
        let x0 = initial_state(&veh, p.u, p.v, p.yaw_rate, p.roll, p.roll_rate, p.steer);
        b.iter(|| {
            qp.update(&veh, &tune, &m, &x0, &p.driver_torque, &[0.0; 5], &p.brake_torque);
            black_box(qp.b[0])
        })
    });

    c.bench_function("mpc_step_sweep", |b| {
        let mut mpc = RolloverMpc::new(veh, tune).unwrap();
        let mut i = 0;
        b.iter(|| {
            let p = &pts[i % pts.len()];
            i += 1;
            black_box(mpc.step(p).unwrap().torque[0])
        })
    });

    c.bench_function("estimator_update_fixed_dt", |b| {
        let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
        let mut k = 0u32;
        b.iter(|| {
            k = k.wrapping_add(1);
            let inp = EstimatorInput {
                dt: 0.01,
                roll_rate: 0.05,
                a_y: 5.0 + f64::from(k % 7) * 0.1,
                yaw_rate: 0.2,
                u: 20.0,
                v: 0.1,
                u_dot: 0.0,
                v_dot: 0.0,
                road_bank: 0.0,
            };
            black_box(est.update(&inp).unwrap())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
