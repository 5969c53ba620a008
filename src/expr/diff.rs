//! Symbolic differentiation, memoised per node and variable, and time derivatives along a
//! flow.

use std::collections::HashMap;

use super::{ExprId, Func, Node, Pool, SymId};

/// A derivative was needed through a function that is not smooth (`abs`, `sign`, `min`,
/// `max`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotSmooth {
    /// The offending function.
    pub func: Func,
    /// The call node whose derivative was needed.
    pub call: ExprId,
}

impl Pool {
    /// `∂e/∂x`.
    ///
    /// # Errors
    /// [`NotSmooth`] when the derivative passes through `abs`, `sign`, `min` or `max` whose
    /// argument depends on `x`.
    pub fn diff(&mut self, e: ExprId, x: SymId) -> Result<ExprId, NotSmooth> {
        if let Some(&d) = self.diff_memo.get(&(e, x)) {
            return Ok(d);
        }
        let todo = self.pending(e, |id| self.diff_memo.contains_key(&(id, x)));
        for id in todo {
            let d = self.diff_node(id, x)?;
            self.diff_memo.insert((id, x), d);
        }
        Ok(self.diff_memo[&(e, x)])
    }

    /// The derivative of one node, its children's derivatives being memoised already.
    fn diff_node(&mut self, id: ExprId, x: SymId) -> Result<ExprId, NotSmooth> {
        let ds: Vec<ExprId> = self
            .children(id)
            .iter()
            .map(|c| self.diff_memo[&(*c, x)])
            .collect();
        let leaf = match self[id] {
            Node::Sym(s) if s == x => self.one(),
            _ => self.zero(),
        };
        self.chain_rule(id, &ds, leaf)
    }

    /// The derivative of node `id` given the derivatives `ds` of its children (in the
    /// order of [`Pool::children`]) and, for a symbol, its own derivative `leaf`. The same
    /// rule serves partial derivatives (`ds` are `∂/∂x`) and derivatives along a flow
    /// (`ds` are time derivatives).
    fn chain_rule(&mut self, id: ExprId, ds: &[ExprId], leaf: ExprId) -> Result<ExprId, NotSmooth> {
        let node = self[id].clone();
        let r = match node {
            Node::Num(_) | Node::Pi => self.zero(),
            Node::Sym(_) => leaf,
            Node::Add(_) => {
                let ds: Vec<ExprId> = ds.iter().copied().filter(|d| !self.is_zero(*d)).collect();
                self.add(&ds)
            }
            Node::Mul(fs) => {
                let mut terms = Vec::new();
                for (i, &df) in ds.iter().enumerate() {
                    if self.is_zero(df) {
                        continue;
                    }
                    let mut prod: Vec<ExprId> = Vec::with_capacity(fs.len());
                    prod.push(df);
                    prod.extend(
                        fs.iter()
                            .enumerate()
                            .filter(|(j, _)| *j != i)
                            .map(|(_, g)| *g),
                    );
                    terms.push(self.mul(&prod));
                }
                self.add(&terms)
            }
            Node::Pow(b, e) => {
                let (db, de) = (ds[0], ds[1]);
                if self.is_zero(de) {
                    if self.is_zero(db) {
                        self.zero()
                    } else {
                        // e * b^(e-1) * b'
                        let m1 = self.int(-1);
                        let em1 = self.add2(e, m1);
                        let p = self.pow(b, em1);
                        self.mul(&[e, p, db])
                    }
                } else {
                    // b^e * (e' log b + e b'/b)
                    let lb = self.call(Func::Log, &[b]);
                    let t1 = self.mul(&[de, lb]);
                    let rb = self.recip(b);
                    let t2 = self.mul(&[e, db, rb]);
                    let s = self.add2(t1, t2);
                    self.mul(&[id, s])
                }
            }
            Node::Call(f, args) => {
                if ds.iter().all(|d| self.is_zero(*d)) {
                    return Ok(self.zero());
                }
                if !f.is_smooth() {
                    return Err(NotSmooth { func: f, call: id });
                }
                let a = args[0];
                let da = ds[0];
                let outer = match f {
                    Func::Sin => self.call(Func::Cos, &[a]),
                    Func::Cos => {
                        let s = self.call(Func::Sin, &[a]);
                        self.neg(s)
                    }
                    Func::Tan => {
                        // 1 + tan(a)^2, which stays polynomial in the atom tan(a).
                        let one = self.one();
                        let t2 = self.powi(id, 2);
                        self.add2(one, t2)
                    }
                    Func::Asin | Func::Acos => {
                        let one = self.one();
                        let a2 = self.powi(a, 2);
                        let na2 = self.neg(a2);
                        let s = self.add2(one, na2);
                        let mh = self.frac(-1, 2);
                        let r = self.pow(s, mh);
                        if f == Func::Acos {
                            self.neg(r)
                        } else {
                            r
                        }
                    }
                    Func::Atan => {
                        let one = self.one();
                        let a2 = self.powi(a, 2);
                        let s = self.add2(one, a2);
                        self.recip(s)
                    }
                    Func::Sinh => self.call(Func::Cosh, &[a]),
                    Func::Cosh => self.call(Func::Sinh, &[a]),
                    Func::Tanh => {
                        let one = self.one();
                        let t2 = self.powi(id, 2);
                        let nt2 = self.neg(t2);
                        self.add2(one, nt2)
                    }
                    Func::Exp => id,
                    Func::Log => self.recip(a),
                    Func::Atan2 => {
                        // d atan2(y, w) = (w dy - y dw) / (w^2 + y^2)
                        let (y, w) = (args[0], args[1]);
                        let (dy, dw) = (ds[0], ds[1]);
                        let t1 = self.mul2(w, dy);
                        let t2 = self.mul2(y, dw);
                        let num = self.sub(t1, t2);
                        let w2 = self.powi(w, 2);
                        let y2 = self.powi(y, 2);
                        let den = self.add2(w2, y2);
                        return Ok(self.div(num, den));
                    }
                    Func::Abs | Func::Sign | Func::Min | Func::Max => {
                        unreachable!("rejected above")
                    }
                };
                self.mul2(outer, da)
            }
        };
        Ok(r)
    }

    /// The total time derivative of `e` along a flow:
    /// `de/dt = ∂e/∂t + Σ_j ∂e/∂s_j · flow_j` for the pairs `(s_j, flow_j)`.
    ///
    /// `time` is the explicit time symbol, if `e` may depend on it. Reference derivatives are
    /// handled by listing `(yr_k, yr_{k+1})` among the flow pairs.
    ///
    /// # Errors
    /// [`NotSmooth`] as for [`Pool::diff`].
    pub fn time_derivative(
        &mut self,
        e: ExprId,
        time: Option<SymId>,
        flow: &[(SymId, ExprId)],
    ) -> Result<ExprId, NotSmooth> {
        // One forward (tangent) pass: each node's time derivative from its children's,
        // so the result has one new node per node of `e` instead of one per node and
        // variable (as `Σ_j ∂e/∂s_j · flow_j` would), which keeps the derivatives of
        // backstepping's nested virtual controls small.
        let key = FlowKey {
            time,
            flow: flow.to_vec(),
        };
        let memo_index = match self.flow_memos.iter().position(|(k, _)| *k == key) {
            Some(i) => i,
            None => {
                self.flow_memos.push((key, HashMap::new()));
                self.flow_memos.len() - 1
            }
        };
        if let Some(&d) = self.flow_memos[memo_index].1.get(&e) {
            return Ok(d);
        }
        let memo = &self.flow_memos[memo_index].1;
        let todo = self.pending(e, |id| memo.contains_key(&id));
        for id in todo {
            let ds: Vec<ExprId> = {
                let memo = &self.flow_memos[memo_index].1;
                self.children(id).iter().map(|c| memo[c]).collect()
            };
            let leaf = match self[id] {
                Node::Sym(s) if Some(s) == time => self.one(),
                Node::Sym(s) => flow
                    .iter()
                    .find(|(v, _)| *v == s)
                    .map_or(self.zero(), |&(_, f)| f),
                _ => self.zero(),
            };
            let d = self.chain_rule(id, &ds, leaf)?;
            self.flow_memos[memo_index].1.insert(id, d);
        }
        Ok(self.flow_memos[memo_index].1[&e])
    }
}

/// Identifies a flow for the memo of [`Pool::time_derivative`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct FlowKey {
    time: Option<SymId>,
    flow: Vec<(SymId, ExprId)>,
}
