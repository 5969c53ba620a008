//! Code generation costs: the operation counts of the lowered programs, how long lowering
//! and printing take, and how fast the tape evaluates (the simulation's inner loop).
//!
//! `cargo bench --bench codegen_ops` prints one table; there is no statistics harness,
//! each timing is the median of several runs.

#[path = "../bench/chains.rs"]
mod chains;
#[path = "../tests/codegen_support/mod.rs"]
mod codegen_support;

use std::hint::black_box;
use std::time::{Duration, Instant};

use baclns_codegen::internal::codegen::{generate, Options, Target};
use baclns_codegen::internal::program::{lower, lower_law, Construction, Op, Output, Program};
use baclns_codegen::internal::{design, system};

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
    timings();
    println!();
    op_counts();
}

/// Operations of `program`'s outputs written as trees: every use of a subexpression is
/// counted again (what printing the expression without temporaries costs).
fn tree_ops(program: &Program) -> u128 {
    let nodes = program.nodes();
    let mut cost = vec![0u128; nodes.len()];
    for (i, op) in nodes.iter().enumerate() {
        let own = u128::from(!matches!(op, Op::Input(_) | Op::Const(_)));
        cost[i] = own + op.operands().map(|j| cost[j]).sum::<u128>();
    }
    program.outputs().iter().map(|&o| cost[o]).sum()
}

/// Bound on the expanded normal form computed for the table (the derivation itself stops
/// expanding much earlier).
const TABLE_EXPANSION_MAX_TERMS: usize = 200_000;

/// One row of the operation-count table: the control law of a system file's text.
fn op_row(label: &str, file: &str, text: &str) {
    let mut sys = system::System::from_str(text, std::path::Path::new(file)).unwrap();
    let law = design::derive(&mut sys).unwrap();
    let expanded = sys
        .pool
        .expand_bounded(law.control, TABLE_EXPANSION_MAX_TERMS)
        .ok();
    let input = baclns_codegen::internal::spec(&sys, &law);
    let emitted = lower_law(&input, Construction::Auto).unwrap().control;
    let slots: Vec<_> = emitted.inputs().to_vec();
    let (plain, cse) = match expanded {
        Some(e) => {
            let p = lower(input.pool, &slots, &[Output::from(e)]).unwrap();
            (tree_ops(&p).to_string(), p.op_count().total().to_string())
        }
        None => (
            format!("> {TABLE_EXPANSION_MAX_TERMS} terms"),
            "—".to_string(),
        ),
    };
    let count = emitted.op_count();
    println!(
        "| {label} | {plain} | {cse} | {} | {} | {} |",
        count.total(),
        count.total() - count.calls,
        count.calls
    );
}

/// The operation counts of the control law: expanded normal form printed without
/// sharing, the expanded form with common subexpressions shared, and what we emit (the
/// cheaper of the factored DAG and the expanded form, both with sharing).
fn op_counts() {
    println!("Control-law operation counts (`+ - * /` and calls; \"emitted\" is what the generated code computes)");
    println!();
    println!(
        "| system | expanded, no sharing | expanded + CSE | emitted | of which + - * / | calls |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = std::fs::read_dir(root.join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let stem = f.file_stem().unwrap().to_str().unwrap().to_string();
        op_row(&stem, f.to_str().unwrap(), &text);
    }
    for n in 2..=10 {
        op_row(
            &format!("sin chain n = {n}"),
            "chain.toml",
            &chains::sin_chain(n),
        );
    }
}

fn timings() {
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
        let progs = lower_law(&input, Construction::Auto).unwrap();
        let header = sys.header();
        let lower = median(
            || {
                black_box(lower_law(black_box(&input), Construction::Auto).unwrap());
            },
            51,
        );
        let gen_c = median(
            || {
                black_box(generate(&progs, &header, Target::C, &Options::default()).unwrap());
            },
            21,
        );
        let gen_all = median(
            || {
                for t in Target::ALL {
                    black_box(generate(&progs, &header, t, &Options::default()).unwrap());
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
