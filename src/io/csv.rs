//! diagnostics.csv: one row every `diagnostics_every` steps, written by rank 0.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

pub struct CsvWriter {
    out: Option<BufWriter<File>>,
    columns: usize,
}

impl CsvWriter {
    /// Create the file with its header on the root rank; other ranks hold none.
    pub fn create(path: &Path, header: &[String], is_root: bool) -> std::io::Result<Self> {
        if !is_root {
            return Ok(Self {
                out: None,
                columns: header.len(),
            });
        }
        let mut out = BufWriter::new(File::create(path)?);
        writeln!(out, "{}", header.join(","))?;
        Ok(Self {
            out: Some(out),
            columns: header.len(),
        })
    }

    /// Continue the file of a restarted run: keep its header (which must be
    /// `header`) and the rows up to step `through_step` (the checkpoint's;
    /// later rows came from steps the restart repeats), then append. A missing
    /// file is created. The kept part is rewritten through a temporary file.
    pub fn resume(path: &Path, header: &[String], through_step: u64, is_root: bool) -> std::io::Result<Self> {
        if !is_root {
            return Self::create(path, header, false);
        }
        let Ok(text) = std::fs::read_to_string(path) else {
            return Self::create(path, header, true);
        };
        let mut lines = text.lines();
        let joined = header.join(",");
        if lines.next() != Some(joined.as_str()) {
            return Err(std::io::Error::other(
                "its header differs from this run's columns (another scene wrote it)",
            ));
        }
        let mut kept = format!("{joined}\n");
        for line in lines {
            let step = line.split(',').next().and_then(|s| s.parse::<f64>().ok());
            match step {
                Some(s) if s <= through_step as f64 => {
                    kept.push_str(line);
                    kept.push('\n');
                }
                _ => break,
            }
        }
        let tmp = path.with_extension("csv.tmp");
        std::fs::write(&tmp, kept)?;
        std::fs::rename(&tmp, path)?;
        let out = BufWriter::new(std::fs::OpenOptions::new().append(true).open(path)?);
        Ok(Self {
            out: Some(out),
            columns: header.len(),
        })
    }

    /// Append a row. Values are written in Rust's shortest round-trip form,
    /// so the text reads back to the same bits and equal numbers give equal text.
    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        debug_assert_eq!(values.len(), self.columns);
        if let Some(out) = &mut self.out {
            let text: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
            writeln!(out, "{}", text.join(","))?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        if let Some(out) = &mut self.out {
            out.flush()?;
        }
        Ok(())
    }
}

/// diagnostics.csv read back as columns (header name -> values in row
/// order); a cell that is not a number reads as NaN.
pub fn read_columns(path: &Path) -> Result<std::collections::BTreeMap<String, Vec<f64>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot be read: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{}: empty, no header", path.display()))?
        .split(',')
        .collect();
    let mut columns: std::collections::BTreeMap<String, Vec<f64>> =
        header.iter().map(|h| (h.to_string(), Vec::new())).collect();
    for (row, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            return Err(format!(
                "{}: row {} has {} cells, the header {}",
                path.display(),
                row + 1,
                cells.len(),
                header.len()
            ));
        }
        for (name, cell) in header.iter().zip(cells) {
            columns
                .get_mut(*name)
                .expect("a header column")
                .push(cell.parse().unwrap_or(f64::NAN));
        }
    }
    Ok(columns)
}
