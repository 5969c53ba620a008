//! Sampled-data analysis: the law as firmware runs it, evaluated once per period `Ts` and
//! held in between (zero-order hold).
//!
//! At the closed-loop equilibrium (every `z_i = 0`, for a constant reference) the plant is
//! linearized with the input held, `ẋ ≈ A δx + B δu`, and the law with `δu ≈ K δx`. Over
//! one period the held input gives `δx⁺ = (Φ + Γ K) δx` with `Φ = e^{A Ts}` and
//! `Γ = ∫₀^Ts e^{A s} ds · B`, both read off one matrix exponential of the augmented
//! matrix `[[A, B], [0, 0]] Ts`. The sampled loop is (locally) stable when the spectral
//! radius of `Φ + Γ K` is below 1. `Ts*`, the largest period below which every period is
//! stable, is found by scanning the periods on a geometric grid from far inside the range
//! where the first-order expansion `|1 + Ts λ_i| < 1` holds up to the first unstable
//! period, then bisecting that step. A
//! continuous loop that is not exponentially stable has no stable period at all.
//!
//! An adaptive law is analysed with its estimates held at their nominal values, the loop
//! it is when they are right: the estimator is left out, since its estimates need not
//! converge and the full loop has no exponentially stable equilibrium.

use nalgebra::{DMatrix, DVector};

use super::Law;
use crate::expr::ExprId;
use crate::system::{Reference, System};

/// The ratio between neighbouring periods of the scan for `Ts*`. A band of instability
/// narrower than this step (2 %) below the first crossing could be missed.
pub const SCAN_RATIO: f64 = 1.02;

/// The scan for `Ts*` starts at this fraction of `min_i 2|Re λ_i|/|λ_i|²`, the period below
/// which `|1 + Ts λ_i| < 1` for every eigenvalue of the continuous loop (the first-order
/// expansion of the sampled loop's eigenvalues `e^{λ_i Ts}`): far inside the stable range.
const SCAN_START: f64 = 0.1;

/// The scan ends at this multiple of the slowest time constant `1/|Re λ|min` (at least
/// `1e4/|λ|max`): periods beyond it are reported as "no instability found up to".
const SCAN_END: f64 = 100.0;

/// At most this many grid points are scanned.
const SCAN_MAX_STEPS: usize = 4000;

/// The linearization of plant and law at the closed-loop equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearLoop {
    /// `A = ∂f/∂x` with the input held.
    pub a: DMatrix<f64>,
    /// `B = ∂f/∂u`.
    pub b: DVector<f64>,
    /// `K = ∂u/∂x` of the law.
    pub k: DVector<f64>,
}

/// The largest stable sampling period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MaxPeriod {
    /// Every period below `Ts*` gives a stable sampled loop; the period `Ts*` itself has
    /// spectral radius 1 (to the bisection's precision).
    Found(f64),
    /// Every scanned period up to this one is stable (the scan's end).
    Beyond(f64),
    /// The continuous loop is not exponentially stable at the equilibrium, so no period
    /// is.
    None,
}

impl LinearLoop {
    /// The state dimension.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// `(Φ, Γ)` of the zero-order hold over `ts`: `e^{A ts}` and `∫₀^ts e^{A s} ds · B`.
    pub fn zoh(&self, ts: f64) -> (DMatrix<f64>, DVector<f64>) {
        let n = self.n();
        let mut m = DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * ts));
        m.view_mut((0, n), (n, 1)).copy_from(&(&self.b * ts));
        let e = m.exp();
        (
            e.view((0, 0), (n, n)).into_owned(),
            e.view((0, n), (n, 1)).column(0).into_owned(),
        )
    }

    /// The one-period map `Φ + Γ K` of the sampled loop.
    pub fn sampled(&self, ts: f64) -> DMatrix<f64> {
        let (phi, gamma) = self.zoh(ts);
        phi + gamma * self.k.transpose()
    }

    /// The spectral radius of `Φ + Γ K` at `ts` (infinite when the exponential overflows).
    pub fn spectral_radius(&self, ts: f64) -> f64 {
        radius(&self.sampled(ts))
    }

    /// The eigenvalues `(re, im)` of the continuous closed loop `A + B K`.
    pub fn continuous_eigenvalues(&self) -> Vec<(f64, f64)> {
        let m = &self.a + &self.b * self.k.transpose();
        if m.iter().any(|v| !v.is_finite()) {
            return vec![(f64::NAN, 0.0)];
        }
        m.complex_eigenvalues()
            .iter()
            .map(|c| (c.re, c.im))
            .collect()
    }

    /// The largest period below which every period gives a stable sampled loop.
    pub fn max_stable_period(&self) -> MaxPeriod {
        let eig = self.continuous_eigenvalues();
        let fastest = eig.iter().map(|(re, im)| re.hypot(*im)).fold(0.0, f64::max);
        let slowest = eig
            .iter()
            .map(|(re, _)| re.abs())
            .fold(f64::INFINITY, f64::min);
        if eig
            .iter()
            .any(|(re, im)| !re.is_finite() || !im.is_finite() || *re >= 0.0)
            || fastest == 0.0
        {
            return MaxPeriod::None;
        }
        let first_order = eig
            .iter()
            .map(|(re, im)| 2.0 * re.abs() / (re * re + im * im))
            .fold(f64::INFINITY, f64::min);
        let start = SCAN_START * first_order;
        let end = (SCAN_END / slowest).max(1e4 / fastest);
        let stable = |ts: f64| self.spectral_radius(ts) < 1.0;
        if !stable(start) {
            return MaxPeriod::Found(self.bisect(0.0, start));
        }
        let mut last = start;
        for _ in 0..SCAN_MAX_STEPS {
            let next = last * SCAN_RATIO;
            if next > end {
                break;
            }
            if !stable(next) {
                return MaxPeriod::Found(self.bisect(last, next));
            }
            last = next;
        }
        MaxPeriod::Beyond(last)
    }

    /// The crossing in `(lo, hi]` where `lo` is stable and `hi` is not, to 1e-12 relative.
    fn bisect(&self, mut lo: f64, mut hi: f64) -> f64 {
        while hi - lo > 1e-12 * hi {
            let mid = 0.5 * (lo + hi);
            if self.spectral_radius(mid) < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

/// The spectral radius of `m` (infinite for a matrix with a non-finite entry).
pub fn radius(m: &DMatrix<f64>) -> f64 {
    if m.iter().any(|v| !v.is_finite()) {
        return f64::INFINITY;
    }
    m.complex_eigenvalues()
        .iter()
        .map(|c| c.norm())
        .fold(0.0, f64::max)
}

/// The sampled-data analysis of a law, or why there is none.
#[derive(Debug, Clone, PartialEq)]
pub enum Analysis {
    /// The loop linearized at the equilibrium.
    Done(Sampled),
    /// Why there is no analysis (a time-varying loop, no finite equilibrium, …).
    Skipped(String),
}

/// The sampled loop at the equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    /// The equilibrium, one value per state in file order.
    pub equilibrium: Vec<f64>,
    /// The input there.
    pub input: f64,
    /// The linearization.
    pub linear: LinearLoop,
    /// `Ts*`.
    pub max_period: MaxPeriod,
    /// The period analysed and the spectral radius of its sampled loop, when a period was
    /// given.
    pub at: Option<(f64, f64)>,
    /// Whether the loop is that of an adaptive law with its estimates held at their nominal
    /// values (the certainty-equivalence loop). The estimator itself is left out: its
    /// estimates need not converge, so the full loop has a continuum of equilibria and no
    /// exponential stability to decide.
    pub estimates_frozen: bool,
}

impl Sampled {
    /// Whether the given period (if any) gives a stable sampled loop.
    pub fn is_stable(&self) -> bool {
        self.at.is_none_or(|(_, rho)| rho < 1.0)
    }

    /// `Ts* = 0.000213 s` or its equivalent for the other cases.
    pub fn max_period_text(&self) -> String {
        match self.max_period {
            MaxPeriod::Found(ts) => format!("Ts* = {} s", significant(ts)),
            MaxPeriod::Beyond(ts) => format!(
                "Ts* > {} s (every period scanned up to there is stable)",
                significant(ts)
            ),
            MaxPeriod::None => "none (the continuous loop is not exponentially stable at the equilibrium, so no period is stable)".to_string(),
        }
    }

    /// The summary line: `sampled at Ts = 0.001 s: spectral radius 1.23 (unstable);
    /// Ts* = …`, or only `Ts*` without a period.
    pub fn summary(&self) -> String {
        let hold = if self.estimates_frozen {
            "zero-order hold, estimates held at their nominal values"
        } else {
            "zero-order hold"
        };
        match self.at {
            Some((ts, rho)) => format!(
                "sampled-data loop ({hold}) at Ts = {} s: spectral radius {} ({}); largest stable period {}",
                significant(ts),
                significant(rho),
                if rho < 1.0 { "stable" } else { "unstable" },
                self.max_period_text()
            ),
            None => format!(
                "sampled-data loop ({hold}): largest stable period {}",
                self.max_period_text()
            ),
        }
    }
}

/// `v` with 6 significant digits, in the shortest form.
pub fn significant(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let s: f64 = format!("{v:.5e}")
        .parse()
        .expect("a formatted float parses");
    format!("{s}")
}

/// The sampled-data analysis of `law` at `period` (or only `Ts*` without one), with
/// nominal parameters.
pub fn analyse(sys: &System, law: &Law, period: Option<f64>) -> Analysis {
    match linearize(sys, law) {
        Err(why) => Analysis::Skipped(why),
        Ok((equilibrium, input, linear)) => {
            let max_period = linear.max_stable_period();
            let at = period.map(|ts| (ts, linear.spectral_radius(ts)));
            Analysis::Done(Sampled {
                equilibrium,
                input,
                linear,
                max_period,
                at,
                estimates_frozen: !sys.unknowns.is_empty(),
            })
        }
    }
}

/// The equilibrium (file order), the input there and the linear loop; or why there is no
/// constant equilibrium to linearize at.
fn linearize(sys: &System, law: &Law) -> Result<(Vec<f64>, f64, LinearLoop), String> {
    let pool = &sys.pool;
    let t = sys.time;
    if pool.depends_on(law.control, t) || sys.dynamics.iter().any(|&f| pool.depends_on(f, t)) {
        return Err("the closed loop depends on t, so it has no constant equilibrium".into());
    }
    let mut env = vec![f64::NAN; pool.symbol_count()];
    env[t.index()] = 0.0;
    for (sym, value) in sys.constant_values() {
        env[sym.index()] = value;
    }
    for u in &sys.unknowns {
        env[u.estimate.sym.index()] = sys.unknown_parameter(u).value;
    }
    let r0 = match &sys.reference {
        Reference::Expr(r) => {
            if pool.depends_on(*r, t) {
                return Err(
                    "the reference depends on t (the analysis needs a constant reference)".into(),
                );
            }
            pool.eval(*r, &env)
        }
        Reference::External { yr } => {
            for s in yr {
                env[s.index()] = 0.0;
            }
            0.0
        }
    };
    // The point where every z_i = 0 at rest: x_1 = y_r, then x_{i+1} = -f_i/g_i.
    let order = &law.chain.order;
    let mut x = r0;
    for (i, &j) in order.iter().enumerate() {
        if !x.is_finite() {
            return Err("the equilibrium where every z_i = 0 is not finite".into());
        }
        env[sys.states[j].sym.index()] = x;
        if i + 1 < order.len() {
            x = -pool.eval(law.chain.f[i], &env) / pool.eval(law.chain.g[i], &env);
        }
    }
    let u = pool.eval(law.control, &env);
    if !u.is_finite() {
        return Err("the law is not finite at the equilibrium".into());
    }
    env[sys.input.sym.index()] = u;
    let mut roots: Vec<ExprId> = sys.dynamics.clone();
    roots.push(law.control);
    let tape = pool.tape(&roots);
    let values = tape.eval(&env, &mut Vec::new());
    let scale = 1.0
        + u.abs()
        + sys
            .states
            .iter()
            .map(|s| env[s.sym.index()].abs())
            .fold(0.0, f64::max);
    if values[..sys.n()]
        .iter()
        .any(|v| !v.is_finite() || v.abs() > 1e-8 * scale)
    {
        return Err(
            "the point where every z_i = 0 is not an equilibrium of the closed loop".into(),
        );
    }
    let n = sys.n();
    let mut a = DMatrix::zeros(n, n);
    let mut k = DVector::zeros(n);
    let derivative = |sym: crate::expr::SymId| {
        let mut tangent = vec![0.0; env.len()];
        tangent[sym.index()] = 1.0;
        tape.eval_with_tangent(&env, &tangent)
    };
    for (j, s) in sys.states.iter().enumerate() {
        let d = derivative(s.sym);
        for i in 0..n {
            a[(i, j)] = d[i].1;
        }
        k[j] = d[n].1;
    }
    let d = derivative(sys.input.sym);
    let b = DVector::from_iterator(n, d[..n].iter().map(|(_, dv)| *dv));
    if a.iter()
        .chain(b.iter())
        .chain(k.iter())
        .any(|v| !v.is_finite())
    {
        return Err("the linearization at the equilibrium is not finite".into());
    }
    let equilibrium = sys.states.iter().map(|s| env[s.sym.index()]).collect();
    Ok((equilibrium, u, LinearLoop { a, b, k }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lp(a: &[f64], b: &[f64], k: &[f64]) -> LinearLoop {
        let n = b.len();
        LinearLoop {
            a: DMatrix::from_row_slice(n, n, a),
            b: DVector::from_row_slice(b),
            k: DVector::from_row_slice(k),
        }
    }

    #[test]
    fn zoh_of_a_scalar_and_a_double_integrator_match_their_closed_forms() {
        let (a, ts) = (-3.0, 0.7);
        let (phi, gamma) = lp(&[a], &[2.0], &[0.0]).zoh(ts);
        assert!((phi[(0, 0)] - (a * ts).exp()).abs() < 1e-14);
        assert!((gamma[0] - 2.0 * ((a * ts).exp() - 1.0) / a).abs() < 1e-14);
        let (phi, gamma) = lp(&[0.0, 1.0, 0.0, 0.0], &[0.0, 1.0], &[0.0, 0.0]).zoh(ts);
        let want = DMatrix::from_row_slice(2, 2, &[1.0, ts, 0.0, 1.0]);
        assert!((phi - want).norm() < 1e-14);
        assert!((gamma[0] - ts * ts / 2.0).abs() < 1e-14 && (gamma[1] - ts).abs() < 1e-14);
    }

    #[test]
    fn zoh_of_a_rotation_is_cos_and_sin() {
        let w = 230.0;
        let ts = 1e-3;
        let (phi, _) = lp(&[0.0, w, -w, 0.0], &[0.0, 1.0], &[0.0, 0.0]).zoh(ts);
        let (c, s) = ((w * ts).cos(), (w * ts).sin());
        let want = DMatrix::from_row_slice(2, 2, &[c, s, -s, c]);
        assert!((phi - want).norm() < 1e-13);
    }

    #[test]
    fn scalar_loop_is_stable_below_two_over_k() {
        // ẋ = u, u = -k x: x⁺ = (1 - k Ts) x, stable for Ts < 2/k.
        let k = 4.0;
        let l = lp(&[0.0], &[1.0], &[-k]);
        assert!((l.spectral_radius(0.1) - 0.6).abs() < 1e-12);
        match l.max_stable_period() {
            MaxPeriod::Found(ts) => assert!((ts - 2.0 / k).abs() < 1e-9, "{ts}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn an_unstable_continuous_loop_has_no_stable_period() {
        let l = lp(&[1.0], &[1.0], &[0.5]);
        assert_eq!(l.max_stable_period(), MaxPeriod::None);
    }

    #[test]
    fn an_open_loop_stable_plant_with_weak_feedback_is_stable_at_every_scanned_period() {
        // ẋ = -x + u, u = -0.5 x: x⁺ = e^{-Ts} x + (1 - e^{-Ts})(-0.5) x, |·| < 1 always.
        let l = lp(&[-1.0], &[1.0], &[-0.5]);
        assert!(matches!(l.max_stable_period(), MaxPeriod::Beyond(_)));
    }

    #[test]
    fn double_integrator_crossing_matches_the_jury_test() {
        // ẍ = u, u = -k1 x - k2 ẋ. Φ + Γ K has characteristic polynomial z² + a1 z + a0 with
        // a1 = k1 T²/2 + k2 T - 2 and a0 = k1 T²/2 - k2 T + 1 (trace and determinant); the
        // Jury conditions |a0| < 1, 1 + a1 + a0 > 0, 1 - a1 + a0 > 0 decide stability.
        let (k1, k2) = (1.0, 3.0);
        let l = lp(&[0.0, 1.0, 0.0, 0.0], &[0.0, 1.0], &[-k1, -k2]);
        let jury = |t: f64| {
            let a1 = k1 * t * t / 2.0 + k2 * t - 2.0;
            let a0 = k1 * t * t / 2.0 - k2 * t + 1.0;
            a0.abs() < 1.0 && 1.0 + a1 + a0 > 0.0 && 1.0 - a1 + a0 > 0.0
        };
        let MaxPeriod::Found(ts) = l.max_stable_period() else {
            panic!("no crossing")
        };
        assert!(jury(ts * (1.0 - 1e-6)) && !jury(ts * (1.0 + 1e-6)), "{ts}");
    }
}
