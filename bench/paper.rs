//! The paper's six systems, the fixed rows of the BaCLNS benchmark (`benches/baclns.rs`);
//! their files say `method = "baclns"`, so both tools run the same recursion.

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
