//! The estimator's inner loop does not allocate: counted with a global allocator.

// A counting global allocator needs `unsafe impl GlobalAlloc`; it only forwards to System.
#![allow(unsafe_code)]

mod fe_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use fe_support::{PlanarArmCamera, Q_TRUE};
use rhi_core::fe::{Estimator, EstimatorConfig, Sensations, VisuoTactile};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.load(Ordering::SeqCst)
}

// One test only: the counter is global and tests run on several threads.
#[test]
fn steps_allocate_nothing_and_runs_allocate_only_the_trace() {
    let arm = PlanarArmCamera::default();
    let hand = arm.g_v(&Q_TRUE);
    let s = Sensations {
        joints_rad: Q_TRUE.to_vec(),
        own_hand: Some([hand[0] + 0.01, hand[1]]),
        touch: 1.0,
        seen_touch: Some([hand[0] + 0.03, hand[1]]),
        synchrony_s: Some(0.05),
    };
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = EstimatorConfig {
            visuo_tactile,
            own_arm_vision: true,
            ..EstimatorConfig::paper()
        };
        let mut est = Estimator::new(config, arm.clone(), &Q_TRUE).unwrap();
        let before = allocations();
        for _ in 0..100 {
            est.step(&s).unwrap();
        }
        est.equilibrate_error_units(&s).unwrap();
        assert_eq!(
            allocations() - before,
            0,
            "{visuo_tactile:?}: step allocated"
        );

        let short = vec![s.clone(); 10];
        let long = vec![s.clone(); 1000];
        let before = allocations();
        let trace = est.run(&short).unwrap();
        let per_short_run = allocations() - before;
        let before = allocations();
        let trace_long = est.run(&long).unwrap();
        let per_long_run = allocations() - before;
        assert_eq!((trace.len(), trace_long.len()), (10, 1000));
        // The trace's buffers, once, whatever the length: one per recorded quantity
        // (belief, prior, e_x, e_p, e_v, e_vt, the slow level's offset, g_v, g_t, −F).
        assert_eq!(per_short_run, per_long_run);
        assert!(per_long_run <= 10, "{per_long_run} allocations per run");
    }
}
