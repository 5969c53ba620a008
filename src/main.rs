//! The `baclns-codegen` command line. (Being written.)
fn main() {}
