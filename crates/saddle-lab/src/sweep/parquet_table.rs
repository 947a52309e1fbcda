//! `results.parquet`: the results table of a sweep as a typed Parquet file (cargo feature
//! `parquet`).
//!
//! Same columns, in the same order, as `results.csv`, typed so that pandas, polars, DuckDB
//! or Spark read numbers as numbers:
//!
//! | column | Parquet type | CSV cell |
//! | --- | --- | --- |
//! | `index`, `seed` | `INT64`, required | the integer |
//! | `run_id`, `status`, `diagnostic` | UTF-8 string, required | the text |
//! | a parameter | by [`ParamKind`], optional | its TOML literal, empty if the run does not set it |
//! | a metric | `DOUBLE`, required | shortest round-trip decimal, `NaN`, `inf` |
//!
//! Conventions: `index` and `seed` stay integers (a seed above 2^53 would not survive a
//! double); a metric the CSV writes as `NaN` is a `NaN` double (it is a value the run
//! produced, e.g. a metric undefined after divergence); a parameter cell the CSV leaves empty
//! (a `sweep.list` entry that does not set that path) is a Parquet null, the format's own
//! "no value", which pandas reads as `NaN`/`None`. `status` stays the CSV's string
//! (`completed`, `diverged`, `failed`); `diverged` rows are `status == "diverged"`.
//!
//! The file is one row group, uncompressed (the crate is built without codecs: a table of
//! thousands of rows is a few hundred kB), dictionary-encoded where that pays, and its bytes
//! depend only on the rows: the same sweep gives the same file on any machine and thread
//! count, and a merged sharded sweep the same file as the unsharded one.
//!
//! Only parquet's low-level column writer and record reader are used (no arrow), which keeps
//! the optional dependency small.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ::parquet::basic::{LogicalType, Repetition, Type as Physical};
use ::parquet::column::writer::ColumnWriter;
use ::parquet::data_type::ByteArray;
use ::parquet::errors::ParquetError;
use ::parquet::file::properties::WriterProperties;
use ::parquet::file::reader::{FileReader, SerializedFileReader};
use ::parquet::file::writer::SerializedFileWriter;
use ::parquet::record::Field;
use ::parquet::schema::types::Type;

use super::columns::{FormatProblem, MergeMismatch, ParamKind, SweepError};
use super::RunRecord;

/// The type of a column of `results.parquet`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColumnType {
    /// `INT64`.
    Int,
    /// `DOUBLE`.
    Number,
    /// `BOOLEAN`.
    Bool,
    /// `BYTE_ARRAY` annotated as a UTF-8 string.
    Text,
}

/// A column: name, type and whether it may hold nulls.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    /// The name, as in the CSV header.
    pub name: String,
    /// Its type.
    pub ty: ColumnType,
    /// Whether it is `OPTIONAL` (parameters) rather than `REQUIRED`.
    pub nullable: bool,
}

/// One cell.
#[derive(Clone, Debug)]
pub enum Value {
    /// No value (a parameter the run does not set).
    Null,
    /// An `INT64`.
    Int(i64),
    /// A `DOUBLE`, `NaN` included.
    Number(f64),
    /// A `BOOLEAN`.
    Bool(bool),
    /// A UTF-8 string.
    Text(String),
}

/// Equality as the merge needs it: numbers compare by their bits, so a `NaN` metric held by
/// two folders is the same value (as the CSV's two `NaN` cells are the same text).
impl PartialEq for Value {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Value::Null, Value::Null) => true,
            (Value::Int(a), Value::Int(b)) => a == b,
            (Value::Number(a), Value::Number(b)) => a.to_bits() == b.to_bits(),
            (Value::Bool(a), Value::Bool(b)) => a == b,
            (Value::Text(a), Value::Text(b)) => a == b,
            _ => false,
        }
    }
}

/// A results table: columns and rows (each row one cell per column).
#[derive(Clone, Debug, PartialEq)]
pub struct ParquetTable {
    /// The schema.
    pub columns: Vec<Column>,
    /// The rows, in index order.
    pub rows: Vec<Vec<Value>>,
}

impl ParquetTable {
    /// The column names, as in the CSV header.
    pub fn names(&self) -> Vec<String> {
        self.columns.iter().map(|c| c.name.clone()).collect()
    }
}

fn pq_err(path: &Path) -> impl Fn(ParquetError) -> SweepError + '_ {
    move |e| SweepError::format(path, FormatProblem::Parquet(Box::new(e)))
}

/// The table of `records` with the CSV table's columns ([`super::table`]); `path` names the
/// file in errors (a seed or index beyond `INT64`, a parameter value its kind cannot hold).
pub(crate) fn table_of(
    param_columns: &[String],
    param_kinds: &[ParamKind],
    metric_names: &[String],
    records: &[RunRecord],
    path: &Path,
) -> Result<ParquetTable, SweepError> {
    let col = |name: &str, ty, nullable| Column {
        name: name.to_string(),
        ty,
        nullable,
    };
    let mut columns = vec![
        col("index", ColumnType::Int, false),
        col("run_id", ColumnType::Text, false),
        col("seed", ColumnType::Int, false),
    ];
    for (name, kind) in param_columns.iter().zip(param_kinds) {
        let ty = match kind {
            ParamKind::Number => ColumnType::Number,
            ParamKind::Bool => ColumnType::Bool,
            ParamKind::Text | ParamKind::Literal => ColumnType::Text,
        };
        columns.push(col(name, ty, true));
    }
    columns.push(col("status", ColumnType::Text, false));
    columns.push(col("diagnostic", ColumnType::Text, false));
    columns.extend(
        metric_names
            .iter()
            .map(|m| col(m, ColumnType::Number, false)),
    );
    let int = |x: u64, what: &'static str| {
        i64::try_from(x)
            .map_err(|_| SweepError::format(path, FormatProblem::ExceedsInt64 { what, value: x }))
    };
    let mut rows = Vec::with_capacity(records.len());
    for r in records {
        let mut row = vec![
            Value::Int(int(r.index as u64, "run index")?),
            Value::Text(r.id.clone()),
            Value::Int(int(r.seed, "seed")?),
        ];
        for (name, kind) in param_columns.iter().zip(param_kinds) {
            let v = r.params.iter().find(|(p, _)| p == name).map(|(_, v)| v);
            row.push(match (kind, v) {
                (_, None) => Value::Null,
                (ParamKind::Number, Some(toml::Value::Float(x))) => Value::Number(*x),
                // Exact up to 2^53; parameters are physical settings, far below that.
                (ParamKind::Number, Some(toml::Value::Integer(i))) => Value::Number(*i as f64),
                (ParamKind::Bool, Some(toml::Value::Boolean(b))) => Value::Bool(*b),
                (ParamKind::Text, Some(toml::Value::String(s))) => Value::Text(s.clone()),
                (ParamKind::Literal, Some(v)) => Value::Text(v.to_string()),
                (k, Some(v)) => {
                    return Err(SweepError::format(
                        path,
                        FormatProblem::ParamKind {
                            index: r.index,
                            name: name.clone(),
                            value: v.to_string(),
                            kind: *k,
                        },
                    ))
                }
            });
        }
        row.push(Value::Text(r.outcome.status.as_str().to_string()));
        row.push(Value::Text(r.outcome.diagnostic.clone()));
        row.extend(r.outcome.metrics.iter().map(|x| Value::Number(*x)));
        if row.len() != columns.len() {
            return Err(SweepError::format(
                path,
                FormatProblem::CellCount {
                    index: r.index,
                    cells: row.len(),
                    columns: columns.len(),
                },
            ));
        }
        rows.push(row);
    }
    Ok(ParquetTable { columns, rows })
}

/// The cells of column `j` of `rows` that are not null, as `T`, and the definition levels
/// (1 value, 0 null) if the column is nullable.
fn column_values<T>(
    table: &ParquetTable,
    j: usize,
    path: &Path,
    pick: impl Fn(&Value) -> Option<T>,
) -> Result<(Vec<T>, Option<Vec<i16>>), SweepError> {
    let c = &table.columns[j];
    let mut values = Vec::with_capacity(table.rows.len());
    let mut defs = Vec::with_capacity(table.rows.len());
    for (i, row) in table.rows.iter().enumerate() {
        match row.get(j) {
            Some(Value::Null) if c.nullable => defs.push(0),
            Some(v) => match pick(v) {
                Some(x) => {
                    values.push(x);
                    defs.push(1);
                }
                None => {
                    return Err(SweepError::format(
                        path,
                        FormatProblem::CellType {
                            row: i,
                            column: c.name.clone(),
                            value: format!("{v:?}"),
                            expected: format!("{:?}", c.ty),
                        },
                    ))
                }
            },
            None => {
                return Err(SweepError::format(
                    path,
                    FormatProblem::MissingCell {
                        row: i,
                        column: c.name.clone(),
                    },
                ))
            }
        }
    }
    Ok((values, c.nullable.then_some(defs)))
}

/// Writes `table` to `path` (one row group, uncompressed; see the module docs), atomically
/// ([`crate::output::AtomicFile`]).
pub fn write_parquet(path: &Path, table: &ParquetTable) -> Result<(), SweepError> {
    let err = pq_err(path);
    let fields = table
        .columns
        .iter()
        .map(|c| {
            let (physical, logical) = match c.ty {
                ColumnType::Int => (Physical::INT64, None),
                ColumnType::Number => (Physical::DOUBLE, None),
                ColumnType::Bool => (Physical::BOOLEAN, None),
                ColumnType::Text => (Physical::BYTE_ARRAY, Some(LogicalType::String)),
            };
            let repetition = if c.nullable {
                Repetition::OPTIONAL
            } else {
                Repetition::REQUIRED
            };
            Type::primitive_type_builder(&c.name, physical)
                .with_repetition(repetition)
                .with_logical_type(logical)
                .build()
                .map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(&err)?;
    let schema = Type::group_type_builder("saddle_results")
        .with_fields(fields)
        .build()
        .map_err(&err)?;
    let io = |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = crate::output::AtomicFile::create(path).map_err(io)?;
    let props = WriterProperties::builder().build();
    let mut writer =
        SerializedFileWriter::new(file, Arc::new(schema), Arc::new(props)).map_err(&err)?;
    if !table.rows.is_empty() {
        let mut group = writer.next_row_group().map_err(&err)?;
        let mut j = 0;
        while let Some(mut col) = group.next_column().map_err(&err)? {
            if j >= table.columns.len() {
                return Err(SweepError::format(path, FormatProblem::ExtraColumn));
            }
            let mismatch = || SweepError::format(path, FormatProblem::WriterType(j));
            let ty = table.columns[j].ty;
            match (col.untyped(), ty) {
                (ColumnWriter::Int64ColumnWriter(w), ColumnType::Int) => {
                    let (v, d) = column_values(table, j, path, |v| match v {
                        Value::Int(x) => Some(*x),
                        _ => None,
                    })?;
                    w.write_batch(&v, d.as_deref(), None).map_err(&err)?;
                }
                (ColumnWriter::DoubleColumnWriter(w), ColumnType::Number) => {
                    let (v, d) = column_values(table, j, path, |v| match v {
                        Value::Number(x) => Some(*x),
                        _ => None,
                    })?;
                    w.write_batch(&v, d.as_deref(), None).map_err(&err)?;
                }
                (ColumnWriter::BoolColumnWriter(w), ColumnType::Bool) => {
                    let (v, d) = column_values(table, j, path, |v| match v {
                        Value::Bool(x) => Some(*x),
                        _ => None,
                    })?;
                    w.write_batch(&v, d.as_deref(), None).map_err(&err)?;
                }
                (ColumnWriter::ByteArrayColumnWriter(w), ColumnType::Text) => {
                    let (v, d) = column_values(table, j, path, |v| match v {
                        Value::Text(s) => Some(ByteArray::from(s.as_str())),
                        _ => None,
                    })?;
                    w.write_batch(&v, d.as_deref(), None).map_err(&err)?;
                }
                _ => return Err(mismatch()),
            }
            col.close().map_err(&err)?;
            j += 1;
        }
        group.close().map_err(&err)?;
    }
    writer.into_inner().map_err(&err)?.commit().map_err(io)
}

/// Reads a results table written by [`write_parquet`] (any flat file of these four column
/// types reads; anything else is a [`SweepError::Format`] naming the column).
pub fn read_parquet(path: &Path) -> Result<ParquetTable, SweepError> {
    let err = pq_err(path);
    let file = File::open(path).map_err(|source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let reader = SerializedFileReader::new(file).map_err(&err)?;
    let descr = reader.metadata().file_metadata().schema_descr_ptr();
    let mut columns = Vec::new();
    for c in descr.columns() {
        if c.path().parts().len() != 1 || c.max_rep_level() != 0 {
            return Err(SweepError::format(
                path,
                FormatProblem::Nested(c.path().to_string()),
            ));
        }
        let ty = match c.physical_type() {
            Physical::INT64 => ColumnType::Int,
            Physical::DOUBLE => ColumnType::Number,
            Physical::BOOLEAN => ColumnType::Bool,
            Physical::BYTE_ARRAY => ColumnType::Text,
            other => {
                return Err(SweepError::format(
                    path,
                    FormatProblem::ColumnType {
                        column: c.name().to_string(),
                        physical: other.to_string(),
                    },
                ))
            }
        };
        columns.push(Column {
            name: c.name().to_string(),
            ty,
            nullable: c.max_def_level() > 0,
        });
    }
    let mut rows = Vec::new();
    for row in reader.get_row_iter(None).map_err(&err)? {
        let row = row.map_err(&err)?;
        let mut cells = Vec::with_capacity(columns.len());
        for (name, field) in row.get_column_iter() {
            cells.push(match field {
                Field::Null => Value::Null,
                Field::Long(x) => Value::Int(*x),
                Field::Double(x) => Value::Number(*x),
                Field::Bool(b) => Value::Bool(*b),
                Field::Str(s) => Value::Text(s.clone()),
                other => {
                    return Err(SweepError::format(
                        path,
                        FormatProblem::UnexpectedValue {
                            column: name.to_string(),
                            value: other.to_string(),
                        },
                    ))
                }
            });
        }
        rows.push(cells);
    }
    Ok(ParquetTable { columns, rows })
}

/// Merges the folders' `results.parquet` (column names `columns`, one schema across folders)
/// into `out/results.parquet`; returns the indices held and the runs per status.
pub(crate) fn merge(
    dirs: &[PathBuf],
    columns: &[String],
    out: &Path,
) -> Result<(Vec<usize>, BTreeMap<String, usize>), SweepError> {
    let mut schema: Option<Vec<Column>> = None;
    let mut rows: BTreeMap<usize, Vec<Value>> = BTreeMap::new();
    for dir in dirs {
        let path = dir.join("results.parquet");
        let t = read_parquet(&path)?;
        if t.names() != columns {
            return Err(SweepError::format(&path, FormatProblem::ColumnsDiffer));
        }
        if let Some(s) = &schema {
            if *s != t.columns {
                return Err(SweepError::Mismatch(
                    MergeMismatch::DifferentParquetSchemas {
                        first: dirs[0].join("results.parquet"),
                        other: path.clone(),
                    },
                ));
            }
        }
        for row in t.rows {
            let i = match row.first() {
                Some(Value::Int(i)) => usize::try_from(*i).ok(),
                _ => None,
            }
            .ok_or_else(|| {
                SweepError::format(&path, FormatProblem::RowWithoutIndex(format!("{row:?}")))
            })?;
            if let Some(prev) = rows.get(&i) {
                if *prev != row {
                    return Err(SweepError::Mismatch(MergeMismatch::RunTwice {
                        index: i,
                        last: path.clone(),
                    }));
                }
            }
            rows.insert(i, row);
        }
        schema.get_or_insert(t.columns);
    }
    let columns = schema.unwrap_or_default();
    let status = columns.iter().position(|c| c.name == "status");
    let mut counts = BTreeMap::new();
    for row in rows.values() {
        if let Some(Value::Text(s)) = status.and_then(|c| row.get(c)) {
            *counts.entry(s.clone()).or_insert(0) += 1;
        }
    }
    let indices = rows.keys().copied().collect();
    let table = ParquetTable {
        columns,
        rows: rows.into_values().collect(),
    };
    write_parquet(&out.join("results.parquet"), &table)?;
    Ok((indices, counts))
}
