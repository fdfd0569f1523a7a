use rollcore::*;
fn main() {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; (state >> 11) as f64 / (1u64 << 53) as f64 };
    let mut range = |lo: f64, hi: f64| lo + (hi - lo) * next();
    let veh = VehicleParams::paper_equinox(); let tune = MpcTuning::paper_simulation();
    let mut mpc = RolloverMpc::new(veh, tune).unwrap();
    let mut prev: Option<Vec<f64>> = None; let mut v = vec![];
    for _ in 0..2000 {
        let (u, vv, r, roll, rr, d) = (range(4.0, 40.0), range(-2.0, 2.0), range(-0.8, 0.8), range(-0.15, 0.15), range(-0.8, 0.8), range(-0.15, 0.15));
        let drv = [range(-900.0, 900.0), range(-900.0, 900.0), range(-900.0, 900.0), range(-900.0, 900.0)];
        let p = MpcInput { u, v: vv, yaw_rate: r, roll, roll_rate: rr, steer: d, driver_torque: drv, brake_torque: [0.0; 4], lateral_accel: None };
        let _ = mpc.step(&p);
        let b = mpc.qp().b.as_slice().to_vec();
        if let Some(pb) = &prev { v.push(b.iter().zip(pb).map(|(a,b)| (a-b).abs()).fold(0.0, f64::max)); }
        prev = Some(b);
    }
    v.sort_by(|a,b| a.partial_cmp(b).unwrap());
    println!("random max|db| p5 {:.3} p50 {:.3}", v[v.len()/20], v[v.len()/2]);
}
