//! `docs/config.md`, the reference of every config key, is generated from the config structs
//! and kept current by this test: keys, Rust types and doc comments are read from the struct
//! definitions (`crates/runner/src/config.rs`, `crates/sim/src/config.rs` and the settings of
//! herd-learner and herd-buffers the runner reads with their `serde` feature), defaults from
//! serialising parsed minimal configs, so a new field, a changed default or an edited doc
//! comment makes the test fail until the file is regenerated with
//! `HERD_BLESS=1 cargo test -p herd-runner --test config_reference`.

use std::collections::BTreeMap;
use std::path::Path;

use herd_runner::config::TrainConfig;

const RUNNER_SOURCE: &str = include_str!("../src/config.rs");
const SIM_SOURCE: &str = include_str!("../../sim/src/config.rs");
const TASK_SOURCE: &str = include_str!("../../sim/src/task.rs");
const DDPG_SOURCE: &str = include_str!("../../learner/src/ddpg.rs");
const HER_SOURCE: &str = include_str!("../../buffers/src/her.rs");
const INTEGRATED_SOURCE: &str = include_str!("../../buffers/src/integrated.rs");

/// One field of a struct or enum variant as written in the source.
#[derive(Debug, Clone)]
struct Field {
    name: String,
    ty: String,
    doc: String,
    /// No serde default: the key must be given.
    required: bool,
}

/// The lines of the body of `header` (`pub struct X {`, or `    X {` for an enum variant),
/// up to the closing brace at the header's indentation.
fn body<'a>(source: &'a str, header: &str) -> Vec<&'a str> {
    let lines: Vec<&str> = source.lines().collect();
    // A one-line variant (`    BitFlip { n: usize },`): its doc comment and its fields.
    if let Some(at) = lines
        .iter()
        .position(|l| l.starts_with(header) && l.trim_end().ends_with("},"))
    {
        let first_doc = (0..at)
            .rev()
            .take_while(|&i| lines[i].trim_start().starts_with("///"))
            .last()
            .unwrap_or(at);
        let mut out: Vec<&str> = lines[first_doc..at].to_vec();
        let inner = &lines[at][header.len()..];
        out.extend(
            inner
                .trim_end()
                .trim_end_matches("},")
                .split(", ")
                .map(str::trim),
        );
        return out;
    }
    let start = lines
        .iter()
        .position(|l| l.trim_end() == header)
        .unwrap_or_else(|| panic!("`{header}` not found in the source"));
    let indent = header.len() - header.trim_start().len();
    let close = format!("{}}}", " ".repeat(indent));
    lines[start + 1..]
        .iter()
        .take_while(|l| !l.starts_with(&close))
        .copied()
        .collect()
}

/// The fields of a struct body, each with its doc comment (a field without one shares the
/// previous field's, as `contact_frequency` / `contact_damping_ratio` do) and under the name
/// a `serde(rename = "…")` gives it.
/// `container_default`: the type has `#[serde(default)]`, so every field has a default.
fn fields(lines: &[&str], container_default: bool) -> Vec<Field> {
    let mut out: Vec<Field> = Vec::new();
    let mut doc: Vec<String> = Vec::new();
    let mut has_default = false;
    let mut rename: Option<String> = None;
    for line in lines {
        let t = line.trim();
        if let Some(d) = t.strip_prefix("///") {
            doc.push(d.trim().to_string());
        } else if t.starts_with("#[") {
            has_default |= t.contains("default");
            if let Some((_, rest)) = t.split_once("rename = \"") {
                rename = rest.split_once('"').map(|(name, _)| name.to_string());
            }
        } else if t.starts_with("//") || t.is_empty() {
            continue;
        } else if let Some((name, ty)) = t.trim_start_matches("pub ").split_once(": ") {
            let text = if doc.is_empty() {
                out.last().map_or(String::new(), |f| f.doc.clone())
            } else {
                doc.join(" ")
            };
            let ty = ty.trim_end_matches(',').to_string();
            out.push(Field {
                name: rename.take().unwrap_or_else(|| name.to_string()),
                required: !(container_default || has_default || ty.starts_with("Option<")),
                ty,
                doc: text,
            });
            doc.clear();
            has_default = false;
        }
    }
    out
}

/// The snake_case names of the unit variants of `pub enum name`.
fn variants(source: &str, name: &str) -> Vec<String> {
    body(source, &format!("pub enum {name} {{"))
        .iter()
        .map(|l| l.trim())
        .filter(|t| !t.starts_with("//") && !t.starts_with("#[") && t.ends_with(','))
        .map(|t| {
            let mut snake = String::new();
            for (i, c) in t.trim_end_matches(',').chars().enumerate() {
                if c.is_uppercase() && i > 0 {
                    snake.push('_');
                }
                snake.push(c.to_ascii_lowercase());
            }
            snake
        })
        .collect()
}

/// The TOML type of a Rust field type, with the choices of the enums configs spell as strings.
fn toml_type(ty: &str, enums: &BTreeMap<&str, Vec<String>>) -> String {
    let ty = ty.trim();
    if let Some(inner) = ty.strip_prefix("Option<").and_then(|t| t.strip_suffix('>')) {
        return format!("{} (optional)", toml_type(inner, enums));
    }
    if let Some(inner) = ty.strip_prefix("Vec<").and_then(|t| t.strip_suffix('>')) {
        return format!("array of {}", toml_type(inner, enums));
    }
    if let Some(inner) = ty.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
        let (item, n) = inner.split_once("; ").expect("array type");
        return format!("array of {n} {}", toml_type(item, enums));
    }
    match ty {
        "f32" | "f64" => "float".into(),
        "usize" | "u64" | "u32" => "integer".into(),
        "bool" => "boolean".into(),
        "String" | "PathBuf" => "string".into(),
        other => match enums.get(other) {
            Some(choices) => {
                let quoted: Vec<String> = choices.iter().map(|c| format!("`\"{c}\"`")).collect();
                format!("string: {}", quoted.join(", "))
            }
            None => panic!("no TOML type for `{other}`: add it to toml_type"),
        },
    }
}

/// A section of the reference: its heading, the fields it documents, and the serialised
/// default table its values come from.
struct Section {
    heading: &'static str,
    intro: &'static str,
    fields: Vec<Field>,
    defaults: Option<toml::Table>,
}

fn defaults_of(config: &str, path: &[&str]) -> toml::Table {
    let parsed = TrainConfig::from_toml(config, Path::new("defaults.toml")).unwrap();
    let mut value = toml::Table::try_from(&parsed).unwrap();
    for key in path {
        value = value
            .get(*key)
            .and_then(|v| v.as_table())
            .unwrap_or_else(|| panic!("no table `{key}` in the defaults of {config}"))
            .clone();
    }
    value
}

/// A default as TOML writes it, except that a float of an `f32` field is printed as the
/// shortest decimal that reads back as the same `f32` (`0.15`, not the `f64` widening
/// `0.15000000596046448`), with `.0` kept on whole numbers so it still reads as a float.
fn show_default(value: &toml::Value, is_f32: bool) -> String {
    match value {
        toml::Value::Float(x) if is_f32 && x.is_finite() => {
            let text = (*x as f32).to_string();
            if text.contains(['.', 'e']) {
                text
            } else {
                format!("{text}.0")
            }
        }
        toml::Value::Array(items) => {
            let items: Vec<String> = items.iter().map(|v| show_default(v, is_f32)).collect();
            format!("[{}]", items.join(", "))
        }
        other => other.to_string(),
    }
}

#[test]
fn f32_defaults_print_as_the_shortest_f32() {
    assert_eq!(
        show_default(&toml::Value::Float(0.15f32 as f64), true),
        "0.15"
    );
    assert_eq!(
        show_default(&toml::Value::Float(1e-3f32 as f64), true),
        "0.001"
    );
    assert_eq!(show_default(&toml::Value::Float(1.0), true), "1.0");
    assert_eq!(
        show_default(&toml::Value::Float(0.15f32 as f64), false),
        "0.15000000596046448"
    );
    let pair = toml::Value::Array(vec![
        toml::Value::Float(-0.1f32 as f64),
        toml::Value::Float(0.0),
    ]);
    assert_eq!(show_default(&pair, true), "[-0.1, 0.0]");
}

fn render() -> String {
    let mut enums: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for name in ["ActionMode", "RewardConfig"] {
        enums.insert(name, variants(SIM_SOURCE, name));
    }
    enums.insert("Task", variants(TASK_SOURCE, "Task"));
    for name in ["TargetUpdate", "NoiseKind"] {
        enums.insert(name, variants(RUNNER_SOURCE, name));
    }
    enums.insert("GoalStrategy", variants(HER_SOURCE, "GoalStrategy"));
    let arm = "[env]\nkind = \"arm\"\n[algo]\nkind = \"ddpg\"\n[demos]\nfile = \"d.mcap\"\n\
               [demos.behaviour_cloning]\n[demos.supervised_critic]\n[demos.integrated_replay]\n\
               [demos.generator]\n";
    let dqn = "[env]\nkind = \"bit_flip\"\nn = 8\n[algo]\nkind = \"dqn\"\n";
    let driving = "[env]\nkind = \"driving\"\n[algo]\nkind = \"ddpg\"\n";
    let sim = |name: &str| fields(&body(SIM_SOURCE, &format!("pub struct {name} {{")), true);
    let runner = |name: &str| {
        fields(
            &body(RUNNER_SOURCE, &format!("pub struct {name} {{")),
            false,
        )
    };
    let variant = |name: &str| fields(&body(RUNNER_SOURCE, &format!("    {name} {{")), false);
    // A struct with `#[serde(default)]` (the libraries' settings, the runner's own keys of them).
    let library =
        |source: &str, name: &str| fields(&body(source, &format!("pub struct {name} {{")), true);
    let sections = vec![
        Section {
            heading: "`[env]` with `kind = \"pendulum\"`",
            intro: "Gymnasium's Pendulum-v1 (docs/light-envs.md). No other key.",
            fields: Vec::new(),
            defaults: None,
        },
        Section {
            heading: "`[env]` with `kind = \"bit_flip\"`",
            intro: "Bit flipping (docs/light-envs.md).",
            fields: variant("BitFlip"),
            defaults: Some(defaults_of(dqn, &["env"])),
        },
        Section {
            heading: "`[env]` with `kind = \"driving\"`",
            intro: "The 2-D driving track (docs/zuo.md, docs/light-envs.md).",
            fields: variant("Driving"),
            defaults: Some(defaults_of(driving, &["env"])),
        },
        Section {
            heading: "`[env]` with `kind = \"arm\"`",
            intro: "The simulated arm of herd-sim (`ArmEnvConfig`; docs/fetch-tasks.md). Its \
                    tables follow.",
            fields: sim("ArmEnvConfig"),
            defaults: Some(defaults_of(arm, &["env"])),
        },
        Section {
            heading: "`[env.robot]`",
            intro: "The robot. A relative `urdf` is resolved against the directory of the config \
                    file that names it.",
            fields: sim("RobotConfig"),
            defaults: Some(defaults_of(arm, &["env", "robot"])),
        },
        Section {
            heading: "`[env.physics]`",
            intro: "Physics stepping.",
            fields: sim("PhysicsConfig"),
            defaults: Some(defaults_of(arm, &["env", "physics"])),
        },
        Section {
            heading: "`[env.gains]`",
            intro: "Joint motor gains.",
            fields: sim("GainsConfig"),
            defaults: Some(defaults_of(arm, &["env", "gains"])),
        },
        Section {
            heading: "`[env.objects]`",
            intro: "Table, blocks and puck.",
            fields: sim("ObjectsConfig"),
            defaults: Some(defaults_of(arm, &["env", "objects"])),
        },
        Section {
            heading: "`[env.control]`",
            intro: "The Cartesian controller.",
            fields: sim("ControlConfig"),
            defaults: Some(defaults_of(arm, &["env", "control"])),
        },
        Section {
            heading: "`[algo]` with `kind = \"ddpg\"`",
            intro: "DDPG, optionally TD3 (docs/ddpg-her.md).",
            fields: variant("Ddpg"),
            defaults: Some(defaults_of(arm, &["algo"])),
        },
        Section {
            heading: "`[algo]` with `kind = \"dqn\"`",
            intro: "DQN for discrete actions.",
            fields: variant("Dqn"),
            defaults: Some(defaults_of(dqn, &["algo"])),
        },
        Section {
            heading: "`[her]`",
            intro: "Hindsight relabelling (docs/ddpg-her.md): herd-buffers' `HerConfig`. \
                    `replay_k` is finite, in [0, 1000]; `relabel_only_if_moved` finite, >= 0.",
            fields: library(HER_SOURCE, "HerConfig"),
            defaults: Some(defaults_of(arm, &["her"])),
        },
        Section {
            heading: "`[exploration]`",
            intro: "Exploration during training rollouts.",
            fields: runner("Exploration"),
            defaults: Some(defaults_of(arm, &["exploration"])),
        },
        Section {
            heading: "`[training]`",
            intro: "Epoch, cycle and batch accounting.",
            fields: runner("Training"),
            defaults: Some(defaults_of(arm, &["training"])),
        },
        Section {
            heading: "`[demos]`",
            intro: "Learning from demonstrations (docs/nair.md, docs/zuo.md); absent = pure RL. \
                    Its optional tables follow.",
            fields: runner("DemoSettings"),
            defaults: Some(defaults_of(arm, &["demos"])),
        },
        Section {
            heading: "`[demos.behaviour_cloning]`",
            intro: "Nair et al.'s actor loss (absent = no behaviour cloning): herd-learner's \
                    `BehaviourCloning` and the runner's schedule keys. `lambda1` and `lambda2` \
                    are finite, in [0, 1e6].",
            fields: [
                library(DDPG_SOURCE, "BehaviourCloning"),
                library(RUNNER_SOURCE, "BcSchedule"),
            ]
            .concat(),
            defaults: Some(defaults_of(arm, &["demos", "behaviour_cloning"])),
        },
        Section {
            heading: "`[demos.supervised_critic]`",
            intro: "Zuo et al.'s supervised critic loss (absent = none): herd-learner's \
                    `SupervisedCritic` and the runner's `xi_episodes`. `epsilon`, `margin` and \
                    `lambda` are finite, in [0, 1e6].",
            fields: [
                library(DDPG_SOURCE, "SupervisedCritic"),
                library(RUNNER_SOURCE, "SupervisedSchedule"),
            ]
            .concat(),
            defaults: Some(defaults_of(arm, &["demos", "supervised_critic"])),
        },
        Section {
            heading: "`[demos.generator]`",
            intro: "The scripted demonstrator's settings the demo file is made with (absent = \
                    not checked): `train` generates a missing file with them and refuses an \
                    existing one whose recorded `generator.*` metadata differ. The same as \
                    `cargo xtask gen-demos`' options of those names.",
            fields: runner("DemoGenerator"),
            defaults: Some(defaults_of(arm, &["demos", "generator"])),
        },
        Section {
            heading: "`[demos.integrated_replay]`",
            intro: "Zuo et al.'s integrated replay (absent = none): herd-buffers' \
                    `MixProportions` and the runner's `reward_threshold`. The three fractions \
                    are finite, in [0, 1], and sum to 1.",
            fields: [
                library(INTEGRATED_SOURCE, "MixProportions"),
                library(RUNNER_SOURCE, "GoodThreshold"),
            ]
            .concat(),
            defaults: Some(defaults_of(arm, &["demos", "integrated_replay"])),
        },
    ];
    let tables: BTreeMap<&str, &str> = [
        ("RobotConfig", "`[env.robot]`"),
        ("PhysicsConfig", "`[env.physics]`"),
        ("GainsConfig", "`[env.gains]`"),
        ("ObjectsConfig", "`[env.objects]`"),
        ("ControlConfig", "`[env.control]`"),
        ("BehaviourCloningSettings", "`[demos.behaviour_cloning]`"),
        ("SupervisedCriticSettings", "`[demos.supervised_critic]`"),
        ("IntegratedReplaySettings", "`[demos.integrated_replay]`"),
        ("DemoGenerator", "`[demos.generator]`"),
    ]
    .into();

    let mut out = String::from(
        "# Config reference\n\n\
         <!-- Generated by crates/runner/tests/config_reference.rs from the config structs; do \
         not edit. Regenerate with `HERD_BLESS=1 cargo test -p herd-runner --test \
         config_reference`. -->\n\n\
         An experiment is one TOML file (`configs/*.toml`) with the tables below; unknown keys \
         and ill-typed values are refused with the file and the field named. Every key has a \
         default except those marked required: `kind` of `[env]` and `[algo]`, `n` of bit \
         flipping and the demo `file`.\n\n\
         A file may start with `base = \"other.toml\"` (a path relative to the file): the base \
         is loaded first (it may have a base of its own; a cycle is refused, naming the files), \
         then this file's keys are merged in table by table, a value replacing the base's value \
         of the same key. A preset then states only what differs from its base; a key cannot be \
         removed, so a preset without a table its base has uses another base.\n",
    );
    for section in sections {
        out.push_str(&format!("\n## {}\n\n{}\n", section.heading, section.intro));
        if section.fields.is_empty() {
            continue;
        }
        out.push_str("\n| key | type | default | meaning |\n|---|---|---|---|\n");
        for field in &section.fields {
            let inner = field.ty.trim_start_matches("Option<").trim_end_matches('>');
            let (ty, default) = if let Some(table) = tables.get(inner) {
                (format!("table, see {table}"), "–".to_string())
            } else if field.required {
                (toml_type(&field.ty, &enums), "required".to_string())
            } else {
                let default = section
                    .defaults
                    .as_ref()
                    .and_then(|d| d.get(&field.name))
                    .map_or("unset".to_string(), |v| {
                        format!("`{}`", show_default(v, field.ty.contains("f32")))
                    });
                (toml_type(&field.ty, &enums), default)
            };
            out.push_str(&format!(
                "| `{}` | {} | {} | {} |\n",
                field.name,
                ty,
                default,
                field.doc.replace('|', "\\|")
            ));
        }
    }
    out
}

#[test]
fn config_reference_is_current() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/config.md"));
    let generated = render();
    if std::env::var_os("HERD_BLESS").is_some() {
        std::fs::write(path, &generated).unwrap();
        return;
    }
    let current = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        current == generated,
        "docs/config.md is out of date with the config structs; regenerate it with \
         `HERD_BLESS=1 cargo test -p herd-runner --test config_reference`"
    );
}

#[test]
fn every_key_of_a_resolved_config_is_documented() {
    // A config with every optional table, serialised: each of its keys has a row.
    let text = render();
    let arm = "[env]\nkind = \"arm\"\n[algo]\nkind = \"ddpg\"\n[demos]\nfile = \"d.mcap\"\n\
               [demos.behaviour_cloning]\n[demos.supervised_critic]\n[demos.integrated_replay]\n\
               [demos.generator]\n";
    fn keys(table: &toml::Table, out: &mut Vec<String>) {
        for (key, value) in table {
            match value {
                toml::Value::Table(inner) => keys(inner, out),
                _ => out.push(key.clone()),
            }
        }
    }
    let mut all = Vec::new();
    keys(&defaults_of(arm, &[]), &mut all);
    assert!(all.len() > 60, "{all:?}");
    for key in all.iter().filter(|k| *k != "kind") {
        assert!(
            text.contains(&format!("| `{key}` |")),
            "key `{key}` has no row"
        );
    }
}
