//! Property test: the MPC step and the estimator update never panic, whatever f64 they get
//! (NaN, ±inf, huge, tiny, negative, ordinary). Bad input is an `Err`; everything else is a
//! status with finite torques: inside the bounds of eq. 21 when a solution is applied, the
//! driver's own otherwise. An accepted estimator input gives a finite estimate.

use std::panic::{catch_unwind, AssertUnwindSafe};

use rollcore::{EstimatorInput, EstimatorTuning, MpcInput, MpcTuning, RollEstimator, RolloverMpc, SolverKind, VehicleParams};

mod common;
use common::Rng;

/// Draws for the property test.
trait AnyF64 {
    fn any(&mut self) -> f64;
    fn plausible(&mut self, a: f64, b: f64) -> f64;
}

impl AnyF64 for Rng {
    /// Any f64: special values, raw bit patterns, and ordinary magnitudes of either sign.
    fn any(&mut self) -> f64 {
        const SPECIAL: [f64; 12] = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            0.0,
            -0.0,
            1e-300,
            1e300,
            5e-324,
        ];
        match self.u64() % 4 {
            0 => SPECIAL[(self.u64() % SPECIAL.len() as u64) as usize],
            1 => f64::from_bits(self.u64()),
            _ => {
                let mag = 10f64.powf((self.u64() % 2000) as f64 / 100.0 - 10.0);
                if self.u64() % 2 == 0 { mag } else { -mag }
            }
        }
    }
    /// Mostly plausible values so the solver paths are reached too.
    fn plausible(&mut self, a: f64, b: f64) -> f64 {
        if self.u64() % 8 == 0 {
            self.any()
        } else {
            self.range(a, b)
        }
    }
}

#[test]
fn mpc_step_never_panics() {
    let veh = VehicleParams::paper_equinox();
    let mut rng = Rng(0xD1B54A32D192ED03);
    for solver in [SolverKind::ActiveSet, SolverKind::Dense, SolverKind::Clarabel] {
        let tune = MpcTuning { solver, ..MpcTuning::paper_simulation() };
        let mut mpc = RolloverMpc::new(veh, tune).unwrap();
        let mut applied = 0u32;
        for case in 0..4000 {
            let wild = case % 2 == 0;
            let mut f = |a: f64, b: f64| if wild { rng.any() } else { rng.plausible(a, b) };
            let inp = MpcInput {
                u: f(-5.0, 60.0),
                v: f(-10.0, 10.0),
                yaw_rate: f(-3.0, 3.0),
                roll: f(-1.5, 1.5),
                roll_rate: f(-5.0, 5.0),
                steer: f(-0.8, 0.8),
                driver_torque: [f(-5000.0, 5000.0), f(-5000.0, 5000.0), f(-5000.0, 5000.0), f(-5000.0, 5000.0)],
                brake_torque: [f(-5000.0, 0.0), f(-5000.0, 0.0), f(-5000.0, 0.0), f(-5000.0, 0.0)],
                lateral_accel: None,
            longitudinal_accel: None,
            };
            let r = catch_unwind(AssertUnwindSafe(|| mpc.step(&inp).map(|o| o.clone())));
            let out = r.unwrap_or_else(|_| panic!("MPC step panicked on {inp:?}"));
            if let Ok(o) = out {
                for w in 0..4 {
                    assert!(o.torque[w].is_finite(), "non-finite torque for {inp:?}: {o:?}");
                    assert!(o.torque_adjustment[w].is_finite());
                    if o.status.is_applied() {
                        // the box of eq. 21: the motors' range (and the hydraulic brakes' below it,
                        // in the default layout) shifted by the driver's brake torque
                        let (lo, hi) = (veh.t_min - veh.brake_max + inp.brake_torque[w], veh.t_max + inp.brake_torque[w]);
                        assert!(o.torque[w] >= lo - 1e-6 && o.torque[w] <= hi + 1e-6, "torque outside [{lo}, {hi}] for {inp:?}: {o:?}");
                    } else {
                        // no solution applied: the driver's torque, unchanged
                        assert_eq!((o.torque[w], o.torque_adjustment[w]), (inp.driver_torque[w], 0.0), "{o:?}");
                    }
                    assert!((o.torque[w] - inp.driver_torque[w] - o.torque_adjustment[w]).abs() <= 1e-9 * o.torque[w].abs().max(1.0));
                }
                applied += o.status.is_applied() as u32;
            }
        }
        // the solver path is reached: in the plausible half each of 14 inputs is wild with
        // probability 1/8, so about 2000·(7/8)^14 ≈ 310 steps are plausible throughout (the
        // rest of the applied ones had a wild value inside the admissible range)
        assert!(applied > 300, "only {applied} steps applied a solution");
    }
}

#[test]
fn estimator_update_never_panics() {
    let veh = VehicleParams::paper_equinox();
    let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
    let mut rng = Rng(0x94D049BB133111EB);
    for case in 0..20000 {
        let wild = case % 2 == 0;
        let mut f = |a: f64, b: f64| if wild { rng.any() } else { rng.plausible(a, b) };
        let inp = EstimatorInput {
            dt: f(1e-4, 0.05),
            roll_rate: f(-2.0, 2.0),
            a_y: f(-15.0, 15.0),
            yaw_rate: f(-2.0, 2.0),
            u: f(0.0, 50.0),
            v: f(-5.0, 5.0),
            u_dot: f(-10.0, 10.0),
            v_dot: f(-10.0, 10.0),
            road_bank: f(-0.2, 0.2),
        };
        let r = catch_unwind(AssertUnwindSafe(|| est.update(&inp)));
        let out = r.unwrap_or_else(|_| panic!("estimator panicked on {inp:?}"));
        if let Ok(phi) = out {
            // an accepted input gives a finite roll estimate
            assert!(phi.is_finite(), "estimate {phi} from {inp:?}");
        }
        if case % 997 == 0 {
            est.reset();
        }
    }
}
