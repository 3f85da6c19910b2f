//! Append-only CSV logs of a run, cut back to a checkpoint's step on resume.

use anyhow::Context;
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

/// One CSV file whose first column is the environment step.
pub struct CsvLog {
    writer: csv::Writer<File>,
    path: PathBuf,
}

impl CsvLog {
    /// Opens `path` for appending; writes `header` if the file is new. With `resume_step`, first
    /// drops the rows logged after that step (they came after the checkpoint) and pads rows of an
    /// older, narrower header with empty fields.
    pub fn open(path: &Path, header: &[&str], resume_step: Option<u64>) -> anyhow::Result<CsvLog> {
        let context = || format!("log {}", path.display());
        if let (Some(step), true) = (resume_step, path.exists()) {
            let mut reader = csv::Reader::from_path(path).with_context(context)?;
            let rows: Vec<csv::StringRecord> = reader
                .records()
                .collect::<Result<Vec<_>, _>>()
                .with_context(context)?
                .into_iter()
                .filter(|r| {
                    r.get(0)
                        .and_then(|s| s.parse::<u64>().ok())
                        .is_some_and(|s| s <= step)
                })
                .collect();
            let mut writer = csv::Writer::from_path(path).with_context(context)?;
            writer.write_record(header).with_context(context)?;
            for row in rows {
                let padding = header.len().saturating_sub(row.len());
                let fields = row.iter().chain(std::iter::repeat_n("", padding));
                writer.write_record(fields).with_context(context)?;
            }
            writer.flush().with_context(context)?;
        }
        let new = !path.exists();
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(context)?;
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file);
        if new {
            writer.write_record(header).with_context(context)?;
        }
        Ok(CsvLog {
            writer,
            path: path.to_path_buf(),
        })
    }

    /// Appends one row.
    pub fn row(&mut self, fields: &[String]) -> anyhow::Result<()> {
        self.writer
            .write_record(fields)
            .with_context(|| format!("log {}", self.path.display()))
    }

    /// Flushes to disk.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.writer
            .flush()
            .with_context(|| format!("log {}", self.path.display()))
    }
}

/// The last row's value of `column` in a CSV log, if the file, the column and a number are there.
pub fn last_value(path: &Path, column: &str) -> Option<f64> {
    let columns = read_columns(path, &[column]).ok()?;
    columns[0].last().copied().filter(|v| v.is_finite())
}

/// Reads the numeric columns `columns` of a CSV log written by [`CsvLog`] (NaN where empty).
pub fn read_columns(path: &Path, columns: &[&str]) -> anyhow::Result<Vec<Vec<f64>>> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("read {}", path.display()))?;
    let headers = reader.headers()?.clone();
    let index: Vec<usize> = columns
        .iter()
        .map(|c| {
            headers
                .iter()
                .position(|h| h == *c)
                .with_context(|| format!("{}: no column {c}", path.display()))
        })
        .collect::<anyhow::Result<_>>()?;
    let mut out = vec![Vec::new(); columns.len()];
    for record in reader.records() {
        let record = record?;
        for (col, &i) in out.iter_mut().zip(&index) {
            col.push(
                record
                    .get(i)
                    .and_then(|s| s.parse().ok())
                    .unwrap_or(f64::NAN),
            );
        }
    }
    Ok(out)
}
