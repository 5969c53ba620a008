//! The `baclns-codegen` command line: everything but `main` is the library's `cli` module.
fn main() -> std::process::ExitCode {
    baclns_codegen::cli::run(std::env::args_os())
}
