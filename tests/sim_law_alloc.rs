//! The compiled closed loop of a derived law allocates nothing per call: a run's
//! allocation count does not grow with its number of steps.
#![cfg(feature = "sim")]

mod common;

use std::path::Path;

use baclns_codegen::internal::design;
use baclns_codegen::internal::program::Construction;
use baclns_codegen::internal::sim::{simulate, ClosedLoop, Integrator, SimOptions};
use baclns_codegen::internal::system::System;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

#[test]
fn law_loop_calls_and_runs_do_not_allocate_per_step() {
    common::count_this_thread();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/jerk_tracking.toml");
    let mut sys = System::from_file(&path).unwrap();
    let law = design::derive(&mut sys).unwrap();
    let lp = baclns_codegen::internal::law_loop(&sys, &law, Construction::Auto).unwrap();

    let (x, mut dx, mut z) = ([0.1, -0.2, 0.3], [0.0; 3], [0.0; 3]);
    let before = common::allocations();
    let mut acc = 0.0;
    for k in 0..1000 {
        let t = k as f64 * 0.01;
        let u = lp.control(t, &x);
        lp.dynamics(t, &x, u, &mut dx);
        lp.errors(t, &x, &mut z);
        acc += u + dx[2] + z[0] + lp.reference(t);
    }
    assert!(acc.is_finite());
    assert_eq!(common::allocations() - before, 0, "calls allocated");

    let count = |t_final: f64, integrator: Integrator| {
        let options = SimOptions {
            t_final,
            integrator,
            output_every: 10,
            ..baclns_codegen::internal::run_options(&sys)
        };
        let before = common::allocations();
        let run = simulate(&lp, &options).unwrap();
        let after = common::allocations();
        assert!(run.stats.steps > 0);
        after - before
    };
    for integrator in Integrator::ALL {
        assert_eq!(
            count(0.5, integrator),
            count(5.0, integrator),
            "{integrator}"
        );
    }
}
