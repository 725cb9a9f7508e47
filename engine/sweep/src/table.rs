//! Where rows go. A journal (JSON Lines, one row per line, appended and
//! flushed as each run ends) is what a resumed or merged sweep reads; the
//! CSV and Parquet tables are written from it, in plan order, for pandas and
//! polars. A line cut short by a killed sweep is dropped on the next open.

use std::collections::HashSet;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array};
use arrow_schema::{DataType, Field, Schema};

use crate::SweepError;
use crate::execute::Row;

/// The files of one table: `<stem>.jsonl`, `<stem>.csv`, `<stem>.parquet`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableFiles {
    /// The journal.
    pub journal: PathBuf,
    /// The CSV table.
    pub csv: PathBuf,
    /// The Parquet table.
    pub parquet: PathBuf,
}

impl TableFiles {
    /// The table named `stem` in `folder`.
    pub fn new(folder: &Path, stem: &str) -> Self {
        Self {
            journal: folder.join(format!("{stem}.jsonl")),
            csv: folder.join(format!("{stem}.csv")),
            parquet: folder.join(format!("{stem}.parquet")),
        }
    }

    /// The table `path` names: its journal, CSV or Parquet file, or the stem itself.
    pub fn of(path: &Path) -> Self {
        let folder = path.parent().unwrap_or(Path::new(""));
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let stem = [".jsonl", ".csv", ".parquet"]
            .iter()
            .find_map(|ext| name.strip_suffix(ext))
            .unwrap_or(name);
        Self::new(folder, stem)
    }
}

impl TableFiles {
    /// Takes the table's lock (`<stem>.lock` beside it), so that one process
    /// at a time appends to the journal or rewrites the table. Released when
    /// the returned hold is dropped, or when the process ends however it ends.
    pub fn lock(&self) -> Result<TableLock, SweepError> {
        let path = self.journal.with_extension("lock");
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(|source| SweepError::Write {
                path: path.clone(),
                source,
            })?;
        match file.try_lock() {
            Ok(()) => Ok(TableLock { _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => Err(SweepError::Busy(path)),
            Err(std::fs::TryLockError::Error(source)) => Err(SweepError::Write { path, source }),
        }
    }
}

/// An exclusive hold on a table's lock file.
#[derive(Debug)]
pub struct TableLock {
    _file: File,
}

/// Reads a journal's rows (none when the file does not exist). A last line
/// without its newline, the mark of a killed writer, is left out; the file
/// is not touched.
pub fn read_journal(path: &Path) -> Result<Vec<Row>, SweepError> {
    let text = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => {
            return Err(SweepError::Read {
                path: path.to_owned(),
                source,
            });
        }
    };
    let complete = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut rows = Vec::new();
    for (i, line) in text[..complete].split(|&b| b == b'\n').enumerate() {
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let row: Row = serde_json::from_slice(line).map_err(|e| SweepError::Journal {
            path: path.to_owned(),
            line: i + 1,
            message: e.to_string(),
        })?;
        rows.push(row);
    }
    Ok(rows)
}

/// Appends rows to a journal, one flushed line each.
pub struct JournalWriter {
    file: File,
    path: PathBuf,
}

impl JournalWriter {
    /// Opens `path` for appending (creating it). A last line cut short by a
    /// killed writer is cut off first, so the next row starts a line of its own.
    pub fn open(path: &Path) -> Result<Self, SweepError> {
        let io = |source| SweepError::Write {
            path: path.to_owned(),
            source,
        };
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .read(true)
            .open(path)
            .map_err(io)?;
        let text = std::fs::read(path).map_err(io)?;
        let complete = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        if complete < text.len() {
            file.set_len(complete as u64).map_err(io)?;
        }
        Ok(Self {
            file,
            path: path.to_owned(),
        })
    }

    /// Writes `row` as one line, in one write, and flushes it.
    pub fn append(&mut self, row: &Row) -> Result<(), SweepError> {
        let mut line = serde_json::to_vec(row).expect("a row serialises");
        line.push(b'\n');
        self.file
            .write_all(&line)
            .and_then(|_| self.file.flush())
            .map_err(|source| SweepError::Write {
                path: self.path.clone(),
                source,
            })
    }
}

/// A column's cells.
enum Column {
    Text(Vec<Option<String>>),
    Number(Vec<Option<f64>>),
    Count(Vec<u64>),
    Version(Vec<u32>),
}

/// The table's columns, in order: identity, parameters, versions, outcome,
/// measures, then where and how long.
fn columns(rows: &[Row]) -> Vec<(String, Column)> {
    let mut params: Vec<String> = Vec::new();
    let mut measures: Vec<String> = Vec::new();
    for row in rows {
        for p in &row.params {
            if !params.contains(&p.path) {
                params.push(p.path.clone());
            }
        }
        for m in &row.measures {
            if !measures.contains(&m.name) {
                measures.push(m.name.clone());
            }
        }
    }
    let text = |f: &dyn Fn(&Row) -> Option<String>| Column::Text(rows.iter().map(f).collect());
    let mut out = vec![
        ("run_id".to_owned(), text(&|r| Some(r.run_id.clone()))),
        ("scenario".to_owned(), text(&|r| Some(r.scenario.clone()))),
        ("scenario_hash".to_owned(), text(&|r| Some(r.scenario_hash.clone()))),
        ("seed".to_owned(), Column::Count(rows.iter().map(|r| r.seed).collect())),
    ];
    for path in &params {
        let values: Vec<Option<&serde_json::Value>> = rows
            .iter()
            .map(|r| r.params.iter().find(|p| &p.path == path).map(|p| &p.value))
            .collect();
        let numeric = values.iter().flatten().all(|v| v.is_number());
        let column = if numeric {
            Column::Number(values.iter().map(|v| v.and_then(|v| v.as_f64())).collect())
        } else {
            Column::Text(
                values
                    .iter()
                    .map(|v| {
                        v.map(|v| match v {
                            serde_json::Value::String(s) => s.clone(),
                            other => other.to_string(),
                        })
                    })
                    .collect(),
            )
        };
        out.push((format!("param.{path}"), column));
    }
    out.push(("engine_version".into(), text(&|r| Some(r.engine_version.clone()))));
    out.push((
        "format_version".into(),
        Column::Version(rows.iter().map(|r| r.format_version).collect()),
    ));
    out.push(("steps".into(), Column::Count(rows.iter().map(|r| r.steps).collect())));
    out.push((
        "final_hash".into(),
        text(&|r| Some(r.final_hash.clone()).filter(|h| !h.is_empty())),
    ));
    for name in &measures {
        let cells = rows
            .iter()
            .map(|r| r.measures.iter().find(|m| &m.name == name).and_then(|m| m.value))
            .collect();
        out.push((name.clone(), Column::Number(cells)));
    }
    out.push((
        "wall_time_s".into(),
        Column::Number(rows.iter().map(|r| Some(r.wall_time_s)).collect()),
    ));
    out.push(("host".into(), text(&|r| Some(r.host.clone()))));
    out.push(("recording".into(), text(&|r| r.recording.clone())));
    out.push(("error".into(), text(&|r| r.error.clone())));
    out
}

fn csv_cell(cell: &str) -> String {
    if cell.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", cell.replace('"', "\"\""))
    } else {
        cell.to_owned()
    }
}

/// Writes `rows` as a CSV file (a header, then a line per row; empty cells for missing values).
pub fn write_csv(path: &Path, rows: &[Row]) -> Result<(), SweepError> {
    let columns = columns(rows);
    let mut out = String::new();
    let header: Vec<String> = columns.iter().map(|(name, _)| csv_cell(name)).collect();
    out.push_str(&header.join(","));
    out.push('\n');
    for i in 0..rows.len() {
        let cells: Vec<String> = columns
            .iter()
            .map(|(_, column)| match column {
                Column::Text(v) => v[i].as_deref().map(csv_cell).unwrap_or_default(),
                Column::Number(v) => v[i].map(|x| x.to_string()).unwrap_or_default(),
                Column::Count(v) => v[i].to_string(),
                Column::Version(v) => v[i].to_string(),
            })
            .collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    write_atomically(path, out.as_bytes())
}

/// Writes `rows` as a Parquet file with typed columns.
pub fn write_parquet(path: &Path, rows: &[Row]) -> Result<(), SweepError> {
    let columns = columns(rows);
    let mut fields = Vec::new();
    let mut arrays: Vec<ArrayRef> = Vec::new();
    for (name, column) in columns {
        let (kind, array): (DataType, ArrayRef) = match column {
            Column::Text(v) => (DataType::Utf8, Arc::new(StringArray::from(v))),
            Column::Number(v) => (DataType::Float64, Arc::new(Float64Array::from(v))),
            Column::Count(v) => (DataType::UInt64, Arc::new(UInt64Array::from(v))),
            Column::Version(v) => (DataType::UInt32, Arc::new(UInt32Array::from(v))),
        };
        let nullable = array.null_count() > 0 || matches!(kind, DataType::Utf8 | DataType::Float64);
        fields.push(Field::new(name, kind, nullable));
        arrays.push(array);
    }
    let schema = Arc::new(Schema::new(fields));
    let parquet_error = |e: &dyn std::fmt::Display| SweepError::Write {
        path: path.to_owned(),
        source: std::io::Error::other(e.to_string()),
    };
    let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| parquet_error(&e))?;
    let mut bytes = Vec::new();
    let mut writer = parquet::arrow::ArrowWriter::try_new(&mut bytes, schema, None).map_err(|e| parquet_error(&e))?;
    writer.write(&batch).map_err(|e| parquet_error(&e))?;
    writer.close().map_err(|e| parquet_error(&e))?;
    write_atomically(path, &bytes)
}

/// Writes the CSV and Parquet tables of `rows`.
pub fn write_tables(files: &TableFiles, rows: &[Row]) -> Result<(), SweepError> {
    write_csv(&files.csv, rows)?;
    write_parquet(&files.parquet, rows)
}

/// Replaces the journal at `path` with `rows`, all at once.
pub fn write_journal(path: &Path, rows: &[Row]) -> Result<(), SweepError> {
    let mut text = Vec::new();
    for row in rows {
        text.extend(serde_json::to_vec(row).expect("a row serialises"));
        text.push(b'\n');
    }
    write_atomically(path, &text)
}

/// Writes `bytes` to a temporary file beside `path`, then renames it: a
/// reader never sees half a table.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("out")
    ));
    let io = |source| SweepError::Write {
        path: path.to_owned(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// The run ids that occur more than once in `rows`.
pub fn repeated_ids(rows: &[Row]) -> Vec<String> {
    let mut seen = HashSet::new();
    let mut twice = Vec::new();
    for row in rows {
        if !seen.insert(row.run_id.as_str()) && !twice.contains(&row.run_id) {
            twice.push(row.run_id.clone());
        }
    }
    twice
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_writer_holds_a_table_at_a_time() {
        let dir = std::env::temp_dir().join(format!("swarmsim-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = TableFiles::new(&dir, "study.shard-1-of-2");
        let held = files.lock().unwrap();
        assert!(matches!(files.lock(), Err(SweepError::Busy(p)) if p.ends_with("study.shard-1-of-2.lock")));
        drop(held);
        files.lock().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_cut_last_line_is_skipped_by_readers_and_cut_by_the_writer() {
        let dir = std::env::temp_dir().join(format!("swarmsim-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("j.jsonl");
        std::fs::write(&path, b"{\"run_id\": \"cut").unwrap();
        assert!(read_journal(&path).unwrap().is_empty());
        assert_eq!(
            std::fs::read(&path).unwrap().len(),
            15,
            "reading leaves the file as it is"
        );
        JournalWriter::open(&path).unwrap();
        assert!(
            std::fs::read(&path).unwrap().is_empty(),
            "the writer starts on a line of its own"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
