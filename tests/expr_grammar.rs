//! One-line cases for the expression grammar: parse → canonical form → print, round trips,
//! shared ids for equal forms, syntax errors with their columns, LaTeX, and the limits.

use baclns_codegen::internal::expr::parse::{parse_spanned, MAX_DEPTH};
use baclns_codegen::internal::expr::print::{to_latex, to_string};
use baclns_codegen::internal::expr::{ExprId, Pool};

fn parse_ok(pool: &mut Pool, src: &str) -> ExprId {
    pool.parse(src)
        .unwrap_or_else(|e| panic!("{src:?} does not parse: {e}"))
}

/// Parses `src`, checks that it prints as `want`, and that the printed text parses back to
/// the same node.
fn check_print(src: &str, want: &str) {
    let mut pool = Pool::new();
    let id = parse_ok(&mut pool, src);
    let printed = to_string(&pool, id);
    assert_eq!(printed, want, "printing {src:?}");
    assert_round_trip(&mut pool, id);
}

/// The printed form of `id` parses back to `id`, and printing that again changes nothing.
fn assert_round_trip(pool: &mut Pool, id: ExprId) {
    let printed = to_string(pool, id);
    let back = parse_ok(pool, &printed);
    assert_eq!(
        back,
        id,
        "{printed:?} parses back to a different node, printed {:?}",
        to_string(pool, back)
    );
}

fn check_same(a: &str, b: &str) {
    let mut pool = Pool::new();
    let (x, y) = (parse_ok(&mut pool, a), parse_ok(&mut pool, b));
    assert_eq!(
        x,
        y,
        "{a:?} is {:?} but {b:?} is {:?}",
        to_string(&pool, x),
        to_string(&pool, y)
    );
}

fn check_error(src: &str, column: usize, message: &str) {
    let mut pool = Pool::new();
    match parse_spanned(&mut pool, src) {
        Ok(p) => panic!("{src:?} parsed as {:?}", to_string(&pool, p.id)),
        Err(e) => assert_eq!(
            (e.column, e.message.as_str()),
            (column, message),
            "error for {src:?}"
        ),
    }
}

fn check_latex(src: &str, want: &str) {
    let mut pool = Pool::new();
    let id = parse_ok(&mut pool, src);
    assert_eq!(to_latex(&pool, id), want, "LaTeX of {src:?}");
}

/// `expr_case!(name, "source" => "printed")`: parse, print, compare, and round-trip.
macro_rules! expr_case {
    ($name:ident, $src:expr => $want:expr) => {
        #[test]
        fn $name() {
            check_print($src, $want);
        }
    };
}

/// `same_case!(name, "a" == "b")`: both parse to the same id.
macro_rules! same_case {
    ($name:ident, $a:expr, $b:expr) => {
        #[test]
        fn $name() {
            check_same($a, $b);
        }
    };
}

/// `err_case!(name, "source" => column, "message")`.
macro_rules! err_case {
    ($name:ident, $src:expr => $col:expr, $msg:expr) => {
        #[test]
        fn $name() {
            check_error($src, $col, $msg);
        }
    };
}

/// `latex_case!(name, "source" => r"latex")`.
macro_rules! latex_case {
    ($name:ident, $src:expr => $want:expr) => {
        #[test]
        fn $name() {
            check_latex($src, $want);
        }
    };
}

// ----- canonical forms, printed -------------------------------------------------------------

expr_case!(canon_like_terms, "2*x + 3*x" => "5*x");
expr_case!(canon_like_factors, "x*x^2*y*x" => "x^4*y");
expr_case!(canon_constants_fold, "1 + 2*3 - 4/8" => "13/2");
expr_case!(canon_sum_order, "y + x + 1" => "x + y + 1");
expr_case!(canon_natural_order, "x10 + x2 + x1" => "x1 + x2 + x10");
expr_case!(print_subtraction, "a - b" => "a - b");
expr_case!(print_leading_positive, "-x + y" => "y - x");
expr_case!(print_all_negative, "-x - y - 1" => "-x - y - 1");
expr_case!(print_one_minus, "1 - x" => "1 - x");
expr_case!(print_neg_coefficient, "-k1*x1" => "-k1*x1");
expr_case!(print_neg_integer_coefficient, "x - 3*y*z" => "x - 3*y*z");
expr_case!(print_rational, "1/3" => "1/3");
expr_case!(print_negative_rational, "-2/6" => "-1/3");
expr_case!(print_rational_coefficient, "2*x/3" => "2/3*x");
expr_case!(print_negative_rational_coefficient, "x - 0.5*y" => "x - 1/2*y");
expr_case!(print_decimal_exact, "0.1 + 0.2" => "3/10");
expr_case!(print_quotient, "x/y" => "x/y");
expr_case!(print_grouped_denominator, "x/y/z" => "x/(y*z)");
expr_case!(print_reciprocal, "x^(-1)" => "1/x");
expr_case!(print_coefficient_in_denominator, "x/(2*y)" => "x/(2*y)");
expr_case!(print_quotient_with_coefficients, "-2*x/(3*y^2)" => "-2*x/(3*y^2)");
expr_case!(print_negative_reciprocal, "-1/x" => "-1/x");
expr_case!(print_sum_denominator, "1/(x + 1)" => "1/(x + 1)");
expr_case!(print_neg_power, "-x^2" => "-x^2");
expr_case!(print_neg_sum, "-(x + y)" => "-(x + y)");
expr_case!(print_sum_factor, "2*(x + 1)*y" => "2*y*(x + 1)");
expr_case!(print_neg_base, "(-2)^x" => "(-2)^x");
expr_case!(print_neg_symbol_base, "(-x)^(1/3)" => "(-x)^(1/3)");
expr_case!(print_sqrt, "x^(1/2)" => "sqrt(x)");
expr_case!(print_inverse_sqrt, "x^(-1/2)" => "1/sqrt(x)");
expr_case!(print_sqrt_of_product, "(a*b)^(1/2)" => "sqrt(a*b)");
expr_case!(print_sqrt_two, "2^(1/2)" => "sqrt(2)");
expr_case!(print_root_split, "2^(3/2)" => "2*sqrt(2)");
expr_case!(print_rational_exponent, "x^(3/2)" => "x^(3/2)");
expr_case!(print_neg_rational_exponent, "x^(-3/2)" => "1/x^(3/2)");
expr_case!(print_power_of_power, "(x^(1/3))^(1/2)" => "sqrt(x^(1/3))");
expr_case!(print_power_tower, "2^x^2" => "2^x^2");
expr_case!(print_power_base_power, "(2^x)^y" => "(2^x)^y");
expr_case!(print_symbolic_neg_exponent, "x^(-y)" => "1/x^y");
expr_case!(print_exponent_product, "x^(2*y)" => "x^(2*y)");
expr_case!(print_exponent_sum, "x^(y - 1)" => "x^(y - 1)");
expr_case!(print_e, "exp(1)" => "e");
expr_case!(print_e_power, "e^x" => "exp(x)");
expr_case!(print_exp_neg, "exp(-1)" => "exp(-1)");
expr_case!(print_pi, "2*pi" => "2*pi");
expr_case!(print_function_of_sum, "sin(x + y)*cos(2*t)" => "sin(x + y)*cos(2*t)");
expr_case!(print_two_args, "atan2(y, -x) + min(a, b)" => "atan2(y, -x) + min(a, b)");
expr_case!(print_odd_function, "sin(-x)" => "-sin(x)");
expr_case!(print_even_function, "cos(-2*x)" => "cos(2*x)");
expr_case!(print_zero_power, "0^(-2)" => "0^(-2)");
expr_case!(print_big_integer, "1e30" => "1000000000000000000000000000000");
expr_case!(print_pow_call, "pow(x, 3) + sqrt(y)" => "x^3 + sqrt(y)");
expr_case!(print_unary_plus, "+x - +y" => "x - y");
expr_case!(print_double_neg, "--x" => "x");
expr_case!(print_pendulum, "(tau - b*omega - m*g*l*sin(theta)) / (m*l^2)"
    => "(tau - b*omega - g*l*m*sin(theta))/(l^2*m)");
expr_case!(print_jerk, "a*x1 - b*x2 - c*x3 - x1^2 - x2^2 + u"
    => "u - x1^2 - x2^2 + a*x1 - b*x2 - c*x3");

// ----- equal forms share one id -------------------------------------------------------------

same_case!(same_square, "x*x", "x^2");
same_case!(same_commuted_sum, "y + x", "x + y");
same_case!(same_commuted_product, "y*x*2", "2*x*y");
same_case!(same_collected, "2*x - x", "x");
same_case!(same_zero_product, "0*x", "0");
same_case!(same_cancelled, "x - x + y*0", "0");
same_case!(same_power_one, "x^1", "x");
same_case!(same_power_zero, "x^0", "1");
same_case!(same_distributed_power, "(x*y)^2", "x^2*y^2");
same_case!(same_sqrt_squared, "sqrt(x)^2", "x");
same_case!(same_half, "0.5", "1/2");
same_case!(same_milli, "1e-3", "1/1000");
same_case!(same_point_five, ".5e1", "5");
same_case!(same_double_star, "x**2**3", "x^(2^3)");
same_case!(same_neg_binds_loosely, "-x^2", "-(x^2)");
same_case!(same_neg_exponent, "2^-1", "1/2");
same_case!(same_neg_exponent_chain, "x^-y^2", "x^(-(y^2))");
same_case!(same_left_assoc_sub, "a - b - c", "-c + (a - b)");
same_case!(same_left_assoc_div, "a/b/c", "a/(b*c)");
same_case!(same_e, "e", "exp(1)");
same_case!(same_pow_call, "pow(x, y)", "x^y");
same_case!(same_sqrt_call, "sqrt(x)", "x^0.5");
same_case!(same_exp_power, "exp(x)^2", "exp(2*x)");
// Merging factors can change the base, which must then merge with the other factors.
same_case!(same_merge_changes_base, "sqrt(x^2)*sqrt(x^2)*x", "x^3");
same_case!(
    same_merge_changes_base_exp,
    "exp(2)*exp(2)*exp(4)",
    "exp(8)"
);
// A power too big to fold whole still folds its rational root (found by fuzzing
// parse_expr): the printed `1e400*sqrt(1e400)` parses back to the same constant.
same_case!(
    same_half_power_of_huge_square,
    "1e400^1.5",
    "1e400*sqrt(1e400)"
);
same_case!(
    same_half_power_of_huge_square_is_1e600,
    "1e400^1.5",
    "1e600"
);
same_case!(same_nested_parens, "((((x))))", "x");
same_case!(same_whitespace, " \tx\n*  y ", "x*y");
same_case!(same_call_space, "sin (x)", "sin(x)");

// ----- syntax errors, with the column -------------------------------------------------------

err_case!(err_empty, "" => 1, "empty expression");
err_case!(err_blank, "   " => 1, "empty expression");
err_case!(err_unclosed, "(x + 1" => 1, "unbalanced parenthesis: '(' at column 1 is never closed");
err_case!(err_unclosed_inner, "sin(x + (y)" => 4, "unbalanced parenthesis: '(' at column 4 is never closed");
err_case!(err_stray_close, "x + 1)" => 6, "unexpected ')'");
err_case!(err_empty_parens, "x*()" => 4, "expected an expression, found ')'");
err_case!(err_trailing_operator, "x +" => 4, "expected an expression, found end of input");
err_case!(err_double_operator, "x * / y" => 5, "expected an expression, found '/'");
err_case!(err_bad_character, "x + $y" => 5, "unexpected character '$'");
err_case!(err_non_ascii_column, "θ + ω$" => 1, "unexpected character 'θ'");
err_case!(err_column_counts_characters, "\u{2003}x\u{a0}+ $" => 6, "unexpected character '$'");
err_case!(err_missing_operator, "2 x" => 3, "expected an operator, found 'x' (write '*' for a product)");
err_case!(err_implicit_product, "2(x)" => 2, "expected an operator, found '(' (write '*' for a product)");
err_case!(err_unknown_function, "1 + foo(x)" => 5, "unknown function 'foo'");
err_case!(err_constant_called, "pi(2)" => 1, "'pi' is a constant, not a function");
err_case!(err_function_without_call, "sin + 1" => 1, "function 'sin' needs its argument list, as in 'sin(x)'");
err_case!(err_arity_too_few, "x + atan2(y)" => 5, "function 'atan2' takes 2 arguments, found 1");
err_case!(err_arity_too_many, "sin(x, y)" => 1, "function 'sin' takes 1 argument, found 2");
err_case!(err_arity_none, "  cos()" => 3, "function 'cos' takes 1 argument, found 0");
err_case!(err_trailing_comma, "min(x,)" => 7, "expected an expression, found ')'");
err_case!(err_comma_outside_call, "(x, y)" => 3, "unexpected ','");
err_case!(err_exponent_digits, "1e + x" => 1, "malformed number '1e': the exponent has no digits");
err_case!(err_exponent_range, "x*1e1001" => 3, "number '1e1001' is out of range: its exponent must be between -1000 and 1000");
err_case!(err_lone_dot, "x + ." => 5, "unexpected character '.'");
err_case!(err_triple_star, "x *** 2" => 5, "expected an expression, found '*'");

// ----- LaTeX --------------------------------------------------------------------------------

latex_case!(latex_gain_term, "k1*x1^2" => "k_{1} x_{1}^{2}");
latex_case!(latex_greek, "-omega - sin(theta)" => r"-\omega - \sin\left(\theta\right)");
latex_case!(latex_fraction, "2*x/(3*y)" => r"\frac{2 x}{3 y}");
latex_case!(latex_negative_fraction, "-x/(y + 1)" => r"-\frac{x}{y + 1}");
latex_case!(latex_rational_coefficient, "x/2 - 1/3" => r"\frac{1}{2} x - \frac{1}{3}");
latex_case!(latex_sqrt_pi, "sqrt(2*pi)" => r"\sqrt{2 \pi}");
latex_case!(latex_exp, "exp(-x^2/2) + e" => r"e + e^{-\frac{1}{2} x^{2}}");
latex_case!(latex_paren_base, "(x + 1)^(1/3)" => r"\left(x + 1\right)^{\frac{1}{3}}");
latex_case!(latex_cdot_digit, "3*2^x" => r"3 \cdot 2^{x}");
latex_case!(latex_functions, "abs(x) + atan2(y, x) + log(z)"
    => r"\ln\left(z\right) + \left|x\right| + \operatorname{atan2}\left(y, x\right)");
latex_case!(latex_names, "theta_d*mass + x_ref" => r"x_{\mathrm{ref}} + \mathrm{mass} \theta_{d}");
latex_case!(latex_frac_of_sums, "(x + 1)/(y - 1)" => r"\frac{x + 1}{y - 1}");
latex_case!(latex_frac_cdot, "x/(3*2^y)" => r"\frac{x}{3 \cdot 2^{y}}");
latex_case!(latex_inverse_sqrt, "-1/sqrt(x1)" => r"-\frac{1}{\sqrt{x_{1}}}");

// ----- round trips on many shapes -----------------------------------------------------------

#[test]
fn round_trip_many() {
    let sources = [
        "1/3",
        "-1/3*x",
        "x - 2/3*y + 5/7",
        "-x",
        "-2*x",
        "x^(1/2)",
        "x^(-1)",
        "x^(-2)*y^(-3)*z",
        "(x*y)^(1/2)",
        "(x*y)^(-1/2)",
        "(x^2)^(1/3)",
        "(x^(-1))^(1/3)",
        "x^(y^z)",
        "(x^y)^z",
        "2^(-x)",
        "0^x",
        "0^(-x)",
        "(-2)^(-1/2)",
        "(-8)^(1/3)",
        "(-8)^(-1/3)",
        "2^(-1/2)",
        "2^5000",
        "2^(-5000)",
        "3^(1/2)*x/7",
        "exp(1)",
        "exp(2)",
        "exp(x)*exp(y)",
        "pi",
        "pi^2/6",
        "-pi*x",
        "sin(x + y)",
        "sqrt(x + 1)",
        "1/sqrt(x^2 + y^2)",
        "-(x + y)*(x - y)",
        "-(x + y)/z",
        "(a - b)^2",
        "x^(1 - y)",
        "x^(-y/2)",
        "x^(1/y)",
        "x^(-(a + b))",
        "sign(x)*abs(x) - max(x, -y)",
        "tanh(-x)^3",
        "log(exp(x)) + exp(log(x))",
        "1/(2*x)",
        "3/(2*x*y^2)",
        "-1/(x + 1)^2",
        "x*y/(z + 1)/w",
        "(x + 1)^(-1/2)",
        "-x^(1/2)",
        "-(x^(1/2))/y",
        "2^x^y",
        "x^2^(-1)",
        "x^(-1)^2",
        "(tau - b*omega - m*g*l*sin(theta)) / (m*l^2)",
        "a*x1 - b*x2 - c*x3 - x1^2 - x2^2 + u",
        "0.5*sin(t) - 6.02E23*x + 1e-300",
        "cos(x)^(-1)*sin(x)^2",
        "(1 + x)^(3/2) - (1 + x)^(1/2)",
        "atan2(-y, -x) + atan2(0, 2)",
    ];
    let mut pool = Pool::new();
    for src in sources {
        let id = parse_ok(&mut pool, src);
        assert_round_trip(&mut pool, id);
        let mut fresh = Pool::new();
        let id2 = parse_ok(&mut fresh, &to_string(&pool, id));
        assert_eq!(
            to_string(&fresh, id2),
            to_string(&pool, id),
            "printing {src:?} depends on the pool"
        );
    }
}

/// Printing never depends on the order nodes were built in (no id or hash order leaks).
#[test]
fn printing_is_independent_of_build_order() {
    let sources = [
        "b*a + c",
        "z^2 - y*x + sin(w)",
        "x3/x1 - x2",
        "k2*z2 + k1*z1 - 1/2",
        "min(q, p) + exp(r)",
    ];
    let (mut fwd, mut rev) = (Pool::new(), Pool::new());
    let a: Vec<ExprId> = sources.iter().map(|s| parse_ok(&mut fwd, s)).collect();
    // Intern the symbols of the second pool in reverse order first, so ids differ.
    for name in [
        "z2", "z1", "z", "y", "x3", "x2", "x1", "x", "w", "r", "q", "p", "k2", "k1", "c", "b", "a",
    ] {
        rev.var(name);
    }
    let mut b: Vec<ExprId> = sources
        .iter()
        .rev()
        .map(|s| parse_ok(&mut rev, s))
        .collect();
    b.reverse();
    for ((x, y), s) in a.iter().zip(&b).zip(sources) {
        assert_eq!(to_string(&fwd, *x), to_string(&rev, *y), "{s}");
        assert_eq!(to_latex(&fwd, *x), to_latex(&rev, *y), "{s}");
    }
}

#[test]
fn idents_are_reported_in_source_order() {
    let mut pool = Pool::new();
    let p = parse_spanned(&mut pool, "k1*x1 - sin(θ0)").unwrap_err();
    assert_eq!(p.column, 13);
    let p = parse_spanned(&mut pool, "k1*x1 - sin(pi*x1) + e^t").unwrap();
    let got: Vec<(&str, usize)> = p
        .idents
        .iter()
        .map(|i| (i.name.as_str(), i.column))
        .collect();
    assert_eq!(got, [("k1", 1), ("x1", 4), ("x1", 16), ("t", 24)]);
    // Columns are characters, not bytes.
    let p = parse_spanned(&mut pool, "\u{a0}ä").unwrap_err();
    assert_eq!(p.column, 2);
}

#[test]
fn display_wrapper() {
    let mut pool = Pool::new();
    let id = parse_ok(&mut pool, "x/(y*z) - 1");
    assert_eq!(format!("[{}]", pool.display(id)), "[x/(y*z) - 1]");
}

#[test]
fn huge_exponents_are_exact() {
    let mut pool = Pool::new();
    let big = parse_ok(&mut pool, "1e400");
    let printed = to_string(&pool, big);
    assert_eq!(printed.len(), 401);
    assert!(printed.starts_with("10000") && printed.bytes().skip(1).all(|b| b == b'0'));
    let tiny = parse_ok(&mut pool, "1e-1000");
    assert_eq!(to_string(&pool, tiny), format!("1/1{}", "0".repeat(1000)));
    assert_round_trip(&mut pool, tiny);
}

/// Long literals (as the printer writes huge constants) convert in near-linear time.
#[test]
fn long_number_literal() {
    let digits = "7".repeat(20_000);
    let mut pool = Pool::new();
    let id = parse_ok(&mut pool, &format!("{digits}e-3"));
    assert_eq!(to_string(&pool, id), format!("{digits}/1000"));
    assert_round_trip(&mut pool, id);
}

// ----- limits -------------------------------------------------------------------------------

fn nested_too_deeply(src: &str, column: usize) {
    check_error(
        src,
        column,
        &format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
    );
}

#[test]
fn depth_limit_accepts_256_levels() {
    let ok = format!("{}x{}", "(".repeat(MAX_DEPTH), ")".repeat(MAX_DEPTH));
    check_same(&ok, "x");
    let calls = format!("{}x{}", "sin(".repeat(MAX_DEPTH), ")".repeat(MAX_DEPTH));
    let mut pool = Pool::new();
    let id = parse_ok(&mut pool, &calls);
    assert_round_trip(&mut pool, id);
}

#[test]
fn depth_limit_parentheses() {
    nested_too_deeply(
        &format!(
            "{}x{}",
            "(".repeat(MAX_DEPTH + 1),
            ")".repeat(MAX_DEPTH + 1)
        ),
        MAX_DEPTH + 1,
    );
}

/// 100 000 nested parentheses give the depth error, not a stack overflow (this runs on
/// the default test-thread stack).
#[test]
fn depth_limit_hundred_thousand_parentheses() {
    let n = 100_000;
    nested_too_deeply(
        &format!("{}x{}", "(".repeat(n), ")".repeat(n)),
        MAX_DEPTH + 1,
    );
    nested_too_deeply(&"(".repeat(n), MAX_DEPTH + 1);
}

#[test]
fn depth_limit_unary_chain() {
    nested_too_deeply(&format!("{}x", "-".repeat(100_000)), MAX_DEPTH + 1);
    check_same(&format!("{}x", "-".repeat(MAX_DEPTH)), "x");
}

#[test]
fn depth_limit_power_chain() {
    // `x^x^...`: the 257th `^` is at column 2*257.
    nested_too_deeply(&format!("x{}", "^x".repeat(100_000)), 2 * (MAX_DEPTH + 1));
}

#[test]
fn depth_limit_calls() {
    // The 257th `sin(` starts at column 4*256 + 1.
    nested_too_deeply(
        &format!("{}x{}", "sin(".repeat(50_000), ")".repeat(50_000)),
        4 * MAX_DEPTH + 1,
    );
}

/// A long flat chain is linear: 1 MB of `x + x + ...`, and a sum of many distinct terms.
#[test]
fn big_flat_inputs_parse() {
    let n = 250_000;
    let mut src = String::with_capacity(4 * n);
    for i in 0..n {
        src.push_str(if i == 0 { "x" } else { " + x" });
    }
    let mut pool = Pool::new();
    let p = parse_spanned(&mut pool, &src).unwrap();
    assert_eq!(to_string(&pool, p.id), format!("{n}*x"));
    assert_eq!(p.idents.len(), n);
    assert_eq!(p.idents[n - 1].column, 4 * n - 3);

    let m = 20_000;
    let distinct: Vec<String> = (0..m).map(|i| format!("x{i}*y")).collect();
    let src = distinct.join(" - ");
    let id = parse_ok(&mut pool, &src);
    let printed = to_string(&pool, id);
    assert!(
        printed.starts_with("x0*y - x1*y - x2*y"),
        "{}",
        &printed[..40]
    );
    assert_round_trip(&mut pool, id);
}

// ----- random round trips -------------------------------------------------------------------

mod random {
    use super::*;
    use proptest::prelude::*;

    fn leaf() -> impl Strategy<Value = String> {
        prop_oneof![
            Just("x".to_string()),
            Just("y".to_string()),
            Just("k1".to_string()),
            Just("pi".to_string()),
            Just("e".to_string()),
            (0u32..5).prop_map(|n| n.to_string()),
            (1u32..4, 2u32..5).prop_map(|(p, q)| format!("({p}/{q})")),
            Just("0.25".to_string()),
        ]
    }

    fn expr() -> impl Strategy<Value = String> {
        leaf().prop_recursive(5, 40, 3, |inner| {
            prop_oneof![
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} + {b})")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} / ({b} + 7))")),
                (inner.clone(), -3i32..4).prop_map(|(a, k)| format!("({a})^({k})")),
                (inner.clone(), 1i32..4, 2i32..4).prop_map(|(a, p, q)| format!("({a})^(-{p}/{q})")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("(2 + {a})^({b})")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a})^({b})")),
                (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("max({a}, {b})*cos({b})")),
                inner.clone().prop_map(|a| format!("abs({a}) - log({a})")),
                inner.clone().prop_map(|a| format!("-({a})")),
                inner.clone().prop_map(|a| format!("sqrt({a})")),
                inner.clone().prop_map(|a| format!("sin({a})")),
                inner.clone().prop_map(|a| format!("exp({a})")),
                (inner.clone(), inner).prop_map(|(a, b)| format!("atan2({a}, {b})")),
            ]
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 400,
            failure_persistence: None,
            ..ProptestConfig::default()
        })]
        #[test]
        fn print_parse_round_trip(src in expr()) {
            let mut pool = Pool::new();
            let id = pool.parse(&src).unwrap();
            let printed = to_string(&pool, id);
            let back = pool.parse(&printed).unwrap();
            prop_assert_eq!(back, id, "{} printed as {}", src, printed);
            // A fresh pool (other ids, other symbol order) prints the same text.
            let mut fresh = Pool::new();
            fresh.var("y");
            let again = fresh.parse(&printed).unwrap();
            prop_assert_eq!(to_string(&fresh, again), printed);
            prop_assert_eq!(to_latex(&fresh, again), to_latex(&pool, id));
        }

        /// Derivatives and expanded forms are built by other constructors than the parser's;
        /// they must round-trip too.
        #[test]
        fn derived_forms_round_trip(src in expr()) {
            let mut pool = Pool::new();
            let id = pool.parse(&src).unwrap();
            let x = pool.symbol("x");
            let mut forms = vec![];
            if let Ok(d) = pool.diff(id, x) {
                forms.push(d);
            }
            if let Ok(e) = pool.expand_bounded(id, 200) {
                forms.push(e);
            }
            for f in forms {
                let printed = to_string(&pool, f);
                let back = pool.parse(&printed).unwrap();
                prop_assert_eq!(back, f, "{} printed as {}", src, printed);
            }
        }
    }
}

/// Powers of a root of a sum must meet in one atom: (t^2+1)^(3/2) = (t^2+1)*sqrt(t^2+1).
#[test]
fn zero_test_with_roots_of_sums() {
    let mut pool = Pool::new();
    for (a, b) in [
        ("(t^2+1)^(3/2)", "t^2*sqrt(t^2+1) + sqrt(t^2+1)"),
        ("1/sqrt(t^2+1) - t^2/(t^2+1)^(3/2)", "1/(t^2+1)^(3/2)"),
        ("sqrt(x+1)*sqrt(x+1)*y", "x*y + y"),
        ("(x^2+2)^(5/2)", "(x^2+2)^2*sqrt(x^2+2)"),
    ] {
        let (a, b) = (pool.parse(a).unwrap(), pool.parse(b).unwrap());
        assert_eq!(
            pool.equal_rational(a, b, 10_000),
            Some(true),
            "{} vs {}",
            pool.display(a),
            pool.display(b)
        );
    }
    let e = pool
        .parse("1/sqrt(t^2+1) + k1*t/sqrt(t^2+1) - k1*x2 - t^2/(t^2+1)^(3/2) - (2*(1/(2*sqrt(t^2+1)) - t^2/(2*(t^2+1)^(3/2))) - k1*(x2 - t/sqrt(t^2+1)))")
        .unwrap();
    assert_eq!(pool.is_identically_zero(e, 10_000), Some(true));
    assert_eq!(pool.decide_zero(e, 10_000).as_bool(), Some(true));
}

// ----- exponentials and huge powers ----------------------------------------------------------

expr_case!(canon_exp_product, "exp(x)*exp(y)" => "exp(x + y)");
expr_case!(canon_exp_product_with_coefficient, "2*exp(x)*y*exp(x^2)" => "2*y*exp(x + x^2)");
same_case!(same_exp_cancels, "exp(x^2)*exp(-x^2)*y", "y");
same_case!(same_e_over_e, "e*(1/e)", "1");
same_case!(same_exp_three_factors, "exp(x)*exp(2*x)*exp(-3*x)", "1");

/// Powers of rationals fold only within `FOLD_MAX_BITS`; larger ones stay symbolic (and the
/// split of a rational exponent into integer and fractional parts never panics on them).
#[test]
fn rational_powers_fold_within_a_bit_budget() {
    let mut pool = Pool::new();
    let small = parse_ok(&mut pool, "2^10 + (1/3)^2 + (-1)^(1e400 + 1)");
    assert_eq!(to_string(&pool, small), "9208/9");
    for src in ["1e1000^1000", "2^(100000.5)", "(2/3)^(-1e30)"] {
        let id = parse_ok(&mut pool, src);
        assert!(pool.as_num(id).is_none(), "{src} folded");
        assert_round_trip(&mut pool, id);
    }
    // Found by fuzzing: the reciprocal of a constant beyond the budget must still fold, or
    // the printed `p/q` of a folded quotient parses back to a different node.
    let quotient = parse_ok(&mut pool, "400^10/ 3666629^40 / 3666629^45");
    assert!(pool.as_num(quotient).is_some());
    assert_round_trip(&mut pool, quotient);
    let root = parse_ok(&mut pool, "2^(7/2)");
    assert_eq!(to_string(&pool, root), "8*sqrt(2)");
}

/// The expansion refuses powers of sums it cannot fit before allocating anything, and
/// expands moderate ones by repeated squaring.
#[test]
fn expansion_of_huge_powers_is_refused() {
    let mut pool = Pool::new();
    for src in [
        "(x + 1)^100000000000",
        "(x + 1)^1e400",
        "(x + 1)^(1e30 + 1/2)",
        "y*(x^2 + 1)^1000",
    ] {
        let id = parse_ok(&mut pool, src);
        assert!(pool.expand_bounded(id, 500).is_err(), "{src}");
    }
    let id = parse_ok(&mut pool, "(x + 1)^13");
    let e = pool.expand_bounded(id, 500).expect("14 terms fit");
    assert_eq!(pool.term_count(e), 14);
    let want = parse_ok(&mut pool, "(x + 1)^6*(x + 1)^7");
    assert_eq!(pool.expand(want), e);
}

/// Exponents beyond `u32` must not be rounded by the exact zero test: `(x+1)^(10^20)` and
/// `(x+1)^(10^20 + 1)` used to become the same power and compare equal.
#[test]
fn zero_test_does_not_round_huge_exponents() {
    let mut pool = Pool::new();
    let d = parse_ok(&mut pool, "(x + 1)^1e20 - (x + 1)^(1e20 + 1)");
    assert_ne!(pool.is_identically_zero(d, 20_000), Some(true));
    assert_eq!(pool.decide_zero(d, 20_000).as_bool(), None);
    let d = parse_ok(&mut pool, "1/(x^2 + 1)^1e20 - 1/(x^2 + 1)^(1e20 + 1)");
    assert_ne!(pool.is_identically_zero(d, 20_000), Some(true));
}

/// A product (or a positive power) is zero exactly when a factor is, decided without
/// expanding the product.
#[test]
fn zero_test_of_products_decides_factors() {
    let mut pool = Pool::new();
    let nonzero = parse_ok(&mut pool, "(x^2 + 1)^1000*(y - 1)");
    assert_eq!(pool.is_identically_zero(nonzero, 100), Some(false));
    let zero = parse_ok(&mut pool, "(x^2 + 1)^1000*((y + 1)^2 - y^2 - 2*y - 1)");
    assert_eq!(pool.is_identically_zero(zero, 100), Some(true));
}
