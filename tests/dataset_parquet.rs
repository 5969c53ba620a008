//! `baclns-codegen dataset` through the real binary: byte-identical reruns (with one thread
//! or several), four shards equal to one shard row for row, the manifest, `--manifest-only`,
//! and every row's law equal to what `law --format json` derives from its system text.
#![cfg(feature = "dataset")]

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arrow_array::{Array, RecordBatch, StringArray, UInt64Array};
use baclns_codegen::{Dataset, Family, Rejection};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use sha2::{Digest, Sha256};

const FAMILY: &str = "tests/dataset/family.toml";
const COUNT: u64 = 96;
const SEED: u64 = 5;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("baclns-dataset-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_baclns-codegen"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn dataset(out: &Path, extra: &[&str], threads: Option<&str>) -> Output {
    let mut c = bin();
    c.args(["dataset", "--family", FAMILY, "--count"])
        .arg(COUNT.to_string())
        .arg("--seed")
        .arg(SEED.to_string())
        .args(extra)
        .arg("-o")
        .arg(out);
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    let output = c.output().expect("the binary runs");
    assert!(
        output.status.success(),
        "dataset failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// The files of `dir`, sorted, with their bytes.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

fn batches(path: &Path) -> Vec<RecordBatch> {
    ParquetRecordBatchReaderBuilder::try_new(File::open(path).unwrap())
        .unwrap()
        .build()
        .unwrap()
        .map(|b| b.unwrap())
        .collect()
}

/// `(id, hash of every column's value)` for each row of the parts of `dir`, in file order.
fn row_hashes(dir: &Path) -> Vec<(u64, String)> {
    let mut parts: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    parts.sort();
    let mut out = Vec::new();
    for part in parts {
        for batch in batches(&part) {
            let ids = batch
                .column(0)
                .as_any()
                .downcast_ref::<UInt64Array>()
                .unwrap()
                .clone();
            for i in 0..batch.num_rows() {
                let mut h = Sha256::new();
                for c in batch.columns() {
                    h.update(format!("{:?}", c.slice(i, 1)).as_bytes());
                }
                let hex: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
                out.push((ids.value(i), hex));
            }
        }
    }
    out
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn two_runs_are_byte_identical_whatever_the_threads() {
    let a = temp_dir("identical-a");
    let b = temp_dir("identical-b");
    dataset(&a, &[], None);
    dataset(&b, &[], Some("1"));
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(
        fa.iter().map(|f| &f.0).collect::<Vec<_>>(),
        ["manifest.json", "part-00000-of-00001.parquet"]
    );
    assert!(fa == fb, "two runs differ");
    let m = manifest(&a);
    assert_eq!(m["seed"], SEED);
    assert_eq!(m["count"], COUNT);
    assert_eq!(m["shards"], 1);
    assert_eq!(m["timings"], false);
    let rejected: u64 = m["rejected"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(m["rows"].as_u64().unwrap() + rejected, COUNT);
    assert!(m["rows"].as_u64().unwrap() >= COUNT * 9 / 10, "{m}");
    let part = &m["parts"][0];
    assert_eq!(part["ids"], serde_json::json!([0, COUNT]));
    let sha: String = Sha256::digest(&fa[1].1)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(part["sha256"], sha);
}

#[test]
fn four_shards_equal_one_shard_row_for_row() {
    let one = temp_dir("shards-1");
    let four = temp_dir("shards-4");
    let separate = temp_dir("shards-separate");
    dataset(&one, &[], None);
    dataset(&four, &["--shards", "4"], None);
    let a = row_hashes(&one);
    let b = row_hashes(&four);
    assert!(!a.is_empty());
    assert_eq!(a, b, "4 shards concatenated differ from 1 shard");
    let m = manifest(&four);
    let ranges: Vec<serde_json::Value> = m["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["ids"].clone())
        .collect();
    assert_eq!(
        ranges,
        [[0, 24], [24, 48], [48, 72], [72, 96]].map(|r| serde_json::json!(r))
    );
    assert_eq!(m["rows"], manifest(&one)["rows"]);

    // The same shards written one process each, in another order: the last one writes the
    // manifest, equal to the one-process manifest.
    for i in [2, 0, 3] {
        let out = dataset(&separate, &["--shard", &format!("{i}/4")], None);
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.contains("manifest.json not written yet"), "{text}");
        assert!(!separate.join("manifest.json").exists());
    }
    let out = dataset(&separate, &["--shard", "1/4"], None);
    assert!(String::from_utf8(out.stdout)
        .unwrap()
        .contains("manifest.json"));
    assert!(
        files(&separate) == files(&four),
        "per-shard runs differ from --shards 4"
    );

    // --manifest-only rebuilds the manifest from the parts.
    std::fs::remove_file(separate.join("manifest.json")).unwrap();
    dataset(&separate, &["--shards", "4", "--manifest-only"], None);
    assert!(files(&separate) == files(&four));
}

#[test]
fn a_part_of_another_dataset_is_an_error() {
    let dir = temp_dir("other");
    dataset(&dir, &["--shards", "2"], None);
    let out = bin()
        .args(["dataset", "--family", FAMILY, "--count"])
        .arg(COUNT.to_string())
        .args(["--seed", "6", "--shards", "2", "--manifest-only", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("part-00000-of-00002.parquet: the part belongs to another dataset: its seed is 5, this one's is 6"),
        "{err}"
    );
}

#[test]
fn every_row_is_what_law_derives_from_its_system_text() {
    let dir = temp_dir("law");
    dataset(&dir, &["--timings"], None);
    let sysdir = temp_dir("law-systems");
    for batch in batches(&dir.join("part-00000-of-00001.parquet")) {
        let col = |name: &str| {
            batch
                .column_by_name(name)
                .unwrap()
                .as_any()
                .downcast_ref::<StringArray>()
                .unwrap()
                .clone()
        };
        let (toml, law, vdot) = (col("system_toml"), col("law"), col("lyapunov_derivative"));
        let ids = batch
            .column(0)
            .as_any()
            .downcast_ref::<UInt64Array>()
            .unwrap()
            .clone();
        let ms = batch.column_by_name("derive_ms").unwrap();
        assert_eq!(ms.null_count(), 0, "--timings writes derive_ms");
        // Every 8th row through the library's `law` (the CLI's own path), to keep it quick.
        for i in (0..batch.num_rows()).step_by(8) {
            let path = sysdir.join(format!("row_{}.toml", ids.value(i)));
            std::fs::write(&path, toml.value(i)).unwrap();
            let report = baclns_codegen::law(&path, None, baclns_codegen::LawFormat::Json).unwrap();
            let json: serde_json::Value = serde_json::from_str(&report.text).unwrap();
            assert_eq!(json["law"], law.value(i), "row {}", ids.value(i));
            assert_eq!(json["lyapunov_derivative"], vdot.value(i));
            assert_eq!(json["certificate"]["exact"], true);
        }
    }
}

#[test]
fn rejected_rows_are_counted_and_left_out() {
    // The BaCLNS recursion ignores the drift of x1, so from x(0) near (1, 2) these cubic
    // chains mostly diverge: their runs fail and the rows are rejected.
    let dir = temp_dir("rejected");
    let family = dir.join("wild.toml");
    std::fs::write(
        &family,
        "name = \"wild\"\n[states]\nn = [2, 2]\n[drift]\nlibrary = [\"poly\"]\nmin_terms = 1\nmax_terms = 2\ncoefficients = [0.5, 2.0]\n[input]\nforms = [\"constant\"]\n[controller]\nmethods = [\"baclns\"]\ngains = [1.0, 1.0]\n[simulation]\ninitial_state = [1.0, 2.0]\nt_final = 5.0\ndt = 0.01\nsamples = 11\n",
    )
    .unwrap();
    let out = bin()
        .args(["dataset", "--family"])
        .arg(&family)
        .args(["--count", "40", "--seed", "1", "-o"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8(out.stderr).unwrap();
    let m = manifest(&dir.join("out"));
    let rows = m["rows"].as_u64().unwrap();
    let rejected = m["rejected"]["simulation"].as_u64().unwrap();
    assert!(rejected > 0 && rows > 0, "{m}");
    assert_eq!(rows + rejected, 40);
    assert!(
        stdout.contains(&format!(
            "ids 0..40, {rows} rows, {rejected} rejected ({rejected} simulation)"
        )),
        "{stdout}"
    );
    assert!(
        stderr.starts_with("note: row ")
            && stderr.contains("rejected (simulation): the simulation diverged at t = "),
        "{stderr}"
    );
    let ids: Vec<u64> = row_hashes(&dir.join("out"))
        .into_iter()
        .map(|r| r.0)
        .collect();
    assert_eq!(ids.len() as u64, rows);
    // The rows kept are exactly those whose own run converges: each is the same alone.
    for &id in &ids {
        let one = Dataset::new(Family::from_file(&family).unwrap(), 40, 1).unwrap();
        assert!(one.row(id).is_ok(), "row {id}");
    }
    let first_rejected = (0..40).find(|i| !ids.contains(i)).unwrap();
    let one = Dataset::new(Family::from_file(&family).unwrap(), 40, 1).unwrap();
    assert_eq!(
        one.row(first_rejected).unwrap_err().kind,
        Rejection::Simulation
    );
}
