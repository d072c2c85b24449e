//! Parquet I/O for [`Table`]s: one Float64 column per table column, plus string key-value
//! metadata. Files written here load directly in polars, pandas (pyarrow) and R (arrow).

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float32Array, Float64Array, Int32Array, Int64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use gaitlab_table::Table;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;

#[derive(Debug)]
pub struct ParquetError(pub String);

impl std::fmt::Display for ParquetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for ParquetError {}

fn err(path: &Path, e: impl std::fmt::Display) -> ParquetError {
    ParquetError(format!("{}: {e}", path.display()))
}

/// Write `table` to `path` (the caller is responsible for atomicity: write into a temp folder).
pub fn write(path: &Path, table: &Table, metadata: &[(String, String)]) -> Result<(), ParquetError> {
    let fields: Vec<Field> = table
        .names()
        .iter()
        .map(|n| Field::new(n, DataType::Float64, true))
        .collect();
    let meta: std::collections::HashMap<String, String> = metadata.iter().cloned().collect();
    let schema = Arc::new(Schema::new_with_metadata(fields, meta));
    let arrays: Vec<ArrayRef> = table
        .columns()
        .map(|(_, c)| Arc::new(Float64Array::from(c.to_vec())) as ArrayRef)
        .collect();
    let batch = if arrays.is_empty() {
        RecordBatch::new_empty(schema.clone())
    } else {
        RecordBatch::try_new(schema.clone(), arrays).map_err(|e| err(path, e))?
    };
    let file = File::create(path).map_err(|e| err(path, e))?;
    let props = WriterProperties::builder().set_compression(Compression::SNAPPY).build();
    let mut w = ArrowWriter::try_new(file, schema, Some(props)).map_err(|e| err(path, e))?;
    w.write(&batch).map_err(|e| err(path, e))?;
    w.close().map_err(|e| err(path, e))?;
    Ok(())
}

/// Read a Parquet file of numeric columns into a [`Table`] (integers and f32 widen to f64).
pub fn read(path: &Path) -> Result<Table, ParquetError> {
    let file = File::open(path).map_err(|e| err(path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| err(path, e))?;
    let schema = builder.schema().clone();
    let reader = builder.build().map_err(|e| err(path, e))?;
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); schema.fields().len()];
    for batch in reader {
        let batch = batch.map_err(|e| err(path, e))?;
        for (i, col) in batch.columns().iter().enumerate() {
            let any = col.as_any();
            let out = &mut cols[i];
            let null = |a: &dyn Array, k: usize| a.is_null(k);
            if let Some(a) = any.downcast_ref::<Float64Array>() {
                out.extend((0..a.len()).map(|k| if null(a, k) { f64::NAN } else { a.value(k) }));
            } else if let Some(a) = any.downcast_ref::<Float32Array>() {
                out.extend((0..a.len()).map(|k| if null(a, k) { f64::NAN } else { a.value(k) as f64 }));
            } else if let Some(a) = any.downcast_ref::<Int64Array>() {
                out.extend((0..a.len()).map(|k| if null(a, k) { f64::NAN } else { a.value(k) as f64 }));
            } else if let Some(a) = any.downcast_ref::<Int32Array>() {
                out.extend((0..a.len()).map(|k| if null(a, k) { f64::NAN } else { a.value(k) as f64 }));
            } else {
                return Err(err(
                    path,
                    format!(
                        "column '{}' has type {}, expected numbers",
                        schema.field(i).name(),
                        col.data_type()
                    ),
                ));
            }
        }
    }
    let mut t = Table::new();
    for (f, c) in schema.fields().iter().zip(cols) {
        t.push(f.name().clone(), c).map_err(|e| err(path, e))?;
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_values_and_nan() {
        let dir = std::env::temp_dir().join(format!("gaitlab-pq-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.parquet");
        let t = Table::new()
            .with("time_s", vec![0.0, 0.01, 0.02])
            .unwrap()
            .with("RHEE.x", vec![1.5, f64::NAN, -2.25e-7])
            .unwrap();
        write(&p, &t, &[("unit".into(), "m".into())]).unwrap();
        let r = read(&p).unwrap();
        assert_eq!(r.names(), t.names());
        assert_eq!(r.get("time_s").unwrap(), &[0.0, 0.01, 0.02]);
        let x = r.get("RHEE.x").unwrap();
        assert_eq!(x[0], 1.5);
        assert!(x[1].is_nan());
        assert_eq!(x[2], -2.25e-7);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
