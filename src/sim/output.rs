//! What `baclns-codegen simulate` writes: the file set of a run and its metrics table.

use super::{
    to_csv, to_json, Metrics, RunInfo, SignalMetrics, SimError, Trajectory, V_TOLERANCE_TEXT,
};

/// The data file format of `simulate --format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ExportFormat {
    /// NAME.csv: a header line, then one row per sample (written by `sim::to_csv`).
    #[default]
    Csv,
    /// NAME.json: the run's settings, metrics and columns (written by `sim::to_json`).
    Json,
}

/// The files of a run as `(file name, contents)`: `NAME.csv` or `NAME.json`, then (with
/// the `plots` feature) one `NAME_<plot>.svg` per plot of [`plots::render`](super::plots::render),
/// where `NAME` is `info.system`.
///
/// # Errors
///
/// [`SimError::StateNames`] unless `info.states` has `n` entries; [`SimError::Plot`] when
/// a plot cannot be drawn.
pub fn run_files(
    traj: &Trajectory,
    metrics: &Metrics,
    info: &RunInfo,
    format: ExportFormat,
) -> Result<Vec<(String, String)>, SimError> {
    let name = &info.system;
    #[cfg_attr(not(feature = "plots"), allow(unused_mut))]
    let mut files = vec![match format {
        ExportFormat::Csv => (format!("{name}.csv"), to_csv(traj, &info.states)?),
        ExportFormat::Json => (format!("{name}.json"), to_json(traj, metrics, info)?),
    }];
    #[cfg(feature = "plots")]
    for (plot, svg) in super::plots::render(traj, info)? {
        files.push((format!("{name}_{plot}"), svg));
    }
    Ok(files)
}

/// A number with four significant digits, fixed-point in `[1e-3, 1e5)` and in exponent
/// notation elsewhere, without trailing zeros (`0.2281`, `12.3`, `-1.4e-12`, `0`).
pub fn short(x: f64) -> String {
    Short(x, 4).to_string()
}

/// Displays a number with a given count of significant digits (see [`short`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Short(pub f64, pub usize);

impl std::fmt::Display for Short {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Short(x, digits) = *self;
        let digits = digits.max(1);
        if x == 0.0 {
            return f.write_str("0");
        }
        if !x.is_finite() {
            return write!(f, "{x}");
        }
        let trim = |s: &str| {
            if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s.to_string()
            }
        };
        let a = x.abs();
        if (1e-3..1e5).contains(&a) {
            let decimals = (digits as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
            // Rounding can carry into a new digit (99999.5 -> "100000"); that is still right.
            f.write_str(&trim(&format!("{x:.decimals$}")))
        } else {
            let s = format!("{x:.prec$e}", prec = digits - 1);
            let (mantissa, exp) = s.split_once('e').expect("exponent notation");
            write!(f, "{}e{exp}", trim(mantissa))
        }
    }
}

/// The metrics of a run as a compact text table, as `simulate` prints it: a header line
/// naming the run, one row per state and one for `z1` (final value, `max |.|`, IAE, ISE,
/// ITAE, 2 % settling time, overshoot), then the control effort, the Lyapunov function,
/// and `linearization`, a line on the law's linearization at the origin, when there is
/// one.
pub fn metrics_table(
    traj: &Trajectory,
    metrics: &Metrics,
    info: &RunInfo,
    linearization: Option<&str>,
) -> String {
    let mut out = run_line(traj, info);
    out.push_str(&signal_table(metrics, info));
    out.push_str(&effort_lines(metrics, info));
    out.push_str(&lyapunov_line(metrics));
    out.push_str(&estimate_lines(metrics, info));
    if let Some(lin) = linearization {
        out.push_str(lin);
        out.push('\n');
    }
    out
}

/// The table's first line: the system, the law, the loop, the integrator and the grid,
/// and where a partial run stopped.
fn run_line(traj: &Trajectory, info: &RunInfo) -> String {
    let o = &traj.options;
    let mut out = format!(
        "{}: {} law, {}, {}, dt = {}, t_final = {}, {} steps\n",
        info.system,
        info.method,
        match (o.open_loop, o.sample_period) {
            (true, _) => "open loop (u = 0)".to_string(),
            (false, None) => "closed loop".to_string(),
            (false, Some(ts)) => format!(
                "closed loop with the law sampled every {} s and held (zero-order hold)",
                Short(ts, 6)
            ),
        },
        o.integrator,
        o.dt,
        o.t_final,
        traj.stats.steps
    );
    if let Some(&last) = traj.t.last() {
        if last < o.t_final {
            // A partial run (see `simulate_partial`): the figures are up to `last`.
            out.insert_str(
                out.len() - 1,
                &format!(", stopped at t = {} (figures up to there)", Short(last, 6)),
            );
        }
    }
    out
}

/// The header and one row per state and for `z1`.
fn signal_table(metrics: &Metrics, info: &RunInfo) -> String {
    let rows: Vec<(&str, &SignalMetrics)> = info
        .states
        .iter()
        .map(String::as_str)
        .zip(&metrics.states)
        .chain(std::iter::once(("z1", &metrics.z1)))
        .collect();
    let w = rows
        .iter()
        .map(|(n, _)| n.chars().count())
        .max()
        .unwrap_or(2)
        .max(6);
    let head = [
        "final",
        "max|.|",
        "IAE",
        "ISE",
        "ITAE",
        "settling",
        "overshoot",
    ];
    let mut out = format!("{:<w$}", "signal");
    for h in head {
        out.push_str(&format!(" {h:>10}"));
    }
    out.push('\n');
    for (name, m) in rows {
        out.push_str(&format!("{name:<w$}"));
        let over = m
            .overshoot_percent
            .map_or_else(|| "-".to_string(), |p| format!("{} %", short(p)));
        for cell in [
            short(m.final_value),
            short(m.max_abs),
            short(m.iae),
            short(m.ise),
            short(m.itae),
            short(m.settling_time),
            over,
        ] {
            out.push_str(&format!(" {cell:>10}"));
        }
        out.push('\n');
    }
    out
}

/// The control effort, and how much the input limits cut off when there are any.
fn effort_lines(metrics: &Metrics, info: &RunInfo) -> String {
    let c = &metrics.control;
    let mut out = format!(
        "control: peak |{u}| = {}, integral of {u}^2 dt = {}\n",
        short(c.peak_abs),
        short(c.integral_u2),
        u = info.input
    );
    if let Some(s) = &metrics.saturation {
        out.push_str(&format!(
            "saturation: {u} clamped to [{}, {}] for {} % of the time, peak unclamped |{u}| = {}\n",
            short(s.limits.0),
            short(s.limits.1),
            short(100.0 * s.time_fraction),
            short(s.peak_unclamped_abs),
            u = info.input
        ));
    }
    out
}

/// The Lyapunov function along the run and whether it stayed non-increasing.
fn lyapunov_line(metrics: &Metrics) -> String {
    let v = &metrics.lyapunov;
    let trend = match v.first_increase {
        None => format!("yes ({V_TOLERANCE_TEXT})"),
        Some(t) => format!(
            "no (first rise at t = {}, largest rise {}; {V_TOLERANCE_TEXT})",
            short(t),
            short(v.max_increase)
        ),
    };
    let v_text = if metrics.estimates.is_empty() {
        "1/2*sum(z_i^2)"
    } else {
        "1/2*sum(z_i^2) + 1/2*sum((theta_j - theta_hat_j)^2/gamma_j)"
    };
    format!(
        "V = {v_text}: {} at t = 0, {} at t_final, max {}, non-increasing: {trend}\n",
        short(v.initial),
        short(v.final_value),
        short(v.max)
    )
}

/// One line per estimate of an adaptive run: where it started and ended, against the
/// true value.
fn estimate_lines(metrics: &Metrics, info: &RunInfo) -> String {
    let mut out = String::new();
    let first = info.states.len().saturating_sub(metrics.estimates.len());
    for (name, e) in info.states[first..].iter().zip(&metrics.estimates) {
        out.push_str(&format!(
            "estimate {name}: {} at t = 0, {} at t_final, true value {}, error {} -> {}\n",
            short(e.initial),
            short(e.final_value),
            short(e.true_value),
            short(e.initial_error),
            short(e.final_error)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::short;

    #[test]
    fn short_numbers() {
        for (x, s) in [
            (0.0, "0"),
            (0.228_14, "0.2281"),
            (12.26, "12.26"),
            (12.3, "12.3"),
            (2.0, "2"),
            (-1.4e-12, "-1.4e-12"),
            (1234.56, "1235"),
            (123_456.0, "1.235e5"),
            (0.000_5, "5e-4"),
            (f64::NAN, "NaN"),
        ] {
            assert_eq!(short(x), s, "{x}");
        }
        assert_eq!(
            super::Short(0.173_000_000_000_000_01, 6).to_string(),
            "0.173"
        );
        assert_eq!(
            super::Short(3.986_141_433e258, 6).to_string(),
            "3.98614e258"
        );
        assert_eq!(super::Short(-1_000_586.593, 6).to_string(), "-1.00059e6");
    }
}
