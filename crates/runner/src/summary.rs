//! Groups of runs and the figures a report quotes from them (`cargo xtask table`, and the
//! groups of `cargo xtask plot`).
//!
//! A group is a directory: either one run (it holds `progress.csv`) or a directory of runs
//! (its subdirectories holding `progress.csv`, e.g. one per seed: `runs/pick_place/s1`, `s2`,
//! …), taken in name order. For each group the table gives, over its runs, the metric at fixed
//! epochs (median, mean, sample standard deviation, min–max) and the first epoch at which each run
//! reached a threshold, with the wall time it took (median over the runs that got there).

use std::path::{Path, PathBuf};

use crate::RunError;
use crate::log::ProgressTable;

/// One group of runs: its label (the directory's name unless given) and each run's table.
#[derive(Debug, Clone)]
pub struct RunGroup {
    /// The group's legend text (the config name).
    pub label: String,
    /// The run directories of the group, one per seed.
    pub dirs: Vec<PathBuf>,
    /// Their progress tables, in the order of `dirs`.
    pub runs: Vec<ProgressTable>,
}

fn read_table(dir: &Path) -> Result<ProgressTable, RunError> {
    let path = dir.join("progress.csv");
    let text = std::fs::read_to_string(&path).map_err(|source| RunError::Io {
        path: path.clone(),
        action: "reading",
        source,
    })?;
    ProgressTable::parse(&text).map_err(|message| RunError::RunFiles { path, message })
}

impl RunGroup {
    /// Loads `spec`: `label=dir[,dir…]` (each dir a run or a directory of runs) or a bare
    /// directory labelled by its name.
    pub fn load(spec: &str) -> Result<Self, RunError> {
        let (label, dirs) = match spec.split_once('=') {
            Some((label, dirs)) => (label.to_string(), dirs.to_string()),
            None => {
                let name = Path::new(spec.trim_end_matches('/'))
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| spec.to_string());
                (name, spec.to_string())
            }
        };
        let mut group = RunGroup {
            label,
            dirs: Vec::new(),
            runs: Vec::new(),
        };
        for dir in dirs.split(',').filter(|d| !d.is_empty()) {
            let dir = PathBuf::from(dir);
            if dir.join("progress.csv").is_file() {
                group.runs.push(read_table(&dir)?);
                group.dirs.push(dir);
                continue;
            }
            let entries = std::fs::read_dir(&dir).map_err(|source| RunError::Io {
                path: dir.clone(),
                action: "listing it (expected a run directory or a directory of runs)",
                source,
            })?;
            let mut subdirs: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.join("progress.csv").is_file())
                .collect();
            subdirs.sort();
            if subdirs.is_empty() {
                return Err(RunError::RunFiles {
                    path: dir,
                    message: "no progress.csv here or in any subdirectory".into(),
                });
            }
            for sub in subdirs {
                group.runs.push(read_table(&sub)?);
                group.dirs.push(sub);
            }
        }
        Ok(group)
    }

    /// `metric` at `epoch` for every run that logged a finite value there.
    pub fn at_epoch(&self, metric: &str, epoch: usize) -> Result<Vec<f64>, RunError> {
        let mut values = Vec::new();
        for (dir, table) in self.dirs.iter().zip(&self.runs) {
            let (epochs, metric_values) = columns(dir, table, metric)?;
            if let Some(i) = epochs.iter().position(|e| *e == epoch as f64)
                && metric_values[i].is_finite()
            {
                values.push(metric_values[i]);
            }
        }
        Ok(values)
    }

    /// For every run, the first `(epoch, wall_s)` at which `metric ≥ threshold`, or `None`.
    pub fn first_reaching(
        &self,
        metric: &str,
        threshold: f64,
    ) -> Result<Vec<Option<(usize, f64)>>, RunError> {
        let mut out = Vec::new();
        for (dir, table) in self.dirs.iter().zip(&self.runs) {
            let (epochs, values) = columns(dir, table, metric)?;
            let (_, wall) = columns(dir, table, "wall_s")?;
            out.push(
                values
                    .iter()
                    .position(|v| *v >= threshold)
                    .map(|i| (epochs[i] as usize, wall[i])),
            );
        }
        Ok(out)
    }
}

fn columns(
    dir: &Path,
    table: &ProgressTable,
    metric: &str,
) -> Result<(Vec<f64>, Vec<f64>), RunError> {
    let missing = |name: &str| RunError::RunFiles {
        path: dir.join("progress.csv"),
        message: format!("no column `{name}`"),
    };
    let epochs = table.column("epoch").ok_or_else(|| missing("epoch"))?;
    let values = table.column(metric).ok_or_else(|| missing(metric))?;
    Ok((epochs, values))
}

/// Mean, sample standard deviation (0 for one value), min and max.
pub fn spread(values: &[f64]) -> Option<(f64, f64, f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((mean, var.sqrt(), min, max))
}

/// The median (mean of the two middle values for an even count).
pub fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    })
}

/// A Markdown table: one row per group with `metric` at each of `epochs` (median / mean ± std
/// and min–max over the group's runs, `n` = runs that reached that epoch) and, with `threshold`,
/// the first epoch each run reached it and the median wall time to get there.
pub fn markdown_table(
    groups: &[RunGroup],
    metric: &str,
    epochs: &[usize],
    threshold: Option<f64>,
) -> Result<String, RunError> {
    let mut header = vec!["group".to_string(), "runs".to_string()];
    header.extend(
        epochs
            .iter()
            .map(|e| format!("{metric} @ epoch {e}: median / mean ± std (min–max)")),
    );
    if let Some(t) = threshold {
        header.push(format!("first epoch ≥ {t} (per run)"));
        header.push(format!("median wall to ≥ {t}"));
    }
    let mut out = format!("| {} |\n", header.join(" | "));
    out += &format!("|{}\n", "---|".repeat(header.len()));
    for g in groups {
        let mut row = vec![g.label.clone(), g.runs.len().to_string()];
        for &e in epochs {
            let values = g.at_epoch(metric, e)?;
            row.push(match (median(&values), spread(&values)) {
                (Some(med), Some((mean, std, min, max))) => format!(
                    "{med:.2} / {mean:.2} ± {std:.2} ({min:.2}–{max:.2}, n={})",
                    values.len()
                ),
                _ => "–".into(),
            });
        }
        if let Some(t) = threshold {
            let reached = g.first_reaching(metric, t)?;
            let per_run: Vec<String> = reached
                .iter()
                .map(|r| r.map_or("never".into(), |(e, _)| e.to_string()))
                .collect();
            row.push(per_run.join(", "));
            let walls: Vec<f64> = reached.iter().flatten().map(|(_, w)| *w).collect();
            row.push(match median(&walls) {
                Some(w) if walls.len() == reached.len() => format!("{w:.0} s"),
                Some(w) => format!("{w:.0} s ({} of {} runs)", walls.len(), reached.len()),
                None => "–".into(),
            });
        }
        out += &format!("| {} |\n", row.join(" | "));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_run(dir: &Path, success: &[f64]) {
        std::fs::create_dir_all(dir).unwrap();
        let mut text = String::from("epoch,wall_s,test_success\n");
        for (e, s) in success.iter().enumerate() {
            text += &format!("{e},{},{s}\n", 10.0 * (e + 1) as f64);
        }
        std::fs::write(dir.join("progress.csv"), text).unwrap();
    }

    #[test]
    fn a_directory_of_seeds_is_one_group_and_the_table_quotes_spread_and_first_epochs() {
        let root = tempfile::tempdir().unwrap();
        let group_dir = root.path().join("pick_place");
        write_run(&group_dir.join("s1"), &[0.0, 0.5, 0.95]);
        write_run(&group_dir.join("s2"), &[0.1, 0.9, 1.0]);
        write_run(&group_dir.join("s3"), &[0.0, 0.2]);
        let group = RunGroup::load(group_dir.to_str().unwrap()).unwrap();
        assert_eq!(group.label, "pick_place");
        assert_eq!(group.runs.len(), 3);
        assert_eq!(group.at_epoch("test_success", 2).unwrap(), vec![0.95, 1.0]);
        assert_eq!(
            group.first_reaching("test_success", 0.9).unwrap(),
            vec![Some((2, 30.0)), Some((1, 20.0)), None]
        );
        let table = markdown_table(&[group], "test_success", &[1], Some(0.9)).unwrap();
        let row = table.lines().nth(2).unwrap();
        assert!(row.contains("0.50 / 0.53 ± 0.35 (0.20–0.90, n=3)"), "{row}");
        assert!(row.contains("2, 1, never"), "{row}");
        assert!(row.contains("25 s (2 of 3 runs)"), "{row}");

        let labelled = RunGroup::load(&format!(
            "demos={},{}",
            group_dir.join("s1").display(),
            group_dir.join("s2").display()
        ))
        .unwrap();
        assert_eq!((labelled.label.as_str(), labelled.runs.len()), ("demos", 2));
        let err = RunGroup::load(root.path().join("nothing").to_str().unwrap()).unwrap_err();
        assert!(err.to_string().contains("nothing"), "{err}");
    }

    #[test]
    fn spread_and_median() {
        assert_eq!(spread(&[]), None);
        let (mean, std, min, max) = spread(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!((mean, min, max), (2.0, 1.0, 3.0));
        assert!((std - 1.0).abs() < 1e-12);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
    }
}
