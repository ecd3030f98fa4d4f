//! The estimator's inner loop does not allocate: counted with a global allocator, per
//! thread.
//!
//! The count is of the allocations made on the calling thread only: the estimator runs on
//! the thread that steps it and starts none, while every other thread of the process
//! (the test harness's, and under load those of other work in the same process) allocates
//! whenever it likes. Counting every thread made this test fail once under load (10 vs 14
//! allocations for two runs that allocate the same); a thread that allocates without pause
//! runs beside the measurement here, so that the test shows it counts only its own.

// A counting global allocator needs `unsafe impl GlobalAlloc`; it only forwards to System.
#![allow(unsafe_code)]

#[path = "all/fe_support/mod.rs"]
mod fe_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use fe_support::{PlanarArmCamera, Q_TRUE};
use rhi_core::fe::{Estimator, EstimatorConfig, RubberHandConfig, Sensations, VisuoTactile};

struct Counting;

thread_local! {
    // Const-initialised and without a destructor: reading it never allocates, so it may
    // be used inside the allocator.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Every allocation of any thread (only to show that the neighbour below allocates).
static ALL_ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

fn count() {
    ALL_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    // During the thread's teardown the slot may be gone; nothing to count then.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made so far on this thread.
fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// A thread that allocates and frees without pause until dropped: the load under which
/// the whole-process count went wrong.
struct Neighbour {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Neighbour {
    fn start() -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            while !flag.load(Ordering::Relaxed) {
                std::hint::black_box(vec![0_u8; 64]);
            }
        });
        Self {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Neighbour {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

// One test only: the neighbour would slow the other tests of the binary.
#[test]
fn steps_allocate_nothing_and_runs_allocate_only_the_trace() {
    let neighbour = Neighbour::start();
    let all_before = ALL_ALLOCATIONS.load(Ordering::Relaxed);
    let own_before = allocations();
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
        // With the rubber hand's latent at the paper's b1 and a1 the touch is stiff: the
        // steps take semi-implicit sub-steps (their scratch is allocated with the
        // estimator).
        for rubber_hand in [None, Some(RubberHandConfig::default())] {
            let config = EstimatorConfig {
                visuo_tactile,
                own_arm_vision: true,
                rubber_hand,
                ..EstimatorConfig::paper()
            };
            let what = format!("{visuo_tactile:?}, latent {}", rubber_hand.is_some());
            let mut est = Estimator::new(config, arm.clone(), &Q_TRUE).unwrap();
            let before = allocations();
            for _ in 0..100 {
                est.step(&s).unwrap();
            }
            est.equilibrate_error_units(&s).unwrap();
            assert_eq!(allocations() - before, 0, "{what}: step allocated");

            // A caller's own loop: a trace with room for its steps takes them all without
            // allocating (Trace::push within the capacity reserved).
            let mut own_trace = est.empty_trace(50);
            let before = allocations();
            for _ in 0..50 {
                own_trace.push(est.step(&s).unwrap());
            }
            assert_eq!(
                allocations() - before,
                0,
                "{what}: pushing 50 states allocated"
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
            // (belief, prior, e_x, e_p, e_v, e_vt, the slow level's offset, g_v, g_t, −F,
            // and with the latent its estimate and error units).
            assert_eq!(per_short_run, per_long_run, "{what}");
            assert!(
                per_long_run <= 14,
                "{what}: {per_long_run} allocations per run"
            );
        }
    }
    let own = allocations() - own_before;
    let all = ALL_ALLOCATIONS.load(Ordering::Relaxed) - all_before;
    drop(neighbour);
    // The neighbour did allocate meanwhile, far more than this thread: a whole-process
    // count would have seen it.
    assert!(all > own + 1000, "{all} allocations in all, {own} here");
}
