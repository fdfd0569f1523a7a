//! Profiling aid: replays the recorded fishhook through the MPC with the dense solver many times.
//! `cargo run --release --example dense_profile` (e.g. under `perf record`).
use rollcore::{MpcInput, MpcTuning, RolloverMpc, VehicleParams};

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../benches/data/fishhook_50mph.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let pts: Vec<MpcInput> = text
        .lines()
        .skip(2)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            MpcInput {
                u: v[0],
                v: v[1],
                yaw_rate: v[2],
                roll: v[3],
                roll_rate: v[4],
                steer: v[5],
                driver_torque: [v[6], v[7], v[8], v[9]],
                brake_torque: [0.0; 4],
            }
        })
        .collect();
    let mut mpc = RolloverMpc::new(VehicleParams::paper_equinox(), MpcTuning::paper_simulation()).unwrap();
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..100 {
        mpc.reset();
        for p in &pts {
            acc += mpc.step(p).unwrap().torque[0];
        }
    }
    println!("{:.2} us per step ({acc:.1})", t0.elapsed().as_secs_f64() / (100.0 * pts.len() as f64) * 1e6);
}
