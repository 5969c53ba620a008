//! Validation of system files: one test per rule of `system-file.md`, each asserting the
//! exact rendered message, and the spec's example files loading into the expected model.

use std::path::{Path, PathBuf};

use baclns_codegen::internal::expr::parse::parse;
use baclns_codegen::internal::expr::Rational;
use baclns_codegen::internal::system::{Integrator, Method, Reference, System};

/// A valid two-state system the error tests edit.
const BASE: &str = r#"name = "s"
states = ["x1", "x2"]
input = "u"

[parameters]
a = 1.0

[dynamics]
x1 = "x2"
x2 = "a*x1 + u"
"#;

/// `BASE` with `from` replaced by `to` (which must occur).
fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "BASE does not contain {from:?}");
    BASE.replacen(from, to, 1)
}

/// `BASE` followed by `extra`.
fn with(extra: &str) -> String {
    format!("{BASE}\n{extra}")
}

fn load(src: &str) -> System {
    System::from_str(src, Path::new("sys.toml"))
        .unwrap_or_else(|e| panic!("expected a valid system, got:\n{e}"))
}

/// The rendered error of `src`, as the CLI prints it.
fn err(src: &str) -> String {
    match System::from_str(src, Path::new("sys.toml")) {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e.to_string(),
    }
}

fn systems_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/systems")
}

fn rat(p: i64, q: i64) -> Rational {
    Rational::new(p.into(), q.into())
}

// ----- reading the file ---------------------------------------------------------------------

#[test]
fn unreadable_file() {
    let e = System::from_file("no/such/sys.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("no/such/sys.toml: cannot read the file: "),
        "{e}"
    );
}

#[test]
fn non_utf8_file() {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("non_utf8.toml");
    std::fs::write(&path, b"name = \"s\xff\"\n").unwrap();
    let e = System::from_file(&path).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: line 1, column 10: the file is not valid UTF-8 (byte 0xff at offset 9)",
            path.display()
        )
    );
}

#[test]
fn toml_syntax_error_has_line_and_column() {
    assert_eq!(
        err(&edit("a = 1.0", "a = ")),
        "sys.toml: line 6, column 5: string values must be quoted, expected literal string"
    );
}

#[test]
fn duplicate_key() {
    assert_eq!(
        err(&edit("x2 = \"a*x1 + u\"", "x2 = \"a*x1 + u\"\nx1 = \"0\"")),
        "sys.toml: dynamics.x1: line 11, column 1: duplicate key 'x1'\n  \
         hint: a key may appear only once in a table; [dynamics] has one equation per state"
    );
}

// ----- structure: unknown, missing and mistyped keys ------------------------------------------

#[test]
fn unknown_top_level_key() {
    assert_eq!(
        err(&format!("nam = \"x\"\n{BASE}")),
        "sys.toml: nam: unknown top-level key 'nam'\n  \
         hint: did you mean 'name'? the top level accepts name, description, license, states, input, parameters, \
         dynamics, controller, simulation"
    );
}

#[test]
fn unknown_controller_key() {
    assert_eq!(
        err(&with("[controller]\ngain = [1, 2]\n")),
        "sys.toml: controller.gain: unknown key 'gain' in [controller]\n  \
         hint: did you mean 'gains'? [controller] accepts method, gains, reference, assume, input_limits, sample_period, reference_filter, unknown, adaptation_gains"
    );
}

#[test]
fn unknown_simulation_key() {
    assert_eq!(
        err(&with("[simulation]\nsolver = \"rk4\"\n")),
        "sys.toml: simulation.solver: unknown key 'solver' in [simulation]\n  \
         hint: [simulation] accepts t_final, dt, initial_state, integrator, rtol, atol, parameters, sample_period, setpoint, initial_estimate"
    );
}

#[test]
fn unknown_subtable() {
    assert_eq!(
        err(&with("[controller.extra]\nx = 1\n")),
        "sys.toml: controller.extra: unknown key 'extra' in [controller]\n  \
         hint: [controller] accepts method, gains, reference, assume, input_limits, sample_period, reference_filter, unknown, adaptation_gains"
    );
}

#[test]
fn missing_required_keys() {
    assert_eq!(
        err(&edit("name = \"s\"\n", "")),
        "sys.toml: name: required key 'name' is missing from the top level"
    );
    assert_eq!(
        err(&edit("states = [\"x1\", \"x2\"]\n", "")),
        "sys.toml: states: required key 'states' is missing from the top level"
    );
    assert_eq!(
        err(&edit("input = \"u\"\n", "")),
        "sys.toml: input: required key 'input' is missing from the top level"
    );
    let no_dynamics = BASE.split("[dynamics]").next().unwrap();
    assert_eq!(
        err(no_dynamics),
        "sys.toml: dynamics: required key 'dynamics' is missing from the top level"
    );
}

#[test]
fn wrong_types_name_the_key() {
    assert_eq!(
        err(&edit("name = \"s\"", "name = 3")),
        "sys.toml: name: invalid type: integer `3`, expected a string"
    );
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "\"x1\"")),
        "sys.toml: states: invalid type: string \"x1\", expected an array"
    );
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "[\"x1\", 2]")),
        "sys.toml: states[1]: invalid type: integer `2`, expected a string"
    );
    assert_eq!(
        err(&edit("a = 1.0", "a = \"1.0\"")),
        "sys.toml: parameters.a: invalid type: string \"1.0\", expected a number"
    );
    assert_eq!(
        err(&edit("x1 = \"x2\"", "x1 = 2")),
        "sys.toml: dynamics.x1: invalid type: integer `2`, expected a string"
    );
    assert_eq!(
        err(&with("[controller]\ngains = [1, \"2\"]\n")),
        "sys.toml: controller.gains[1]: invalid type: string \"2\", expected a number"
    );
    assert_eq!(
        err(&with("[controller]\nreference = 0\n")),
        "sys.toml: controller.reference: invalid type: integer `0`, expected a string"
    );
    assert_eq!(
        err(&with("[simulation]\nt_final = \"10\"\n")),
        "sys.toml: simulation.t_final: invalid type: string \"10\", expected a number"
    );
    assert_eq!(
        err(&format!("controller = 3\n{BASE}")),
        "sys.toml: controller: invalid type: integer `3`, expected a table"
    );
}

// ----- name, description ------------------------------------------------------------------------

#[test]
fn empty_name() {
    assert_eq!(
        err(&edit("name = \"s\"", "name = \"\"")),
        "sys.toml: name: system name is empty\n  \
         hint: an identifier is a letter or '_' followed by letters, digits and '_'"
    );
}

#[test]
fn name_is_not_an_identifier() {
    assert_eq!(
        err(&edit("name = \"s\"", "name = \"my system\"")),
        "sys.toml: name: system name 'my system' is not an identifier\n  \
         hint: an identifier is a letter or '_' followed by letters, digits and '_'"
    );
    assert_eq!(
        err(&edit("name = \"s\"", "name = \"2d\"")),
        "sys.toml: name: system name '2d' is not an identifier\n  \
         hint: an identifier is a letter or '_' followed by letters, digits and '_'"
    );
}

#[test]
fn multi_line_description() {
    assert_eq!(
        err(&edit(
            "name = \"s\"",
            "name = \"s\"\ndescription = \"\"\"\none\ntwo\"\"\""
        )),
        "sys.toml: description: the description must be a single line\n  \
         hint: it is copied into a one-line header comment of the generated code"
    );
}

// ----- states and input -----------------------------------------------------------------------

#[test]
fn no_states() {
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "[]")),
        "sys.toml: states: at least one state is required\n  hint: list the state vector, e.g. states = [\"x1\", \"x2\"]"
    );
}

/// A chain of integrators with `n` states.
fn chain(n: usize) -> String {
    let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
    let mut src = format!(
        "name = \"c\"\nstates = [{}]\ninput = \"u\"\n[dynamics]\n",
        states.join(", ")
    );
    for i in 1..n {
        src.push_str(&format!("x{i} = \"x{}\"\n", i + 1));
    }
    src.push_str(&format!("x{n} = \"u\"\n"));
    src
}

#[test]
fn at_most_32_states() {
    assert_eq!(load(&chain(32)).n(), 32);
    assert_eq!(
        err(&chain(33)),
        "sys.toml: states: 33 states exceed the limit of 32"
    );
}

#[test]
fn state_is_not_an_identifier() {
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "[\"x1\", \"x-2\"]")),
        "sys.toml: states: state name 'x-2' is not an identifier\n  \
         hint: an identifier is a letter or '_' followed by letters, digits and '_'"
    );
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "[\"x1\", \"\"]")),
        "sys.toml: states: state name is empty\n  \
         hint: an identifier is a letter or '_' followed by letters, digits and '_'"
    );
}

#[test]
fn duplicate_state() {
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "[\"x1\", \"x1\"]")),
        "sys.toml: states: state 'x1' is listed twice"
    );
}

#[test]
fn input_is_not_an_identifier() {
    assert_eq!(
        err(&edit("input = \"u\"", "input = \"u(t)\"")),
        "sys.toml: input: input name 'u(t)' is not an identifier\n  \
         hint: an identifier is a letter or '_' followed by letters, digits and '_'"
    );
}

#[test]
fn input_clashes_with_state() {
    assert_eq!(
        err(&edit("input = \"u\"", "input = \"x2\"")),
        "sys.toml: input: input 'x2' clashes with the state 'x2'\n  hint: names must be unique; rename one of them"
    );
}

// ----- parameters and reserved names ------------------------------------------------------------

#[test]
fn parameter_clashes_with_state_and_input() {
    assert_eq!(
        err(&edit("a = 1.0", "x1 = 1.0")),
        "sys.toml: parameters.x1: parameter 'x1' clashes with the state 'x1'\n  \
         hint: names must be unique; rename one of them"
    );
    assert_eq!(
        err(&edit("a = 1.0", "u = 1.0")),
        "sys.toml: parameters.u: parameter 'u' clashes with the input 'u'\n  \
         hint: names must be unique; rename one of them"
    );
}

#[test]
fn parameter_clashes_with_gain() {
    assert_eq!(
        err(&edit("a = 1.0", "k1 = 1.0")),
        "sys.toml: parameters.k1: parameter 'k1' clashes with the gain k1\n  \
         hint: the gains are named k1..k2; rename the parameter"
    );
    // k3 is not a gain of a two-state system, and k01 is not k1.
    load(&edit("a = 1.0", "k3 = 1.0\nk01 = 2\na = 1.0"));
}

#[test]
fn state_named_like_a_gain() {
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "[\"x1\", \"k2\"]")),
        "sys.toml: states: state 'k2' clashes with the gain k2\n  hint: the gains are named k1..k2; rename the state"
    );
}

#[test]
fn time_is_reserved() {
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "[\"x1\", \"t\"]")),
        "sys.toml: states: state 't' clashes with the time variable t\n  hint: t is reserved for time; rename it"
    );
    assert_eq!(
        err(&edit("a = 1.0", "t = 1.0")),
        "sys.toml: parameters.t: parameter 't' clashes with the time variable t\n  hint: t is reserved for time; rename it"
    );
}

#[test]
fn constants_are_reserved() {
    assert_eq!(
        err(&edit("a = 1.0", "pi = 3.14")),
        "sys.toml: parameters.pi: parameter 'pi' clashes with the built-in constant pi\n  \
         hint: pi and e are reserved for the constants; rename it"
    );
    assert_eq!(
        err(&edit("input = \"u\"", "input = \"e\"")),
        "sys.toml: input: input 'e' clashes with the built-in constant e\n  \
         hint: pi and e are reserved for the constants; rename it"
    );
}

#[test]
fn function_names_are_reserved() {
    assert_eq!(
        err(&edit("[\"x1\", \"x2\"]", "[\"x1\", \"sin\"]")),
        "sys.toml: states: state 'sin' clashes with the function sin\n  \
         hint: function names of the expression grammar cannot name symbols; rename it"
    );
    assert_eq!(
        err(&edit("a = 1.0", "sqrt = 1.0")),
        "sys.toml: parameters.sqrt: parameter 'sqrt' clashes with the function sqrt\n  \
         hint: function names of the expression grammar cannot name symbols; rename it"
    );
}

#[test]
fn reference_components_are_reserved_when_external() {
    assert_eq!(
        err(&format!("{}\n[controller]\nreference = \"external\"\n", edit("a = 1.0", "yr2 = 1.0"))),
        "sys.toml: parameters.yr2: parameter 'yr2' clashes with the reference component yr2\n  \
         hint: with reference = \"external\", yr0..yr2 name the reference and its derivatives; rename the parameter"
    );
    // Without an external reference, yr names are ordinary names.
    load(&edit("a = 1.0", "yr2 = 1.0\na = 1.0"));
}

#[test]
fn parameter_is_not_an_identifier() {
    assert_eq!(
        err(&edit("a = 1.0", "\"a b\" = 1.0")),
        "sys.toml: parameters.\"a b\": parameter name 'a b' is not an identifier\n  \
         hint: an identifier is a letter or '_' followed by letters, digits and '_'"
    );
}

#[test]
fn parameter_values_are_finite() {
    assert_eq!(
        err(&edit("a = 1.0", "a = nan")),
        "sys.toml: parameters.a: parameter 'a' must be a finite number, found nan"
    );
    assert_eq!(
        err(&edit("a = 1.0", "a = -inf")),
        "sys.toml: parameters.a: parameter 'a' must be a finite number, found -inf"
    );
}

// ----- dynamics ---------------------------------------------------------------------------------

#[test]
fn missing_equation() {
    assert_eq!(
        err(&edit("x1 = \"x2\"\n", "")),
        "sys.toml: dynamics: the equation of state 'x1' is missing\n  \
         hint: add x1 = \"...\" (the right-hand side of d(x1)/dt) to [dynamics]"
    );
}

#[test]
fn equation_of_a_non_state() {
    assert_eq!(
        err(&with("[dynamics]\n")),
        "sys.toml: dynamics: line 12, column 2: duplicate key 'dynamics'\n  \
         hint: a table may appear only once; merge the two [dynamics] sections"
    );
    assert_eq!(
        err(&edit("x1 = \"x2\"", "x1 = \"x2\"\nx3 = \"0\"")),
        "sys.toml: dynamics.x3: 'x3' is not a state, so it cannot have an equation\n  \
         hint: [dynamics] has one equation per state: x1, x2"
    );
    assert_eq!(
        err(&edit("x1 = \"x2\"", "x1 = \"x2\"\nu = \"0\"")),
        "sys.toml: dynamics.u: 'u' is not a state, so it cannot have an equation\n  \
         hint: [dynamics] has one equation per state: x1, x2"
    );
}

#[test]
fn empty_equation() {
    assert_eq!(
        err(&edit("x1 = \"x2\"", "x1 = \"  \"")),
        "sys.toml: dynamics.x1: the equation of x1 is empty\n  hint: write the right-hand side of d(x1)/dt, e.g. x1 = \"0\""
    );
}

#[test]
fn equation_syntax_error_has_column() {
    assert_eq!(
        err(&edit("a*x1 + u", "a*x1 + * u")),
        "sys.toml: dynamics.x2, column 8: expected an expression, found '*'"
    );
    assert_eq!(
        err(&edit("a*x1 + u", "a*(x1 + u")),
        "sys.toml: dynamics.x2, column 3: unbalanced parenthesis: '(' at column 3 is never closed"
    );
    assert_eq!(
        err(&edit("a*x1 + u", "a*x1 + foo(u)")),
        "sys.toml: dynamics.x2, column 8: unknown function 'foo'"
    );
}

#[test]
fn unknown_identifier_in_equation() {
    assert_eq!(
        err(&edit("a*x1 + u", "a*x1 + q*b + q")),
        "sys.toml: dynamics.x2, column 8: the equation of x2 uses the unknown identifier 'q'\n  \
         hint: dynamics may use the states (x1, x2), the input u, the parameters (a) and t"
    );
}

#[test]
fn gain_in_equation() {
    assert_eq!(
        err(&edit("a*x1 + u", "a*x1 + k1*u")),
        "sys.toml: dynamics.x2, column 8: the equation of x2 uses the gain 'k1'\n  \
         hint: gains k1..kn belong to the control law; declare plant constants in [parameters] under other names"
    );
}

#[test]
fn reference_component_in_equation() {
    assert_eq!(
        err(&format!(
            "{}\n[controller]\nreference = \"external\"\n",
            edit("a*x1 + u", "yr0 + u")
        )),
        "sys.toml: dynamics.x2, column 1: the equation of x2 uses the unknown identifier 'yr0'\n  \
         hint: dynamics may use the states (x1, x2), the input u, the parameters (a) and t"
    );
}

#[test]
fn time_and_constants_in_equation() {
    let sys = load(&edit("a*x1 + u", "a*x1 + u + sin(t) + pi*e"));
    assert_eq!(sys.dynamics_source[1], "a*x1 + u + sin(t) + pi*e");
}

#[test]
fn equation_divides_by_zero() {
    assert_eq!(
        err(&edit("a*x1 + u", "a*x1/0 + u")),
        "sys.toml: dynamics.x2, column 6: the equation of x2 divides by zero"
    );
    assert_eq!(
        err(&edit("a*x1 + u", "u + 0^-1.5")),
        "sys.toml: dynamics.x2: the equation of x2 divides by zero"
    );
    // A denominator that vanishes only after expansion.
    assert_eq!(
        err(&edit("x1 = \"x2\"", "x1 = \"x2/((x1 + 1)^2 - x1^2 - 2*x1 - 1)\"")),
        "sys.toml: dynamics.x1, column 4: the equation of x1 divides by (x1 + 1)^2 - 2*x1 - x1^2 - 1, which is identically zero"
    );
    // A denominator that can vanish is the design's business, not an error.
    load(&edit("a*x1 + u", "a/x1 + u"));
}

#[test]
fn integer_beyond_64_bits() {
    assert_eq!(
        err(&edit("a = 1.0", "a = 9223372036854775808")),
        "sys.toml: parameters.a: integer 9223372036854775808 is out of range (TOML integers have 64 bits); write it as a float, 9223372036854775808.0"
    );
    assert_eq!(
        err(&edit("a = 1.0", "a = -9223372036854775809")),
        "sys.toml: parameters.a: integer -9223372036854775809 is out of range (TOML integers have 64 bits); write it as a float, -9223372036854775809.0"
    );
}

#[test]
fn duplicate_keys_name_their_table() {
    assert_eq!(
        err(&edit("a = 1.0", "a = 1.0\na = 2.0")),
        "sys.toml: parameters.a: line 7, column 1: duplicate key 'a'\n  \
         hint: a key may appear only once in a table"
    );
    assert_eq!(
        err(&edit("input = \"u\"", "input = \"u\"\nname = \"t\"")),
        "sys.toml: name: line 4, column 1: duplicate key 'name'\n  \
         hint: a key may appear only once in a table"
    );
}

// ----- controller -------------------------------------------------------------------------------

#[test]
fn wrong_number_of_gains() {
    assert_eq!(
        err(&with("[controller]\ngains = [1.0, 2.0, 3.0]\n")),
        "sys.toml: controller.gains: expected 2 gains (one per state), found 3\n  \
         hint: write one positive number per state, or leave gains out to use 1.0 for each"
    );
}

#[test]
fn gains_are_positive_and_finite() {
    assert_eq!(
        err(&with("[controller]\ngains = [1.0, 0]\n")),
        "sys.toml: controller.gains: gain k2 (entry 2) must be a positive finite number, found 0"
    );
    assert_eq!(
        err(&with("[controller]\ngains = [-1.5, 2]\n")),
        "sys.toml: controller.gains: gain k1 (entry 1) must be a positive finite number, found -1.5"
    );
    assert_eq!(
        err(&with("[controller]\ngains = [inf, 2]\n")),
        "sys.toml: controller.gains: gain k1 (entry 1) must be a positive finite number, found inf"
    );
}

#[test]
fn unknown_method() {
    assert_eq!(
        err(&with("[controller]\nmethod = \"lqr\"\n")),
        "sys.toml: controller.method: unknown value \"lqr\", expected one of \"backstepping\", \"baclns\", \"adaptive\""
    );
}

#[test]
fn empty_reference() {
    assert_eq!(
        err(&with("[controller]\nreference = \"\"\n")),
        "sys.toml: controller.reference: the reference is empty\n  \
         hint: use \"0\" to regulate the first state to zero, or \"external\" to feed the reference at run time"
    );
}

#[test]
fn reference_uses_only_time_and_parameters() {
    assert_eq!(
        err(&with("[controller]\nreference = \"a*sin(t) + x2\"\n")),
        "sys.toml: controller.reference, column 12: the reference uses 'x2', but it may depend only on t and parameters\n  \
         hint: the parameters are: a; use \"external\" for a reference known only at run time"
    );
    assert_eq!(
        err(&with("[controller]\nreference = \"k1\"\n")),
        "sys.toml: controller.reference, column 1: the reference uses 'k1', but it may depend only on t and parameters\n  \
         hint: the parameters are: a; use \"external\" for a reference known only at run time"
    );
}

#[test]
fn misspelt_external_reference() {
    assert_eq!(
        err(&with("[controller]\nreference = \"External\"\n")),
        "sys.toml: controller.reference, column 1: the reference uses 'External', but it may depend only on t and parameters\n  \
         hint: did you mean \"external\"?"
    );
}

#[test]
fn reference_syntax_error_has_column() {
    assert_eq!(
        err(&with("[controller]\nreference = \"0.5*sin(t\"\n")),
        "sys.toml: controller.reference, column 8: unbalanced parenthesis: '(' at column 8 is never closed"
    );
}

#[test]
fn times_are_positive() {
    assert_eq!(
        err(&with("[simulation]\nt_final = 0\n")),
        "sys.toml: simulation.t_final: t_final must be a positive finite number, found 0"
    );
    assert_eq!(
        err(&with("[simulation]\ndt = -0.1\n")),
        "sys.toml: simulation.dt: dt must be a positive finite number, found -0.1"
    );
    assert_eq!(
        err(&with("[simulation]\nt_final = 1\ndt = 2\n")),
        "sys.toml: simulation.dt: dt = 2 is larger than t_final = 1"
    );
}

#[test]
fn initial_state_has_n_finite_values() {
    assert_eq!(
        err(&with("[simulation]\ninitial_state = [1.0]\n")),
        "sys.toml: simulation.initial_state: expected 2 values (one per state), found 1"
    );
    assert_eq!(
        err(&with("[simulation]\ninitial_state = [1.0, nan]\n")),
        "sys.toml: simulation.initial_state: entry 2 (x2) must be a finite number, found nan"
    );
}

#[test]
fn unknown_integrator() {
    assert_eq!(
        err(&with("[simulation]\nintegrator = \"rk45\"\n")),
        "sys.toml: simulation.integrator: unknown value \"rk45\", expected one of \"rk4\", \"dopri5\", \"euler\""
    );
}

#[test]
fn tolerances_are_positive() {
    assert_eq!(
        err(&with("[simulation]\nrtol = 0\n")),
        "sys.toml: simulation.rtol: rtol must be a positive finite number, found 0"
    );
    assert_eq!(
        err(&with("[simulation]\natol = -1e-12\n")),
        "sys.toml: simulation.atol: atol must be a positive finite number, found -1e-12"
    );
}

#[test]
fn plant_overrides_name_declared_parameters() {
    assert_eq!(
        err(&with("[simulation.parameters]\nb = 2.0\n")),
        "sys.toml: simulation.parameters.b: 'b' is not a declared parameter\n  \
         hint: overrides must name parameters of [parameters]: a"
    );
    assert_eq!(
        err(&with("[simulation.parameters]\nk1 = 2.0\n")),
        "sys.toml: simulation.parameters.k1: 'k1' is not a declared parameter\n  \
         hint: overrides must name parameters of [parameters]: a"
    );
    assert_eq!(
        err(&with("[simulation.parameters]\na = inf\n")),
        "sys.toml: simulation.parameters.a: override of 'a' must be a finite number, found inf"
    );
}

// ----- valid files ------------------------------------------------------------------------------

#[test]
fn pendulum_example() {
    let mut sys = System::from_file(systems_dir().join("pendulum.toml")).unwrap();
    assert_eq!(sys.name, "pendulum");
    assert_eq!(
        sys.description.as_deref(),
        Some("Simple pendulum with viscous damping, torque at the pivot")
    );
    assert_eq!(
        sys.states
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>(),
        ["theta", "omega"]
    );
    assert_eq!(sys.input.name, "tau");
    assert_eq!(
        sys.parameters
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>(),
        ["m", "l", "b", "g"]
    );
    assert_eq!(sys.param_values(), [1.0, 1.0, 0.1, 9.81]);
    assert_eq!(sys.parameters[2].exact, rat(1, 10));
    assert_eq!(sys.parameters[3].exact, rat(981, 100));
    assert_eq!(
        sys.gains
            .iter()
            .map(|k| k.name.as_str())
            .collect::<Vec<_>>(),
        ["k1", "k2"]
    );
    assert_eq!(sys.gain_values(), [2.0, 3.0]);
    assert_eq!(sys.gains[1].exact, rat(3, 1));
    assert_eq!(sys.method, Method::Backstepping);
    assert_eq!(sys.pool.name(sys.time), "t");
    let zero = parse(&mut sys.pool, "0").unwrap();
    assert_eq!(sys.reference, Reference::Expr(zero));
    let f1 = parse(&mut sys.pool, "omega").unwrap();
    let f2 = parse(
        &mut sys.pool,
        "(tau - b*omega - m*g*l*sin(theta)) / (m*l^2)",
    )
    .unwrap();
    assert_eq!(sys.dynamics, [f1, f2]);
    assert_eq!(
        sys.dynamics_source[1],
        "(tau - b*omega - m*g*l*sin(theta)) / (m*l^2)"
    );
    assert_eq!(sys.simulation.t_final, 10.0);
    assert_eq!(sys.simulation.dt, 0.001);
    assert_eq!(sys.simulation.initial_state, [0.5, 0.0]);
    assert_eq!(sys.simulation.integrator, Integrator::Rk4);
    assert_eq!((sys.simulation.rtol, sys.simulation.atol), (1e-9, 1e-12));
    assert!(sys.simulation.plant_parameters.is_empty());
    let omega = sys.states[1].sym;
    assert_eq!(sys.state_index(omega), Some(1));
    assert_eq!(sys.state_index(sys.input.sym), None);
}

#[test]
fn jerk_tracking_example() {
    let mut sys = System::from_file(systems_dir().join("jerk_tracking.toml")).unwrap();
    assert_eq!(sys.name, "jerk_tracking");
    assert_eq!(sys.description, None);
    assert_eq!(sys.n(), 3);
    assert_eq!(
        sys.states
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>(),
        ["x1", "x2", "x3"]
    );
    assert_eq!(
        sys.parameters
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>(),
        ["a", "b", "c"]
    );
    assert_eq!(sys.parameters[1].exact, rat(27, 10));
    assert_eq!(sys.gain_values(), [4.0, 4.0, 4.0]);
    assert_eq!(sys.method, Method::Backstepping);
    let r = parse(&mut sys.pool, "0.5*sin(t)").unwrap();
    assert_eq!(sys.reference, Reference::Expr(r));
    assert_eq!(sys.simulation.initial_state, [0.0, 0.0, 0.0]);
    assert_eq!((sys.simulation.t_final, sys.simulation.dt), (10.0, 0.001));
}

#[test]
fn template_validates_with_its_defaults() {
    let template = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/systems/template.toml");
    let sys = System::from_file(&template).unwrap();
    // Every key the template sets to its default gives the same model as leaving it out.
    let minimal = load(
        "name = \"template\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n\
         [parameters]\nm = 1.0\n[dynamics]\nx1 = \"x2\"\nx2 = \"u / m\"\n",
    );
    assert_eq!(sys.method, minimal.method);
    assert_eq!(sys.gain_values(), minimal.gain_values());
    assert_eq!(sys.reference, minimal.reference);
    assert_eq!(sys.simulation.t_final, minimal.simulation.t_final);
    assert_eq!(sys.simulation.dt, minimal.simulation.dt);
    assert_eq!(
        sys.simulation.initial_state,
        minimal.simulation.initial_state
    );
    assert_eq!(sys.simulation.integrator, minimal.simulation.integrator);
    assert_eq!(sys.simulation.rtol, minimal.simulation.rtol);
    assert_eq!(sys.simulation.atol, minimal.simulation.atol);
    assert_eq!(sys.plant_param_values(), minimal.param_values());
}

#[test]
fn defaults_without_controller_and_simulation() {
    let sys = load(BASE);
    assert_eq!(sys.method, Method::Backstepping);
    assert_eq!(sys.gain_values(), [1.0, 1.0]);
    assert_eq!(sys.gains[0].exact, rat(1, 1));
    assert_eq!(sys.simulation.integrator, Integrator::Rk4);
    assert_eq!(sys.simulation.initial_state, [0.0, 0.0]);
    let sys = load(&edit("[parameters]\na = 1.0\n", "").replace("a*x1", "x1"));
    assert!(sys.parameters.is_empty());
}

#[test]
fn integer_numbers_are_accepted() {
    let sys = load(&with(
        "[controller]\ngains = [2, 3]\n[simulation]\nt_final = 5\ndt = 1\ninitial_state = [1, -2]\nrtol = 1\natol = 1\n",
    ));
    assert_eq!(sys.gain_values(), [2.0, 3.0]);
    assert_eq!(sys.gains[1].exact, rat(3, 1));
    assert_eq!((sys.simulation.t_final, sys.simulation.dt), (5.0, 1.0));
    assert_eq!(sys.simulation.initial_state, [1.0, -2.0]);
    let sys = load(&edit("a = 1.0", "a = 2"));
    assert_eq!(sys.parameters[0].exact, rat(2, 1));
}

#[test]
fn dynamics_follow_the_state_order() {
    let mut sys = load(&edit(
        "x1 = \"x2\"\nx2 = \"a*x1 + u\"",
        "x2 = \"a*x1 + u\"\nx1 = \"x2\"",
    ));
    let f1 = parse(&mut sys.pool, "x2").unwrap();
    assert_eq!(sys.dynamics[0], f1);
    assert_eq!(sys.dynamics_source, ["x2", "a*x1 + u"]);
}

#[test]
fn parameters_keep_file_order() {
    let sys = load(&edit("a = 1.0", "zeta = 1\nalpha = 2\nmid = 3\na = 1.0"));
    assert_eq!(
        sys.parameters
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>(),
        ["zeta", "alpha", "mid", "a"]
    );
}

#[test]
fn external_reference() {
    let sys = load(&with(
        "[controller]\nmethod = \"baclns\"\nreference = \"external\"\n",
    ));
    assert_eq!(sys.method, Method::Baclns);
    let Reference::External { yr } = &sys.reference else {
        panic!("expected an external reference")
    };
    assert_eq!(
        yr.iter().map(|s| sys.pool.name(*s)).collect::<Vec<_>>(),
        ["yr0", "yr1", "yr2"]
    );
    assert!(sys.is_external_reference());
}

#[test]
fn plant_overrides() {
    let src = edit("a = 1.0", "a = 1.0\nb = 2").replace("a*x1", "a*x1 + b");
    let sys = load(&format!("{src}\n[simulation.parameters]\nb = 2.5\n"));
    assert_eq!(sys.simulation.plant_parameters, [("b".to_string(), 2.5)]);
    assert_eq!(sys.param_values(), [1.0, 2.0]);
    assert_eq!(sys.plant_param_values(), [1.0, 2.5]);
}

/// Names are checked for clashes through a map (a list took 42 s for 100 000 parameters):
/// many parameters still validate, and a clash among them is still found.
#[test]
fn many_parameters_validate_and_clashes_among_them_are_found() {
    let params: String = (0..20_000).map(|i| format!("p{i} = 1.0\n")).collect();
    let sys = load(&edit("a = 1.0\n", &format!("a = 1.0\n{params}")));
    assert_eq!(sys.parameters.len(), 20_001);
    let clash = err(&edit("a = 1.0\n", &format!("a = 1.0\n{params}x2 = 3.0\n")));
    assert!(
        clash.contains("parameter 'x2' clashes with the state 'x2'"),
        "{clash}"
    );
}
