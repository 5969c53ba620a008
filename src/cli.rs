//! The `baclns-codegen` command line (feature `cli`): a thin front end over the library's
//! public API, which the binary (`src/main.rs`) and the Python wheel's console script
//! both run through [`run`].
//!
//! Exit status: 0 on success, 1 on a problem in the input (message on stderr naming the file,
//! the key and, for expressions, the column), 2 on usage errors.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::{Capability, Config, Construction, Error, Float, LawFormat, Method, Target, Warning};
use clap::builder::{PossibleValuesParser, TypedValueParser};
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
    #[arg(long, value_name = "auto|symbolic|taylor", value_parser = construction_parser(), default_value = "auto", requires = "target")]
    lowering: Construction,
    /// The system file.
    #[arg(value_name = "SYS.toml", requires = "target")]
    sys: Option<PathBuf>,
}

/// A value parser over the names of `all`.
fn names_parser<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
) -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(all.iter().map(|&v| name(v))).map(move |s| {
        all.iter()
            .copied()
            .find(|&v| name(v) == s)
            .expect("one of the possible values")
    })
}

fn target_parser() -> impl TypedValueParser<Value = Target> {
    names_parser(&Target::ALL, Target::name)
}

fn construction_parser() -> impl TypedValueParser<Value = Construction> {
    names_parser(&Construction::ALL, Construction::name)
}

fn format_parser() -> impl TypedValueParser<Value = LawFormat> {
    names_parser(&LawFormat::ALL, LawFormat::name)
}

fn method_parser() -> impl TypedValueParser<Value = Method> {
    names_parser(&Method::ALL, Method::name)
}

fn float_parser() -> impl TypedValueParser<Value = Float> {
    PossibleValuesParser::new(["f32", "f64"]).map(|s| match s.as_str() {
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
        #[arg(long, value_name = "FORMAT", value_parser = format_parser(), default_value = "text")]
        format: LawFormat,
    },
    /// Validate the system file, derive the law and verify its certificate.
    Check {
        /// The system file.
        sys: PathBuf,
        /// Decide the stability of the law evaluated every TS seconds and held in between
        /// (overrides [controller] sample_period); exit 1 when it is unstable.
        #[arg(long = "sample-period", value_name = "TS", value_parser = positive_seconds)]
        sample_period: Option<f64>,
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
        #[arg(long, value_enum, default_value_t = crate::ExportFormat::Csv)]
        format: crate::ExportFormat,
        /// Derive the law with this method instead of the file's `[controller] method`.
        #[arg(long, value_name = "METHOD", value_parser = method_parser())]
        method: Option<Method>,
        /// How the simulated law is evaluated (the same selection as code generation).
        #[arg(long, value_name = "auto|symbolic|taylor", value_parser = construction_parser(), default_value = "auto")]
        lowering: Construction,
    },
    /// Write a dataset of certified system–law pairs drawn from a family file, as Apache
    /// Parquet: DIR/part-IIIII-of-KKKKK.parquet and DIR/manifest.json.
    #[cfg(feature = "dataset")]
    Dataset(dataset::Args),
}

/// `--target`: derive the law, lower it and print or write the target's files.
fn generate(args: GenerateArgs) -> Result<(), Failure> {
    let (target, path) = match (args.target, args.sys) {
        (Some(t), Some(p)) => (t, p),
        _ => unreachable!("clap requires --target and SYS.toml together"),
    };
    let mut config = Config::new();
    config
        .target(target)
        .float(args.float)
        .no_std(args.no_std)
        .construction(args.lowering)
        .single_file(args.output.is_none());
    if let Some(dir) = args.templates {
        config.templates_dir(dir);
    }
    let (files, warnings) = config.generate_with_warnings(&[&path])?;
    warn(&warnings);
    match args.output {
        None => {
            let text: String = files.iter().map(|f| f.contents.as_str()).collect();
            print(&text)?;
        }
        Some(dir) => {
            let report = crate::write_files(&dir, &files)?;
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
    /// An option the target lacks is a usage error, said with the flag that asked for it.
    fn from(e: Error) -> Failure {
        match e {
            Error::Unsupported {
                target,
                capability,
                hint,
                ..
            } => {
                let (what, hint) = match capability {
                    Capability::SinglePrecision => ("single precision (--float f32)", hint),
                    Capability::SingleFile => (
                        "writing to standard output",
                        Some(format!(
                            "the {target} target writes a folder of files: pass -o DIR"
                        )),
                    ),
                    // A capability added later is reported as the library words it.
                    #[allow(unreachable_patterns)]
                    _ => ("this option", hint),
                };
                let hint = hint.map(|h| format!("\n  hint: {h}")).unwrap_or_default();
                Failure::Usage(format!(
                    "{what} is not available for the {target} target{hint}"
                ))
            }
            e => Failure::Input(e),
        }
    }
}

fn run_parsed(cli: Cli) -> Result<(), Failure> {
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
            let report = crate::law(&sys, None, format)?;
            warn(&report.warnings);
            print(&report.text)?;
        }
        Command::Check { sys, sample_period } => {
            let report = crate::check_sampled(&sys, sample_period)?;
            warn(&report.warnings);
            print(&report.text)?;
        }
        #[cfg(feature = "sim")]
        Command::Simulate {
            sys,
            output,
            open_loop,
            format,
            method,
            lowering,
        } => simulate::run(
            &sys,
            &output,
            &crate::SimRequest {
                open_loop,
                format,
                method,
                construction: lowering,
            },
        )?,
        #[cfg(feature = "dataset")]
        Command::Dataset(args) => dataset::run(&args)?,
    }
    Ok(())
}

fn warn(warnings: &[Warning]) {
    for w in warnings {
        eprintln!("warning: {}", w.message);
    }
}

/// Writes `s` to standard output. A full disk or a closed pipe is an error (exit 1): a
/// build script or a shell redirect must notice a truncated file.
fn print(s: &str) -> Result<(), Error> {
    let mut out = std::io::stdout().lock();
    out.write_all(s.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|source| Error::Write {
            file: PathBuf::from("<standard output>"),
            source,
        })
}

/// `simulate`: derive, run, write the files, print the metrics.
#[cfg(feature = "sim")]
mod simulate {
    use std::cell::Cell;
    use std::io::IsTerminal;
    use std::path::Path;
    use std::time::{Duration, Instant};

    use crate::{Error, SimRequest, Simulation};
    use indicatif::{ProgressBar, ProgressStyle};

    /// Runs with more fixed steps (or output samples) than this show a progress bar, when
    /// standard error is a terminal.
    const PROGRESS_MIN_STEPS: f64 = 200_000.0;

    /// When standard error is not a terminal, runs that take longer than this print a
    /// progress line per tenth of `t_final`.
    const PROGRESS_QUIET: Duration = Duration::from_secs(3);

    pub fn run(path: &Path, output: &Path, request: &SimRequest) -> Result<(), Error> {
        let sim = Simulation::load(path, request)?;
        super::warn(sim.warnings());
        for note in sim.notes() {
            eprintln!("note: {note}");
        }
        let options = sim.options();
        let long = options.t_final / options.dt > PROGRESS_MIN_STEPS;
        let t_final = options.t_final;
        let run = if long && std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(1000).with_style(
                ProgressStyle::with_template(
                    "simulating {bar:40} {percent:>3}% t = {msg} (eta {eta})",
                )
                .expect("a valid template"),
            );
            let report = |t: f64| {
                bar.set_position((1000.0 * t / t_final) as u64);
                bar.set_message(format!("{t:.2}"));
            };
            let run = sim.run(Some(&report));
            bar.finish_and_clear();
            run
        } else {
            // Not a terminal (a log, CI): once a run has taken PROGRESS_QUIET, one line
            // per tenth of t_final.
            let start = Instant::now();
            let printed = Cell::new(0u32);
            let report = |t: f64| {
                let tenth = (10.0 * t / t_final).floor().clamp(0.0, 9.0) as u32;
                if tenth > printed.get() && start.elapsed() >= PROGRESS_QUIET {
                    printed.set(tenth);
                    eprintln!("simulating: {}% (t = {t:.2} of {t_final})", 10 * tenth);
                }
            };
            sim.run(Some(&report))
        };
        let run = match run {
            Ok(run) => run,
            Err(failure) => {
                // A run that stopped part way: write what it stored, so there is something
                // to look at, then fail with its error.
                if let Some(partial) = &failure.partial {
                    let names = write(output, &partial.run.files)?;
                    let at = format!("{:.6}", partial.stopped_at);
                    eprintln!(
                        "the run stopped at t = {} of {t_final}; wrote the run up to there: {}",
                        at.trim_end_matches('0').trim_end_matches('.'),
                        names.join(", ")
                    );
                }
                return Err(failure.error);
            }
        };
        let names = write(output, &run.files)?;
        let mut text = run.table;
        text.push_str(&format!("files: {}\n", names.join(", ")));
        super::print(&text)
    }

    /// Writes `files` into `output` (created when missing); returns their paths.
    fn write(output: &Path, files: &[crate::GeneratedFile]) -> Result<Vec<String>, Error> {
        std::fs::create_dir_all(output).map_err(|source| Error::Write {
            file: output.to_path_buf(),
            source,
        })?;
        let mut names = Vec::with_capacity(files.len());
        for f in files {
            let file = output.join(&f.path);
            crate::write_if_changed(&file, &f.contents)?;
            names.push(file.display().to_string());
        }
        Ok(names)
    }
}

/// `dataset`: derive the rows of the requested shards, write the parts and the manifest.
#[cfg(feature = "dataset")]
mod dataset {
    use std::io::IsTerminal;
    use std::path::PathBuf;

    use crate::{Dataset, Error, Family, Shard};
    use indicatif::{ProgressBar, ProgressStyle};

    /// The options of `dataset`.
    #[derive(clap::Args, Debug)]
    pub struct Args {
        /// The family file (docs/dataset.md).
        #[arg(long, value_name = "FAMILY.toml")]
        pub family: PathBuf,
        /// The number of rows N (ids 0..N; rejected systems are counted, not written).
        #[arg(long, value_name = "N")]
        pub count: u64,
        /// The seed: row i is a function of (family, seed, i) only.
        #[arg(long, value_name = "S")]
        pub seed: u64,
        /// Write only shard I of K (from 0): the contiguous ids floor(I*N/K)..floor((I+1)*N/K).
        #[arg(long, value_name = "I/K", conflicts_with = "shards")]
        pub shard: Option<Shard>,
        /// Write all K shards (default 1).
        #[arg(long, value_name = "K")]
        pub shards: Option<u32>,
        /// Write no part: only DIR/manifest.json, from the K parts already in DIR.
        #[arg(long)]
        pub manifest_only: bool,
        /// Write each row's derive_ms (otherwise null, so that runs are byte-identical).
        #[arg(long)]
        pub timings: bool,
        /// The output folder (created when missing).
        #[arg(short = 'o', long = "output", value_name = "DIR")]
        pub output: PathBuf,
    }

    pub fn run(args: &Args) -> Result<(), Error> {
        let family = Family::from_file(&args.family)?;
        let mut dataset = Dataset::new(family, args.count, args.seed)?;
        let k = args.shard.map(|s| s.count).or(args.shards).unwrap_or(1);
        dataset.shards(k)?.timings(args.timings);
        if args.manifest_only {
            return match dataset.write_manifest(&args.output)? {
                Ok(path) => super::print(&format!("wrote {}\n", path.display())),
                Err(missing) => {
                    let missing: Vec<String> = missing.iter().map(|i| i.to_string()).collect();
                    Err(Error::Config {
                        message: format!(
                            "{}: the parts of shards {} are missing, so there is no manifest",
                            args.output.display(),
                            missing.join(", ")
                        ),
                        hint: None,
                    })
                }
            };
        }
        let only = args.shard.map(|s| s.index);
        let total: u64 = match only {
            Some(i) if i < k => dataset.ids(i).end - dataset.ids(i).start,
            _ => args.count,
        };
        let report = if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(total).with_style(
                ProgressStyle::with_template("dataset {bar:40} {pos}/{len} rows (eta {eta})")
                    .expect("a valid template"),
            );
            let progress = |done: u64| bar.set_position(done);
            let report = dataset.write(&args.output, only, Some(&progress));
            bar.finish_and_clear();
            report?
        } else {
            dataset.write(&args.output, only, None)?
        };
        for part in &report.parts {
            for r in &part.examples {
                eprintln!(
                    "note: row {} rejected ({}): {}",
                    r.id,
                    r.kind.name(),
                    r.message
                );
            }
        }
        super::print(&report.summary())
    }
}

/// Runs the command line with `args` (the first is the program name, as in
/// [`std::env::args_os`]) and returns its exit status: 0 on success, 1 on a problem in the
/// input, 2 on usage errors. Help and version go to standard output, messages to standard
/// error, as the `baclns-codegen` binary prints them; standard output is flushed before it
/// returns (a host process such as Python may not flush it at exit).
pub fn run<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let code = match Cli::try_parse_from(args) {
        Ok(cli) => status(run_parsed(cli)),
        Err(e) => {
            // What `Cli::parse` does before exiting: help and version on stdout (0), usage
            // errors on stderr (2).
            let _ = e.print();
            ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2))
        }
    };
    let _ = std::io::stdout().flush();
    code
}

/// The exit status of a finished run, with its message printed.
fn status(result: Result<(), Failure>) -> ExitCode {
    match result {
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

/// A sampling period on the command line: a positive finite number of seconds.
fn positive_seconds(s: &str) -> std::result::Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!(
            "expected a positive number of seconds, found '{s}'"
        )),
    }
}
