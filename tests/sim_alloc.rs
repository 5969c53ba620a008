//! The integration loops allocate nothing per step: a run's allocation count does not
//! grow with its number of steps.
#![cfg(feature = "sim")]

mod common;
mod sim_support;

use baclns_codegen::internal::sim::{simulate, Integrator, SimOptions};

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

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
    let before = common::allocations();
    let run = simulate(&sys, &options).unwrap();
    let after = common::allocations();
    assert!(run.stats.steps > 0);
    after - before
}

#[test]
fn allocation_count_does_not_depend_on_the_run_length() {
    common::count_this_thread();
    for integrator in Integrator::ALL {
        for every in [1, 7] {
            let short = allocations(integrator, 1.0, every);
            let long = allocations(integrator, 20.0, every);
            assert_eq!(short, long, "{integrator}, output_every = {every}");
            assert!(short <= 20, "{integrator}: {short} allocations");
        }
    }
}
