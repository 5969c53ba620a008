//! The lowering: op counts of small expressions, the shape of what it emits, the choice
//! between factored and expanded forms, and the tape against direct evaluation.

mod codegen_support;

use baclns_codegen::internal::codegen::{generate, Options, Target};
use baclns_codegen::internal::expr::{ExprId, Func, Pool, SymId};
use baclns_codegen::internal::program::{
    lower, BinOp, Construction, Form, Fun, Op, OpCount, Output, Program, ProgramError,
};
use baclns_codegen::internal::program::{lower_law, Lowered};
use codegen_support::{close, coverage, eval, pendulum, tracking};

fn syms(pool: &Pool, names: &[&str]) -> Vec<SymId> {
    names
        .iter()
        .map(|n| pool.lookup_symbol(n).unwrap())
        .collect()
}

fn ops(add_sub: usize, mul: usize, div: usize, calls: usize) -> OpCount {
    OpCount {
        add_sub,
        mul,
        div,
        calls,
    }
}

fn lower1(pool: &Pool, inputs: &[&str], e: ExprId) -> Program {
    lower(pool, &syms(pool, inputs), &[Output::from(e)]).unwrap()
}

/// Whether the program has node `op` (compared by structure).
fn has(p: &Program, f: impl Fn(&Op) -> bool) -> bool {
    p.nodes().iter().any(f)
}

#[test]
fn powers_reuse_smaller_powers() {
    let mut p = Pool::new();
    let (x, y) = (p.var("x"), p.var("y"));
    let x2 = p.powi(x, 2);
    let x3 = p.powi(x, 3);
    let x4 = p.powi(x, 4);
    let a = p.add(&[x2, y]);
    let prog = lower(
        &p,
        &syms(&p, &["x", "y"]),
        &[a.into(), x3.into(), x4.into()],
    )
    .unwrap();
    // x*x, x^2*x, x^2*x^2, and one addition
    assert_eq!(prog.op_count(), ops(1, 3, 0, 0));
    // x^2 is used three times: a temporary
    assert_eq!(prog.temps().len(), 1);
}

#[test]
fn negative_powers_divide_once() {
    let mut p = Pool::new();
    let (x, y, z, w) = (p.var("x"), p.var("y"), p.var("z"), p.var("w"));
    let inv = p.recip(x);
    assert_eq!(lower1(&p, &["x"], inv).op_count(), ops(0, 0, 1, 0));
    // x*y/(z^2*w): one multiplication above, two below, one division
    let z2 = p.powi(z, -2);
    let w1 = p.recip(w);
    let e = p.mul(&[x, y, z2, w1]);
    assert_eq!(
        lower1(&p, &["x", "y", "z", "w"], e).op_count(),
        ops(0, 3, 1, 0)
    );
    // -3/x: a constant over the denominator
    let m3 = p.int(-3);
    let e = p.mul(&[m3, inv]);
    let prog = lower1(&p, &["x"], e);
    assert_eq!(prog.op_count(), ops(0, 0, 1, 0));
    assert!(has(&prog, |o| *o == Op::Const(-3.0)));
}

#[test]
fn large_and_fractional_exponents() {
    let mut p = Pool::new();
    let x = p.var("x");
    let x16 = p.powi(x, 16);
    assert_eq!(lower1(&p, &["x"], x16).op_count(), ops(0, 4, 0, 0));
    let x17 = p.powi(x, 17);
    let prog = lower1(&p, &["x"], x17);
    assert_eq!(prog.op_count(), ops(0, 0, 0, 1));
    assert!(prog.calls(Fun::Pow));
    let s = p.sqrt(x);
    let prog = lower1(&p, &["x"], s);
    assert_eq!(prog.op_count(), ops(0, 0, 0, 1));
    assert!(prog.calls(Fun::Sqrt));
    let mh = p.frac(-1, 2);
    let e = p.pow(x, mh);
    assert_eq!(lower1(&p, &["x"], e).op_count(), ops(0, 0, 1, 1));
    let th = p.frac(3, 2);
    let e = p.pow(x, th);
    // x*sqrt(x)
    assert_eq!(lower1(&p, &["x"], e).op_count(), ops(0, 1, 0, 1));
    let third = p.frac(1, 3);
    let e = p.pow(x, third);
    let prog = lower1(&p, &["x"], e);
    assert!(prog.calls(Fun::Pow));
    assert_eq!(prog.op_count(), ops(0, 0, 0, 1));
}

#[test]
fn negative_coefficients_become_subtractions() {
    let mut p = Pool::new();
    let (a, b, c) = (p.var("a"), p.var("b"), p.var("c"));
    let two = p.int(2);
    let two_b = p.mul(&[two, b]);
    let e = p.sub(a, two_b);
    let prog = lower1(&p, &["a", "b"], e);
    assert_eq!(prog.op_count(), ops(1, 1, 0, 0));
    assert!(has(&prog, |o| matches!(o, Op::Bin(BinOp::Sub, ..))));
    assert!(!has(&prog, |o| matches!(o, Op::Neg(_))));
    assert!(!has(&prog, |o| matches!(o, Op::Const(v) if *v < 0.0)));
    // a - b - c: two subtractions; -a - b: one negation and one subtraction
    let e = {
        let t = p.sub(a, b);
        p.sub(t, c)
    };
    assert_eq!(lower1(&p, &["a", "b", "c"], e).op_count(), ops(2, 0, 0, 0));
    let na = p.neg(a);
    let e = p.sub(na, b);
    let prog = lower1(&p, &["a", "b"], e);
    assert_eq!(prog.op_count(), ops(2, 0, 0, 0));
    assert!(has(&prog, |o| matches!(o, Op::Neg(_))));
    // x - 1: the constant goes last and is subtracted
    let m1 = p.int(-1);
    let e = p.add(&[m1, a]);
    let prog = lower1(&p, &["a"], e);
    assert_eq!(prog.nodes().last(), Some(&Op::Bin(BinOp::Sub, 0, 1)));
}

#[test]
fn calls_are_computed_once_and_constants_folded() {
    let mut p = Pool::new();
    let (x, y) = (p.var("x"), p.var("y"));
    let s = p.call(Func::Sin, &[x]);
    let a = p.mul(&[s, y]);
    let b = p.add(&[s, y]);
    let e = p.add(&[a, b]);
    let prog = lower1(&p, &["x", "y"], e);
    assert_eq!(prog.op_count().calls, 1);
    // 2*pi*sqrt(2)*e*x: a single multiplication by one folded constant
    let two = p.int(2);
    let pi = p.pi();
    let r2 = p.sqrt(two);
    let ee = p.e();
    let e = p.mul(&[two, pi, r2, ee, x]);
    let prog = lower1(&p, &["x"], e);
    assert_eq!(prog.op_count(), ops(0, 1, 0, 0));
    let c = 2.0 * std::f64::consts::PI * 2f64.sqrt() * std::f64::consts::E;
    assert!(has(
        &prog,
        |o| matches!(o, Op::Const(v) if (v - c).abs() < 1e-14)
    ));
    // sin(1) + x: folded
    let one = p.one();
    let s1 = p.call(Func::Sin, &[one]);
    let e = p.add(&[s1, x]);
    assert_eq!(lower1(&p, &["x"], e).op_count(), ops(1, 0, 0, 0));
}

#[test]
fn cheaper_form_is_chosen() {
    let mut p = Pool::new();
    let (a, b, k, x, y) = (p.var("a"), p.var("b"), p.var("k"), p.var("x"), p.var("y"));
    // (a + b)^2 (2 ops) against a^2 + 2*a*b + b^2 (6 ops): factored
    let s = p.add(&[a, b]);
    let f = p.powi(s, 2);
    let a2 = p.powi(a, 2);
    let b2 = p.powi(b, 2);
    let two = p.int(2);
    let ab2 = p.mul(&[two, a, b]);
    let e = p.add(&[a2, ab2, b2]);
    let prog = lower(
        &p,
        &syms(&p, &["a", "b"]),
        &[Output {
            factored: f,
            expanded: Some(e),
        }],
    )
    .unwrap();
    let c = prog.choices()[0];
    assert_eq!(
        (c.form, c.factored_ops, c.expanded_ops),
        (Form::Factored, 2, Some(6))
    );
    assert_eq!(prog.op_count().total(), 2);
    // k*(x + y) - k*y (4 ops) against k*x (1 op): expanded
    let xy = p.add(&[x, y]);
    let kxy = p.mul(&[k, xy]);
    let ky = p.mul(&[k, y]);
    let f = p.sub(kxy, ky);
    let e = p.mul(&[k, x]);
    let prog = lower(
        &p,
        &syms(&p, &["k", "x", "y"]),
        &[Output {
            factored: f,
            expanded: Some(e),
        }],
    )
    .unwrap();
    let c = prog.choices()[0];
    assert_eq!(
        (c.form, c.factored_ops, c.expanded_ops),
        (Form::Expanded, 4, Some(1))
    );
    assert_eq!(prog.op_count().total(), 1);
}

#[test]
fn choice_accounts_for_sharing_between_outputs() {
    let mut p = Pool::new();
    let (a, b) = (p.var("a"), p.var("b"));
    // Output 1 is (a + b)^2. Output 2 is (a + b)^3 or its 10-op expansion: the factored
    // form adds only (a + b)^2*(a + b), one multiplication.
    let s = p.add(&[a, b]);
    let s2 = p.powi(s, 2);
    let s3 = p.powi(s, 3);
    let a3 = p.powi(a, 3);
    let b3 = p.powi(b, 3);
    let three = p.int(3);
    let a2 = p.powi(a, 2);
    let b2 = p.powi(b, 2);
    let t1 = p.mul(&[three, a2, b]);
    let t2 = p.mul(&[three, a, b2]);
    let e = p.add(&[a3, t1, t2, b3]);
    let prog = lower(
        &p,
        &syms(&p, &["a", "b"]),
        &[
            s2.into(),
            Output {
                factored: s3,
                expanded: Some(e),
            },
        ],
    )
    .unwrap();
    assert_eq!(prog.choices()[1].form, Form::Factored);
    assert_eq!(prog.choices()[1].factored_ops, 1);
    assert_eq!(prog.op_count().total(), 3);
}

#[test]
fn unknown_symbols_are_reported() {
    let mut p = Pool::new();
    let (x, y) = (p.var("x"), p.var("y"));
    let e = p.add(&[x, y]);
    let err = lower(&p, &syms(&p, &["x"]), &[e.into()]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "the expression mentions `y`, which is not one of its inputs"
    );

    let sys = pendulum();
    let mut input = sys.input();
    input.parameters.pop(); // forget g
    match lower_law(&input, Construction::Auto) {
        Err(ProgramError::UnknownSymbol { function, symbol }) => {
            assert_eq!((function, symbol.as_str()), ("control law", "g"));
        }
        other => panic!("expected an unknown symbol, got {other:?}"),
    }
}

#[test]
fn tape_matches_direct_evaluation() {
    for sys in [pendulum(), tracking(), coverage()] {
        let input = sys.input();
        let progs = lower_law(&input, Construction::Auto).unwrap();
        let (ct, dt) = (progs.control.tape(), progs.dynamics.tape());
        let mut cregs = vec![0.0; ct.n_regs()];
        let mut dregs = vec![0.0; dt.n_regs()];
        let mut u = [0.0];
        let mut dx = vec![0.0; sys.states.len()];
        for case in sys.cases(200, 7) {
            let cin: Vec<f64> = progs
                .control_slots
                .iter()
                .map(|s| sys.slot_value(*s, &case))
                .collect();
            let din: Vec<f64> = progs
                .dynamics_slots
                .iter()
                .map(|s| sys.slot_value(*s, &case))
                .collect();
            ct.eval(&cin, &mut cregs, &mut u);
            dt.eval(&din, &mut dregs, &mut dx);
            let (ru, rdx) = sys.reference_values(&case);
            assert!(
                close(u[0], ru, 1e-12),
                "{}: control {} vs {} at {case:?}",
                sys.name,
                u[0],
                ru
            );
            for (a, b) in dx.iter().zip(&rdx) {
                assert!(
                    close(*a, *b, 1e-12),
                    "{}: dynamics {a} vs {b} at {case:?}",
                    sys.name
                );
            }
        }
    }
}

#[test]
fn tape_matches_direct_evaluation_of_a_single_expression() {
    let mut p = Pool::new();
    let x = p.var("x");
    let x2 = p.powi(x, 2);
    let one = p.one();
    let d = p.add(&[one, x2]);
    let e = p.div(x, d);
    let s = p.symbol("x");
    let prog = lower(&p, &[s], &[e.into()]).unwrap();
    let tape = prog.tape();
    let mut regs = vec![0.0; tape.n_regs()];
    let mut out = [0.0];
    for i in 0..100 {
        let v = -3.0 + 0.06 * f64::from(i);
        tape.eval(&[v], &mut regs, &mut out);
        assert!(close(out[0], eval(&p, e, &[(s, v)]), 1e-15));
    }
}

#[test]
fn printed_code_has_the_counted_operations() {
    // The op count is exactly the operators and calls of the body: every temporary is
    // computed once and every other node appears once.
    for sys in [pendulum(), tracking(), coverage()] {
        let progs = lower_law(&sys.input(), Construction::Auto).unwrap();
        for prog in [&progs.control, &progs.dynamics] {
            let mut uses = vec![0usize; prog.len()];
            for op in prog.nodes() {
                for o in op.operands() {
                    uses[o] += 1;
                }
            }
            for &o in prog.outputs() {
                uses[o] += 1;
            }
            for (i, op) in prog.nodes().iter().enumerate() {
                if !op.is_leaf() {
                    assert!(uses[i] >= 1, "dead node");
                    if uses[i] > 1 {
                        assert!(
                            prog.temp_of(i).is_some(),
                            "shared node {i} is not a temporary"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn generation_is_deterministic() {
    for t in Target::ALL {
        let a = generate(
            &pendulum().lowered(),
            &pendulum().header(),
            t,
            &Options::default(),
        )
        .unwrap();
        let b = generate(
            &pendulum().lowered(),
            &pendulum().header(),
            t,
            &Options::default(),
        )
        .unwrap();
        assert_eq!(a, b, "{t}");
        let a = generate(
            &coverage().lowered(),
            &coverage().header(),
            t,
            &Options::default(),
        )
        .unwrap();
        let b = generate(
            &coverage().lowered(),
            &coverage().header(),
            t,
            &Options::default(),
        )
        .unwrap();
        assert_eq!(a, b, "{t}");
    }
}

#[test]
fn options_a_target_lacks_are_errors() {
    let sys = pendulum();
    let f32 = Options {
        float: baclns_codegen::internal::codegen::Float::F32,
        ..Default::default()
    };
    for t in [Target::Python, Target::Matlab, Target::Ros2] {
        let e = generate(&sys.lowered(), &sys.header(), t, &f32).unwrap_err();
        assert!(e.to_string().contains("single precision"), "{e}");
    }
    let single = Options {
        single_file: true,
        ..Default::default()
    };
    let e = generate(&sys.lowered(), &sys.header(), Target::Ros2, &single).unwrap_err();
    assert!(e.to_string().contains("a folder of files"), "{e}");
}

#[test]
fn templates_can_be_overridden() {
    let dir = std::env::temp_dir().join(format!("baclns-templates-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("python")).unwrap();
    std::fs::write(
        dir.join("python/NAME.py.tera"),
        "# custom {{ n }} {{ control.body.ops }}\n",
    )
    .unwrap();
    let opts = Options {
        templates_dir: Some(dir.clone()),
        ..Default::default()
    };
    let files = generate(
        &pendulum().lowered(),
        &pendulum().header(),
        Target::Python,
        &opts,
    )
    .unwrap();
    assert_eq!(
        files[0].contents,
        "# custom 2 Total ops: 16 (5 add/sub, 10 mul, 0 div, 1 call)\n"
    );
    // A template error names the template.
    std::fs::write(dir.join("python/NAME.py.tera"), "{{ no_such_variable }}\n").unwrap();
    let e = generate(
        &pendulum().lowered(),
        &pendulum().header(),
        Target::Python,
        &opts,
    )
    .unwrap_err();
    assert!(e.to_string().contains("python/NAME.py.tera"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
    let missing = Options {
        templates_dir: Some(dir),
        ..Default::default()
    };
    assert!(generate(
        &pendulum().lowered(),
        &pendulum().header(),
        Target::Python,
        &missing
    )
    .is_err());
}

#[test]
fn single_file_modes() {
    let sys = pendulum();
    let single = Options {
        single_file: true,
        ..Default::default()
    };
    let c = generate(&sys.lowered(), &sys.header(), Target::C, &single).unwrap();
    assert_eq!(c.len(), 1);
    assert!(c[0]
        .contents
        .contains("static inline double pendulum_control("));
    let m = generate(&sys.lowered(), &sys.header(), Target::Matlab, &single).unwrap();
    assert_eq!(m.len(), 1);
    for f in [
        "pendulum_control.m",
        "pendulum_dynamics.m",
        "pendulum_params.m",
    ] {
        assert!(m[0].contents.contains(&format!("% ==== {f} ====")), "{f}");
    }
    let files = generate(
        &sys.lowered(),
        &sys.header(),
        Target::C,
        &Options::default(),
    )
    .unwrap();
    let paths: Vec<_> = files
        .iter()
        .map(|f| f.path.to_str().unwrap().to_string())
        .collect();
    assert_eq!(paths, ["pendulum.c", "pendulum.h"]);
}

#[test]
fn every_file_opens_with_the_preamble() {
    for sys in [pendulum(), tracking()] {
        for t in Target::ALL {
            for f in generate(&sys.lowered(), &sys.header(), t, &Options::default()).unwrap() {
                let head: String = f.contents.lines().take(5).collect::<Vec<_>>().join("\n");
                let marker = format!(
                    "@generated by baclns-codegen from tests/systems/{}.toml",
                    sys.name
                );
                assert!(head.contains(&marker), "{t} {}: {head}", f.path.display());
                assert!(
                    head.contains("— do not edit"),
                    "{t} {}: {head}",
                    f.path.display()
                );
                assert!(
                    f.contents.contains("Method: backstepping"),
                    "{}",
                    f.path.display()
                );
                assert!(f.contents.contains("Law: "), "{}", f.path.display());
            }
        }
    }
}

/// A constant the design's exact arithmetic makes beyond f64 (`10^400`) or that rounds to
/// 0 (`10^-400`) is refused by `lower_law`, naming the function and the key, never lowered
/// to `inf` or `0` (issue #12: hostile input must not reach generated code).
#[test]
fn non_finite_and_vanishing_constants_are_refused() {
    use baclns_codegen::internal::expr::Rational;

    let ten_to = |k: i32| -> Rational {
        let big = num_traits::pow(num_bigint::BigInt::from(10), k.unsigned_abs() as usize);
        if k >= 0 {
            Rational::from_integer(big)
        } else {
            Rational::new(num_bigint::BigInt::from(1), big)
        }
    };
    for (k, function, key, problem) in [
        (400, "control law", "dynamics", "is not a finite f64"),
        (
            -400,
            "control law",
            "dynamics",
            "is not 0 but rounds to 0 in f64",
        ),
    ] {
        let mut sys = pendulum();
        let theta = sys.pool.var("theta");
        let c = sys.pool.num(ten_to(k));
        let term = sys.pool.mul(&[c, theta]);
        sys.control = sys.pool.add(&[sys.control, term]);
        sys.control_expanded = None;
        sys.control_taylor = None;
        match lower_law(&sys.input(), Construction::Auto) {
            Err(ProgramError::Constant {
                function: f,
                key: kk,
                problem: p,
                ..
            }) => assert_eq!((f.as_str(), kk.as_str(), p), (function, key, problem)),
            other => panic!("10^{k}: {other:?}"),
        }
    }
    // In the plant, the key is the equation's.
    let mut sys = pendulum();
    let omega = sys.pool.var("omega");
    let c = sys.pool.num(ten_to(400));
    let term = sys.pool.mul(&[c, omega]);
    sys.dynamics[1] = sys.pool.add(&[sys.dynamics[1], term]);
    sys.dynamics_expanded = Vec::new();
    match lower_law(&sys.input(), Construction::Auto) {
        Err(e @ ProgramError::Constant { .. }) => assert_eq!(
            e.to_string(),
            "the plant dynamics needs the constant inf, which is not a finite f64"
        ),
        other => panic!("{other:?}"),
    }
    let ProgramError::Constant { key, .. } =
        lower_law(&sys.input(), Construction::Auto).unwrap_err()
    else {
        unreachable!()
    };
    assert_eq!(key, "dynamics.omega");
}

/// No `Lowered` program of an example system or of the test systems holds a constant that
/// is not a finite f64.
#[test]
fn no_lowered_program_holds_a_non_finite_constant() {
    use baclns_codegen::internal::Derived;
    let mut lowered: Vec<(String, Lowered)> = [pendulum(), tracking(), coverage()]
        .into_iter()
        .map(|s| (s.name.clone(), s.lowered()))
        .collect();
    let mut files: Vec<_> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for f in &files {
        let d = Derived::load(f, None).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        for c in Construction::ALL {
            if let Ok(l) = d.lower(c) {
                lowered.push((d.sys.name.clone(), l));
            }
        }
    }
    for (system, l) in &lowered {
        for (name, p) in [
            ("control", &l.control),
            ("dynamics", &l.dynamics),
            ("errors", &l.errors),
            ("reference", &l.reference),
        ] {
            assert!(
                p.nodes()
                    .iter()
                    .all(|op| !matches!(op, Op::Const(c) if !c.is_finite())),
                "{system}: {name}"
            );
        }
    }
}

/// Tera has no recursion limit: an override that includes itself, or a macro that calls
/// itself, is refused before rendering instead of overflowing the stack.
#[test]
fn recursive_template_overrides_are_refused() {
    let dir = std::env::temp_dir().join(format!("baclns-templates-rec-{}", std::process::id()));
    for (name, text, cycle) in [
        (
            "python/NAME.py.tera",
            "{% include \"python/NAME.py.tera\" %}\n",
            "python/NAME.py.tera -> python/NAME.py.tera",
        ),
        (
            "common/macros.tera",
            "{% macro lines(items, indent) -%}{{ self::lines(items=items, indent=indent) }}{%- endmacro lines %}\n{% macro comments(items, indent, prefix) -%}{%- endmacro comments %}\n{% macro preamble(lines, prefix) -%}{%- endmacro preamble %}\n{% macro body_head(f, indent, prefix) -%}{%- endmacro body_head %}\n",
            "common/macros.tera::lines -> common/macros.tera::lines",
        ),
    ] {
        let _ = std::fs::remove_dir_all(&dir);
        let file = dir.join(name);
        std::fs::create_dir_all(file.parent().unwrap()).unwrap();
        std::fs::write(&file, text).unwrap();
        let opts = Options {
            templates_dir: Some(dir.clone()),
            ..Default::default()
        };
        let err = generate(&pendulum().lowered(), &pendulum().header(), Target::Python, &opts)
            .unwrap_err()
            .to_string();
        assert!(err.contains(cycle), "{err}");
        assert!(err.contains("call each other without end"), "{err}");
    }
    // The embedded templates pass the same check.
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for t in Target::ALL {
        let opts = Options {
            templates_dir: Some(dir.clone()),
            ..Default::default()
        };
        generate(&pendulum().lowered(), &pendulum().header(), t, &opts).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn long_sums_and_products_are_balanced_trees() {
    let mut p = Pool::new();
    let names = ["a", "b", "c", "d", "e", "f", "g", "h"];
    let vars: Vec<ExprId> = names.iter().map(|n| p.var(n)).collect();
    // 8 terms: 7 operations however they are grouped, but 3 levels, not 7.
    let sum = p.add(&vars);
    let prog = lower1(&p, &names, sum);
    assert_eq!(prog.op_count(), ops(7, 0, 0, 0));
    assert_eq!(prog.critical_path(), 3);
    let product = p.mul(&vars);
    let prog = lower1(&p, &names, product);
    assert_eq!(prog.op_count(), ops(0, 7, 0, 0));
    assert_eq!(prog.critical_path(), 3);
    // Subtracted terms stay subtractions: a + b + c + d - e - f - g - h is
    // (a + b + c + d) - (e + f + g + h), still 7 operations and 3 levels.
    let neg: Vec<ExprId> = vars[4..].iter().map(|&v| p.neg(v)).collect();
    let mixed = p.add(&[&vars[..4], &neg[..]].concat());
    let prog = lower1(&p, &names, mixed);
    assert_eq!(prog.op_count(), ops(7, 0, 0, 0));
    assert_eq!(prog.critical_path(), 3);
    assert!(!has(&prog, |o| matches!(o, Op::Neg(_))));
    // A term that is ready late (a call) is added last, to the sum of the others.
    let s = p.call(Func::Sin, &[vars[0]]);
    let late = p.add(&[s, vars[1], vars[2], vars[3]]);
    let prog = lower1(&p, &names[..4], late);
    assert_eq!(prog.critical_path(), 3);
    let root = prog.outputs()[0];
    match prog.node(root) {
        Op::Bin(BinOp::Add, l, r) => {
            let call = |i: usize| matches!(prog.node(i), Op::Call1(..));
            assert!(call(l) || call(r), "{:?}", prog.nodes());
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_lowering_is_deterministic_and_the_latency_figures_hold() {
    let mut p = Pool::new();
    let names = ["a", "b", "c", "d", "e"];
    let vars: Vec<ExprId> = names.iter().map(|n| p.var(n)).collect();
    let s = p.call(Func::Sin, &[vars[0]]);
    let prod = p.mul(&[vars[1], vars[2], s]);
    let e = p.add(&[prod, vars[3], vars[4]]);
    let a = lower1(&p, &names, e);
    let b = lower1(&p, &names, e);
    assert_eq!(a.nodes(), b.nodes());
    let l = a.latency();
    // sin (40) then two multiplications and one addition at most (4 each) on the path.
    assert!(l.path_cycles <= 40 + 3 * 4, "{l:?}");
    assert_eq!(l.cycles(), l.path_cycles.max(l.work_cycles));
    assert!(l.critical_path <= a.op_count().total());
}
