//! Metrics logs: [`JsonlLog`], the one JSON Lines writer (a training run's and a
//! distillation's `metrics.jsonl`), and [`MetricsLog`], a training run's logs: its
//! `metrics.jsonl` (every record, namespaced keys) plus `train.csv` and `eval.csv` (fixed
//! columns, for plotting).

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// A JSON Lines file: one JSON object per record, keys sorted as `serde_json` sorts them.
#[derive(Debug)]
pub struct JsonlLog<W: Write = BufWriter<File>> {
    out: W,
}

impl JsonlLog {
    /// Creates (truncating) `path`, buffered.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(JsonlLog::new(BufWriter::new(File::create(path)?)))
    }
}

impl<W: Write> JsonlLog<W> {
    /// Records go to `out`.
    pub fn new(out: W) -> Self {
        JsonlLog { out }
    }

    /// Writes one record of string tags and numeric values.
    pub fn record(&mut self, tags: &[(&str, &str)], values: &[(&str, f64)]) -> std::io::Result<()> {
        self.record_counted(tags, &[], values)
    }

    /// Writes one record: string tags, integer counters (written as integers: `"env_steps":
    /// 400`, not `400.0`), then numeric values; non-finite values are dropped, JSON has no NaN.
    pub fn record_counted(
        &mut self,
        tags: &[(&str, &str)],
        counters: &[(&str, u64)],
        values: &[(&str, f64)],
    ) -> std::io::Result<()> {
        let mut obj = serde_json::Map::new();
        for (k, v) in tags {
            obj.insert((*k).to_owned(), serde_json::Value::String((*v).to_owned()));
        }
        for (k, v) in counters {
            obj.insert((*k).to_owned(), (*v).into());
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

/// Columns of `train.csv` (after `env_steps,episodes,updates`).
pub const TRAIN_KEYS: [&str; 8] = [
    "train/epsilon",
    "train/return",
    "train/episode_steps",
    "train/success",
    "loss/td",
    "train/grad_norm",
    "train/q_taken",
    "train/target",
];

/// Columns of `eval.csv` (after `env_steps,episodes,updates`).
pub const EVAL_KEYS: [&str; 9] = [
    "eval/success",
    "eval/success_lo",
    "eval/success_hi",
    "eval/uav_uav_safe",
    "eval/uav_obstacle_safe",
    "eval/episode_success",
    "eval/arrived",
    "eval/timeout",
    "eval/mean_min_separation_m",
];

/// Appends metric records to a run directory.
#[derive(Debug)]
pub struct MetricsLog {
    jsonl: JsonlLog<File>,
    train_csv: File,
    eval_csv: File,
}

/// Which kind of record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordKind {
    /// One training episode (and the updates after it).
    Train,
    /// One greedy evaluation.
    Eval,
}

impl MetricsLog {
    /// Opens (creating) the logs in `dir`. When `keep_up_to_env_steps` is given (a resume),
    /// records beyond that step count, written after the checkpoint by the interrupted run,
    /// are dropped first so the logs match the resumed state.
    pub fn open(dir: &Path, keep_up_to_env_steps: Option<u64>) -> std::io::Result<Self> {
        let jsonl_path = dir.join("metrics.jsonl");
        let train_path = dir.join("train.csv");
        let eval_path = dir.join("eval.csv");
        if let Some(limit) = keep_up_to_env_steps {
            truncate_after(&jsonl_path, limit, |line| {
                serde_json::from_str::<serde_json::Value>(line)
                    .ok()
                    .and_then(|v| v.get("env_steps").and_then(|s| s.as_u64()))
            })?;
            for p in [&train_path, &eval_path] {
                truncate_after(p, limit, |line| line.split(',').next()?.parse().ok())?;
            }
        } else {
            for p in [&jsonl_path, &train_path, &eval_path] {
                let _ = std::fs::remove_file(p);
            }
        }
        let open = |p: &PathBuf| OpenOptions::new().create(true).append(true).open(p);
        let mut train_csv = open(&train_path)?;
        let mut eval_csv = open(&eval_path)?;
        if train_csv.metadata()?.len() == 0 {
            writeln!(
                train_csv,
                "env_steps,episodes,updates,{}",
                TRAIN_KEYS.join(",")
            )?;
        }
        if eval_csv.metadata()?.len() == 0 {
            writeln!(
                eval_csv,
                "env_steps,episodes,updates,{}",
                EVAL_KEYS.join(",")
            )?;
        }
        Ok(MetricsLog {
            jsonl: JsonlLog::new(open(&jsonl_path)?),
            train_csv,
            eval_csv,
        })
    }

    /// Writes one record: counters plus `(key, value)` pairs (missing CSV columns empty).
    pub fn record(
        &mut self,
        kind: RecordKind,
        counters: (u64, u64, u64),
        values: &[(&str, f64)],
    ) -> std::io::Result<()> {
        let (env_steps, episodes, updates) = counters;
        self.jsonl.record_counted(
            &[],
            &[
                ("env_steps", env_steps),
                ("episodes", episodes),
                ("updates", updates),
            ],
            values,
        )?;
        let (keys, csv): (&[&str], &mut File) = match kind {
            RecordKind::Train => (&TRAIN_KEYS, &mut self.train_csv),
            RecordKind::Eval => (&EVAL_KEYS, &mut self.eval_csv),
        };
        let mut line = format!("{env_steps},{episodes},{updates}");
        for key in keys {
            line.push(',');
            if let Some((_, v)) = values.iter().find(|(k, _)| k == key) {
                line += &format!("{v}");
            }
        }
        writeln!(csv, "{line}")
    }

    /// Flushes every file.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.jsonl.flush()?;
        self.train_csv.flush()?;
        self.eval_csv.flush()
    }
}

/// Rewrites `path` keeping the lines whose step (as `step_of` reads it) is ≤ `limit`, and
/// lines without one (headers).
fn truncate_after(
    path: &Path,
    limit: u64,
    step_of: impl Fn(&str) -> Option<u64>,
) -> std::io::Result<()> {
    let Ok(f) = File::open(path) else {
        return Ok(());
    };
    let mut kept = String::new();
    for line in BufReader::new(f).lines() {
        let line = line?;
        if step_of(&line).is_none_or(|s| s <= limit) {
            kept += &line;
            kept.push('\n');
        }
    }
    std::fs::write(path, kept)
}
