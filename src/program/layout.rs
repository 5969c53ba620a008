//! Print layout shared by every back end: operator precedence, where parentheses go, and
//! how long statements are split into temporaries.

use super::{BinOp, Op};

/// Precedence levels used by every printer: sums 1, products 2, negation 3, atoms 4.
pub fn precedence(op: &Op) -> u8 {
    match op {
        Op::Bin(BinOp::Add | BinOp::Sub, ..) => 1,
        Op::Bin(BinOp::Mul | BinOp::Div, ..) => 2,
        Op::Neg(_) => 3,
        Op::Input(_) | Op::Call1(..) | Op::Call2(..) => 4,
        Op::Const(c) => {
            if *c < 0.0 {
                3
            } else {
                4
            }
        }
    }
}

/// Whether operand `child` of `parent` is printed in parentheses (when it is not a
/// temporary). Operators print left-associatively and the tree is printed faithfully: a
/// right operand of equal precedence is parenthesised, so the printed code evaluates
/// exactly the program's operations in the program's order. A negation under a product
/// is not parenthesised on the left (`-a*b` equals `-(a*b)` exactly in IEEE arithmetic),
/// and a negative operand on the right always is (`a*(-b)`).
pub fn needs_parens(parent: &Op, child: &Op, right: bool) -> bool {
    let (pp, cp) = (precedence(parent), precedence(child));
    match parent {
        Op::Neg(_) => cp == 1 || cp == 3,
        Op::Bin(..) => {
            if right {
                cp <= pp || cp == 3
            } else {
                cp < pp
            }
        }
        _ => false,
    }
}

/// Estimated width of a temporary's name.
const TEMP_WIDTH: usize = 7;
/// Estimated width of a call's name and parentheses (the longest spelling over targets).
const CALL_WIDTH: usize = 15;

fn const_width(c: f64) -> usize {
    // The longest spelling over targets: the shortest round-trip digits plus a suffix, or
    // a named constant path.
    format!("{c:?}").len() + 4
}

/// Marks extra temporaries so that no statement's estimated width exceeds `max`.
pub(super) fn split_wide(ops: &[Op], is_temp: &mut [bool], max: usize, input_widths: &[usize]) {
    let mut width = vec![0usize; ops.len()];
    for i in 0..ops.len() {
        let op = ops[i];
        let leaf_width = match op {
            Op::Input(s) => Some(input_widths.get(s).copied().unwrap_or(8)),
            Op::Const(c) => Some(const_width(c)),
            _ => None,
        };
        if let Some(w) = leaf_width {
            width[i] = w;
            continue;
        }
        loop {
            let w = inline_width(ops, is_temp, &width, i);
            if w <= max {
                width[i] = w;
                break;
            }
            // Hoist the widest operand that can be hoisted.
            let widest = op
                .operands()
                .filter(|&o| !is_temp[o] && !ops[o].is_leaf())
                .max_by_key(|&o| (width[o], std::cmp::Reverse(o)));
            match widest {
                Some(o) => is_temp[o] = true,
                None => {
                    width[i] = w;
                    break;
                }
            }
        }
    }
}

fn inline_width(ops: &[Op], is_temp: &[bool], width: &[usize], i: usize) -> usize {
    let op = &ops[i];
    let operand = |o: usize, right: bool| -> usize {
        if is_temp[o] {
            TEMP_WIDTH
        } else {
            width[o]
                + if needs_parens(op, &ops[o], right) {
                    2
                } else {
                    0
                }
        }
    };
    match *op {
        Op::Input(_) | Op::Const(_) => width[i],
        Op::Neg(a) => 1 + operand(a, false),
        Op::Bin(_, a, b) => operand(a, false) + 3 + operand(b, true),
        Op::Call1(_, a) => CALL_WIDTH + operand(a, false),
        Op::Call2(_, a, b) => CALL_WIDTH + operand(a, false) + 2 + operand(b, false),
    }
}
