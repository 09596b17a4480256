//! Every experiment config the project ships under `configs/` loads: no unknown or ill-typed
//! key, every value in its domain (arm settings included).

use std::path::{Path, PathBuf};

use herd_runner::config::{EnvConfig, TrainConfig};

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            toml_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
}

#[test]
fn every_shipped_config_loads_and_validates() {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut files = Vec::new();
    toml_files(&configs, &mut files);
    files.sort();
    assert!(files.len() >= 20, "{files:?}");
    for file in &files {
        let config = TrainConfig::load(file).unwrap_or_else(|e| panic!("{e}"));
        if let EnvConfig::Arm(arm) = &config.env {
            arm.validate()
                .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        }
        if let Some(demos) = &config.demos {
            assert!(
                demos.file.starts_with("demos"),
                "{}: demo file {} outside demos/",
                file.display(),
                demos.file.display()
            );
        }
    }
}
