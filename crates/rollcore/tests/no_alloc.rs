//! A counting global allocator proves the per-sample paths allocate nothing after construction.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use rollcore::{EstimatorInput, EstimatorTuning, RollEstimator, VehicleParams};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn estimator_update_allocates_nothing() {
    let veh = VehicleParams::paper_equinox();
    let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
    let before = ALLOCS.load(Ordering::SeqCst);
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
            u_dot: 0.0,
            v_dot: 0.0,
            road_bank: 0.0,
        };
        acc += est.update(&inp).unwrap();
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "estimator allocated {} times in 2000 updates", after - before);
}
