//! The reference filter `ω^{n+1}/(s + ω)^{n+1}` of `[controller] reference_filter`: it turns
//! a raw setpoint `r` into `y_r` and its first `n` derivatives, the array an external-
//! reference law takes.
//!
//! Its state is `w = [y_r, ẏ_r, …, y_r^{(n)}]` with `ẇ_k = w_{k+1}` for `k < n` and
//! `ẇ_n = ω^{n+1} r − Σ_j C(n+1, j) ω^{n+1−j} w_j` (the companion form of `(s + ω)^{n+1}`).
//! For a setpoint held over a step `dt` the step is exact and closed-form: with
//! `w_ss = [r, 0, …, 0]` (the rest point) and `N = A + ω I`, which is nilpotent because
//! `A` has the single eigenvalue `−ω`,
//!
//! ```text
//! w(t + dt) = w_ss + e^{−ω dt} Σ_{k=0}^{n} dt^k / k! · N^k (w(t) − w_ss)
//! ```
//!
//! Every target's `reference_filter` computes exactly this sum, term by term, in the
//! order of [`ReferenceFilter::step`]. The terms grow like `(ω dt)^k / k!` before the
//! factor `e^{−ω dt}` shrinks them, so the relative error grows like `e^{ω dt}` times
//! the rounding: the step agrees with a matrix exponential to 1e-12 for `ω dt` up to 2
//! and to 1e-10 at 5 (tests/codegen_reference_filter_e2e.rs), far beyond the `ω dt ≪ 1`
//! a filter runs at.

/// A reference filter of order `n + 1` with bandwidth `ω`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceFilter {
    /// `ω` in rad/s, positive and finite.
    pub bandwidth: f64,
    /// The system's `n`: the filter has `n + 1` states.
    pub n: usize,
}

impl ReferenceFilter {
    /// `c_j = C(n+1, j) ω^{n+1−j}` for `j = 0..n` (the last row of the companion matrix
    /// is `−c`; `c_n = (n+1) ω`).
    pub fn coefficients(&self) -> Vec<f64> {
        let m = self.n + 1;
        let mut binom = 1.0; // C(m, 0)
        (0..=self.n)
            .map(|j| {
                let c = binom * self.bandwidth.powi((m - j) as i32);
                binom = binom * (m - j) as f64 / (j + 1) as f64;
                c
            })
            .collect()
    }

    /// The diagonal entry `ω − c_n = −n ω` of the last row of `N`.
    pub fn last_diagonal(&self) -> f64 {
        -(self.n as f64) * self.bandwidth
    }

    /// The companion matrix `A` (row-major, `(n+1)²`) and the input column `b` of
    /// `ẇ = A w + b r`.
    pub fn companion(&self) -> (Vec<f64>, Vec<f64>) {
        let m = self.n + 1;
        let mut a = vec![0.0; m * m];
        for k in 0..self.n {
            a[k * m + k + 1] = 1.0;
        }
        for (j, c) in self.coefficients().into_iter().enumerate() {
            a[self.n * m + j] = -c;
        }
        let mut b = vec![0.0; m];
        b[self.n] = self.bandwidth.powi(m as i32);
        (a, b)
    }

    /// One exact zero-order-hold step of `w` (length `n + 1`) for the setpoint `r` held
    /// over `dt`.
    pub fn step(&self, w: &mut [f64], r: f64, dt: f64) {
        let n = self.n;
        let omega = self.bandwidth;
        let c = self.coefficients();
        let last_diagonal = self.last_diagonal();
        debug_assert_eq!(w.len(), n + 1, "the filter state has n + 1 entries");
        let mut term = w.to_vec();
        term[0] -= r;
        let mut acc = term.clone();
        for k in 1..=n {
            let s = dt / k as f64;
            let mut last = last_diagonal * term[n];
            for j in 0..n {
                last -= c[j] * term[j];
            }
            for i in 0..n {
                term[i] = s * (term[i + 1] + omega * term[i]);
            }
            term[n] = s * last;
            for (a, t) in acc.iter_mut().zip(&term) {
                *a += t;
            }
        }
        let e = (-omega * dt).exp();
        for (wi, a) in w.iter_mut().zip(&acc) {
            *wi = e * a;
        }
        w[0] += r;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_are_the_binomial_expansion() {
        // (s + 2)^3 = s^3 + 6 s^2 + 12 s + 8: c = [8, 12, 6].
        let f = ReferenceFilter {
            bandwidth: 2.0,
            n: 2,
        };
        assert_eq!(f.coefficients(), [8.0, 12.0, 6.0]);
        assert_eq!(f.last_diagonal(), -4.0);
    }

    #[test]
    fn first_order_filter_is_the_exponential_step() {
        let f = ReferenceFilter {
            bandwidth: 3.0,
            n: 0,
        };
        let mut w = [0.5];
        f.step(&mut w, 2.0, 0.1);
        let want = 2.0 + (0.5 - 2.0) * (-0.3f64).exp();
        assert!((w[0] - want).abs() < 1e-15);
    }

    #[test]
    fn the_rest_point_stays() {
        let f = ReferenceFilter {
            bandwidth: 5.0,
            n: 3,
        };
        let mut w = [1.5, 0.0, 0.0, 0.0];
        f.step(&mut w, 1.5, 0.37);
        assert_eq!(w, [1.5, 0.0, 0.0, 0.0]);
    }
}
