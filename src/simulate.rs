//! The simulation of a system file: its law and its plant, lowered to the programs the
//! generated code computes, run with the file's `[simulation]` settings.

use std::cell::Cell;
use std::path::{Path, PathBuf};

use crate::codegen::GeneratedFile;
use crate::design::Law;
use crate::error::{Error, Result};
use crate::pipeline::{run_options, Derived, Warning};
use crate::program::{self, Construction, Lowered};
use crate::sim::{self, ClosedLoop, ExportFormat, LawLoop, Metrics, RunInfo, SimOptions};
use crate::system::{Method, System};

/// What to simulate and how to write it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimRequest {
    /// Run the plant with `u = 0` instead of the law.
    pub open_loop: bool,
    /// The data file format.
    pub format: ExportFormat,
    /// Derive the law with this method instead of the file's `[controller] method`.
    pub method: Option<Method>,
    /// Which construction of the law to evaluate (the same choice as code generation).
    pub construction: Construction,
}

/// A system file ready to simulate: derived, lowered, with its run settings.
///
/// ```
/// use baclns_codegen::{SimRequest, Simulation};
///
/// let sim = Simulation::load("examples/pendulum.toml", &SimRequest::default())?;
/// let run = sim.run(None)?;
/// assert_eq!(run.files[0].path.to_str(), Some("pendulum.csv"));
/// assert!(run.table.starts_with("pendulum: backstepping law, closed loop"));
/// # Ok::<(), baclns_codegen::Error>(())
/// ```
#[derive(Debug)]
pub struct Simulation {
    file: PathBuf,
    lowered: Lowered,
    plant_parameters: Vec<f64>,
    options: SimOptions,
    info: RunInfo,
    format: ExportFormat,
    linearization: Option<String>,
    warnings: Vec<Warning>,
}

/// The result of [`Simulation::run`]: the files to write and the metrics table.
#[derive(Clone, Debug, PartialEq)]
pub struct SimRun {
    /// `NAME.csv` (or `NAME.json`) and, with the `plots` feature, `NAME_<plot>.svg`,
    /// relative to the output folder.
    pub files: Vec<GeneratedFile>,
    /// The metrics of the run as a text table (one line per state, `z1`, the control
    /// effort, the Lyapunov function and the linearization), ending with a newline.
    pub table: String,
    /// The metrics themselves.
    pub metrics: Metrics,
}

/// The error of [`Simulation::run`]: why the run failed and, when it got under way before
/// it stopped (a divergence, a law that is not finite along the run, Dopri5 giving up),
/// the files and metrics of the samples it stored until then. `Display` is the error's.
#[derive(Debug)]
pub struct SimFailure {
    /// Why the run failed ([`Error::Simulation`], or [`Error::Invalid`] for a plot).
    pub error: Error,
    /// The run up to where it stopped (boxed to keep the error small).
    pub partial: Option<Box<PartialRun>>,
}

/// The part of a run before it stopped, in a [`SimFailure`].
#[derive(Clone, Debug, PartialEq)]
pub struct PartialRun {
    /// The same files, table and metrics as a complete run, for the samples up to
    /// `stopped_at`.
    pub run: SimRun,
    /// The time of the last sample.
    pub stopped_at: f64,
}

impl std::fmt::Display for SimFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(&self.error, f)
    }
}

impl std::error::Error for SimFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

impl From<SimFailure> for Error {
    fn from(failure: SimFailure) -> Error {
        failure.error
    }
}

/// Plant evaluations between two progress reports.
const PROGRESS_EVERY: u32 = 10_000;

impl Simulation {
    /// Reads, validates, derives and lowers the system file at `path`.
    ///
    /// # Errors
    /// As for [`Config::generate`](crate::Config::generate); [`Error::Invalid`] when the
    /// requested construction of the law does not exist.
    pub fn load(path: impl AsRef<Path>, request: &SimRequest) -> Result<Simulation> {
        let path = path.as_ref();
        let derived = Derived::load(path, request.method)?;
        let lowered = derived.lower(request.construction)?;
        let sys = &derived.sys;
        let mut options = loop_options(sys, &lowered);
        options.open_loop = request.open_loop;
        Ok(Simulation {
            file: sys.file.clone(),
            plant_parameters: sys.plant_param_values(),
            options,
            info: run_info(&derived, &lowered),
            format: request.format,
            linearization: linearization_line(&derived.law),
            warnings: derived.warnings(),
            lowered,
        })
    }

    /// The design's non-fatal findings.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// What the run assumes that the system file does not say (an external reference
    /// simulated as zero, or driven through the reference filter).
    pub fn notes(&self) -> Vec<String> {
        run_notes(&self.lowered, &self.options)
    }

    /// The run settings.
    pub fn options(&self) -> &SimOptions {
        &self.options
    }

    /// Runs the simulation; `progress`, when given, is called with the simulated time
    /// every few thousand plant evaluations.
    ///
    /// # Errors
    /// [`Error::Simulation`] when the run diverges, the law is singular along it, or a
    /// `[simulation]` setting is out of range for the integrator; [`Error::Invalid`] when a
    /// plot cannot be drawn. A run that stopped after it started comes with its files up
    /// to there, in [`SimFailure::partial`].
    pub fn run(&self, progress: Option<&dyn Fn(f64)>) -> std::result::Result<SimRun, SimFailure> {
        let plant = LawLoop::new(&self.lowered, &self.plant_parameters)
            .with_setpoint_hold(self.options.sample_period.unwrap_or(self.options.dt));
        let fail = |e: sim::SimError| Error::Simulation {
            file: self.file.clone(),
            message: e.to_string(),
        };
        let result = match progress {
            Some(report) => {
                let watched = Progress {
                    inner: &plant,
                    report,
                    calls: Cell::new(0),
                };
                sim::simulate_partial(&watched, &self.options)
            }
            None => sim::simulate_partial(&plant, &self.options),
        };
        let bare = |error: Error| SimFailure {
            error,
            partial: None,
        };
        match result {
            Ok(traj) => self.files(&traj, &plant).map_err(|e| bare(fail(e))),
            Err(stopped) => {
                let error = fail(stopped.error);
                match stopped.partial {
                    None => Err(bare(error)),
                    Some(traj) => {
                        let stopped_at = traj.t.last().copied().unwrap_or(0.0);
                        // A partial run whose plots cannot be drawn still reports why the
                        // run stopped.
                        let partial = self
                            .files(&traj, &plant)
                            .ok()
                            .map(|run| Box::new(PartialRun { run, stopped_at }));
                        Err(SimFailure { error, partial })
                    }
                }
            }
        }
    }

    /// The files, metrics table and metrics of a (complete or partial) run of `plant`.
    fn files(
        &self,
        traj: &sim::Trajectory,
        plant: &LawLoop,
    ) -> std::result::Result<SimRun, sim::SimError> {
        let mut metrics = Metrics::compute(traj);
        metrics.saturation = plant.saturation(traj);
        let files = sim::run_files(traj, &metrics, &self.info, self.format)?
            .into_iter()
            .map(|(path, contents)| GeneratedFile {
                path: path.into(),
                contents,
            })
            .collect();
        let table = sim::metrics_table(traj, &metrics, &self.info, self.linearization.as_deref());
        Ok(SimRun {
            files,
            table,
            metrics,
        })
    }
}

/// The closed loop of a system and its law, lowered with `construction`, with the plant
/// parameters of its `[simulation.parameters]` table (internal: for tests and benches).
///
/// # Errors
/// When the requested construction of the law does not exist.
///
/// For an adaptive law the loop's state is the plant's followed by the estimates: give
/// [`run_options`]' `initial_state` the initial estimates too.
pub fn law_loop(sys: &System, law: &Law, construction: Construction) -> Result<LawLoop> {
    let lowered = program::lower_law(&crate::pipeline::spec(sys, law), construction)?;
    Ok(LawLoop::new(&lowered, &sys.plant_param_values()))
}

/// The run options of a lowered law: [`run_options`], and for an adaptive law (whose
/// loop's state is the plant's followed by the estimates) the `[simulation]
/// initial_estimate` after the initial state (internal: [`Simulation::load`] and the
/// Python bindings).
pub fn loop_options(sys: &System, lowered: &Lowered) -> SimOptions {
    let mut options = run_options(sys);
    if lowered.adaptation.is_some() {
        options
            .initial_state
            .extend_from_slice(&sys.simulation.initial_estimate);
    }
    options
}

/// What a run with `options` assumes that the system file does not say (internal:
/// [`Simulation::notes`] and the Python bindings).
pub fn run_notes(lowered: &Lowered, options: &SimOptions) -> Vec<String> {
    let mut notes = Vec::new();
    match (&lowered.reference_filter, &lowered.setpoint) {
        (Some(f), Some(_)) => notes.push(format!(
            "the reference is external: simulating with y_r and its derivatives from the reference filter (bandwidth {} rad/s, starting at rest at 0) driven by [simulation] setpoint, sampled every {} s and held",
            f.bandwidth,
            options.sample_period.unwrap_or(options.dt)
        )),
        _ if lowered.external_reference => notes.push("the reference is external: simulating with y_r(t) = 0 and all its derivatives 0 (regulation); a [controller] reference_filter with a [simulation] setpoint drives it instead".to_string()),
        _ => {}
    }
    notes
}

/// The last line of the metrics table: the linearization at the origin, when the design
/// computed it (internal: [`Simulation::load`] and the Python bindings).
pub fn linearization_line(law: &Law) -> Option<String> {
    law.linearization.as_ref().map(|lin| {
        format!(
            "linearization at the origin (nominal parameters): eigenvalues {}, {}",
            lin.eigenvalues_text(),
            if lin.is_stable() {
                "stable"
            } else if lin.unstable_count() > 0 {
                "unstable"
            } else {
                "marginal"
            }
        )
    })
}

/// The names that label the exports and plots of a run of `derived`, lowered as `law`
/// (internal: [`Simulation::load`] and the Python bindings).
pub fn run_info(derived: &Derived, law: &Lowered) -> RunInfo {
    let text = derived.law_text().unwrap_or_else(|| {
        format!(
            "(too large to print: {} DAG nodes)",
            derived.sys.pool.dag_size(&[derived.law.control])
        )
    });
    RunInfo {
        system: derived.sys.name.clone(),
        method: derived.law.method.name().to_string(),
        states: law
            .states
            .iter()
            .chain(law.adaptation.iter().flat_map(|a| &a.estimates))
            .cloned()
            .collect(),
        input: law.input.clone(),
        law: format!("{} = {text}", law.input),
    }
}

/// A closed loop that reports the simulated time every [`PROGRESS_EVERY`] plant
/// evaluations.
struct Progress<'a, C> {
    inner: &'a C,
    report: &'a dyn Fn(f64),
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
            (self.report)(t);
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
    fn stage_ops(&self) -> usize {
        self.inner.stage_ops()
    }
    fn estimated(&self) -> &[f64] {
        self.inner.estimated()
    }
    fn sample_ops(&self) -> usize {
        self.inner.sample_ops()
    }
}
