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
