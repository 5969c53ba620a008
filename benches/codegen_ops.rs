//! Code generation costs: the operation counts of the lowered programs, how long lowering
//! and printing take, and how fast the tape evaluates (the simulation's inner loop).
//!
//! `cargo bench --bench codegen_ops` prints one table; there is no statistics harness,
//! each timing is the median of several runs.

#[path = "../tests/codegen_support/mod.rs"]
mod codegen_support;

use std::hint::black_box;
use std::time::{Duration, Instant};

use baclns_codegen::codegen::{generate, lower_input, Options, Target};

fn median(mut f: impl FnMut(), runs: usize) -> Duration {
    let mut times: Vec<Duration> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .collect();
    times.sort();
    times[runs / 2]
}

fn main() {
    println!(
        "{:<14} {:>9} {:>9} {:>6} {:>10} {:>12} {:>12} {:>12}",
        "system",
        "ctrl ops",
        "dyn ops",
        "temps",
        "lower",
        "generate C",
        "generate all",
        "tape eval"
    );
    for sys in [
        codegen_support::pendulum(),
        codegen_support::tracking(),
        codegen_support::coverage(),
    ] {
        let input = sys.input();
        let progs = lower_input(&input).unwrap();
        let lower = median(
            || {
                black_box(lower_input(black_box(&input)).unwrap());
            },
            51,
        );
        let gen_c = median(
            || {
                black_box(generate(&input, Target::C, &Options::default()).unwrap());
            },
            21,
        );
        let gen_all = median(
            || {
                for t in Target::ALL {
                    black_box(generate(&input, t, &Options::default()).unwrap());
                }
            },
            11,
        );
        let tape = progs.control.tape();
        let mut regs = vec![0.0; tape.n_regs()];
        let cases = sys.cases(1024, 3);
        let inputs: Vec<Vec<f64>> = cases
            .iter()
            .map(|c| {
                progs
                    .control_slots
                    .iter()
                    .map(|s| sys.slot_value(*s, c))
                    .collect()
            })
            .collect();
        let mut out = [0.0];
        let reps = 200;
        let eval = median(
            || {
                for _ in 0..reps {
                    for i in &inputs {
                        tape.eval(black_box(i), &mut regs, &mut out);
                        black_box(out[0]);
                    }
                }
            },
            7,
        );
        let per_eval = eval.as_secs_f64() / (reps * inputs.len()) as f64;
        println!(
            "{:<14} {:>9} {:>9} {:>6} {:>8.1}µs {:>10.1}µs {:>10.1}µs {:>10.1}ns",
            sys.name,
            progs.control.op_count().total(),
            progs.dynamics.op_count().total(),
            progs.control.temps().len() + progs.dynamics.temps().len(),
            lower.as_secs_f64() * 1e6,
            gen_c.as_secs_f64() * 1e6,
            gen_all.as_secs_f64() * 1e6,
            per_eval * 1e9
        );
    }
}
