//! The run's metrics log, `metrics.jsonl`: one JSON object per line, metric names
//! namespaced `distill/*`, plus the counters (`round`, `epoch`, `updates`) and, for the
//! loss comparison, which loss a record belongs to.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Appends records to `metrics.jsonl`.
#[derive(Debug)]
pub struct JsonlLog {
    out: BufWriter<File>,
}

impl JsonlLog {
    /// Creates (truncating) `path`.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(JsonlLog {
            out: BufWriter::new(File::create(path)?),
        })
    }

    /// Writes one record: string tags then numeric values (non-finite values are dropped,
    /// JSON has no NaN).
    pub fn record(&mut self, tags: &[(&str, &str)], values: &[(&str, f64)]) -> std::io::Result<()> {
        let mut obj = serde_json::Map::new();
        for (k, v) in tags {
            obj.insert((*k).to_owned(), serde_json::Value::String((*v).to_owned()));
        }
        for (k, v) in values {
            if let Some(n) = serde_json::Number::from_f64(*v) {
                obj.insert((*k).to_owned(), serde_json::Value::Number(n));
            }
        }
        writeln!(self.out, "{}", serde_json::Value::Object(obj))
    }

    /// Flushes to disk.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}
