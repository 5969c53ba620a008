//! Truncated Taylor series with expression coefficients, and the coefficient formulas
//! (Cauchy products, derivatives of products and quotients) the recurrences share.

use crate::expr::{ExprId, Pool};

/// A truncated Taylor series whose coefficients are expressions: coefficient `k` is the
/// `k`-th Taylor coefficient (the `k`-th time derivative divided by `k!`). The series has
/// [`order`](Series::order) `K` when it holds the coefficients `0..=K`.
///
/// Binary operations truncate to the smaller of the two orders.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Series(pub(super) Vec<ExprId>);

impl Series {
    /// The series with the given coefficients (`coeffs[k]` is coefficient `k`).
    ///
    /// # Panics
    /// When `coeffs` is empty (a series has at least its value).
    pub fn new(coeffs: Vec<ExprId>) -> Series {
        assert!(!coeffs.is_empty(), "a series has at least coefficient 0");
        Series(coeffs)
    }

    /// The constant `c` as a series of order `order`: `[c, 0, …, 0]`.
    pub fn constant(pool: &mut Pool, c: ExprId, order: usize) -> Series {
        let mut v = vec![pool.zero(); order + 1];
        v[0] = c;
        Series(v)
    }

    /// The truncation order `K` (the series holds coefficients `0..=K`).
    pub fn order(&self) -> usize {
        self.0.len() - 1
    }

    /// All coefficients, `0..=K`.
    pub fn coeffs(&self) -> &[ExprId] {
        &self.0
    }

    /// Coefficient `k`.
    ///
    /// # Panics
    /// When `k` exceeds the order.
    pub fn coeff(&self, k: usize) -> ExprId {
        self.0[k]
    }

    /// Coefficient 0: the value of the quantity at the current state.
    pub fn value(&self) -> ExprId {
        self.0[0]
    }

    /// The series truncated to `order` (at most its own order).
    ///
    /// # Panics
    /// When `order` exceeds the series' order.
    pub fn truncated(&self, order: usize) -> Series {
        assert!(
            order <= self.order(),
            "cannot extend a series by truncation"
        );
        Series(self.0[..=order].to_vec())
    }

    /// `self + other`.
    pub fn add(&self, pool: &mut Pool, other: &Series) -> Series {
        Series(
            self.0
                .iter()
                .zip(&other.0)
                .map(|(&a, &b)| pool.add2(a, b))
                .collect(),
        )
    }

    /// `self − other`.
    pub fn sub(&self, pool: &mut Pool, other: &Series) -> Series {
        Series(
            self.0
                .iter()
                .zip(&other.0)
                .map(|(&a, &b)| pool.sub(a, b))
                .collect(),
        )
    }

    /// `−self`.
    pub fn neg(&self, pool: &mut Pool) -> Series {
        Series(self.0.iter().map(|&a| pool.neg(a)).collect())
    }

    /// `c · self` for a time-constant expression `c` (a gain, a parameter, a number).
    pub fn scale(&self, pool: &mut Pool, c: ExprId) -> Series {
        Series(self.0.iter().map(|&a| pool.mul2(c, a)).collect())
    }

    /// The Cauchy product `self · other`, truncated: `c[k] = Σ_{i=0..k} a[i] b[k−i]`
    /// (zero coefficients are skipped, so a constant factor costs one product per
    /// coefficient).
    pub fn mul(&self, pool: &mut Pool, other: &Series) -> Series {
        let order = self.order().min(other.order());
        Series(
            (0..=order)
                .map(|k| cauchy(pool, None, &self.0, &other.0, k))
                .collect(),
        )
    }

    /// The quotient `self / other`, truncated. From `a = b·c`:
    /// `c[k] = (a[k] − Σ_{j=1..k} b[j] c[k−j]) / b[0]`.
    ///
    /// The recursions do not use it: they multiply by the series of the expression `1/g`,
    /// which is the same function but built from the atoms of the symbolic law.
    pub fn div(&self, pool: &mut Pool, other: &Series) -> Series {
        let order = self.order().min(other.order());
        let (a, b) = (&self.0, &other.0);
        let inv = pool.recip(b[0]);
        let mut c: Vec<ExprId> = Vec::with_capacity(order + 1);
        for k in 0..=order {
            let mut terms = vec![a[k]];
            for j in 1..=k {
                if !pool.is_zero(b[j]) && !pool.is_zero(c[k - j]) {
                    let m1 = pool.int(-1);
                    terms.push(pool.mul(&[m1, b[j], c[k - j]]));
                }
            }
            let num = pool.add(&terms);
            c.push(pool.mul2(num, inv));
        }
        Series(c)
    }

    /// The time derivative, one order lower: `ḃ[k] = (k+1) b[k+1]`.
    ///
    /// # Panics
    /// When the series has order 0 (its derivative is not known).
    pub fn derivative(&self, pool: &mut Pool) -> Series {
        assert!(
            self.order() >= 1,
            "the derivative of an order-0 series is unknown"
        );
        Series(
            (0..self.order())
                .map(|k| {
                    let c = pool.int(k as i64 + 1);
                    pool.mul2(c, self.0[k + 1])
                })
                .collect(),
        )
    }
}

/// `c · Σ_{i=0..k} a[i] b[k−i]`, the `k`-th coefficient of a Cauchy product (times an
/// optional constant `c`, folded into every term), skipping zero coefficients.
pub(super) fn cauchy(
    pool: &mut Pool,
    c: Option<ExprId>,
    a: &[ExprId],
    b: &[ExprId],
    k: usize,
) -> ExprId {
    let mut terms = Vec::with_capacity(k + 1);
    for i in 0..=k {
        let (x, y) = (a[i], b[k - i]);
        if pool.is_zero(x) || pool.is_zero(y) {
            continue;
        }
        terms.push(match c {
            Some(c) => pool.mul(&[c, x, y]),
            None => pool.mul2(x, y),
        });
    }
    pool.add(&terms)
}

/// The `k`-th coefficient of `a²`, using the symmetry of the Cauchy product:
/// `Σ_{i<k−i} 2 a[i] a[k−i] + a[k/2]²` (the last term for even `k` only).
pub(super) fn square_coeff(pool: &mut Pool, a: &[ExprId], k: usize) -> ExprId {
    let mut terms = Vec::with_capacity(k / 2 + 1);
    for i in 0..=k / 2 {
        let (x, y) = (a[i], a[k - i]);
        if pool.is_zero(x) || pool.is_zero(y) {
            continue;
        }
        terms.push(if i == k - i {
            pool.powi(x, 2)
        } else {
            let two = pool.int(2);
            pool.mul(&[two, x, y])
        });
    }
    pool.add(&terms)
}

/// `(s/k) Σ_{j=1..k} j a[j] h[k−j]`: coefficient `k ≥ 1` of `y` when `ẏ = s·ȧ·h` (`s = ±1`),
/// since `(ȧ h)[k−1] = Σ_{j=1..k} j a[j] h[k−j]` and `y[k] = ẏ[k−1]/k`.
pub(super) fn dprod(pool: &mut Pool, sign: i64, a: &[ExprId], h: &[ExprId], k: usize) -> ExprId {
    let mut terms = Vec::with_capacity(k);
    for j in 1..=k {
        let (x, y) = (a[j], h[k - j]);
        if pool.is_zero(x) || pool.is_zero(y) {
            continue;
        }
        let c = pool.frac(sign * j as i64, k as i64);
        terms.push(pool.mul(&[c, x, y]));
    }
    pool.add(&terms)
}

/// Coefficient `k ≥ 1` of `y` when `ẏ·q = ẇ`, given the terms of `w[k]` (i.e. of
/// `ẇ[k−1]/k`): from `Σ_{j=1..k} j y[j] q[k−j] = k w[k]`,
/// `y[k] = (w[k] − Σ_{j=1..k−1} (j/k) y[j] q[k−j]) / q[0]`.
pub(super) fn dquot(
    pool: &mut Pool,
    mut w: Vec<ExprId>,
    y: &[ExprId],
    q: &[ExprId],
    k: usize,
) -> ExprId {
    for j in 1..k {
        let (a, b) = (y[j], q[k - j]);
        if pool.is_zero(a) || pool.is_zero(b) {
            continue;
        }
        let c = pool.frac(-(j as i64), k as i64);
        w.push(pool.mul(&[c, a, b]));
    }
    let num = pool.add(&w);
    let inv = pool.recip(q[0]);
    pool.mul2(num, inv)
}
