//! `cargo xtask bench`: speed figures of every crate that has them.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde_json::{Value, json};

/// Arguments of `cargo xtask bench`.
#[derive(Args)]
pub struct BenchArgs {
    #[arg(long)]
    pub json: bool,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 2.0)]
    pub seconds: f64,
    /// Also time PyTorch's DDPG update (crates/learner/bench/torch_update.py), interleaved
    /// with herd's, and print the ratios of the medians. Without a Python that imports torch
    /// the benchmark says so and prints the machine's sgemm figure instead.
    #[arg(long)]
    pub compare_torch: bool,
    /// Python for `--compare-torch` [default: $HERD_TORCH_PYTHON, else python3].
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Runs of every learner measurement (the figures are their medians).
    #[arg(long, default_value_t = 1)]
    pub runs: usize,
    /// Only the learner's update (and sgemm), not the environments, IK, sampling and files.
    #[arg(long)]
    pub learner_only: bool,
}

const BATCHES: [usize; 2] = [256, 1024];
const THREADS: [usize; 2] = [1, 2];

/// Runs the benchmarks and prints them (one JSON line with `--json`).
pub fn run(args: BenchArgs) -> Result<()> {
    let as_json = args.json;
    let time = Duration::from_secs_f64(args.seconds);
    let runs = args.runs.max(1);
    let mut torch = if args.compare_torch {
        match TorchPeer::start(args.python.clone()) {
            Ok(peer) => {
                if !as_json {
                    crate::output::eprint(format_args!(
                        "PyTorch {} ({})",
                        peer.version,
                        peer.python.display()
                    ));
                }
                Some(peer)
            }
            Err(e) => {
                crate::output::eprint(format_args!(
                    "no PyTorch to compare with: {e:#}; printing the sgemm figure instead"
                ));
                None
            }
        }
    } else {
        None
    };
    let pools = THREADS
        .iter()
        .map(|&t| rayon::ThreadPoolBuilder::new().num_threads(t).build())
        .collect::<Result<Vec<_>, _>>()?;
    // Interleaved: every run measures every configuration once, herd then PyTorch.
    let mut herd: BTreeMap<(usize, usize), Vec<herd_learner::bench::UpdateBench>> = BTreeMap::new();
    let mut peer: BTreeMap<(usize, usize), Vec<f64>> = BTreeMap::new();
    for run in 0..runs {
        for (&threads, pool) in THREADS.iter().zip(&pools) {
            for batch in BATCHES {
                let r = pool.install(|| herd_learner::bench::ddpg_updates(batch, threads, time));
                if !as_json {
                    crate::output::eprint(format_args!(
                        "run {}: herd ddpg update 3x256, batch {batch}, {threads} thread(s): {:.1} updates/s, {:.1} GFLOP/s",
                        run + 1,
                        r.updates_per_s,
                        r.gflops
                    ));
                }
                herd.entry((batch, threads)).or_default().push(r);
                if let Some(t) = torch.as_mut() {
                    let rate = t.update(batch, threads, args.seconds)?;
                    if !as_json {
                        crate::output::eprint(format_args!(
                            "run {}: torch ddpg update, batch {batch}, {threads} thread(s): {rate:.1} updates/s",
                            run + 1
                        ));
                    }
                    peer.entry((batch, threads)).or_default().push(rate);
                }
            }
        }
    }
    let mut sgemm = serde_json::Map::new();
    for (&threads, pool) in THREADS.iter().zip(&pools) {
        let mut figure = json!({ "herd_faer": pool.install(|| herd_learner::bench::sgemm_gflops(1024, threads, time)) });
        if let Some(t) = torch.as_mut() {
            figure["torch"] = json!(t.sgemm(1024, threads, args.seconds)?);
        }
        sgemm.insert(format!("threads_{threads}"), figure);
    }
    let mut learner = Vec::new();
    for ((batch, threads), rs) in &herd {
        let rates: Vec<f64> = rs.iter().map(|r| r.updates_per_s).collect();
        let med = median(&rates);
        let gflops = median(&rs.iter().map(|r| r.gflops).collect::<Vec<_>>());
        let peak = sgemm[&format!("threads_{threads}")]["herd_faer"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let mut row = json!({
            "batch": batch,
            "threads": threads,
            "updates_per_s": med,
            "runs": rates,
            "gflops": gflops,
            "sgemm_1024_gflops": peak,
        });
        let torch_rates = peer.get(&(*batch, *threads));
        if let Some(tr) = torch_rates {
            row["torch_updates_per_s"] = json!(median(tr));
            row["torch_runs"] = json!(tr);
            row["ratio"] = json!(med / median(tr));
        }
        if !as_json {
            match torch_rates {
                Some(tr) => crate::output::eprint(format_args!(
                    "batch {batch:4}, {threads} thread(s): herd {med:7.1} updates/s, PyTorch {:7.1} updates/s (medians of {runs}): {:.2}x",
                    median(tr),
                    med / median(tr)
                )),
                None => crate::output::eprint(format_args!(
                    "batch {batch:4}, {threads} thread(s): herd {med:7.1} updates/s, {gflops:.1} GFLOP/s (faer sgemm 1024: {peak:.1} GFLOP/s)"
                )),
            }
        }
        learner.push(row);
    }
    for threads in THREADS {
        let one = herd
            .get(&(1024, 1))
            .map(|r| r.iter().map(|r| r.updates_per_s).collect::<Vec<_>>());
        let many = herd
            .get(&(1024, threads))
            .map(|r| r.iter().map(|r| r.updates_per_s).collect::<Vec<_>>());
        if let (Some(one), Some(many), false) = (one, many, as_json || threads == 1) {
            crate::output::eprint(format_args!(
                "batch 1024: herd {threads} threads / 1 thread = {:.2}x",
                median(&many) / median(&one)
            ));
        }
    }
    if let Some(t) = torch.take() {
        t.finish();
    }
    if args.learner_only {
        if as_json {
            let report = json!({ "ddpg_update": learner, "sgemm_1024_gflops": sgemm });
            crate::output::print(format_args!("{}", serde_json::to_string(&report)?))?;
        }
        return Ok(());
    }
    // Environment steps per second per task (one env on one thread; a VecEnv on 2 threads).
    let mut env = serde_json::Map::new();
    for b in herd_sim::bench::bench_all(&herd_sim::ArmEnvConfig::default(), 2000)? {
        if !as_json {
            crate::output::eprint(format_args!(
                "{}: {:.0} steps/s (1 env, 1 thread), {:.0} steps/s ({} envs, {} threads)",
                b.task, b.steps_per_s, b.vec_steps_per_s, b.vec_envs, b.vec_threads
            ));
        }
        env.insert(b.task.clone(), serde_json::to_value(&b)?);
    }
    // IK: median solve time from the ready pose over a grid of tool-down targets, and the
    // warm-started tracking step the controller uses.
    let chain = herd_kinematics::Chain::from_urdf_str(
        herd_sim::PANDA_URDF,
        herd_sim::PANDA_URDF_LABEL,
        "panda_link0",
        "panda_tcp",
    )?;
    let ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let mut solver = herd_kinematics::IkSolver::new(
        chain,
        herd_kinematics::IkSettings {
            rest_posture: Some(ready.to_vec()),
            ..Default::default()
        },
    );
    let (lo, hi) = ([0.35, -0.2, 0.02], [0.65, 0.2, 0.45]);
    let solve = herd_kinematics::bench::ik_solve_time(
        &mut solver,
        &ready,
        &herd_kinematics::bench::grid_targets(lo, hi, 6),
    )?;
    let track = herd_kinematics::bench::ik_tracking_time(
        &mut solver,
        &ready,
        &herd_kinematics::bench::tracking_targets(lo, hi, 1000, 0.02),
    )?;
    if !as_json {
        crate::output::eprint(format_args!(
            "ik: median solve {:.0} µs from the ready pose, {:.0} µs warm-started tracking",
            solve.median_solve_us, track.median_solve_us
        ));
    }
    // HER sampling and the demo file format.
    let sampling: Vec<Value> = herd_buffers::bench::run_default()?
        .iter()
        .map(|b| json!({ "rows": b.rows, "samples_per_s": b.samples_per_s, "batches_per_s": b.batches_per_s }))
        .collect();
    let dir = std::env::temp_dir().join(format!("herd-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let record = herd_record::bench::run(&dir, 100, 50)?;
    std::fs::remove_dir_all(&dir).ok();
    let report: Value = json!({
        "ddpg_update": learner,
        "sgemm_1024_gflops": sgemm,
        "env": env,
        "ik": { "median_solve_us": solve.median_solve_us, "p90_solve_us": solve.p90_solve_us, "tracking_median_us": track.median_solve_us },
        "her_sampling": sampling,
        "demo_file": serde_json::to_value(&record)?,
    });
    if as_json {
        crate::output::print(format_args!("{}", serde_json::to_string(&report)?))?;
    }
    Ok(())
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The PyTorch side of `--compare-torch`: crates/learner/bench/torch_update.py in a Python
/// process that stays up for the whole benchmark and answers one command per line.
struct TorchPeer {
    python: PathBuf,
    version: String,
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl TorchPeer {
    fn start(python: Option<PathBuf>) -> Result<Self> {
        let python = python
            .or_else(|| std::env::var_os("HERD_TORCH_PYTHON").map(PathBuf::from))
            .unwrap_or_else(|| PathBuf::from("python3"));
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../crates/learner/bench/torch_update.py");
        let mut child = Command::new(&python)
            .arg(&script)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            // Its errors (no torch, say) go straight to the terminal.
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("cannot run {}", python.display()))?;
        let stdin = child.stdin.take().expect("piped");
        let stdout = BufReader::new(child.stdout.take().expect("piped"));
        let mut peer = TorchPeer {
            python,
            version: String::new(),
            child,
            stdin,
            stdout,
        };
        let hello = match peer.read() {
            Ok(v) => v,
            Err(e) => {
                peer.child.kill().ok();
                peer.child.wait().ok();
                bail!("{} {}: {e:#}", peer.python.display(), script.display());
            }
        };
        peer.version = hello["torch"]
            .as_str()
            .ok_or_else(|| anyhow!("unexpected first line {hello}"))?
            .to_string();
        Ok(peer)
    }

    fn read(&mut self) -> Result<Value> {
        let mut line = String::new();
        if self.stdout.read_line(&mut line)? == 0 {
            bail!("the PyTorch process ended");
        }
        let v: Value =
            serde_json::from_str(&line).with_context(|| format!("unexpected output {line:?}"))?;
        if let Some(e) = v.get("error") {
            bail!("PyTorch process: {e}");
        }
        Ok(v)
    }

    fn ask(&mut self, command: &str, field: &str) -> Result<f64> {
        writeln!(self.stdin, "{command}")?;
        self.stdin.flush()?;
        let v = self.read()?;
        v[field]
            .as_f64()
            .ok_or_else(|| anyhow!("no `{field}` in the answer to {command:?}: {v}"))
    }

    fn update(&mut self, batch: usize, threads: usize, seconds: f64) -> Result<f64> {
        self.ask(
            &format!("update {batch} {threads} {seconds}"),
            "updates_per_s",
        )
    }

    fn sgemm(&mut self, size: usize, threads: usize, seconds: f64) -> Result<f64> {
        self.ask(&format!("sgemm {size} {threads} {seconds}"), "gflops")
    }

    fn finish(mut self) {
        writeln!(self.stdin, "quit").ok();
        drop(self.stdin);
        self.child.wait().ok();
    }
}
