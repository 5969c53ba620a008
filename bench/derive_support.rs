//! The systems of the BaCLNS derivation benchmark (`benches/baclns.rs`, `benches/scale.rs`), all with
//! `method = "baclns"` so that both tools run the same recursion.

use std::path::Path;

/// The paper's six systems, `(name, system file contents)`, from `examples/paper_*.toml`.
pub fn paper_systems() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    [
        "paper_linear_2d",
        "paper_linear_3d",
        "paper_nonlinear_2d",
        "paper_jerk",
        "paper_pendulum",
        "paper_vanderpol",
    ]
    .into_iter()
    .map(|name| {
        let path = dir.join(format!("{name}.toml"));
        let src =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        (name.to_string(), src)
    })
    .collect()
}

/// A chain with the given equations for `x_1..x_{n-1}` and `x_n`.
fn chain(name: &str, n: usize, eq: impl Fn(usize) -> String, last: &str) -> String {
    let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
    let mut s = format!(
        "name = \"{name}{n}\"\nstates = [{}]\ninput = \"u\"\n[controller]\nmethod = \"baclns\"\n[dynamics]\n",
        states.join(", ")
    );
    for i in 1..n {
        s.push_str(&format!("x{i} = \"{}\"\n", eq(i)));
    }
    s.push_str(&format!("x{n} = \"{last}\"\n"));
    s
}

/// `ẋ_i = x_i² + x_{i+1}` (i < n), `ẋ_n = x_1 x_n + u`.
pub fn square_chain(n: usize) -> String {
    chain(
        "square_chain",
        n,
        |i| format!("x{i}^2 + x{}", i + 1),
        &format!("x1*x{n} + u"),
    )
}

/// `ẋ_i = sin(x_i) + x_{i+1}` (i < n), `ẋ_n = cos(x_1) x_n + u`.
pub fn sin_chain(n: usize) -> String {
    chain(
        "sin_chain",
        n,
        |i| format!("sin(x{i}) + x{}", i + 1),
        &format!("cos(x1)*x{n} + u"),
    )
}
