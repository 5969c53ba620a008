//! TOML text → the raw structs, with the errors of both steps: syntax errors at a line and
//! column, data errors (unknown keys, wrong types, missing keys) at their dotted key.

use std::path::Path;

use serde_path_to_error::Segment;

use crate::error::{Error, Location, Result};

/// Deserializes any TOML file of the tool (a system file, a dataset family file) with the
/// same errors: syntax errors at a line and column, data errors at their dotted key.
pub(crate) fn deserialize_toml<T: serde::de::DeserializeOwned>(
    src: &str,
    file: &Path,
) -> Result<T> {
    let de = toml::Deserializer::parse(src).map_err(|e| syntax_error(src, file, &e))?;
    serde_path_to_error::deserialize(de).map_err(|e| data_error(src, file, e))
}

/// The 1-based line and column of the value at the dotted `key` (`drift.library[2]`,
/// `states.n`) in the TOML text `src`, when the text parses and holds the key; for a key
/// that is not there but whose table is, the position of the table's closest parent.
#[cfg(feature = "dataset")]
pub(crate) fn key_position(src: &str, key: &str) -> Option<(usize, usize)> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(src).ok()?;
    let mut span = doc.span();
    let mut table = Some(doc.get_ref());
    for part in key.split('.') {
        let (name, indices) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        let name = name.trim_matches('"');
        let Some(mut value) = table.and_then(|t| {
            t.iter()
                .find(|(k, _)| k.get_ref().as_ref() == name)
                .map(|(_, v)| v)
        }) else {
            break;
        };
        span = value.span();
        for index in indices.split(['[', ']']).filter(|s| !s.is_empty()) {
            let i: usize = index.parse().ok()?;
            let DeValue::Array(items) = value.get_ref() else {
                break;
            };
            let Some(item) = items.get(i) else { break };
            value = item;
            span = value.span();
        }
        table = match value.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    Some(line_column(src, span.start))
}

/// The 1-based line and character column of byte `offset` in `src`.
pub(in crate::system) fn line_column(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = src.get(..offset).unwrap_or(src);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// `message` on one line.
fn single_line(message: &str) -> String {
    message
        .split('\n')
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// A TOML syntax error: `line L, column C: <toml's message>`.
fn syntax_error(src: &str, file: &Path, e: &toml::de::Error) -> Error {
    let message = single_line(e.message());
    let Some(span) = e.span() else {
        return Error::invalid(Location::file(file), message);
    };
    let (line, column) = line_column(src, span.start);
    if message == "duplicate key" {
        // The span is the repeated key: name it, with the table it is repeated in.
        if let (Some(key), Some(before)) = (src.get(span.clone()), src.get(..span.start)) {
            let key = key.trim().trim_matches(['"', '\'']);
            let message = format!("line {line}, column {column}: duplicate key '{key}'");
            if before.trim_end_matches([' ', '\t']).ends_with('[') {
                return Error::invalid_hint(
                    Location::key(file, key),
                    message,
                    format!("a table may appear only once; merge the two [{key}] sections"),
                );
            }
            // The innermost table header before the key (none: the top level).
            let table = before
                .lines()
                .rev()
                .map(str::trim)
                .find(|l| l.starts_with('['))
                .and_then(|l| l.trim_start_matches('[').split(']').next())
                .map_or(String::new(), |t| t.trim().to_string());
            let hint = if table == "dynamics" {
                "a key may appear only once in a table; [dynamics] has one equation per state"
            } else {
                "a key may appear only once in a table"
            };
            let dotted = if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            };
            return Error::invalid_hint(Location::key(file, dotted), message, hint);
        }
    }
    Error::invalid(
        Location::file(file),
        format!("line {line}, column {column}: {message}"),
    )
}

/// A TOML key as written in a dotted path: bare when it can be, quoted otherwise.
fn key_segment(key: &str) -> String {
    if !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        key.to_string()
    } else {
        format!("{key:?}")
    }
}

/// Joins a table path and a key into a dotted key.
pub(super) fn join_key(table: &str, key: &str) -> String {
    if table.is_empty() {
        key_segment(key)
    } else {
        format!("{table}.{}", key_segment(key))
    }
}

/// How a table is named in messages: `[controller]`, or "the top level".
fn table_name(table: &str) -> String {
    if table.is_empty() {
        "the top level".to_string()
    } else {
        format!("[{table}]")
    }
}

/// The names between backticks in a serde message, in order.
fn backticked(message: &str) -> Vec<&str> {
    message.split('`').skip(1).step_by(2).collect()
}

/// Levenshtein distance, for "did you mean" hints.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = if ca == *cb {
                prev
            } else {
                1 + prev.min(cur).min(row[j])
            };
            prev = cur;
        }
    }
    row[b.len()]
}

/// The dotted key of a serde path (`controller.gains[1]`).
fn dotted(path: &[Segment]) -> String {
    let mut key = String::new();
    for segment in path {
        match segment {
            Segment::Map { key: k } => key = join_key(&key, k),
            Segment::Seq { index } => key = format!("{key}[{index}]"),
            Segment::Enum { variant } => key = join_key(&key, variant),
            Segment::Unknown => key = join_key(&key, "?"),
        }
    }
    key
}

/// A data error found while deserializing: the key comes from the serde path.
fn data_error(src: &str, file: &Path, e: serde_path_to_error::Error<toml::de::Error>) -> Error {
    let path: Vec<Segment> = e.path().iter().cloned().collect();
    let table = dotted(&path);
    let inner = e.into_inner();
    let message = single_line(inner.message());

    if let Some(rest) = message.strip_prefix("unknown field ") {
        let names = backticked(rest);
        let unknown = names.first().copied().unwrap_or_default();
        let expected = names.get(1..).unwrap_or_default();
        // The path ends with the unknown key (serde_path_to_error captures a key before
        // its field visitor rejects it).
        let table = dotted(&path[..path.len().saturating_sub(1)]);
        let mut hint = String::new();
        if let Some(best) = expected.iter().min_by_key(|k| edit_distance(unknown, k)) {
            if edit_distance(unknown, best) <= 2 {
                hint = format!("did you mean '{best}'? ");
            }
        }
        hint = format!(
            "{hint}{} accepts {}",
            table_name(&table),
            expected.join(", ")
        );
        let message = if table.is_empty() {
            format!("unknown top-level key '{unknown}'")
        } else {
            format!("unknown key '{unknown}' in [{table}]")
        };
        return Error::invalid_hint(
            Location::key(file, join_key(&table, unknown)),
            message,
            hint,
        );
    }
    if let Some(rest) = message.strip_prefix("missing field ") {
        let missing = backticked(rest)
            .first()
            .copied()
            .unwrap_or_default()
            .to_string();
        return Error::invalid(
            Location::key(file, join_key(&table, &missing)),
            format!(
                "required key '{missing}' is missing from {}",
                table_name(&table)
            ),
        );
    }
    let message = if message.starts_with("unknown variant ") {
        message
            .replacen("unknown variant", "unknown value", 1)
            .replace('`', "\"")
    } else {
        // serde's type words → TOML's.
        let mut m = message
            .replace("expected a sequence", "expected an array")
            .replace("expected a map", "expected a table")
            .replace("expected f64", "expected a number")
            .replace("invalid type: sequence", "invalid type: array")
            .replace("invalid type: map", "invalid type: table");
        if let Some(i) = m.find("expected struct Raw") {
            m.truncate(i);
            m.push_str("expected a table");
        }
        m
    };
    if table.is_empty() {
        let message = match inner.span() {
            Some(span) => {
                let (line, column) = line_column(src, span.start);
                format!("line {line}, column {column}: {message}")
            }
            None => message,
        };
        Error::invalid(Location::file(file), message)
    } else {
        Error::invalid(Location::key(file, table), message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_columns_count_characters() {
        assert_eq!(line_column("a = 1\nbé = x", 10), (2, 4));
        assert_eq!(line_column("abc", 0), (1, 1));
    }
}
