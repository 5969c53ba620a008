//! A `#![no_std]` crate with controllers generated at build time in single precision.
//!
//! `build.rs` compiles `../controllers/pendulum.toml` and `../controllers/jerk_tracking.toml`
//! with `Config::no_std(true)` and `Float::F32` of baclns-codegen: the generated
//! modules use only `core` and call `libm` for `sin`, so a firmware crate (no allocator, no
//! standard library) can take them as they are. [`Loop`] is what such firmware would run
//! at each tick: read the state, compute the input, and (in a hardware-in-the-loop test)
//! advance the plant model.
#![no_std]
#![warn(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/pendulum.rs"));
include!(concat!(env!("OUT_DIR"), "/jerk_tracking.rs"));

/// One classic Runge–Kutta step of length `h` of `ẋ = f(t, x)` from `(t, x)`, in `f32`.
pub fn rk4_step<const N: usize>(
    f: impl Fn(f32, &[f32; N]) -> [f32; N],
    t: f32,
    x: &[f32; N],
    h: f32,
) -> [f32; N] {
    let shifted = |x: &[f32; N], k: &[f32; N], s: f32| -> [f32; N] {
        core::array::from_fn(|i| x[i] + s * k[i])
    };
    let k1 = f(t, x);
    let k2 = f(t + h / 2.0, &shifted(x, &k1, h / 2.0));
    let k3 = f(t + h / 2.0, &shifted(x, &k2, h / 2.0));
    let k4 = f(t + h, &shifted(x, &k3, h));
    core::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// A fixed-step control loop without allocation: a state, a clock, and the plant model
/// advanced by RK4 under a controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Loop<const N: usize> {
    /// The current time.
    pub t: f32,
    /// The current state.
    pub x: [f32; N],
    /// The step length.
    pub h: f32,
}

impl<const N: usize> Loop<N> {
    /// A loop at `t = 0` in state `x0` with step `h`.
    pub const fn new(x0: [f32; N], h: f32) -> Self {
        Loop { t: 0.0, x: x0, h }
    }

    /// Advances one step of `ẋ = dynamics(t, x, control(t, x))`; the step counter `k`
    /// sets the clock to `(k + 1) h`, so time does not drift by accumulated rounding.
    pub fn step(
        &mut self,
        k: u32,
        control: impl Fn(f32, &[f32; N]) -> f32,
        dynamics: impl Fn(f32, &[f32; N], f32) -> [f32; N],
    ) {
        let f = |t: f32, x: &[f32; N]| dynamics(t, x, control(t, x));
        self.x = rk4_step(f, self.t, &self.x, self.h);
        self.t = (k + 1) as f32 * self.h;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pendulum_is_stabilised_in_single_precision() {
        let p = pendulum::Params::NOMINAL;
        let mut l = Loop::new([0.5f32, 0.0], 1e-3);
        for k in 0..10_000 {
            l.step(
                k,
                |_, x| pendulum::control(x, &p),
                |_, x, u| pendulum::dynamics(x, u, &p),
            );
        }
        assert!(l.x[0].abs() < 1e-4 && l.x[1].abs() < 1e-4, "{:?}", l.x);
    }

    #[test]
    fn jerk_system_tracks_the_sinusoid_in_single_precision() {
        let p = jerk_tracking::Params::NOMINAL;
        let mut l = Loop::new([0.2f32, 0.0, 0.0], 1e-3);
        let mut worst_late = 0.0f32;
        for k in 0..10_000 {
            l.step(
                k,
                |t, x| jerk_tracking::control(t, x, &p),
                |t, x, u| jerk_tracking::dynamics(t, x, u, &p),
            );
            if l.t >= 8.0 {
                worst_late = worst_late.max((l.x[0] - 0.5 * libm::sinf(l.t)).abs());
            }
        }
        assert!(worst_late < 1e-3, "tracking error {worst_late} after t = 8");
    }

    #[test]
    fn the_generated_types_are_single_precision() {
        let p: pendulum::Params = pendulum::Params::default();
        let g: f32 = p.g;
        assert_eq!(g, 9.81f32);
        let u: f32 = pendulum::control(&[0.0, 0.0], &p);
        assert_eq!(u, 0.0);
    }
}
