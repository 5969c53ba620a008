//! Property tests on random strict-feedback systems (n = 1..6, drifts of polynomial and
//! trig/exp/tanh terms, input coefficients bounded away from zero):
//!
//! - the law is certified exactly and no coefficient is called vanishing;
//! - the generated C and Python, compiled and run, agree with the lowered program's tape
//!   and with direct evaluation of the canonical expressions;
//! - the closed loop, simulated from a small random `x0`, converges: `V = ½Σz_i²` never
//!   grows and falls by many orders of magnitude.
//!
//! The case counts are kept small so the suite stays fast; `PROPTEST_CASES=1000 cargo test
//! --release --test pipeline_props` runs many more (the variable overrides every block's count).

mod codegen_support;

use std::path::Path;

use baclns_codegen::internal::codegen::{Options, Target};
use baclns_codegen::internal::design;
use baclns_codegen::internal::program::Construction;
use baclns_codegen::internal::sim::{simulate, Integrator, SimOptions};
use baclns_codegen::internal::system::System;
use codegen_support::harness::{
    c_harness, check, gen_into, no_compile, python_harness, run, workdir, write_cases, C_FLAGS,
};
use codegen_support::have_tool;
use proptest::prelude::*;

/// A random smooth term in `x1..x_i`: a monomial, or a trig/exp/tanh factor times one.
/// With `vanishing`, every term is zero at the origin (`1 - cos(v)`, `v·exp(-v²)` instead
/// of `cos(v)`, `exp(-v²)`), so that `x = 0` is the closed loop's equilibrium.
fn term(i: usize, vanishing: bool) -> impl Strategy<Value = String> {
    let var = (1..=i).prop_map(|j| format!("x{j}"));
    let coeff = prop_oneof![
        Just("1"),
        Just("2"),
        Just("0.5"),
        Just("-1"),
        Just("-3"),
        Just("1/3")
    ];
    let power = 1u32..=3;
    let atom = prop_oneof![
        (var.clone(), power).prop_map(|(v, p)| if p == 1 { v } else { format!("{v}^{p}") }),
        var.clone().prop_map(|v| format!("sin({v})")),
        var.clone().prop_map(move |v| if vanishing {
            format!("(1 - cos({v}))")
        } else {
            format!("cos({v})")
        }),
        var.clone().prop_map(|v| format!("tanh({v})")),
        var.clone().prop_map(move |v| if vanishing {
            format!("{v}*exp(-{v}^2)")
        } else {
            format!("exp(-{v}^2)")
        }),
        (var.clone(), var).prop_map(|(a, b)| format!("{a}*{b}")),
    ];
    (coeff, atom).prop_map(|(c, a)| format!("{c}*{a}"))
}

/// A random drift `f_i`: zero to three terms.
fn drift(i: usize, vanishing: bool) -> impl Strategy<Value = String> {
    proptest::collection::vec(term(i, vanishing), 0..=3).prop_map(|ts| {
        if ts.is_empty() {
            "0".to_string()
        } else {
            ts.join(" + ")
        }
    })
}

/// A random coefficient bounded away from zero: `c + s(x1)^2` with `c > 0`, or a constant.
fn coefficient(i: usize) -> impl Strategy<Value = String> {
    let c = prop_oneof![Just("1"), Just("2"), Just("0.5"), Just("3/2")];
    let var = (1..=i).prop_map(|j| format!("x{j}"));
    prop_oneof![
        c.clone().prop_map(str::to_string),
        (c.clone(), var.clone()).prop_map(|(c, v)| format!("{c} + sin({v})^2")),
        (c.clone(), var.clone()).prop_map(|(c, v)| format!("{c} + {v}^2")),
        (c, var).prop_map(|(c, v)| format!("-({c} + cos({v})^2)")),
    ]
}

/// A random strict-feedback system file with `n` states, designed by the textbook method.
fn system(n: usize) -> impl Strategy<Value = String> {
    system_with(n, "backstepping", false)
}

/// A random strict-feedback system file with 1..=6 states and either design method.
fn any_system() -> impl Strategy<Value = String> {
    (
        1usize..=6,
        prop_oneof![Just("backstepping"), Just("baclns")],
    )
        .prop_flat_map(|(n, method)| system_with(n, method, false))
}

/// A random strict-feedback system file with `n` states, designed by `method`; with
/// `vanishing`, its drifts are zero at the origin.
fn system_with(n: usize, method: &'static str, vanishing: bool) -> impl Strategy<Value = String> {
    let rows: Vec<_> = (1..=n)
        .map(|i| (drift(i, vanishing), coefficient(i)))
        .collect();
    let gains = proptest::collection::vec(
        prop_oneof![Just(0.5f64), Just(1.0), Just(2.0), Just(3.5)],
        n,
    );
    (rows, gains).prop_map(move |(rows, gains)| {
        let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
        let mut s = format!(
            "name = \"random\"\nstates = [{}]\ninput = \"u\"\n[dynamics]\n",
            states.join(", ")
        );
        for (i, (f, g)) in rows.iter().enumerate() {
            let next = if i + 1 < n {
                format!("x{}", i + 2)
            } else {
                "u".to_string()
            };
            s.push_str(&format!("x{} = \"{f} + ({g})*{next}\"\n", i + 1));
        }
        let gains: Vec<String> = gains.iter().map(|g| format!("{g:?}")).collect();
        s.push_str(&format!(
            "[controller]\nmethod = \"{method}\"\ngains = [{}]\n",
            gains.join(", ")
        ));
        s
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_strict_feedback_systems_get_a_certified_law(src in (1usize..=5).prop_flat_map(system)) {
        let mut sys = System::from_str(&src, Path::new("random.toml")).expect("the generator writes valid files");
        let law = design::derive(&mut sys).unwrap_or_else(|e| panic!("{e}\n{src}"));
        prop_assert!(law.certificate.holds(), "{}\n{src}", law.certificate.summary());
        prop_assert_eq!(law.certificate.exact(), Some(true), "{}\n{}", law.certificate.summary(), src);
        // Every coefficient is bounded away from zero, so no warning may claim otherwise.
        prop_assert!(law.warnings.iter().all(|w| !w.contains("can vanish")), "{:?}\n{src}", law.warnings);
    }
}

/// Random cases per system in the agreement test (the compile dominates its time).
const CASES: usize = 16;

/// States and inputs of the cases lie in [-1, 1], where the random laws' terms are at most
/// a few hundred and cancel; 1e-10 relative (to max(|value|, 1)) leaves room for that
/// cancellation, while any wrong operation or operand shows up at order 1.
const AGREEMENT_TOL: f64 = 1e-10;

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn generated_c_and_python_agree_with_the_evaluator(src in any_system(), seed in any::<u64>()) {
        let test = "property";
        if no_compile(test)
            || !have_tool("gcc", &["--version"], test)
            || !have_tool("python3", &["--version"], test)
        {
            return Ok(());
        }
        let sys = codegen_support::from_source(&src, Path::new("random.toml"));
        let cases = sys.cases(CASES, seed);
        let dir = workdir(test, &sys);
        write_cases(&dir, &cases);

        gen_into(&sys, Target::C, &Options::default(), &dir);
        std::fs::write(dir.join("harness.c"), c_harness(&sys, "random.h", "double")).unwrap();
        let mut args: Vec<&str> = C_FLAGS.to_vec();
        args.extend(["-o", "harness", "harness.c", "random.c", "-lm"]);
        run(&dir, "gcc", &args);
        let out = run(&dir, dir.join("harness").to_str().unwrap(), &[]);
        check(&sys, &format!("C of\n{src}"), &out, &cases, AGREEMENT_TOL);

        gen_into(&sys, Target::Python, &Options::default(), &dir);
        std::fs::write(dir.join("harness.py"), python_harness(&sys)).unwrap();
        let out = run(&dir, "python3", &["harness.py"]);
        check(&sys, &format!("Python of\n{src}"), &out, &cases, AGREEMENT_TOL);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    #[test]
    fn the_closed_loop_converges_from_a_small_initial_state(
        (src, x0) in (1usize..=6).prop_flat_map(|n| (
            system_with(n, "backstepping", true),
            proptest::collection::vec(-0.05f64..0.05, n),
        ))
    ) {
        let mut sys = System::from_str(&src, Path::new("random.toml")).expect("the generator writes valid files");
        let law = design::derive(&mut sys).unwrap_or_else(|e| panic!("{e}\n{src}"));
        let lp = baclns_codegen::internal::law_loop(&sys, &law, Construction::Auto).unwrap();
        // The drifts vanish at 0, so x = 0 is the equilibrium and a small x0 is a small z0.
        // V̇ = -Σ k_i z_i² ≤ -2 min(k) V with min(k) ≥ 0.5, so V(30) ≤ e^{-30} V(0) ≈ 1e-13 V(0)
        // in exact arithmetic; demanding 1e-8 leaves a wide margin. Far from 0 these laws
        // are stiff (a (1 + x2²) coefficient in a five-state chain gives peaks of |u| near
        // 1e6 from |x0| = 0.16), which a fixed step would turn into a false divergence, so
        // the run is adaptive (Dopri5) with the divergence limit raised.
        let options = SimOptions {
            t_final: 30.0,
            dt: 0.05,
            integrator: Integrator::Dopri5,
            initial_state: x0.clone(),
            divergence_limit: 1e12,
            ..SimOptions::default()
        };
        let traj = simulate(&lp, &options).unwrap_or_else(|e| panic!("{e}\nx0 = {x0:?}\n{src}"));
        let v = &traj.v;
        let (v0, v_end) = (v[0], v[v.len() - 1]);
        prop_assert!(v_end <= 1e-8 * v0 + 1e-20, "V went from {v0} to {v_end}\nx0 = {x0:?}\n{src}");
        for (k, pair) in v.windows(2).enumerate() {
            prop_assert!(
                // Slack for the integrator's tolerances (rtol 1e-9, atol 1e-12).
                pair[1] <= pair[0] * (1.0 + 1e-6) + 1e-14 * v0,
                "V grew from {} to {} at t = {}\nx0 = {x0:?}\n{src}",
                pair[0],
                pair[1],
                traj.t[k + 1]
            );
        }
    }
}
