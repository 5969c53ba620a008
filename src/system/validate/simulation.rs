//! The `[simulation]` table: horizon, step, initial state, tolerances, parameter
//! overrides, sampling and setpoint.

use super::super::file::RawSimulation;
use super::super::Simulation;
use super::deserialize::join_key;
use super::names::list;
use super::numbers::toml_number;
use super::Validator;
use crate::error::{Error, Result};

impl Validator<'_> {
    /// The `[simulation]` table, with the defaults that depend on `n` filled in.
    pub(super) fn simulation(
        &mut self,
        raw: RawSimulation,
        states: &[&str],
        params: &[&str],
        controller_period: Option<f64>,
        filter: bool,
    ) -> Result<Simulation> {
        let n = states.len();
        self.check_positive("simulation.t_final", "t_final", raw.t_final)?;
        self.check_positive("simulation.dt", "dt", raw.dt)?;
        if raw.dt > raw.t_final {
            return Err(Error::invalid(
                self.at("simulation.dt"),
                format!(
                    "dt = {} is larger than t_final = {}",
                    toml_number(raw.dt),
                    toml_number(raw.t_final)
                ),
            ));
        }
        let initial_state = match raw.initial_state {
            None => vec![0.0; n],
            Some(x0) => {
                let key = "simulation.initial_state";
                if x0.len() != n {
                    return Err(Error::invalid(
                        self.at(key),
                        format!("expected {n} values (one per state), found {}", x0.len()),
                    ));
                }
                for (i, v) in x0.iter().enumerate() {
                    self.check_finite(key, &format!("entry {} ({})", i + 1, states[i]), *v)?;
                }
                x0
            }
        };
        self.check_positive("simulation.rtol", "rtol", raw.rtol)?;
        self.check_positive("simulation.atol", "atol", raw.atol)?;
        let mut plant_parameters = Vec::new();
        for (name, value) in raw.parameters.unwrap_or_default() {
            let key = join_key("simulation.parameters", &name);
            if !params.contains(&name.as_str()) {
                return Err(Error::invalid_hint(
                    self.at(key),
                    format!("'{name}' is not a declared parameter"),
                    format!(
                        "overrides must name parameters of [parameters]: {}",
                        list(params)
                    ),
                ));
            }
            self.check_finite(&key, &format!("override of '{name}'"), value.to_f64())?;
            plant_parameters.push((name, value.to_f64()));
        }
        let sample_period = match (raw.sample_period, controller_period) {
            (Some(ts), _) => {
                let key = "simulation.sample_period";
                self.check_positive(key, "sample_period", ts.to_f64())?;
                self.check_multiple_of_dt(key, ts.to_f64(), raw.dt)?;
                Some(ts.to_f64())
            }
            (None, Some(ts)) => {
                self.check_multiple_of_dt("controller.sample_period", ts, raw.dt)?;
                Some(ts)
            }
            (None, None) => None,
        };
        let setpoint = match raw.setpoint {
            None => None,
            Some(src) => Some(self.setpoint(&src, params, filter)?),
        };
        Ok(Simulation {
            t_final: raw.t_final,
            dt: raw.dt,
            initial_state,
            integrator: raw.integrator,
            rtol: raw.rtol,
            atol: raw.atol,
            plant_parameters,
            sample_period,
            setpoint,
            initial_estimate: Vec::new(),
        })
    }

    /// A sampling period must hold the input over a whole number of integration steps.
    fn check_multiple_of_dt(&self, key: &str, ts: f64, dt: f64) -> Result<()> {
        let ticks = ts / dt;
        if ticks.round() >= 1.0 && (ticks - ticks.round()).abs() <= 1e-9 * ticks {
            return Ok(());
        }
        Err(Error::invalid_hint(
            self.at(key),
            format!(
                "sample_period = {} is not a whole multiple of [simulation] dt = {}",
                toml_number(ts),
                toml_number(dt)
            ),
            "the simulation holds u over whole integration steps: choose dt so that sample_period / dt is an integer (or set [simulation] sample_period)",
        ))
    }
}
