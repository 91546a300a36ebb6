//! `cargo xtask sweep | verify | bench`: studies built on the `floc` binary.
//!
//! - `bench`: wall time and particle-steps per second of the reference cell → docs/bench.md.
//! - `sweep`: the Re × Ad × α × model agglomeration study (see sweep.rs).
//! - `verify`: the verification report → docs/verification.md (see verify.rs).

mod picture;
mod sweep;
mod verify;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context, Result};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("bench") => bench(&args[1..]),
        Some("sweep") => sweep_cmd(&args[1..]),
        Some("verify") => verify::verify_cmd(&root(), &args[1..]),
        _ => {
            eprintln!("usage: cargo xtask <bench [--steps N] | sweep [options] | verify [--quick] [--case N,..] [--out DIR]>");
            std::process::exit(2)
        }
    }
}

/// `cargo xtask sweep [--preset quick|paper] [--re ..] [--ad ..] [--alpha ..] [--model ..]
/// [--seeds K] [--time T] [--jobs N] [--shard I/N] [--out DIR] [--emit-slurm FILE [--shards N]]`,
/// `cargo xtask sweep merge [the same grid options] --out DIR SHARD_DIR...`.
fn sweep_cmd(args: &[String]) -> Result<()> {
    // `sweep merge [options] DIR...`: the shard folders come last, after the options.
    let (merge, args) = match args.first().map(String::as_str) {
        Some("merge") => (true, &args[1..]),
        _ => (false, args),
    };
    let mut shards: Vec<PathBuf> = Vec::new();
    let mut it = args.iter();
    let mut preset = "quick".to_string();
    let mut opts: Vec<(String, String)> = Vec::new();
    while let Some(a) = it.next() {
        if merge && !a.starts_with("--") {
            shards.push(PathBuf::from(a));
            continue;
        }
        let v = it.next().with_context(|| format!("{a} needs a value"))?;
        match a.as_str() {
            "--preset" => preset = v.clone(),
            "--re" | "--ad" | "--alpha" | "--model" | "--seeds" | "--time" | "--jobs" | "--shard"
            | "--out" | "--emit-slurm" | "--shards" => opts.push((a.clone(), v.clone())),
            other => bail!("unknown option {other}"),
        }
    }
    let mut grid = sweep::Grid::preset(&preset)?;
    // The grid options as given, for a SLURM script that reruns this grid shard by shard.
    let mut grid_args: Vec<String> = vec!["--preset".into(), preset.clone()];
    for (k, v) in &opts {
        if matches!(
            k.as_str(),
            "--re" | "--ad" | "--alpha" | "--model" | "--seeds" | "--time"
        ) {
            grid_args.extend([k.clone(), v.clone()]);
        }
    }
    let mut emit_slurm: Option<PathBuf> = None;
    let mut shards_opt: Option<usize> = None;
    let mut jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut shard = (1usize, 1usize);
    let mut jobs_given: Option<usize> = None;
    let mut out = root().join(sweep::default_out());
    for (k, v) in opts {
        match k.as_str() {
            "--re" => grid.re = sweep::parse_list(&k, &v)?,
            "--ad" => grid.ad = sweep::parse_list(&k, &v)?,
            "--alpha" => grid.alpha = sweep::parse_list(&k, &v)?,
            "--model" => {
                grid.model = v
                    .split(',')
                    .map(|m| m.trim().to_lowercase())
                    .filter(|m| !m.is_empty())
                    .collect()
            }
            "--seeds" => {
                grid.seeds = v
                    .parse()
                    .with_context(|| format!("--seeds: `{v}` is not a count"))?
            }
            "--time" => {
                grid.time = v
                    .parse()
                    .with_context(|| format!("--time: `{v}` is not a number"))?
            }
            "--jobs" => {
                jobs = v
                    .parse()
                    .with_context(|| format!("--jobs: `{v}` is not a count"))?;
                if jobs == 0 {
                    bail!("--jobs: must be at least 1");
                }
                jobs_given = Some(jobs);
            }
            "--shard" => {
                let (i, n) = v
                    .split_once('/')
                    .with_context(|| format!("--shard {v}: expected I/N"))?;
                let (i, n): (usize, usize) = (i.parse()?, n.parse()?);
                if n == 0 || i == 0 || i > n {
                    bail!("--shard {v}: I must lie in 1..=N");
                }
                shard = (i, n);
            }
            "--emit-slurm" => emit_slurm = Some(PathBuf::from(v)),
            "--shards" => {
                let n: usize = v
                    .parse()
                    .with_context(|| format!("--shards: `{v}` is not a count"))?;
                if n == 0 {
                    bail!("--shards: must be at least 1");
                }
                shards_opt = Some(n);
            }
            _ => out = PathBuf::from(v),
        }
    }
    grid.validate()?;
    if let Some(file) = emit_slurm {
        let n = shards_opt
            .unwrap_or_else(|| grid.cases().len())
            .min(grid.cases().len().max(1));
        let out = std::path::absolute(&out)?;
        sweep::emit_slurm(
            &file,
            &root(),
            &target_dir(),
            &grid_args,
            &out,
            n,
            jobs_given.unwrap_or(1),
        )?;
        eprintln!(
            "sweep: wrote {} ({n} array tasks + a merge job); submit it with `bash {}`",
            file.display(),
            file.display()
        );
        return Ok(());
    }
    if shards_opt.is_some() {
        bail!("--shards only goes with --emit-slurm (use --shard I/N to run one slice here)");
    }
    if merge {
        return sweep::merge(&grid, &out, &shards);
    }
    let floc = floc_binary()?;
    sweep::run(&floc, &grid, &out, jobs, shard)
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Where cargo puts the workspace's builds: `CARGO_TARGET_DIR` (relative to the workspace) if
/// set, else `target/`.
fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => root().join(dir),
        None => root().join("target"),
    }
}

/// Builds the release `floc` binary and returns its path; `FLOC_BIN` names a prebuilt one
/// instead (cluster tasks, which must not each run cargo).
fn floc_binary() -> Result<PathBuf> {
    if let Some(bin) = std::env::var_os("FLOC_BIN") {
        let bin = PathBuf::from(bin);
        if !bin.is_file() {
            bail!("FLOC_BIN = {}: no such file", bin.display());
        }
        return Ok(bin);
    }
    let status = Command::new(env!("CARGO"))
        .args(["build", "--release", "--bin", "floc"])
        .current_dir(root())
        .status()?;
    if !status.success() {
        bail!("cargo build --release --bin floc failed");
    }
    Ok(target_dir().join("release/floc"))
}

/// `cargo xtask bench`: wall time per 1 000 steps and particle-steps per second (every
/// particle, walls included, as LAMMPS counts) of the reference cell and larger cells, on one
/// and two threads. Each case runs `--repeat` times (3 by default), one and two threads in
/// turn, and the fastest run is reported with the slowest beside it: on a shared machine
/// the fastest is the one least disturbed. Prints a Markdown table and writes it to
/// docs/bench.md.
fn bench(args: &[String]) -> Result<()> {
    let (mut steps, mut repeat) = (1000u64, 3usize);
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        let value = it.next();
        match (flag.as_str(), value) {
            ("--steps", Some(n)) => steps = n.parse().context("--steps takes a number")?,
            ("--repeat", Some(n)) => repeat = n.parse().context("--repeat takes a number")?,
            _ => bail!("usage: cargo xtask bench [--steps N] [--repeat N]"),
        }
    }
    if steps == 0 || repeat == 0 {
        bail!("--steps and --repeat must be at least 1");
    }
    let floc = floc_binary()?;
    let out = std::env::temp_dir().join(format!("floc-bench-{}", std::process::id()));
    let cases: Vec<(&str, Vec<String>)> = vec![
        ("reference cell (157 JKR primaries)", vec![]),
        // The regime that takes most of a run's time: the fluid already in Couette flow, where
        // the SPH pair list lives ~7× longer than in the start-up from rest.
        (
            "reference cell, fluid started in Couette flow",
            vec!["--set".into(), "fluid.initial=Couette".into()],
        ),
        (
            "reference cell, fluid only",
            vec!["--set".into(), "solids=None".into()],
        ),
        (
            "16× cell (4 × 4 in x, z; 2 512 primaries)",
            vec![
                "--set".into(),
                "domain.size=(3.0e-4, 2.0e-4, 3.0e-4)".into(),
                "--set".into(),
                "solids.amount=Count(2512)".into(),
            ],
        ),
    ];
    let mut table = String::from(
        "| case | particles | threads | DEM sub-steps | wall s / 1000 steps (fastest of the runs) | slowest run | particle-steps/s (fastest) |\n|---|---|---|---|---|---|---|\n",
    );
    let run_once = |name: &str, extra: &[String], threads: usize| -> Result<(f64, serde_json::Value)> {
        let dir = out.join(format!("{}-{threads}", name.len()));
        let t0 = Instant::now();
        // --force: each repeat replaces the previous run of the case in the same folder.
        let status = Command::new(&floc)
            .arg("run")
            .arg("--force")
            .arg("--out")
            .arg(&dir)
            .args([
                "--threads",
                &threads.to_string(),
                "--set",
                &format!("time.end=Steps({steps})"),
            ])
            .args(extra)
            .stdout(std::process::Stdio::null())
            .status()?;
        if !status.success() {
            bail!("benchmark case `{name}` failed");
        }
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
        let wall = s["wall_time_s"].as_f64().unwrap_or(t0.elapsed().as_secs_f64());
        Ok((wall, s))
    };
    let mut unit = String::from("unknown");
    for (name, extra) in &cases {
        let mut runs: [Vec<(f64, serde_json::Value)>; 2] = [Vec::new(), Vec::new()];
        for _ in 0..repeat {
            for (k, threads) in [1, 2].into_iter().enumerate() {
                runs[k].push(run_once(name, extra, threads)?);
            }
        }
        for (k, threads) in [1, 2].into_iter().enumerate() {
            let fastest = runs[k]
                .iter()
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("at least one run");
            let slowest = runs[k].iter().map(|r| r.0).fold(0.0, f64::max);
            let s = &fastest.1;
            if let Some(u) = s["vector_unit"].as_str() {
                unit = u.to_string();
            }
            let row = format!(
                "| {name} | {} | {threads} | {} | {:.3} | {:.3} | {:.3e} |\n",
                s["particles"]["total"],
                s["dem_substeps"],
                fastest.0 * 1000.0 / steps as f64,
                slowest * 1000.0 / steps as f64,
                s["particle_steps_per_s"].as_f64().unwrap_or(0.0)
            );
            eprint!("{row}");
            table.push_str(&row);
        }
    }
    let doc = format!(
        "# floc benchmark\n\nWritten by `cargo xtask bench` ({steps} steps per case, {repeat} runs each, one and two threads in turn) on {}; pair loops in {unit} lanes.\n\
         LAMMPS 2025 (SPH + GRANULAR, serial) runs the reference cell at about 1.7e6 particle-steps/s on this kind of machine.\n\n{table}",
        verify::machine()
    );
    std::fs::write(root().join("docs/bench.md"), &doc)?;
    println!("{table}");
    let _ = std::fs::remove_dir_all(&out);
    Ok(())
}
