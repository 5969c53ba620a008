//! Drawing one row's system: a counter-based random stream keyed by `(seed, id)` and the
//! system file it writes.
//!
//! Row `id` never sees another row's draws: its stream starts from a hash of the seed and the
//! id alone, so any shard, on any machine, in any order, draws the same system for it.

use std::fmt::Write as _;

use super::family::{round, Factor, Family, InputForm, RowMethod};
use crate::expr::identity::SplitMix64;

/// The random stream of row `id` of the dataset with `seed`: SplitMix64 started from
/// `mix(mix(seed) ^ mix(id ^ ROW_TAG))`, where `mix` is SplitMix64's first output.
pub(crate) struct Stream(SplitMix64);

/// Separates the id's hash from the seed's, so `(seed, id)` and `(id, seed)` differ.
const ROW_TAG: u64 = 0xD1B5_4A32_D192_ED03;

fn mix(z: u64) -> u64 {
    SplitMix64(z).next_u64()
}

impl Stream {
    /// The stream of row `id` for `seed`.
    pub(crate) fn new(seed: u64, id: u64) -> Stream {
        Stream(SplitMix64(mix(mix(seed) ^ mix(id ^ ROW_TAG))))
    }

    /// Uniform in `[lo, hi)` (`lo` when the range is empty).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.uniform(lo, hi)
    }

    /// Uniform in `lo..=hi`.
    fn int(&mut self, lo: u32, hi: u32) -> u32 {
        let span = u64::from(hi - lo) + 1;
        lo + (self.0.next_u64() % span) as u32
    }

    /// One of `items`, uniformly.
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.int(0, items.len() as u32 - 1) as usize]
    }

    /// True with probability `p`.
    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.uniform(0.0, 1.0) < p
    }
}

/// A number as it is written in the system file: Rust's shortest round-trip form, which the
/// system file reads as the exact decimal (`0.25` is 1/4).
fn number(x: f64) -> String {
    format!("{x:?}")
}

/// What a row's system draw produced.
pub(crate) struct Drawn {
    /// The number of states.
    pub n: usize,
    /// The method of its `[controller]`.
    pub method: RowMethod,
    /// The complete system file.
    pub system_toml: String,
}

/// The parameters drawn so far, with their values (`a1..` for drifts, `b1..` for inputs).
struct Names {
    list: Vec<(String, f64)>,
    drift: usize,
    input: usize,
}

impl Names {
    /// The constant `value` written as a number, or with probability `p` as a new named
    /// parameter of the given prefix.
    fn constant(&mut self, rng: &mut Stream, p: f64, value: f64, drift: bool) -> String {
        if !rng.chance(p) {
            return number(value);
        }
        let name = if drift {
            self.drift += 1;
            format!("a{}", self.drift)
        } else {
            self.input += 1;
            format!("b{}", self.input)
        };
        self.list.push((name.clone(), value));
        name
    }
}

/// A library factor in state `j` (1-based); `degree` is the power of a `poly` factor.
fn factor(kind: Factor, j: usize, degree: u32) -> String {
    match kind {
        Factor::Poly if degree == 1 => format!("x{j}"),
        Factor::Poly => format!("x{j}^{degree}"),
        Factor::Sin => format!("sin(x{j})"),
        Factor::Cos => format!("cos(x{j})"),
        Factor::Gauss => format!("exp(-x{j}^2)"),
        Factor::Tanh => format!("tanh(x{j})"),
    }
}

/// Draws the system of row `id`: its number of states, method, drifts, input coefficients,
/// gains and (with `[simulation]`) initial state, in that order from the row's stream.
pub(crate) fn draw(family: &Family, seed: u64, id: u64) -> Drawn {
    let mut rng = Stream::new(seed, id);
    let d = family.decimals;
    let n = rng.int(family.n.0, family.n.1) as usize;
    let method = rng.pick(&family.controller.methods);
    let mut names = Names {
        list: Vec::new(),
        drift: 0,
        input: 0,
    };
    let drift = &family.drift;
    let mut equations = Vec::with_capacity(n);
    for i in 1..=n {
        // The drift f_i(x_1..x_i): a sum of coefficient × product of library factors.
        let mut text = String::new();
        let terms = rng.int(drift.terms.0, drift.terms.1);
        for _ in 0..terms {
            let factors = rng.int(1, drift.max_factors);
            let mut product = Vec::with_capacity(factors as usize);
            for _ in 0..factors {
                let kind = rng.pick(&drift.library);
                let j = rng.int(1, i as u32) as usize;
                let degree = if kind == Factor::Poly {
                    rng.int(1, drift.max_degree)
                } else {
                    1
                };
                product.push(factor(kind, j, degree));
            }
            let c = round(rng.uniform(drift.coefficients.0, drift.coefficients.1), d);
            if c == 0.0 {
                continue;
            }
            let coefficient = names.constant(&mut rng, family.parameters.drift, c.abs(), true);
            let sign = if c < 0.0 { "-" } else { "+" };
            if text.is_empty() {
                if c < 0.0 {
                    text.push('-');
                }
            } else {
                let _ = write!(text, " {sign} ");
            }
            let _ = write!(text, "{coefficient}*{}", product.join("*"));
        }
        // The input coefficient g_i, of x_{i+1} (or of u): c, or c + s(x_j)^2.
        let form = rng.pick(&family.input.forms);
        let c = round(
            rng.uniform(family.input.constant.0, family.input.constant.1),
            d,
        );
        let c = names.constant(&mut rng, family.parameters.input, c, false);
        let g = match form {
            InputForm::Constant => c,
            InputForm::Squared => {
                let kind = rng.pick(&drift.library);
                let j = rng.int(1, i as u32) as usize;
                format!("({c} + {}^2)", factor(kind, j, 1))
            }
        };
        let next = if i < n {
            format!("x{}", i + 1)
        } else {
            "u".to_string()
        };
        if text.is_empty() {
            equations.push(format!("{g}*{next}"));
        } else {
            equations.push(format!("{text} + {g}*{next}"));
        }
    }
    let gains: Vec<String> = (0..n)
        .map(|_| {
            number(round(
                rng.uniform(family.controller.gains.0, family.controller.gains.1),
                d,
            ))
        })
        .collect();
    let initial: Option<Vec<String>> = family.simulation.as_ref().map(|s| {
        (0..n)
            .map(|_| number(round(rng.uniform(s.initial_state.0, s.initial_state.1), d)))
            .collect()
    });

    let mut out = String::new();
    let _ = writeln!(out, "name = \"{}_{id}\"", family.name);
    let _ = writeln!(
        out,
        "description = \"row {id} of the dataset family {} with seed {seed}\"",
        family.name
    );
    let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
    let _ = writeln!(out, "states = [{}]", states.join(", "));
    let _ = writeln!(out, "input = \"u\"");
    if !names.list.is_empty() {
        let _ = writeln!(out, "\n[parameters]");
        for (name, value) in &names.list {
            let _ = writeln!(out, "{name} = {}", number(*value));
        }
    }
    let _ = writeln!(out, "\n[dynamics]");
    for (i, e) in equations.iter().enumerate() {
        let _ = writeln!(out, "x{} = \"{e}\"", i + 1);
    }
    let _ = writeln!(out, "\n[controller]");
    let _ = writeln!(out, "method = \"{}\"", method.name());
    let _ = writeln!(out, "gains = [{}]", gains.join(", "));
    if let (Some(s), Some(x0)) = (&family.simulation, initial) {
        let _ = writeln!(out, "\n[simulation]");
        let _ = writeln!(out, "t_final = {}", number(s.t_final));
        let _ = writeln!(out, "dt = {}", number(s.dt));
        let _ = writeln!(out, "initial_state = [{}]", x0.join(", "));
    }
    Drawn {
        n,
        method,
        system_toml: out,
    }
}
