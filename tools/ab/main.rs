//! Interleaved A/B (`tools/ab/run.sh [REV]`): the rollcore of REV (built as `rollcore_old`) and the
//! working tree's, stepped alternately on the same random states, each call after the same other
//! work: the VM's load drifts, but both see it. `AB_SLEEP_US=2000` adds a third block: each call
//! after other work and then that long asleep (the idle between a controller's 20 ms steps, in
//! which a core may power down the upper halves of its vector units), over the first 2 000 states.
use std::hint::black_box;
use std::time::Instant;

include!("common.rs");

fn pct(v: &mut Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize] * 1e6
}

fn main() {
    let pts = random_states();
    let mut other = OtherWork::new();
    let sleep_us: u64 = std::env::var("AB_SLEEP_US").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
    // (after other work, then asleep)
    let modes: &[(bool, bool)] = if sleep_us > 0 { &[(false, false), (true, false), (true, true)] } else { &[(false, false), (true, false)] };
    for &(between, asleep) in modes {
        let passes = 5;
        let pts = if asleep { &pts[..2000.min(pts.len())] } else { &pts[..] };
        let (mut to, mut tn) = (vec![vec![]; pts.len()], vec![vec![]; pts.len()]);
        for pass in 0..passes {
            let mut a = rollcore_old::RolloverMpc::new(
                rollcore_old::VehicleParams::paper_equinox(),
                rollcore_old::MpcTuning::paper_simulation(),
            )
            .unwrap();
            let mut b = rollcore::RolloverMpc::new(
                rollcore::VehicleParams::paper_equinox(),
                rollcore::MpcTuning::paper_simulation(),
            )
            .unwrap();
            for (k, p) in pts.iter().enumerate() {
                let (ia, ib) = (mpc_input!(rollcore_old, p), mpc_input!(rollcore, p));
                // alternate which goes first, so neither always follows the other's warm-up
                for first_old in [pass % 2 == 0, pass % 2 != 0] {
                    if between {
                        other.run(k);
                    }
                    if asleep {
                        std::thread::sleep(std::time::Duration::from_micros(sleep_us));
                    }
                    let t0 = Instant::now();
                    if first_old {
                        black_box(a.step(&ia).unwrap().iterations);
                    } else {
                        black_box(b.step(&ib).unwrap().iterations);
                    }
                    let dt = t0.elapsed().as_secs_f64();
                    if first_old {
                        to[k].push(dt)
                    } else {
                        tn[k].push(dt)
                    }
                }
            }
        }
        let summary = |t: &Vec<Vec<f64>>| {
            let mut all: Vec<f64> = t.iter().flatten().cloned().collect();
            let mut med: Vec<f64> = t
                .iter()
                .map(|v| {
                    let mut v = v.clone();
                    v.sort_by(f64::total_cmp);
                    v[v.len() / 2]
                })
                .collect();
            let worst = med.iter().cloned().fold(0.0, f64::max) * 1e6;
            (pct(&mut all, 0.5), pct(&mut all, 0.99), worst, pct(&mut med, 0.999))
        };
        let (o, n) = (summary(&to), summary(&tn));
        println!("{}: old p50 {:.2} p99 {:.2} slowest median {:.2} (99.9% of medians {:.2}) | new p50 {:.2} p99 {:.2} slowest median {:.2} (99.9% {:.2}) us",
                 if asleep { format!("after other work and {sleep_us} us asleep") } else if between { "between other work".into() } else { "hot".into() }, o.0, o.1, o.2, o.3, n.0, n.1, n.2, n.3);
    }
}
