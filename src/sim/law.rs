//! A derived [`Law`] acting on its [`System`], as a [`ClosedLoop`] the simulation runs.
//!
//! [`LawLoop::new`] compiles four groups of expressions once, each into an [`Evaluator`]:
//!
//! | group | evaluated at | parameters |
//! |---|---|---|
//! | the control `u(t, x)` | every integrator stage | nominal (`[parameters]`) and the gains |
//! | the plant `f(t, x, u)` | every integrator stage | the plant's: nominal overridden by `[simulation.parameters]` |
//! | the errors `z_1..z_n` | every stored sample | nominal and the gains |
//! | the reference `y_r(t)` | every stored sample | nominal |
//!
//! So a `[simulation.parameters]` table studies the nominal law on a mismatched plant.
//!
//! The control is evaluated through the code generator's straight-line program
//! ([`codegen::lower_control`]) with the same [`Lowering`] selection as the generated code:
//! by default the cheaper of the symbolic law and its Taylor-mode construction
//! ([`LawLoop::selection`] says which), so a simulation runs what the generated code runs.
//!
//! With `reference = "external"` there is no reference signal to simulate with: the run
//! uses `y_r ≡ 0` (every `yr_k = 0`), which makes it a regulation run, and
//! [`LawLoop::external_reference`] says so (the command line prints a note).
//!
//! For `baclns` laws the errors are the paper's `x_1, z_1, …, z_{n−1}`, so `V = ½Σz²` is
//! the function that recursion would like to decrease; it carries no guarantee there.
//!
//! # Examples
//!
//! ```
//! use std::path::Path;
//! use baclns_codegen::design;
//! use baclns_codegen::sim::{simulate, LawLoop, Metrics};
//! use baclns_codegen::system::System;
//!
//! let mut sys = System::from_file("examples/pendulum.toml")?;
//! let law = design::derive(&mut sys)?;
//! let run = simulate(&LawLoop::new(&sys, &law), &LawLoop::options(&sys))?;
//! let metrics = Metrics::compute(&run);
//! assert!(metrics.lyapunov.non_increasing);
//! assert!(run.final_state().iter().all(|x| x.abs() < 1e-6));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::cell::RefCell;

use super::{ClosedLoop, Integrator, RunInfo, SimOptions};
use crate::codegen::lower::{LowerOptions, Program, Tape};
use crate::codegen::{self, ControlForms, Lowering, Selection};
use crate::design::Law;
use crate::expr::eval::DagTape;
use crate::expr::{ExprId, Pool, SymId};
use crate::report;
use crate::system::{self, Reference, System};

/// Compiled expressions evaluated at `(t, x[, u])`, with every other symbol bound once.
///
/// This is the one type through which the simulation evaluates expressions: either the
/// hash-consed DAG flattened into a [`DagTape`] (one slot per distinct node, evaluated in
/// order; [`Evaluator::new`]) or a lowered straight-line [`Program`] of the code generator
/// run through its [`Tape`] ([`Evaluator::from_program`]). Calls allocate nothing: the
/// symbol environment and the slots are scratch kept inside (so an `Evaluator` is not
/// `Sync`).
#[derive(Debug)]
pub struct Evaluator {
    backend: Backend,
    /// Where `t` goes in the environment (absent when a program does not read it).
    time: Option<usize>,
    states: Vec<Option<usize>>,
    input: Option<usize>,
    scratch: RefCell<Scratch>,
}

#[derive(Debug)]
enum Backend {
    Dag(DagTape),
    Program(Tape),
}

#[derive(Debug)]
struct Scratch {
    env: Vec<f64>,
    slots: Vec<f64>,
}

impl Evaluator {
    /// Compiles `roots`, whose free symbols are bound as follows: `time` and `states` (and
    /// `input`, when given) are the arguments of [`eval`](Self::eval); each `(symbol,
    /// value)` of `constants` is fixed; anything else evaluates to NaN.
    pub fn new(
        pool: &Pool,
        roots: &[ExprId],
        time: SymId,
        states: &[SymId],
        input: Option<SymId>,
        constants: &[(SymId, f64)],
    ) -> Evaluator {
        let tape = pool.tape(roots);
        let mut env = vec![f64::NAN; pool.symbol_count()];
        for &(s, v) in constants {
            env[s.index()] = v;
        }
        let slots = Vec::with_capacity(tape.len());
        Evaluator {
            backend: Backend::Dag(tape),
            time: Some(time.index()),
            states: states.iter().map(|s| Some(s.index())).collect(),
            input: input.map(SymId::index),
            scratch: RefCell::new(Scratch { env, slots }),
        }
    }

    /// Runs a lowered program (through its [`Tape`]) whose input slots hold the symbols
    /// [`Program::inputs`]: `time` and `states` (and `input`, when given) are the arguments
    /// of [`eval`](Self::eval), each `(symbol, value)` of `constants` is fixed, any other
    /// slot is NaN.
    pub fn from_program(
        program: &Program,
        time: SymId,
        states: &[SymId],
        input: Option<SymId>,
        constants: &[(SymId, f64)],
    ) -> Evaluator {
        let inputs = program.inputs();
        let slot = |s: SymId| inputs.iter().position(|&i| i == s);
        let mut env = vec![f64::NAN; inputs.len()];
        for &(s, v) in constants {
            if let Some(k) = slot(s) {
                env[k] = v;
            }
        }
        let tape = program.tape();
        let slots = vec![0.0; tape.n_regs()];
        Evaluator {
            time: slot(time),
            states: states.iter().map(|&s| slot(s)).collect(),
            input: input.and_then(slot),
            backend: Backend::Program(tape),
            scratch: RefCell::new(Scratch { env, slots }),
        }
    }

    /// The number of values [`eval`](Self::eval) writes.
    pub fn outputs(&self) -> usize {
        match &self.backend {
            Backend::Dag(t) => t.root_count(),
            Backend::Program(t) => t.n_outputs(),
        }
    }

    /// The number of instructions evaluated per call.
    pub fn len(&self) -> usize {
        match &self.backend {
            Backend::Dag(t) => t.len(),
            Backend::Program(t) => t.n_regs(),
        }
    }

    /// Whether there is nothing to evaluate.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Evaluates the roots at time `t`, state `x` and input `u` (ignored unless the
    /// evaluator was made with an input symbol) into `out`.
    ///
    /// # Panics
    ///
    /// If `x` has fewer entries than the evaluator has states or `out` fewer than
    /// [`outputs`](Self::outputs).
    #[inline]
    pub fn eval(&self, t: f64, x: &[f64], u: f64, out: &mut [f64]) {
        let mut scratch = self.scratch.borrow_mut();
        let Scratch { env, slots } = &mut *scratch;
        if let Some(s) = self.time {
            env[s] = t;
        }
        for (&s, &xi) in self.states.iter().zip(x) {
            if let Some(s) = s {
                env[s] = xi;
            }
        }
        if let Some(s) = self.input {
            env[s] = u;
        }
        match &self.backend {
            Backend::Dag(tape) => tape.eval_into(env, slots, out),
            Backend::Program(tape) => tape.eval(env, slots, out),
        }
    }
}

/// A derived law closing the loop around its plant: the [`ClosedLoop`] of a system file.
///
/// See the [module documentation](self) for which parameters each part uses and for the
/// behaviour with an external reference.
#[derive(Debug)]
pub struct LawLoop {
    control: Evaluator,
    dynamics: Evaluator,
    errors: Evaluator,
    reference: Evaluator,
    state_names: Vec<String>,
    external_reference: bool,
    selection: Selection,
}

impl LawLoop {
    /// Compiles `law` and the plant of `sys` (see the [module documentation](self)), the
    /// control with [`Lowering::Auto`].
    pub fn new(sys: &System, law: &Law) -> LawLoop {
        LawLoop::with_lowering(sys, law, Lowering::Auto)
            .expect("the automatic lowering of a derived law always exists")
    }

    /// [`LawLoop::new`] evaluating the control through the `lowering` the code generator
    /// would emit with the same option.
    ///
    /// # Errors
    /// When that lowering is not available for `law` (a symbolic law that was not built,
    /// a Taylor-mode construction that failed).
    pub fn with_lowering(sys: &System, law: &Law, lowering: Lowering) -> crate::Result<LawLoop> {
        let states = sys.state_syms();
        let mut nominal = sys.constant_values();
        let mut plant: Vec<(SymId, f64)> = sys
            .parameters
            .iter()
            .map(|p| p.sym)
            .zip(sys.plant_param_values())
            .collect();
        let external_reference = match &sys.reference {
            Reference::External { yr } => {
                nominal.extend(yr.iter().map(|&s| (s, 0.0)));
                plant.extend(yr.iter().map(|&s| (s, 0.0)));
                true
            }
            Reference::Expr(_) => false,
        };
        let pool = &sys.pool;
        let t = sys.time;
        // The control program's inputs, as the code generator orders them.
        let mut inputs = vec![t];
        inputs.extend(&states);
        if let Reference::External { yr } = &sys.reference {
            inputs.extend(yr);
        }
        inputs.extend(sys.parameters.iter().chain(&sys.gains).map(|p| p.sym));
        let (program, selection) = codegen::lower_control(
            pool,
            &inputs,
            &ControlForms {
                control: law.control,
                expanded: law.control_normal,
                taylor: law.control_taylor,
                symbolic_unavailable: law.symbolic_skipped.as_deref(),
            },
            lowering,
            &LowerOptions::default(),
        )?;
        Ok(LawLoop {
            control: Evaluator::from_program(&program, t, &states, None, &nominal),
            dynamics: Evaluator::new(pool, &sys.dynamics, t, &states, Some(sys.input.sym), &plant),
            errors: Evaluator::new(pool, &law.errors, t, &states, None, &nominal),
            reference: Evaluator::new(
                pool,
                &law.reference_derivatives[..1],
                t,
                &[],
                None,
                &nominal,
            ),
            state_names: sys.states.iter().map(|s| s.name.clone()).collect(),
            external_reference,
            selection,
        })
    }

    /// Which lowering of the control law the loop evaluates, and why.
    pub fn selection(&self) -> &Selection {
        &self.selection
    }

    /// Whether the system's reference is `"external"`, simulated as `y_r ≡ 0`.
    pub fn external_reference(&self) -> bool {
        self.external_reference
    }

    /// The evaluators of the control, the plant, the errors and the reference, in that
    /// order (for reporting their sizes).
    pub fn evaluators(&self) -> [&Evaluator; 4] {
        [&self.control, &self.dynamics, &self.errors, &self.reference]
    }

    /// The run options of the system file's `[simulation]` table (closed loop, every
    /// sample stored, the default divergence limit).
    pub fn options(sys: &System) -> SimOptions {
        let s = &sys.simulation;
        SimOptions {
            t_final: s.t_final,
            dt: s.dt,
            integrator: match s.integrator {
                system::Integrator::Rk4 => Integrator::Rk4,
                system::Integrator::Dopri5 => Integrator::Dopri5,
                system::Integrator::Euler => Integrator::Euler,
            },
            rtol: s.rtol,
            atol: s.atol,
            initial_state: s.initial_state.clone(),
            ..SimOptions::default()
        }
    }

    /// The names that label the exports and plots of a run of `law` on `sys`.
    pub fn run_info(sys: &System, law: &Law) -> RunInfo {
        let law_text = match report::control_text(sys, law) {
            Some(u) => format!("{} = {u}", sys.input.name),
            None => format!(
                "{} = (too large to print: {} DAG nodes)",
                sys.input.name,
                sys.pool.dag_size(&[law.control])
            ),
        };
        RunInfo {
            system: sys.name.clone(),
            method: law.method.name().to_string(),
            states: sys.states.iter().map(|s| s.name.clone()).collect(),
            input: sys.input.name.clone(),
            law: law_text,
        }
    }
}

impl ClosedLoop for LawLoop {
    fn n(&self) -> usize {
        self.state_names.len()
    }

    #[inline]
    fn control(&self, t: f64, x: &[f64]) -> f64 {
        let mut u = [0.0];
        self.control.eval(t, x, 0.0, &mut u);
        u[0]
    }

    #[inline]
    fn dynamics(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        self.dynamics.eval(t, x, u, dx);
    }

    fn reference(&self, t: f64) -> f64 {
        let mut r = [0.0];
        self.reference.eval(t, &[], 0.0, &mut r);
        r[0]
    }

    fn errors(&self, t: f64, x: &[f64], z: &mut [f64]) {
        self.errors.eval(t, x, 0.0, z);
    }

    fn state_name(&self, i: usize) -> String {
        self.state_names[i].clone()
    }
}
