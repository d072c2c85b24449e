//! A columnar table of named `f64` columns, all of one length.
//!
//! It is the plain-data currency between stages: the science crates fill it,
//! the pipeline's artifact store writes it to Parquet. Missing values are NaN.
//! Column names carry units by convention (`time_s`, `fp1.fx` in N, markers in m).

use std::fmt;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
    /// Column of each name: `push` and `index_of` in constant time, so a file with 10^5
    /// columns reads in linear time.
    index: std::collections::HashMap<String, usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TableError {
    LengthMismatch {
        column: String,
        expected: usize,
        got: usize,
    },
    Duplicate(String),
    Missing(String),
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TableError::LengthMismatch { column, expected, got } => {
                write!(f, "column '{column}' has {got} rows but the table has {expected}")
            }
            TableError::Duplicate(c) => write!(f, "column '{c}' appears twice"),
            TableError::Missing(c) => write!(f, "no column named '{c}'"),
        }
    }
}

impl std::error::Error for TableError {}

impl Table {
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of rows (0 for a table without columns).
    pub fn n_rows(&self) -> usize {
        self.cols.first().map_or(0, |c| c.len())
    }

    pub fn n_cols(&self) -> usize {
        self.cols.len()
    }

    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Append a column; all columns must have the same length and unique names.
    pub fn push(&mut self, name: impl Into<String>, values: Vec<f64>) -> Result<(), TableError> {
        let name = name.into();
        if self.index.contains_key(&name) {
            return Err(TableError::Duplicate(name));
        }
        if !self.cols.is_empty() && values.len() != self.n_rows() {
            return Err(TableError::LengthMismatch {
                column: name,
                expected: self.n_rows(),
                got: values.len(),
            });
        }
        self.index.insert(name.clone(), self.names.len());
        self.names.push(name);
        self.cols.push(values);
        Ok(())
    }

    /// Builder form of [`Table::push`].
    pub fn with(mut self, name: impl Into<String>, values: Vec<f64>) -> Result<Self, TableError> {
        self.push(name, values)?;
        Ok(self)
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }

    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.index_of(name).map(|i| self.cols[i].as_slice())
    }

    pub fn get_mut(&mut self, name: &str) -> Option<&mut Vec<f64>> {
        self.index_of(name).map(move |i| &mut self.cols[i])
    }

    pub fn require(&self, name: &str) -> Result<&[f64], TableError> {
        self.get(name).ok_or_else(|| TableError::Missing(name.to_string()))
    }

    pub fn column(&self, i: usize) -> &[f64] {
        &self.cols[i]
    }

    pub fn columns(&self) -> impl Iterator<Item = (&str, &[f64])> {
        self.names
            .iter()
            .map(|s| s.as_str())
            .zip(self.cols.iter().map(|c| c.as_slice()))
    }

    pub fn columns_mut(&mut self) -> impl Iterator<Item = (&str, &mut Vec<f64>)> {
        self.names.iter().map(|s| s.as_str()).zip(self.cols.iter_mut())
    }

    /// Rows `start..end` as a new table.
    pub fn slice_rows(&self, start: usize, end: usize) -> Table {
        Table {
            names: self.names.clone(),
            cols: self.cols.iter().map(|c| c[start..end].to_vec()).collect(),
            index: self.index.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_checks_lengths_and_names() {
        let mut t = Table::new();
        t.push("time_s", vec![0.0, 0.01]).unwrap();
        assert_eq!(t.n_rows(), 2);
        assert!(matches!(t.push("a", vec![1.0]), Err(TableError::LengthMismatch { .. })));
        assert!(matches!(
            t.push("time_s", vec![1.0, 2.0]),
            Err(TableError::Duplicate(_))
        ));
        t.push("a", vec![1.0, f64::NAN]).unwrap();
        assert!(t.get("a").unwrap()[1].is_nan());
        assert_eq!(t.slice_rows(1, 2).get("time_s").unwrap(), &[0.01]);
        assert!(t.require("b").is_err());
    }
}
