//! A lowered law acting on its lowered plant, as a [`ClosedLoop`] the simulation runs.
//!
//! [`LawLoop::new`] binds the four programs of a [`Lowered`] once, each into an
//! [`Evaluator`]:
//!
//! | program | evaluated at | parameters |
//! |---|---|---|
//! | the control `u(t, x)` | every integrator stage | nominal and the gains |
//! | the plant `f(t, x, u)` | every integrator stage | the plant's (nominal, or overridden) |
//! | the errors `z_1..z_n` | every stored sample | nominal and the gains |
//! | the reference `y_r(t)` | every stored sample | nominal |
//!
//! These are the programs the code generator prints, so a simulation runs what the
//! generated code computes, for the control law and for the plant model. With plant
//! parameters that differ from the nominal ones, a run studies the nominal law on a
//! mismatched plant.
//!
//! With `[controller] input_limits` the control is clamped to `[lo, hi]` after the law, as
//! in every generated target; [`LawLoop::saturation`] reports how much the clamp cut off.
//!
//! With an external reference there is no reference signal to simulate with: the run
//! uses `y_r ≡ 0` (every `yr_k = 0`), which makes it a regulation run, and
//! [`LawLoop::external_reference`] says so. With a reference filter and a `[simulation]
//! setpoint`, [`LawLoop::with_setpoint_hold`] drives the filter instead: the setpoint is
//! sampled every hold period and held, the filter state (which starts at rest at 0) is
//! advanced by its exact step, and `yr` at any `t` is the filter state there.

use std::cell::RefCell;

use super::{ClosedLoop, SaturationMetrics, Trajectory};
use crate::program::{clamp, Lowered, Program, ReferenceFilter, Selection, Slot, Tape};

/// One lowered program evaluated at `(t, x[, u])`, with every other input slot bound once.
///
/// Calls allocate nothing: the input values and the registers are scratch kept inside
/// (so an `Evaluator` is not `Sync`).
#[derive(Debug)]
pub struct Evaluator {
    tape: Tape,
    /// Where `t` goes among the inputs (absent when the program does not read it).
    time: Option<usize>,
    /// Where each state goes among the inputs.
    states: Vec<Option<usize>>,
    /// Where the input `u` goes (plant programs only).
    input: Option<usize>,
    /// Where each reference component `yr_j` goes.
    references: Vec<usize>,
    scratch: RefCell<Scratch>,
}

#[derive(Debug)]
struct Scratch {
    inputs: Vec<f64>,
    regs: Vec<f64>,
}

impl Evaluator {
    /// Binds `program`, whose input slots hold `slots`: time, states and the input are the
    /// arguments of [`eval`](Self::eval); parameter `i` is `parameters[i]`, gain `i` is
    /// `gains[i]`, and every reference slot is 0.
    pub fn new(program: &Program, slots: &[Slot], parameters: &[f64], gains: &[f64]) -> Evaluator {
        Evaluator::adaptive(program, slots, parameters, gains, &[])
    }

    /// [`Evaluator::new`] for a program of an adaptive law: estimate `j` is state `n + j` of
    /// the state passed to [`eval`](Self::eval) (after the `n` plant states), adaptation
    /// gain `j` is `adaptation_gains[j]`.
    pub fn adaptive(
        program: &Program,
        slots: &[Slot],
        parameters: &[f64],
        gains: &[f64],
        adaptation_gains: &[f64],
    ) -> Evaluator {
        let n_states = slots.iter().filter(|s| matches!(s, Slot::State(_))).count();
        let n_estimates = slots
            .iter()
            .filter(|s| matches!(s, Slot::Estimate(_)))
            .count();
        let mut time = None;
        let mut states = vec![None; n_states + n_estimates];
        let mut input = None;
        let mut references = Vec::new();
        let mut inputs = vec![0.0; slots.len()];
        for (k, slot) in slots.iter().enumerate() {
            match *slot {
                Slot::Time => time = Some(k),
                Slot::State(i) => states[i] = Some(k),
                Slot::Input => input = Some(k),
                Slot::Reference(j) => {
                    inputs[k] = 0.0;
                    if references.len() <= j {
                        references.resize(j + 1, usize::MAX);
                    }
                    references[j] = k;
                }
                Slot::Param(i) => inputs[k] = parameters[i],
                Slot::Gain(i) => inputs[k] = gains[i],
                Slot::Estimate(j) => states[n_states + j] = Some(k),
                Slot::AdaptationGain(j) => inputs[k] = adaptation_gains[j],
            }
        }
        let tape = program.tape();
        let regs = vec![0.0; tape.n_regs()];
        Evaluator {
            tape,
            time,
            states,
            input,
            references,
            scratch: RefCell::new(Scratch { inputs, regs }),
        }
    }

    /// Binds the reference components `yr_0, yr_1, …` for the next calls (components
    /// the program does not read are skipped).
    pub fn set_reference(&self, yr: &[f64]) {
        let mut scratch = self.scratch.borrow_mut();
        for (&k, &v) in self.references.iter().zip(yr) {
            if k != usize::MAX {
                scratch.inputs[k] = v;
            }
        }
    }

    /// The number of instructions evaluated per call.
    pub fn len(&self) -> usize {
        self.tape.n_regs()
    }

    /// Whether there is nothing to evaluate.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Evaluates the program at time `t`, state `x` and input `u` (ignored unless the
    /// program reads the input) into `out`.
    ///
    /// # Panics
    ///
    /// If `x` has fewer entries than the program has states or `out` fewer than it has
    /// outputs.
    #[inline]
    pub fn eval(&self, t: f64, x: &[f64], u: f64, out: &mut [f64]) {
        let mut scratch = self.scratch.borrow_mut();
        let Scratch { inputs, regs } = &mut *scratch;
        if let Some(k) = self.time {
            inputs[k] = t;
        }
        for (&k, &xi) in self.states.iter().zip(x) {
            if let Some(k) = k {
                inputs[k] = xi;
            }
        }
        if let Some(k) = self.input {
            inputs[k] = u;
        }
        self.tape.eval(inputs, regs, out);
    }
}

/// A lowered law closing the loop around its lowered plant: the [`ClosedLoop`] of a
/// system file.
///
/// See the module documentation for which parameters each part uses and for the
/// behaviour with an external reference.
#[derive(Debug)]
pub struct LawLoop {
    control: Evaluator,
    dynamics: Evaluator,
    errors: Evaluator,
    reference: Evaluator,
    /// The estimator of an adaptive law: the update law, and for each unknown its true
    /// value (the plant's) and `1/√γ`, which scales its estimation error into `V`.
    estimator: Option<Estimator>,
    /// The plant's states, then (adaptive laws) the estimates.
    state_names: Vec<String>,
    external_reference: bool,
    selection: Selection,
    input_limits: Option<(f64, f64)>,
    /// The reference filter and the setpoint program, when the law has both.
    filter: Option<(ReferenceFilter, Evaluator)>,
    /// The filter driven by the setpoint, once [`LawLoop::with_setpoint_hold`] set it up.
    drive: Option<FilterDrive>,
}

/// The reference filter driven by a setpoint sampled every `hold` seconds: its state at
/// the hold points, computed as far as the run has asked for.
#[derive(Debug)]
struct FilterDrive {
    hold: f64,
    /// `w(k · hold)` for `k = 0..`, `n + 1` values each.
    states: RefCell<Vec<f64>>,
    /// The filter state at the last time asked for.
    current: RefCell<Vec<f64>>,
}

/// The estimator of an adaptive law in a [`LawLoop`].
#[derive(Debug)]
struct Estimator {
    /// The update law `θ̂̇(t, x, θ̂)`.
    adapt: Evaluator,
    /// The plant's values of the unknowns.
    truth: Vec<f64>,
    /// `1/√γ_j` of every unknown.
    scale: Vec<f64>,
    /// The number of the plant's states.
    n: usize,
}

impl LawLoop {
    /// Binds the programs of `law`; the plant runs with `plant_parameters` (one value per
    /// parameter, in file order), everything else with the nominal values.
    ///
    /// For an adaptive law the loop is plant and estimator: its state is the plant's
    /// state followed by the estimates, whose derivative is the update law, and the plant's
    /// values of the unknowns are their true values ([`ClosedLoop::estimated`]).
    ///
    /// # Panics
    /// When `plant_parameters` does not have one value per parameter.
    pub fn new(law: &Lowered, plant_parameters: &[f64]) -> LawLoop {
        assert_eq!(
            plant_parameters.len(),
            law.parameters.len(),
            "one plant parameter value per parameter"
        );
        let nominal: Vec<f64> = law.parameters.iter().map(|p| p.value).collect();
        let gains: Vec<f64> = law.gains.iter().map(|g| g.value).collect();
        let gammas: Vec<f64> = law
            .adaptation
            .iter()
            .flat_map(|a| a.gains.iter().map(|g| g.value))
            .collect();
        let bind = |program: &Program, slots: &[Slot], parameters: &[f64], gains: &[f64]| {
            Evaluator::adaptive(program, slots, parameters, gains, &gammas)
        };
        let estimator = law.adaptation.as_ref().map(|a| Estimator {
            adapt: bind(&a.adapt, &a.adapt_slots, &nominal, &gains),
            truth: a.parameters.iter().map(|&i| plant_parameters[i]).collect(),
            scale: gammas.iter().map(|g| 1.0 / g.sqrt()).collect(),
            n: law.n(),
        });
        let mut state_names = law.states.clone();
        if let Some(a) = &law.adaptation {
            state_names.extend(a.estimates.iter().cloned());
        }
        LawLoop {
            control: bind(&law.control, &law.control_slots, &nominal, &gains),
            dynamics: Evaluator::new(&law.dynamics, &law.dynamics_slots, plant_parameters, &[]),
            errors: bind(&law.errors, &law.errors_slots, &nominal, &gains),
            reference: Evaluator::new(&law.reference, &law.reference_slots, &nominal, &[]),
            estimator,
            state_names,
            external_reference: law.external_reference,
            selection: law.selection.clone(),
            input_limits: law.input_limits,
            filter: law
                .reference_filter
                .zip(law.setpoint.as_ref())
                .map(|(f, r)| (f, Evaluator::new(r, &law.reference_slots, &nominal, &[]))),
            drive: None,
        }
    }

    /// Drives the reference filter with the setpoint sampled every `hold` seconds and
    /// held in between (the simulation's `dt`, or the sample period of a zero-order hold),
    /// so that the law sees the filter state as its `yr`. Without a filter and a setpoint
    /// the loop is unchanged (`y_r ≡ 0`).
    pub fn with_setpoint_hold(mut self, hold: f64) -> LawLoop {
        if let Some((f, _)) = &self.filter {
            let rest = vec![0.0; f.n + 1];
            self.drive = Some(FilterDrive {
                hold,
                states: RefCell::new(rest.clone()),
                current: RefCell::new(rest),
            });
            self.bind_reference(0.0);
        }
        self
    }

    fn setpoint(&self, t: f64) -> f64 {
        let (_, r) = self
            .filter
            .as_ref()
            .expect("a driven filter has a setpoint");
        let mut out = [0.0];
        r.eval(t, &[], 0.0, &mut out);
        out[0]
    }

    /// Advances the driven filter to `t` and binds its state as the `yr` of the control
    /// and the errors.
    fn bind_reference(&self, t: f64) {
        let (Some(d), Some((f, _))) = (&self.drive, &self.filter) else {
            return;
        };
        let m = f.n + 1;
        // The hold interval of t; a t that is a hold point up to rounding is that point.
        let k = ((t / d.hold) * (1.0 + 1e-12)).floor().max(0.0) as usize;
        let mut states = d.states.borrow_mut();
        while states.len() / m <= k {
            let j = states.len() / m - 1;
            let mut w = states[j * m..].to_vec();
            f.step(&mut w, self.setpoint(j as f64 * d.hold), d.hold);
            states.extend_from_slice(&w);
        }
        let mut current = d.current.borrow_mut();
        current.copy_from_slice(&states[k * m..(k + 1) * m]);
        let tau = t - k as f64 * d.hold;
        if tau > 0.0 {
            f.step(&mut current, self.setpoint(k as f64 * d.hold), tau);
        }
        self.control.set_reference(&current);
        self.errors.set_reference(&current);
    }

    /// The actuator range `(lo, hi)` that [`ClosedLoop::control`] clamps the law to.
    pub fn input_limits(&self) -> Option<(f64, f64)> {
        self.input_limits
    }

    /// The law's value at `(t, x)` before the clamp to the input limits (what
    /// [`ClosedLoop::control`] returns when there are none).
    #[inline]
    pub fn unclamped_control(&self, t: f64, x: &[f64]) -> f64 {
        self.bind_reference(t);
        let mut u = [0.0];
        self.control.eval(t, x, 0.0, &mut u);
        u[0]
    }

    /// The saturation figures of a closed-loop run `traj` of this loop: the unclamped law
    /// at every stored sample against the input limits. `None` without limits or for an
    /// open-loop run.
    pub fn saturation(&self, traj: &Trajectory) -> Option<SaturationMetrics> {
        let limits = self.input_limits?;
        if traj.options.open_loop || traj.is_empty() {
            return None;
        }
        let raw: Vec<f64> = (0..traj.len())
            .map(|k| self.unclamped_control(traj.t[k], traj.state(k)))
            .collect();
        Some(SaturationMetrics::compute(&traj.t, &raw, limits))
    }

    /// Which construction of the control law the loop evaluates, and why.
    pub fn selection(&self) -> &Selection {
        &self.selection
    }

    /// Whether the system's reference is external, simulated as `y_r ≡ 0`.
    pub fn external_reference(&self) -> bool {
        self.external_reference
    }

    /// The evaluators of the control, the plant, the errors and the reference, in that
    /// order (for reporting their sizes).
    pub fn evaluators(&self) -> [&Evaluator; 4] {
        [&self.control, &self.dynamics, &self.errors, &self.reference]
    }
}

impl ClosedLoop for LawLoop {
    fn n(&self) -> usize {
        self.state_names.len()
    }

    #[inline]
    fn control(&self, t: f64, x: &[f64]) -> f64 {
        // The same clamp as every generated target: min(max(u, lo), hi).
        clamp(self.input_limits, self.unclamped_control(t, x))
    }

    #[inline]
    fn dynamics(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        match &self.estimator {
            None => self.dynamics.eval(t, x, u, dx),
            Some(e) => {
                let (plant, estimates) = dx.split_at_mut(e.n);
                self.dynamics.eval(t, x, u, plant);
                e.adapt.eval(t, x, 0.0, estimates);
            }
        }
    }

    fn reference(&self, t: f64) -> f64 {
        if let Some(d) = &self.drive {
            self.bind_reference(t);
            return d.current.borrow()[0];
        }
        let mut r = [0.0];
        self.reference.eval(t, &[], 0.0, &mut r);
        r[0]
    }

    fn errors(&self, t: f64, x: &[f64], z: &mut [f64]) {
        self.bind_reference(t);
        self.errors.eval(t, x, 0.0, z);
        if let Some(e) = &self.estimator {
            for (j, (&truth, &scale)) in e.truth.iter().zip(&e.scale).enumerate() {
                z[e.n + j] = (truth - x[e.n + j]) * scale;
            }
        }
    }

    fn estimated(&self) -> &[f64] {
        self.estimator.as_ref().map_or(&[], |e| &e.truth)
    }

    fn state_name(&self, i: usize) -> String {
        self.state_names[i].clone()
    }

    fn stage_ops(&self) -> usize {
        self.control.len()
            + self.dynamics.len()
            + self.estimator.as_ref().map_or(0, |e| e.adapt.len())
    }

    fn sample_ops(&self) -> usize {
        self.errors.len() + self.reference.len()
    }
}
