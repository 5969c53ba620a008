//! The Arrow schema of a dataset and the record batch of a chunk of rows.

use std::sync::Arc;

use arrow_array::builder::{
    Float64Builder, ListBuilder, StringBuilder, UInt32Builder, UInt64Builder,
};
use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, StructArray, UInt32Array};
use arrow_schema::{DataType, Field, Fields, Schema, SchemaRef};

use super::row::Row;

/// The column names, in order; the last four only with `[simulation]`.
pub const COLUMNS: [&str; 16] = [
    "id",
    "seed",
    "n",
    "system_toml",
    "method",
    "law",
    "errors",
    "lyapunov",
    "lyapunov_derivative",
    "certificate",
    "ops",
    "derive_ms",
    "t",
    "x",
    "u",
    "V",
];

fn list_of(item: DataType) -> DataType {
    DataType::List(Arc::new(Field::new_list_field(item, true)))
}

fn certificate_fields() -> Fields {
    Fields::from(vec![
        Field::new("statement", DataType::Utf8, false),
        Field::new("exact_method", DataType::Utf8, false),
        Field::new("points", DataType::UInt32, false),
        Field::new("max_residual", DataType::Float64, false),
    ])
}

/// The schema of a dataset, with the trajectory columns when `trajectories`.
pub fn schema(trajectories: bool) -> SchemaRef {
    let mut fields = vec![
        Field::new("id", DataType::UInt64, false),
        Field::new("seed", DataType::UInt64, false),
        Field::new("n", DataType::UInt32, false),
        Field::new("system_toml", DataType::Utf8, false),
        Field::new("method", DataType::Utf8, false),
        Field::new("law", DataType::Utf8, false),
        Field::new("errors", list_of(DataType::Utf8), false),
        Field::new("lyapunov", DataType::Utf8, false),
        Field::new("lyapunov_derivative", DataType::Utf8, false),
        Field::new("certificate", DataType::Struct(certificate_fields()), false),
        Field::new("ops", DataType::UInt32, false),
        Field::new("derive_ms", DataType::Float64, true),
    ];
    if trajectories {
        fields.push(Field::new("t", list_of(DataType::Float64), false));
        fields.push(Field::new("x", list_of(list_of(DataType::Float64)), false));
        fields.push(Field::new("u", list_of(DataType::Float64), false));
        fields.push(Field::new("V", list_of(DataType::Float64), false));
    }
    Arc::new(Schema::new(fields))
}

fn strings<'a>(rows: &'a [Row], f: impl Fn(&'a Row) -> &'a str) -> ArrayRef {
    Arc::new(StringArray::from_iter_values(rows.iter().map(f)))
}

fn series<'a>(rows: &'a [Row], f: impl Fn(&'a Row) -> &'a [f64]) -> ArrayRef {
    let mut b = ListBuilder::new(Float64Builder::new());
    for r in rows {
        b.values().append_slice(f(r));
        b.append(true);
    }
    Arc::new(b.finish())
}

/// The record batch of `rows` under `schema`.
///
/// # Panics
/// When a row lacks the trajectory the schema asks for (rows of one dataset all have one or
/// none).
pub fn batch(schema: &SchemaRef, rows: &[Row]) -> RecordBatch {
    let mut id = UInt64Builder::with_capacity(rows.len());
    let mut seed = UInt64Builder::with_capacity(rows.len());
    let mut n = UInt32Builder::with_capacity(rows.len());
    for r in rows {
        id.append_value(r.id);
        seed.append_value(r.seed);
        n.append_value(r.n);
    }
    let mut errors = ListBuilder::new(StringBuilder::new());
    for r in rows {
        for e in &r.errors {
            errors.values().append_value(e);
        }
        errors.append(true);
    }
    let certificate = StructArray::new(
        certificate_fields(),
        vec![
            strings(rows, |r| &r.certificate.statement),
            strings(rows, |r| &r.certificate.exact_method),
            Arc::new(UInt32Array::from_iter_values(
                rows.iter().map(|r| r.certificate.points),
            )),
            Arc::new(Float64Array::from_iter_values(
                rows.iter().map(|r| r.certificate.max_residual),
            )),
        ],
        None,
    );
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(id.finish()),
        Arc::new(seed.finish()),
        Arc::new(n.finish()),
        strings(rows, |r| &r.system_toml),
        strings(rows, |r| &r.method),
        strings(rows, |r| &r.law),
        Arc::new(errors.finish()),
        strings(rows, |r| &r.lyapunov),
        strings(rows, |r| &r.lyapunov_derivative),
        Arc::new(certificate),
        Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.ops))),
        Arc::new(Float64Array::from_iter(rows.iter().map(|r| r.derive_ms))),
    ];
    if schema.fields().len() > columns.len() {
        fn traj(r: &Row) -> &super::row::RowTrajectory {
            r.trajectory
                .as_ref()
                .expect("every row of the dataset has its run")
        }
        columns.push(series(rows, |r| &traj(r).t));
        let mut x = ListBuilder::new(ListBuilder::new(Float64Builder::new()));
        for r in rows {
            for state in &traj(r).x {
                x.values().values().append_slice(state);
                x.values().append(true);
            }
            x.append(true);
        }
        columns.push(Arc::new(x.finish()));
        columns.push(series(rows, |r| &traj(r).u));
        columns.push(series(rows, |r| &traj(r).v));
    }
    RecordBatch::try_new(schema.clone(), columns).expect("the columns match the schema")
}
