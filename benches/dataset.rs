//! Dataset throughput: `cargo bench --bench dataset`.
//!
//! Certified rows per second per core: the family of `examples/dataset/family.toml` with `n`
//! fixed at 2, 4 and 8, without and with its `[simulation]` table, written by
//! `Dataset::write` (derive, certify, lower, simulate, Parquet) on a rayon pool of one
//! thread. `BENCH_SECONDS` (default 10) bounds the time per case: the row count of a case
//! is chosen from a first short run. `BENCH_CASES` (say `2:no,4:no`) runs only the listed
//! cases (`n:no` without trajectories, `n:yes` with them), e.g. to profile one of them.

use std::path::Path;
use std::time::Instant;

use baclns_codegen::{Dataset, Family};

/// The example family with `n` fixed, with or without its `[simulation]` table.
fn family(n: u32, trajectories: bool) -> Family {
    let src = std::fs::read_to_string("examples/dataset/family.toml").expect("the example family");
    let mut text = String::new();
    for line in src.lines() {
        if !trajectories && line.starts_with("[simulation]") {
            break;
        }
        if line.starts_with("n = ") {
            text.push_str(&format!("n = [{n}, {n}]\n"));
        } else {
            text.push_str(line);
            text.push('\n');
        }
    }
    Family::from_str(&text, Path::new("family.toml")).expect("the bench family is valid")
}

/// Writes `count` rows on one thread; returns (certified rows, rejected rows, seconds).
fn run(family: &Family, count: u64, dir: &Path) -> (u64, u64, f64) {
    let dataset = Dataset::new(family.clone(), count, 1).expect("count > 0");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a pool");
    let start = Instant::now();
    let report = pool
        .install(|| dataset.write(dir, None, None))
        .expect("the dataset is written");
    let seconds = start.elapsed().as_secs_f64();
    let part = &report.parts[0];
    (part.rows, part.rejected.iter().sum(), seconds)
}

fn cpu() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .map(|l| l.trim_start_matches([' ', '\t', ':']).to_string())
        .unwrap_or_else(|| "unknown CPU".into());
    format!(
        "{model}, {} cores",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    )
}

fn main() {
    let budget: f64 = std::env::var("BENCH_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10.0);
    let dir = std::env::temp_dir().join(format!("baclns-bench-dataset-{}", std::process::id()));
    let cases = std::env::var("BENCH_CASES").ok();
    let wanted = |n: u32, trajectories: bool| {
        cases.as_deref().is_none_or(|c| {
            let case = format!("{n}:{}", if trajectories { "yes" } else { "no" });
            c.split(',').any(|w| w.trim() == case)
        })
    };
    println!("CPU: {}", cpu());
    println!(
        "| n | trajectories | rows | rejected | seconds | certified rows/s/core | ms per row |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|");
    for n in [2u32, 4, 8] {
        for trajectories in [false, true] {
            if !wanted(n, trajectories) {
                continue;
            }
            let family = family(n, trajectories);
            let _ = std::fs::remove_dir_all(&dir);
            let (rows, rejected, seconds) = run(&family, 20, &dir);
            let per_row = seconds / (rows + rejected).max(1) as f64;
            let count = ((budget / per_row) as u64).clamp(20, 20_000);
            let _ = std::fs::remove_dir_all(&dir);
            let (rows, rejected, seconds) = run(&family, count, &dir);
            println!(
                "| {n} | {} | {rows} | {rejected} | {seconds:.2} | {:.0} | {:.3} |",
                if trajectories {
                    "yes (51 samples, 500 RK4 steps)"
                } else {
                    "no"
                },
                rows as f64 / seconds,
                seconds * 1e3 / count as f64
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
