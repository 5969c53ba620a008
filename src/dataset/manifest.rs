//! `DIR/manifest.json`: the dataset's identity (family hash, seed, count, shards), its
//! counts, and each part's id range, counts and SHA-256.
//!
//! Each part carries its own entry in its Parquet footer (key [`PART_KEY`]), so the manifest
//! is assembled from the parts in the folder, whichever process or machine wrote them.

use std::fs::File;
use std::path::{Path, PathBuf};

use parquet::file::reader::{FileReader, SerializedFileReader};
use serde_json::{json, Map, Value};

use super::family::Family;
use super::row::Rejection;
use super::{file_sha256, table, Dataset};
use crate::error::{Error, Location, Result};

/// The key of the part entry in the Parquet footer's key-value metadata.
pub const PART_KEY: &str = "baclns_codegen.dataset_part";

/// The family as the manifest and the parts name it: the file's name and its SHA-256.
pub fn family_json(family: &Family) -> Value {
    let file = family.file.file_name().map_or_else(
        || family.file.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    json!({"name": family.name, "file": file, "sha256": family.sha256})
}

/// Rejection counts keyed by kind, in the order of [`Rejection::ALL`].
pub fn rejected_json(counts: &[u64; 4]) -> Value {
    let mut m = Map::new();
    for (k, c) in Rejection::ALL.iter().zip(counts) {
        m.insert(k.name().into(), json!(c));
    }
    Value::Object(m)
}

/// The part entry stored in the footer of the Parquet file at `path`.
fn read_part(path: &Path) -> Result<Value> {
    let invalid = |message: String| Error::invalid(Location::file(path), message);
    let file = File::open(path).map_err(|source| Error::Read {
        file: path.to_path_buf(),
        source,
    })?;
    let reader = SerializedFileReader::new(file)
        .map_err(|e| invalid(format!("not a readable Parquet file: {e}")))?;
    let entry = reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|kv| kv.key == PART_KEY))
        .and_then(|kv| kv.value.clone())
        .ok_or_else(|| {
            invalid(format!(
                "the file has no {PART_KEY} entry: it was not written by baclns-codegen dataset"
            ))
        })?;
    serde_json::from_str(&entry)
        .map_err(|e| invalid(format!("its {PART_KEY} entry is not JSON: {e}")))
}

/// Writes `dir/manifest.json` when every part of `dataset` is in `dir`; otherwise returns
/// the shards that are missing.
pub fn assemble(dataset: &Dataset, dir: &Path) -> Result<std::result::Result<PathBuf, Vec<u32>>> {
    let mut missing = Vec::new();
    let mut entries = Vec::new();
    for i in 0..dataset.shards {
        let path = dir.join(dataset.part_name(i));
        if !path.is_file() {
            missing.push(i);
            continue;
        }
        let entry = read_part(&path)?;
        let expected = dataset.part_meta(i, 0, &[0; 4]);
        for key in [
            "tool", "family", "seed", "count", "shards", "shard", "ids", "timings",
        ] {
            if entry.get(key) != expected.get(key) {
                return Err(Error::invalid_hint(
                    Location::file(&path),
                    format!(
                        "the part belongs to another dataset: its {key} is {}, this one's is {}",
                        entry.get(key).unwrap_or(&Value::Null),
                        expected.get(key).unwrap_or(&Value::Null)
                    ),
                    "remove the folder's old parts, or write into another folder",
                ));
            }
        }
        let sha256 = file_sha256(&path).map_err(|source| Error::Read {
            file: path.clone(),
            source,
        })?;
        entries.push((i, entry, sha256));
    }
    if !missing.is_empty() {
        return Ok(Err(missing));
    }
    let mut rows = 0u64;
    let mut rejected = [0u64; 4];
    let mut parts = Vec::with_capacity(entries.len());
    for (i, entry, sha256) in &entries {
        rows += entry["rows"].as_u64().unwrap_or(0);
        for (k, kind) in Rejection::ALL.iter().enumerate() {
            rejected[k] += entry["rejected"][kind.name()].as_u64().unwrap_or(0);
        }
        parts.push(json!({
            "file": dataset.part_name(*i),
            "ids": entry["ids"],
            "rows": entry["rows"],
            "rejected": entry["rejected"],
            "sha256": sha256,
        }));
    }
    let columns: Vec<&str> = if dataset.family.simulation.is_some() {
        table::COLUMNS.to_vec()
    } else {
        table::COLUMNS[..table::COLUMNS.len() - 4].to_vec()
    };
    let mut manifest = Map::new();
    manifest.insert(
        "tool".into(),
        json!(concat!("baclns-codegen ", env!("CARGO_PKG_VERSION"))),
    );
    manifest.insert("family".into(), family_json(&dataset.family));
    if let Some(d) = &dataset.family.description {
        manifest.insert("description".into(), json!(d));
    }
    manifest.insert("seed".into(), json!(dataset.seed));
    manifest.insert("count".into(), json!(dataset.count));
    manifest.insert("shards".into(), json!(dataset.shards));
    manifest.insert(
        "sharding".into(),
        json!("contiguous: shard I of K holds the ids floor(I*count/K) .. floor((I+1)*count/K)"),
    );
    manifest.insert("timings".into(), json!(dataset.timings));
    manifest.insert("columns".into(), json!(columns));
    manifest.insert("rows".into(), json!(rows));
    manifest.insert("rejected".into(), rejected_json(&rejected));
    manifest.insert("parts".into(), Value::Array(parts));
    let mut text = serde_json::to_string_pretty(&Value::Object(manifest))
        .expect("a JSON value always serialises");
    text.push('\n');
    let path = dir.join("manifest.json");
    let temp = dir.join(format!(".manifest.json.tmp-{}", std::process::id()));
    let write_error = |source| Error::Write {
        file: path.clone(),
        source,
    };
    std::fs::write(&temp, text).map_err(write_error)?;
    std::fs::rename(&temp, &path).map_err(write_error)?;
    Ok(Ok(path))
}
