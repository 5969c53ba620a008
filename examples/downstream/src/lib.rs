//! A downstream crate whose controllers are generated at build time.
//!
//! `build.rs` calls `baclns_codegen::compile` (a build dependency, so not linked from
//! here) on `controllers/pendulum.toml` and `controllers/jerk_tracking.toml`; each becomes
//! `$OUT_DIR/NAME.rs` holding `pub mod NAME` (the law `control`, the plant model
//! `dynamics`, their `Params`), included below. The functions of this crate run each
//! controller against its own plant model with a fixed-step RK4 loop, which is what the
//! tests check.
//!
//! The `firmware` crate next to this one builds the same system files in single
//! precision, calling `libm`, inside a `#![no_std]` library.
#![warn(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/pendulum.rs"));
include!(concat!(env!("OUT_DIR"), "/jerk_tracking.rs"));

/// One classic Runge–Kutta step of length `h` of `ẋ = f(t, x)` from `(t, x)`.
pub fn rk4_step<const N: usize>(
    f: impl Fn(f64, &[f64; N]) -> [f64; N],
    t: f64,
    x: &[f64; N],
    h: f64,
) -> [f64; N] {
    let shifted = |x: &[f64; N], k: &[f64; N], s: f64| -> [f64; N] {
        core::array::from_fn(|i| x[i] + s * k[i])
    };
    let k1 = f(t, x);
    let k2 = f(t + h / 2.0, &shifted(x, &k1, h / 2.0));
    let k3 = f(t + h / 2.0, &shifted(x, &k2, h / 2.0));
    let k4 = f(t + h, &shifted(x, &k3, h));
    core::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// A closed-loop run: the time and state at every step, the first entry being `(0, x0)`.
pub type Trajectory<const N: usize> = Vec<(f64, [f64; N])>;

/// Runs `u = control(t, x)` on `ẋ = dynamics(t, x, u)` from `x0` with `steps` RK4 steps of
/// length `h` (the input is recomputed inside every stage).
pub fn closed_loop<const N: usize>(
    control: impl Fn(f64, &[f64; N]) -> f64,
    dynamics: impl Fn(f64, &[f64; N], f64) -> [f64; N],
    x0: [f64; N],
    h: f64,
    steps: usize,
) -> Trajectory<N> {
    let f = |t: f64, x: &[f64; N]| dynamics(t, x, control(t, x));
    let mut run = Vec::with_capacity(steps + 1);
    let mut x = x0;
    run.push((0.0, x));
    for k in 0..steps {
        let t = k as f64 * h;
        x = rk4_step(f, t, &x, h);
        run.push(((k + 1) as f64 * h, x));
    }
    run
}

/// The pendulum under its generated controller from `(θ, ω) = x0`, with the nominal
/// parameters and gains, for `t_final` seconds in steps of `h`.
pub fn pendulum_run(x0: [f64; pendulum::N], t_final: f64, h: f64) -> Trajectory<{ pendulum::N }> {
    let p = pendulum::Params::NOMINAL;
    closed_loop(
        |_, x| pendulum::control(x, &p),
        |_, x, u| pendulum::dynamics(x, u, &p),
        x0,
        h,
        (t_final / h).round() as usize,
    )
}

/// The jerk system tracking `y_r(t) = 0.5 sin(t)` under its generated controller from
/// `x0`, with the nominal parameters and gains.
pub fn jerk_tracking_run(
    x0: [f64; jerk_tracking::N],
    t_final: f64,
    h: f64,
) -> Trajectory<{ jerk_tracking::N }> {
    let p = jerk_tracking::Params::NOMINAL;
    closed_loop(
        |t, x| jerk_tracking::control(t, x, &p),
        |t, x, u| jerk_tracking::dynamics(t, x, u, &p),
        x0,
        h,
        (t_final / h).round() as usize,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pendulum_is_stabilised() {
        let run = pendulum_run([0.5, 0.0], 10.0, 1e-3);
        let (t, x) = *run.last().unwrap();
        assert!((t - 10.0).abs() < 1e-9);
        assert!(x[0].abs() < 1e-6 && x[1].abs() < 1e-6, "x(10) = {x:?}");
        // The law is backstepping's V = ½(z1² + z2²) design, so z decays monotonically.
        let p = pendulum::Params::NOMINAL;
        let v = |x: &[f64; 2]| {
            let z1 = x[0];
            let z2 = x[1] + p.k1 * x[0];
            0.5 * (z1 * z1 + z2 * z2)
        };
        for w in run.windows(2) {
            assert!(
                v(&w[1].1) <= v(&w[0].1) + 1e-15,
                "V grows at t = {}",
                w[1].0
            );
        }
    }

    #[test]
    fn pendulum_law_is_the_textbook_law() {
        let p = pendulum::Params::NOMINAL;
        let x = [0.3, -0.7];
        let expected = p.b * x[1] + p.m * p.g * p.l * f64::sin(x[0])
            - p.m * p.l * p.l * ((1.0 + p.k1 * p.k2) * x[0] + (p.k1 + p.k2) * x[1]);
        let u = pendulum::control(&x, &p);
        assert!(
            (u - expected).abs() <= 1e-12 * expected.abs().max(1.0),
            "{u} vs {expected}"
        );
        // And the plant model is the system file's.
        let dx = pendulum::dynamics(&x, u, &p);
        assert_eq!(dx[0], x[1]);
        let omega_dot = (u - p.b * x[1] - p.m * p.g * p.l * f64::sin(x[0])) / (p.m * p.l * p.l);
        assert!((dx[1] - omega_dot).abs() < 1e-12);
    }

    #[test]
    fn jerk_system_tracks_the_sinusoid() {
        let run = jerk_tracking_run([0.2, 0.0, 0.0], 10.0, 1e-3);
        let worst_late = run
            .iter()
            .filter(|(t, _)| *t >= 8.0)
            .map(|(t, x)| (x[0] - 0.5 * t.sin()).abs())
            .fold(0.0, f64::max);
        assert!(
            worst_late < 1e-5,
            "tracking error {worst_late:e} after t = 8"
        );
        // It starts off the reference (y_r(0) = 0).
        assert_eq!(run[0].1[0], 0.2);
    }

    #[test]
    fn nominal_parameters_come_from_the_system_files() {
        assert_eq!(pendulum::N, 2);
        assert_eq!(jerk_tracking::N, 3);
        assert_eq!(pendulum::Params::default().g, 9.81);
        assert_eq!(jerk_tracking::Params::NOMINAL.b, 2.7);
        assert_eq!(
            [pendulum::Params::NOMINAL.k1, pendulum::Params::NOMINAL.k2],
            [2.0, 3.0]
        );
    }
}
