//! The reference simulation: closed-loop (or open-loop) runs of a plant under a law,
//! their analysis, and their export.
//!
//! The simulation does not know how the law and the plant are evaluated: it consumes them
//! through the small [`ClosedLoop`] trait. The crate implements it over the compiled
//! evaluator of a derived law ([`LawLoop`], in [`law`]); tests and benchmarks implement it
//! with hand-written closures. Parameter overrides for the plant
//! (`[simulation.parameters]`) are the implementor's business: [`ClosedLoop::control`]
//! uses the nominal parameters, [`ClosedLoop::dynamics`] the overridden ones.
//!
//! The pieces:
//!
//! - [`simulate`] integrates `ẋ = f(t, x, u(t, x))` with the [`Integrator`] chosen in
//!   [`SimOptions`] and returns a [`Trajectory`] sampled every `dt`;
//!   [`simulate_partial`] also returns the samples of a run that stopped early.
//! - [`Metrics::compute`] summarises a trajectory (IAE, ISE, ITAE, settling time,
//!   overshoot, control effort, whether `V` decreased).
//! - [`to_csv`] and [`to_json`] export it; [`plots::render`] draws it as SVG (feature
//!   `plots`).
//! - [`LawLoop`] is the closed loop of a system file and its derived law; [`run_files`]
//!   and [`metrics_table`] are what `baclns-codegen simulate` writes and prints.
//!
//! # Examples
//!
//! ```
//! use baclns_codegen::internal::sim::{simulate, ClosedLoop, Integrator, Metrics, SimOptions};
//!
//! /// ẋ1 = x2, ẋ2 = u with u = -7 x1 - 5 x2 (backstepping with k = [2, 3]).
//! struct DoubleIntegrator;
//!
//! impl ClosedLoop for DoubleIntegrator {
//!     fn n(&self) -> usize {
//!         2
//!     }
//!     fn control(&self, _t: f64, x: &[f64]) -> f64 {
//!         -7.0 * x[0] - 5.0 * x[1]
//!     }
//!     fn dynamics(&self, _t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
//!         dx[0] = x[1];
//!         dx[1] = u;
//!     }
//!     fn reference(&self, _t: f64) -> f64 {
//!         0.0
//!     }
//!     fn errors(&self, _t: f64, x: &[f64], z: &mut [f64]) {
//!         z[0] = x[0];
//!         z[1] = x[1] + 2.0 * x[0];
//!     }
//! }
//!
//! let options = SimOptions {
//!     t_final: 5.0,
//!     dt: 0.01,
//!     integrator: Integrator::Rk4,
//!     initial_state: vec![1.0, 0.0],
//!     ..SimOptions::default()
//! };
//! let run = simulate(&DoubleIntegrator, &options)?;
//! assert_eq!(run.len(), 501);
//! let metrics = Metrics::compute(&run);
//! assert!(metrics.lyapunov.non_increasing);
//! assert!(metrics.z1.final_value.abs() < 1e-3);
//! # Ok::<(), baclns_codegen::internal::sim::SimError>(())
//! ```

use nalgebra::DMatrixView;
use serde::{Deserialize, Serialize};

mod export;
mod integrate;
mod law;
mod metrics;
mod output;
#[cfg(feature = "plots")]
pub mod plots;

pub use crate::system::Integrator;
pub use export::{to_csv, to_json, RunInfo};
pub use law::{Evaluator, LawLoop};
pub use metrics::{
    ControlMetrics, EstimateMetrics, LyapunovMetrics, Metrics, SaturationMetrics, SignalMetrics,
    V_TOLERANCE_REL, V_TOLERANCE_TEXT,
};
use output::Short;
pub use output::{metrics_table, run_files, ExportFormat};

/// A plant under a law, as the simulation sees it.
///
/// Implementations must be cheap to call: [`simulate`] calls [`control`](Self::control)
/// and [`dynamics`](Self::dynamics) once per integrator stage, and
/// [`reference`](Self::reference) and [`errors`](Self::errors) once per stored sample.
/// The slices passed in always have length [`n`](Self::n).
pub trait ClosedLoop {
    /// The number of states `n` (at least 1).
    fn n(&self) -> usize;

    /// The control law `u(t, x)`, evaluated with the nominal parameters.
    fn control(&self, t: f64, x: &[f64]) -> f64;

    /// The plant `dx = f(t, x, u)`, possibly with overridden parameters.
    fn dynamics(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]);

    /// The reference `y_r(t)` the first state of the chain tracks (0 for regulation).
    fn reference(&self, t: f64) -> f64;

    /// The error coordinates `z_1..z_n` at `(t, x)`; the Lyapunov function is
    /// `V = ½ Σ z_i²`.
    fn errors(&self, t: f64, x: &[f64], z: &mut [f64]);

    /// The name of state `i` (0-based), used in error messages. Defaults to `x1..xn`.
    fn state_name(&self, i: usize) -> String {
        format!("x{}", i + 1)
    }

    /// The operations of one integrator stage (a [`control`](Self::control) and a
    /// [`dynamics`](Self::dynamics) call), for the work bound [`MAX_WORK`]. Defaults to
    /// `n`; [`LawLoop`] counts the instructions of its two programs.
    fn stage_ops(&self) -> usize {
        self.n()
    }

    /// The operations of one stored sample (a [`reference`](Self::reference) and an
    /// [`errors`](Self::errors) call), for the work bound. Defaults to `n`.
    fn sample_ops(&self) -> usize {
        self.n()
    }

    /// For the closed loop of an adaptive law with its estimator: the true values of the
    /// unknowns, whose estimates are the last `estimated().len()` of the `n` states (the
    /// plant's states come first). Empty (the default) for every other loop.
    fn estimated(&self) -> &[f64] {
        &[]
    }
}

impl<C: ClosedLoop + ?Sized> ClosedLoop for &C {
    fn n(&self) -> usize {
        (**self).n()
    }
    fn control(&self, t: f64, x: &[f64]) -> f64 {
        (**self).control(t, x)
    }
    fn dynamics(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        (**self).dynamics(t, x, u, dx)
    }
    fn reference(&self, t: f64) -> f64 {
        (**self).reference(t)
    }
    fn errors(&self, t: f64, x: &[f64], z: &mut [f64]) {
        (**self).errors(t, x, z)
    }
    fn state_name(&self, i: usize) -> String {
        (**self).state_name(i)
    }
    fn stage_ops(&self) -> usize {
        (**self).stage_ops()
    }
    fn sample_ops(&self) -> usize {
        (**self).sample_ops()
    }
    fn estimated(&self) -> &[f64] {
        (**self).estimated()
    }
}

/// Everything that defines a run. [`Default`] gives the spec's defaults
/// (`t_final = 10`, `dt = 0.001`, RK4, `rtol = 1e-9`, `atol = 1e-12`, closed loop,
/// `x(0) = 0`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimOptions {
    /// End time; the run starts at `t = 0`. Must be finite and > 0.
    pub t_final: f64,
    /// Fixed step (RK4, Euler) or output spacing (Dopri5). Must be finite and > 0. When
    /// `t_final` is not a multiple of `dt`, the last step is shortened to end at `t_final`.
    pub dt: f64,
    /// The integration scheme.
    pub integrator: Integrator,
    /// Relative tolerance of Dopri5 (checked > 0 for every integrator).
    pub rtol: f64,
    /// Absolute tolerance of Dopri5 (checked > 0 for every integrator).
    pub atol: f64,
    /// Run the plant with `u = 0` instead of the law.
    pub open_loop: bool,
    /// `x(0)`; empty means all zero, otherwise it must have `n` finite entries.
    pub initial_state: Vec<f64>,
    /// Store every `output_every`-th point of the `dt` grid (1 stores all of them). The
    /// last point, at `t_final`, is always stored.
    pub output_every: usize,
    /// A state whose magnitude exceeds this (or that becomes NaN or infinite) stops the
    /// run with [`SimError::Diverged`].
    pub divergence_limit: f64,
    /// The zero-order hold of deployed firmware: the law is evaluated once every
    /// `sample_period` (at `t = 0, Ts, 2 Ts, …`) and held in between while the plant is
    /// integrated with `dt`. A whole multiple of `dt`; `None` evaluates the law in every
    /// integrator stage (continuous control). Dopri5 restarts at every tick.
    #[serde(default)]
    pub sample_period: Option<f64>,
}

impl Default for SimOptions {
    fn default() -> SimOptions {
        SimOptions {
            t_final: 10.0,
            dt: 0.001,
            integrator: Integrator::Rk4,
            rtol: 1e-9,
            atol: 1e-12,
            open_loop: false,
            initial_state: Vec::new(),
            output_every: 1,
            divergence_limit: DIVERGENCE_LIMIT,
            sample_period: None,
        }
    }
}

/// The default [`SimOptions::divergence_limit`]: a run diverged when some `|x_i| > 1e6`.
pub const DIVERGENCE_LIMIT: f64 = 1e6;

/// The largest number of values a run may store: samples × [`columns`] (`t`, the `n`
/// states, `u`, the reference, the `n` errors and `V`), 320 MB of `f64` (guards against
/// `dt` typos, and scales with `n`).
pub const MAX_STORED_VALUES: usize = 40_000_000;

/// The largest number of integrator steps (accepted and rejected) a run may take.
pub const MAX_STEPS: usize = 200_000_000;

/// The largest amount of work a run may do, in program operations: integrator stages ×
/// [`ClosedLoop::stage_ops`] plus stored samples × [`ClosedLoop::sample_ops`] (about a
/// minute of evaluation). Fixed-step runs are checked before they start; a Dopri5 run,
/// whose step count is not known in advance, stops with [`SimError::TooManySteps`] when
/// its steps reach this budget.
pub const MAX_WORK: f64 = 5e9;

/// The values a [`Trajectory`] stores per sample for `n` states: `t`, `x_1..x_n`, `u`, the
/// reference, `z_1..z_n` and `V`.
pub fn columns(n: usize) -> usize {
    2 * n + 4
}

/// Why a run could not be completed. `Display` is one lowercase line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// An option is out of range; `key` is its system-file key.
    #[error("{key}: {message}")]
    InvalidOption {
        /// The system-file key, e.g. `simulation.dt`.
        key: &'static str,
        /// What is wrong, lowercase.
        message: String,
    },
    /// A state became NaN, infinite, or larger in magnitude than the divergence limit.
    #[error(
        "the simulation diverged at t = {}: state {state} = {} (the limit is |x| <= {})",
        Short(*t, 6), Short(*value, 10), Short(*limit, 6)
    )]
    Diverged {
        /// The time of the first sample (integrator step end) at which it was seen.
        t: f64,
        /// The state's name.
        state: String,
        /// Its value there (NaN, ±inf, or beyond the limit).
        value: f64,
        /// The divergence limit in force.
        limit: f64,
    },
    /// The control, the reference or an error coordinate was NaN or infinite at a point
    /// where the state was still finite (a singular law, for instance).
    #[error("{quantity} is not finite at t = {} ({quantity} = {value}) although the state is finite; the law may be singular there", Short(*t, 6))]
    NonFinite {
        /// The time.
        t: f64,
        /// `u`, `reference` or `z1..zn`.
        quantity: String,
        /// The value (NaN or ±inf).
        value: f64,
    },
    /// Dopri5 could not meet its tolerances without shrinking the step below what `f64`
    /// can resolve (a stiff or nearly singular problem).
    #[error("dopri5 step size underflow at t = {} (h = {h}); the problem may be stiff: try rk4 with a small dt or looser rtol/atol", Short(*t, 6))]
    StepSizeTooSmall {
        /// The time.
        t: f64,
        /// The rejected step size.
        h: f64,
    },
    /// The run needed more integrator steps than [`MAX_STEPS`], or than the [`MAX_WORK`]
    /// budget allows for the size of its programs.
    #[error("the simulation took more than {steps} steps ({} operations each, the work limit is {}) and stopped at t = {} of {}; the problem may be stiff: loosen simulation.rtol / simulation.atol, shorten simulation.t_final, or use integrator = \"rk4\" with a small simulation.dt", Short(*ops_per_step as f64, 6), Short(MAX_WORK, 3), Short(*t, 6), Short(*t_final, 6))]
    TooManySteps {
        /// The time reached.
        t: f64,
        /// The end time.
        t_final: f64,
        /// The step limit.
        steps: usize,
        /// The operations of one step.
        ops_per_step: usize,
    },
    /// An export was given the wrong number of state names.
    #[error("{expected} state names are needed, {got} were given")]
    StateNames {
        /// `n`.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// Plotting failed (feature `plots`).
    #[error("cannot draw the {plot} plot: {message}")]
    Plot {
        /// Which plot.
        plot: &'static str,
        /// What the plotting library said.
        message: String,
    },
}

/// Counters of a run's work.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SimStats {
    /// Accepted integrator steps.
    pub steps: usize,
    /// Rejected steps (Dopri5 only).
    pub rejected: usize,
    /// Calls of [`ClosedLoop::dynamics`].
    pub dynamics_evals: usize,
    /// Calls of [`ClosedLoop::control`] (0 in open loop).
    pub control_evals: usize,
}

/// A simulated run, sampled on the output grid.
///
/// States and error coordinates are stored flat, sample after sample: state `i` of sample
/// `k` is `x[k * n + i]`. [`Trajectory::states`] views them as an `n × len` nalgebra
/// matrix (column `k` is sample `k`).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The number of states.
    pub n: usize,
    /// Sample times, increasing, from 0 to `t_final`.
    pub t: Vec<f64>,
    /// States, flat (`len · n`).
    pub x: Vec<f64>,
    /// The control applied at each sample, `u(t_k, x_k)` (0 in open loop).
    pub u: Vec<f64>,
    /// The reference `y_r(t_k)`.
    pub reference: Vec<f64>,
    /// Error coordinates `z_1..z_n`, flat (`len · n`).
    pub z: Vec<f64>,
    /// The Lyapunov function `V = ½ Σ z_i²` at each sample.
    pub v: Vec<f64>,
    /// The options the run was made with.
    pub options: SimOptions,
    /// Work counters.
    pub stats: SimStats,
    /// For a run of an adaptive law with its estimator, the true values of the unknowns:
    /// the last `estimated.len()` states are their estimates, and the last
    /// `estimated.len()` error coordinates are `(θ_j − θ̂_j)/√γ_j`, so that `V` includes
    /// `½ Σ (θ_j − θ̂_j)²/γ_j`. Empty otherwise.
    pub estimated: Vec<f64>,
}

impl Trajectory {
    /// The number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no samples (never true for a trajectory [`simulate`] returns).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The state at sample `k`.
    ///
    /// # Panics
    ///
    /// If `k >= len()`.
    pub fn state(&self, k: usize) -> &[f64] {
        &self.x[k * self.n..(k + 1) * self.n]
    }

    /// The error coordinates at sample `k`.
    ///
    /// # Panics
    ///
    /// If `k >= len()`.
    pub fn errors(&self, k: usize) -> &[f64] {
        &self.z[k * self.n..(k + 1) * self.n]
    }

    /// State `i` along the run.
    pub fn state_series(&self, i: usize) -> impl ExactSizeIterator<Item = f64> + Clone + '_ {
        self.x.iter().skip(i).step_by(self.n.max(1)).copied()
    }

    /// Error coordinate `z_{i+1}` along the run.
    pub fn error_series(&self, i: usize) -> impl ExactSizeIterator<Item = f64> + Clone + '_ {
        self.z.iter().skip(i).step_by(self.n.max(1)).copied()
    }

    /// The states as an `n × len` matrix view (column `k` is sample `k`).
    pub fn states(&self) -> DMatrixView<'_, f64> {
        DMatrixView::from_slice(&self.x, self.n, self.len())
    }

    /// The error coordinates as an `n × len` matrix view.
    pub fn error_matrix(&self) -> DMatrixView<'_, f64> {
        DMatrixView::from_slice(&self.z, self.n, self.len())
    }

    /// The number of the plant's states: `n` less the estimates of an adaptive run.
    pub fn plant_n(&self) -> usize {
        self.n - self.estimated.len()
    }

    /// The last state.
    ///
    /// # Panics
    ///
    /// If the trajectory is empty.
    pub fn final_state(&self) -> &[f64] {
        &self.x[self.x.len() - self.n..]
    }
}

/// Simulates `system` from `options.initial_state` over `[0, options.t_final]`.
///
/// In closed loop the plant is driven by `u = system.control(t, x)`, re-evaluated at
/// every integrator stage; with `options.open_loop` by `u = 0`. Samples are stored on
/// the grid `t_k = k · dt` (every `output_every`-th point, plus `t_final`). For RK4 and
/// Euler that grid is the step grid; Dopri5 chooses its own steps and interpolates.
///
/// The integration loop does not allocate: stage buffers are made once and the output
/// vectors are reserved up front.
///
/// # Errors
///
/// - [`SimError::InvalidOption`] for out-of-range options or an `initial_state` of the
///   wrong length;
/// - [`SimError::Diverged`] when a state becomes NaN, infinite or exceeds
///   `divergence_limit` (the error names the time and the state);
/// - [`SimError::NonFinite`] when `u`, the reference or a `z_i` stops being finite;
/// - [`SimError::StepSizeTooSmall`] / [`SimError::TooManySteps`] when Dopri5 gives up.
///
/// [`simulate_partial`] is the same run, but keeps the samples stored before an error.
pub fn simulate<C: ClosedLoop + ?Sized>(
    system: &C,
    options: &SimOptions,
) -> Result<Trajectory, SimError> {
    simulate_partial(system, options).map_err(|stopped| stopped.error)
}

/// A run that stopped before `t_final`: why, and what it had stored until then.
#[derive(Debug, Clone, PartialEq)]
pub struct Stopped {
    /// Why the run stopped.
    pub error: SimError,
    /// The samples stored before it stopped, from `t = 0` to the last output-grid point
    /// the run reached with a finite state (the state that diverged is not among them),
    /// with the work counters up to there. `None` when the run stopped before storing its
    /// first sample: an invalid option, a diverging `x(0)`, or a law that is not finite
    /// at `t = 0`.
    pub partial: Option<Box<Trajectory>>,
}

/// [`simulate`], keeping the samples of a run that stops early (a divergence, a law
/// that is not finite along the run, Dopri5 giving up) in [`Stopped::partial`], so that
/// they can be exported and plotted.
///
/// # Errors
///
/// As for [`simulate`], with the partial trajectory.
pub fn simulate_partial<C: ClosedLoop + ?Sized>(
    system: &C,
    options: &SimOptions,
) -> Result<Trajectory, Stopped> {
    let bare = |error| Stopped {
        error,
        partial: None,
    };
    let n = system.n();
    let grid = Grid::new(options, n, system.stage_ops(), system.sample_ops()).map_err(bare)?;
    let x0 = if options.initial_state.is_empty() {
        vec![0.0; n]
    } else {
        options.initial_state.clone()
    };
    let mut rec = Recorder::new(n, grid.samples(), options.clone());
    rec.traj.estimated = system.estimated().to_vec();
    check_state(system, 0.0, &x0, options.divergence_limit).map_err(bare)?;
    let result = match options.integrator {
        Integrator::Rk4 => integrate::fixed_step(system, &grid, &x0, true, &mut rec),
        Integrator::Euler => integrate::fixed_step(system, &grid, &x0, false, &mut rec),
        Integrator::Dopri5 => integrate::dopri5(system, &grid, &x0, &mut rec),
    };
    let traj = rec.finish();
    match result {
        Ok(()) => Ok(traj),
        Err(error) => Err(Stopped {
            error,
            partial: (!traj.is_empty()).then(|| Box::new(traj)),
        }),
    }
}

/// The output (and fixed-step) grid of a validated run.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    /// The number of `dt` intervals; the last one may be shorter.
    pub steps: usize,
    pub dt: f64,
    /// The length of the last fixed step: `dt`, or less when `t_final` is not a multiple.
    pub last_dt: f64,
    pub t_final: f64,
    pub every: usize,
    pub open_loop: bool,
    pub rtol: f64,
    pub atol: f64,
    pub limit: f64,
    /// The operations of one Dopri5 step (seven stages).
    pub dopri_step_ops: usize,
    /// The most steps (accepted and rejected) Dopri5 may take: [`MAX_STEPS`], or fewer
    /// when [`MAX_WORK`] says so.
    pub max_steps: usize,
    /// `dt` steps per period of the zero-order hold; 0 without one.
    pub hold: usize,
}

impl Grid {
    /// The grid of a run of `o` for a system of `n` states whose stages and samples cost
    /// `stage_ops` and `sample_ops` operations, after checking the options and that the
    /// run fits the storage and work limits.
    fn new(
        o: &SimOptions,
        n: usize,
        stage_ops: usize,
        sample_ops: usize,
    ) -> Result<Grid, SimError> {
        check_options(o, n)?;
        let (steps, integral) = step_count(o);
        let samples = steps / o.output_every as f64 + 2.0;
        check_storage(samples, n)?;
        let (stage_ops, sample_ops) = (stage_ops.max(1) as f64, sample_ops as f64);
        let sample_work = samples * sample_ops;
        check_fixed_step_work(o, steps, stage_ops, sample_work)?;
        let hold = hold_ticks(o)?;
        let dopri_step_ops = 7.0 * stage_ops;
        let budget = ((MAX_WORK - sample_work).max(0.0) / dopri_step_ops).floor();
        let max_steps = if budget < MAX_STEPS as f64 {
            (budget as usize).max(1)
        } else {
            MAX_STEPS
        };
        let last_dt = if integral {
            o.dt
        } else {
            o.t_final - (steps - 1.0) * o.dt
        };
        Ok(Grid {
            steps: steps as usize,
            dt: o.dt,
            last_dt,
            t_final: o.t_final,
            every: o.output_every,
            open_loop: o.open_loop,
            rtol: o.rtol,
            atol: o.atol,
            limit: o.divergence_limit,
            dopri_step_ops: dopri_step_ops as usize,
            max_steps,
            hold,
        })
    }

    /// The time of grid point `k` (`k · dt`, and exactly `t_final` for the last).
    pub fn time(&self, k: usize) -> f64 {
        if k >= self.steps {
            self.t_final
        } else {
            k as f64 * self.dt
        }
    }

    /// Whether the law is evaluated (a tick of the zero-order hold) at grid point `k`:
    /// always without a hold.
    pub fn tick(&self, k: usize) -> bool {
        self.hold == 0 || k % self.hold == 0
    }

    /// Whether grid point `k` is stored.
    pub fn stored(&self, k: usize) -> bool {
        k % self.every == 0 || k == self.steps
    }

    /// The number of stored samples.
    fn samples(&self) -> usize {
        self.steps / self.every + 1 + usize::from(self.steps % self.every != 0)
    }
}

/// The options' own ranges, and an initial state that fits a system of `n` states.
fn check_options(o: &SimOptions, n: usize) -> Result<(), SimError> {
    let positive = |key: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(SimError::InvalidOption {
                key,
                message: format!("must be a finite number > 0, got {v}"),
            })
        }
    };
    positive("simulation.t_final", o.t_final)?;
    positive("simulation.dt", o.dt)?;
    positive("simulation.rtol", o.rtol)?;
    positive("simulation.atol", o.atol)?;
    positive("simulation.divergence_limit", o.divergence_limit)?;
    if n == 0 {
        return Err(SimError::InvalidOption {
            key: "states",
            message: "the system has no states".into(),
        });
    }
    if o.output_every == 0 {
        return Err(SimError::InvalidOption {
            key: "simulation.output_every",
            message: "must be at least 1".into(),
        });
    }
    if !o.initial_state.is_empty() && o.initial_state.len() != n {
        return Err(SimError::InvalidOption {
            key: "simulation.initial_state",
            message: format!(
                "has {} entries, but the system has {n} states",
                o.initial_state.len()
            ),
        });
    }
    if let Some((i, v)) = o
        .initial_state
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
    {
        return Err(SimError::InvalidOption {
            key: "simulation.initial_state",
            message: format!("entry {} is {v}, not a finite number", i + 1),
        });
    }
    Ok(())
}

/// The number of `dt` steps to `t_final` (as a float, for the limits), and whether
/// `t_final` is a whole multiple of `dt` (else the last step is shorter).
fn step_count(o: &SimOptions) -> (f64, bool) {
    let ratio = o.t_final / o.dt;
    // A t_final that is a multiple of dt up to rounding gets exactly that many steps.
    let integral = ratio.round() >= 1.0 && (ratio - ratio.round()).abs() <= 1e-9 * ratio;
    let steps = if integral {
        ratio.round()
    } else {
        ratio.ceil()
    };
    (steps, integral)
}

/// `Err` when `samples` of a system of `n` states exceed [`MAX_STORED_VALUES`].
fn check_storage(samples: f64, n: usize) -> Result<(), SimError> {
    let cols = columns(n);
    let values = samples * cols as f64;
    if values > MAX_STORED_VALUES as f64 {
        return Err(SimError::InvalidOption {
            key: "simulation.dt",
            message: format!(
                "t_final / dt would store {samples:.0} samples of {cols} values \
                 (t, {n} states, u, reference, {n} errors, V), {} values in all, more \
                 than the limit of {MAX_STORED_VALUES} (320 MB): raise simulation.dt or \
                 shorten simulation.t_final",
                Short(values, 3)
            ),
        });
    }
    Ok(())
}

/// `Err` when a fixed-step run of `steps` steps (each stage `stage_ops` operations) and
/// its samples (`sample_work`) would exceed [`MAX_WORK`]; Dopri5 is checked as it goes.
fn check_fixed_step_work(
    o: &SimOptions,
    steps: f64,
    stage_ops: f64,
    sample_work: f64,
) -> Result<(), SimError> {
    let stages = match o.integrator {
        Integrator::Rk4 => 4.0,
        Integrator::Euler => 1.0,
        Integrator::Dopri5 => return Ok(()),
    };
    let work = steps * stages * stage_ops + sample_work;
    if work > MAX_WORK {
        return Err(SimError::InvalidOption {
            key: "simulation.dt",
            message: format!(
                "t_final / dt = {steps:.0} steps of {} operations would take {} \
                 operations, more than the limit of {} (about half a minute): raise \
                 simulation.dt or shorten simulation.t_final",
                Short(stages * stage_ops, 6),
                Short(work, 3),
                Short(MAX_WORK, 3)
            ),
        });
    }
    Ok(())
}

/// `dt` steps per period of the zero-order hold (0 without one); `Err` unless the
/// period is a whole multiple of `dt`.
fn hold_ticks(o: &SimOptions) -> Result<usize, SimError> {
    let Some(ts) = o.sample_period else {
        return Ok(0);
    };
    let ticks = ts / o.dt;
    if !(ts.is_finite() && ticks.round() >= 1.0 && (ticks - ticks.round()).abs() <= 1e-9 * ticks) {
        return Err(SimError::InvalidOption {
            key: "simulation.sample_period",
            message: format!("{ts} is not a positive whole multiple of dt = {}", o.dt),
        });
    }
    Ok(ticks.round() as usize)
}

/// Collects samples; owns the trajectory being built.
pub(crate) struct Recorder {
    traj: Trajectory,
    zbuf: Vec<f64>,
}

impl Recorder {
    fn new(n: usize, samples: usize, options: SimOptions) -> Recorder {
        Recorder {
            traj: Trajectory {
                n,
                t: Vec::with_capacity(samples),
                x: Vec::with_capacity(samples * n),
                u: Vec::with_capacity(samples),
                reference: Vec::with_capacity(samples),
                z: Vec::with_capacity(samples * n),
                v: Vec::with_capacity(samples),
                options,
                stats: SimStats::default(),
                estimated: Vec::new(),
            },
            zbuf: vec![0.0; n],
        }
    }

    pub fn stats(&mut self) -> &mut SimStats {
        &mut self.traj.stats
    }

    /// Stores the sample `(t, x, u)` with its reference, errors and `V`.
    pub fn push<C: ClosedLoop + ?Sized>(
        &mut self,
        system: &C,
        t: f64,
        x: &[f64],
        u: f64,
    ) -> Result<(), SimError> {
        finite(t, "u", u)?;
        let r = system.reference(t);
        finite(t, "reference", r)?;
        system.errors(t, x, &mut self.zbuf);
        let mut v = 0.0;
        for (i, &z) in self.zbuf.iter().enumerate() {
            if !z.is_finite() {
                return Err(SimError::NonFinite {
                    t,
                    quantity: format!("z{}", i + 1),
                    value: z,
                });
            }
            v += z * z;
        }
        let tr = &mut self.traj;
        tr.t.push(t);
        tr.x.extend_from_slice(x);
        tr.u.push(u);
        tr.reference.push(r);
        tr.z.extend_from_slice(&self.zbuf);
        tr.v.push(0.5 * v);
        Ok(())
    }

    fn finish(self) -> Trajectory {
        self.traj
    }
}

/// `Err(NonFinite)` unless `value` is finite.
#[inline]
pub(crate) fn finite(t: f64, quantity: &str, value: f64) -> Result<(), SimError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SimError::NonFinite {
            t,
            quantity: quantity.to_string(),
            value,
        })
    }
}

/// `Err(Diverged)` when some state is NaN, infinite or beyond `limit`.
#[inline]
pub(crate) fn check_state<C: ClosedLoop + ?Sized>(
    system: &C,
    t: f64,
    x: &[f64],
    limit: f64,
) -> Result<(), SimError> {
    for (i, &xi) in x.iter().enumerate() {
        if xi.is_nan() || xi.abs() > limit {
            return Err(SimError::Diverged {
                t,
                state: system.state_name(i),
                value: xi,
                limit,
            });
        }
    }
    Ok(())
}
