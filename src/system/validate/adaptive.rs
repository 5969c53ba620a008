//! The keys of adaptive backstepping: `[controller] unknown`, `adaptation_gains` and
//! `[simulation] initial_estimate`, and the names they reserve (`NAME_hat`, `gamma_NAME`).
//!
//! Whether the unknowns enter the equations affinely is a question about the chain, so it
//! is decided by the design ([`crate::design::adaptive`]), not here.

use std::collections::HashMap;

use super::super::file::Number;
use super::super::{Method, Parameter, Reference, Symbol, Unknown};
use super::deserialize::join_key;
use super::names::{list, Role};
use super::numbers::exact;
use super::Validator;
use crate::error::{Error, Result};

/// The raw adaptive keys of one file, as deserialized.
pub(super) struct RawAdaptive<'r> {
    /// `[controller] method`.
    pub method: Method,
    /// `[controller] unknown`.
    pub unknown: Option<&'r [String]>,
    /// `[controller] adaptation_gains`.
    pub gains: Option<&'r [Number]>,
    /// `[simulation] initial_estimate`.
    pub initial_estimate: Option<&'r [Number]>,
    /// `[controller] reference` as written (for the column of an unknown it mentions).
    pub reference_src: &'r str,
}

/// The plural ending of a count of `k`.
fn plural(k: usize) -> &'static str {
    if k == 1 {
        ""
    } else {
        "s"
    }
}

/// The name of the estimate of the unknown `name`.
pub(crate) fn estimate_name(name: &str) -> String {
    format!("{name}_hat")
}

/// The name of the adaptation gain of the unknown `name`.
pub(crate) fn gain_name(name: &str) -> String {
    format!("gamma_{name}")
}

impl Validator<'_> {
    /// Validates the adaptive keys: returns the unknowns (empty unless the method is
    /// adaptive) and `θ̂(0)`.
    ///
    /// `declared` holds every state, input and parameter name with its role, `parameters`
    /// the parameters in file order.
    pub(super) fn unknowns(
        &mut self,
        raw: &RawAdaptive,
        parameters: &[Parameter],
        declared: &HashMap<&str, Role>,
        reference: &Reference,
    ) -> Result<(Vec<Unknown>, Vec<f64>)> {
        if raw.method != Method::Adaptive {
            self.reject_adaptive_keys(raw)?;
            return Ok((Vec::new(), Vec::new()));
        }
        let unknown = raw.unknown.unwrap_or_default();
        let params = self.unknown_parameters(unknown, parameters, declared)?;
        self.reserved_names(unknown, declared)?;
        let unknowns = self.unknowns_with_gains(raw.gains, unknown, &params)?;
        self.check_reference_known(raw.reference_src, reference, &unknowns, parameters)?;
        let initial = self.initial_estimate(raw.initial_estimate, unknown, &params, parameters)?;
        Ok((unknowns, initial))
    }

    /// Without method = "adaptive", none of its keys may be given.
    fn reject_adaptive_keys(&self, raw: &RawAdaptive) -> Result<()> {
        let only = |key: &str, what: &str| {
            Err(Error::invalid_hint(
                self.at(key),
                format!("{what} is used only by method = \"adaptive\""),
                "set [controller] method = \"adaptive\" to estimate parameters online, or remove the key",
            ))
        };
        if raw.unknown.is_some() {
            return only("controller.unknown", "unknown");
        }
        if raw.gains.is_some() {
            return only("controller.adaptation_gains", "adaptation_gains");
        }
        if raw.initial_estimate.is_some() {
            return only("simulation.initial_estimate", "initial_estimate");
        }
        Ok(())
    }

    /// `[controller] unknown`: at least one name, each a declared parameter listed once;
    /// returns their indices in `parameters`.
    fn unknown_parameters(
        &self,
        unknown: &[String],
        parameters: &[Parameter],
        declared: &HashMap<&str, Role>,
    ) -> Result<Vec<usize>> {
        let key = "controller.unknown";
        let names: Vec<&str> = parameters.iter().map(|p| p.name.as_str()).collect();
        let names_hint = || {
            format!(
                "list the parameters whose true value is unknown, e.g. unknown = [\"{}\"]; the parameters are: {}",
                names.first().copied().unwrap_or("theta"),
                list(&names)
            )
        };
        if unknown.is_empty() {
            return Err(Error::invalid_hint(
                self.at(key),
                "method = \"adaptive\" needs at least one unknown parameter",
                names_hint(),
            ));
        }
        let mut params = Vec::with_capacity(unknown.len());
        for (i, name) in unknown.iter().enumerate() {
            let entry = format!("entry {} ('{name}')", i + 1);
            let Some(p) = parameters.iter().position(|p| p.name == *name) else {
                let what = match declared.get(name.as_str()) {
                    Some(Role::State) => "is a state, not a parameter",
                    Some(Role::Input) => "is the input, not a parameter",
                    _ => "is not a declared parameter",
                };
                return Err(Error::invalid_hint(
                    self.at(key),
                    format!("{entry} {what}"),
                    names_hint(),
                ));
            };
            if params.contains(&p) {
                return Err(Error::invalid(
                    self.at(key),
                    format!("{entry} is listed twice"),
                ));
            }
            params.push(p);
        }
        Ok(params)
    }

    /// `[controller] adaptation_gains`: one positive finite number per unknown, 1.0 each by
    /// default; interns each unknown's estimate `NAME_hat` and gain `gamma_NAME`.
    fn unknowns_with_gains(
        &mut self,
        gains: Option<&[Number]>,
        unknown: &[String],
        params: &[usize],
    ) -> Result<Vec<Unknown>> {
        let count = unknown.len();
        let gains: Vec<Number> = match gains {
            None => vec![Number::Float(1.0); count],
            Some(g) if g.len() != count => {
                return Err(Error::invalid_hint(
                    self.at("controller.adaptation_gains"),
                    format!(
                        "expected {count} adaptation gain{} (one per unknown), found {}",
                        plural(count),
                        g.len()
                    ),
                    "write one positive number per entry of unknown, in the same order, or leave adaptation_gains out to use 1.0 for each",
                ));
            }
            Some(g) => g.to_vec(),
        };
        let mut unknowns = Vec::with_capacity(count);
        for ((name, &param), gain) in unknown.iter().zip(params).zip(gains) {
            let gname = gain_name(name);
            self.check_positive(
                "controller.adaptation_gains",
                &format!("adaptation gain {gname}"),
                gain.to_f64(),
            )?;
            let ename = estimate_name(name);
            unknowns.push(Unknown {
                param,
                estimate: Symbol {
                    sym: self.pool.symbol(&ename),
                    name: ename,
                },
                gain: Parameter {
                    sym: self.pool.symbol(&gname),
                    name: gname,
                    value: gain.to_f64(),
                    exact: exact(gain),
                },
            });
        }
        Ok(unknowns)
    }

    /// The reference may not use an unknown: the law does not know its true value.
    fn check_reference_known(
        &self,
        reference_src: &str,
        reference: &Reference,
        unknowns: &[Unknown],
        parameters: &[Parameter],
    ) -> Result<()> {
        if let Reference::Expr(r) = reference {
            for u in unknowns {
                let p = &parameters[u.param];
                if self.pool.depends_on(*r, p.sym) {
                    let column = ident_columns(reference_src, &p.name)
                        .first()
                        .copied()
                        .unwrap_or(1);
                    return Err(Error::invalid_hint(
                        self.at("controller.reference").at_column(column),
                        format!(
                            "the reference uses the unknown '{}', whose true value the law does not know",
                            p.name
                        ),
                        "write the reference in t and known parameters only",
                    ));
                }
            }
        }
        Ok(())
    }

    /// `[simulation] initial_estimate`: one finite number per unknown, the nominal values
    /// by default.
    fn initial_estimate(
        &self,
        initial_estimate: Option<&[Number]>,
        unknown: &[String],
        params: &[usize],
        parameters: &[Parameter],
    ) -> Result<Vec<f64>> {
        let count = unknown.len();
        let initial = match initial_estimate {
            None => params.iter().map(|&p| parameters[p].value).collect(),
            Some(v) => {
                let key = "simulation.initial_estimate";
                if v.len() != count {
                    return Err(Error::invalid_hint(
                        self.at(key),
                        format!(
                            "expected {count} value{} (one per unknown), found {}",
                            plural(count),
                            v.len()
                        ),
                        "write one number per entry of [controller] unknown, in the same order, or leave initial_estimate out to start from the nominal values",
                    ));
                }
                let mut out = Vec::with_capacity(count);
                for (i, x) in v.iter().enumerate() {
                    let x = x.to_f64();
                    self.check_finite(
                        key,
                        &format!("entry {} ({})", i + 1, estimate_name(&unknown[i])),
                        x,
                    )?;
                    out.push(x);
                }
                out
            }
        };
        Ok(initial)
    }

    /// `NAME_hat` and `gamma_NAME` of every unknown are reserved: no state, input or
    /// parameter may use them.
    fn reserved_names(&self, unknown: &[String], declared: &HashMap<&str, Role>) -> Result<()> {
        for name in unknown {
            for (reserved, what) in [
                (estimate_name(name), "the estimate"),
                (gain_name(name), "the adaptation gain"),
            ] {
                let Some(&role) = declared.get(reserved.as_str()) else {
                    continue;
                };
                let key = match role {
                    Role::State => "states".to_string(),
                    Role::Input => "input".to_string(),
                    Role::Parameter => join_key("parameters", &reserved),
                };
                return Err(Error::invalid_hint(
                    self.at(key),
                    format!(
                        "{} '{reserved}' clashes with {what} of the unknown '{name}'",
                        role.word()
                    ),
                    format!(
                        "with {name} unknown, {} names its estimate and {} its adaptation gain; rename the {}",
                        estimate_name(name),
                        gain_name(name),
                        role.word()
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The 1-based character columns of every occurrence of the identifier `name` in `src`
/// (whole identifiers only: `theta` does not occur in `theta2`).
pub(crate) fn ident_columns(src: &str, name: &str) -> Vec<usize> {
    let chars: Vec<char> = src.chars().collect();
    let word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        if word(chars[i]) {
            let start = i;
            while i < chars.len() && word(chars[i]) {
                i += 1;
            }
            // A number such as 1e3 is a word too, but never equals an identifier.
            if chars[start..i].iter().copied().eq(name.chars()) {
                out.push(start + 1);
            }
        } else {
            i += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::ident_columns;

    #[test]
    fn whole_identifiers_only() {
        assert_eq!(
            ident_columns("theta*x1 + theta2 - sin(theta)", "theta"),
            vec![1, 25]
        );
        assert_eq!(
            ident_columns("a_theta + theta_", "theta"),
            Vec::<usize>::new()
        );
    }
}
