//! CSV and JSON export of a run. Both are byte-identical for identical runs: numbers are
//! printed in Rust's shortest round-trip form, and nothing comes from a hash map.

use std::io;

use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

use super::{Metrics, SignalMetrics, SimError, SimOptions, SimStats, Trajectory};

/// What a run is about: the names that label its exports and plots.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize)]
pub struct RunInfo {
    /// The system's `name`.
    pub system: String,
    /// The design method (`backstepping`, `baclns`), as printed in titles.
    pub method: String,
    /// The state names, in state order (`n` of them).
    pub states: Vec<String>,
    /// The input's name.
    pub input: String,
    /// The law in the system-file grammar (`tau = ...`), copied into the JSON as is.
    pub law: String,
}

fn check_names(traj: &Trajectory, got: usize) -> Result<(), SimError> {
    if got == traj.n {
        Ok(())
    } else {
        Err(SimError::StateNames {
            expected: traj.n,
            got,
        })
    }
}

/// The column names shared by CSV and JSON: `t`, the plant's states, `u`, `reference`,
/// the estimates of an adaptive run, `z1..zm` (`m` plant states), `V`. `states` names
/// the trajectory's states, the plant's then the estimates.
fn columns<S: AsRef<str>>(traj: &Trajectory, states: &[S]) -> Vec<String> {
    let m = traj.plant_n();
    let mut c = Vec::with_capacity(traj.n + m + 4);
    c.push("t".to_string());
    c.extend(states[..m].iter().map(|s| s.as_ref().to_string()));
    c.push("u".into());
    c.push("reference".into());
    c.extend(states[m..].iter().map(|s| s.as_ref().to_string()));
    c.extend((1..=m).map(|i| format!("z{i}")));
    c.push("V".into());
    c
}

/// Column `j` (in [`columns`] order) at sample `k`.
fn cell(traj: &Trajectory, j: usize, k: usize) -> f64 {
    let n = traj.n;
    let m = traj.plant_n();
    let p = n - m;
    match j {
        0 => traj.t[k],
        j if j <= m => traj.x[k * n + j - 1],
        j if j == m + 1 => traj.u[k],
        j if j == m + 2 => traj.reference[k],
        j if j <= m + 2 + p => traj.x[k * n + m + (j - m - 3)],
        j if j <= 2 * m + 2 + p => traj.z[k * n + j - m - p - 3],
        _ => traj.v[k],
    }
}

/// A number as CSV prints it: Rust's shortest round-trip form, in exponent notation
/// outside `[1e-5, 1e16)` (so `0.5`, `-3`, `1.25e-9`). `str::parse::<f64>` reads every
/// one back to the same bits.
pub(crate) fn fmt_f64(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || (1e-5..1e16).contains(&a) || !x.is_finite() {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The run as CSV: a header line `t,<states...>,u,reference,z1,...,zn,V`, then one line
/// per sample, `\n`-terminated. An adaptive run has its estimates after `reference`
/// (`t,x1,x2,u,reference,theta_hat,z1,z2,V`); its `V` includes the estimation errors.
///
/// # Errors
///
/// [`SimError::StateNames`] unless `state_names` has `n` entries.
pub fn to_csv<S: AsRef<str>>(traj: &Trajectory, state_names: &[S]) -> Result<String, SimError> {
    check_names(traj, state_names.len())?;
    let cols = columns(traj, state_names);
    let mut out = String::with_capacity(traj.len() * cols.len() * 12);
    let header: Vec<String> = cols.iter().map(|c| csv_field(c)).collect();
    out.push_str(&header.join(","));
    out.push('\n');
    for k in 0..traj.len() {
        for j in 0..cols.len() {
            if j > 0 {
                out.push(',');
            }
            out.push_str(&fmt_f64(cell(traj, j, k)));
        }
        out.push('\n');
    }
    Ok(out)
}

/// The metrics with states keyed by name, in state order.
struct NamedMetrics<'a> {
    names: &'a [String],
    m: &'a Metrics,
}

impl Serialize for NamedMetrics<'_> {
    fn serialize<Z: Serializer>(&self, s: Z) -> Result<Z::Ok, Z::Error> {
        struct States<'a>(&'a [String], &'a [SignalMetrics]);
        impl Serialize for States<'_> {
            fn serialize<Z: Serializer>(&self, s: Z) -> Result<Z::Ok, Z::Error> {
                let mut map = s.serialize_map(Some(self.0.len()))?;
                for (name, m) in self.0.iter().zip(self.1) {
                    map.serialize_entry(name, m)?;
                }
                map.end()
            }
        }
        struct Estimates<'a>(&'a [String], &'a [super::EstimateMetrics]);
        impl Serialize for Estimates<'_> {
            fn serialize<Z: Serializer>(&self, s: Z) -> Result<Z::Ok, Z::Error> {
                let mut map = s.serialize_map(Some(self.1.len()))?;
                let first = self.0.len() - self.1.len();
                for (name, m) in self.0[first..].iter().zip(self.1) {
                    map.serialize_entry(name, m)?;
                }
                map.end()
            }
        }
        let adaptive = !self.m.estimates.is_empty();
        let mut map = s.serialize_map(Some(4 + usize::from(adaptive)))?;
        map.serialize_entry("states", &States(self.names, &self.m.states))?;
        map.serialize_entry("z1", &self.m.z1)?;
        map.serialize_entry("control", &self.m.control)?;
        map.serialize_entry("lyapunov", &self.m.lyapunov)?;
        if adaptive {
            map.serialize_entry("estimates", &Estimates(self.names, &self.m.estimates))?;
        }
        map.end()
    }
}

/// The columns as arrays, in [`columns`] order.
struct Data<'a>(&'a Trajectory, usize);

impl Serialize for Data<'_> {
    fn serialize<Z: Serializer>(&self, s: Z) -> Result<Z::Ok, Z::Error> {
        use serde::ser::SerializeSeq;
        struct Column<'a>(&'a Trajectory, usize);
        impl Serialize for Column<'_> {
            fn serialize<Z: Serializer>(&self, s: Z) -> Result<Z::Ok, Z::Error> {
                let mut seq = s.serialize_seq(Some(self.0.len()))?;
                for k in 0..self.0.len() {
                    seq.serialize_element(&cell(self.0, self.1, k))?;
                }
                seq.end()
            }
        }
        let mut seq = s.serialize_seq(Some(self.1))?;
        for j in 0..self.1 {
            seq.serialize_element(&Column(self.0, j))?;
        }
        seq.end()
    }
}

#[derive(Serialize)]
struct JsonRun<'a> {
    system: &'a str,
    method: &'a str,
    states: &'a [String],
    input: &'a str,
    law: &'a str,
    options: &'a SimOptions,
    stats: &'a SimStats,
    metrics: NamedMetrics<'a>,
    columns: Vec<String>,
    data: Data<'a>,
}

/// The run as JSON: the [`RunInfo`] fields, the options and work counters, the metrics
/// (`metrics.states` keyed by state name), then `columns` (the CSV header) and `data`,
/// one array per column in that order, so `data[j][k]` is the CSV's row `k`, column `j`.
/// Objects are indented; each number array is on one line. The text ends with `\n`.
///
/// # Errors
///
/// [`SimError::StateNames`] unless `info.states` has `n` entries.
pub fn to_json(traj: &Trajectory, metrics: &Metrics, info: &RunInfo) -> Result<String, SimError> {
    check_names(traj, info.states.len())?;
    let cols = columns(traj, &info.states);
    let ncols = cols.len();
    let run = JsonRun {
        system: &info.system,
        method: &info.method,
        states: &info.states,
        input: &info.input,
        law: &info.law,
        options: &traj.options,
        stats: &traj.stats,
        metrics: NamedMetrics {
            names: &info.states,
            m: metrics,
        },
        columns: cols,
        data: Data(traj, ncols),
    };
    let mut buf = Vec::with_capacity(traj.len() * ncols * 12);
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, Layout::default());
    run.serialize(&mut ser)
        .expect("writing JSON into memory cannot fail");
    buf.push(b'\n');
    Ok(String::from_utf8(buf).expect("serde_json writes UTF-8"))
}

/// Pretty objects, compact arrays: a serde_json formatter that indents object members
/// by two spaces but keeps every array (and anything inside one) on one line.
#[derive(Default)]
struct Layout {
    indent: usize,
    in_array: usize,
    has_value: bool,
}

impl Layout {
    fn newline<W: ?Sized + io::Write>(&self, w: &mut W) -> io::Result<()> {
        w.write_all(b"\n")?;
        for _ in 0..self.indent {
            w.write_all(b"  ")?;
        }
        Ok(())
    }
}

impl serde_json::ser::Formatter for Layout {
    fn begin_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.in_array += 1;
        w.write_all(b"[")
    }

    fn end_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.in_array -= 1;
        w.write_all(b"]")
    }

    fn begin_array_value<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        if first {
            Ok(())
        } else {
            w.write_all(b",")
        }
    }

    fn begin_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if self.in_array == 0 {
            self.indent += 1;
            self.has_value = false;
        }
        w.write_all(b"{")
    }

    fn end_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if self.in_array == 0 {
            self.indent -= 1;
            if self.has_value {
                self.newline(w)?;
            }
        }
        w.write_all(b"}")
    }

    fn begin_object_key<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        if !first {
            w.write_all(b",")?;
        }
        if self.in_array == 0 {
            self.newline(w)?;
        }
        Ok(())
    }

    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if self.in_array == 0 {
            w.write_all(b": ")
        } else {
            w.write_all(b":")
        }
    }

    fn end_object_value<W: ?Sized + io::Write>(&mut self, _w: &mut W) -> io::Result<()> {
        if self.in_array == 0 {
            self.has_value = true;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_read_well() {
        for (x, s) in [
            (0.5, "0.5"),
            (-3.0, "-3"),
            (0.0, "0"),
            (1.25e-9, "1.25e-9"),
            (1e20, "1e20"),
            (0.1 + 0.2, "0.30000000000000004"),
        ] {
            assert_eq!(fmt_f64(x), s);
            assert_eq!(fmt_f64(x).parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
        let tiny = 4.9e-324;
        assert_eq!(fmt_f64(tiny).parse::<f64>().unwrap(), tiny);
    }

    #[test]
    fn csv_fields_are_quoted_only_when_needed() {
        assert_eq!(csv_field("theta"), "theta");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
    }

    #[test]
    fn layout_indents_objects_and_keeps_arrays_on_one_line() {
        let v = serde_json::json!({"a": 1, "b": {"c": [1, 2, {"d": 3}]}, "e": {}});
        let mut buf = Vec::new();
        let mut ser = serde_json::Serializer::with_formatter(&mut buf, Layout::default());
        v.serialize(&mut ser).unwrap();
        let s = String::from_utf8(buf).unwrap();
        assert_eq!(
            s,
            "{\n  \"a\": 1,\n  \"b\": {\n    \"c\": [1,2,{\"d\":3}]\n  },\n  \"e\": {}\n}"
        );
        let back: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(back, v);
    }
}
