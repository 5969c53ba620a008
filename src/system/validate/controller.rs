//! The number keys of `[controller]`: `gains`, `input_limits`, `sample_period` and
//! `reference_filter`.

use super::super::file::{Number, RawReferenceFilter};
use super::super::Parameter;
use super::numbers::{exact, toml_number};
use super::Validator;
use crate::error::{Error, Result};

impl Validator<'_> {
    /// `[controller] gains`: `n` positive finite numbers, `[1.0; n]` by default; interned as
    /// `k1..kn`.
    pub(super) fn gains(&mut self, raw: Option<&[Number]>) -> Result<Vec<Parameter>> {
        let n = self.n;
        let key = "controller.gains";
        let values: Vec<Number> = match raw {
            None => vec![Number::Float(1.0); n],
            Some(g) if g.len() != n => {
                return Err(Error::invalid_hint(
                    self.at(key),
                    format!("expected {n} gains (one per state), found {}", g.len()),
                    "write one positive number per state, or leave gains out to use 1.0 for each",
                ));
            }
            Some(g) => g.to_vec(),
        };
        let mut gains = Vec::with_capacity(n);
        for (i, v) in values.into_iter().enumerate() {
            let name = format!("k{}", i + 1);
            self.check_positive(key, &format!("gain {name} (entry {})", i + 1), v.to_f64())?;
            let sym = self.pool.symbol(&name);
            gains.push(Parameter {
                name,
                sym,
                value: v.to_f64(),
                exact: exact(v),
            });
        }
        Ok(gains)
    }

    /// `[controller] input_limits`: `[lo, hi]`, two finite numbers with `lo < hi`.
    pub(super) fn input_limits(&self, raw: Option<&[Number]>) -> Result<Option<(f64, f64)>> {
        let key = "controller.input_limits";
        let Some(raw) = raw else {
            return Ok(None);
        };
        let [lo, hi] = raw else {
            return Err(Error::invalid_hint(
                self.at(key),
                format!(
                    "expected two numbers [lo, hi], found {} {}",
                    raw.len(),
                    if raw.len() == 1 { "entry" } else { "entries" }
                ),
                "write the actuator range as input_limits = [lo, hi], e.g. [-2.0, 2.0]",
            ));
        };
        let (lo, hi) = (lo.to_f64(), hi.to_f64());
        self.check_finite(key, "the lower limit", lo)?;
        self.check_finite(key, "the upper limit", hi)?;
        if lo >= hi {
            return Err(Error::invalid_hint(
                self.at(key),
                format!(
                    "the lower limit {} is not below the upper limit {}",
                    toml_number(lo),
                    toml_number(hi)
                ),
                "write the range as [lo, hi] with lo < hi",
            ));
        }
        Ok(Some((lo, hi)))
    }

    /// `[controller] sample_period`: positive and finite when given.
    pub(super) fn sample_period(&self, raw: Option<Number>) -> Result<Option<f64>> {
        match raw {
            Some(ts) => {
                let key = "controller.sample_period";
                self.check_positive(key, "sample_period", ts.to_f64())?;
                Ok(Some(ts.to_f64()))
            }
            None => Ok(None),
        }
    }

    /// `[controller] reference_filter = { bandwidth = ω }`: `ω` positive and finite, and
    /// only with `reference = "external"` (the filter produces the external reference).
    pub(super) fn reference_filter(&self, raw: Option<&RawReferenceFilter>) -> Result<Option<f64>> {
        let Some(raw) = raw else {
            return Ok(None);
        };
        if !self.external {
            return Err(Error::invalid_hint(
                self.at("controller.reference_filter"),
                "a reference filter needs reference = \"external\"",
                "the filter turns a setpoint given at run time into y_r and its derivatives; with a reference expression the law computes those itself",
            ));
        }
        let w = raw.bandwidth.to_f64();
        self.check_positive("controller.reference_filter.bandwidth", "bandwidth", w)?;
        Ok(Some(w))
    }
}
