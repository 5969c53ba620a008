//! The integrators: fixed-step RK4 and explicit Euler, and adaptive Dormand–Prince 5(4)
//! with dense output.
//!
//! All three work on plain `f64` slices with buffers allocated once per run, and are
//! generic over the [`ClosedLoop`] so that its calls inline.

use super::{check_state, finite, ClosedLoop, Grid, Recorder, SimError};

/// Evaluation counters, folded into [`super::SimStats`] at the end of a run.
#[derive(Default)]
struct Evals {
    dynamics: usize,
    control: usize,
}

/// The work counters of a run, kept up to date as it goes so that a run that stops early
/// still reports the work it did.
#[derive(Default)]
struct Counts {
    ev: Evals,
    steps: usize,
    rejected: usize,
}

impl Counts {
    /// Folds the counters into the recorder's [`super::SimStats`].
    fn store(&self, rec: &mut Recorder) {
        let stats = rec.stats();
        stats.steps = self.steps;
        stats.rejected = self.rejected;
        stats.dynamics_evals = self.ev.dynamics;
        stats.control_evals = self.ev.control;
    }
}

/// `dx = f(t, x, u(t, x))` (or `u = 0` in open loop); returns the `u` used.
#[inline(always)]
fn rhs<C: ClosedLoop + ?Sized>(
    sys: &C,
    open_loop: bool,
    t: f64,
    x: &[f64],
    dx: &mut [f64],
    ev: &mut Evals,
) -> f64 {
    let u = if open_loop {
        0.0
    } else {
        ev.control += 1;
        sys.control(t, x)
    };
    ev.dynamics += 1;
    sys.dynamics(t, x, u, dx);
    u
}

/// `dx = f(t, x, u)` for the input `held` by the zero-order hold, else as [`rhs`];
/// returns the `u` used.
#[inline(always)]
fn stage<C: ClosedLoop + ?Sized>(
    sys: &C,
    open_loop: bool,
    held: Option<f64>,
    t: f64,
    x: &[f64],
    dx: &mut [f64],
    ev: &mut Evals,
) -> f64 {
    match held {
        Some(u) => {
            ev.dynamics += 1;
            sys.dynamics(t, x, u, dx);
            u
        }
        None => rhs(sys, open_loop, t, x, dx, ev),
    }
}

/// The control alone (for samples that need no derivative).
#[inline(always)]
fn control<C: ClosedLoop + ?Sized>(
    sys: &C,
    open_loop: bool,
    t: f64,
    x: &[f64],
    ev: &mut Evals,
) -> f64 {
    if open_loop {
        0.0
    } else {
        ev.control += 1;
        sys.control(t, x)
    }
}

/// `out = x + a · k`.
#[inline(always)]
fn axpy(out: &mut [f64], x: &[f64], a: f64, k: &[f64]) {
    for ((o, &xi), &ki) in out.iter_mut().zip(x).zip(k) {
        *o = xi + a * ki;
    }
}

/// Fixed-step RK4 (`rk4 = true`) or explicit Euler over the grid.
///
/// Step `k` goes from `t_k = k · dt` to `t_{k+1}` with step `dt` (the last one possibly
/// shorter). The sample at `t_k` stores `u(t_k, x_k)`, which is also the control of the
/// Euler step and of RK4's first stage, so it is evaluated once.
pub(crate) fn fixed_step<C: ClosedLoop + ?Sized>(
    sys: &C,
    g: &Grid,
    x0: &[f64],
    rk4: bool,
    rec: &mut Recorder,
) -> Result<(), SimError> {
    let mut counts = Counts::default();
    let result = fixed_step_counted(sys, g, x0, rk4, rec, &mut counts);
    counts.store(rec);
    result
}

fn fixed_step_counted<C: ClosedLoop + ?Sized>(
    sys: &C,
    g: &Grid,
    x0: &[f64],
    rk4: bool,
    rec: &mut Recorder,
    counts: &mut Counts,
) -> Result<(), SimError> {
    let n = x0.len();
    let mut x = x0.to_vec();
    let mut k1 = vec![0.0; n];
    let (mut k2, mut k3, mut k4, mut tmp) = if rk4 {
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n])
    } else {
        Default::default()
    };
    let ev = &mut counts.ev;
    let open = g.open_loop;
    // The input the zero-order hold keeps between ticks (None: evaluated at every stage).
    let mut held: Option<f64> = None;
    for k in 0..g.steps {
        let t = g.time(k);
        let h = if k + 1 == g.steps { g.last_dt } else { g.dt };
        if g.hold > 0 && g.tick(k) {
            held = Some(control(sys, open, t, &x, ev));
        }
        let u = stage(sys, open, held, t, &x, &mut k1, ev);
        if g.stored(k) {
            rec.push(sys, t, &x, u)?;
        } else {
            finite(t, "u", u)?;
        }
        // The first later RK4 stage whose control was not finite at a finite stage state:
        // the better explanation of a state that turns NaN.
        let mut culprit: Option<(f64, f64)> = None;
        let mut blame = |ts: f64, us: f64, xs: &[f64]| {
            if !us.is_finite() && culprit.is_none() && xs.iter().all(|v| v.is_finite()) {
                culprit = Some((ts, us));
            }
        };
        if rk4 {
            let th = t + 0.5 * h;
            axpy(&mut tmp, &x, 0.5 * h, &k1);
            let u2 = stage(sys, open, held, th, &tmp, &mut k2, ev);
            blame(th, u2, &tmp);
            axpy(&mut tmp, &x, 0.5 * h, &k2);
            let u3 = stage(sys, open, held, th, &tmp, &mut k3, ev);
            blame(th, u3, &tmp);
            axpy(&mut tmp, &x, h, &k3);
            let u4 = stage(sys, open, held, t + h, &tmp, &mut k4, ev);
            blame(t + h, u4, &tmp);
            let h6 = h / 6.0;
            for i in 0..n {
                x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
            }
        } else {
            for (xi, &ki) in x.iter_mut().zip(&k1) {
                *xi += h * ki;
            }
        }
        counts.steps = k + 1;
        if let Err(e) = check_state(sys, g.time(k + 1), &x, g.limit) {
            if let Some((ts, us)) = culprit {
                return Err(SimError::NonFinite {
                    t: ts,
                    quantity: "u".into(),
                    value: us,
                });
            }
            return Err(e);
        }
    }
    let t = g.time(g.steps);
    let u = match held {
        Some(u) if !g.tick(g.steps) => u,
        _ => control(sys, open, t, &x, ev),
    };
    rec.push(sys, t, &x, u)?;
    Ok(())
}

// Dormand–Prince 5(4) coefficients (Dormand & Prince 1980; Hairer, Nørsett & Wanner,
// "Solving Ordinary Differential Equations I", section II.5).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// The error estimate: fifth-order minus embedded fourth-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer's contd5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size control (Hairer's PI controller).
const SAFE: f64 = 0.9;
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;
/// 1 / (smallest step ratio 0.2).
const FACC1: f64 = 5.0;
/// 1 / (largest step ratio 10).
const FACC2: f64 = 0.1;

/// The RMS norm of `e` weighted by `atol + rtol · max(|y0|, |y1|)`.
#[inline]
fn weighted_rms(e: impl Iterator<Item = (f64, f64, f64)>, n: usize, rtol: f64, atol: f64) -> f64 {
    let mut s = 0.0;
    for (ei, y0, y1) in e {
        let sk = atol + rtol * y0.abs().max(y1.abs());
        let r = ei / sk;
        s += r * r;
    }
    (s / n as f64).sqrt()
}

/// Adaptive Dormand–Prince 5(4), sampled on the grid by dense output.
pub(crate) fn dopri5<C: ClosedLoop + ?Sized>(
    sys: &C,
    g: &Grid,
    x0: &[f64],
    rec: &mut Recorder,
) -> Result<(), SimError> {
    let mut counts = Counts::default();
    let result = dopri5_counted(sys, g, x0, rec, &mut counts);
    counts.store(rec);
    result
}

fn dopri5_counted<C: ClosedLoop + ?Sized>(
    sys: &C,
    g: &Grid,
    x0: &[f64],
    rec: &mut Recorder,
    counts: &mut Counts,
) -> Result<(), SimError> {
    let open = g.open_loop;
    let ev = &mut counts.ev;
    let mut d = Dopri5::new(sys, g, x0);

    let mut t = 0.0;
    // With a zero-order hold the law is evaluated at the ticks only, and the integration
    // restarts at each (the derivative jumps there): every step ends on or before the
    // next tick, and the first stage after it is recomputed with the new input.
    let mut held = (g.hold > 0).then(|| control(sys, open, t, &d.y, ev));
    let mut next_tick = g.hold;
    let u0 = stage(sys, open, held, t, &d.y, &mut d.k1, ev);
    rec.push(sys, t, &d.y, u0)?;
    // The next grid point to store.
    let mut next = next_stored(g, 0);

    let hmax = g.t_final;
    let mut h = initial_step(sys, g, &d.y, &d.k1, &mut d.tmp, &mut d.k2, hmax, ev);
    let mut pi = StepControl::new();

    while t < g.t_final {
        if counts.steps + counts.rejected >= g.max_steps {
            return Err(SimError::TooManySteps {
                t,
                t_final: g.t_final,
                steps: g.max_steps,
                ops_per_step: g.dopri_step_ops,
            });
        }
        let stop = if g.hold > 0 {
            g.time(next_tick)
        } else {
            g.t_final
        };
        let (step, last) = Step::towards(t, h, stop);
        h = step.h;
        d.trial(held, step, ev);
        let err = d.error(h);

        let h_new;
        if err <= 1.0 {
            // Accepted (a NaN error fails the test above and is rejected).
            counts.steps += 1;
            check_state(sys, step.t_new, &d.y1, g.limit)?;
            h_new = pi.accepted(err, h);

            // At a tick the law is evaluated again, on the accepted state.
            let at_tick =
                g.hold > 0 && last && next_tick <= g.steps && step.t_new == g.time(next_tick);
            let new_held = if at_tick {
                Some(control(sys, open, step.t_new, &d.y1, ev))
            } else {
                held
            };
            d.dense_samples(step, held, new_held, &mut next, rec, ev)?;
            t = step.t_new;
            std::mem::swap(&mut d.y, &mut d.y1);
            if at_tick {
                held = new_held;
                next_tick += g.hold;
                stage(sys, open, held, t, &d.y, &mut d.k1, ev);
            } else {
                std::mem::swap(&mut d.k1, &mut d.k7);
            }
        } else {
            counts.rejected += 1;
            h_new = pi.rejected(err, h);
        }
        if t < g.t_final && !(h_new > 16.0 * f64::EPSILON * t.abs() && h_new > 0.0) {
            return Err(d.step_too_small(t, h, h_new, err, ev));
        }
        h = h_new.min(hmax);
    }
    Ok(())
}

/// The grid point after `k` that is stored.
fn next_stored(g: &Grid, k: usize) -> usize {
    let mut k = k + 1;
    while !g.stored(k) {
        k += 1;
    }
    k
}

/// One Dormand–Prince step: from `t` over `h` to `t_new` (`t + h`, or exactly the stop
/// time it lands on).
#[derive(Clone, Copy)]
struct Step {
    t: f64,
    h: f64,
    t_new: f64,
}

impl Step {
    /// The step of `h` from `t`, or the one landing exactly on `stop` (`t_final` or the
    /// next tick) when `stop` is at most `1.01 h` away, which avoids a sliver of a last
    /// step; and whether it lands on `stop`.
    fn towards(t: f64, h: f64, stop: f64) -> (Step, bool) {
        let last = t + 1.01 * h >= stop;
        let h = if last { stop - t } else { h };
        let t_new = if last { stop } else { t + h };
        (Step { t, h, t_new }, last)
    }
}

/// Hairer's PI step-size controller: the next step from the error of this one and the
/// last accepted one.
struct StepControl {
    /// The error of the last accepted step (at least 1e-4).
    facold: f64,
    /// Whether the last step was rejected: then the next may not grow.
    last_rejected: bool,
}

impl StepControl {
    fn new() -> StepControl {
        StepControl {
            facold: 1e-4,
            last_rejected: false,
        }
    }

    /// The step after an accepted step `h` with error `err`.
    fn accepted(&mut self, err: f64, h: f64) -> f64 {
        let fac11 = err.powf(EXPO1);
        let fac = (fac11 / self.facold.powf(BETA) / SAFE).clamp(FACC2, FACC1);
        self.facold = err.max(1e-4);
        let mut hn = h / fac;
        if self.last_rejected {
            hn = hn.min(h);
        }
        self.last_rejected = false;
        hn
    }

    /// The retry after a rejected step `h` with error `err` (shrinking by 5 when the
    /// error is not finite).
    fn rejected(&mut self, err: f64, h: f64) -> f64 {
        self.last_rejected = true;
        if err.is_finite() {
            h / FACC1.min(err.powf(EXPO1) / SAFE)
        } else {
            0.2 * h
        }
    }
}

/// The state and the stage buffers of a Dormand–Prince run, allocated once.
struct Dopri5<'a, C: ?Sized> {
    sys: &'a C,
    g: &'a Grid,
    /// The state at the start of the step.
    y: Vec<f64>,
    /// The fifth-order solution at the end of the trial step.
    y1: Vec<f64>,
    /// A stage's state, then a dense-output sample.
    tmp: Vec<f64>,
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    k5: Vec<f64>,
    k6: Vec<f64>,
    k7: Vec<f64>,
    /// The last dense-output coefficient of the accepted step.
    r5: Vec<f64>,
}

impl<'a, C: ClosedLoop + ?Sized> Dopri5<'a, C> {
    fn new(sys: &'a C, g: &'a Grid, x0: &[f64]) -> Self {
        let n = x0.len();
        Dopri5 {
            sys,
            g,
            y: x0.to_vec(),
            y1: vec![0.0; n],
            tmp: vec![0.0; n],
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            k5: vec![0.0; n],
            k6: vec![0.0; n],
            k7: vec![0.0; n],
            r5: vec![0.0; n],
        }
    }

    /// Stages 2 to 7 of `step` from `y` (stage 1, `k1`, is the derivative at the start),
    /// leaving the fifth-order solution in `y1` and its derivative in `k7`.
    #[inline(always)]
    fn trial(&mut self, held: Option<f64>, step: Step, ev: &mut Evals) {
        let (sys, open, n) = (self.sys, self.g.open_loop, self.y.len());
        let Step { t, h, t_new } = step;
        let (y, tmp) = (&self.y, &mut self.tmp);
        let (k1, k2, k3, k4) = (&self.k1, &mut self.k2, &mut self.k3, &mut self.k4);
        let (k5, k6, k7) = (&mut self.k5, &mut self.k6, &mut self.k7);
        for i in 0..n {
            tmp[i] = y[i] + h * A21 * k1[i];
        }
        stage(sys, open, held, t + C2 * h, tmp, k2, ev);
        for i in 0..n {
            tmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        stage(sys, open, held, t + C3 * h, tmp, k3, ev);
        for i in 0..n {
            tmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        stage(sys, open, held, t + C4 * h, tmp, k4, ev);
        for i in 0..n {
            tmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        stage(sys, open, held, t + C5 * h, tmp, k5, ev);
        for i in 0..n {
            tmp[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        stage(sys, open, held, t_new, tmp, k6, ev);
        let y1 = &mut self.y1;
        for i in 0..n {
            y1[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        stage(sys, open, held, t_new, y1, k7, ev);
    }

    /// The weighted RMS of the trial step's error estimate (fifth- minus fourth-order).
    #[inline(always)]
    fn error(&self, h: f64) -> f64 {
        let (y, y1, n) = (&self.y, &self.y1, self.y.len());
        let (k1, k3, k4, k5, k6, k7) = (&self.k1, &self.k3, &self.k4, &self.k5, &self.k6, &self.k7);
        weighted_rms(
            (0..n).map(|i| {
                let e = h
                    * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
                (e, y[i], y1[i])
            }),
            n,
            self.g.rtol,
            self.g.atol,
        )
    }

    /// Stores the grid points inside `(t, t_new]` of the accepted `step`, interpolated by
    /// dense output, from `*next` on; the law is `held` (`new_held` at `t_new` when a tick
    /// falls there) or, without a hold, evaluated at each.
    fn dense_samples(
        &mut self,
        step: Step,
        held: Option<f64>,
        new_held: Option<f64>,
        next: &mut usize,
        rec: &mut Recorder,
        ev: &mut Evals,
    ) -> Result<(), SimError> {
        let (sys, g, n) = (self.sys, self.g, self.y.len());
        let Step { t, h, t_new } = step;
        if !(*next <= g.steps && g.time(*next) <= t_new) {
            return Ok(());
        }
        let (y, y1, tmp, r5) = (&self.y, &self.y1, &mut self.tmp, &mut self.r5);
        let (k1, k3, k4, k5, k6, k7) = (&self.k1, &self.k3, &self.k4, &self.k5, &self.k6, &self.k7);
        for i in 0..n {
            r5[i] =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
        }
        while *next <= g.steps && g.time(*next) <= t_new {
            let tk = g.time(*next);
            if tk == t_new {
                tmp.copy_from_slice(y1);
            } else {
                let th = (tk - t) / h;
                let th1 = 1.0 - th;
                for i in 0..n {
                    let ydiff = y1[i] - y[i];
                    let bspl = h * k1[i] - ydiff;
                    let r4 = ydiff - h * k7[i] - bspl;
                    tmp[i] = y[i] + th * (ydiff + th1 * (bspl + th * (r4 + th1 * r5[i])));
                }
            }
            let u = match (held, new_held) {
                (Some(_), Some(u)) if tk == t_new => u,
                (Some(u), _) => u,
                (None, _) => control(sys, g.open_loop, tk, tmp, ev),
            };
            rec.push(sys, tk, tmp, u)?;
            *next = if *next == g.steps {
                g.steps + 1
            } else {
                next_stored(g, *next)
            };
        }
        Ok(())
    }

    /// The error of a run whose next step `h_new` after the step `h` from `t` is too
    /// small to advance: after a trial that blew up, however short, the law if it is not
    /// finite just ahead of the current (finite) state, else the state; otherwise the
    /// step size.
    fn step_too_small(&self, t: f64, h: f64, h_new: f64, err: f64, ev: &mut Evals) -> SimError {
        if !err.is_finite() {
            let t_try = t + h;
            let u = control(self.sys, self.g.open_loop, t_try, &self.y, ev);
            if let Err(e) = finite(t_try, "u", u) {
                return e;
            }
            if let Err(e) = check_state(self.sys, t, &self.y1, self.g.limit) {
                return e;
            }
        }
        SimError::StepSizeTooSmall { t, h: h_new }
    }
}

/// Hairer's starting step (`hinit` of DOPRI5) for a fifth-order method.
#[allow(clippy::too_many_arguments)]
fn initial_step<C: ClosedLoop + ?Sized>(
    sys: &C,
    g: &Grid,
    y0: &[f64],
    f0: &[f64],
    y1: &mut [f64],
    f1: &mut [f64],
    hmax: f64,
    ev: &mut Evals,
) -> f64 {
    let n = y0.len();
    let norm = |v: &mut dyn Iterator<Item = (f64, f64)>| {
        let mut s = 0.0;
        for (vi, yi) in v {
            let r = vi / (g.atol + g.rtol * yi.abs());
            s += r * r;
        }
        (s / n as f64).sqrt()
    };
    let dnf = norm(&mut f0.iter().copied().zip(y0.iter().copied()));
    let dny = norm(&mut y0.iter().copied().zip(y0.iter().copied()));
    let mut h = if dnf <= 1e-5 || dny <= 1e-5 {
        1e-6
    } else {
        0.01 * dny / dnf
    };
    h = h.min(hmax);
    axpy(y1, y0, h, f0);
    rhs(sys, g.open_loop, h, y1, f1, ev);
    let der2 = norm(
        &mut f1
            .iter()
            .zip(f0)
            .map(|(a, b)| a - b)
            .zip(y0.iter().copied()),
    ) / h;
    let der12 = der2.abs().max(dnf);
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    let h = (100.0 * h).min(h1).min(hmax);
    if h.is_finite() && h > 0.0 {
        h
    } else {
        1e-6_f64.min(hmax)
    }
}
