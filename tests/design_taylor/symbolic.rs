//! The Taylor-mode lowering (`design::taylor`) against the symbolic recursions: the same law,
//! checked numerically at random points and exactly by the identity test, for the examples,
//! two chain families up to n = 12, every smooth function of the grammar, and (through the
//! certificate) chains too long for the symbolic law.

use crate::chains::{sin_chain, square_chain};
use crate::common::SplitMix64;
use crate::{derived, Family, BACLNS_LOWERED, SWEEP};
use std::path::{Path, PathBuf};

use baclns_codegen::internal::design::taylor::{self, Series, Source, TaylorFlow, TaylorLaw};
use baclns_codegen::internal::design::{self, backstepping, baclns, certificate, Chain, Law};
use baclns_codegen::internal::expr::identity::Decision;
use baclns_codegen::internal::expr::{ExprId, Pool};
use baclns_codegen::internal::system::{Method, Reference, System};
use baclns_codegen::Error;

/// Relative agreement required between the two lowerings at a random point.
const TOLERANCE: f64 = 1e-10;
/// Random points per comparison.
const POINTS: usize = 50;

/// Random values of every symbol: states in ±1, `t` in [0, 10], reference components in ±1,
/// parameters and gains within ±20 % of nominal.
fn random_env(sys: &System, rng: &mut SplitMix64) -> Vec<f64> {
    let mut env = vec![f64::NAN; sys.pool.symbol_count()];
    for s in &sys.states {
        env[s.sym.index()] = rng.uniform(-1.0, 1.0);
    }
    env[sys.time.index()] = rng.uniform(0.0, 10.0);
    for p in sys.parameters.iter().chain(&sys.gains) {
        env[p.sym.index()] = p.value * rng.uniform(0.8, 1.2);
    }
    if let Reference::External { yr } = &sys.reference {
        for s in yr {
            env[s.index()] = rng.uniform(-1.0, 1.0);
        }
    }
    env
}

/// How the equality of the two lowerings is checked beyond the random points.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Exact {
    /// Proven by `Pool::decide_zero` (expansion or the modular test).
    Proven,
    /// Numeric only: the identity test reads `b^(1/2)`-type powers and `b^e` with a varying
    /// exponent as free atoms, without `(b^(1/2))^2 = b` or `b^e·b^-1 = b^(e-1)` across
    /// sums, so it cannot relate the two lowerings' different groupings (it cannot even
    /// certify the symbolic law itself for `sqrt` in a differentiated drift).
    NumericOnly,
}

/// Checks that each pair `(symbolic, taylor)` agrees to [`TOLERANCE`] (relative) at
/// [`POINTS`] random points where the symbolic value is finite, and (unless `exact` says
/// otherwise) exactly by the identity test; returns the largest relative difference seen.
fn assert_same(sys: &mut System, pairs: &[(ExprId, ExprId)], exact: Exact, what: &str) -> f64 {
    let roots: Vec<ExprId> = pairs.iter().flat_map(|&(a, b)| [a, b]).collect();
    let tape = sys.pool.tape(&roots);
    let mut rng = SplitMix64(0x7a71_0e5e_ed00 ^ roots.len() as u64);
    let mut slots = Vec::new();
    let (mut points, mut worst) = (0, 0.0f64);
    for _ in 0..POINTS * 20 {
        if points == POINTS {
            break;
        }
        let env = random_env(sys, &mut rng);
        let v = tape.eval(&env, &mut slots);
        if v.chunks(2).any(|p| !p[0].is_finite()) {
            continue; // outside the symbolic law's domain
        }
        for (i, p) in v.chunks(2).enumerate() {
            let (s, t) = (p[0], p[1]);
            let rel = (s - t).abs() / s.abs().max(t.abs()).max(1e-300);
            assert!(
                rel <= TOLERANCE || s == t,
                "{what}, pair {i}: symbolic {s:e} vs Taylor {t:e} (relative {rel:.2e}) at {env:?}"
            );
            worst = worst.max(if s == t { 0.0 } else { rel });
        }
        points += 1;
    }
    assert!(
        points >= POINTS,
        "{what}: only {points} points where the law is defined"
    );
    if exact == Exact::NumericOnly {
        return worst;
    }
    for (i, &(a, b)) in pairs.iter().enumerate() {
        let d = sys.pool.sub(a, b);
        let decision = sys.pool.decide_zero(d, 2000);
        assert!(
            matches!(decision, Decision::Expansion | Decision::Modular),
            "{what}, pair {i}: the identity test did not prove the lowerings equal ({decision:?})"
        );
    }
    worst
}

/// Compares a symbolic law with its Taylor lowering: control, errors and virtual controls.
fn assert_law_same(sys: &mut System, law: &Law, t: &TaylorLaw, exact: Exact, what: &str) -> f64 {
    assert_eq!(law.errors.len(), t.errors.len(), "{what}: error count");
    assert_eq!(
        law.virtual_controls.len(),
        t.virtual_controls.len(),
        "{what}: virtual count"
    );
    let mut pairs = vec![(law.control, t.control)];
    pairs.extend(law.errors.iter().copied().zip(t.errors.iter().copied()));
    pairs.extend(
        law.virtual_controls
            .iter()
            .copied()
            .zip(t.virtual_controls.iter().copied()),
    );
    let u = sys.input.sym;
    assert!(
        !sys.pool.depends_on(t.control, u),
        "{what}: the Taylor law mentions the input"
    );
    assert_same(sys, &pairs, exact, what)
}

fn taylor_law(
    sys: &mut System,
    chain: &Chain,
    method: Method,
) -> baclns_codegen::Result<TaylorLaw> {
    match method {
        Method::Backstepping => taylor::backstepping_errors_and_virtuals(sys, chain),
        Method::Baclns => taylor::baclns_errors_and_virtuals(sys, chain),
        Method::Adaptive => unreachable!("adaptive laws have no Taylor-mode construction"),
    }
}

fn system(src: &str) -> System {
    System::from_str(src, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}\n{src}"))
}

/// The symbolic recursion (without normal form and certificate) and the Taylor lowering of
/// the same chain, compared.
fn compare_src(src: &str, method: Method, what: &str) -> f64 {
    compare_src_with(src, method, Exact::Proven, what)
}

/// [`compare_src`] with an explicit [`Exact`].
fn compare_src_with(src: &str, method: Method, exact: Exact, what: &str) -> f64 {
    let mut sys = system(src);
    let chain = Chain::detect(&mut sys).unwrap_or_else(|e| panic!("{what}: {e}"));
    let law = match method {
        Method::Backstepping => backstepping::derive(&mut sys, chain.clone()),
        Method::Baclns => baclns::derive(&mut sys, chain.clone()),
        Method::Adaptive => unreachable!("adaptive laws have no Taylor-mode construction"),
    }
    .unwrap_or_else(|e| panic!("{what}: {e}"));
    let t = taylor_law(&mut sys, &chain, method).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_law_same(&mut sys, &law, &t, exact, what)
}

fn example_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut files = Vec::new();
    for dir in [root.clone(), root.join("baclns_failures")] {
        for entry in std::fs::read_dir(&dir).expect("examples directory") {
            let path = entry.expect("directory entry").path();
            if path.extension().is_some_and(|e| e == "toml") {
                files.push(path);
            }
        }
    }
    files.sort();
    assert!(files.len() >= 10, "the examples are found");
    files
}

// ----- the examples ---------------------------------------------------------------------------

#[test]
fn examples_agree_with_the_symbolic_laws_for_both_methods() {
    for path in example_files() {
        // The methods with a Taylor-mode construction (adaptive laws are symbolic only).
        for method in [Method::Backstepping, Method::Baclns] {
            let what = format!("{} ({})", path.display(), method.name());
            let mut sys = System::from_file(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
            let derived = design::derive_with(&mut sys, method);
            let chain = Chain::detect(&mut sys).unwrap_or_else(|e| panic!("{what}: {e}"));
            let t = taylor_law(&mut sys, &chain, method);
            match (derived, t) {
                (Ok(law), Ok(t)) => {
                    assert_law_same(&mut sys, &law, &t, Exact::Proven, &what);
                }
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{what}: same error"),
                (a, b) => panic!("{what}: symbolic {:?} vs Taylor {:?}", a.err(), b.err()),
            }
        }
    }
}

// ----- the two chain families -----------------------------------------------------------------

/// The chain's law, derived once for the binary ([`derived`]), against its Taylor lowering.
fn compare_derived(family: Family, n: usize, method: Method, what: &str) -> f64 {
    let (mut sys, law) = derived(family, n, method);
    let t = taylor_law(&mut sys, &law.chain, method).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_law_same(&mut sys, &law, &t, Exact::Proven, what)
}

/// The family's backstepping and BaCLNS laws for n = 2..12: those the lowering checks use
/// too from [`derived`], the other BaCLNS laws by the recursion alone.
fn family_agrees(family: Family) {
    let name = family.name();
    for n in SWEEP {
        let worst = compare_derived(
            family,
            n,
            Method::Backstepping,
            &format!("{name} chain n = {n}"),
        );
        eprintln!("{name} chain n = {n}: max relative difference {worst:.1e}");
        let what = format!("{name} chain n = {n} (baclns)");
        if BACLNS_LOWERED.contains(&n) {
            compare_derived(family, n, Method::Baclns, &what);
        } else {
            compare_src(&family.source(n), Method::Baclns, &what);
        }
    }
}

#[test]
fn sin_chains_agree_for_n_2_to_12() {
    family_agrees(Family::Sin);
}

#[test]
fn square_chains_agree_for_n_2_to_12() {
    family_agrees(Family::Square);
}

#[test]
fn one_state_systems_agree() {
    for (f, reference) in [("x1^2 + u", "0"), ("sin(x1) + (2 + cos(x1))*u", "sin(t)")] {
        let src = format!(
            "name = \"one\"\nstates = [\"x1\"]\ninput = \"u\"\n[dynamics]\nx1 = \"{f}\"\n[controller]\nreference = \"{reference}\"\n"
        );
        compare_src(&src, Method::Backstepping, &format!("one state, {f}"));
        if reference == "0" {
            compare_src(&src, Method::Baclns, &format!("one state, {f} (baclns)"));
        }
    }
}

// ----- every smooth function, time-varying drift and both kinds of reference ------------------

/// A three-state chain with the given drifts and coefficients (`f1, g1, f2, g2, f3, g3`).
fn three_state(eqs: [&str; 3], params: &str, reference: &str) -> String {
    format!(
        "name = \"fns\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninput = \"u\"\n[parameters]\n{params}\n[dynamics]\nx1 = \"{}\"\nx2 = \"{}\"\nx3 = \"{}\"\n[controller]\ngains = [1.5, 2.0, 2.5]\nreference = \"{reference}\"\n",
        eqs[0], eqs[1], eqs[2]
    )
}

#[test]
fn every_smooth_function_agrees() {
    use Exact::{NumericOnly, Proven};
    let cases: &[([&str; 3], &str, Exact)] = &[
        (
            ["tan(x1/3) + x2", "tanh(x1 - x2) + x3", "x1*x2 + u"],
            "0",
            Proven,
        ),
        (
            ["atan(x1) + (2 + sinh(x1))*x2", "cosh(x2)/3 + x3", "u"],
            "0",
            Proven,
        ),
        (
            [
                "exp(-x1) + x2",
                "log(2 + x1^2) + (1 + x1^2)*x3",
                "sqrt(2 + x2^2) + u",
            ],
            "0",
            Proven,
        ),
        (
            ["pow(2 + x1^2, p) + x2", "x3", "x1^(-2) + x3^5 + u"],
            "0",
            Proven,
        ),
        (
            ["(2 + x1^2)^-2 + x2", "x2^3 + exp(x1)*x3", "u"],
            "0",
            Proven,
        ),
        (
            ["atan2(x1, 2 + x1^2) + x2", "atan2(1 + x2^2, x1) + x3", "u"],
            "0",
            Proven,
        ),
        (
            [
                "sin(x1)*cos(x1) + x2",
                "sin(t)*x2 + (2 + cos(t))*x3",
                "t*x1 + u",
            ],
            "0",
            Proven,
        ),
        (
            ["x1^7 + (1 + x1^4)*x2", "x2^6 - x1^3 + x3", "x3^2*x1 + u"],
            "0",
            Proven,
        ),
        (["-x1 + x2", "x3", "u"], "0.5*sin(t)", Proven),
        (
            ["sin(x1) + x2", "x2^2 + exp(x1)*x3", "u"],
            "exp(-t)*cos(2*t) + atan(t)",
            Proven,
        ),
        (["sin(x1) + x2", "x2^2 + x3", "u"], "external", Proven),
        (
            ["x1*p + (2 + sin(t))*x2", "x3", "abs(x1) + u"],
            "external",
            Proven,
        ),
        // Non-integer powers (sqrt, asin, acos) and a varying exponent: numeric only.
        (
            ["asin(x1/2) + x2", "acos(x2/3)*x1 + x3", "u"],
            "0",
            NumericOnly,
        ),
        (
            ["sqrt(2 + x1^2) + x2", "(2 + x1^2)^(3/2) + x3", "u"],
            "0",
            NumericOnly,
        ),
        (["x2", "(3 + sin(x1))^x2 + x3", "u"], "0", NumericOnly),
        (["x2", "x3", "u"], "sqrt(1 + t^2)", NumericOnly),
    ];
    for (eqs, reference, exact) in cases {
        let src = three_state(*eqs, "p = 0.7", reference);
        let what = format!("{eqs:?}, reference {reference}");
        let worst = compare_src_with(&src, Method::Backstepping, *exact, &what);
        eprintln!("{what}: max relative difference {worst:.1e}");
        if *reference == "0" {
            compare_src_with(&src, Method::Baclns, *exact, &format!("{what} (baclns)"));
        }
    }
}

#[test]
fn non_smooth_functions_are_rejected_like_the_symbolic_design() {
    for eqs in [
        ["abs(x1) + x2", "x3", "u"],
        ["x2", "max(x1, x2) + x3", "u"],
        ["sign(x1) + x2", "x3", "u"],
        ["x2", "min(x2, 0)*x1 + x3", "u"],
    ] {
        let src = three_state(eqs, "p = 1", "0");
        // The methods with a Taylor-mode construction (adaptive laws are symbolic only).
        for method in [Method::Backstepping, Method::Baclns] {
            let mut sys = system(&src);
            let chain = Chain::detect(&mut sys).expect("a chain");
            let symbolic = match method {
                Method::Backstepping => backstepping::derive(&mut sys, chain.clone()).map(|_| ()),
                Method::Baclns => baclns::derive(&mut sys, chain.clone()).map(|_| ()),
                Method::Adaptive => unreachable!("not among the methods of this test"),
            };
            let t = taylor_law(&mut sys, &chain, method).map(|_| ());
            match (symbolic, t) {
                (Err(a), Err(b)) => {
                    assert!(matches!(b, Error::Invalid { .. }), "{eqs:?}: {b}");
                    assert_eq!(a.to_string(), b.to_string(), "{eqs:?}");
                }
                (Ok(()), Ok(())) => {}
                (a, b) => panic!(
                    "{eqs:?} ({}): symbolic {a:?} vs Taylor {b:?}",
                    method.name()
                ),
            }
        }
    }
    // abs in the last drift is never differentiated: both lowerings accept it.
    compare_src(
        &three_state(["x2", "x3", "abs(x1) + u"], "p = 1", "0"),
        Method::Backstepping,
        "abs in f3",
    );
}

#[test]
fn baclns_rejects_tracking() {
    let mut sys = system(&three_state(["x2", "x3", "u"], "p = 1", "sin(t)"));
    let chain = Chain::detect(&mut sys).expect("a chain");
    let err = taylor::baclns_control(&mut sys, &chain).expect_err("tracking is rejected");
    assert!(
        err.to_string().contains("only regulates to the origin"),
        "{err}"
    );
}

// ----- the certificate, and chains too long for the symbolic law -------------------------------

/// A [`Law`] holding the Taylor lowering, for the certificate check.
fn taylor_as_law(sys: &mut System, method: Method) -> Law {
    let chain = Chain::detect(sys).expect("a chain");
    let t = taylor_law(sys, &chain, method).expect("the Taylor lowering");
    let z = (1..=sys.n())
        .map(|i| sys.pool.symbol(&format!("z{i}")))
        .collect();
    let zero = sys.pool.zero();
    Law {
        method,
        warnings: Vec::new(),
        chain,
        errors: t.errors,
        virtual_controls: t.virtual_controls,
        control: t.control,
        control_expanded: None,
        z,
        lyapunov: zero,
        lyapunov_derivative: zero,
        certificate: Default::default(),
        reference_derivatives: Vec::new(),
        linearization: None,
        certificate_ms: 0.0,
        control_taylor: None,
        symbolic_skipped: None,
        dynamics_expanded: Vec::new(),
        adaptation: None,
    }
}

#[test]
fn taylor_laws_pass_the_certificate() {
    let mut cases: Vec<(String, Method)> = Vec::new();
    for n in [2, 5, 8] {
        cases.push((sin_chain(n), Method::Backstepping));
        cases.push((square_chain(n), Method::Backstepping));
        cases.push((sin_chain(n), Method::Baclns));
    }
    cases.push((
        three_state(["sin(x1) + x2", "x2^2 + x3", "u"], "p = 1", "external"),
        Method::Backstepping,
    ));
    cases.push((
        three_state(["x1^3 + x2", "(1 + t^2)*x3", "u"], "p = 1", "sin(t)"),
        Method::Backstepping,
    ));
    for (src, method) in cases {
        let mut sys = system(&src);
        let mut law = taylor_as_law(&mut sys, method);
        let cert = certificate::check(&mut sys, &mut law).expect("the certificate check runs");
        assert!(cert.holds(), "{}: {}", sys.name, cert.summary());
        assert!(
            matches!(cert.decision, Decision::Expansion | Decision::Modular),
            "{}: {}",
            sys.name,
            cert.summary()
        );
    }
}

#[test]
fn long_chains_are_feasible_and_certified() {
    // n = 32 costs seconds in an unoptimized build; it is in the benchmark, and here with
    // `--release`.
    let ns: &[usize] = if cfg!(debug_assertions) {
        &[16]
    } else {
        &[16, 32]
    };
    for &n in ns {
        for src in [sin_chain(n), square_chain(n)] {
            let mut sys = system(&src);
            let mut law = taylor_as_law(&mut sys, Method::Backstepping);
            let size = sys.pool.dag_size(&[law.control]);
            assert!(size < 400 * n * n * n / 8, "n = {n}: {size} nodes");
            let cert = certificate::check(&mut sys, &mut law).expect("the certificate check runs");
            assert!(cert.holds(), "n = {n}: {}", cert.summary());
            assert_eq!(
                cert.decision,
                Decision::Modular,
                "n = {n}: {}",
                cert.summary()
            );
        }
    }
}

#[test]
fn dag_growth_is_at_most_cubic() {
    for family in [sin_chain as fn(usize) -> String, square_chain] {
        let size = |n: usize| {
            let mut sys = system(&family(n));
            let chain = Chain::detect(&mut sys).expect("a chain");
            let u = taylor::backstepping_control(&mut sys, &chain).expect("the Taylor law");
            sys.pool.dag_size(&[u])
        };
        let (s8, s16) = (size(8), size(16));
        assert!(
            s16 <= 12 * s8,
            "DAG of u: {s8} nodes at n = 8, {s16} at n = 16"
        );
    }
}

// ----- the evaluator on its own ------------------------------------------------------------------

/// The series of `e(t)` along `t` equals its Taylor coefficients, checked against finite
/// differences-free closed forms at a few points.
#[test]
fn series_of_functions_of_time_have_the_right_coefficients() {
    let mut pool = Pool::new();
    let t = pool.symbol("t");
    /// The closed form of coefficient `k` at time `t`.
    type ClosedForm = fn(f64, usize) -> f64;
    let cases: &[(&str, ClosedForm)] = &[
        // exp(t): e^t / k!
        ("exp(t)", |t, k| t.exp() / factorial(k)),
        // 1/(1 - t) = Σ τ^k / (1 - t)^(k+1)
        ("1/(1 - t)", |t, k| 1.0 / (1.0 - t).powi(k as i32 + 1)),
        // (1 + t)^(1/2): binomial coefficients
        ("sqrt(1 + t)", |t, k| {
            binomial(0.5, k) * (1.0 + t).powf(0.5 - k as f64)
        }),
        // log(1 + t): (-1)^(k+1) / (k (1 + t)^k)
        ("log(1 + t)", |t, k| {
            if k == 0 {
                (1.0 + t).ln()
            } else {
                (-1f64).powi(k as i32 + 1) / (k as f64 * (1.0 + t).powi(k as i32))
            }
        }),
        // sin(t): sin^(k)(t) / k!
        ("sin(t)", |t, k| {
            (t + k as f64 * std::f64::consts::FRAC_PI_2).sin() / factorial(k)
        }),
        // t^5
        ("t^5", |t, k| {
            if k <= 5 {
                binomial(5.0, k) * t.powi(5 - k as i32)
            } else {
                0.0
            }
        }),
    ];
    let mut flow = TaylorFlow::new(&mut pool);
    flow.set_source(t, Source::Time);
    for (text, exact) in cases {
        let e = pool.parse(text).expect("parses");
        let s: Series = flow.series(&mut pool, e, 7).expect("smooth");
        assert_eq!(s.order(), 7);
        for tv in [0.1, 0.3, -0.4] {
            let mut env = vec![f64::NAN; pool.symbol_count()];
            env[t.index()] = tv;
            for k in 0..=7 {
                let got = pool.eval(s.coeff(k), &env);
                let want = exact(tv, k);
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "{text}[{k}] at t = {tv}: {got} vs {want}"
                );
            }
        }
    }
}

fn factorial(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

fn binomial(r: f64, k: usize) -> f64 {
    (0..k).map(|i| (r - i as f64) / (i as f64 + 1.0)).product()
}

#[test]
fn the_last_state_has_no_derivative() {
    let mut sys = system(&sin_chain(3));
    let chain = Chain::detect(&mut sys).expect("a chain");
    let mut flow = TaylorFlow::for_chain(&mut sys, &chain);
    let x3 = sys.pool.var("x3");
    let x1 = sys.pool.var("x1");
    assert!(flow.series(&mut sys.pool, x3, 0).is_ok());
    assert!(matches!(
        flow.series(&mut sys.pool, x3, 1),
        Err(taylor::SeriesError::Unavailable { order: 1, .. })
    ));
    // x1 to order 2 needs x2 to order 1 and x3 to order 0 only; order 3 would need ẋ3.
    assert!(flow.series(&mut sys.pool, x1, 2).is_ok());
    assert!(flow.series(&mut sys.pool, x1, 3).is_err());
}

#[test]
fn external_reference_coefficients_are_exact_beyond_20_factorial() {
    let n = 24;
    let mut src = sin_chain(n);
    src.push_str("[controller]\nreference = \"external\"\n");
    let mut sys = system(&src);
    let chain = Chain::detect(&mut sys).expect("a chain");
    let mut flow = TaylorFlow::for_chain(&mut sys, &chain);
    let yr0 = sys.pool.var("yr0");
    let s = flow.series(&mut sys.pool, yr0, n).expect("yr0 to order n");
    let mut env = vec![f64::NAN; sys.pool.symbol_count()];
    let Reference::External { yr } = &sys.reference else {
        panic!("external")
    };
    for s in yr {
        env[s.index()] = 1.0;
    }
    for k in 0..=n {
        let got = sys.pool.eval(s.coeff(k), &env);
        let want = 1.0 / factorial(k);
        assert!(
            (got - want).abs() <= 1e-15 * want,
            "coefficient {k}: {got} vs {want}"
        );
    }
    assert!(
        flow.series(&mut sys.pool, yr0, n + 1).is_err(),
        "yr_{} does not exist",
        n + 1
    );
}

#[test]
fn chains_listed_out_of_order_agree() {
    let src = "name = \"shuffled\"\nstates = [\"c\", \"a\", \"b\"]\ninput = \"u\"\n[parameters]\nm = 2.0\n[dynamics]\na = \"sin(a) + (2 + cos(a))*b\"\nb = \"a*b + c/m\"\nc = \"exp(a)*u - b^3\"\n[controller]\nreference = \"cos(t)\"\n";
    compare_src(src, Method::Backstepping, "shuffled states");
}

#[test]
fn series_arithmetic_matches_the_series_of_the_expression() {
    let mut pool = Pool::new();
    let t = pool.symbol("t");
    let mut flow = TaylorFlow::new(&mut pool);
    flow.set_source(t, Source::Time);
    let order = 6;
    let a = pool.parse("exp(t)*sin(t)").expect("parses");
    let b = pool.parse("2 + t^2 + cos(t)").expect("parses");
    let (sa, sb) = (
        flow.series(&mut pool, a, order).unwrap(),
        flow.series(&mut pool, b, order).unwrap(),
    );
    let checks: Vec<(&str, Series)> = vec![
        ("exp(t)*sin(t) + 2 + t^2 + cos(t)", sa.add(&mut pool, &sb)),
        ("exp(t)*sin(t) - (2 + t^2 + cos(t))", sa.sub(&mut pool, &sb)),
        ("exp(t)*sin(t) * (2 + t^2 + cos(t))", sa.mul(&mut pool, &sb)),
        ("exp(t)*sin(t) / (2 + t^2 + cos(t))", sa.div(&mut pool, &sb)),
        ("-3*exp(t)*sin(t)", {
            let c = pool.int(3);
            sa.scale(&mut pool, c).neg(&mut pool)
        }),
    ];
    for (text, got) in checks {
        let e = pool.parse(text).expect("parses");
        let want = flow.series(&mut pool, e, order).unwrap();
        // The derivative shifts coefficients: d/dt of the same expression, one order lower.
        let d = got.derivative(&mut pool);
        assert_eq!(d.order(), order - 1);
        for tv in [0.2, -0.7] {
            let mut env = vec![f64::NAN; pool.symbol_count()];
            env[t.index()] = tv;
            for k in 0..=order {
                let (g, w) = (
                    pool.eval(got.coeff(k), &env),
                    pool.eval(want.coeff(k), &env),
                );
                assert!(
                    (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                    "{text}[{k}] at {tv}: {g} vs {w}"
                );
            }
            for k in 0..order {
                let (g, w) = (
                    pool.eval(d.coeff(k), &env),
                    (k as f64 + 1.0) * pool.eval(want.coeff(k + 1), &env),
                );
                assert!(
                    (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                    "d/dt {text}[{k}] at {tv}: {g} vs {w}"
                );
            }
        }
        let diff = pool.sub(got.coeff(order), want.coeff(order));
        assert!(
            pool.decide_zero(diff, 2000).as_bool() == Some(true),
            "{text}: coefficient {order} not proven equal"
        );
    }
}
