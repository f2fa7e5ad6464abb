//! [`Table`]: a CSV file (`states.csv`, `tracking.csv`, …) read back into memory, column by
//! column — what the plots, the replay and the in-memory `simulate` read.

use std::path::{Path, PathBuf};

use super::OutputError;

/// A CSV table read back into memory, column by column.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    path: PathBuf,
    columns: Vec<String>,
    data: Vec<Vec<f64>>,
}

impl Table {
    /// Reads a CSV file with a header row and numeric cells (`NaN`, `inf` accepted). A last row
    /// with too few fields — cut short when a run was killed mid-write — is dropped; any other
    /// ragged row is an error.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, OutputError> {
        let path = path.as_ref();
        let csv_err = |source| OutputError::Csv {
            path: path.to_path_buf(),
            source,
        };
        let mut reader = ::csv::ReaderBuilder::new()
            .flexible(true)
            .trim(::csv::Trim::All)
            .from_path(path)
            .map_err(csv_err)?;
        let columns: Vec<String> = reader
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_string)
            .collect();
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
        let mut pending_short: Option<(u64, usize)> = None;
        for record in reader.records() {
            let record = record.map_err(csv_err)?;
            let line = record.position().map_or(0, |p| p.line());
            if let Some((l, got)) = pending_short {
                return Err(OutputError::RaggedRow {
                    path: path.to_path_buf(),
                    line: l,
                    expected: columns.len(),
                    got,
                });
            }
            if record.len() != columns.len() {
                if record.len() < columns.len() {
                    pending_short = Some((line, record.len()));
                    continue;
                }
                return Err(OutputError::RaggedRow {
                    path: path.to_path_buf(),
                    line,
                    expected: columns.len(),
                    got: record.len(),
                });
            }
            for ((cell, column), name) in record.iter().zip(&mut data).zip(&columns) {
                let x = cell.parse::<f64>().map_err(|_| OutputError::NotANumber {
                    path: path.to_path_buf(),
                    line,
                    column: name.clone(),
                    value: cell.to_string(),
                })?;
                column.push(x);
            }
        }
        Ok(Table {
            path: path.to_path_buf(),
            columns,
            data,
        })
    }

    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Column names in file order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Number of data rows.
    pub fn rows(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// The values of a column, if present.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .position(|c| c == name)
            .map(|i| self.data[i].as_slice())
    }

    /// The values of a column, or [`OutputError::MissingColumn`] naming it.
    pub fn require(&self, name: &str) -> Result<&[f64], OutputError> {
        self.column(name).ok_or_else(|| OutputError::MissingColumn {
            path: self.path.clone(),
            column: name.to_string(),
            available: self.columns.join(", "),
        })
    }

    /// Moving joints named by the `tau.<joint>` columns, in file order.
    pub fn joints(&self) -> Vec<&str> {
        self.columns
            .iter()
            .filter_map(|c| c.strip_prefix("tau."))
            .collect()
    }

    /// Flexible links named by the `tip.<link>.y` columns, in file order.
    pub fn flexible_links(&self) -> Vec<&str> {
        self.columns
            .iter()
            .filter_map(|c| c.strip_prefix("tip.")?.strip_suffix(".y"))
            .collect()
    }
}
