//! The profiling modes of the MPC step bench: per-stage statistics over the traces, cold starts,
//! clarabel's settings, the step time by iteration count, what a call after other work pays
//! (`--core-loss`), the slowest points (`--worst`).

use super::*;

/// What `f` returns and how long it took [s].
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t0 = Instant::now();
    let out = f();
    (out, t0.elapsed().as_secs_f64())
}

/// Per-call timing of every stage over `passes` passes through a trace.
pub(crate) fn stage_stats(tr: &Trace, passes: usize) {
    let (veh, tune) = (&tr.veh, &tr.tune);
    let lim = slip_limits(veh, tune.friction_limit);
    // clarabel's P is set when it is built (the QP's H, constant for a tuning): from a QP at a
    // valid point, as the controller does, not from an empty one (H = 0 made it an LP)
    let mut qp = pattern_qp(veh, tune).unwrap();
    let mut solver = ClarabelQp::new(tune, &qp).unwrap();
    let mut dense = DenseQp::new(&qp, tune.max_iter);
    let mut active = ActiveSetQp::new(&qp, 500);
    let mut mpc = RolloverMpc::new(*veh, MpcTuning { solver: SolverKind::Dense, ..*tune }).unwrap();
    let mut mpc_as = RolloverMpc::new(*veh, MpcTuning { solver: SolverKind::ActiveSet, ..*tune }).unwrap();
    let mut mpc_cl = RolloverMpc::new(*veh, MpcTuning { solver: SolverKind::Clarabel, ..*tune }).unwrap();
    let (mut t_model, mut t_cond, mut t_solve, mut t_step) = (vec![], vec![], vec![], vec![]);
    let (mut t_dense, mut t_step_cl) = (vec![], vec![]);
    let (mut t_active, mut t_step_as) = (vec![], vec![]);
    let mut hist_as = std::collections::BTreeMap::<u32, usize>::new();
    let mut hist = std::collections::BTreeMap::<u32, usize>::new();
    let mut hist_dense = std::collections::BTreeMap::<u32, usize>::new();
    for pass in 0..passes {
        mpc.reset();
        mpc_cl.reset();
        mpc_as.reset();
        active.forget();
        for p in &tr.points {
            let ((x0, m), s_model) = timed(|| {
                let x0 = model_state(veh, tune, lim, p);
                let mut m = DiscreteModel::zeros();
                step_model(veh, tune, (tune.mu, tune.mu), p.u, p.steer, &x0, 0.0, 0.0, &mut m).unwrap();
                (x0, m)
            });
            let ((), s_cond) = timed(|| {
                qp.friction_caps = friction_caps(veh, tune, (tune.mu, tune.mu), &m, &x0, 0.0);
                qp.update(veh, tune, &m, &x0, &p.driver_torque, &[0.0; 5], &p.brake_torque);
            });
            let (info, s_solve) = timed(|| black_box(solver.solve(&qp)));
            let ((_, dit), s_dense) = timed(|| black_box(dense.solve(&qp)));
            let ((_, ait), s_active) = timed(|| black_box(active.solve(&qp)));
            let (_, s_step_as) = timed(|| black_box(mpc_as.step(p).unwrap()));
            let (_, s_step) = timed(|| black_box(mpc.step(p).unwrap()));
            let (_, s_step_cl) = timed(|| black_box(mpc_cl.step(p).unwrap()));
            for (series, s) in [
                (&mut t_model, s_model),
                (&mut t_cond, s_cond),
                (&mut t_solve, s_solve),
                (&mut t_dense, s_dense),
                (&mut t_active, s_active),
                (&mut t_step, s_step),
                (&mut t_step_cl, s_step_cl),
                (&mut t_step_as, s_step_as),
            ] {
                series.push(s);
            }
            if pass == 0 {
                *hist.entry(info.iterations).or_default() += 1;
                *hist_dense.entry(dit).or_default() += 1;
                *hist_as.entry(ait).or_default() += 1;
            }
        }
    }
    println!("{} ({} points x {passes} passes):", tr.name, tr.points.len());
    report_points("model + discretisation", t_model, tr.points.len());
    report_points("condensing", t_cond, tr.points.len());
    report_points("QP solve (clarabel)", t_solve, tr.points.len());
    report_points("QP solve (dense)", t_dense, tr.points.len());
    report_points("whole MPC step (dense)", t_step, tr.points.len());
    report_points("whole MPC step (clarabel)", t_step_cl, tr.points.len());
    report_points("QP solve (active set)", t_active, tr.points.len());
    report_points("whole MPC step (active set)", t_step_as, tr.points.len());
    let h: Vec<String> = hist_as.iter().map(|(k, v)| format!("{k}:{v}")).collect();
    println!("  active-set working-set changes (count of steps): {}", h.join(" "));
    println!("  active-set MPC fallbacks: {}", mpc_as.fallback_count());
    let h: Vec<String> = hist.iter().map(|(k, v)| format!("{k}:{v}")).collect();
    println!("  clarabel iterations (count of steps): {}", h.join(" "));
    let h: Vec<String> = hist_dense.iter().map(|(k, v)| format!("{k}:{v}")).collect();
    println!("  dense iterations (count of steps):    {}", h.join(" "));
}

/// The whole step (dense) after 4 MiB of other memory traffic, twice this machine's per-core L2:
/// its data come back from L3, as for a controller task whose core runs other work between its
/// calls (the instruction cache and branch predictors stay warm here), against the hot loop above.
pub(crate) fn cold_stats(tr: &Trace) {
    let mut mpc = RolloverMpc::new(tr.veh, tr.tune).unwrap();
    let mut other = vec![0u8; 4 << 20];
    let mut t = Vec::with_capacity(tr.points.len());
    for (k, p) in tr.points.iter().enumerate() {
        for line in other.chunks_mut(64) {
            line[0] = line[0].wrapping_add(k as u8);
        }
        black_box(&other);
        let t0 = Instant::now();
        black_box(mpc.step(p).unwrap().torque[0]);
        t.push(t0.elapsed().as_secs_f64());
    }
    report("whole MPC step, cold caches", t);
}

/// One clarabel setting changed at a time, against the default: solve time, iterations, and how
/// far the first move moves (N·m).
pub(crate) fn clarabel_settings_study(traces: &[Trace]) {
    let d = ClarabelConfig::default();
    let variants = [
        ("default (tol 1e-8, equilibration, no iter. refinement, kN·m)", d),
        ("tolerances 1e-6", ClarabelConfig { tol: 1e-6, ..d }),
        ("tolerances 1e-10", ClarabelConfig { tol: 1e-10, ..d }),
        ("equilibration off", ClarabelConfig { equilibrate: false, ..d }),
        ("iterative refinement on", ClarabelConfig { iterative_refinement: true, ..d }),
        ("unscaled (torques in N·m)", ClarabelConfig { torque_scale: 1.0, ..d }),
    ];
    println!("clarabel settings (both traces, QP solve only):");
    // reference first moves with the default settings
    let mut reference = vec![];
    for (vi, (name, cfg)) in variants.iter().enumerate() {
        let (mut times, mut iters, mut fails, mut dmax) = (vec![], 0u64, 0usize, 0.0f64);
        let mut idx = 0;
        for tr in traces {
            let (veh, tune) = (&tr.veh, &tr.tune);
            let lim = slip_limits(veh, tune.friction_limit);
            let mut qp = pattern_qp(veh, tune).unwrap();
            let mut solver = ClarabelQp::with_config(tune, &qp, *cfg).unwrap();
            for p in &tr.points {
                point_qp(veh, tune, lim, p, &mut qp);
                let t0 = Instant::now();
                let info = solver.solve(&qp);
                times.push(t0.elapsed().as_secs_f64());
                iters += u64::from(info.iterations);
                if info.status != clarabel::solver::SolverStatus::Solved {
                    fails += 1;
                }
                let first = [solver.x[0], solver.x[1], solver.x[2], solver.x[3]];
                if vi == 0 {
                    reference.push(first);
                } else {
                    for w in 0..4 {
                        dmax = dmax.max((first[w] - reference[idx][w]).abs());
                    }
                }
                idx += 1;
            }
        }
        let n = times.len();
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!(
            "  {name:<52} p50 {:7.1} us  p99 {:7.1} us  mean iter {:5.2}  not solved {fails:3}  max |dT first| {dmax:.3} N·m",
            pct(&times, 0.5) * 1e6,
            pct(&times, 0.99) * 1e6,
            iters as f64 / n as f64
        );
    }
}

/// The random states' whole step by the solver's iteration count, hot and between other work
/// (3 passes): whether a call after other work pays per iteration or once.
pub(crate) fn by_iterations(tr: &Trace) {
    let mut other = OtherWork::new();
    for between in [false, true] {
        let mut by: std::collections::BTreeMap<u32, Vec<f64>> = Default::default();
        for _ in 0..3 {
            let mut mpc = RolloverMpc::new(tr.veh, MpcTuning { solver: SolverKind::ActiveSet, ..tr.tune }).unwrap();
            for (k, p) in tr.points.iter().enumerate() {
                if between {
                    other.run(k);
                }
                let t0 = Instant::now();
                let it = black_box(mpc.step(p).unwrap().iterations);
                by.entry(it).or_default().push(t0.elapsed().as_secs_f64());
            }
        }
        println!("{}", if between { "between other work" } else { "hot" });
        for (it, mut v) in by {
            v.sort_by(f64::total_cmp);
            println!("  {it:2} iterations: n {:5}  p50 {:6.2} us  p90 {:6.2} us", v.len(), pct(&v, 0.5) * 1e6, pct(&v, 0.9) * 1e6);
        }
    }
}

/// `--core-loss`: what makes a call after other work slow, on the random states (3 passes of
/// each condition): the step after `OtherWork` alone, split by whether the other work took
/// longer than usual (the VM left the core during it); after other work and 100 µs asleep
/// (the core given up on purpose); asleep, then one byte of each page of the binary's code
/// read (the page-table entries back); asleep, then all of the code read as data (its lines
/// back in the caches too, the branch predictors still cold); the same two for the step's own
/// code only (its section, around `RolloverMpc::step`); asleep, then one step of a second
/// controller on another state (the code and the predictors warm, this controller's data
/// cold).
pub(crate) fn core_loss(tr: &Trace) {
    let text: Vec<(usize, usize)> = std::fs::read_to_string("/proc/self/maps")
        .unwrap_or_default()
        .lines()
        .filter(|l| l.split_whitespace().nth(1) == Some("r-xp") && l.contains("mpc_step"))
        .filter_map(|l| {
            let (a, b) = l.split_whitespace().next()?.split_once('-')?;
            Some((usize::from_str_radix(a, 16).ok()?, usize::from_str_radix(b, 16).ok()?))
        })
        .collect();
    // the step's own code around `RolloverMpc::step`: ±32 KiB of it, read only where it lies
    // inside the binary's code
    let step_at = RolloverMpc::step as for<'a> fn(&'a mut RolloverMpc, &MpcInput) -> rollcore::Result<&'a rollcore::MpcOutput> as usize;
    let own: Vec<(usize, usize)> = [((step_at & !4095) - 32768, (step_at & !4095) + 32768)]
        .into_iter()
        .filter(|(a, b)| text.iter().any(|t| t.0 <= *a && *b <= t.1))
        .collect();
    // one byte every `stride` bytes of `ranges`: 64, every line (its lines back in the caches);
    // 4096, every page (its page-table entries back, its lines not)
    let read = |ranges: &[(usize, usize)], stride: usize| {
        let mut acc = 0u8;
        for &(a, b) in ranges {
            for p in (a..b).step_by(stride) {
                // SAFETY: every range lies inside a mapped r-xp segment of this binary
                acc = acc.wrapping_add(unsafe { std::ptr::read_volatile(p as *const u8) });
            }
        }
        black_box(acc);
    };
    let mut other = OtherWork::new();
    let mut warm = RolloverMpc::new(tr.veh, tr.tune).unwrap();
    println!("random states, whole step (active set), 3 passes per condition:");
    let conds = [
        "after other work",
        "asleep 100 us after it",
        "asleep, then a byte of each code page read",
        "asleep, then the code read as data",
        "asleep, then a byte of each of the step's pages",
        "asleep, then the step's code read as data",
        "asleep, then another controller's step",
    ];
    for cond in conds {
        let (mut quiet, mut exited) = (Vec::new(), Vec::new());
        for _ in 0..3 {
            let mut mpc = RolloverMpc::new(tr.veh, tr.tune).unwrap();
            let mut work = Vec::with_capacity(tr.points.len());
            let mut step = Vec::with_capacity(tr.points.len());
            for (k, p) in tr.points.iter().enumerate() {
                let t_o = Instant::now();
                other.run(k);
                work.push(t_o.elapsed().as_secs_f64());
                if cond.starts_with("asleep") {
                    std::thread::sleep(std::time::Duration::from_micros(100));
                }
                match cond {
                    "asleep, then a byte of each code page read" => read(&text, 4096),
                    "asleep, then the code read as data" => read(&text, 64),
                    "asleep, then a byte of each of the step's pages" => read(&own, 4096),
                    "asleep, then the step's code read as data" => read(&own, 64),
                    "asleep, then another controller's step" => {
                        black_box(warm.step(&tr.points[(k + 1) % tr.points.len()]).unwrap());
                    }
                    _ => {}
                }
                let t0 = Instant::now();
                black_box(mpc.step(p).unwrap().iterations);
                step.push(t0.elapsed().as_secs_f64());
            }
            let typical = median(&work);
            for (w, s) in work.iter().zip(step) {
                if *w > typical + VM_EXIT_S { exited.push(s) } else { quiet.push(s) }
            }
        }
        let n = (quiet.len() + exited.len()) as f64;
        let mut all = [quiet.as_slice(), exited.as_slice()].concat();
        for v in [&mut quiet, &mut exited, &mut all] {
            v.sort_by(f64::total_cmp);
        }
        let p50 = |v: &[f64]| if v.is_empty() { f64::NAN } else { pct(v, 0.5) * 1e6 };
        println!(
            "  {cond:44} p50 {:6.2} us; other work as usual ({:4.1} % of calls) p50 {:6.2} us, longer by > 5 us ({:4.1} %) p50 {:6.2} us",
            p50(&all),
            100.0 * quiet.len() as f64 / n,
            p50(&quiet),
            100.0 * exited.len() as f64 / n,
            p50(&exited)
        );
    }
}

/// `--worst`: the active set's slowest points between other work, each beside its own hot
/// median and its iterations (5 passes of each, alternating): whether the tail is the step's
/// (many iterations, slow hot too) or the other work's.
pub(crate) fn worst_points(traces: &[Trace], random: &Trace) {
    let mut other = OtherWork::new();
    let mut rows = Vec::new();
    for tr in traces.iter().chain(std::iter::once(random)) {
        let mut t = vec![[Vec::new(), Vec::new()]; tr.points.len()];
        let mut its = vec![0u32; tr.points.len()];
        for pass in 0..10 {
            let between = pass % 2 == 1;
            let mut mpc = RolloverMpc::new(
                tr.veh,
                MpcTuning {
                    solver: SolverKind::ActiveSet,
                    ..tr.tune
                },
            )
            .unwrap();
            for (k, p) in tr.points.iter().enumerate() {
                if between {
                    other.run(k);
                }
                let t0 = Instant::now();
                its[k] = black_box(mpc.step(p).unwrap().iterations);
                t[k][usize::from(between)].push(t0.elapsed().as_secs_f64());
            }
        }
        for (k, [hot, btw]) in t.iter_mut().enumerate() {
            hot.sort_by(f64::total_cmp);
            btw.sort_by(f64::total_cmp);
            rows.push((
                btw[btw.len() / 2] * 1e6,
                hot[hot.len() / 2] * 1e6,
                tr.name,
                k,
                its[k],
            ));
        }
    }
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("slowest points' medians between other work (active set), with their hot medians:");
    for (b, h, name, k, it) in rows.iter().take(12) {
        println!("  {name} point {k:5}: between {b:6.2} us, hot {h:6.2} us, {it:2} iterations");
    }
}
