//! Local stability of a regulation law at the origin: the closed-loop Jacobian at `x = 0`
//! with nominal parameters, its characteristic polynomial and eigenvalues.
//!
//! This is what exposes the BaCLNS recursion's failures without a simulation (for
//! `ẋ1 = 3 x1 + x2, ẋ2 = u`, k = [2, 3] the eigenvalues are {1, −3}). It needs no linear
//! algebra crate: the characteristic polynomial comes from the Faddeev–LeVerrier recursion and
//! its roots from the Aberth–Ehrlich iteration, both fine for the small `n` where the report
//! is made (up to [`MAX_N`]).

use super::Law;
use crate::expr::ExprId;
use crate::system::{Reference, System};

/// Largest `n` for which eigenvalues are computed.
pub const MAX_N: usize = 12;

/// The linearization of the closed loop at the origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// Row-major Jacobian `∂ẋ_i/∂x_j` at the origin (file order of states).
    pub jacobian: Vec<Vec<f64>>,
    /// Eigenvalues as `(re, im)`, sorted by real part then imaginary part.
    pub eigenvalues: Vec<(f64, f64)>,
}

impl Linearization {
    /// How many eigenvalues have a positive real part (beyond a small tolerance).
    pub fn unstable_count(&self) -> usize {
        self.eigenvalues.iter().filter(|(re, _)| *re > 1e-9).count()
    }

    /// Whether every eigenvalue has a negative real part.
    pub fn is_stable(&self) -> bool {
        self.eigenvalues.iter().all(|(re, _)| *re < -1e-9)
    }

    /// The eigenvalues as text, e.g. `{1, -3}` or `{0.5 ± 0.866i, -1}`.
    pub fn eigenvalues_text(&self) -> String {
        let ev = &self.eigenvalues;
        let mut used = vec![false; ev.len()];
        let mut parts = Vec::new();
        for i in 0..ev.len() {
            if used[i] {
                continue;
            }
            used[i] = true;
            let (re, im) = ev[i];
            if im.abs() > 1e-9 {
                parts.push(format!("{} ± {}i", short(re), short(im.abs())));
                // Its conjugate, wherever the sort put it (a real eigenvalue with the same
                // real part can sit between the two).
                if let Some(j) = (i + 1..ev.len()).find(|&j| {
                    !used[j] && (ev[j].0 - re).abs() < 1e-6 && (ev[j].1 + im).abs() < 1e-6
                }) {
                    used[j] = true;
                }
            } else {
                parts.push(short(re));
            }
        }
        format!("{{{}}}", parts.join(", "))
    }
}

fn short(v: f64) -> String {
    let r = (v * 1e4).round() / 1e4;
    let r = if r == 0.0 { 0.0 } else { r };
    format!("{r}")
}

/// The linearization at the origin, when the origin is a closed-loop equilibrium of a
/// time-invariant regulation problem with `n ≤ MAX_N`; `None` otherwise.
pub fn at_origin(sys: &mut System, law: &Law) -> Option<Linearization> {
    let n = sys.n();
    if n > MAX_N {
        return None;
    }
    match &sys.reference {
        Reference::Expr(r) if sys.pool.is_zero(*r) => {}
        _ => return None,
    }
    let u = sys.input.sym;
    let closed: Vec<ExprId> = sys
        .pool
        .substitute_many(&sys.dynamics.clone(), &[(u, law.control)]);
    if closed.iter().any(|&e| sys.pool.depends_on(e, sys.time)) {
        return None;
    }
    let mut env = vec![f64::NAN; sys.pool.symbol_count()];
    for (s, v) in sys.constant_values() {
        env[s.index()] = v;
    }
    for s in &sys.states {
        env[s.sym.index()] = 0.0;
    }
    let at0 = sys.pool.eval_many(&closed, &env);
    if at0.iter().any(|v| !v.is_finite() || v.abs() > 1e-9) {
        return None; // the origin is not an equilibrium of the closed loop
    }
    // Forward-mode derivatives on the flattened DAG: n cheap passes instead of n² symbolic
    // derivatives of a law that can have tens of thousands of nodes.
    let tape = sys.pool.tape(&closed);
    let mut jac = vec![vec![0.0; n]; n];
    for (j, s) in sys.states.iter().enumerate() {
        let mut tangent = vec![0.0; env.len()];
        tangent[s.sym.index()] = 1.0;
        for (i, (_, d)) in tape
            .eval_with_tangent(&env, &tangent)
            .into_iter()
            .enumerate()
        {
            jac[i][j] = d;
        }
    }
    if jac.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    let poly = characteristic_polynomial(&jac);
    let mut eigenvalues = roots(&poly);
    // Finite entries can still overflow in the characteristic polynomial (a gain of 1e308):
    // then there is nothing to report, rather than NaN eigenvalues read as "undecided".
    if eigenvalues
        .iter()
        .any(|(re, im)| !re.is_finite() || !im.is_finite())
    {
        return None;
    }
    eigenvalues.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    Some(Linearization {
        jacobian: jac,
        eigenvalues,
    })
}

/// Coefficients `c_0..c_n` of `det(λI − A) = λ^n + c_1 λ^{n−1} + … + c_n` (with `c_0 = 1`), by
/// the Faddeev–LeVerrier recursion.
fn characteristic_polynomial(a: &[Vec<f64>]) -> Vec<f64> {
    let n = a.len();
    let mut c = vec![1.0];
    let mut m = vec![vec![0.0; n]; n]; // M_0 = 0
    for k in 1..=n {
        // M_k = A M_{k-1} + c_{k-1} I
        let mut next = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in 0..n {
                next[i][j] = (0..n).map(|l| a[i][l] * m[l][j]).sum::<f64>()
                    + if i == j { c[k - 1] } else { 0.0 };
            }
        }
        m = next;
        // c_k = -tr(A M_k) / k
        let tr: f64 = (0..n)
            .map(|i| (0..n).map(|l| a[i][l] * m[l][i]).sum::<f64>())
            .sum();
        c.push(-tr / k as f64);
    }
    c
}

#[derive(Clone, Copy)]
struct C(f64, f64);

impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
}

/// Roots of the monic polynomial with coefficients `c_0 = 1, c_1..c_n` (Aberth–Ehrlich).
fn roots(c: &[f64]) -> Vec<(f64, f64)> {
    let n = c.len() - 1;
    if n == 0 {
        return Vec::new();
    }
    let eval = |z: C| -> (C, C) {
        // p(z) and p'(z) by Horner.
        let (mut p, mut dp) = (C(c[0], 0.0), C(0.0, 0.0));
        for &ck in &c[1..] {
            dp = dp.mul(z).add(p);
            p = p.mul(z).add(C(ck, 0.0));
        }
        (p, dp)
    };
    let radius = 1.0 + c[1..].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut z: Vec<C> = (0..n)
        .map(|k| {
            let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64 + 0.4;
            C(radius * 0.5 * th.cos(), radius * 0.5 * th.sin())
        })
        .collect();
    for _ in 0..500 {
        let mut moved = 0.0f64;
        for i in 0..n {
            let (p, dp) = eval(z[i]);
            if p.abs() == 0.0 {
                continue;
            }
            let ratio = p.div(dp);
            let mut s = C(0.0, 0.0);
            for j in 0..n {
                if j != i {
                    s = s.add(C(1.0, 0.0).div(z[i].sub(z[j])));
                }
            }
            let w = ratio.div(C(1.0, 0.0).sub(ratio.mul(s)));
            z[i] = z[i].sub(w);
            moved = moved.max(w.abs());
        }
        if moved < 1e-14 * radius {
            break;
        }
    }
    z.into_iter()
        .map(|r| (r.0, if r.1.abs() < 1e-9 { 0.0 } else { r.1 }))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_a_known_matrix() {
        // x1' = 3 x1 + x2 with the BaCLNS law for k = [2, 3]: u = -(a k1 + k1 k2) x1 - (k1 + k2) x2.
        let a = vec![vec![3.0, 1.0], vec![-12.0, -5.0]];
        let mut ev = roots(&characteristic_polynomial(&a));
        ev.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(
            (ev[0].0 + 3.0).abs() < 1e-9 && (ev[1].0 - 1.0).abs() < 1e-9,
            "{ev:?}"
        );
    }

    #[test]
    fn complex_pair() {
        let lin = Linearization {
            jacobian: vec![],
            eigenvalues: vec![(-1.0, 0.0), (0.5, -0.866), (0.5, 0.866)],
        };
        assert_eq!(lin.eigenvalues_text(), "{-1, 0.5 ± 0.866i}");
        assert_eq!(lin.unstable_count(), 2);
    }

    #[test]
    fn complex_pair_around_a_real_eigenvalue_with_the_same_real_part() {
        // The sort puts -1 between -1 - 1.5i and -1 + 1.5i.
        let lin = Linearization {
            jacobian: vec![],
            eigenvalues: vec![(-1.0, -1.5), (-1.0, 0.0), (-1.0, 1.5)],
        };
        assert_eq!(lin.eigenvalues_text(), "{-1 ± 1.5i, -1}");
    }
}
