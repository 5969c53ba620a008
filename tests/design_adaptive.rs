//! Adaptive backstepping with tuning functions: the examples' laws, the certificate (and
//! that it can fail), the JSON fields of the interface contract, the non-adaptive contrast
//! law, and a property test over random parametric strict-feedback systems.
//!
//! The property test draws systems with n = 1..4 states and 1..3 unknowns, drifts from the
//! families of `pipeline_props.rs`, known input coefficients such as `c + sin(x1)^2`, and a
//! regulation or tracking reference; each law must be certified exactly for symbolic `θ`.
//! `PROPTEST_RNG_SEED=1` (set by `.ci/run`) fixes the draw.

use std::path::{Path, PathBuf};

use baclns_codegen::internal::design::{self, certificate};
use baclns_codegen::internal::expr::identity::Decision;
use baclns_codegen::internal::report;
use baclns_codegen::internal::system::System;
use baclns_codegen::Method;
use proptest::prelude::*;

fn examples() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/adaptive");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("examples/adaptive exists")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

fn system(src: &str) -> System {
    System::from_str(src, Path::new("sys.toml")).unwrap_or_else(|e| panic!("{e}\n{src}"))
}

/// The KKK scalar-nonlinearity example with a given adaptation gain.
fn kkk(extra: &str) -> String {
    format!(
        r#"
name = "kkk"
states = ["x1", "x2"]
input = "u"
[parameters]
theta = 1.0
[dynamics]
x1 = "x2 + theta*x1^2"
x2 = "u"
[controller]
method = "adaptive"
unknown = ["theta"]
{extra}
"#
    )
}

#[test]
fn every_example_is_certified_exactly() {
    let files = examples();
    assert!(files.len() >= 3, "three adaptive examples, found {files:?}");
    for path in files {
        let mut sys = System::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let law = design::derive(&mut sys).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(law.method, Method::Adaptive);
        assert!(law.certificate.holds(), "{}", law.certificate.summary());
        assert_eq!(
            law.certificate.exact(),
            Some(true),
            "{}: {}",
            path.display(),
            law.certificate.summary()
        );
        assert!(
            law.warnings.is_empty(),
            "{}: {:?}",
            path.display(),
            law.warnings
        );
    }
}

#[test]
fn the_kkk_law_is_the_textbook_one() {
    // KKK 1995, sec. 4.1 with φ(x1) = x1², c1 = k1, c2 = k2, Γ = γ:
    // α1 = −c1 z1 − θ̂ φ,  τ2 = φ z1 − (∂α1/∂x1) φ z2,
    // u = −z1 − c2 z2 + ∂α1/∂x1 (x2 + θ̂ φ) + ∂α1/∂θ̂ Γ τ2.
    let mut sys = system(&kkk("gains = [2.0, 3.0]\nadaptation_gains = [0.5]"));
    let law = design::derive(&mut sys).expect("derived");
    let a = law.adaptation.as_ref().expect("adaptive");
    let expected_tau = "x1^3 + (k1 + 2*theta_hat*x1)*x1^2*(x2 + k1*x1 + theta_hat*x1^2)";
    let expected_u = "-x1 - k2*(x2 + k1*x1 + theta_hat*x1^2) - (k1 + 2*theta_hat*x1)*(x2 + theta_hat*x1^2) - x1^2*gamma_theta*(x1^3 + (k1 + 2*theta_hat*x1)*x1^2*(x2 + k1*x1 + theta_hat*x1^2))";
    let tau = baclns_codegen::internal::expr::parse::parse_spanned(&mut sys.pool, expected_tau)
        .expect("parses")
        .id;
    let u = baclns_codegen::internal::expr::parse::parse_spanned(&mut sys.pool, expected_u)
        .expect("parses")
        .id;
    let p = &mut sys.pool;
    let d_tau = p.sub(a.tuning[1][0], tau);
    assert_eq!(p.decide_zero(d_tau, 20_000), Decision::Expansion);
    let d_u = p.sub(law.control, u);
    assert_eq!(p.decide_zero(d_u, 20_000), Decision::Expansion);
    let g = p.var("gamma_theta");
    let gt = p.mul2(g, tau);
    let d_up = p.sub(a.update_law[0], gt);
    assert_eq!(p.decide_zero(d_up, 20_000), Decision::Expansion);
}

#[test]
fn a_wrong_update_law_or_control_fails_the_certificate() {
    let mut sys = system(&kkk(""));
    let law = design::derive(&mut sys).expect("derived");
    // Twice the update law: the estimation-error terms no longer cancel.
    let mut bad = law.clone();
    let a = bad.adaptation.as_mut().expect("adaptive");
    let two = sys.pool.int(2);
    a.update_law[0] = sys.pool.mul2(two, a.update_law[0]);
    let c = certificate::check(&mut sys, &mut bad).expect("checked");
    assert!(!c.holds(), "{}", c.summary());
    assert_eq!(c.exact(), Some(false), "{}", c.summary());
    // The certainty-equivalence law without the tuning term ∂α1/∂θ̂ Γ τ2.
    let mut bad = law.clone();
    let tau = law.adaptation.as_ref().expect("adaptive").tuning[1][0];
    let x1 = sys.pool.var("x1");
    let g = sys.pool.var("gamma_theta");
    let x1sq = sys.pool.powi(x1, 2);
    let correction = sys.pool.mul(&[x1sq, g, tau]);
    bad.control = sys.pool.add2(law.control, correction);
    let c = certificate::check(&mut sys, &mut bad).expect("checked");
    assert!(!c.holds(), "{}", c.summary());
}

#[test]
fn json_has_the_adaptive_fields_of_the_contract() {
    let mut sys = system(&kkk("adaptation_gains = [0.5]"));
    let law = design::derive(&mut sys).expect("derived");
    let j = report::law_json(&sys, &law);
    assert_eq!(j["method"], "adaptive");
    assert_eq!(j["unknown"], serde_json::json!(["theta"]));
    assert_eq!(j["estimates"], serde_json::json!(["theta_hat"]));
    assert_eq!(
        j["adaptation_gains"],
        serde_json::json!({"gamma_theta": 0.5})
    );
    let update = j["update_law"]["theta_hat"].as_str().expect("a string");
    let lyapunov = j["lyapunov"].as_str().expect("a string");
    assert!(lyapunov.contains("theta - theta_hat"), "{lyapunov}");
    // Every expression parses back with the system-file grammar, to the same function.
    let parsed = baclns_codegen::internal::expr::parse::parse_spanned(&mut sys.pool, update)
        .expect("parses");
    let a = law.adaptation.as_ref().expect("adaptive");
    let diff = sys.pool.sub(parsed.id, a.update_law[0]);
    assert_eq!(sys.pool.decide_zero(diff, 20_000), Decision::Expansion);
    let text = report::law_text(&sys, &law);
    assert!(text.contains("d(theta_hat)/dt = "), "{text}");
    let latex = report::law_latex(&sys, &law);
    assert!(latex.contains("\\dot{"), "{latex}");
}

#[test]
fn an_unknown_in_no_equation_is_a_warning() {
    let src = kkk("")
        .replace("theta = 1.0", "theta = 1.0\nmu = 2.0")
        .replace("unknown = [\"theta\"]", "unknown = [\"theta\", \"mu\"]");
    let mut sys = system(&src);
    let law = design::derive(&mut sys).expect("derived");
    assert_eq!(
        law.warnings,
        vec![
            "the unknown mu appears in no equation of [dynamics]; its estimate mu_hat never changes"
                .to_string()
        ]
    );
    assert!(law.certificate.holds(), "{}", law.certificate.summary());
}

#[test]
fn the_same_file_gives_the_nominal_law_with_method_backstepping() {
    let mut sys = system(&kkk(""));
    let law = design::derive_with(&mut sys, Method::Backstepping).expect("derived");
    assert!(law.adaptation.is_none());
    assert!(law.certificate.holds());
    let text = report::law_text(&sys, &law);
    assert!(!text.contains("theta_hat"), "{text}");
    assert!(text.contains("theta"), "{text}");
}

#[test]
fn adaptive_without_unknowns_is_refused_when_asked_for_on_the_command_line() {
    let src = kkk("").replace("method = \"adaptive\"\nunknown = [\"theta\"]", "");
    let mut sys = system(&src);
    let err = design::derive_with(&mut sys, Method::Adaptive).expect_err("no unknowns");
    assert_eq!(
        err.to_string(),
        "sys.toml: controller.unknown: method \"adaptive\" needs at least one unknown parameter\n  hint: list the parameters estimated online in [controller] unknown"
    );
}

#[test]
fn tracking_with_an_external_reference_is_certified() {
    let src = kkk("reference = \"external\"\ngains = [1.5, 2.5]");
    let mut sys = system(&src);
    let law = design::derive(&mut sys).expect("derived");
    assert!(law.certificate.holds(), "{}", law.certificate.summary());
    assert_eq!(law.certificate.exact(), Some(true));
}

// ----- the property test -------------------------------------------------------------------

/// A random smooth term in `x1..x_i` (the families of `pipeline_props.rs`).
fn term(i: usize) -> impl Strategy<Value = String> {
    let var = (1..=i).prop_map(|j| format!("x{j}"));
    let coeff = prop_oneof![Just("1"), Just("2"), Just("0.5"), Just("-1"), Just("1/3")];
    let atom = prop_oneof![
        (var.clone(), 1u32..=3).prop_map(|(v, p)| if p == 1 { v } else { format!("{v}^{p}") }),
        var.clone().prop_map(|v| format!("sin({v})")),
        var.clone().prop_map(|v| format!("(1 - cos({v}))")),
        var.clone().prop_map(|v| format!("tanh({v})")),
        var.clone().prop_map(|v| format!("{v}*exp(-{v}^2)")),
        (var.clone(), var).prop_map(|(a, b)| format!("{a}*{b}")),
    ];
    (coeff, atom).prop_map(|(c, a)| format!("{c}*{a}"))
}

/// A known input coefficient bounded away from zero.
fn coefficient(i: usize) -> impl Strategy<Value = String> {
    let c = prop_oneof![Just("1"), Just("2"), Just("0.5")];
    let var = (1..=i).prop_map(|j| format!("x{j}"));
    prop_oneof![
        c.clone().prop_map(str::to_string),
        (c.clone(), var.clone()).prop_map(|(c, v)| format!("{c} + sin({v})^2")),
        (c, var).prop_map(|(c, v)| format!("{c} + {v}^2")),
    ]
}

/// A random parametric strict-feedback system: `n` states, `p` unknowns `th1..thp`, each
/// equation with a known drift, zero to two regressor terms `th_j*term` and a known
/// coefficient of the next state; every unknown appears somewhere.
fn parametric(n: usize, p: usize) -> impl Strategy<Value = String> {
    let rows: Vec<_> = (1..=n)
        .map(|i| {
            (
                proptest::collection::vec(term(i), 0..=2),
                proptest::collection::vec((1..=p, term(i)), 0..=2),
                coefficient(i),
            )
        })
        .collect();
    let reference = prop_oneof![Just("0"), Just("0.5*sin(t)"), Just("external")];
    let gammas = proptest::collection::vec(prop_oneof![Just(0.5f64), Just(1.0), Just(4.0)], p);
    (rows, reference, gammas, 1..=n, term(1)).prop_map(move |(rows, reference, gammas, at, t)| {
        let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
        let mut s = format!(
            "name = \"random\"\nstates = [{}]\ninput = \"u\"\n[parameters]\n",
            states.join(", ")
        );
        for j in 1..=p {
            s.push_str(&format!("th{j} = {}\n", 0.5 * j as f64));
        }
        s.push_str("[dynamics]\n");
        for (i, (drift, regress, g)) in rows.iter().enumerate() {
            let next = if i + 1 < n {
                format!("x{}", i + 2)
            } else {
                "u".to_string()
            };
            let mut terms: Vec<String> = drift.clone();
            for (j, t) in regress {
                terms.push(format!("th{j}*{t}"));
            }
            // Every unknown appears: the ones no row drew go into equation `at`.
            if i + 1 == at {
                for j in 1..=p {
                    if !rows.iter().any(|r| r.1.iter().any(|(k, _)| *k == j)) {
                        terms.push(format!("th{j}*{}", t.replace("x1", &format!("x{at}"))));
                    }
                }
            }
            terms.push(format!("({g})*{next}"));
            s.push_str(&format!("x{} = \"{}\"\n", i + 1, terms.join(" + ")));
        }
        let unknown: Vec<String> = (1..=p).map(|j| format!("\"th{j}\"")).collect();
        let gammas: Vec<String> = gammas.iter().map(|g| format!("{g:?}")).collect();
        s.push_str(&format!(
            "[controller]\nmethod = \"adaptive\"\nunknown = [{}]\nadaptation_gains = [{}]\nreference = \"{reference}\"\n",
            unknown.join(", "),
            gammas.join(", ")
        ));
        s
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_parametric_systems_are_certified_exactly(
        src in (1usize..=4, 1usize..=3).prop_flat_map(|(n, p)| parametric(n, p))
    ) {
        let mut sys = system(&src);
        let law = design::derive(&mut sys).unwrap_or_else(|e| panic!("{e}\n{src}"));
        prop_assert!(law.certificate.holds(), "{}\n{src}", law.certificate.summary());
        prop_assert_eq!(law.certificate.exact(), Some(true), "{}\n{}", law.certificate.summary(), src);
        let a = law.adaptation.as_ref().expect("adaptive");
        prop_assert_eq!(a.update_law.len(), sys.unknowns.len());
        // The law never uses the true values of the unknowns.
        for u in &sys.unknowns {
            let th = sys.parameters[u.param].sym;
            prop_assert!(!sys.pool.depends_on(law.control, th), "{src}");
            for &e in &a.update_law {
                prop_assert!(!sys.pool.depends_on(e, th), "{src}");
            }
        }
    }
}
