//! The `baclns-codegen` command line: a thin front end over the library.
//!
//! Exit status: 0 on success, 1 on a problem in the input (message on stderr naming the file,
//! the key and, for expressions, the column), 2 on usage errors.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use baclns_codegen::codegen::{self, CodegenError, CodegenInput, Float, Lowering, Options, Target};
use baclns_codegen::report::{self, Format};
use baclns_codegen::system::System;
use baclns_codegen::{design, Error};
use clap::{Parser, Subcommand};

/// Verified backstepping control laws from a TOML system file.
///
/// `baclns-codegen --target TARGET SYS.toml` generates the controller (and a plant model)
/// as source code; the subcommands derive, check and simulate the law.
#[derive(Parser, Debug)]
#[command(
    name = "baclns-codegen",
    version,
    about,
    long_about = None,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    override_usage = "baclns-codegen --target TARGET [-o DIR] [--float f32|f64] [--templates DIR] [--no-std] [--lowering auto|symbolic|taylor] SYS.toml\n       baclns-codegen <COMMAND> SYS.toml [OPTIONS]"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    generate: GenerateArgs,
}

/// The top-level code generation arguments.
#[derive(clap::Args, Debug)]
struct GenerateArgs {
    /// The target language.
    #[arg(long, value_name = "TARGET", value_parser = target_parser(), requires = "sys")]
    target: Option<Target>,
    /// Write the target's full file set into DIR (created when missing; files are
    /// replaced only when their content changes). Without it, one self-contained file goes
    /// to standard output.
    #[arg(short = 'o', long = "output", value_name = "DIR", requires = "target")]
    output: Option<PathBuf>,
    /// The floating-point type of the generated code (f32: C and Rust only).
    #[arg(long, value_name = "f32|f64", value_parser = float_parser(), default_value = "f64", requires = "target")]
    float: Float,
    /// A folder of template overrides (`<target>/<template>.tera`); templates it lacks stay
    /// embedded.
    #[arg(long, value_name = "DIR", requires = "target")]
    templates: Option<PathBuf>,
    /// Rust only: call `libm` instead of `std`, for `#![no_std]` crates.
    #[arg(long, requires = "target")]
    no_std: bool,
    /// How the law is lowered to straight-line code: the symbolic law, the Taylor-mode
    /// recurrences, or whichever takes fewer operations.
    #[arg(long, value_enum, default_value_t = Lowering::Auto, requires = "target")]
    lowering: Lowering,
    /// The system file.
    #[arg(value_name = "SYS.toml", requires = "target")]
    sys: Option<PathBuf>,
}

fn target_parser() -> impl clap::builder::TypedValueParser<Value = Target> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(Target::ALL.map(Target::name))
        .map(|s| s.parse::<Target>().expect("one of the possible values"))
}

fn float_parser() -> impl clap::builder::TypedValueParser<Value = Float> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(["f32", "f64"]).map(|s| match s.as_str() {
        "f32" => Float::F32,
        _ => Float::F64,
    })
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
        /// How the simulated law is evaluated (the same selection as code generation).
        #[arg(long, value_enum, default_value_t = Lowering::Auto)]
        lowering: Lowering,
    },
}

fn load_and_derive(path: &PathBuf) -> Result<(System, design::Law), Error> {
    let mut sys = System::from_file(path)?;
    let law = design::derive(&mut sys)?;
    Ok((sys, law))
}

/// `--target`: derive the law, lower it and print or write the target's files.
fn generate(args: GenerateArgs) -> Result<(), Failure> {
    let (target, path) = match (args.target, args.sys) {
        (Some(t), Some(p)) => (t, p),
        _ => unreachable!("clap requires --target and SYS.toml together"),
    };
    let (mut sys, law) = load_and_derive(&path)?;
    warn(&law);
    let options = Options {
        float: args.float,
        no_std: args.no_std,
        templates_dir: args.templates,
        single_file: args.output.is_none(),
        lowering: args.lowering,
    };
    let input = CodegenInput::from_law(&mut sys, &law);
    let files = codegen::generate(&input, target, &options).map_err(|e| match e {
        CodegenError::Unsupported { .. } => Failure::Usage(e.to_string()),
        other => Failure::Input(Error::from(other)),
    })?;
    match args.output {
        None => {
            let text: String = files.iter().map(|f| f.contents.as_str()).collect();
            print(&text);
        }
        Some(dir) => {
            let report = codegen::write::write_files(&dir, &files).map_err(Error::from)?;
            for f in &report.changed {
                eprintln!("wrote {}", f.display());
            }
            for f in &report.unchanged {
                eprintln!("unchanged {}", f.display());
            }
        }
    }
    Ok(())
}

/// Why a run failed: the input (exit 1) or the way the tool was called (exit 2: a message,
/// or the help when nothing was asked for).
enum Failure {
    Input(Error),
    Usage(String),
    Help(String),
}

impl From<Error> for Failure {
    fn from(e: Error) -> Failure {
        Failure::Input(e)
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    let Some(command) = cli.command else {
        if cli.generate.target.is_none() {
            // Nothing asked for: the help, on stderr, as clap does for a missing command.
            let help = <Cli as clap::CommandFactory>::command().render_help();
            return Err(Failure::Help(help.to_string()));
        }
        return generate(cli.generate);
    };
    match command {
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
            lowering,
        } => simulate::run(&sys, &output, open_loop, format, method, lowering)?,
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

    use baclns_codegen::codegen::Lowering;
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
        lowering: Lowering,
    ) -> Result<(), Error> {
        let mut sys = System::from_file(path)?;
        let method = method.unwrap_or(sys.method);
        let law = design::derive_with(&mut sys, method)?;
        super::warn(&law);
        let plant = LawLoop::with_lowering(&sys, &law, lowering)?;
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
            baclns_codegen::codegen::write::write_if_changed(&file, contents)
                .map_err(Error::from)?;
            names.push(file.display().to_string());
        }
        let mut text = sim::metrics_table(&traj, &metrics, &info, &law);
        text.push_str(&format!("files: {}\n", names.join(", ")));
        super::print(&text);
        Ok(())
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
        Err(Failure::Input(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
        Err(Failure::Help(help)) => {
            eprint!("{help}");
            ExitCode::from(2)
        }
        Err(Failure::Usage(message)) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}
