//! The `baclns-codegen` command line: a thin front end over the library.
//!
//! Exit status: 0 on success, 1 on a problem in the input (message on stderr naming the file,
//! the key and, for expressions, the column), 2 on usage errors.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use baclns_codegen::report::{self, Format};
use baclns_codegen::system::System;
use baclns_codegen::{design, Error};
use clap::{Parser, Subcommand};

/// Verified backstepping control laws from a TOML system file.
#[derive(Parser, Debug)]
#[command(name = "baclns-codegen", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Derive the control law and print it with its Lyapunov certificate.
    Law {
        /// The system file.
        sys: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Validate the system file, derive the law and verify its certificate.
    Check {
        /// The system file.
        sys: PathBuf,
    },
}

fn load_and_derive(path: &PathBuf) -> Result<(System, design::Law), Error> {
    let mut sys = System::from_file(path)?;
    let law = design::derive(&mut sys)?;
    Ok((sys, law))
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Law { sys, format } => {
            let (sys, law) = load_and_derive(&sys)?;
            warn(&law);
            let out = match format {
                Format::Text => report::law_text(&sys, &law),
                Format::Latex => report::law_latex(&sys, &law),
                Format::Json => {
                    let mut s = serde_json::to_string_pretty(&report::law_json(&sys, &law))
                        .expect("a JSON value always serialises");
                    s.push('\n');
                    s
                }
            };
            print(&out);
        }
        Command::Check { sys } => {
            let (sys, law) = load_and_derive(&sys)?;
            warn(&law);
            print(&report::check_summary(&sys, &law));
        }
    }
    Ok(())
}

fn warn(law: &design::Law) {
    for w in &law.warnings {
        eprintln!("warning: {w}");
    }
}

fn print(s: &str) {
    let mut out = std::io::stdout().lock();
    // A closed pipe (e.g. `| head`) is not an error worth a panic.
    let _ = out.write_all(s.as_bytes()).and_then(|()| out.flush());
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
