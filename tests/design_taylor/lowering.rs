//! The two lowerings of a law in the code generator and the simulation: the symbolic
//! program and the Taylor-mode program agree (chains n = 2..12), the cheaper one is emitted
//! and the header says why, long chains are still derived (the Taylor-mode law when the
//! symbolic recursion is stopped) and their compiled C closes the loop and converges, and a
//! certificate that skipped its exact test says so.
//!
//! The C test needs `gcc`; without it, it prints why it skipped (it fails instead when
//! `BACLNS_REQUIRE_ALL_TOOLS=1`).

use crate::chains::{sin_chain, square_chain};
use crate::codegen_support::{self, harness::run};
use crate::common::SplitMix64;
use crate::{derived, Family, BACLNS_LOWERED, SWEEP};

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use baclns_codegen::internal::codegen::{generate, Options, Target};
use baclns_codegen::internal::design::{self, backstepping, certificate, Chain, Law};
use baclns_codegen::internal::program::{
    lower_law, Construction, LawSpec, Lowered, ProgramError, Slot,
};
use baclns_codegen::internal::report;
use baclns_codegen::internal::sim::{simulate, ClosedLoop, Integrator, SimOptions};
use baclns_codegen::internal::system::{Method, System};

/// Relative agreement required between the two programs.
const TOLERANCE: f64 = 1e-10;
/// Random states per comparison.
const POINTS: usize = 50;

fn system(src: &str) -> System {
    System::from_str(src, Path::new("chain.toml")).unwrap_or_else(|e| panic!("{e}\n{src}"))
}

/// A random input vector for the control program: states in ±1, `t` in [0, 10],
/// reference values in ±1, parameters and gains within ±20 % of nominal.
fn random_inputs(input: &LawSpec, progs: &Lowered, rng: &mut SplitMix64) -> Vec<f64> {
    progs
        .control_slots
        .iter()
        .map(|slot| match *slot {
            Slot::Time => rng.uniform(0.0, 10.0),
            Slot::State(_) | Slot::Reference(_) | Slot::Input => rng.uniform(-1.0, 1.0),
            Slot::Param(i) => input.parameters[i].2 * rng.uniform(0.8, 1.2),
            Slot::Gain(i) => input.gains[i].2 * rng.uniform(0.8, 1.2),
            Slot::Estimate(_) | Slot::AdaptationGain(_) => {
                unreachable!("adaptive laws have no Taylor-mode construction")
            }
        })
        .collect()
}

fn control_value(progs: &Lowered, inputs: &[f64]) -> f64 {
    let tape = progs.control.tape();
    let mut regs = vec![0.0; tape.n_regs()];
    let mut out = [0.0];
    tape.eval(inputs, &mut regs, &mut out);
    out[0]
}

/// The symbolic and the Taylor-mode control programs of `law` agree at random states, the
/// automatic choice is the one the latency model estimates faster (then the one with fewer
/// operations), and the Taylor-mode law passes the certificate in
/// place of the symbolic one. Returns (symbolic ops, Taylor ops).
fn check_both_lowerings(sys: &mut System, law: &Law, what: &str) -> (usize, usize) {
    assert!(
        law.symbolic_skipped.is_none(),
        "{what}: the symbolic law is built"
    );
    let taylor = law.control_taylor.expect("the Taylor-mode law is built");
    let input = baclns_codegen::internal::spec(sys, law);
    let ps = lower_law(&input, Construction::Symbolic).expect("symbolic");
    let pt = lower_law(&input, Construction::Taylor).expect("taylor");
    let pa = lower_law(&input, Construction::Auto).expect("auto");
    assert_eq!(ps.control_slots, pt.control_slots, "{what}");
    let (so, to) = (ps.control.op_count().total(), pt.control.op_count().total());
    let rank = |p: &baclns_codegen::internal::program::Program| {
        (p.latency().cycles(), p.op_count().total())
    };
    let (sr, tr) = (rank(&ps.control), rank(&pt.control));
    assert_eq!(rank(&pa.control), sr.min(tr), "{what}: auto");
    assert_eq!(pa.selection.symbolic_ops, Some(so), "{what}");
    assert_eq!(pa.selection.taylor_ops, Some(to), "{what}");
    assert_eq!(pa.selection.symbolic_latency, Some(ps.control.latency()));
    assert_eq!(pa.selection.taylor_latency, Some(pt.control.latency()));
    let chosen = if tr < sr {
        Construction::Taylor
    } else {
        Construction::Symbolic
    };
    assert_eq!(pa.selection.chosen, chosen, "{what}");
    let mut rng = SplitMix64(0x5eed ^ so as u64);
    let mut points = 0;
    for _ in 0..POINTS * 20 {
        if points == POINTS {
            break;
        }
        let x = random_inputs(&input, &ps, &mut rng);
        let (s, t) = (control_value(&ps, &x), control_value(&pt, &x));
        if !s.is_finite() {
            continue;
        }
        let rel = (s - t).abs() / s.abs().max(t.abs()).max(1e-300);
        assert!(
            rel <= TOLERANCE,
            "{what}: symbolic {s:e} vs Taylor {t:e} (relative {rel:.1e}) at {x:?}"
        );
        points += 1;
    }
    assert_eq!(
        points, POINTS,
        "{what}: the law is defined at random states"
    );
    drop(input);
    // The certificate recomputes every ż_i along the closed loop with u = the Taylor-mode
    // law, so V̇ + Σ k z² ≡ 0 holds exactly when the two laws are the same function.
    let mut with_taylor = law.clone();
    with_taylor.control = taylor;
    let cert = certificate::check(sys, &mut with_taylor).expect("the certificate runs");
    assert!(cert.holds(), "{what}: {}", cert.summary());
    assert_eq!(cert.exact(), Some(true), "{what}: {}", cert.summary());
    (so, to)
}

/// Both lowerings of the family's backstepping laws for n = 2..12 (the symbolic law is built
/// up to n = 12 for these chains), and of two BaCLNS laws; the laws are derived once for the
/// binary ([`derived`]).
fn family_agrees(family: Family) {
    let name = family.name();
    for n in SWEEP {
        let what = format!("{name} chain n = {n}");
        let (mut sys, law) = derived(family, n, Method::Backstepping);
        assert!(
            law.certificate.holds(),
            "{what}: {}",
            law.certificate.summary()
        );
        let (so, to) = check_both_lowerings(&mut sys, &law, &what);
        eprintln!("{what}: symbolic {so} ops, Taylor {to} ops");
        if n >= 9 {
            assert!(to < so, "{what}: Taylor {to} ops vs symbolic {so}");
        }
    }
    // The BaCLNS recursion differentiates once: both lowerings agree there too.
    for n in BACLNS_LOWERED {
        let what = format!("{name} chain n = {n} (baclns)");
        let (mut sys, law) = derived(family, n, Method::Baclns);
        check_both_lowerings(&mut sys, &law, &what);
    }
}

#[test]
fn both_lowerings_agree_on_the_sin_chains_n_2_to_12() {
    family_agrees(Family::Sin);
}

#[test]
fn both_lowerings_agree_on_the_square_chains_n_2_to_12() {
    family_agrees(Family::Square);
}

#[test]
fn lowering_names_parse() {
    for l in Construction::ALL {
        assert_eq!(l.name().parse::<Construction>().unwrap(), l);
        assert_eq!(l.to_string(), l.name());
    }
    assert_eq!(Construction::default(), Construction::Auto);
    let err = "fast".parse::<Construction>().unwrap_err();
    assert_eq!(
        err.to_string(),
        "unknown construction `fast`, expected one of auto, symbolic, taylor"
    );
}

/// `text` with its comment lines joined: the words in order, one space apart, without the
/// comment markers, so that a header line wrapped over several lines reads as one.
fn unwrapped(text: &str) -> String {
    text.split_whitespace()
        .filter(|w| !matches!(*w, "//" | "#" | "%"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn the_header_says_which_lowering_and_why() {
    let mut sys = system(&sin_chain(10));
    let law = design::derive(&mut sys).unwrap();
    let input = baclns_codegen::internal::spec(&sys, &law);
    let progs = lower_law(&input, Construction::Auto).unwrap();
    let (so, to) = (
        progs.selection.symbolic_ops.unwrap(),
        progs.selection.taylor_ops.unwrap(),
    );
    let (sl, tl) = (
        progs.selection.symbolic_latency.unwrap(),
        progs.selection.taylor_latency.unwrap(),
    );
    assert!(tl.cycles() < sl.cycles(), "{tl:?} vs {sl:?}");
    let reason = format!(
        "taylor: {to} ops, critical path {} (~{} cycles) vs symbolic {so} ops, critical path {} (~{} cycles)",
        tl.critical_path,
        tl.cycles(),
        sl.critical_path,
        sl.cycles()
    );
    assert_eq!(progs.selection.reason(), reason);
    for target in Target::ALL {
        let files = generate(
            &lower_law(&input, Construction::Auto).unwrap(),
            &baclns_codegen::internal::header(&sys, &law),
            target,
            &Options::default(),
        )
        .unwrap();
        let with_line = files
            .iter()
            .filter(|f| unwrapped(&f.contents).contains(&format!("Lowering: {reason}")))
            .count();
        assert!(with_line >= 1, "{target}: no lowering line in {files:?}");
    }
    // Forced lowerings are emitted as asked and say so.
    for (l, ops, lat) in [
        (Construction::Symbolic, so, sl),
        (Construction::Taylor, to, tl),
    ] {
        let c = generate(
            &lower_law(&input, l).unwrap(),
            &baclns_codegen::internal::header(&sys, &law),
            Target::C,
            &Options::default(),
        )
        .unwrap();
        let line = format!(
            "Lowering: {l}: {ops} ops, critical path {} (~{} cycles) (requested)",
            lat.critical_path,
            lat.cycles()
        );
        assert!(
            c.iter().any(|f| unwrapped(&f.contents).contains(&line)),
            "{line}"
        );
    }
    // A hand-built input without a Taylor-mode law keeps the symbolic one.
    let hand = codegen_support::pendulum();
    let progs = lower_law(&hand.input(), Construction::Auto).unwrap();
    assert_eq!(progs.selection.chosen, Construction::Symbolic);
    assert!(progs
        .selection
        .reason()
        .ends_with("(no Taylor-mode law for this input)"));
    match lower_law(&hand.input(), Construction::Taylor) {
        Err(ProgramError::ConstructionUnavailable {
            construction: lowering,
            ..
        }) => {
            assert_eq!(lowering, Construction::Taylor)
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_stopped_symbolic_recursion_gives_the_taylor_law() {
    let mut sys = system(&square_chain(8));
    let chain = Chain::detect(&mut sys).unwrap();
    let stopped = backstepping::derive_bounded(&mut sys, chain.clone(), 100)
        .unwrap()
        .expect_err("100 nodes are too few for n = 8");
    assert!(stopped.nodes > 100 && stopped.step < 8, "{stopped:?}");
    let full = backstepping::derive_bounded(&mut sys, chain, usize::MAX)
        .unwrap()
        .expect("unbounded");
    assert_eq!(full.errors.len(), 8);

    // A law whose symbolic recursion was stopped: only the Taylor-mode lowering exists,
    // the header and JSON say so, and forcing the symbolic one is an error.
    let mut sys = system(&sin_chain(6));
    let mut law = design::derive(&mut sys).unwrap();
    law.control = law.control_taylor.unwrap();
    law.symbolic_skipped = Some("stopped for this test".into());
    let input = baclns_codegen::internal::spec(&sys, &law);
    let progs = lower_law(&input, Construction::Auto).unwrap();
    assert_eq!(progs.selection.chosen, Construction::Taylor);
    assert_eq!(
        progs.selection.reason(),
        format!(
            "taylor: {} ops, critical path {} (~{} cycles) (no symbolic law: stopped for this test)",
            progs.control.op_count().total(),
            progs.control.critical_path(),
            progs.control.latency().cycles()
        )
    );
    let err = lower_law(&input, Construction::Symbolic).unwrap_err();
    assert!(
        err.to_string()
            .contains("the symbolic construction of the law is not available"),
        "{err}"
    );
    drop(input);
    let json = report::law_json(&sys, &law);
    assert_eq!(json["construction"], "taylor");
    assert!(report::law_text(&sys, &law).contains("# construction: Taylor mode"));
}

#[test]
fn a_certificate_without_its_exact_test_says_so() {
    let mut sys = system(&sin_chain(4));
    let mut law = design::derive(&mut sys).unwrap();
    assert!(law.certificate.exact_skipped.is_none());
    let cert = certificate::check_with(&mut sys, &mut law, 10).unwrap();
    assert!(cert.holds(), "{}", cert.summary());
    assert_eq!(cert.exact(), None);
    let why = cert.exact_skipped.clone().expect("skipped");
    assert!(why.contains("above the limit of 10"), "{why}");
    let summary = cert.summary();
    assert!(
        summary.contains("NOT proven exactly") && summary.contains("numerical certificate only"),
        "{summary}"
    );
    assert!(!summary.contains(": proven"), "{summary}");
    law.certificate = cert;
    let json = report::law_json(&sys, &law);
    assert_eq!(json["certificate"]["numeric_only"], true);
    assert_eq!(json["certificate"]["exact"], serde_json::Value::Null);
    assert!(report::check_summary(&sys, &law).contains("numerical certificate only"));
}

// ----- n = 16: derived, simulated, compiled -------------------------------------------------

const T_FINAL: f64 = 40.0;
const DT: f64 = 0.01;

/// The initial state: every state non-zero, and small: with unit gains the textbook law of
/// the n = 16 chain amplifies the initial state about 2·10⁴ times in its transient (the
/// error coordinates weigh the states with binomial-like coefficients), so from 10⁻⁶ the
/// states peak near 0.02 and the loop stays where the chain is nearly linear; from 10⁻³
/// they peak in the thousands.
fn x0(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 1e-6 * if i % 2 == 0 { 1.0 } else { -0.5 })
        .collect()
}

/// A C program: RK4 on the generated plant closed by the generated control, from `x0`,
/// printing the final state.
fn c_closed_loop(name: &str, x0: &[f64]) -> String {
    let upper = name.to_uppercase();
    let steps = (T_FINAL / DT).round() as usize;
    let mut s = format!("#include <stdio.h>\n#include \"{name}.h\"\n\n");
    writeln!(
        s,
        "static void f(const double *x, const {name}_params_t *p, double *dx) {{\n    {name}_dynamics(x, {name}_control(x, p), p, dx);\n}}\n"
    )
    .unwrap();
    s.push_str("int main(void) {\n");
    writeln!(s, "    const {name}_params_t p = {upper}_PARAMS_DEFAULT;").unwrap();
    let init: Vec<String> = x0.iter().map(|v| format!("{v:?}")).collect();
    writeln!(s, "    double x[{upper}_N] = {{{}}};", init.join(", ")).unwrap();
    writeln!(
        s,
        "    double k1[{upper}_N], k2[{upper}_N], k3[{upper}_N], k4[{upper}_N], y[{upper}_N];"
    )
    .unwrap();
    writeln!(s, "    const double h = {DT:?};").unwrap();
    writeln!(s, "    for (int step = 0; step < {steps}; step++) {{").unwrap();
    let stage = |s: &mut String, k: &str, from: &str, c: &str| {
        writeln!(
            s,
            "        for (int i = 0; i < {upper}_N; i++) {{\n            y[i] = x[i] + {c}*h*{from}[i];\n        }}\n        f(y, &p, {k});"
        )
        .unwrap();
    };
    s.push_str("        f(x, &p, k1);\n");
    stage(&mut s, "k2", "k1", "0.5");
    stage(&mut s, "k3", "k2", "0.5");
    stage(&mut s, "k4", "k3", "1.0");
    writeln!(s, "        for (int i = 0; i < {upper}_N; i++) {{\n            x[i] += h/6.0*(k1[i] + 2.0*k2[i] + 2.0*k3[i] + k4[i]);\n        }}\n    }}").unwrap();
    writeln!(s, "    for (int i = 0; i < {upper}_N; i++) {{\n        printf(\"%.17g\\n\", x[i]);\n    }}\n    return 0;\n}}").unwrap();
    s
}

fn workdir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join(format!("baclns-taylor-{}", std::process::id()))
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn n16_chain_in_closed_loop_through_the_simulation_and_compiled_c() {
    let test = "n16_chain_in_closed_loop_through_the_simulation_and_compiled_c";
    let n = 16;
    let mut sys = system(&square_chain(n));
    let law = design::derive(&mut sys).expect("the n = 16 law");
    assert!(law.certificate.holds(), "{}", law.certificate.summary());
    eprintln!(
        "n = 16: symbolic {}; certificate: {}",
        law.symbolic_skipped.as_deref().unwrap_or("built"),
        law.certificate.summary()
    );

    // The simulation evaluates the automatic choice: the Taylor-mode program.
    let lp = baclns_codegen::internal::law_loop(&sys, &law, Construction::Auto).unwrap();
    assert_eq!(
        lp.selection().chosen,
        Construction::Taylor,
        "{:?}",
        lp.selection()
    );
    let options = SimOptions {
        t_final: T_FINAL,
        dt: DT,
        integrator: Integrator::Rk4,
        initial_state: x0(n),
        ..baclns_codegen::internal::run_options(&sys)
    };
    let run_sim = simulate(&lp, &options).expect("the simulation runs");
    let sim_final = run_sim.final_state().to_vec();
    let peak = (0..run_sim.len())
        .flat_map(|k| run_sim.state(k).to_vec())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let sim_max = sim_final.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    eprintln!("n = 16 simulation: peak |x| = {peak:.2e}, final |x| = {sim_max:.2e}");
    assert!(
        sim_max < 1e-9,
        "simulation: final |x| = {sim_max:e} (peak {peak:e})"
    );
    // The loop's control is the generated program's.
    let input = baclns_codegen::internal::spec(&sys, &law);
    let progs = lower_law(&input, Construction::Auto).unwrap();
    assert_eq!(progs.selection, *lp.selection());
    let x: Vec<f64> = x0(n);
    let mut inputs = x.clone();
    inputs.extend(input.gains.iter().map(|g| g.2));
    assert_eq!(progs.control_slots.len(), inputs.len());
    assert_eq!(control_value(&progs, &inputs), lp.control(0.0, &x));

    if std::env::var_os("BACLNS_TEST_NO_COMPILE").is_some() {
        eprintln!("SKIPPED the C part of {test}: BACLNS_TEST_NO_COMPILE is set");
        return;
    }
    if !codegen_support::have_tool("gcc", &["--version"], test) {
        return;
    }
    let files = generate(
        &lower_law(&input, Construction::Auto).unwrap(),
        &baclns_codegen::internal::header(&sys, &law),
        Target::C,
        &Options::default(),
    )
    .unwrap();
    let header = &files
        .iter()
        .find(|f| f.path.extension().is_some_and(|e| e == "h"))
        .unwrap()
        .contents;
    assert!(header.contains("// Lowering: taylor: "), "{header}");
    let dir = workdir(test);
    baclns_codegen::write_files(&dir, &files).unwrap();
    std::fs::write(dir.join("main.c"), c_closed_loop(&sys.name, &x0(n))).unwrap();
    let c_file = format!("{}.c", sys.name);
    run(
        &dir,
        "gcc",
        &[
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Wconversion",
            "-Werror",
            "-O2",
            "-o",
            "closed_loop",
            "main.c",
            &c_file,
            "-lm",
        ],
    );
    let out = run(&dir, dir.join("closed_loop").to_str().unwrap(), &[]);
    let c_final: Vec<f64> = out.lines().map(|l| l.trim().parse().unwrap()).collect();
    assert_eq!(c_final.len(), n);
    let c_max = c_final.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(c_max < 1e-9, "compiled C: final |x| = {c_max:e}");
    for (i, (c, s)) in c_final.iter().zip(&sim_final).enumerate() {
        assert!(
            (c - s).abs() <= 1e-9 * peak,
            "x{}: compiled C {c:e} vs simulation {s:e}",
            i + 1
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_taylor_program_runs_in_python_and_agrees() {
    let test = "a_taylor_program_runs_in_python_and_agrees";
    if std::env::var_os("BACLNS_TEST_NO_COMPILE").is_some() {
        eprintln!("SKIPPED {test}: BACLNS_TEST_NO_COMPILE is set");
        return;
    }
    if !codegen_support::have_tool("python3", &["--version"], test) {
        return;
    }
    let mut sys = system(&sin_chain(10));
    let law = design::derive(&mut sys).unwrap();
    let input = baclns_codegen::internal::spec(&sys, &law);
    let progs = lower_law(&input, Construction::Auto).unwrap();
    assert_eq!(progs.selection.chosen, Construction::Taylor);
    let files = generate(
        &lower_law(&input, Construction::Auto).unwrap(),
        &baclns_codegen::internal::header(&sys, &law),
        Target::Python,
        &Options::default(),
    )
    .unwrap();
    for f in &files {
        for (i, line) in f.contents.lines().enumerate() {
            assert!(
                line.chars().count() <= 79,
                "{}:{}: {} columns",
                f.path.display(),
                i + 1,
                line.chars().count()
            );
        }
    }
    let dir = workdir(test);
    baclns_codegen::write_files(&dir, &files).unwrap();
    let mut rng = SplitMix64(0x9e7);
    let states: Vec<Vec<f64>> = (0..20)
        .map(|_| (0..10).map(|_| rng.uniform(-1.0, 1.0)).collect())
        .collect();
    let mut script = format!(
        "import sys\nsys.path.insert(0, \".\")\nimport {} as m\n",
        sys.name
    );
    for x in &states {
        let xs: Vec<String> = x.iter().map(|v| format!("{v:?}")).collect();
        writeln!(
            script,
            "print(repr(m.control([{}], m.PARAMS)))",
            xs.join(", ")
        )
        .unwrap();
    }
    std::fs::write(dir.join("harness.py"), script).unwrap();
    let out = run(&dir, "python3", &["harness.py"]);
    let got: Vec<f64> = out.lines().map(|l| l.trim().parse().unwrap()).collect();
    assert_eq!(got.len(), states.len());
    for (x, g) in states.iter().zip(got) {
        let mut inputs = x.clone();
        inputs.extend(input.gains.iter().map(|k| k.2));
        let want = control_value(&progs, &inputs);
        assert!(
            (g - want).abs() <= 1e-12 * want.abs().max(1.0),
            "python {g:e} vs tape {want:e} at {x:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
