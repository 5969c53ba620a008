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
    /// Simulate the law on its plant; write the run (CSV or JSON) and its SVG plots, and
    /// print a table of metrics.
    #[cfg(feature = "sim")]
    Simulate {
        /// The system file.
        sys: PathBuf,
        /// The directory for NAME.csv (or NAME.json) and NAME_<plot>.svg; created when
        /// missing. Files are replaced only when their content changes.
        #[arg(short = 'o', long = "output", value_name = "DIR", default_value = ".")]
        output: PathBuf,
        /// Run the plant with u = 0 instead of the law.
        #[arg(long)]
        open_loop: bool,
        /// The data file format.
        #[arg(long, value_enum, default_value_t = baclns_codegen::sim::ExportFormat::Csv)]
        format: baclns_codegen::sim::ExportFormat,
        /// Derive the law with this method instead of the file's `[controller] method`.
        #[arg(long, value_name = "METHOD", value_parser = simulate::method_parser())]
        method: Option<baclns_codegen::system::Method>,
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
        #[cfg(feature = "sim")]
        Command::Simulate {
            sys,
            output,
            open_loop,
            format,
            method,
        } => simulate::run(&sys, &output, open_loop, format, method)?,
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

/// `simulate`: derive, run, write the files, print the metrics.
#[cfg(feature = "sim")]
mod simulate {
    use std::cell::Cell;
    use std::io::IsTerminal;
    use std::path::Path;

    use baclns_codegen::sim::{self, ClosedLoop, ExportFormat, LawLoop, Metrics, SimError};
    use baclns_codegen::system::{Method, System};
    use baclns_codegen::{design, Error};
    use clap::builder::{PossibleValuesParser, TypedValueParser};
    use indicatif::{ProgressBar, ProgressStyle};

    /// `--method`: the names of [`Method::ALL`].
    pub fn method_parser() -> impl TypedValueParser<Value = Method> {
        PossibleValuesParser::new(Method::ALL.map(Method::name)).map(|s| {
            Method::ALL
                .into_iter()
                .find(|m| m.name() == s)
                .expect("one of the possible values")
        })
    }

    /// Runs with more fixed steps (or output samples) than this show a progress bar, when
    /// standard error is a terminal.
    const PROGRESS_MIN_STEPS: f64 = 200_000.0;

    /// Plant evaluations between two progress updates.
    const PROGRESS_EVERY: u32 = 10_000;

    pub fn run(
        path: &Path,
        output: &Path,
        open_loop: bool,
        format: ExportFormat,
        method: Option<Method>,
    ) -> Result<(), Error> {
        let mut sys = System::from_file(path)?;
        let method = method.unwrap_or(sys.method);
        let law = design::derive_with(&mut sys, method)?;
        super::warn(&law);
        let plant = LawLoop::new(&sys, &law);
        if plant.external_reference() {
            eprintln!("note: the reference is external: simulating with y_r(t) = 0 and all its derivatives 0 (regulation)");
        }
        let mut options = LawLoop::options(&sys);
        options.open_loop = open_loop;
        let fail = |e: SimError| Error::Simulation {
            file: sys.file.clone(),
            message: e.to_string(),
        };
        let long = options.t_final / options.dt > PROGRESS_MIN_STEPS;
        let traj = if long && std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(1000).with_style(
                ProgressStyle::with_template(
                    "simulating {bar:40} {percent:>3}% t = {msg} (eta {eta})",
                )
                .expect("a valid template"),
            );
            let watched = Progress {
                inner: &plant,
                bar: &bar,
                t_final: options.t_final,
                calls: Cell::new(0),
            };
            let run = sim::simulate(&watched, &options);
            bar.finish_and_clear();
            run
        } else {
            sim::simulate(&plant, &options)
        }
        .map_err(fail)?;
        let metrics = Metrics::compute(&traj);
        let info = LawLoop::run_info(&sys, &law);
        let files = sim::run_files(&traj, &metrics, &info, format).map_err(fail)?;
        std::fs::create_dir_all(output).map_err(|source| Error::Write {
            file: output.to_path_buf(),
            source,
        })?;
        let mut names = Vec::with_capacity(files.len());
        for (name, contents) in &files {
            let file = output.join(name);
            write_if_changed(&file, contents)?;
            names.push(file.display().to_string());
        }
        let mut text = sim::metrics_table(&traj, &metrics, &info, &law);
        text.push_str(&format!("files: {}\n", names.join(", ")));
        super::print(&text);
        Ok(())
    }

    /// Writes `contents` to `file` unless it already holds exactly that (so reruns keep
    /// modification times); returns whether it wrote.
    fn write_if_changed(file: &Path, contents: &str) -> Result<bool, Error> {
        if std::fs::read(file).is_ok_and(|old| old == contents.as_bytes()) {
            return Ok(false);
        }
        std::fs::write(file, contents).map_err(|source| Error::Write {
            file: file.to_path_buf(),
            source,
        })?;
        Ok(true)
    }

    /// A closed loop that moves a progress bar every [`PROGRESS_EVERY`] plant evaluations.
    struct Progress<'a, C> {
        inner: &'a C,
        bar: &'a ProgressBar,
        t_final: f64,
        calls: Cell<u32>,
    }

    impl<C: ClosedLoop> ClosedLoop for Progress<'_, C> {
        fn n(&self) -> usize {
            self.inner.n()
        }
        fn control(&self, t: f64, x: &[f64]) -> f64 {
            self.inner.control(t, x)
        }
        fn dynamics(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
            self.inner.dynamics(t, x, u, dx);
            let calls = self.calls.get() + 1;
            if calls >= PROGRESS_EVERY {
                self.calls.set(0);
                self.bar.set_position((1000.0 * t / self.t_final) as u64);
                self.bar.set_message(format!("{t:.2}"));
            } else {
                self.calls.set(calls);
            }
        }
        fn reference(&self, t: f64) -> f64 {
            self.inner.reference(t)
        }
        fn errors(&self, t: f64, x: &[f64], z: &mut [f64]) {
            self.inner.errors(t, x, z)
        }
        fn state_name(&self, i: usize) -> String {
            self.inner.state_name(i)
        }
    }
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
