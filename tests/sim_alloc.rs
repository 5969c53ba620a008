//! The integration loops allocate nothing per step: a run's allocation count does not
//! grow with its number of steps.
#![cfg(feature = "sim")]

mod sim_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use baclns_codegen::internal::sim::{simulate, Integrator, SimOptions};

/// Counts allocations (and reallocations) made through the global allocator.
struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted: only the test's own thread counts, so
    /// that the test harness's threads (which allocate when they print or wait) do not.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count_one() {
    if COUNTED.try_with(|c| c.get()).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(integrator: Integrator, t_final: f64, output_every: usize) -> usize {
    let sys = sim_support::triple_integrator_tracking();
    let options = SimOptions {
        t_final,
        dt: 0.001,
        integrator,
        output_every,
        initial_state: vec![1.0, 0.0, 0.0],
        ..SimOptions::default()
    };
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let run = simulate(&sys, &options).unwrap();
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(run.stats.steps > 0);
    after - before
}

// One test only: the counter is global, and tests in one binary run in parallel.
#[test]
fn allocation_count_does_not_depend_on_the_run_length() {
    COUNTED.with(|c| c.set(true));
    for integrator in Integrator::ALL {
        for every in [1, 7] {
            let short = allocations(integrator, 1.0, every);
            let long = allocations(integrator, 20.0, every);
            assert_eq!(short, long, "{integrator}, output_every = {every}");
            assert!(short <= 20, "{integrator}: {short} allocations");
        }
    }
}
