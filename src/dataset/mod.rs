//! Certified system–law datasets: random systems of a family file, each derived, certified
//! and written as one row of Apache Parquet (`baclns-codegen dataset`).
//!
//! Row `i` is a pure function of `(family, seed, i)`: its system is drawn from its own
//! counter-based random stream ([`sample`]), written as a complete system file, then
//! parsed, derived and certified through the same pipeline as `baclns-codegen law`, so its
//! `law` is the `law` field of `law --format json` on its `system_toml`. Rows whose law is
//! refused, not proven exactly, too large to print or whose run fails are counted, never
//! written. Shard `I` of `K` holds the contiguous block of ids
//! `floor(I·N/K) .. floor((I+1)·N/K)`; its file `part-IIIII-of-KKKKK.parquet` depends on
//! nothing else, so shards can run anywhere, in any order, and `manifest.json` (written when
//! all `K` parts are in the folder) lists each part's SHA-256. Rows are derived in parallel
//! (rayon) and written in id order, so the bytes do not depend on the number of threads.
//! `docs/dataset.md` describes the family file and the columns.

mod family;
mod manifest;
mod row;
mod sample;
mod table;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use rayon::prelude::*;
use sha2::{Digest, Sha256};

pub use family::Family;
pub use row::{Rejected, Rejection, Row, RowCertificate, RowTrajectory};

use crate::error::{Error, Result};

/// Rows derived together and written as one Parquet row group.
pub const ROWS_PER_GROUP: u64 = 1024;

/// The largest number of shards.
pub const MAX_SHARDS: u32 = 99_999;

/// `--shard I/K`: shard `I` (0-based) of `K`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// `I`, `0 <= I < K`.
    pub index: u32,
    /// `K`.
    pub count: u32,
}

impl FromStr for Shard {
    type Err = String;

    /// `I/K` with two non-negative integers (checked against each other by
    /// [`Dataset::write`]).
    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let (i, k) = s
            .split_once('/')
            .ok_or_else(|| format!("expected I/K (shard I of K, from 0), found '{s}'"))?;
        let parse = |v: &str| {
            v.trim()
                .parse::<u32>()
                .map_err(|_| format!("expected I/K with whole numbers, found '{s}'"))
        };
        Ok(Shard {
            index: parse(i)?,
            count: parse(k)?,
        })
    }
}

/// The rows of one part, as written.
#[derive(Debug, Clone, PartialEq)]
pub struct PartReport {
    /// The Parquet file.
    pub file: PathBuf,
    /// The ids of the shard.
    pub ids: Range<u64>,
    /// The rows written.
    pub rows: u64,
    /// The rows rejected, per kind (in the order of [`Rejection::ALL`]).
    pub rejected: [u64; 4],
    /// The first rejection of each kind, for the report.
    pub examples: Vec<Rejected>,
}

/// What [`Dataset::write`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetReport {
    /// The parts written by this run.
    pub parts: Vec<PartReport>,
    /// `DIR/manifest.json`, when every part was in the folder after the run.
    pub manifest: Option<PathBuf>,
    /// The shards whose parts are not in the folder yet.
    pub missing: Vec<u32>,
}

impl DatasetReport {
    /// The lines `dataset` prints: one per part, then the manifest or what it waits for.
    pub fn summary(&self) -> String {
        let mut out = String::new();
        for p in &self.parts {
            let rejected: u64 = p.rejected.iter().sum();
            let mut kinds: Vec<String> = Vec::new();
            for (k, &c) in Rejection::ALL.iter().zip(&p.rejected) {
                if c > 0 {
                    kinds.push(format!("{c} {}", k.name()));
                }
            }
            let kinds = if kinds.is_empty() {
                String::new()
            } else {
                format!(" ({})", kinds.join(", "))
            };
            out.push_str(&format!(
                "wrote {}: ids {}..{}, {} rows, {rejected} rejected{kinds}\n",
                p.file.display(),
                p.ids.start,
                p.ids.end,
                p.rows
            ));
        }
        match &self.manifest {
            Some(m) => out.push_str(&format!("wrote {}\n", m.display())),
            None => {
                let missing: Vec<String> = self.missing.iter().map(|i| i.to_string()).collect();
                out.push_str(&format!(
                    "manifest.json not written yet: the parts of shards {} are not in the folder\n",
                    missing.join(", ")
                ));
            }
        }
        out
    }
}

/// A dataset: a family, a row count, a seed and a number of shards.
///
/// ```no_run
/// use baclns_codegen::{Dataset, Family};
///
/// let family = Family::from_file("examples/dataset/family.toml")?;
/// let mut dataset = Dataset::new(family, 1000, 7)?;
/// dataset.shards(4)?;
/// let report = dataset.write("out", None, None)?; // all four parts and manifest.json
/// print!("{}", report.summary());
/// # Ok::<(), baclns_codegen::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Dataset {
    family: Family,
    count: u64,
    seed: u64,
    shards: u32,
    timings: bool,
}

impl Dataset {
    /// `count` rows of `family` drawn with `seed`, in one shard, without timings.
    ///
    /// # Errors
    /// [`Error::Config`] when `count` is 0.
    pub fn new(family: Family, count: u64, seed: u64) -> Result<Dataset> {
        if count == 0 {
            return Err(Error::Config {
                message: "--count 0: a dataset needs at least one row".into(),
                hint: None,
            });
        }
        Ok(Dataset {
            family,
            count,
            seed,
            shards: 1,
            timings: false,
        })
    }

    /// Splits the ids into `k` contiguous shards, one Parquet file each.
    ///
    /// # Errors
    /// [`Error::Config`] when `k` is 0 or above 99 999 (the part files number their shards
    /// in five digits).
    pub fn shards(&mut self, k: u32) -> Result<&mut Self> {
        if k == 0 || k > MAX_SHARDS {
            return Err(Error::Config {
                message: format!(
                    "{k} shards: the number of shards K must be within 1..={MAX_SHARDS}"
                ),
                hint: None,
            });
        }
        self.shards = k;
        Ok(self)
    }

    /// Writes each row's `derive_ms` (otherwise null, so that two runs are byte-identical).
    pub fn timings(&mut self, timings: bool) -> &mut Self {
        self.timings = timings;
        self
    }

    /// The family.
    pub fn family(&self) -> &Family {
        &self.family
    }

    /// The ids of shard `index`: `floor(index·N/K) .. floor((index+1)·N/K)`.
    pub fn ids(&self, index: u32) -> Range<u64> {
        let at = |i: u32| (u128::from(self.count) * u128::from(i) / u128::from(self.shards)) as u64;
        at(index)..at(index + 1)
    }

    /// The system file of row `id`, before it is derived.
    pub fn system_toml(&self, id: u64) -> String {
        sample::draw(&self.family, self.seed, id).system_toml
    }

    /// Row `id`, derived and certified.
    ///
    /// # Errors
    /// [`Rejected`] when the drawn system gives no certified row.
    pub fn row(&self, id: u64) -> std::result::Result<Row, Rejected> {
        row::build(&self.family, self.seed, id, self.timings)
    }

    /// The file name of shard `index`: `part-IIIII-of-KKKKK.parquet`.
    pub fn part_name(&self, index: u32) -> String {
        format!("part-{index:05}-of-{:05}.parquet", self.shards)
    }

    /// Writes the parts of every shard (`only = None`) or of shard `only` into `dir`
    /// (created when missing), then `dir/manifest.json` if all parts are there.
    /// `progress`, when given, is called with the number of rows done so far in this run.
    ///
    /// # Errors
    /// [`Error::Config`] when `only` is not below the number of shards; [`Error::Write`]
    /// when a file cannot be written; [`Error::Invalid`] when the folder holds a part of
    /// another dataset.
    pub fn write(
        &self,
        dir: impl AsRef<Path>,
        only: Option<u32>,
        progress: Option<&(dyn Fn(u64) + Sync)>,
    ) -> Result<DatasetReport> {
        let dir = dir.as_ref();
        if let Some(i) = only {
            if i >= self.shards {
                return Err(Error::Config {
                    message: format!(
                        "--shard {i}/{}: the shard index I must be below K (shards are numbered 0..K-1)",
                        self.shards
                    ),
                    hint: None,
                });
            }
        }
        std::fs::create_dir_all(dir).map_err(|source| Error::Write {
            file: dir.to_path_buf(),
            source,
        })?;
        let shards: Vec<u32> = match only {
            Some(i) => vec![i],
            None => (0..self.shards).collect(),
        };
        let mut parts = Vec::with_capacity(shards.len());
        let mut done = 0u64;
        for i in shards {
            parts.push(self.write_part(dir, i, &mut done, progress)?);
        }
        let (manifest, missing) = match self.write_manifest(dir)? {
            Ok(path) => (Some(path), Vec::new()),
            Err(missing) => (None, missing),
        };
        Ok(DatasetReport {
            parts,
            manifest,
            missing,
        })
    }

    /// Writes `dir/manifest.json` from the parts in `dir`; `Ok(Err(missing))` lists the
    /// shards whose parts are not there yet.
    ///
    /// # Errors
    /// [`Error::Invalid`] when a part in `dir` belongs to another dataset or cannot be read;
    /// [`Error::Write`] when the manifest cannot be written.
    pub fn write_manifest(
        &self,
        dir: impl AsRef<Path>,
    ) -> Result<std::result::Result<PathBuf, Vec<u32>>> {
        manifest::assemble(self, dir.as_ref())
    }

    /// The part metadata stored in the Parquet footer of shard `index`.
    fn part_meta(&self, index: u32, rows: u64, rejected: &[u64; 4]) -> serde_json::Value {
        let ids = self.ids(index);
        serde_json::json!({
            "tool": concat!("baclns-codegen ", env!("CARGO_PKG_VERSION")),
            "family": manifest::family_json(&self.family),
            "seed": self.seed,
            "count": self.count,
            "shards": self.shards,
            "shard": index,
            "ids": [ids.start, ids.end],
            "timings": self.timings,
            "rows": rows,
            "rejected": manifest::rejected_json(rejected),
        })
    }

    fn write_part(
        &self,
        dir: &Path,
        index: u32,
        done: &mut u64,
        progress: Option<&(dyn Fn(u64) + Sync)>,
    ) -> Result<PartReport> {
        let file = dir.join(self.part_name(index));
        let temp = dir.join(format!(
            ".{}.tmp-{}",
            self.part_name(index),
            std::process::id()
        ));
        let write_error = |source: std::io::Error| Error::Write {
            file: file.clone(),
            source,
        };
        let parquet_error =
            |e: parquet::errors::ParquetError| write_error(std::io::Error::other(e.to_string()));
        let schema = table::schema(self.family.simulation.is_some());
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_max_row_group_size(ROWS_PER_GROUP as usize)
            .build();
        let out = BufWriter::new(File::create(&temp).map_err(write_error)?);
        let mut writer =
            ArrowWriter::try_new(out, schema.clone(), Some(props)).map_err(parquet_error)?;
        let ids = self.ids(index);
        let mut rows = 0u64;
        let mut rejected = [0u64; 4];
        let mut examples: Vec<Rejected> = Vec::new();
        let mut start = ids.start;
        while start < ids.end {
            let end = (start + ROWS_PER_GROUP).min(ids.end);
            let results: Vec<std::result::Result<Row, Rejected>> = (start..end)
                .into_par_iter()
                .map(|id| self.row(id))
                .collect();
            let mut kept = Vec::with_capacity(results.len());
            for r in results {
                match r {
                    Ok(row) => kept.push(row),
                    Err(rej) => {
                        let k = Rejection::ALL
                            .iter()
                            .position(|&k| k == rej.kind)
                            .unwrap_or(0);
                        rejected[k] += 1;
                        if !examples.iter().any(|e| e.kind == rej.kind) {
                            examples.push(rej);
                        }
                    }
                }
            }
            if !kept.is_empty() {
                rows += kept.len() as u64;
                writer
                    .write(&table::batch(&schema, &kept))
                    .map_err(parquet_error)?;
                writer.flush().map_err(parquet_error)?;
            }
            *done += end - start;
            if let Some(report) = progress {
                report(*done);
            }
            start = end;
        }
        writer.append_key_value_metadata(KeyValue::new(
            manifest::PART_KEY.to_string(),
            self.part_meta(index, rows, &rejected).to_string(),
        ));
        let mut out = writer.into_inner().map_err(parquet_error)?;
        out.flush().map_err(write_error)?;
        drop(out);
        std::fs::rename(&temp, &file).map_err(write_error)?;
        Ok(PartReport {
            file,
            ids,
            rows,
            rejected,
            examples,
        })
    }
}

/// The SHA-256 of the file at `path`, in lowercase hex.
fn file_sha256(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut hasher = Sha256::new();
    let mut f = File::open(path)?;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let read = f.read(&mut buf)?;
        if read == 0 {
            break;
        }
        hasher.update(&buf[..read]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}
