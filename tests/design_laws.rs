//! Derivations: the paper's laws, hand-derived textbook laws, tracking, certificates,
//! structure detection and the JSON output's round trip.

use std::path::{Path, PathBuf};

use baclns_codegen::internal::design::{self, Law};
use baclns_codegen::internal::expr::ExprId;
use baclns_codegen::internal::report;
use baclns_codegen::internal::system::{Method, System};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(format!("{name}.toml"))
}

fn derive(name: &str) -> (System, Law) {
    let mut sys = System::from_file(example(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let law = design::derive(&mut sys).unwrap_or_else(|e| panic!("{name}: {e}"));
    (sys, law)
}

fn derive_src(src: &str) -> (System, Law) {
    let mut sys = System::from_str(src, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"));
    let law = design::derive(&mut sys).unwrap_or_else(|e| panic!("{e}"));
    (sys, law)
}

fn parse(sys: &mut System, text: &str) -> ExprId {
    sys.pool
        .parse(text)
        .unwrap_or_else(|e| panic!("{text}: {e:?}"))
}

/// The canonical-form test: both sides expanded to the sum-of-products normal form, which is
/// one node exactly when the two are equal polynomials in their atoms.
fn assert_same_normal_form(sys: &mut System, derived: ExprId, expected_text: &str) {
    let expected = parse(sys, expected_text);
    let (a, b) = (sys.pool.expand(derived), sys.pool.expand(expected));
    assert_eq!(
        a,
        b,
        "\n derived:  {}\n expected: {}",
        sys.pool.display(a),
        sys.pool.display(b)
    );
}

// ----- the BaCLNS paper's laws, as printed in the paper (section "Illustrative Examples") -----

macro_rules! paper_law {
    ($test:ident, $file:literal, $law:literal) => {
        #[test]
        fn $test() {
            let (mut sys, law) = derive($file);
            assert_eq!(law.method, Method::Baclns);
            assert_same_normal_form(&mut sys, law.control, $law);
            assert!(law.certificate.holds(), "{}", law.certificate.summary());
        }
    };
}

paper_law!(
    paper_2d_linear,
    "paper_linear_2d",
    "-a*k1*x1 - k1*k2*x1 - k1*x2 - k2*x2"
);
paper_law!(
    paper_3d_linear,
    "paper_linear_3d",
    "-a*k1*k2*x1 - b*k2*x3 - k1*k2*k3*x1 - k1*k2*x2 - k2*k3*x2 - k3*x3"
);
paper_law!(
    paper_2d_nonlinear,
    "paper_nonlinear_2d",
    "-a*k1*x1^2 - k1*k2*x1 - k1*x1^3 - k1*x2 - k2*x2"
);
paper_law!(
    paper_vaidyanathan_jerk,
    "paper_jerk",
    "-a*x1 + b*x2 + c*x3 - k1*k2*k3*x1 - k1*k2*x2 - k2*k3*x2 - k2*x3 - k3*x3 + x1^2 + x2^2"
);
paper_law!(
    paper_pendulum,
    "paper_pendulum",
    "b*x2 + g*l*m*sin(x1) - k1*k2*l^2*m*x1 - k1*l^2*m*x2 - k2*l^2*m*x2"
);
paper_law!(
    paper_van_der_pol,
    "paper_vanderpol",
    "-k1*k2*x1 - k1*x2 - k2*x2 + mu*x1^2*x2 - mu*x2 + x1"
);
// The BaCLNS README system, by the same recursion worked by hand:
// φ1 = -k1 x1, z1 = x2 + k1 x1, φ2 = -k2 z1, z2 = x3 + k2 z1,
// u = -k3 z2 - c x3 + φ̇2 with φ̇2 = -k2 (ẋ2 + k1 ẋ1) = -k2 (b x2 + x3 + k1 (a x1 + x2)).
paper_law!(
    baclns_readme_system,
    "baclns_readme",
    "-k3*(x3 + k2*x2 + k1*k2*x1) - c*x3 - k2*(b*x2 + x3 + k1*(a*x1 + x2))"
);

// ----- textbook laws derived by hand -----

#[test]
fn double_integrator_textbook_law() {
    // z1 = x1, α1 = -k1 x1, z2 = x2 + k1 x1; ż2 = u + k1 x2 must equal -k2 z2 - z1, so
    // u = -k2 (x2 + k1 x1) - x1 - k1 x2 = -(1 + k1 k2) x1 - (k1 + k2) x2.
    let (mut sys, law) = derive("double_integrator");
    assert_same_normal_form(&mut sys, law.control, "-(1 + k1*k2)*x1 - (k1 + k2)*x2");
    assert_eq!(law.certificate.exact(), Some(true));
}

#[test]
fn pendulum_textbook_law() {
    // z1 = θ, α1 = -k1 θ, z2 = ω + k1 θ.
    // ż2 = (τ - b ω - m g l sin θ)/(m l²) + k1 ω, and V̇ = z1 ż1 + z2 ż2 = -k1 z1² + z2 (z1 + ż2).
    // Choosing ż2 = -k2 z2 - z1 gives V̇ = -k1 z1² - k2 z2²:
    // τ = b ω + m g l sin θ + m l² (-k2 (ω + k1 θ) - θ - k1 ω)
    //   = b ω + m g l sin θ - m l² ((1 + k1 k2) θ + (k1 + k2) ω).
    let (mut sys, law) = derive("pendulum");
    assert_same_normal_form(
        &mut sys,
        law.control,
        "b*omega + m*g*l*sin(theta) - m*l^2*((1 + k1*k2)*theta + (k1 + k2)*omega)",
    );
    assert_eq!(law.certificate.exact(), Some(true));
}

#[test]
fn scalar_system_both_methods() {
    let src = |m: &str| {
        format!(
            "name = \"s\"\nstates = [\"x\"]\ninput = \"u\"\n[parameters]\na = 2.0\n[dynamics]\nx = \"a*x + 3*u\"\n[controller]\nmethod = \"{m}\"\n"
        )
    };
    for m in ["backstepping", "baclns"] {
        let (mut sys, law) = derive_src(&src(m));
        assert_same_normal_form(&mut sys, law.control, "(-k1*x - a*x)/3");
        assert!(
            law.certificate.holds(),
            "{m}: {}",
            law.certificate.summary()
        );
    }
}

#[test]
fn every_backstepping_example_certifies_exactly() {
    let mut seen = 0;
    for entry in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")).unwrap()
    {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let mut sys = System::from_file(&path).unwrap();
        // Every example, including the paper's, through the textbook method.
        let law = design::derive_with(&mut sys, Method::Backstepping)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            law.certificate.holds(),
            "{}: {}",
            path.display(),
            law.certificate.summary()
        );
        assert_eq!(law.certificate.exact(), Some(true), "{}", path.display());
        assert!(law.certificate.points >= 100);
        seen += 1;
    }
    assert!(seen >= 10, "expected the example systems, found {seen}");
}

// ----- tracking -----

#[test]
fn jerk_tracking_certifies_in_error_coordinates() {
    let (mut sys, law) = derive("jerk_tracking");
    assert_eq!(
        law.certificate.exact(),
        Some(true),
        "{}",
        law.certificate.summary()
    );
    assert_same_normal_form(&mut sys, law.errors[0], "x1 - 0.5*sin(t)");
    let t = sys.time;
    assert!(sys.pool.depends_on(law.control, t));
}

#[test]
fn external_reference_law_is_in_yr0_to_yr3_and_matches_the_expression_reference() {
    let (mut ext, law) = derive("jerk_external");
    let free: Vec<String> = ext
        .pool
        .free_symbols(law.control)
        .iter()
        .map(|s| ext.pool.name(*s).to_string())
        .collect();
    for k in 0..=3 {
        assert!(
            free.contains(&format!("yr{k}")),
            "law lacks yr{k}: {free:?}"
        );
    }
    assert!(!free.contains(&"t".to_string()));
    assert!(!free.contains(&"yr4".to_string()));
    // Substituting y_r = 0.5 sin t and its derivatives gives the law of jerk_tracking.
    let (tsys, tlaw) = derive("jerk_tracking");
    let tracking_text = baclns_codegen::internal::expr::print::to_string(&tsys.pool, tlaw.control);
    let derivs = ["0.5*sin(t)", "0.5*cos(t)", "-0.5*sin(t)", "-0.5*cos(t)"];
    let map: Vec<_> = derivs
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let s = ext.pool.lookup_symbol(&format!("yr{k}")).unwrap();
            (s, parse(&mut ext, d))
        })
        .collect();
    let substituted = ext.pool.substitute(law.control, &map);
    assert_same_normal_form(&mut ext, substituted, &tracking_text);
}

// ----- structure -----

#[test]
fn chain_is_found_when_states_are_out_of_order() {
    let src = "name = \"c\"\nstates = [\"x3\", \"x1\", \"x2\"]\ninput = \"u\"\n[dynamics]\nx1 = \"x1^2 + x2\"\nx2 = \"sin(x1) + x3\"\nx3 = \"x1*x2 + u\"\n";
    let (sys, law) = derive_src(src);
    let chain: Vec<&str> = law
        .chain
        .order
        .iter()
        .map(|&j| sys.states[j].name.as_str())
        .collect();
    assert_eq!(chain, ["x1", "x2", "x3"]);
    let in_order = src.replace("[\"x3\", \"x1\", \"x2\"]", "[\"x1\", \"x2\", \"x3\"]");
    let (osys, olaw) = derive_src(&in_order);
    let other = baclns_codegen::internal::expr::print::to_string(&osys.pool, olaw.control);
    let mut sys = sys;
    assert_same_normal_form(&mut sys, law.control, &other);
}

#[test]
fn vanishing_coefficient_is_a_warning_and_a_bounded_one_is_not() {
    // g_1 = x1 + 2 vanishes at x1 = -2, not at the equilibrium (the origin): a warning.
    // (g_1 = x1, zero at the origin itself, is an error: tests/systems/bad/singular_*.)
    let (_, law) = derive_src("name = \"w\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n[dynamics]\nx1 = \"(x1 + 2)*x2\"\nx2 = \"u\"\n");
    assert_eq!(law.warnings.len(), 1, "{:?}", law.warnings);
    assert!(
        law.warnings[0].contains("can vanish"),
        "{}",
        law.warnings[0]
    );
    let (_, law) = derive("varying_gain");
    assert!(law.warnings.is_empty(), "{:?}", law.warnings);
    let (_, law) = derive("pendulum");
    assert!(law.warnings.is_empty(), "{:?}", law.warnings);
}

/// The warnings of a two-state chain `x1' = g1*x2`, `x2' = u`, with `[controller]` lines.
fn g1_warnings(g1: &str, controller: &str) -> Vec<String> {
    let src = format!(
        "name = \"w\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n[parameters]\nc = 3.0\n[dynamics]\nx1 = \"({g1})*x2\"\nx2 = \"u\"\n[controller]\n{controller}\n"
    );
    derive_src(&src)
        .1
        .warnings
        .into_iter()
        .filter(|w| w.contains("can vanish"))
        .collect()
}

#[test]
fn positive_coefficients_give_no_warning() {
    for g1 in [
        "exp(x1)",
        "1 + x1^2",
        "1/(1 + x1^2)",
        "cosh(x1)",
        "c + x1^2 + x1^4",
        "exp(-x1^2)/cosh(x1)",
        "sqrt(1 + x1^2)",
    ] {
        assert_eq!(g1_warnings(g1, ""), Vec::<String>::new(), "{g1}");
    }
    // A coefficient that vanishes away from the origin still warns.
    for g1 in ["x1 + 2", "exp(x1) - 0.5", "2 + 3*sin(x1)"] {
        let w = g1_warnings(g1, "");
        assert_eq!(w.len(), 1, "{g1}: {w:?}");
        assert!(w[0].contains("g_1 = "), "{}", w[0]);
    }
}

#[test]
fn assumptions_silence_coefficients_that_cannot_vanish_under_them() {
    assert_eq!(g1_warnings("x1 + 2", "assume = [\"x1 > -2\"]").len(), 0);
    assert_eq!(
        g1_warnings("x1 + 2", "assume = [\"x1 >= -1\", \"x1 < 5\"]").len(),
        0
    );
    // x1 = -2 is allowed by `>=`: the warning stays.
    assert_eq!(g1_warnings("x1 + 2", "assume = [\"x1 >= -2\"]").len(), 1);
    // A bound on another state says nothing about x1.
    assert_eq!(g1_warnings("x1 + 2", "assume = [\"x2 > 0\"]").len(), 1);
}

#[test]
fn magnetic_levitation_coefficient_under_its_assumption() {
    // The current enters through w = i^2 > 0: g_3 = 2*sqrt(w)/L(y), L(y) = L0 + L1/(1 + y^2).
    let src = |assume: &str| {
        format!(
            "name = \"maglev\"\nstates = [\"y\", \"v\", \"w\"]\ninput = \"u\"\n[parameters]\nL0 = 0.5\nL1 = 0.2\ng = 9.81\n[dynamics]\ny = \"v\"\nv = \"g - w\"\nw = \"-w + 2*sqrt(w)/(L0 + L1/(1 + y^2))*u\"\n[controller]\n{assume}\n[simulation]\ninitial_state = [0.1, 0.0, 9.0]\n"
        )
    };
    let (sys, law) = derive_src(&src("assume = [\"w > 0\"]"));
    assert!(
        law.warnings.iter().all(|w| !w.contains("can vanish")),
        "{:?}",
        law.warnings
    );
    assert_eq!(sys.assumptions.len(), 1);
    assert_eq!(sys.assumptions[0].to_string(), "w > 0");
    let (_, law) = derive_src(&src(""));
    assert_eq!(
        law.warnings
            .iter()
            .filter(|w| w.contains("can vanish"))
            .count(),
        1,
        "{:?}",
        law.warnings
    );
}

#[test]
fn state_dependent_g1_certifies() {
    let (_, law) = derive("varying_gain");
    assert_eq!(
        law.certificate.exact(),
        Some(true),
        "{}",
        law.certificate.summary()
    );
}

#[test]
fn non_smooth_function_is_allowed_where_it_is_not_differentiated() {
    // abs appears only in the last equation's drift, which the law cancels but never differentiates.
    let (_, law) = derive_src(
        "name = \"a\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n[dynamics]\nx1 = \"x2\"\nx2 = \"abs(x1) + u\"\n",
    );
    assert!(law.certificate.holds());
}

#[test]
fn non_smooth_function_that_must_be_differentiated_is_rejected_by_name() {
    let mut sys = System::from_str(
        "name = \"a\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n[dynamics]\nx1 = \"abs(x1) + x2\"\nx2 = \"u\"\n",
        Path::new("a.toml"),
    )
    .unwrap();
    let err = design::derive(&mut sys).unwrap_err().to_string();
    assert!(err.starts_with("a.toml: dynamics.x1: "), "{err}");
    assert!(err.contains("abs is not smooth"), "{err}");
}

#[test]
fn baclns_rejects_tracking() {
    let src = std::fs::read_to_string(example("jerk_tracking"))
        .unwrap()
        .replace("gains =", "method = \"baclns\"\ngains =");
    let mut sys = System::from_str(&src, Path::new("j.toml")).unwrap();
    let err = design::derive(&mut sys).unwrap_err().to_string();
    assert!(err.starts_with("j.toml: controller.reference: "), "{err}");
}

#[test]
fn error_symbols_do_not_alias_states_named_z() {
    let (sys, law) = derive_src("name = \"zz\"\nstates = [\"z1\", \"z2\"]\ninput = \"u\"\n[dynamics]\nz1 = \"z2\"\nz2 = \"u\"\n");
    let names: Vec<&str> = law.z.iter().map(|s| sys.pool.name(*s)).collect();
    assert!(
        !names.contains(&"z1") && !names.contains(&"z2"),
        "{names:?}"
    );
    assert!(law.certificate.holds());
}

// ----- JSON output -----

#[test]
fn law_json_expressions_parse_back_to_the_same_expressions() {
    for name in [
        "pendulum",
        "jerk_tracking",
        "jerk_external",
        "paper_vanderpol",
        "varying_gain",
        "baclns_readme",
    ] {
        let (mut sys, law) = derive(name);
        let json = report::law_json(&sys, &law);
        let text = |v: &serde_json::Value| {
            v.as_str()
                .unwrap_or_else(|| panic!("{name}: {v}"))
                .to_string()
        };
        for (i, e) in json["errors"].as_array().unwrap().iter().enumerate() {
            let id = parse(&mut sys, &text(e));
            assert_eq!(id, law.errors[i], "{name}: errors[{i}] = {e}");
        }
        for (i, e) in json["virtual_controls"]
            .as_array()
            .unwrap()
            .iter()
            .enumerate()
        {
            let id = parse(&mut sys, &text(e));
            assert_eq!(id, law.virtual_controls[i], "{name}: virtual_controls[{i}]");
        }
        let law_text = text(&json["law"]);
        let (lhs, rhs) = law_text.split_once(" = ").unwrap();
        assert_eq!(lhs, sys.input.name);
        let id = parse(&mut sys, rhs);
        assert_eq!(Some(id), law.control_expanded, "{name}: law");
        assert_eq!(
            parse(&mut sys, &text(&json["lyapunov"])),
            law.lyapunov,
            "{name}"
        );
        assert_eq!(
            parse(&mut sys, &text(&json["lyapunov_derivative"])),
            law.lyapunov_derivative,
            "{name}"
        );
        assert_eq!(json["certificate"]["holds"], true, "{name}");
    }
}

// ----- where the paper's recursion fails (README "What the two methods guarantee") -----

#[test]
fn baclns_failures_are_unstable_at_the_origin_and_the_textbook_law_is_not() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/baclns_failures");
    let expect_unstable = [
        "negative_g",
        "readme_low_gains",
        "unstable_drift",
        "varying_g_small_k1",
    ];
    for name in expect_unstable {
        let path = dir.join(format!("{name}.toml"));
        let mut sys = System::from_file(&path).unwrap();
        let law = design::derive(&mut sys).unwrap();
        let lin = law
            .linearization
            .as_ref()
            .unwrap_or_else(|| panic!("{name}: no linearization"));
        assert!(
            lin.unstable_count() > 0,
            "{name}: {}",
            lin.eigenvalues_text()
        );
        assert!(
            law.warnings
                .iter()
                .any(|w| w.contains("unstable at the origin")),
            "{name}"
        );
        let good = design::derive_with(&mut sys, Method::Backstepping).unwrap();
        let lin = good.linearization.unwrap();
        assert!(
            lin.is_stable(),
            "{name} (backstepping): {}",
            lin.eigenvalues_text()
        );
        assert!(good.warnings.is_empty(), "{name}: {:?}", good.warnings);
    }
    // The first fact of the issue: x1' = 3 x1 + x2, x2' = u, k = [2, 3] gives {1, -3}.
    let mut sys = System::from_file(dir.join("unstable_drift.toml")).unwrap();
    let law = design::derive(&mut sys).unwrap();
    assert_eq!(law.linearization.unwrap().eigenvalues_text(), "{-3, 1}");
}

/// The certificate rejects a wrong law, exactly and numerically, also where the evaluation
/// cancels large terms (the residual is measured against the rounding-error scale there, so
/// this checks that scale does not swallow a real error).
#[test]
fn a_perturbed_law_fails_its_certificate() {
    let src = "name = \"c\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninput = \"u\"\n[dynamics]\nx1 = \"x2\"\nx2 = \"x3\"\nx3 = \"x1 - x2^62 + u\"\n";
    let (mut sys, mut law) = derive_src(src);
    assert!(law.certificate.holds(), "{}", law.certificate.summary());
    let wrong = parse(&mut sys, "x1/1000");
    law.control = sys.pool.add2(law.control, wrong);
    let cert = design::certificate::check(&mut sys, &mut law).unwrap();
    assert_eq!(cert.exact(), Some(false), "{}", cert.summary());
    assert!(
        cert.max_residual > design::certificate::NUMERIC_TOLERANCE,
        "{}",
        cert.summary()
    );
    assert!(!cert.holds());
}

/// A drift that overflows f64 at every random point (a product of 199 linear factors):
/// the numeric check stops after `NUMERIC_POINTS` non-finite points instead of evaluating
/// the identity at 2000 (which took 125 s at n = 3), and the exact proof still decides.
#[test]
fn identity_that_overflows_everywhere_stops_sampling_early() {
    use baclns_codegen::internal::design::certificate::NUMERIC_POINTS;
    let product: Vec<String> = (1..200).map(|k| format!("(x1+{k})")).collect();
    let src = format!(
        "name = \"product\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n\n[dynamics]\n\
         x1 = \"{}*x1 + x2\"\nx2 = \"u\"\n\n[controller]\ngains = [1.0, 1.0]\n",
        product.join("*")
    );
    let (_, law) = derive_src(&src);
    let c = &law.certificate;
    assert!(c.holds(), "{}", c.summary());
    assert_eq!(c.exact(), Some(true), "{}", c.summary());
    assert_eq!(
        (c.points, c.skipped),
        (0, NUMERIC_POINTS),
        "{}",
        c.summary()
    );
}
