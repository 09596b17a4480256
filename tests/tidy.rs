//! Tidy: the workspace's architecture, kept true by a plain test (after rust-analyzer's
//! `xtask/src/tidy.rs`).
//!
//! It reads every workspace member's `Cargo.toml` (members as the root `Cargo.toml` lists them,
//! `crates/*` expanded) and `ARCHITECTURE.md`, and fails when
//!
//! * **headers** — a member's crate root (`lib.rs`, or `main.rs` for a binary) does not open
//!   with a `//!` block of at least [`MIN_HEADER_LINES`] lines that says what the crate owns,
//!   what it must not depend on and its limitations (ARCHITECTURE.md);
//! * **sections** — a member has no heading in `ARCHITECTURE.md` naming its package, or a
//!   heading names a `herd-*` package that is not a member without saying `(planned)`;
//! * **graph** — the dependency edges between our packages differ from the graph declared in
//!   `ARCHITECTURE.md`, either way (an edge missing from the document, or a declared edge that
//!   does not exist), or the declared graph has a cycle. Two fenced blocks are read:
//!   ```` ```dependency-graph ```` holds `[dependencies]` and `[build-dependencies]` (all
//!   targets), one line per member (`herd-sim -> herd-core, herd-kinematics`, or
//!   `herd-core -> (none)`); ```` ```dev-dependency-graph ```` holds the edges that exist only
//!   as `[dev-dependencies]`, lines only for members that have some. The cycle check runs on
//!   both kinds together: a dev-dependency back up the graph is refused too;
//! * **invariants** — the dependency rules of ARCHITECTURE.md are broken: see
//!   [`NO_HERD_DEPS`], [`CORE_ALLOWED`], [`NEVER_DEPENDS`], [`TOP_LEVEL`] (checked on normal
//!   and dev dependencies) and [`RESTRICTED`] (checked on normal dependencies only: tests may parse
//!   TOML or use `tempfile`, shipped library code may not).
//!
//! * **citations** — a file of the repository (`*.rs`, `*.toml`, `*.md`, outside `target/`)
//!   names a `*.md` document that does not exist (relative to the repository root or to the
//!   citing file), or cites one of the documents that live outside the repository
//!   ([`OUTSIDE_DOCUMENTS`]): every fact the code relies on is cited to a paper, a public
//!   source or a file under `docs/`;
//! * **module headers** — a non-test module of a member (`src/**/*.rs`) does not open with a
//!   `//!` line saying what it holds.
//!
//! The checker functions are pure (text in, messages out) and are unit-tested below on small
//! synthetic inputs, so each check can be seen to fail.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Package name → the package names it depends on.
type Graph = BTreeMap<String, BTreeSet<String>>;

/// Fewest non-blank `//!` lines a crate root must open with.
const MIN_HEADER_LINES: usize = 3;

/// What a crate header must mention (case-insensitive substring, and what it stands for).
const HEADER_TOPICS: [(&str, &str); 3] = [
    ("owns", "what the crate owns"),
    ("depend", "what it must (not) depend on"),
    ("limitation", "its known limitations"),
];

/// Packages that depend on no herd package at all (normal and dev dependencies).
const NO_HERD_DEPS: [&str; 2] = ["herd-core", "herd-kinematics"];

/// The only normal dependencies `herd-core` may have: it stays light, everyone builds on it.
const CORE_ALLOWED: [&str; 1] = ["thiserror"];

/// `(package, packages it must never depend on)`, normal and dev dependencies.
const NEVER_DEPENDS: [(&str, &[&str]); 2] = [
    ("herd-buffers", &["herd-sim", "herd-envs"]),
    ("herd-learner", &["herd-sim", "herd-envs"]),
];

/// Packages nothing may depend on: the command line and the workspace tests sit at the top.
const TOP_LEVEL: [&str; 2] = ["xtask", "herd-workspace-tests"];

/// `(external crate, the only packages that may list it in [dependencies])`. File and config
/// formats, plots and progress bars belong to the runner and the command line (the simulator
/// may draw its still renders with plotters, the demonstrator may show a progress bar); MCAP and
/// `.npz` belong to `herd-record` (the one exception, it owns the demo file format);
/// `anyhow` and `clap` belong to the command line.
const RESTRICTED: [(&str, &[&str]); 9] = [
    ("toml", &["herd-runner", "xtask"]),
    ("safetensors", &["herd-runner", "xtask"]),
    ("plotters", &["herd-runner", "herd-sim", "xtask"]),
    ("indicatif", &["herd-demos", "herd-runner", "xtask"]),
    ("mcap", &["herd-record"]),
    ("npyz", &["herd-record"]),
    ("zip", &["herd-record"]),
    ("anyhow", &["xtask"]),
    ("clap", &["xtask"]),
];

/// Names of documents outside the repository that no file may cite (the checker builds the
/// strings at run time, so that this file does not cite them either).
const OUTSIDE_DOCUMENTS: [&[&str]; 3] = [
    &["REFERENCE", ".md"],
    &["STYLE", ".md"],
    &["shared/", "seeds"],
];

/// Directories the citation check does not read: build output, version control, and the
/// downstream crate's own build output.
const SKIPPED_DIRS: [&str; 3] = ["target", ".git", "runs"];

/// Info strings of the two fenced graph blocks in `ARCHITECTURE.md`.
const GRAPH_BLOCK: &str = "dependency-graph";
const DEV_GRAPH_BLOCK: &str = "dev-dependency-graph";

// ---------------------------------------------------------------------------------------
// Reading the workspace
// ---------------------------------------------------------------------------------------

/// What tidy needs of one package manifest.
#[derive(Debug, Clone, PartialEq, Default)]
struct Manifest {
    /// `package.name`.
    name: String,
    /// Package names of `[dependencies]` and `[build-dependencies]`, every target.
    deps: BTreeSet<String>,
    /// Package names of `[dev-dependencies]`, every target.
    dev_deps: BTreeSet<String>,
    /// `[lib] path`, if set.
    lib_path: Option<String>,
    /// `path`s of `[[bin]]` targets.
    bin_paths: Vec<String>,
}

/// A workspace member: its manifest and where it lives (relative to the workspace root).
#[derive(Debug, Clone)]
struct Member {
    dir: PathBuf,
    manifest: Manifest,
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn read(root: &Path, rel: &Path) -> String {
    let path = root.join(rel);
    fs::read_to_string(&path).unwrap_or_else(|e| panic!("tidy: reading {}: {e}", path.display()))
}

/// Member directories of the root manifest, relative to the root; `dir/*` entries expand to
/// the sub-directories holding a `Cargo.toml`, sorted.
fn workspace_member_dirs(root: &Path) -> Vec<PathBuf> {
    let text = read(root, Path::new("Cargo.toml"));
    let value: toml::Table = toml::from_str(&text).expect("tidy: root Cargo.toml parses");
    let members = value
        .get("workspace")
        .and_then(|w| w.get("members"))
        .and_then(|m| m.as_array())
        .expect("tidy: root Cargo.toml has workspace.members");
    let mut dirs = Vec::new();
    for entry in members {
        let entry = entry
            .as_str()
            .expect("tidy: workspace.members holds strings");
        if let Some(parent) = entry.strip_suffix("/*") {
            let mut found: Vec<PathBuf> = fs::read_dir(root.join(parent))
                .unwrap_or_else(|e| panic!("tidy: listing {parent}: {e}"))
                .filter_map(|d| d.ok())
                .filter(|d| d.path().join("Cargo.toml").is_file())
                .map(|d| Path::new(parent).join(d.file_name()))
                .collect();
            found.sort();
            dirs.extend(found);
        } else {
            assert!(
                !entry.contains('*'),
                "tidy: unsupported member glob `{entry}`"
            );
            dirs.push(PathBuf::from(entry));
        }
    }
    dirs
}

fn workspace_members() -> (PathBuf, Vec<Member>) {
    let root = workspace_root();
    let members = workspace_member_dirs(&root)
        .into_iter()
        .map(|dir| {
            let label = dir.join("Cargo.toml");
            let text = read(&root, &label);
            let manifest = parse_manifest(&text, &label.display().to_string())
                .unwrap_or_else(|e| panic!("tidy: {e}"));
            Member { dir, manifest }
        })
        .collect();
    (root, members)
}

/// Package names of one dependency table (`key = ...`, or `key = { package = "name" }`).
fn dependency_names(table: Option<&toml::Value>, out: &mut BTreeSet<String>) {
    let Some(table) = table.and_then(|t| t.as_table()) else {
        return;
    };
    for (key, spec) in table {
        let name = spec.get("package").and_then(|p| p.as_str()).unwrap_or(key);
        out.insert(name.to_string());
    }
}

/// Parses the parts of a package manifest tidy checks. `label` names the file in errors.
fn parse_manifest(text: &str, label: &str) -> Result<Manifest, String> {
    let value: toml::Table = toml::from_str(text).map_err(|e| format!("{label}: {e}"))?;
    let name = value
        .get("package")
        .and_then(|p| p.get("name"))
        .and_then(|n| n.as_str())
        .ok_or_else(|| format!("{label}: no package.name"))?
        .to_string();
    let mut manifest = Manifest {
        name,
        ..Manifest::default()
    };
    let mut tables = vec![&value];
    if let Some(targets) = value.get("target").and_then(|t| t.as_table()) {
        tables.extend(targets.values().filter_map(|t| t.as_table()));
    }
    for table in tables {
        dependency_names(table.get("dependencies"), &mut manifest.deps);
        dependency_names(table.get("build-dependencies"), &mut manifest.deps);
        dependency_names(table.get("dev-dependencies"), &mut manifest.dev_deps);
    }
    manifest.lib_path = value
        .get("lib")
        .and_then(|l| l.get("path"))
        .and_then(|p| p.as_str())
        .map(str::to_string);
    if let Some(bins) = value.get("bin").and_then(|b| b.as_array()) {
        manifest.bin_paths = bins
            .iter()
            .filter_map(|b| b.get("path").and_then(|p| p.as_str()))
            .map(str::to_string)
            .collect();
    }
    Ok(manifest)
}

/// The crate root whose header is checked: the library if there is one, else the binary.
fn crate_root(root: &Path, member: &Member) -> Option<PathBuf> {
    let m = &member.manifest;
    let candidates = m
        .lib_path
        .iter()
        .cloned()
        .chain(["src/lib.rs".to_string(), "src/main.rs".to_string()])
        .chain(m.bin_paths.iter().cloned());
    candidates
        .map(|c| member.dir.join(c))
        .find(|p| root.join(p).is_file())
}

/// The actual graph between members: normal (with build) edges and dev-only edges.
fn actual_graphs(members: &[Member]) -> (Graph, Graph) {
    let ours: BTreeSet<&str> = members.iter().map(|m| m.manifest.name.as_str()).collect();
    let mut normal = Graph::new();
    let mut dev = Graph::new();
    for member in members {
        let m = &member.manifest;
        let own = |deps: &BTreeSet<String>| -> BTreeSet<String> {
            deps.iter()
                .filter(|d| ours.contains(d.as_str()))
                .cloned()
                .collect()
        };
        let deps = own(&m.deps);
        let dev_only: BTreeSet<String> = own(&m.dev_deps).difference(&deps).cloned().collect();
        normal.insert(m.name.clone(), deps);
        if !dev_only.is_empty() {
            dev.insert(m.name.clone(), dev_only);
        }
    }
    (normal, dev)
}

// ---------------------------------------------------------------------------------------
// Checkers: text in, messages out
// ---------------------------------------------------------------------------------------

/// Checks that `text` (a crate root, named `label`) opens with a `//!` header of at least
/// [`MIN_HEADER_LINES`] non-blank lines mentioning every one of [`HEADER_TOPICS`].
fn check_header(label: &str, text: &str) -> Vec<String> {
    let header: Vec<&str> = text
        .lines()
        .take_while(|l| l.trim_start().starts_with("//!"))
        .map(|l| l.trim_start().trim_start_matches("//!").trim())
        .collect();
    if header.is_empty() {
        return vec![format!(
            "{label}: does not open with a `//!` header (what the crate owns, its main types, \
             what it must not depend on, its limitations)"
        )];
    }
    let mut problems = Vec::new();
    let lines = header.iter().filter(|l| !l.is_empty()).count();
    if lines < MIN_HEADER_LINES {
        problems.push(format!(
            "{label}: `//!` header has {lines} non-blank line(s), expected at least {MIN_HEADER_LINES}"
        ));
    }
    let joined = header.join(" ").to_lowercase();
    for (word, meaning) in HEADER_TOPICS {
        if !joined.contains(word) {
            problems.push(format!(
                "{label}: `//!` header does not state {meaning} (no `{word}` in it)"
            ));
        }
    }
    problems
}

/// Heading lines of a Markdown text, fenced code blocks left out.
fn headings(markdown: &str) -> Vec<&str> {
    let mut in_fence = false;
    let mut out = Vec::new();
    for line in markdown.lines() {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
        } else if !in_fence && line.starts_with('#') {
            out.push(line);
        }
    }
    out
}

fn is_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '-' || c == '_'
}

/// Whether `text` contains `name` as a whole package name (not as part of a longer one).
fn mentions(text: &str, name: &str) -> bool {
    text.match_indices(name).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + name.len()..].chars().next();
        !before.is_some_and(is_name_char) && !after.is_some_and(is_name_char)
    })
}

/// Checks that every package has a heading in the architecture document, and that headings
/// naming a `herd-*` package that is not a member say `(planned)`.
fn check_sections(architecture: &str, packages: &[&str]) -> Vec<String> {
    let heads = headings(architecture);
    let mut problems = Vec::new();
    for package in packages {
        if !heads.iter().any(|h| mentions(h, package)) {
            problems.push(format!(
                "ARCHITECTURE.md: no section for `{package}` (add a heading that names it to the Code Map)"
            ));
        }
    }
    for head in &heads {
        for (i, _) in head.match_indices("herd-") {
            let name: String = head[i..].chars().take_while(|&c| is_name_char(c)).collect();
            if !packages.contains(&name.as_str()) && !head.contains("(planned)") {
                problems.push(format!(
                    "ARCHITECTURE.md: heading `{head}` names `{name}`, which is not a workspace \
                     member (mark the heading `(planned)` or remove the section)"
                ));
            }
        }
    }
    problems
}

/// The lines of the fenced block whose info string is exactly `info`, with their line
/// numbers (1-based); `None` if there is no such block.
fn fenced_block<'a>(markdown: &'a str, info: &str) -> Option<Vec<(usize, &'a str)>> {
    let mut lines = markdown.lines().enumerate();
    lines.find(|(_, l)| l.trim().strip_prefix("```") == Some(info))?;
    Some(
        lines
            .take_while(|(_, l)| !l.trim_start().starts_with("```"))
            .map(|(i, l)| (i + 1, l))
            .collect(),
    )
}

/// Parses a graph block: `name -> a, b` or `name -> (none)` per line, blank lines and `#`
/// comments skipped. `every` lists the packages that must each have a line (empty: none
/// required); a line for a package outside `known` is an error.
fn parse_graph(
    markdown: &str,
    info: &str,
    known: &[&str],
    every: &[&str],
) -> Result<Graph, Vec<String>> {
    let Some(lines) = fenced_block(markdown, info) else {
        return Err(vec![format!(
            "ARCHITECTURE.md: no fenced ```{info} block declaring the dependency graph"
        )]);
    };
    let mut graph = Graph::new();
    let mut problems = Vec::new();
    for (number, line) in lines {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let at = format!("ARCHITECTURE.md:{number} ({info})");
        let Some((from, to)) = line.split_once("->") else {
            problems.push(format!(
                "{at}: expected `package -> dep, dep`, found `{line}`"
            ));
            continue;
        };
        let from = from.trim().to_string();
        let to = to.trim();
        let deps: BTreeSet<String> = if to == "(none)" {
            BTreeSet::new()
        } else {
            to.split(',').map(|d| d.trim().to_string()).collect()
        };
        for name in std::iter::once(&from).chain(&deps) {
            if name.is_empty() || !name.chars().all(is_name_char) {
                problems.push(format!("{at}: `{name}` is not a package name"));
            } else if !known.contains(&name.as_str()) {
                problems.push(format!("{at}: `{name}` is not a workspace member"));
            }
        }
        if graph.insert(from.clone(), deps).is_some() {
            problems.push(format!("{at}: `{from}` has a second line"));
        }
    }
    for package in every {
        if !graph.contains_key(*package) {
            problems.push(format!(
                "ARCHITECTURE.md ({info}): no line for `{package}` (write `{package} -> (none)` if it has no herd dependency)"
            ));
        }
    }
    if problems.is_empty() {
        Ok(graph)
    } else {
        Err(problems)
    }
}

/// Compares a declared graph with the actual one, both ways. `kind` names the dependency
/// kind in the messages.
fn check_edges(declared: &Graph, actual: &Graph, kind: &str) -> Vec<String> {
    let edges = |g: &Graph| -> BTreeSet<(String, String)> {
        g.iter()
            .flat_map(|(from, tos)| tos.iter().map(move |to| (from.clone(), to.clone())))
            .collect()
    };
    let (declared, actual) = (edges(declared), edges(actual));
    let mut problems: Vec<String> = actual
        .difference(&declared)
        .map(|(from, to)| {
            format!(
                "{from} -> {to}: a {kind} edge in {from}'s Cargo.toml that ARCHITECTURE.md does \
                 not declare (add it to the graph block if it is meant, with a Code Map note)"
            )
        })
        .collect();
    problems.extend(declared.difference(&actual).map(|(from, to)| {
        format!(
            "{from} -> {to}: ARCHITECTURE.md declares a {kind} edge that {from}'s Cargo.toml \
             does not have (remove it from the graph block)"
        )
    }));
    problems
}

/// A cycle of `graph` as a path `a -> b -> … -> a`, if there is one. Deterministic: nodes
/// are visited in name order.
fn find_cycle(graph: &Graph) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        Active,
        Done,
    }
    fn visit(
        node: &str,
        graph: &Graph,
        marks: &mut BTreeMap<String, Mark>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match marks.get(node) {
            Some(Mark::Done) => return None,
            Some(Mark::Active) => {
                let start = path
                    .iter()
                    .position(|p| p == node)
                    .expect("active node is on the path");
                let mut cycle = path[start..].to_vec();
                cycle.push(node.to_string());
                return Some(cycle);
            }
            None => {}
        }
        marks.insert(node.to_string(), Mark::Active);
        path.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(cycle) = visit(next, graph, marks, path) {
                return Some(cycle);
            }
        }
        path.pop();
        marks.insert(node.to_string(), Mark::Done);
        None
    }
    let mut marks = BTreeMap::new();
    graph
        .keys()
        .find_map(|node| visit(node, graph, &mut marks, &mut Vec::new()))
}

/// Union of two graphs.
fn union(a: &Graph, b: &Graph) -> Graph {
    let mut out = a.clone();
    for (from, tos) in b {
        out.entry(from.clone())
            .or_default()
            .extend(tos.iter().cloned());
    }
    out
}

/// Checks the dependency invariants ([`NO_HERD_DEPS`], [`CORE_ALLOWED`], [`NEVER_DEPENDS`],
/// [`TOP_LEVEL`], [`RESTRICTED`]) on a set of manifests.
fn check_invariants(manifests: &[Manifest]) -> Vec<String> {
    let mut problems = Vec::new();
    for m in manifests {
        let all = m
            .deps
            .iter()
            .map(|d| (d, ""))
            .chain(m.dev_deps.iter().map(|d| (d, "dev-")));
        for (dep, kind) in all {
            if NO_HERD_DEPS.contains(&m.name.as_str()) && dep.starts_with("herd-") {
                problems.push(format!(
                    "{}: {kind}depends on `{dep}`, but it must depend on no herd crate",
                    m.name
                ));
            }
            if TOP_LEVEL.contains(&dep.as_str()) {
                problems.push(format!(
                    "{}: {kind}depends on `{dep}`, but nothing may depend on {}",
                    m.name,
                    TOP_LEVEL.join(" or ")
                ));
            }
            for (package, never) in NEVER_DEPENDS {
                if m.name == package && never.contains(&dep.as_str()) {
                    problems.push(format!(
                        "{package}: {kind}depends on `{dep}`, but it must never depend on {}",
                        never.join(" or ")
                    ));
                }
            }
        }
        for dep in &m.deps {
            if m.name == "herd-core" && !CORE_ALLOWED.contains(&dep.as_str()) {
                problems.push(format!(
                    "herd-core: depends on `{dep}`, but its only allowed dependencies are {CORE_ALLOWED:?}"
                ));
            }
            for (restricted, allowed) in RESTRICTED {
                if dep == restricted && !allowed.contains(&m.name.as_str()) {
                    problems.push(format!(
                        "{}: depends on `{restricted}`, which only {} may list in [dependencies]",
                        m.name,
                        allowed.join(" and ")
                    ));
                }
            }
        }
    }
    problems
}

fn assert_tidy(what: &str, problems: Vec<String>) {
    assert!(
        problems.is_empty(),
        "tidy ({what}) found {} problem(s):\n  {}\n",
        problems.len(),
        problems.join("\n  ")
    );
}

/// The `*.md` paths a text names: maximal runs of path characters ending in `.md` (not part
/// of a URL, which is a public source and not checked here).
fn cited_markdown(text: &str) -> Vec<&str> {
    let is_path = |c: char| c.is_ascii_alphanumeric() || "_-./".contains(c);
    let mut found = Vec::new();
    for (end, _) in text.match_indices(".md") {
        let stop = end + 3;
        if text[stop..]
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            continue; // `.mdx`, `.md_`: another extension
        }
        let start = text[..end]
            .char_indices()
            .rev()
            .take_while(|&(_, c)| is_path(c))
            .last()
            .map_or(end, |(i, _)| i);
        let path = &text[start..stop];
        let word_start = text[..start]
            .rfind(|c: char| c.is_whitespace() || "(<`\"'[".contains(c))
            .map_or(0, |i| i + 1);
        if path.len() <= 3 || path.starts_with('/') || text[word_start..stop].contains("://") {
            continue; // a bare extension, a glob's tail or an absolute path, or a URL
        }
        found.push(path.trim_start_matches("./"));
    }
    found
}

/// Checks the citations of one file (`label`, at `dir` relative to the root): every cited
/// `*.md` exists per `exists` (given a path relative to the root), relative to the root or to
/// `dir`, and no outside document is named.
fn check_citations(
    label: &str,
    dir: &Path,
    text: &str,
    exists: &dyn Fn(&Path) -> bool,
) -> Vec<String> {
    let mut problems = Vec::new();
    for parts in OUTSIDE_DOCUMENTS {
        let name = parts.concat();
        if text.contains(&name) {
            problems.push(format!(
                "{label}: cites `{name}`, which is not in the repository; cite a paper, a public \
                 source or a file under docs/"
            ));
        }
    }
    for path in cited_markdown(text) {
        if !exists(Path::new(path)) && !exists(&dir.join(path)) {
            problems.push(format!("{label}: cites `{path}`, which does not exist"));
        }
    }
    problems
}

/// Checks that a non-test module (`label`) opens with a `//!` line.
fn check_module_header(label: &str, text: &str) -> Vec<String> {
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    if first.trim_start().starts_with("//!") {
        Vec::new()
    } else {
        vec![format!(
            "{label}: does not open with a `//!` line saying what the module holds"
        )]
    }
}

/// Files under `dir` (relative to `root`) with one of `extensions`, skipping [`SKIPPED_DIRS`],
/// sorted.
fn files_under(root: &Path, dir: &Path, extensions: &[&str], out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(root.join(dir)) else {
        return;
    };
    let mut entries: Vec<_> = entries.filter_map(|e| e.ok()).collect();
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let name = entry.file_name();
        let rel = dir.join(&name);
        let path = entry.path();
        if path.is_dir() {
            if !SKIPPED_DIRS.iter().any(|s| name == *s) {
                files_under(root, &rel, extensions, out);
            }
        } else if path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| extensions.contains(&e))
        {
            out.push(rel);
        }
    }
}

// ---------------------------------------------------------------------------------------
// The checks on this workspace
// ---------------------------------------------------------------------------------------

#[test]
fn every_cited_document_is_in_the_repository() {
    let root = workspace_root();
    let mut files = Vec::new();
    files_under(&root, Path::new(""), &["rs", "toml", "md"], &mut files);
    assert!(files.len() > 50, "tidy: found only {} files", files.len());
    let this_file = Path::new("tests").join("tidy.rs");
    let exists = |p: &Path| root.join(p).is_file();
    let mut problems = Vec::new();
    for file in files.iter().filter(|f| **f != this_file) {
        let text = read(&root, file);
        let dir = file.parent().unwrap_or(Path::new(""));
        problems.extend(check_citations(
            &file.display().to_string(),
            dir,
            &text,
            &exists,
        ));
    }
    assert_tidy("citations", problems);
}

#[test]
fn every_module_opens_with_a_header() {
    let (root, members) = workspace_members();
    let mut problems = Vec::new();
    for member in &members {
        let mut files = Vec::new();
        files_under(&root, &member.dir.join("src"), &["rs"], &mut files);
        for file in files {
            problems.extend(check_module_header(
                &file.display().to_string(),
                &read(&root, &file),
            ));
        }
    }
    assert_tidy("module headers", problems);
}

#[test]
fn crate_roots_open_with_a_header() {
    let (root, members) = workspace_members();
    let mut problems = Vec::new();
    for member in &members {
        match crate_root(&root, member) {
            Some(path) => problems.extend(check_header(
                &path.display().to_string(),
                &read(&root, &path),
            )),
            None => problems.push(format!(
                "{}: no crate root (src/lib.rs or src/main.rs) found",
                member.dir.display()
            )),
        }
    }
    assert_tidy("headers", problems);
}

#[test]
fn every_crate_has_an_architecture_section() {
    let (root, members) = workspace_members();
    let names: Vec<&str> = members.iter().map(|m| m.manifest.name.as_str()).collect();
    let architecture = read(&root, Path::new("ARCHITECTURE.md"));
    assert_tidy("sections", check_sections(&architecture, &names));
}

#[test]
fn dependency_graph_matches_architecture() {
    let (root, members) = workspace_members();
    let names: Vec<&str> = members.iter().map(|m| m.manifest.name.as_str()).collect();
    let architecture = read(&root, Path::new("ARCHITECTURE.md"));
    let (actual, actual_dev) = actual_graphs(&members);
    let mut problems = Vec::new();
    for member in &members {
        for dep in member.manifest.deps.iter().chain(&member.manifest.dev_deps) {
            if dep.starts_with("herd-") && !names.contains(&dep.as_str()) {
                problems.push(format!(
                    "{}: depends on `{dep}`, which is not a workspace member",
                    member.manifest.name
                ));
            }
        }
    }
    let declared = parse_graph(&architecture, GRAPH_BLOCK, &names, &names);
    let declared_dev = parse_graph(&architecture, DEV_GRAPH_BLOCK, &names, &[]);
    match (declared, declared_dev) {
        (Ok(declared), Ok(declared_dev)) => {
            problems.extend(check_edges(&declared, &actual, "normal"));
            problems.extend(check_edges(&declared_dev, &actual_dev, "dev-only"));
            if let Some(cycle) = find_cycle(&union(&declared, &declared_dev)) {
                problems.push(format!(
                    "ARCHITECTURE.md: the declared graph has a cycle: {}",
                    cycle.join(" -> ")
                ));
            }
        }
        (declared, declared_dev) => {
            problems.extend(declared.err().into_iter().flatten());
            problems.extend(declared_dev.err().into_iter().flatten());
        }
    }
    assert_tidy("dependency graph", problems);
}

#[test]
fn dependency_invariants_hold() {
    let (_, members) = workspace_members();
    let manifests: Vec<Manifest> = members.into_iter().map(|m| m.manifest).collect();
    assert_tidy("invariants", check_invariants(&manifests));
}

// ---------------------------------------------------------------------------------------
// The checkers on synthetic inputs
// ---------------------------------------------------------------------------------------

fn graph(edges: &[(&str, &[&str])]) -> Graph {
    edges
        .iter()
        .map(|(from, tos)| {
            (
                from.to_string(),
                tos.iter().map(|t| t.to_string()).collect(),
            )
        })
        .collect()
}

fn manifest(name: &str, deps: &[&str], dev_deps: &[&str]) -> Manifest {
    Manifest {
        name: name.to_string(),
        deps: deps.iter().map(|d| d.to_string()).collect(),
        dev_deps: dev_deps.iter().map(|d| d.to_string()).collect(),
        ..Manifest::default()
    }
}

#[test]
fn check_citations_catches_missing_and_outside_documents() {
    let exists = |p: &Path| {
        [
            Path::new("docs/ddpg-her.md"),
            Path::new("crates/sim/robots/README.md"),
        ]
        .contains(&p)
    };
    let dir = Path::new("crates/sim");
    let ok = "see docs/ddpg-her.md and robots/README.md, or https://example.org/notes.md";
    assert_eq!(
        check_citations("a.rs", dir, ok, &exists),
        Vec::<String>::new()
    );
    let missing = check_citations("a.rs", dir, "as docs/missing.md says", &exists);
    assert_eq!(missing.len(), 1, "{missing:?}");
    assert!(missing[0].contains("docs/missing.md"), "{missing:?}");
    let outside = ["REFERENCE", ".md §2"].concat();
    let problems = check_citations("b.toml", dir, &outside, &exists);
    assert!(
        problems.iter().any(|p| p.contains("not in the repository")),
        "{problems:?}"
    );
    let seeds = ["../", "shared/", "seeds", "/001.txt"].concat();
    assert_eq!(check_citations("c.md", dir, &seeds, &exists).len(), 1);
    // Other extensions and bare `.md` are no citation.
    assert!(check_citations("d.rs", dir, "a.mdx file; the .md suffix", &exists).is_empty());
}

#[test]
fn check_module_header_wants_a_doc_line_first() {
    assert!(check_module_header("m.rs", "//! What it holds.\nuse std::fs;\n").is_empty());
    assert!(check_module_header("m.rs", "\n//! After a blank line.\n").is_empty());
    let problems = check_module_header("m.rs", "use std::fs;\n//! too late\n");
    assert_eq!(problems.len(), 1);
    assert!(problems[0].contains("m.rs"), "{problems:?}");
    assert_eq!(
        check_module_header("n.rs", "/// an item doc\nfn f() {}\n").len(),
        1
    );
}

#[test]
fn check_edges_reports_missing_and_stale_edges() {
    let declared = graph(&[("herd-a", &["herd-core"]), ("herd-core", &[])]);
    assert!(check_edges(&declared, &declared, "normal").is_empty());

    let actual = graph(&[("herd-a", &["herd-core", "herd-b"]), ("herd-core", &[])]);
    let problems = check_edges(&declared, &actual, "normal");
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].starts_with("herd-a -> herd-b: a normal edge"),
        "{problems:?}"
    );

    let problems = check_edges(&actual, &declared, "normal");
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].contains("declares a normal edge"),
        "{problems:?}"
    );
}

#[test]
fn find_cycle_names_the_cycle() {
    let acyclic = graph(&[("a", &["b", "c"]), ("b", &["c"]), ("c", &[])]);
    assert_eq!(find_cycle(&acyclic), None);
    let cyclic = graph(&[("a", &["b"]), ("b", &["c"]), ("c", &["a"])]);
    assert_eq!(
        find_cycle(&cyclic),
        Some(
            vec!["a", "b", "c", "a"]
                .into_iter()
                .map(String::from)
                .collect()
        )
    );
    let self_loop = graph(&[("a", &["a"])]);
    assert_eq!(find_cycle(&self_loop).map(|c| c.len()), Some(2));
}

#[test]
fn parse_graph_reads_lines_and_refuses_strangers() {
    let md = "# Doc\n\n```dependency-graph\n# comment\nherd-a -> herd-core, herd-b\nherd-b -> herd-core\nherd-core -> (none)\n```\n";
    let known = ["herd-a", "herd-b", "herd-core"];
    let parsed = parse_graph(md, GRAPH_BLOCK, &known, &known).unwrap();
    assert_eq!(
        parsed,
        graph(&[
            ("herd-a", &["herd-b", "herd-core"]),
            ("herd-b", &["herd-core"]),
            ("herd-core", &[])
        ])
    );

    let errors = parse_graph(md, GRAPH_BLOCK, &known, &["herd-a", "herd-c"]).unwrap_err();
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(errors[0].contains("no line for `herd-c`"), "{errors:?}");

    let errors = parse_graph(md, GRAPH_BLOCK, &["herd-a", "herd-core"], &[]).unwrap_err();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("ARCHITECTURE.md:5")
                && e.contains("`herd-b` is not a workspace member")),
        "{errors:?}"
    );

    let errors = parse_graph(md, DEV_GRAPH_BLOCK, &known, &[]).unwrap_err();
    assert!(
        errors[0].contains("no fenced ```dev-dependency-graph block"),
        "{errors:?}"
    );

    let bad = "```dependency-graph\nherd-a => herd-b\nherd-a -> herd-b\nherd-a -> (none)\n```\n";
    let errors = parse_graph(bad, GRAPH_BLOCK, &known, &[]).unwrap_err();
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(
        errors[0].contains("expected `package -> dep, dep`"),
        "{errors:?}"
    );
    assert!(errors[1].contains("second line"), "{errors:?}");
}

#[test]
fn check_header_wants_a_real_header() {
    let good = "//! # herd-x — things\n//!\n//! This crate owns the things.\n//! It must not depend on herd-sim.\n//!\n//! Limitations: few.\n\nmod a;\n";
    assert!(check_header("x/lib.rs", good).is_empty());

    let none = "mod a;\n//! late\n";
    let problems = check_header("x/lib.rs", none);
    assert_eq!(problems.len(), 1);
    assert!(problems[0].contains("x/lib.rs: does not open with a `//!` header"));

    let short = "//! herd-x (being written)\nmod a;\n";
    let problems = check_header("x/lib.rs", short);
    assert!(
        problems
            .iter()
            .any(|p| p.contains("1 non-blank line(s), expected at least 3")),
        "{problems:?}"
    );
    assert!(
        problems.iter().any(|p| p.contains("what the crate owns")),
        "{problems:?}"
    );
    assert!(
        problems.iter().any(|p| p.contains("its known limitations")),
        "{problems:?}"
    );
}

#[test]
fn check_sections_wants_a_heading_per_crate() {
    let md = "# Architecture\n\n### `crates/core` — herd-core\n\n### herd-demos (planned)\n\n```text\n# herd-sim in a fence is no heading\n```\n### herd-core-extras\n";
    let problems = check_sections(md, &["herd-core", "herd-sim"]);
    assert_eq!(problems.len(), 2, "{problems:?}");
    assert!(
        problems[0].contains("no section for `herd-sim`"),
        "{problems:?}"
    );
    assert!(
        problems[1].contains("names `herd-core-extras`"),
        "{problems:?}"
    );
    assert!(check_sections(md, &["herd-core", "herd-core-extras"]).is_empty());
}

#[test]
fn check_invariants_catches_each_rule() {
    let clean = [
        manifest("herd-core", &["thiserror"], &[]),
        manifest("herd-kinematics", &["clarabel"], &["rand"]),
        manifest("herd-learner", &["herd-core", "faer"], &["rayon"]),
        manifest("herd-record", &["herd-core", "mcap", "npyz"], &["tempfile"]),
        manifest("herd-runner", &["herd-core", "toml", "plotters"], &[]),
        manifest("herd-sim", &["herd-core"], &["toml"]),
        manifest("xtask", &["herd-runner", "anyhow", "clap"], &[]),
    ];
    assert_eq!(check_invariants(&clean), Vec::<String>::new());

    let broken = [
        manifest("herd-core", &["faer"], &["herd-envs"]),
        manifest("herd-kinematics", &["herd-core"], &[]),
        manifest("herd-buffers", &["herd-core"], &["herd-sim"]),
        manifest("herd-learner", &["herd-envs", "anyhow"], &[]),
        manifest("herd-sim", &["plotters", "mcap"], &[]),
        manifest("herd-demos", &["plotters"], &["xtask"]),
    ];
    let problems = check_invariants(&broken);
    let expect = [
        "herd-core: dev-depends on `herd-envs`, but it must depend on no herd crate",
        "herd-core: depends on `faer`, but its only allowed dependencies are [\"thiserror\"]",
        "herd-kinematics: depends on `herd-core`, but it must depend on no herd crate",
        "herd-buffers: dev-depends on `herd-sim`, but it must never depend on herd-sim or herd-envs",
        "herd-learner: depends on `herd-envs`, but it must never depend on herd-sim or herd-envs",
        "herd-learner: depends on `anyhow`, which only xtask may list in [dependencies]",
        "herd-sim: depends on `mcap`, which only herd-record may list in [dependencies]",
        "herd-demos: dev-depends on `xtask`, but nothing may depend on xtask or herd-workspace-tests",
        "herd-demos: depends on `plotters`, which only herd-runner and herd-sim and xtask may list in [dependencies]",
    ];
    for e in expect {
        assert!(
            problems.iter().any(|p| p == e),
            "missing `{e}` in {problems:#?}"
        );
    }
    assert_eq!(problems.len(), expect.len(), "{problems:#?}");
}

#[test]
fn parse_manifest_reads_renames_targets_and_kinds() {
    let text = r#"
[package]
name = "herd-x"

[lib]
path = "lib.rs"

[dependencies]
herd-core.workspace = true
core2 = { package = "herd-buffers", path = "../buffers" }

[build-dependencies]
cc = "1"

[target.'cfg(unix)'.dependencies]
herd-learner = { workspace = true }

[dev-dependencies]
tempfile = "3"

[[bin]]
name = "x"
path = "src/x.rs"
"#;
    let m = parse_manifest(text, "x/Cargo.toml").unwrap();
    assert_eq!(m.name, "herd-x");
    assert_eq!(
        m.deps.iter().map(String::as_str).collect::<Vec<_>>(),
        ["cc", "herd-buffers", "herd-core", "herd-learner"]
    );
    assert_eq!(
        m.dev_deps.iter().map(String::as_str).collect::<Vec<_>>(),
        ["tempfile"]
    );
    assert_eq!(m.lib_path.as_deref(), Some("lib.rs"));
    assert_eq!(m.bin_paths, ["src/x.rs"]);

    let err = parse_manifest("[dependencies]\n", "y/Cargo.toml").unwrap_err();
    assert_eq!(err, "y/Cargo.toml: no package.name");
}

#[test]
fn actual_graphs_split_normal_and_dev_only() {
    let members = [
        Member {
            dir: "a".into(),
            manifest: manifest("herd-a", &["herd-core", "rand"], &["herd-core", "herd-b"]),
        },
        Member {
            dir: "b".into(),
            manifest: manifest("herd-b", &["herd-core"], &[]),
        },
        Member {
            dir: "c".into(),
            manifest: manifest("herd-core", &["thiserror"], &[]),
        },
    ];
    let (normal, dev) = actual_graphs(&members);
    assert_eq!(
        normal,
        graph(&[
            ("herd-a", &["herd-core"]),
            ("herd-b", &["herd-core"]),
            ("herd-core", &[])
        ])
    );
    assert_eq!(dev, graph(&[("herd-a", &["herd-b"])]));
}
