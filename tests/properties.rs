//! Property tests: random strict-feedback systems always get a certified law.
//!
//! The case count is kept small so the suite stays fast; `PROPTEST_CASES=1000 cargo test
//! --release --test properties` runs many more.

use std::path::Path;

use baclns_codegen::design;
use baclns_codegen::system::System;
use proptest::prelude::*;

/// A random smooth term in `x1..x_i`: a monomial, or a trig/exp/tanh factor times one.
fn term(i: usize) -> impl Strategy<Value = String> {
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
        var.clone().prop_map(|v| format!("cos({v})")),
        var.clone().prop_map(|v| format!("tanh({v})")),
        var.clone().prop_map(|v| format!("exp(-{v}^2)")),
        (var.clone(), var).prop_map(|(a, b)| format!("{a}*{b}")),
    ];
    (coeff, atom).prop_map(|(c, a)| format!("{c}*{a}"))
}

/// A random drift `f_i`: zero to three terms.
fn drift(i: usize) -> impl Strategy<Value = String> {
    proptest::collection::vec(term(i), 0..=3).prop_map(|ts| {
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

/// A random strict-feedback system file with `n` states.
fn system(n: usize) -> impl Strategy<Value = String> {
    let rows: Vec<_> = (1..=n).map(|i| (drift(i), coefficient(i))).collect();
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
        s.push_str(&format!("[controller]\ngains = [{}]\n", gains.join(", ")));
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
