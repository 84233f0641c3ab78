//! The sweep directory's files: rows.csv (appended as samples land, so an
//! interrupted sweep keeps them; rewritten in sample order at the end) and
//! summary.json (replaced whole, never half-written).

use anyhow::{Context, Result, bail};
use shared_types::sweep::{SweepRow, SweepSummary};
use std::fs::File;
use std::path::Path;

pub const ROWS: &str = "rows.csv";
pub const SUMMARY: &str = "summary.json";

/// rows.csv, open for appending whole samples.
pub struct RowsFile {
    writer: csv::Writer<File>,
}

impl RowsFile {
    pub fn create(dir: &Path) -> Result<Self> {
        let path = dir.join(ROWS);
        let file =
            File::create(&path).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self {
            writer: csv::WriterBuilder::new()
                .has_headers(true)
                .from_writer(file),
        })
    }

    /// Appends one sample's rows and flushes them to the file.
    pub fn append(&mut self, rows: &[SweepRow]) -> Result<()> {
        for r in rows {
            self.writer.serialize(r)?;
        }
        self.writer.flush().context("cannot write rows.csv")
    }
}

/// Writes `rows` as `dir/rows.csv` in one go (through a temporary file).
pub fn write_rows(dir: &Path, rows: &[SweepRow]) -> Result<()> {
    let tmp = dir.join("rows.csv.tmp");
    let mut w =
        csv::Writer::from_path(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?;
    for r in rows {
        w.serialize(r)?;
    }
    w.flush()?;
    drop(w);
    std::fs::rename(&tmp, dir.join(ROWS))
        .with_context(|| format!("cannot write {}", dir.join(ROWS).display()))
}

/// The rows of `dir/rows.csv`, with the line of any row that does not read.
pub fn read_rows(dir: &Path) -> Result<Vec<SweepRow>> {
    let path = dir.join(ROWS);
    let mut r =
        csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    r.deserialize()
        .enumerate()
        .map(|(i, row)| {
            row.with_context(|| format!("{}: row {} does not read", path.display(), i + 1))
        })
        .collect()
}

pub fn write_summary(dir: &Path, summary: &SweepSummary) -> Result<()> {
    let path = dir.join(SUMMARY);
    let tmp = dir.join("summary.json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(summary)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))
}

pub fn read_summary(dir: &Path) -> Result<SweepSummary> {
    let path = dir.join(SUMMARY);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not a sweep summary", path.display()))
}

/// Creates `dir`; refuses one that holds files (a sweep never mixes its
/// rows with another's).
pub fn create_dir(dir: &Path) -> Result<()> {
    if dir.read_dir().is_ok_and(|mut d| d.next().is_some()) {
        bail!(
            "sweep directory {} is not empty: choose another --out",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}
