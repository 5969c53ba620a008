//! Hand-written closed loops for the simulation tests (no symbolic core involved).
#![allow(dead_code)]

use baclns_codegen::internal::sim::ClosedLoop;
use nalgebra::{DMatrix, DVector};

/// A closed loop made of closures.
pub struct Closures<U, F, Z> {
    pub n: usize,
    pub control: U,
    pub dynamics: F,
    pub errors: Z,
    pub reference: fn(f64) -> f64,
    pub names: Vec<String>,
}

impl<U, F, Z> ClosedLoop for Closures<U, F, Z>
where
    U: Fn(f64, &[f64]) -> f64,
    F: Fn(f64, &[f64], f64, &mut [f64]),
    Z: Fn(f64, &[f64], &mut [f64]),
{
    fn n(&self) -> usize {
        self.n
    }
    fn control(&self, t: f64, x: &[f64]) -> f64 {
        (self.control)(t, x)
    }
    fn dynamics(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        (self.dynamics)(t, x, u, dx)
    }
    fn reference(&self, t: f64) -> f64 {
        (self.reference)(t)
    }
    fn errors(&self, t: f64, x: &[f64], z: &mut [f64]) {
        (self.errors)(t, x, z)
    }
    fn state_name(&self, i: usize) -> String {
        self.names[i].clone()
    }
}

pub const K1: f64 = 2.0;
pub const K2: f64 = 3.0;

/// ẋ1 = x2, ẋ2 = u under u = −(1 + k1 k2) x1 − (k1 + k2) x2 with k = [2, 3]:
/// backstepping with z1 = x1, z2 = x2 + k1 x1.
pub fn double_integrator() -> impl ClosedLoop {
    Closures {
        n: 2,
        control: |_t: f64, x: &[f64]| -(1.0 + K1 * K2) * x[0] - (K1 + K2) * x[1],
        dynamics: |_t: f64, x: &[f64], u: f64, dx: &mut [f64]| {
            dx[0] = x[1];
            dx[1] = u;
        },
        errors: |_t: f64, x: &[f64], z: &mut [f64]| {
            z[0] = x[0];
            z[1] = x[1] + K1 * x[0];
        },
        reference: |_| 0.0,
        names: vec!["x1".into(), "x2".into()],
    }
}

/// The closed-loop matrix of [`double_integrator`]: ẋ = A x.
pub fn closed_loop_matrix() -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -(1.0 + K1 * K2), -(K1 + K2)])
}

/// The exact solution `exp(A t) x0` of the linear closed loop.
pub fn exact(t: f64, x0: &[f64]) -> DVector<f64> {
    (closed_loop_matrix() * t).exp() * DVector::from_column_slice(x0)
}

/// A three-state chain ẋ1 = x2, ẋ2 = x3, ẋ3 = u tracking y_r = 0.5 sin t by
/// backstepping with k = [1, 2, 3] (errors written by hand).
pub fn triple_integrator_tracking() -> impl ClosedLoop {
    const K: [f64; 3] = [1.0, 2.0, 3.0];
    // With e1 = x1 − r: z1 = e1, z2 = ė1 + k1 e1 (so ż1 = −k1 z1 + z2), and
    // z3 = ż2 + z1 + k2 z2 (so ż2 = −z1 − k2 z2 + z3), where ė1 = x2 − ṙ, ë1 = x3 − r̈.
    fn zs(t: f64, x: &[f64]) -> [f64; 3] {
        let (r, r1, r2) = (0.5 * t.sin(), 0.5 * t.cos(), -0.5 * t.sin());
        let [k1, k2, _] = K;
        let e1 = x[0] - r;
        let e1d = x[1] - r1;
        let z2 = e1d + k1 * e1;
        let z2d = x[2] - r2 + k1 * e1d;
        [e1, z2, z2d + e1 + k2 * z2]
    }
    Closures {
        n: 3,
        control: |t: f64, x: &[f64]| {
            // Makes ż3 = −z2 − k3 z3, where ż3 = (u − r⃛) + k1 ë1 + ė1 + k2 ż2; then
            // V̇ = −k1 z1² − k2 z2² − k3 z3².
            let [k1, k2, k3] = K;
            let [_, z2, z3] = zs(t, x);
            let (r1, r2, r3) = (0.5 * t.cos(), -0.5 * t.sin(), -0.5 * t.cos());
            let e1d = x[1] - r1;
            let e1dd = x[2] - r2;
            let z2d = e1dd + k1 * e1d;
            r3 - k1 * e1dd - e1d - k2 * z2d - z2 - k3 * z3
        },
        dynamics: |_t: f64, x: &[f64], u: f64, dx: &mut [f64]| {
            dx[0] = x[1];
            dx[1] = x[2];
            dx[2] = u;
        },
        errors: |t: f64, x: &[f64], z: &mut [f64]| z.copy_from_slice(&zs(t, x)),
        reference: |t| 0.5 * t.sin(),
        names: vec!["p".into(), "v".into(), "a".into()],
    }
}
