//! The per-epoch CSV log of a run (`progress.csv` in the run directory).

use std::fmt::Write as _;

/// Column names of `progress.csv`, in order. Empty cells mean "not measured this epoch".
pub const COLUMNS: [&str; 16] = [
    "epoch",
    "env_steps",
    "episodes",
    "updates",
    "wall_s",
    "test_success",
    "test_return",
    "train_success",
    "train_return",
    "mean_q",
    "critic_loss",
    "actor_loss",
    "bc_loss",
    "q_filter_accept",
    "supervised_loss",
    "test_mean_q",
];

/// One row of `progress.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpochRow {
    /// Epoch, from 0.
    pub epoch: usize,
    /// Environment steps so far, over all workers.
    pub env_steps: u64,
    /// Training episodes so far.
    pub episodes: u64,
    /// Learner updates so far.
    pub updates: u64,
    /// Wall time since the start of training, in seconds. Left out of determinism checks.
    pub wall_s: f64,
    /// `None` ("no data", an empty cell) when the epoch ran no test episode.
    pub test_success: Option<f64>,
    /// Mean return of the test episodes, where the epoch ran any.
    pub test_return: Option<f64>,
    /// Success rate of the epoch's training episodes.
    pub train_success: f64,
    /// Mean return of the epoch's training episodes.
    pub train_return: f64,
    /// Mean Q of the epoch's batches.
    pub mean_q: f64,
    /// Mean critic loss of the epoch's updates.
    pub critic_loss: f64,
    /// Mean actor loss, where the actor was trained.
    pub actor_loss: Option<f64>,
    /// Mean behaviour-cloning loss, with it on.
    pub bc_loss: Option<f64>,
    /// Mean Q-filter acceptance, with it on.
    pub q_filter_accept: Option<f64>,
    /// Mean supervised critic loss, with it on.
    pub supervised_loss: Option<f64>,
    /// Mean Q along the test episodes, where the epoch ran any.
    pub test_mean_q: Option<f64>,
}

fn cell(out: &mut String, v: Option<f64>) {
    if let Some(v) = v {
        write!(out, "{v}").unwrap();
    }
}

impl EpochRow {
    /// The header line (no newline).
    pub fn header() -> String {
        COLUMNS.join(",")
    }

    /// The CSV line (no newline). Floats use Rust's shortest round-trip form, so equal values
    /// give equal text.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        write!(
            s,
            "{},{},{},{},{:.3},",
            self.epoch, self.env_steps, self.episodes, self.updates, self.wall_s
        )
        .unwrap();
        for v in [
            self.test_success,
            self.test_return,
            Some(self.train_success),
            Some(self.train_return),
            Some(self.mean_q),
            Some(self.critic_loss),
            self.actor_loss,
            self.bc_loss,
            self.q_filter_accept,
            self.supervised_loss,
        ] {
            cell(&mut s, v);
            s.push(',');
        }
        cell(&mut s, self.test_mean_q);
        s
    }
}

/// A parsed `progress.csv`: column name → values per epoch (`NaN` for empty cells).
#[derive(Debug, Clone, PartialEq)]
pub struct ProgressTable {
    /// Column names, as in the CSV header.
    pub columns: Vec<String>,
    /// Rows of values; an empty cell reads as NaN.
    pub rows: Vec<Vec<f64>>,
}

impl ProgressTable {
    /// Parses CSV text as written by [`EpochRow::to_csv`] (extra columns are kept).
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut lines = text.lines();
        let header = lines.next().ok_or("empty file")?;
        let columns: Vec<String> = header.split(',').map(str::to_string).collect();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != columns.len() {
                return Err(format!(
                    "line {}: {} cells, header has {}",
                    i + 2,
                    cells.len(),
                    columns.len()
                ));
            }
            let row = cells
                .iter()
                .enumerate()
                .map(|(j, c)| {
                    if c.is_empty() {
                        Ok(f64::NAN)
                    } else {
                        c.parse::<f64>().map_err(|_| {
                            format!(
                                "line {}, column `{}`: `{c}` is not a number",
                                i + 2,
                                columns[j]
                            )
                        })
                    }
                })
                .collect::<Result<Vec<f64>, String>>()?;
            rows.push(row);
        }
        Ok(ProgressTable { columns, rows })
    }

    /// Values of one column, if present.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[j]).collect())
    }
}
