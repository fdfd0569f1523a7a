//! Timing of the MPC step and its stages over recorded operating points (`cargo bench` from the
//! repository root). The points are every controller step of the controlled 50 mph fishhook and
//! of the double lane change (`benches/data/*.csv`, written by `tools/record_points.py`).
//!
//! First a per-call pass prints median, p99 and max per stage (and the slowest point's median
//! over the passes) and the solvers' iteration histograms; then criterion measures the same stages.
//!
//! Modes (`cargo bench --bench mpc_step -- MODE`): `--headline-only` (the
//! whole step hot and between other work), `--replay SOLVER [--random] [--actuators LAYOUT]`
//! (each point once, for callgrind), `--estimator` (estimator updates, gate closed then
//! open, for callgrind), `--replay-between [--random]` (each point once after
//! `OtherWork`, for callgrind's cache simulation), `--worst` (the slowest points between other
//! work beside their hot medians), `--by-iter` (the random states' step time by iteration
//! count), `--core-loss` (what a call after other work pays, and the VM's part in it),
//! `--one K [--random]` (point K alone, for counting the code lines one step runs), `--split K…`
//! (random point K's QP built and solved cold 2 000 times in a row: the step's cost with the
//! branch predictors trained on that one point, beside the sweep's). The agreement of
//! every point's QP by the active set with clarabel is a test (crates/rollcore/tests/agree.rs).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use criterion::Criterion;

use rollcore::model::{slip_limits, DiscreteModel};
use rollcore::mpc::{friction_caps, model_state, pattern_qp, step_model};
use rollcore::qp::clarabel::{ClarabelConfig, ClarabelQp};
use rollcore::qp::active_set::ActiveSetQp;
use rollcore::qp::dense::DenseQp;
use rollcore::SolverKind;
use rollcore::{
    continuous_model, CondensedQp, EstimatorInput, EstimatorTuning, MpcInput, MpcTuning, RollEstimator,
    RolloverMpc, VehicleParams,
};

#[path = "mpc_step/estimator.rs"]
mod estimator;
#[path = "mpc_step/profile.rs"]
mod profile;
use estimator::*;
use profile::*;

include!("common.rs");

struct Trace {
    name: &'static str,
    veh: VehicleParams,
    tune: MpcTuning,
    points: Vec<MpcInput>,
}

fn load(name: &'static str, file: &str) -> Trace {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../benches/data").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    let field = |key: &str| -> String {
        header
            .split_whitespace()
            .find_map(|kv| kv.strip_prefix(&format!("{key}=")).map(str::to_string))
            .unwrap_or_else(|| panic!("{key} missing in header"))
    };
    let h_cg: f64 = field("h_cg").parse().unwrap();
    let l_s: f64 = field("l_s").parse().unwrap();
    let tune = match field("tuning").as_str() {
        "paper_simulation" => MpcTuning::paper_simulation(),
        "paper_double_lane_change" => MpcTuning::paper_double_lane_change(),
        other => panic!("unknown tuning {other}"),
    };
    let veh = VehicleParams { h_cg, l_s, ..VehicleParams::paper_equinox() };
    lines.next(); // column names
    let points = lines
        .map(|l| {
            // the recorded columns are the random states' layout: u, v, r, φ, φ̇, δ, T_drv
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            mpc_input!(rollcore, v)
        })
        .collect();
    Trace { name, veh, tune, points }
}

/// A call's other work that took this much longer than the pass's median lost the core to
/// the VM's host on the way (a VM exit: the host's timer, another guest): the call after it
/// is then nearly as slow as after 100 µs asleep, the first call after the core moved
/// (`--core-loss`).
const VM_EXIT_S: f64 = 5e-6;

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    pct(&s, 0.5)
}

fn pct(sorted: &[f64], q: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

fn report(stage: &str, t: Vec<f64>) {
    report_points(stage, t, 1)
}

/// p50, p99 and max over all calls; with `points` > 1 (t holds the passes one after the other)
/// also the worst point's median over its passes: a preemption of the VM hits one call, rarely
/// the same point in every pass, so this is the slowest step without the machine's noise.
fn report_points(stage: &str, mut t: Vec<f64>, points: usize) {
    let worst = if points > 1 {
        let passes = t.len() / points;
        let mut worst: f64 = 0.0;
        for i in 0..points {
            let mut per: Vec<f64> = (0..passes).map(|p| t[p * points + i]).collect();
            per.sort_by(|a, b| a.partial_cmp(b).unwrap());
            worst = worst.max(per[passes / 2]);
        }
        format!("   worst point {:8.2} us", worst * 1e6)
    } else {
        String::new()
    };
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "  {stage:<28} p50 {:8.2} us   p99 {:8.2} us   max {:8.2} us{worst}   (n={})",
        pct(&t, 0.5) * 1e6,
        pct(&t, 0.99) * 1e6,
        t[t.len() - 1] * 1e6,
        t.len()
    );
}

/// The condensed QP of point `p` as the controller builds it (no previous move), into `qp`; the
/// per-stage pass does the same steps with a timer between them.
fn point_qp(veh: &VehicleParams, tune: &MpcTuning, lim: (f64, f64), p: &MpcInput, qp: &mut CondensedQp) {
    let x0 = model_state(veh, tune, lim, p);
    let mut m = DiscreteModel::zeros();
    step_model(veh, tune, (tune.mu, tune.mu), p.u, p.steer, &x0, 0.0, 0.0, &mut m).unwrap();
    qp.friction_caps = friction_caps(veh, tune, (tune.mu, tune.mu), &m, &x0, 0.0);
    qp.update(veh, tune, &m, &x0, &p.driver_torque, &[0.0; 5], &p.brake_torque);
}

fn criterion_benches(c: &mut Criterion, tr: &Trace) {
    let (veh, tune) = (tr.veh, tr.tune);
    let pts = &tr.points;
    let mut g = c.benchmark_group(tr.name);
    g.bench_function("model_and_discretisation", |b| {
        let mut i = 0;
        b.iter(|| {
            let p = &pts[i % pts.len()];
            i += 1;
            black_box(continuous_model(&veh, p.u, p.v, p.yaw_rate, p.steer).unwrap().discretise(tune.ts).unwrap())
        })
    });
    g.bench_function("mpc_step_clarabel", |b| {
        let mut mpc = RolloverMpc::new(veh, MpcTuning { solver: SolverKind::Clarabel, ..tune }).unwrap();
        let mut i = 0;
        b.iter(|| {
            let p = &pts[i % pts.len()];
            i += 1;
            black_box(mpc.step(p).unwrap().torque[0])
        })
    });
    g.bench_function("mpc_step_dense", |b| {
        let mut mpc = RolloverMpc::new(veh, tune).unwrap();
        let mut i = 0;
        b.iter(|| {
            let p = &pts[i % pts.len()];
            i += 1;
            black_box(mpc.step(p).unwrap().torque[0])
        })
    });
    g.finish();
}

/// One pass of the default (dense) MPC step over both traces, nothing else: for counting
/// instructions, which unlike wall time do not depend on what else the VM runs —
/// `valgrind --tool=callgrind <bench binary> --replay`.
fn replay(traces: &[Trace], solver: SolverKind) {
    for tr in traces {
        let mut mpc = RolloverMpc::new(tr.veh, MpcTuning { solver, ..tr.tune }).unwrap();
        let (mut iters, mut solved) = (0u64, 0usize);
        // a hash of every output's bits: a change that should not move the answers keeps it
        let mut bits = 0xcbf2_9ce4_8422_2325u64;
        for p in &tr.points {
            let out = mpc.step(p).unwrap();
            iters += u64::from(out.iterations);
            solved += usize::from(out.status == rollcore::MpcStatus::Solved);
            for v in out.torque_adjustment.iter().chain(&[out.slack]).chain(&out.ri_predicted) {
                bits = (bits ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
            }
        }
        println!("{}: {} steps, {solved} solved by {}, {iters} iterations, {} fallbacks, outputs' bits {bits:016x}", tr.name, tr.points.len(), solver.as_str(), mpc.fallback_count());
    }
}

/// 10 000 random operating points (the ranges of the solver tests), paper simulation tuning.
fn random_trace() -> Trace {
    let points = random_states().iter().map(|p| mpc_input!(rollcore, p)).collect();
    Trace { name: "random_10000", veh: VehicleParams::paper_equinox(), tune: MpcTuning::paper_simulation(), points }
}

/// The CPU the figures come from: a wall time belongs to its host. Linux only; "?" where a
/// file is missing.
fn machine() -> String {
    let read = |path: &str| std::fs::read_to_string(path).map(|s| s.trim().to_string()).unwrap_or_else(|_| "?".into());
    let cpuinfo = read("/proc/cpuinfo");
    let field = |key: &str| {
        cpuinfo.lines().find(|l| l.starts_with(key)).and_then(|l| l.split(':').nth(1)).map_or("?", str::trim).to_string()
    };
    let caches: Vec<String> = (0..4)
        .map(|i| {
            let dir = format!("/sys/devices/system/cpu/cpu0/cache/index{i}");
            let (level, kind) = (read(&format!("{dir}/level")), read(&format!("{dir}/type")));
            let name = match kind.as_str() {
                "Data" => format!("L{level}d"),
                "Instruction" => format!("L{level}i"),
                _ => format!("L{level}"),
            };
            format!("{name} {}", read(&format!("{dir}/size")))
        })
        .collect();
    format!("{}, {} MHz, caches of cpu0 {}", field("model name"), field("cpu MHz"), caches.join(" / "))
}

/// The whole MPC step over both traces and 10 000 random states, hot (back to back) and between
/// other work, for the active-set and the dense solvers; each point 5 times, the slowest point's
/// median beside p50 and p99; last, the active set's figures as ratios to the dense solver's in
/// the same run (a wall time on a shared VM belongs to its minute; a ratio in one run carries over).
fn headline(traces: &[Trace], random: &Trace) {
    println!("== whole MPC step: hot, and between other work (8 MiB pass + unrelated code before each call)");
    println!("  machine: {}", machine());
    let mut other = OtherWork::new();
    // (solver, between other work, p50, p99, slowest point's median) [s], for the ratio line
    let mut figures = Vec::new();
    for kind in [SolverKind::ActiveSet, SolverKind::Dense] {
        for between in [false, true] {
            let (mut all, mut worst, mut n_pts, mut fallbacks) = (Vec::new(), 0.0f64, 0usize, 0u64);
            // the calls whose other work kept the core (took at most VM_EXIT_S over the pass's
            // median). Not a slowest point's median over them: with 3 or 4 calls left of 5 a
            // point's median is more exposed to an interrupt inside the call, not less
            let mut quiet_all = Vec::new();
            let mut worst_at = String::new();
            let mut per_trace = Vec::new();
            for tr in traces.iter().chain(std::iter::once(random)) {
                let mut mine = Vec::with_capacity(5 * tr.points.len());
                let mut iters = std::collections::BTreeMap::<u32, usize>::new();
                let passes = 5;
                let mut per_point = vec![Vec::with_capacity(passes); tr.points.len()];
                let mut point_iters = vec![0u32; tr.points.len()];
                let mut work = vec![0.0; tr.points.len()];
                for _ in 0..passes {
                    let mut mpc = RolloverMpc::new(tr.veh, MpcTuning { solver: kind, ..tr.tune }).unwrap();
                    for (k, p) in tr.points.iter().enumerate() {
                        if between {
                            let t_o = Instant::now();
                            other.run(k);
                            work[k] = t_o.elapsed().as_secs_f64();
                        }
                        let t0 = Instant::now();
                        let it = black_box(mpc.step(p).unwrap().iterations);
                        let dt = t0.elapsed().as_secs_f64();
                        per_point[k].push(dt);
                        all.push(dt);
                        mine.push(dt);
                        *iters.entry(it).or_default() += 1;
                        point_iters[k] = it;
                    }
                    fallbacks += mpc.fallback_count();
                    if between {
                        let typical = median(&work);
                        for (k, w) in work.iter().enumerate() {
                            if *w <= typical + VM_EXIT_S {
                                quiet_all.push(*per_point[k].last().unwrap());
                            }
                        }
                    }
                }
                for (k, t) in per_point.iter_mut().enumerate() {
                    t.sort_by(f64::total_cmp);
                    if t[t.len() / 2] > worst {
                        worst = t[t.len() / 2];
                        worst_at = format!("{} point {k}, {} iterations", tr.name, point_iters[k]);
                    }
                }
                n_pts += tr.points.len();
                mine.sort_by(f64::total_cmp);
                let mean_it = iters.iter().map(|(k, v)| *k as f64 * *v as f64).sum::<f64>() / mine.len() as f64;
                per_trace.push(format!("{} p50 {:.2}, p99 {:.2} us, {:.1} iterations on average", tr.name, pct(&mine, 0.5) * 1e6, pct(&mine, 0.99) * 1e6, mean_it));
            }
            all.sort_by(f64::total_cmp);
            println!(
                "  {:10} {:22} p50 {:7.2} us   p99 {:7.2} us   slowest point's median {:7.2} us   ({} points x 5, {} fallbacks)",
                kind.as_str(),
                if between { "between other work" } else { "hot" },
                pct(&all, 0.5) * 1e6,
                pct(&all, 0.99) * 1e6,
                worst * 1e6,
                n_pts,
                fallbacks
            );
            println!("      {}; slowest: {worst_at}", per_trace.join("; "));
            figures.push((kind, between, pct(&all, 0.5), pct(&all, 0.99), worst));
            if between {
                quiet_all.sort_by(f64::total_cmp);
                println!(
                    "      after other work that kept the core ({:.1} % of the calls; the others followed a VM exit): p50 {:.2} us, p99 {:.2} us",
                    100.0 * quiet_all.len() as f64 / all.len() as f64,
                    pct(&quiet_all, 0.5) * 1e6,
                    pct(&quiet_all, 0.99) * 1e6
                );
            }
        }
    }
    let fig = |kind, between| figures.iter().find(|f| f.0 == kind && f.1 == between).copied();
    for between in [false, true] {
        if let (Some(a), Some(d)) = (fig(SolverKind::ActiveSet, between), fig(SolverKind::Dense, between)) {
            println!(
                "  active set / dense, {}: p50 {:.3}, p99 {:.3}, slowest point's median {:.3}",
                if between { "between other work" } else { "hot" },
                a.2 / d.2,
                a.3 / d.3,
                a.4 / d.4
            );
        }
    }
}

#[inline(never)]
fn one_step(mpc: &mut RolloverMpc, p: &MpcInput) -> u32 {
    black_box(mpc.step(p).unwrap().iterations)
}

fn main() {
    let traces = [load("fishhook_50mph", "fishhook_50mph.csv"), load("dlc_55kmh", "dlc_55kmh.csv")];
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--replay") {
        // --replay [active_set|dense|clarabel] [--random] [--actuators LAYOUT]
        let solver = args.get(i + 1).and_then(|s| SolverKind::parse(s)).unwrap_or(SolverKind::ActiveSet);
        let layout = args.iter().position(|a| a == "--actuators").and_then(|j| args.get(j + 1)).map(|s| {
            rollcore::Actuators::parse(s).unwrap_or_else(|| {
                eprintln!("--actuators: unknown layout {s:?}");
                std::process::exit(2)
            })
        });
        let mut set: Vec<Trace> = if args.iter().any(|a| a == "--random") { vec![random_trace()] } else { traces.into() };
        if let Some(actuators) = layout {
            for tr in &mut set {
                tr.tune = MpcTuning { actuators, ..tr.tune };
            }
        }
        replay(&set, solver);
        return;
    }
    if args.iter().any(|a| a == "--replay-between") {
        // every step after OtherWork, for a cache simulation of the calls a car sees:
        // valgrind --tool=callgrind --cache-sim=yes --toggle-collect='*RolloverMpc::step*'
        let mut other = OtherWork::new();
        let set: Vec<Trace> = if args.iter().any(|a| a == "--random") { vec![random_trace()] } else { traces.into() };
        for tr in &set {
            let mut mpc = RolloverMpc::new(tr.veh, tr.tune).unwrap();
            for (k, p) in tr.points.iter().enumerate().take(2000) {
                other.run(k);
                black_box(mpc.step(p).unwrap().iterations);
            }
        }
        return;
    }
    if args.iter().any(|a| a == "--estimator") {
        estimator_replay();
        return;
    }
    if args.iter().any(|a| a == "--worst") {
        worst_points(&traces, &random_trace());
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "--one") {
        // --one K [--random]: points 0..K, then point K alone inside `one_step`, for
        // valgrind --tool=callgrind --dump-instr=yes --toggle-collect='*one_step*' (the code
        // lines and pages one step runs)
        let k: usize = args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(0);
        let tr = if args.iter().any(|a| a == "--random") { random_trace() } else { traces.into_iter().next().unwrap() };
        let k = k.min(tr.points.len() - 1);
        let mut mpc = RolloverMpc::new(tr.veh, tr.tune).unwrap();
        for p in &tr.points[..k] {
            black_box(mpc.step(p).unwrap());
        }
        println!("{} point {k}: {} iterations", tr.name, one_step(&mut mpc, &tr.points[k]));
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "--split") {
        // --split K…: building (model, ZOH, condensing) and solving (cold) random point K's QP,
        // medians of 2 000 repeats of that point alone
        let tr = random_trace();
        let (veh, tune) = (&tr.veh, &tr.tune);
        let lim = slip_limits(veh, tune.friction_limit);
        let mut qp = pattern_qp(veh, tune).unwrap();
        let mut active = ActiveSetQp::new(&qp, 500);
        for k in args[i + 1..].iter().filter_map(|s| s.parse::<usize>().ok()) {
            let p = &tr.points[k];
            let (mut tq, mut ts) = (Vec::new(), Vec::new());
            let mut it = 0;
            for _ in 0..2000 {
                let t0 = Instant::now();
                point_qp(veh, tune, lim, p, &mut qp);
                let t1 = Instant::now();
                active.forget();
                it = black_box(active.solve(&qp)).1;
                ts.push(t1.elapsed().as_secs_f64());
                tq.push((t1 - t0).as_secs_f64());
            }
            tq.sort_by(f64::total_cmp);
            ts.sort_by(f64::total_cmp);
            println!("point {k}: build {:.2} us, solve {:.2} us ({it} updates)", pct(&tq, 0.5) * 1e6, pct(&ts, 0.5) * 1e6);
        }
        return;
    }
    if args.iter().any(|a| a == "--core-loss") {
        core_loss(&random_trace());
        return;
    }
    if args.iter().any(|a| a == "--by-iter") {
        by_iterations(&random_trace());
        return;
    }
    headline(&traces, &random_trace());
    if args.iter().any(|a| a == "--headline-only") {
        return;
    }
    for tr in &traces {
        stage_stats(tr, 5);
        cold_stats(tr);
    }
    clarabel_settings_study(&traces);
    estimator_stats();
    let mut c = Criterion::default().configure_from_args();
    for tr in &traces {
        criterion_benches(&mut c, tr);
    }
    c.bench_function("estimator_update", |b| {
        let veh = VehicleParams::paper_equinox();
        let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
        let mut k = 0u32;
        b.iter(|| {
            k = k.wrapping_add(1);
            black_box(est.update(&est_input(k)).unwrap())
        })
    });
    c.final_summary();
}
