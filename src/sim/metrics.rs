//! Performance figures of a run.
//!
//! Every integral is the trapezoidal rule on the output grid, so the figures depend on
//! `dt` (and `output_every`) only through that quadrature.

use serde::Serialize;

use super::Trajectory;

/// `V` counts as non-increasing when no sample exceeds the one before it by more than
/// `V_TOLERANCE_REL` times the scale of the run so far: the largest of `V(0)`, the `V` of
/// the samples before, and `½ (|x|² + y_r²)` of the samples up to the rise's end (see
/// [`LyapunovMetrics`]).
/// Smaller rises are round-off and integration error, not a rise of `V`.
pub const V_TOLERANCE_REL: f64 = 1e-9;

/// How the tolerance of [`V_TOLERANCE_REL`] reads in the metrics table.
pub const V_TOLERANCE_TEXT: &str = "rises below 1e-9*max(V, (|x|^2 + y_r^2)/2) so far ignored";

/// Figures of one signal `e(t)`: a state `x_i` itself, or the tracking error `z_1`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignalMetrics {
    /// `e(t_final)`.
    pub final_value: f64,
    /// `max_t |e(t)|`.
    pub max_abs: f64,
    /// Integral of the absolute error, `IAE = ∫ |e| dt`.
    pub iae: f64,
    /// Integral of the squared error, `ISE = ∫ e² dt`.
    pub ise: f64,
    /// Integral of the time-weighted absolute error, `ITAE = ∫ t |e| dt`.
    pub itae: f64,
    /// The 2 % settling time: the first time after which `|e(t) − e(t_final)|` stays
    /// within 2 % of `D = max_t |e(t) − e(t_final)|`, the largest deviation from the final
    /// value (interpolated linearly between samples). For the usual decay from an initial
    /// offset `D = |e(0) − e(t_final)|`; taking the largest deviation also gives a
    /// meaningful figure for a signal that starts at its final value and makes an
    /// excursion (a velocity starting at rest). 0 for a constant signal. The final value
    /// is the one at `t_final`, so a run too short to settle reports a time near `t_final`.
    pub settling_time: f64,
    /// Overshoot in percent of the initial deviation `d0 = e(0) − e(t_final)`: how far the
    /// signal passes beyond its final value on the side opposite `d0`,
    /// `100 · max(0, max_t(−sign(d0) · (e(t) − e(t_final)))) / |d0|`. 0 for a monotone
    /// approach; `None` when `|d0| <= 1e-6 · D` (numerically zero), where it is undefined.
    pub overshoot_percent: Option<f64>,
}

/// Control effort.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlMetrics {
    /// `max_t |u(t)|`.
    pub peak_abs: f64,
    /// `∫ u² dt`.
    pub integral_u2: f64,
}

/// How much of a run the actuator range `[lo, hi]` of `[controller] input_limits` cut
/// off: figures of the law's value before the clamp.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SaturationMetrics {
    /// The range `[lo, hi]`.
    pub limits: (f64, f64),
    /// The fraction of `[0, t_final]` in which the unclamped law lies outside `[lo, hi]`
    /// (the trapezoidal rule on the indicator, as every integral here), in `[0, 1]`.
    pub time_fraction: f64,
    /// `max_t |u_law(t)|`, the peak of the unclamped law.
    pub peak_unclamped_abs: f64,
}

impl SaturationMetrics {
    /// The figures of the unclamped law `raw` sampled at the times `t` (same length, at
    /// least 1) against `limits = (lo, hi)`.
    ///
    /// # Panics
    ///
    /// If the lengths differ or are 0.
    pub fn compute(t: &[f64], raw: &[f64], limits: (f64, f64)) -> SaturationMetrics {
        assert!(
            t.len() == raw.len() && !raw.is_empty(),
            "a signal needs as many samples as times, at least one"
        );
        let (lo, hi) = limits;
        let saturated = |k: usize| f64::from(u8::from(!(lo..=hi).contains(&raw[k])));
        let span = t[t.len() - 1] - t[0];
        let time_fraction = if span > 0.0 {
            (trapezoid(t, saturated) / span).clamp(0.0, 1.0)
        } else {
            saturated(0)
        };
        SaturationMetrics {
            limits,
            time_fraction,
            peak_unclamped_abs: raw.iter().fold(0.0, |m: f64, u| m.max(u.abs())),
        }
    }
}

/// The Lyapunov function `V = ½ Σ z_i²` along the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LyapunovMetrics {
    /// `V(0)`.
    pub initial: f64,
    /// `V(t_final)`.
    pub final_value: f64,
    /// `max_t V(t)`.
    pub max: f64,
    /// Whether `V` is non-increasing along the samples: no rise
    /// `V(t_{k+1}) − V(t_k)` exceeds [`V_TOLERANCE_REL`]` · s_k`, where the scale `s_k` is
    /// the largest `V(t_j)` and `½ |x(t_j)|²` for `j <= k` (`V(0)` and the largest `V`
    /// seen so far, for a decaying `V` simply `V(0)`). The state term gives a scale to a
    /// run that starts with `V(0) = 0` (on the reference), where `V` should stay 0 and
    /// only rises by round-off (1e-26 for errors of 1e-13).
    pub non_increasing: bool,
    /// The largest increase `V(t_{k+1}) − V(t_k)` between consecutive samples (0 if none),
    /// including those within the tolerance.
    pub max_increase: f64,
    /// The first sample time at which `V` rose beyond the tolerance.
    pub first_increase: Option<f64>,
}

/// Everything [`Metrics::compute`] reports about a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// One entry per state, in state order, for `e = x_i`.
    pub states: Vec<SignalMetrics>,
    /// For the tracking error `e = z_1`.
    pub z1: SignalMetrics,
    /// Control effort (zero in open loop).
    pub control: ControlMetrics,
    /// The Lyapunov function.
    pub lyapunov: LyapunovMetrics,
    /// The saturation of the input, for a law with `input_limits` (`None` otherwise and
    /// from [`Metrics::compute`], which sees only the clamped input; see
    /// [`LawLoop::saturation`](super::LawLoop::saturation)).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation: Option<SaturationMetrics>,
    /// For an adaptive run, one entry per estimate (empty otherwise).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub estimates: Vec<EstimateMetrics>,
}

/// How an estimate of an adaptive run ended up against the true value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateMetrics {
    /// The true value (the plant's).
    pub true_value: f64,
    /// `θ̂(0)`.
    pub initial: f64,
    /// `θ̂(t_final)`.
    pub final_value: f64,
    /// `|θ − θ̂(0)|`.
    pub initial_error: f64,
    /// `|θ − θ̂(t_final)|`: the tuning-function design guarantees `z → 0`, not that the
    /// estimates converge (that needs persistent excitation).
    pub final_error: f64,
}

impl Metrics {
    /// Computes the figures of `traj`.
    ///
    /// # Panics
    ///
    /// If `traj` is empty (a trajectory from [`super::simulate`] never is).
    pub fn compute(traj: &Trajectory) -> Metrics {
        assert!(!traj.is_empty(), "metrics of an empty trajectory");
        let states = (0..traj.n)
            .map(|i| {
                let s: Vec<f64> = traj.state_series(i).collect();
                SignalMetrics::compute(&traj.t, &s)
            })
            .collect();
        let z1: Vec<f64> = traj.error_series(0).collect();
        Metrics {
            states,
            z1: SignalMetrics::compute(&traj.t, &z1),
            control: ControlMetrics {
                peak_abs: traj.u.iter().fold(0.0, |m, u| m.max(u.abs())),
                integral_u2: trapezoid(&traj.t, |k| traj.u[k] * traj.u[k]),
            },
            lyapunov: LyapunovMetrics::compute_scaled(&traj.t, &traj.v, &half_squares(traj)),
            saturation: None,
            estimates: estimate_metrics(traj),
        }
    }
}

/// The [`EstimateMetrics`] of every estimate of an adaptive run.
fn estimate_metrics(traj: &Trajectory) -> Vec<EstimateMetrics> {
    let m = traj.plant_n();
    let last = traj.len() - 1;
    traj.estimated
        .iter()
        .enumerate()
        .map(|(j, &truth)| {
            let initial = traj.x[m + j];
            let final_value = traj.x[last * traj.n + m + j];
            EstimateMetrics {
                true_value: truth,
                initial,
                final_value,
                initial_error: (truth - initial).abs(),
                final_error: (truth - final_value).abs(),
            }
        })
        .collect()
}

/// `½ |x(t_k)|²` for every sample `k`.
fn half_squares(traj: &Trajectory) -> Vec<f64> {
    (0..traj.len())
        .map(|k| {
            let r = traj.reference.get(k).copied().unwrap_or(0.0);
            0.5 * (traj.state(k).iter().map(|x| x * x).sum::<f64>() + r * r)
        })
        .collect()
}

/// `∫ g dt` by the trapezoidal rule, `g` given by sample index.
fn trapezoid(t: &[f64], g: impl Fn(usize) -> f64) -> f64 {
    let mut s = 0.0;
    let mut prev = match t.first() {
        Some(_) => g(0),
        None => return 0.0,
    };
    for k in 1..t.len() {
        let cur = g(k);
        s += 0.5 * (t[k] - t[k - 1]) * (prev + cur);
        prev = cur;
    }
    s
}

impl SignalMetrics {
    /// The figures of the signal `e` sampled at the times `t` (same length, at least 1).
    ///
    /// # Panics
    ///
    /// If the lengths differ or are 0.
    pub fn compute(t: &[f64], e: &[f64]) -> SignalMetrics {
        assert!(
            t.len() == e.len() && !e.is_empty(),
            "a signal needs as many samples as times, at least one"
        );
        let last = e.len() - 1;
        let fin = e[last];
        let max_abs = e.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let dev = |k: usize| (e[k] - fin).abs();
        let big = (0..e.len()).fold(0.0, |m: f64, k| m.max(dev(k)));

        let settling_time = if big > 0.0 {
            let band = 0.02 * big;
            match (0..e.len()).rev().find(|&k| dev(k) > band) {
                // dev(last) = 0 <= band, so j + 1 exists.
                Some(j) => {
                    let (a, b) = (dev(j), dev(j + 1));
                    let frac = if a > b { (a - band) / (a - b) } else { 1.0 };
                    t[j] + frac.clamp(0.0, 1.0) * (t[j + 1] - t[j])
                }
                None => t[0],
            }
        } else {
            t[0]
        };

        let d0 = e[0] - fin;
        // A deviation below a millionth of the largest one is rounding (a signal that starts
        // at 0 and ends at 1e-9), not an offset to measure the overshoot against.
        let overshoot_percent = if d0.abs() > 1e-6 * big && d0 != 0.0 {
            let beyond = e
                .iter()
                .fold(0.0, |m: f64, &v| m.max(-d0.signum() * (v - fin)));
            Some(100.0 * beyond / d0.abs())
        } else {
            None
        };

        SignalMetrics {
            final_value: fin,
            max_abs,
            iae: trapezoid(t, |k| e[k].abs()),
            ise: trapezoid(t, |k| e[k] * e[k]),
            itae: trapezoid(t, |k| t[k] * e[k].abs()),
            settling_time,
            overshoot_percent,
        }
    }
}

impl LyapunovMetrics {
    /// The figures of `V` sampled at the times `t` (same length, at least 1), with the
    /// tolerance scaled by `V` alone (no states: see [`LyapunovMetrics::compute_scaled`]).
    ///
    /// # Panics
    ///
    /// If the lengths differ or are 0.
    pub fn compute(t: &[f64], v: &[f64]) -> LyapunovMetrics {
        LyapunovMetrics::compute_scaled(t, v, &[])
    }

    /// The figures of `V` sampled at the times `t`, where `floor[k]` (when given) is a
    /// further scale of sample `k` for the tolerance, `½ |x(t_k)|²` in [`Metrics::compute`].
    /// A rise from sample `k − 1` to `k` counts when it exceeds [`V_TOLERANCE_REL`] times
    /// the largest `V` and `floor` of the samples `0..k`.
    ///
    /// # Panics
    ///
    /// If the lengths differ (`floor` may be empty) or are 0.
    pub fn compute_scaled(t: &[f64], v: &[f64], floor: &[f64]) -> LyapunovMetrics {
        assert!(
            t.len() == v.len() && !v.is_empty(),
            "V needs as many samples as times, at least one"
        );
        assert!(
            floor.is_empty() || floor.len() == v.len(),
            "the scale needs one entry per sample"
        );
        let max = v.iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x));
        let floor_at = |k: usize| floor.get(k).map_or(0.0, |f| f.abs());
        let mut scale = v[0].abs().max(floor_at(0));
        let mut max_increase: f64 = 0.0;
        let mut first_increase = None;
        for k in 1..v.len() {
            let d = v[k] - v[k - 1];
            max_increase = max_increase.max(d);
            // The magnitudes at the end of the rise are a scale of its round-off too.
            scale = scale.max(floor_at(k));
            if d > V_TOLERANCE_REL * scale && first_increase.is_none() {
                first_increase = Some(t[k]);
            }
            scale = scale.max(v[k].abs()).max(floor_at(k));
        }
        LyapunovMetrics {
            initial: v[0],
            final_value: v[v.len() - 1],
            max,
            non_increasing: first_increase.is_none(),
            max_increase,
            first_increase,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn integrals_of_a_ramp_are_exact_for_the_trapezoid_rule() {
        let t = grid(11, 0.1);
        let e: Vec<f64> = t.iter().map(|&t| 1.0 - t).collect();
        let m = SignalMetrics::compute(&t, &e);
        assert!((m.iae - 0.5).abs() < 1e-12);
        // ∫ t (1 - t) dt = 1/6; the trapezoid rule has an O(dt²) error on this quadratic.
        assert!((m.itae - 1.0 / 6.0).abs() < 2e-3);
        assert_eq!(m.final_value, 0.0);
        assert_eq!(m.max_abs, 1.0);
        assert_eq!(m.overshoot_percent, Some(0.0));
        // |e - 0| <= 0.02 from t = 0.98 on.
        assert!((m.settling_time - 0.98).abs() < 1e-9, "{}", m.settling_time);
    }

    #[test]
    fn overshoot_of_an_underdamped_response() {
        // e goes 1 -> -0.25 -> 0: 25 % overshoot.
        let t = grid(5, 1.0);
        let e = [1.0, 0.0, -0.25, -0.1, 0.0];
        let m = SignalMetrics::compute(&t, &e);
        assert!((m.overshoot_percent.unwrap() - 25.0).abs() < 1e-12);
        assert!(m.settling_time > 3.0 && m.settling_time < 4.0);
    }

    #[test]
    fn overshoot_is_undefined_without_an_initial_deviation() {
        let t = grid(4, 1.0);
        let m = SignalMetrics::compute(&t, &[0.0, 1.0, -0.5, 0.0]);
        assert_eq!(m.overshoot_percent, None);
        // Relative to the largest deviation (1): the excursion settles between 2 and 3.
        assert!(m.settling_time > 2.0 && m.settling_time < 3.0);
        let c = SignalMetrics::compute(&t, &[2.0; 4]);
        assert_eq!((c.settling_time, c.overshoot_percent), (0.0, None));
    }

    #[test]
    fn lyapunov_increase_is_found() {
        let t = grid(5, 1.0);
        let ok = LyapunovMetrics::compute(&t, &[1.0, 0.5, 0.5, 0.2, 0.0]);
        assert!(ok.non_increasing);
        let bad = LyapunovMetrics::compute(&t, &[1.0, 0.5, 0.6, 0.2, 0.0]);
        assert!(!bad.non_increasing);
        assert_eq!(bad.first_increase, Some(2.0));
        assert!((bad.max_increase - 0.1).abs() < 1e-12);
    }

    #[test]
    fn round_off_rises_are_ignored_and_real_ones_reported() {
        let t = grid(6, 1.0);
        // Decaying from V(0) = 0.5 with round-off wobbles of 1e-26 near zero.
        let v = [0.5, 1e-3, 1e-20, 2e-26, 3e-26, 1e-26];
        let m = LyapunovMetrics::compute(&t, &v);
        assert!(m.non_increasing, "{m:?}");
        assert!(m.max_increase > 0.0);
        // A run on the reference: V(0) = 0 and only round-off, with states of size 1.
        let v = [0.0, 1e-26, 0.5e-26, 2e-26, 1e-26, 1.5e-26];
        let x2 = [0.5; 6];
        let m = LyapunovMetrics::compute_scaled(&t, &v, &x2);
        assert!(m.non_increasing, "{m:?}");
        // Scaled by V alone, the first of those rises is everything.
        assert!(!LyapunovMetrics::compute(&t, &v).non_increasing);
        // A real rise from V(0) = 0 (a tracking run that leaves the reference) and one
        // after a decay are reported.
        let v = [0.0, 1e-26, 1e-6, 1e-3, 1e-3, 1e-3];
        let m = LyapunovMetrics::compute_scaled(&t, &v, &x2);
        assert_eq!(m.first_increase, Some(2.0), "{m:?}");
        let v = [0.5, 0.1, 0.01, 0.02, 0.0, 0.0];
        let m = LyapunovMetrics::compute_scaled(&t, &v, &x2);
        assert_eq!(m.first_increase, Some(3.0), "{m:?}");
        assert!((m.max_increase - 0.01).abs() < 1e-15);
    }
}
