//! A law and its plant lowered together: the one owned value that code generation prints
//! and the simulation runs, with the one definition of what each input slot holds.

use super::filter::ReferenceFilter;
use super::{
    lower, lower_control, Construction, ControlForms, Op, Output, Program, ProgramError, Selection,
};
use crate::expr::{ExprId, Pool, SymId};

/// What an input slot of a lowered function holds.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Slot {
    /// Time `t`.
    Time,
    /// State `x[i]`.
    State(usize),
    /// Reference derivative `yr[j]`.
    Reference(usize),
    /// The control input `u` (plant model only).
    Input,
    /// Parameter `i`, in file order.
    Param(usize),
    /// Gain `k_{i+1}`.
    Gain(usize),
    /// The estimate `θ̂_j` of the `j`-th unknown (adaptive laws only).
    Estimate(usize),
    /// The adaptation gain `γ_j` of the `j`-th unknown (adaptive laws only).
    AdaptationGain(usize),
}

/// What an adaptive law adds to a [`LawSpec`]: the estimates, the adaptation gains and
/// the update law. Lists over unknowns follow `[controller] unknown`.
#[derive(Clone, Debug)]
pub struct AdaptationSpec {
    /// The estimates `NAME_hat` with their symbols: inputs of the law and the update law.
    pub estimates: Vec<(String, SymId)>,
    /// The adaptation gains `gamma_NAME`: name, symbol, value.
    pub gains: Vec<(String, SymId, f64)>,
    /// The update law `θ̂̇_j`, one expression per estimate.
    pub update_law: Vec<ExprId>,
    /// The nominal values of the unknowns: the estimates a deployed controller starts from.
    pub nominal: Vec<f64>,
    /// The position of each unknown in [`LawSpec::parameters`].
    pub parameters: Vec<usize>,
    /// Equal alternative forms of the `update_law` entries (one `Option` per estimate).
    pub update_law_expanded: Vec<Option<ExprId>>,
}

/// The lowered update law of an adaptive law, with its names.
#[derive(Clone, Debug)]
pub struct LoweredAdaptation {
    /// The estimates' names (`theta_hat`), in the order of `[controller] unknown`.
    pub estimates: Vec<String>,
    /// The adaptation gains `gamma_NAME` with their values.
    pub gains: Vec<Constant>,
    /// The nominal values of the unknowns, in the order of the estimates.
    pub nominal: Vec<f64>,
    /// The position of each unknown in [`Lowered::parameters`].
    pub parameters: Vec<usize>,
    /// The update law: one output `θ̂̇_j` per estimate.
    pub adapt: Program,
    /// What each input slot of `adapt` holds: the same order as the control law's.
    pub adapt_slots: Vec<Slot>,
}

/// A named constant of the law: a parameter or a gain, with its nominal value.
#[derive(Clone, Debug, PartialEq)]
pub struct Constant {
    /// The name in the system file.
    pub name: String,
    /// The nominal value.
    pub value: f64,
}

/// Everything needed to lower a law and its plant, borrowed from the pool that holds the
/// expressions. Symbols are [`SymId`]s of `pool`.
#[derive(Clone, Debug)]
pub struct LawSpec<'a> {
    /// The pool holding every expression below.
    pub pool: &'a Pool,
    /// The states in order, with their symbols.
    pub states: Vec<(String, SymId)>,
    /// The control input and its symbol.
    pub input: (String, SymId),
    /// The parameters in file order: name, symbol, nominal value.
    pub parameters: Vec<(String, SymId, f64)>,
    /// The gains `k1..kn`: name, symbol, nominal value.
    pub gains: Vec<(String, SymId, f64)>,
    /// The time symbol.
    pub time: SymId,
    /// Whether the law or the plant depends on `t` (then `t` comes first in every
    /// signature).
    pub uses_time: bool,
    /// The symbols of the reference and its first `n` derivatives (`yr[0..=n]`), when the
    /// reference is external.
    pub reference: Option<Vec<SymId>>,
    /// The control law `u` in terms of time, states, reference, parameters and gains.
    pub control: ExprId,
    /// An equal alternative form of `control` (its expanded normal form), emitted instead
    /// when it takes fewer operations.
    pub control_expanded: Option<ExprId>,
    /// The same law built by the Taylor-mode construction, lowered too and emitted instead
    /// when it takes fewer operations (see [`Construction`]).
    pub control_taylor: Option<ExprId>,
    /// Why `control` is not the symbolic recursion's DAG, when it is not: the recursion was
    /// stopped as too large and `control` is the Taylor-mode DAG itself.
    pub symbolic_unavailable: Option<String>,
    /// The plant model `ẋ_i` in terms of time, states, the input and parameters.
    pub dynamics: Vec<ExprId>,
    /// Alternative forms of the `dynamics` entries (empty, or one `Option` per state).
    pub dynamics_expanded: Vec<Option<ExprId>>,
    /// The error coordinates `z_1..z_n` (may be empty when nothing runs them).
    pub errors: Vec<ExprId>,
    /// The reference signal `y_r(t)`, when it is an expression (`None`: external).
    pub reference_signal: Option<ExprId>,
    /// The actuator range `(lo, hi)`, `lo < hi`, when `u` is clamped to it after the law.
    pub input_limits: Option<(f64, f64)>,
    /// The bandwidth `ω` of the reference filter, with an external reference.
    pub reference_filter: Option<f64>,
    /// The raw setpoint `r(t)` fed through the reference filter in the simulation.
    pub setpoint: Option<ExprId>,
    /// The estimator of an adaptive law (`None` for the other methods).
    pub adaptation: Option<AdaptationSpec>,
}

/// A law and its plant as straight-line programs, owning everything later stages read:
/// names, nominal values, and one [`Program`] per function with what each input slot
/// holds.
///
/// The code generator prints `control` and `dynamics`; the simulation runs all four.
#[derive(Clone, Debug)]
pub struct Lowered {
    /// The state names, in order.
    pub states: Vec<String>,
    /// The input's name.
    pub input: String,
    /// The parameters, in file order, with their nominal values.
    pub parameters: Vec<Constant>,
    /// The gains `k1..kn` with their values.
    pub gains: Vec<Constant>,
    /// Whether `t` is an argument of the generated functions.
    pub time: bool,
    /// Whether the reference is external (`yr[0..=n]` is an argument of the control law).
    pub external_reference: bool,
    /// The control law (one output).
    pub control: Program,
    /// What each input slot of `control` holds: `[t], x, [yr], [estimates], parameters,
    /// gains, [adaptation gains]`.
    pub control_slots: Vec<Slot>,
    /// The plant model (one output per state).
    pub dynamics: Program,
    /// What each input slot of `dynamics` holds: `[t], x, u, parameters`.
    pub dynamics_slots: Vec<Slot>,
    /// The error coordinates `z_1..z_n` (as many outputs as the spec had errors).
    pub errors: Program,
    /// What each input slot of `errors` holds: `t, x, [yr], parameters, gains`.
    pub errors_slots: Vec<Slot>,
    /// The reference signal `y_r(t)` (one output; 0 for an external reference).
    pub reference: Program,
    /// What each input slot of `reference` holds: `t, parameters`.
    pub reference_slots: Vec<Slot>,
    /// Which construction of the control law `control` is, and why.
    pub selection: Selection,
    /// The actuator range `(lo, hi)`, `lo < hi`: every target and the simulation return
    /// `min(max(u, lo), hi)` of the `control` program's `u`. The clamp is not part of
    /// `control` (nor of its op count).
    pub input_limits: Option<(f64, f64)>,
    /// The reference filter whose state is the `yr` array of `control` (external
    /// reference only).
    pub reference_filter: Option<ReferenceFilter>,
    /// The raw setpoint `r(t)` the simulation feeds through the filter: one output, with
    /// the slots of `reference` (`t, parameters`).
    pub setpoint: Option<Program>,
    /// The estimates and update law of an adaptive law (`None` for the other methods).
    pub adaptation: Option<LoweredAdaptation>,
}

impl Lowered {
    /// The number of states.
    pub fn n(&self) -> usize {
        self.states.len()
    }

    /// The input actually applied for the law's value `u`: `min(max(u, lo), hi)` with
    /// [`Lowered::input_limits`], `u` itself without them. (`f64::max`/`min`, like C's
    /// `fmax`/`fmin`: a NaN `u` becomes `lo`.)
    pub fn clamp(&self, u: f64) -> f64 {
        clamp(self.input_limits, u)
    }
}

/// `min(max(u, lo), hi)` with `limits`, `u` itself without.
pub fn clamp(limits: Option<(f64, f64)>, u: f64) -> f64 {
    match limits {
        Some((lo, hi)) => u.max(lo).min(hi),
        None => u,
    }
}

/// The input slots of a function, in the one order every target's signature follows:
/// `[t], x, [yr], [estimates], [u], parameters, [gains, adaptation gains]`. The estimates
/// come with the reference: every function that reads the reference reads them too.
fn slots(spec: &LawSpec, time: bool, reference: bool, input: bool, gains: bool) -> Vec<Slot> {
    let n = spec.states.len();
    let mut slots = Vec::new();
    if time {
        slots.push(Slot::Time);
    }
    slots.extend((0..n).map(Slot::State));
    if reference {
        if let Some(r) = &spec.reference {
            slots.extend((0..r.len()).map(Slot::Reference));
        }
        if let Some(a) = &spec.adaptation {
            slots.extend((0..a.estimates.len()).map(Slot::Estimate));
        }
    }
    if input {
        slots.push(Slot::Input);
    }
    slots.extend((0..spec.parameters.len()).map(Slot::Param));
    if gains {
        slots.extend((0..n).map(Slot::Gain));
        if let Some(a) = &spec.adaptation {
            slots.extend((0..a.gains.len()).map(Slot::AdaptationGain));
        }
    }
    slots
}

fn slot_symbol(spec: &LawSpec, slot: Slot) -> SymId {
    match slot {
        Slot::Time => spec.time,
        Slot::State(i) => spec.states[i].1,
        Slot::Reference(j) => spec
            .reference
            .as_ref()
            .expect("reference slot only with a reference")[j],
        Slot::Input => spec.input.1,
        Slot::Param(i) => spec.parameters[i].1,
        Slot::Gain(i) => spec.gains[i].1,
        Slot::Estimate(j) => adaptation(spec).estimates[j].1,
        Slot::AdaptationGain(j) => adaptation(spec).gains[j].1,
    }
}

fn adaptation<'s>(spec: &'s LawSpec) -> &'s AdaptationSpec {
    spec.adaptation
        .as_ref()
        .expect("estimate slots only with an adaptation")
}

/// Lowers the law (in the requested construction), the plant, the errors and the
/// reference signal of `spec`.
///
/// # Errors
/// [`ProgramError::UnknownSymbol`] when an expression mentions a symbol that is not an
/// input of its function, [`ProgramError::Input`] when the lists of `spec` do not fit
/// together, [`ProgramError::ConstructionUnavailable`] when the requested construction has
/// no law.
pub fn lower_law(spec: &LawSpec, construction: Construction) -> Result<Lowered, ProgramError> {
    check(spec)?;
    let has_time = spec.uses_time;
    let control_slots = slots(spec, has_time, true, false, true);
    let dynamics_slots = slots(spec, has_time, false, true, false);
    // The errors and the reference are run by the simulation only, always at a time `t`.
    let errors_slots = slots(spec, true, true, false, true);
    let reference_slots = slots(spec, true, false, false, false);
    let syms = |s: &[Slot]| -> Vec<SymId> { s.iter().map(|&s| slot_symbol(spec, s)).collect() };
    let (control, selection) = lower_control(
        spec.pool,
        &syms(&control_slots),
        &ControlForms {
            control: spec.control,
            expanded: spec.control_expanded,
            taylor: spec.control_taylor,
            symbolic_unavailable: spec.symbolic_unavailable.as_deref(),
        },
        construction,
    )?;
    let outputs: Vec<Output> = spec
        .dynamics
        .iter()
        .enumerate()
        .map(|(i, &f)| Output {
            factored: f,
            expanded: spec.dynamics_expanded.get(i).copied().flatten(),
        })
        .collect();
    let dynamics = lower(spec.pool, &syms(&dynamics_slots), &outputs)
        .map_err(|e| e.in_function("plant dynamics"))?;
    let errors: Vec<Output> = spec.errors.iter().map(|&z| Output::from(z)).collect();
    let errors = lower(spec.pool, &syms(&errors_slots), &errors)
        .map_err(|e| e.in_function("error coordinates"))?;
    let reference = match spec.reference_signal {
        Some(r) => lower(spec.pool, &syms(&reference_slots), &[Output::from(r)])
            .map_err(|e| e.in_function("reference"))?,
        None => Program::constant(0.0),
    };
    let setpoint = match spec.setpoint {
        Some(r) => Some(
            lower(spec.pool, &syms(&reference_slots), &[Output::from(r)])
                .map_err(|e| e.in_function("setpoint"))?,
        ),
        None => None,
    };
    if let Some(setpoint) = &setpoint {
        finite_constants(setpoint, "setpoint", &["simulation.setpoint".to_string()])?;
    }
    let state_keys: Vec<String> = spec
        .states
        .iter()
        .map(|(name, _)| format!("dynamics.{name}"))
        .collect();
    finite_constants(&control, "control law", &[])?;
    finite_constants(&dynamics, "plant dynamics", &state_keys)?;
    finite_constants(&errors, "error coordinates", &[])?;
    finite_constants(
        &reference,
        "reference",
        &["controller.reference".to_string()],
    )?;
    let adaptation = match &spec.adaptation {
        None => None,
        Some(a) => Some(lower_adaptation(
            spec.pool,
            a,
            &syms(&control_slots),
            &control_slots,
        )?),
    };
    let constants = |list: &[(String, SymId, f64)]| -> Vec<Constant> {
        list.iter()
            .map(|(name, _, value)| Constant {
                name: name.clone(),
                value: *value,
            })
            .collect()
    };
    Ok(Lowered {
        states: spec.states.iter().map(|s| s.0.clone()).collect(),
        input: spec.input.0.clone(),
        parameters: constants(&spec.parameters),
        gains: constants(&spec.gains),
        time: has_time,
        external_reference: spec.reference.is_some(),
        control,
        control_slots,
        dynamics,
        dynamics_slots,
        errors,
        errors_slots,
        reference,
        reference_slots,
        selection,
        input_limits: spec.input_limits,
        reference_filter: spec.reference_filter.map(|bandwidth| ReferenceFilter {
            bandwidth,
            n: spec.states.len(),
        }),
        setpoint,
        adaptation,
    })
}

/// The update law of an adaptive law, lowered over the control law's inputs `syms`
/// (`slots`): it takes the same arguments as the control law.
fn lower_adaptation(
    pool: &Pool,
    a: &AdaptationSpec,
    syms: &[SymId],
    slots: &[Slot],
) -> Result<LoweredAdaptation, ProgramError> {
    let outputs: Vec<Output> = a
        .update_law
        .iter()
        .enumerate()
        .map(|(j, &f)| Output {
            factored: f,
            expanded: a.update_law_expanded.get(j).copied().flatten(),
        })
        .collect();
    let adapt = lower(pool, syms, &outputs).map_err(|e| e.in_function("update law"))?;
    finite_constants(&adapt, "update law", &[])?;
    Ok(LoweredAdaptation {
        estimates: a.estimates.iter().map(|e| e.0.clone()).collect(),
        gains: a
            .gains
            .iter()
            .map(|(name, _, value)| Constant {
                name: name.clone(),
                value: *value,
            })
            .collect(),
        nominal: a.nominal.clone(),
        parameters: a.parameters.clone(),
        adapt,
        adapt_slots: slots.to_vec(),
    })
}

/// Every constant of `program` is a finite `f64`; `keys[o]` is the system-file key of
/// output `o` (when the list is shorter, `dynamics`, for a constant the design made).
fn finite_constants(
    program: &Program,
    function: &str,
    keys: &[String],
) -> Result<(), ProgramError> {
    let Some(bad) = program
        .nodes()
        .iter()
        .position(|op| matches!(op, Op::Const(c) if !c.is_finite()))
    else {
        return Ok(());
    };
    let Op::Const(value) = program.node(bad) else {
        unreachable!("found as a constant")
    };
    let key = program
        .outputs()
        .iter()
        .position(|&o| program.reaches(o, bad))
        .and_then(|o| keys.get(o).cloned())
        .unwrap_or_else(|| "dynamics".to_string());
    Err(ProgramError::Constant {
        function: function.to_string(),
        key,
        value: format!("{value}"),
        problem: "is not a finite f64",
    })
}

/// The lists of `spec` fit together: one equation (and at most one alternative) and one
/// gain per state, `n + 1` reference symbols.
fn check(spec: &LawSpec) -> Result<(), ProgramError> {
    let n = spec.states.len();
    let fits = |what: &str, len: usize, want: usize| {
        if len == want {
            Ok(())
        } else {
            Err(ProgramError::Input(format!("{len} {what} for {n} states")))
        }
    };
    fits("dynamics", spec.dynamics.len(), n)?;
    if !spec.dynamics_expanded.is_empty() {
        fits("expanded dynamics", spec.dynamics_expanded.len(), n)?;
    }
    fits("gains", spec.gains.len(), n)?;
    if let Some(r) = &spec.reference {
        fits("reference symbols", r.len(), n + 1)?;
    }
    if let Some(a) = &spec.adaptation {
        let p = a.estimates.len();
        if a.gains.len() != p
            || a.update_law.len() != p
            || a.update_law_expanded.len() != p
            || a.nominal.len() != p
            || a.parameters.len() != p
            || a.parameters.iter().any(|&i| i >= spec.parameters.len())
        {
            return Err(ProgramError::Input(format!(
                "{p} estimates with {} adaptation gains and {} update laws",
                a.gains.len(),
                a.update_law.len()
            )));
        }
    }
    Ok(())
}
