//! The two chain families of the benchmarks and the long-chain tests, as system files:
//! `ẋ_i = sin(x_i) + x_{i+1}`, `ẋ_n = cos(x_1) x_n + u` ("sin") and
//! `ẋ_i = x_i² + x_{i+1}`, `ẋ_n = x_1 x_n + u` ("square"), with unit gains. Included with
//! `#[path]` by `benches/*.rs` and `tests/design_taylor/`, which each use part of it.
#![allow(dead_code)]

/// A chain as a system file (`name = "chain{n}"`): `eq(i)` for `ẋ_i`, i < n, and `last`
/// for `ẋ_n`.
pub fn chain(n: usize, eq: impl Fn(usize) -> String, last: &str) -> String {
    let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
    let mut s = format!(
        "name = \"chain{n}\"\nstates = [{}]\ninput = \"u\"\n[dynamics]\n",
        states.join(", ")
    );
    for i in 1..n {
        s.push_str(&format!("x{i} = \"{}\"\n", eq(i)));
    }
    s.push_str(&format!("x{n} = \"{last}\"\n"));
    s
}

/// `ẋ_i = sin(x_i) + x_{i+1}` (i < n), `ẋ_n = cos(x_1) x_n + u`.
pub fn sin_chain(n: usize) -> String {
    chain(
        n,
        |i| format!("sin(x{i}) + x{}", i + 1),
        &format!("cos(x1)*x{n} + u"),
    )
}

/// `ẋ_i = x_i² + x_{i+1}` (i < n), `ẋ_n = x_1 x_n + u`.
pub fn square_chain(n: usize) -> String {
    chain(
        n,
        |i| format!("x{i}^2 + x{}", i + 1),
        &format!("x1*x{n} + u"),
    )
}

/// `src` designed by `method` (`"backstepping"`, the default, or `"baclns"`).
pub fn with_method(src: &str, method: &str) -> String {
    format!("{src}[controller]\nmethod = \"{method}\"\n")
}

/// `src` (a chain of [`chain`]) made adaptive: one unknown `theta` (nominal 1) enters every
/// equation as `theta*x_i`, estimated online with unit adaptation gain.
pub fn adaptive(src: &str, n: usize) -> String {
    let mut out = String::new();
    for line in src.lines() {
        if line == "[dynamics]" {
            out.push_str("[parameters]\ntheta = 1.0\n");
        }
        let eq = (1..=n).find(|i| line.starts_with(&format!("x{i} = \"")));
        match eq {
            Some(i) => {
                let rhs = line
                    .trim_start_matches(&format!("x{i} = \""))
                    .trim_end_matches('"');
                out.push_str(&format!("x{i} = \"{rhs} + theta*x{i}\""));
            }
            None => out.push_str(line),
        }
        out.push('\n');
    }
    out.push_str("[controller]\nmethod = \"adaptive\"\nunknown = [\"theta\"]\n");
    out
}
