//! `cargo xtask sweep | verify | bench`: studies built on the `floc` binary.
//!
//! - `bench`: wall time and particle-steps per second of the reference cell → docs/bench.md;
//!   `bench strains`: wall time per 100 shear strains from aggregated states (bench_strains.rs).
//! - `sweep`: the Re × Ad × α × model agglomeration study (see sweep/).
//! - `verify`: the verification report → docs/verification.md (see verify.rs).
//! - `maps-page`, `steady-study`, `sensitivity-report`, `shapes`: pages of docs/ generated from
//!   run folders (maps_page.rs, steady.rs, sensitivity.rs, shapes.rs).

mod bench_strains;
mod collapse;
mod maps_page;
mod page;
mod picture;
mod sensitivity;
mod shapes;
mod steady;
mod sweep;
mod verify;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use floc_analysis::record::RunSummary;

/// `cargo xtask`: studies built on the `floc` binary.
#[derive(Parser, Debug)]
#[command(name = "cargo xtask", bin_name = "cargo xtask", about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Task,
}

#[derive(Subcommand, Debug)]
enum Task {
    /// Wall time and particle-steps per second of the reference cell and larger cells, on one
    /// and two threads → docs/bench.md. `bench strains`: wall time per 100 shear strains of
    /// five sweep cells from aggregated states, against a base binary.
    #[command(args_conflicts_with_subcommands = true)]
    Bench(BenchArgs),
    /// The Re × Ad × α × model agglomeration study: runs the cases (resumable, in parallel)
    /// and writes OUT/index.md with the tables and regime maps; exits non-zero if a case
    /// failed. `sweep merge` gathers shards run elsewhere.
    #[command(args_conflicts_with_subcommands = true)]
    Sweep(Box<SweepArgs>),
    /// The tables and picture of the sensitivity study (scripts/sensitivity.sh runs it) →
    /// docs/sensitivity.md.
    SensitivityReport {
        /// The study's folder (scripts/sensitivity.sh's OUT_DIR).
        #[arg(value_name = "DIR")]
        dir: PathBuf,
        /// The page to write (its prose is kept; the generated part is replaced).
        #[arg(long, default_value = "docs/sensitivity.md")]
        out: PathBuf,
    },
    /// A sweep's maps and tables → docs/maps/ (a map replaces the published one unless that
    /// has more cells) and the generated section of docs/maps.md (every published map side by
    /// side per settings, and the published cells' cost per Re, from their records), and its
    /// finished cases' records → docs/maps/cases/.
    MapsPage {
        /// The sweep's folder (its tables/, cases.csv and cases/).
        #[arg(value_name = "SWEEP_DIR")]
        sweep: PathBuf,
        /// The page to write (its prose is kept; the pictures go to the folder of its name).
        #[arg(long, default_value = "docs/maps.md")]
        out: PathBuf,
        /// Write only the records of the sweep's finished cases, not the maps or the page: to
        /// add cases to the published set from a sweep that holds only some of the map's.
        #[arg(long)]
        records_only: bool,
    },
    /// n* of every cell of a map against the doublet's force ratio S = 6.12πμa²γ̇/pull-off
    /// (∝ Re/Ad), one series per source of cases or records (LABEL=DIR): the plot and the table
    /// by diagonal of the grid → OUT.{svg,png,md}.
    Collapse {
        /// The sources, each LABEL=DIR (a folder of case folders with summary.json), or
        /// LABEL=DIR@SETTINGS for only its cases at floc or reference settings.
        #[arg(required = true, value_name = "LABEL=DIR[@SETTINGS]")]
        sources: Vec<String>,
        /// The adhesion model of the map.
        #[arg(long, default_value = "jkr")]
        model: String,
        /// The solid fraction of the map, %.
        #[arg(long, default_value_t = 4.2)]
        alpha: f64,
        /// The files to write, without extension.
        #[arg(long, default_value = "docs/maps/collapse-jkr-a4.2")]
        out: PathBuf,
    },
    /// Replays the steady-state detector on long runs (floc run folders) and sets the n* it
    /// would report against each run's own spread → docs/steady.md (scripts/steady-long-runs.sh).
    SteadyStudy {
        /// The run folders.
        #[arg(required = true, value_name = "RUN_DIR")]
        runs: Vec<PathBuf>,
        /// The page to write (its prose is kept; the generated table is replaced).
        #[arg(long, default_value = "docs/steady.md")]
        out: PathBuf,
    },
    /// The shapes of the aggregates of runs with snapshots over their last frames (anisotropy,
    /// aspect ratio, fractal dimension, contacts per primary, shape classes) and a picture of
    /// each run's largest aggregate → docs/shapes.md (scripts/shapes.sh runs the cells).
    Shapes {
        /// The run folders (each with snapshots/dump.*.lammpstrj).
        #[arg(required = true, value_name = "RUN_DIR")]
        runs: Vec<PathBuf>,
        /// How many of each run's last snapshots to measure.
        #[arg(long, default_value_t = 8)]
        frames: usize,
        /// The page to write (its prose is kept; the generated part is replaced).
        #[arg(long, default_value = "docs/shapes.md")]
        out: PathBuf,
    },
    /// The verification report → docs/verification.md; exits non-zero if a case misses its
    /// tolerance.
    Verify {
        /// The cheapest rungs only (writes to target/verify-quick/ unless --out).
        #[arg(long)]
        quick: bool,
        /// Only these cases, e.g. `--case 3,6` (13-15: the stability table).
        #[arg(long, value_name = "N,M,..", value_parser = case_list)]
        case: Option<Listed<String>>,
        /// Folder of the report.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
}

#[derive(Args, Debug)]
struct BenchArgs {
    #[command(subcommand)]
    task: Option<BenchTask>,
    /// Steps per run.
    #[arg(long, default_value_t = 1000, value_parser = at_least_one::<u64>)]
    steps: u64,
    /// Runs of each case (the fastest is reported).
    #[arg(long, default_value_t = 3, value_parser = at_least_one::<usize>)]
    repeat: usize,
}

#[derive(Subcommand, Debug)]
enum BenchTask {
    /// Wall time per 100 shear strains of the sweep's scene at (Re, Ad) = (15, 6e-5), (15,
    /// 6e-3), (1.5, 2e-3), (1.5, 6e-5), (1.5, 6e-3), one thread, each run resumed from the same
    /// checkpoint of an aggregated state (100 strains from rest, made once and kept in
    /// target/bench-states/ while the cell's scene is unchanged) → docs/bench.md.
    Strains {
        /// Runs of each cell and binary (the fastest and the median are reported).
        #[arg(long, default_value_t = 3, value_parser = at_least_one::<usize>)]
        repeat: usize,
        /// Shear strains per run (γ̇ = 25 Re per s: 2 strains are 0.13 s at Re 15).
        #[arg(long, default_value_t = 2.0, value_parser = strains)]
        strains: f64,
        /// A floc binary of another commit, run in turn with the new one (base, new, base,
        /// new, ...): the table gives the ratio new / base.
        #[arg(long, value_name = "FLOC")]
        base: Option<PathBuf>,
        /// Make the states anew even where they are current.
        #[arg(long)]
        fresh_states: bool,
        /// `floc resume --set KEY=VALUE` for the new runs (keys that change how the DEM
        /// sub-steps, e.g. dem.contact_step_fraction).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// `floc resume --set KEY=VALUE` for the base runs; without --base the new binary is
        /// also the base, so one lever is timed against its absence.
        #[arg(long = "base-set", value_name = "KEY=VALUE")]
        base_set: Vec<String>,
        /// `floc run --set KEY=VALUE` for states of the base's own, made from rest: times a
        /// change a checkpoint fixes (`coupling.hydrodynamics=Some(BoundaryParticles)`)
        /// against its absence.
        #[arg(long = "base-scene-set", value_name = "KEY=VALUE")]
        base_scene_set: Vec<String>,
        /// Only these of the five cells, each RE:AD (e.g. 1.5:6e-3); all five by default.
        #[arg(long = "cell", value_name = "RE:AD", value_parser = bench_cell)]
        cell: Vec<(f64, f64)>,
    },
}

/// One of `bench strains`' cells, `RE:AD`.
fn bench_cell(s: &str) -> Result<(f64, f64), String> {
    let cell = s
        .split_once(':')
        .and_then(|(re, ad)| Some((re.trim().parse::<f64>().ok()?, ad.trim().parse::<f64>().ok()?)));
    let known = || {
        bench_strains::CELLS
            .iter()
            .map(|(re, ad)| format!("{re}:{ad:e}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    cell.and_then(|(re, ad)| {
        bench_strains::CELLS
            .into_iter()
            .find(|&(r, a)| r == re && (a / ad - 1.0).abs() < 1e-9)
    })
    .ok_or_else(|| format!("{s:?} is not one of the cells {}", known()))
}

/// A comma-separated list as given and as parsed: the SLURM script repeats it verbatim.
#[derive(Clone, Debug)]
struct Listed<T> {
    raw: String,
    values: Vec<T>,
}

/// The grid: a preset and what changes it.
#[derive(Args, Clone, Debug)]
struct GridArgs {
    /// Grid preset: `quick` (2 Re × 3 Ad, 0.2 s per case: too short for a steady state) or
    /// `paper` (the reference study's 5 Re × 5 Ad × 3 α × JKR/DMT, each until steady, 1 000
    /// shear strains at most).
    #[arg(long, default_value = "quick", value_parser = ["quick", "paper"])]
    preset: String,
    /// Reynolds numbers, e.g. `--re 1.5,15`.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true, value_parser = number_list)]
    re: Option<Listed<f64>>,
    /// Adhesion numbers, e.g. `--ad 6e-5,6e-3`.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true, value_parser = number_list)]
    ad: Option<Listed<f64>>,
    /// Solid fractions α in per cent, e.g. `--alpha 1.2,4.2`.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true, value_parser = number_list)]
    alpha: Option<Listed<f64>>,
    /// Named settings: floc, reference, e.g. `--settings floc,reference` (docs/model.md §9).
    #[arg(long, value_name = "LIST", value_parser = settings_list)]
    settings: Option<Listed<String>>,
    /// Adhesion models: jkr, dmt, hertz, e.g. `--model jkr,dmt`.
    #[arg(long, value_name = "LIST", value_parser = model_list)]
    model: Option<Listed<String>>,
    /// Seeds per grid point.
    #[arg(long, value_name = "K", value_parser = at_least_one::<u64>)]
    seeds: Option<u64>,
    /// Simulated time per case, s.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true, value_parser = seconds, conflicts_with = "strains")]
    time: Option<f64>,
    /// Shear strains per case (the same at every Re) instead of a time; `paper` runs 1 000.
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = strains)]
    strains: Option<f64>,
}

#[derive(Args, Debug)]
struct SweepArgs {
    #[command(subcommand)]
    merge: Option<SweepTask>,
    #[command(flatten)]
    grid: GridArgs,
    /// Cases at a time (default: the number of cores).
    #[arg(long, value_name = "N", value_parser = at_least_one::<usize>)]
    jobs: Option<usize>,
    /// Run slice I of N: every case k with k mod N = I − 1.
    #[arg(long, value_name = "I/N", value_parser = shard)]
    shard: Option<(usize, usize)>,
    /// Folder of the sweep (default runs/sweep).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Write a SLURM script running the grid as a job array and a merge job, instead of
    /// running it here.
    #[arg(long, value_name = "FILE")]
    emit_slurm: Option<PathBuf>,
    /// Array tasks of the SLURM script (default: one per case).
    #[arg(long, value_name = "N", requires = "emit_slurm", value_parser = at_least_one::<usize>)]
    shards: Option<usize>,
    /// List the cases with their steps, shear strains and estimated wall time (and which the
    /// folder already holds finished); run, build and write nothing.
    #[arg(long, conflicts_with = "emit_slurm")]
    dry_run: bool,
}

#[derive(Subcommand, Debug)]
enum SweepTask {
    /// Gathers the case folders of shard outputs into --out and writes the tables and maps;
    /// exits non-zero if a case failed or is missing.
    Merge {
        #[command(flatten)]
        grid: GridArgs,
        /// Folder of the merged sweep (default runs/sweep).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// The shard folders.
        #[arg(required = true, value_name = "SHARD_DIR")]
        shard_dirs: Vec<PathBuf>,
    },
}

/// A whole number ≥ 1.
fn at_least_one<T: std::str::FromStr + PartialOrd + From<u8>>(v: &str) -> Result<T, String> {
    match v.trim().parse::<T>() {
        Ok(n) if n >= T::from(1) => Ok(n),
        Ok(_) => Err(format!("`{v}` must be at least 1")),
        Err(_) => Err(format!("`{v}` is not a whole number")),
    }
}

fn number_list(v: &str) -> Result<Listed<f64>, String> {
    let values = v
        .split(',')
        .filter(|t| !t.trim().is_empty())
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{}` is not a number", t.trim()))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    if values.is_empty() {
        return Err("the list is empty".into());
    }
    if let Some(bad) = values.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(format!("{bad} must be > 0"));
    }
    Ok(Listed {
        raw: v.to_string(),
        values,
    })
}

/// A comma-separated list of `what` (lower-cased), each one of `allowed`.
fn word_list(v: &str, allowed: &[&str], what: &str) -> Result<Listed<String>, String> {
    let values: Vec<String> = v
        .split(',')
        .map(|m| m.trim().to_lowercase())
        .filter(|m| !m.is_empty())
        .collect();
    if values.is_empty() {
        return Err("the list is empty".into());
    }
    if let Some(m) = values.iter().find(|m| !allowed.contains(&m.as_str())) {
        return Err(format!("unknown {what} `{m}` ({})", allowed.join(", ")));
    }
    Ok(Listed {
        raw: v.to_string(),
        values,
    })
}

fn settings_list(v: &str) -> Result<Listed<String>, String> {
    word_list(v, &["floc", "reference"], "settings")
}

fn model_list(v: &str) -> Result<Listed<String>, String> {
    word_list(v, &["jkr", "dmt", "hertz"], "model")
}

fn seconds(v: &str) -> Result<f64, String> {
    match v.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 => Ok(t),
        Ok(_) => Err(format!("{v} must be > 0 s")),
        Err(_) => Err(format!("`{v}` is not a number of seconds")),
    }
}

fn strains(v: &str) -> Result<f64, String> {
    match v.trim().parse::<f64>() {
        Ok(n) if n.is_finite() && n > 0.0 => Ok(n),
        Ok(_) => Err(format!("{v} must be > 0")),
        Err(_) => Err(format!("`{v}` is not a number of shear strains")),
    }
}

fn shard(v: &str) -> Result<(usize, usize), String> {
    let (i, n) = v
        .split_once('/')
        .ok_or_else(|| format!("`{v}`: expected I/N, e.g. 2/4"))?;
    let (i, n): (usize, usize) = match (i.trim().parse(), n.trim().parse()) {
        (Ok(i), Ok(n)) => (i, n),
        _ => return Err(format!("`{v}`: I and N must be whole numbers")),
    };
    if n == 0 || i == 0 || i > n {
        return Err(format!("`{v}`: I must lie in 1..=N"));
    }
    Ok((i, n))
}

fn case_list(v: &str) -> Result<Listed<String>, String> {
    let list: Vec<String> = v
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if list.is_empty() {
        return Err("the list is empty".into());
    }
    Ok(Listed {
        raw: v.to_string(),
        values: list,
    })
}

impl GridArgs {
    /// The preset with the given changes, validated.
    fn grid(&self) -> Result<sweep::Grid> {
        let mut grid = sweep::Grid::preset(&self.preset)?;
        if let Some(l) = &self.re {
            grid.re = l.values.clone();
        }
        if let Some(l) = &self.ad {
            grid.ad = l.values.clone();
        }
        if let Some(l) = &self.alpha {
            grid.alpha = l.values.clone();
        }
        if let Some(l) = &self.model {
            grid.model = l.values.clone();
        }
        if let Some(l) = &self.settings {
            grid.settings = l.values.clone();
        }
        if let Some(k) = self.seeds {
            grid.seeds = k;
        }
        if let Some(t) = self.time {
            grid.time = t;
            grid.strains = None;
        }
        if let Some(n) = self.strains {
            grid.strains = Some(n);
        }
        grid.validate()?;
        Ok(grid)
    }

    /// The options as given, for a SLURM script that reruns this grid shard by shard.
    fn as_args(&self) -> Vec<String> {
        let mut v: Vec<String> = vec!["--preset".into(), self.preset.clone()];
        for (flag, raw) in [
            ("--re", self.re.as_ref().map(|l| l.raw.clone())),
            ("--ad", self.ad.as_ref().map(|l| l.raw.clone())),
            ("--alpha", self.alpha.as_ref().map(|l| l.raw.clone())),
            ("--model", self.model.as_ref().map(|l| l.raw.clone())),
            ("--settings", self.settings.as_ref().map(|l| l.raw.clone())),
            ("--seeds", self.seeds.map(|k| k.to_string())),
            ("--time", self.time.map(|t| t.to_string())),
            ("--strains", self.strains.map(|t| t.to_string())),
        ] {
            if let Some(raw) = raw {
                v.extend([flag.to_string(), raw]);
            }
        }
        v
    }
}

/// Bad input: a flag, an argument or the scene of a grid point refused. `cargo xtask` exits
/// with 2 for it, as `floc` does (clap's own errors too), and with 1 for any other failure.
#[derive(Debug)]
struct BadInput(anyhow::Error);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

impl std::error::Error for BadInput {}

/// Marks the error of a result as bad input.
trait Input<T> {
    fn input(self) -> Result<T>;
}

impl<T> Input<T> for Result<T> {
    fn input(self) -> Result<T> {
        self.map_err(|e| anyhow::Error::new(BadInput(e)))
    }
}

/// The exit code of a failed task: 2 for bad input, else 1.
fn exit_code(e: &anyhow::Error) -> i32 {
    if e.chain().any(|c| c.is::<BadInput>()) {
        2
    } else {
        1
    }
}

/// Runs the task; an error is printed whole on one line (`error: what: why`), as `floc`
/// prints it, and sets the exit code.
fn main() {
    if let Err(e) = run(Cli::parse().command) {
        eprintln!("error: {e:#}");
        std::process::exit(exit_code(&e));
    }
}

fn run(task: Task) -> Result<()> {
    match task {
        Task::Bench(BenchArgs {
            task:
                Some(BenchTask::Strains {
                    repeat,
                    strains,
                    base,
                    fresh_states,
                    set,
                    base_set,
                    base_scene_set,
                    cell,
                }),
            ..
        }) => {
            let floc = floc_binary()?;
            // A relative --base is of the directory the command ran in, as typed.
            let base = base.map(std::path::absolute).transpose()?;
            if let Some(b) = base.as_ref().filter(|b| !b.is_file()) {
                return Err(anyhow::anyhow!("--base {}: no such file", b.display())).input();
            }
            bench_strains::run(
                &root(),
                &floc,
                &target_dir().join("bench-states"),
                &root().join("docs/bench.md"),
                &bench_strains::Options {
                    repeat,
                    strains,
                    base,
                    fresh_states,
                    sets: set,
                    base_sets: base_set,
                    base_scene_sets: base_scene_set,
                    cells: if cell.is_empty() {
                        bench_strains::CELLS.to_vec()
                    } else {
                        cell
                    },
                },
            )
        }
        Task::Bench(BenchArgs { steps, repeat, .. }) => bench(steps, repeat),
        Task::Sweep(args) => sweep_cmd(*args),
        Task::SteadyStudy { runs, out } => steady::study(&runs, &out),
        Task::MapsPage {
            sweep,
            out,
            records_only,
        } => maps_page::run(&sweep, &out, records_only),
        Task::SensitivityReport { dir, out } => sensitivity::report(&dir, &out),
        Task::Collapse {
            sources,
            model,
            alpha,
            out,
        } => {
            let sources = sources
                .iter()
                .map(|s| s.parse::<collapse::Source>())
                .collect::<Result<Vec<_>>>()
                .input()?;
            collapse::run(&sources, &model, alpha, &out)
        }
        Task::Shapes { runs, frames, out } => {
            if frames == 0 {
                return Err(anyhow::anyhow!("--frames 0: must be at least 1")).input();
            }
            shapes::report(&runs, frames, &out)
        }
        Task::Verify { quick, case, out } => verify::verify_cmd(&root(), quick, case.map(|c| c.values), out),
    }
}

/// `cargo xtask sweep [grid options] [--jobs N] [--shard I/N] [--out DIR] [--emit-slurm FILE
/// [--shards N]]`, `cargo xtask sweep merge [grid options] --out DIR SHARD_DIR...`.
fn sweep_cmd(args: SweepArgs) -> Result<()> {
    if let Some(SweepTask::Merge {
        grid,
        out,
        shard_dirs,
    }) = args.merge
    {
        let out = out.unwrap_or_else(|| root().join(sweep::default_out()));
        return sweep::merge(&grid.grid().input()?, &out, &shard_dirs);
    }
    let grid = args.grid.grid().input()?;
    // Every grid point's scene is checked before anything is built, scheduled or run.
    grid.validate_scenes().input()?;
    let out = args.out.unwrap_or_else(|| root().join(sweep::default_out()));
    if args.dry_run {
        let jobs = args
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        print!(
            "{}",
            sweep::dry_run(&grid, &out, jobs, args.shard.unwrap_or((1, 1)))?
        );
        return Ok(());
    }
    if let Some(file) = args.emit_slurm {
        let n = args
            .shards
            .unwrap_or_else(|| grid.cases().len())
            .min(grid.cases().len().max(1));
        let out = std::path::absolute(&out)?;
        sweep::emit_slurm(
            &file,
            &root(),
            &target_dir(),
            &args.grid.as_args(),
            &out,
            n,
            args.jobs.unwrap_or(1),
        )?;
        eprintln!(
            "sweep: wrote {} ({n} array tasks + a merge job); submit it with `bash {}`",
            file.display(),
            file.display()
        );
        return Ok(());
    }
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let floc = floc_binary()?;
    sweep::run(&floc, &grid, &out, jobs, args.shard.unwrap_or((1, 1)))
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
            return Err(anyhow::anyhow!("FLOC_BIN = {}: no such file", bin.display())).input();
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

/// The markers of `cargo xtask bench`'s section of docs/bench.md.
const BENCH_START: &str = "<!-- bench steps: generated by `cargo xtask bench`, do not edit -->";
const BENCH_END: &str = "<!-- end of bench steps -->";

/// `cargo xtask bench`: wall time per 1 000 steps and particle-steps per second (every
/// particle, walls included, as LAMMPS counts) of the reference cell and larger cells, on one
/// and two threads. Each case runs `--repeat` times (3 by default), one and two threads in
/// turn, and the fastest run is reported with the slowest beside it: on a shared machine
/// the fastest is the one least disturbed. Prints a Markdown table and writes it to
/// docs/bench.md.
fn bench(steps: u64, repeat: usize) -> Result<()> {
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
    let run_once = |name: &str, extra: &[String], threads: usize| -> Result<(f64, RunSummary)> {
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
            bail!("benchmark case `{name}` failed ({status})");
        }
        let s = RunSummary::read(&dir).with_context(|| format!("{}: no summary.json", dir.display()))??;
        let wall = s.wall_time_s.unwrap_or(t0.elapsed().as_secs_f64());
        Ok((wall, s))
    };
    let mut unit = String::from("unknown");
    for (name, extra) in &cases {
        let mut runs: [Vec<(f64, RunSummary)>; 2] = [Vec::new(), Vec::new()];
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
            if let Some(u) = &s.vector_unit {
                unit = u.clone();
            }
            let row = format!(
                "| {name} | {} | {threads} | {} | {:.3} | {:.3} | {:.3e} |\n",
                s.particles.map_or("null".into(), |p| p.total.to_string()),
                s.dem_substeps.map_or("null".into(), |d| d.to_string()),
                fastest.0 * 1000.0 / steps as f64,
                slowest * 1000.0 / steps as f64,
                s.particle_steps_per_s.unwrap_or(0.0)
            );
            eprint!("{row}");
            table.push_str(&row);
        }
    }
    let generated = format!(
        "{BENCH_START}\nWritten by `cargo xtask bench` ({steps} steps per case, {repeat} runs each, one and two threads in turn) on {}; pair loops in {unit} lanes.\n\
         LAMMPS 2025 (SPH + GRANULAR, serial) runs the reference cell at about 1.7e6 particle-steps/s on this kind of machine.\n\n{table}{BENCH_END}",
        verify::machine()
    );
    // Only this table's section is replaced: `bench strains` writes another.
    let path = root().join("docs/bench.md");
    let old = std::fs::read_to_string(&path).unwrap_or_default();
    let page = match bench_strains::section(&old, BENCH_START, BENCH_END) {
        Some(_) => bench_strains::splice(&old, BENCH_START, BENCH_END, &generated),
        // A page of the layout before the markers was this table alone.
        None => {
            let mut page = format!("# floc benchmark\n\n{generated}\n");
            if let Some(strains) = bench_strains::section(&old, bench_strains::START, bench_strains::END) {
                page = format!("{page}\n{strains}\n");
            }
            page
        }
    };
    std::fs::write(&path, page)?;
    println!("{table}");
    let _ = std::fs::remove_dir_all(&out);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::error::ErrorKind;

    #[test]
    fn bad_input_exits_2_through_any_context_and_reads_as_one_line() {
        use anyhow::Context;
        let e = sweep::Grid::preset("huge").input().context("sweep").unwrap_err();
        assert_eq!(exit_code(&e), 2);
        assert_eq!(format!("{e:#}"), "sweep: --preset huge: unknown (quick or paper)");
        assert_eq!(exit_code(&anyhow::anyhow!("disk full")), 1);
    }

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("xtask").chain(args.iter().copied()))
    }

    fn sweep_args(args: &[&str]) -> SweepArgs {
        match parse(args).unwrap().command {
            Task::Sweep(a) => *a,
            other => panic!("not a sweep: {other:?}"),
        }
    }

    /// The error of parsing `args` and then building the grid, as the user sees it.
    fn error(args: &[&str]) -> String {
        match parse(args) {
            Err(e) => e.to_string(),
            Ok(cli) => match cli.command {
                Task::Sweep(a) => match a.merge {
                    Some(SweepTask::Merge { grid, .. }) => grid.grid().unwrap_err().to_string(),
                    None => a.grid.grid().unwrap_err().to_string(),
                },
                other => panic!("parsed: {other:?}"),
            },
        }
    }

    /// A grid with a scene floc would refuse (at Ad 1e5 a JKR contact reaches beyond half the
    /// box) is refused by the sweep before it writes a SLURM script or a run folder.
    #[test]
    fn a_sweep_with_an_invalid_scene_writes_nothing() {
        let dir = std::env::temp_dir().join(format!("floc-xtask-invalid-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("paper.sbatch");
        let out = dir.join("sweep");
        let slurm = [
            "sweep",
            "--ad",
            "6e-4,1e5",
            "--out",
            out.to_str().unwrap(),
            "--emit-slurm",
        ];
        let e = sweep_cmd(sweep_args(&[&slurm[..], &[file.to_str().unwrap()]].concat()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`solids.surface_energy`") && e.contains("ad1e5"),
            "{e}"
        );
        assert!(!file.exists(), "a SLURM script was written for an invalid grid");
        let e = sweep_cmd(sweep_args(&slurm[..5])).unwrap_err().to_string();
        assert!(
            e.contains("`solids.surface_energy`") && e.contains("ad1e5"),
            "{e}"
        );
        assert!(!out.exists(), "a run folder was made for an invalid grid");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn help_works_for_every_task() {
        for args in [
            &["sweep", "--help"][..],
            &["sweep", "merge", "--help"],
            &["verify", "--help"],
            &["bench", "--help"],
            &["bench", "strains", "--help"],
        ] {
            let e = parse(args).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::DisplayHelp, "{args:?}: {e}");
        }
        let help = parse(&["sweep", "--help"]).unwrap_err().to_string();
        for flag in [
            "--preset",
            "--re",
            "--ad",
            "--alpha",
            "--model",
            "--seeds",
            "--time",
            "--jobs",
            "--shard",
            "--out",
            "--emit-slurm",
            "--shards",
        ] {
            assert!(help.contains(flag), "sweep --help lacks {flag}:\n{help}");
        }
    }

    #[test]
    fn bench_and_bench_strains_parse() {
        let Task::Bench(b) = parse(&["bench", "--steps", "200"]).unwrap().command else {
            panic!("not a bench")
        };
        assert!(b.task.is_none() && b.steps == 200 && b.repeat == 3);
        let Task::Bench(b) = parse(&[
            "bench",
            "strains",
            "--base",
            "w/floc-base",
            "--repeat",
            "2",
            "--base-set",
            "dem.contact_step_fraction=0.02",
            "--base-scene-set",
            "coupling.hydrodynamics=Some(BoundaryParticles)",
        ])
        .unwrap()
        .command
        else {
            panic!("not a bench")
        };
        let Some(BenchTask::Strains {
            repeat,
            strains,
            base,
            fresh_states,
            set,
            base_set,
            base_scene_set,
            ..
        }) = b.task
        else {
            panic!("not bench strains")
        };
        assert_eq!(base_scene_set, ["coupling.hydrodynamics=Some(BoundaryParticles)"]);
        let Task::Bench(b) = parse(&["bench", "strains", "--cell", "1.5:6e-3", "--cell", "15:0.006"])
            .unwrap()
            .command
        else {
            panic!("not a bench")
        };
        let Some(BenchTask::Strains { cell, .. }) = b.task else {
            panic!("not bench strains")
        };
        assert_eq!(cell, [(1.5, 6e-3), (15.0, 6e-3)]);
        let e = error(&["bench", "strains", "--cell", "50:6e-3"]);
        assert!(
            e.contains("--cell") && e.contains("50:6e-3") && e.contains("1.5:6e-3"),
            "{e}"
        );
        assert_eq!(
            (repeat, strains, base, fresh_states),
            (2, 2.0, Some(PathBuf::from("w/floc-base")), false)
        );
        assert!(set.is_empty() && base_set == ["dem.contact_step_fraction=0.02"]);
        // The step bench's options are not those of `bench strains`.
        assert!(parse(&["bench", "--steps", "10", "strains"]).is_err());
        let e = error(&["bench", "strains", "--strains", "0"]);
        assert!(e.contains("--strains") && e.contains('0'), "{e}");
    }

    #[test]
    fn each_bench_finds_its_section_of_the_bench_page() {
        let page = std::fs::read_to_string(root().join("docs/bench.md")).unwrap();
        let steps = bench_strains::section(&page, BENCH_START, BENCH_END).expect("bench's markers");
        let strains = bench_strains::section(&page, bench_strains::START, bench_strains::END)
            .expect("bench strains' markers");
        assert!(steps.contains("| reference cell (157 JKR primaries) |"));
        assert!(strains.contains("| Re 1.5, Ad 6e-3 |"));
        // Rewriting one section keeps the other and the prose between them.
        let again = bench_strains::splice(
            &page,
            BENCH_START,
            BENCH_END,
            &format!("{BENCH_START}\nx\n{BENCH_END}"),
        );
        assert!(again.contains(strains) && again.contains("`--base FLOC`") && !again.contains(steps));
    }

    #[test]
    fn equals_and_space_forms_give_the_same_grid() {
        let a = sweep_args(&["sweep", "--re=1.5,15", "--ad=6e-5", "--time=0.004"]);
        let b = sweep_args(&["sweep", "--re", "1.5,15", "--ad", "6e-5", "--time", "0.004"]);
        let (ga, gb) = (a.grid.grid().unwrap(), b.grid.grid().unwrap());
        assert_eq!(ga.re, vec![1.5, 15.0]);
        assert_eq!((ga.re, ga.ad, ga.time), (gb.re, gb.ad, gb.time));
        let p = sweep_args(&["sweep", "--preset", "paper", "--alpha", "4.2"])
            .grid
            .grid()
            .unwrap();
        assert!(p.until_steady && p.time == 20.0 && p.alpha == vec![4.2]);
    }

    #[test]
    fn every_error_names_the_flag_and_the_value() {
        for (args, flag, value) in [
            (&["sweep", "--re", "1.5,abc"][..], "--re", "abc"),
            (&["sweep", "--ad=-6e-4"], "--ad", "-0.0006"),
            (&["sweep", "--alpha", "0"], "--alpha", "0"),
            (&["sweep", "--model", "jkr,sticky"], "--model", "sticky"),
            (&["sweep", "--seeds", "0"], "--seeds", "0"),
            (&["sweep", "--time", "-1"], "--time", "-1"),
            (&["sweep", "--time", "soon"], "--time", "soon"),
            (&["sweep", "--jobs", "two"], "--jobs", "two"),
            (&["sweep", "--shard", "3/2"], "--shard", "3/2"),
            (&["sweep", "--shard", "1"], "--shard", "1"),
            (&["sweep", "--preset", "huge"], "--preset", "huge"),
            (&["sweep", "merge", "--re", "x", "d1"], "--re", "x"),
            (&["bench", "--steps", "0"], "--steps", "0"),
            (&["verify", "--case", ","], "--case", ","),
        ] {
            let e = error(args);
            assert!(e.contains(flag) && e.contains(value), "{args:?}: {e}");
        }
        let e = error(&["sweep", "--shards", "2"]);
        assert!(e.contains("--shards") && e.contains("--emit-slurm"), "{e}");
        let e = error(&["sweep", "--bogus", "1"]);
        assert!(e.contains("--bogus"), "{e}");
    }

    #[test]
    fn the_ci_and_slurm_command_lines_parse() {
        // .ci/run and scripts/slurm-test.sh.
        let a = sweep_args(&["sweep", "--out", "target/ci-sweep"]);
        assert_eq!(a.out, Some(PathBuf::from("target/ci-sweep")));
        assert_eq!(a.grid.grid().unwrap().cases().len(), 6);
        let Task::Verify { quick, case, out } = parse(&["verify", "--quick", "--out", "target/ci-verify"])
            .unwrap()
            .command
        else {
            panic!()
        };
        assert!(quick && case.is_none() && out == Some(PathBuf::from("target/ci-verify")));
        // `--case` reads as one list (it once panicked in clap: a Vec parser on a Vec field).
        let Task::Verify { case, .. } = parse(&["verify", "--case", "6, 8,13"]).unwrap().command else {
            panic!()
        };
        assert_eq!(
            case.map(|c| c.values),
            Some(vec!["6".to_string(), "8".into(), "13".into()])
        );
        assert!(
            parse(&["verify", "--case", ","]).is_err(),
            "an empty list is refused"
        );
        let grid = ["--re", "1.5,15", "--ad", "6e-5,6e-3", "--time", "0.004"];
        let mut emit = vec!["sweep"];
        emit.extend(grid);
        emit.extend([
            "--shards",
            "2",
            "--out",
            "w/cluster",
            "--emit-slurm",
            "w/sweep.sbatch",
        ]);
        let a = sweep_args(&emit);
        assert_eq!(
            (a.shards, a.emit_slurm.clone()),
            (Some(2), Some(PathBuf::from("w/sweep.sbatch")))
        );
        // The emitted script's shard and merge lines, with the grid options it repeats.
        let repeated = a.grid.as_args();
        assert_eq!(
            repeated,
            [
                "--preset",
                "quick",
                "--re",
                "1.5,15",
                "--ad",
                "6e-5,6e-3",
                "--time",
                "0.004"
            ]
        );
        let mut shard: Vec<&str> = vec!["sweep"];
        shard.extend(repeated.iter().map(String::as_str));
        shard.extend(["--jobs", "2", "--shard", "2/2", "--out", "w/cluster/shard-2"]);
        let s = sweep_args(&shard);
        assert_eq!((s.jobs, s.shard), (Some(2), Some((2, 2))));
        assert_eq!(
            s.grid.grid().unwrap().cases().len(),
            a.grid.grid().unwrap().cases().len()
        );
        let mut merge: Vec<&str> = vec!["sweep", "merge"];
        merge.extend(repeated.iter().map(String::as_str));
        merge.extend(["--out", "w/cluster", "w/cluster/shard-1", "w/cluster/shard-2"]);
        let Some(SweepTask::Merge {
            grid,
            out,
            shard_dirs,
        }) = sweep_args(&merge).merge
        else {
            panic!("not a merge")
        };
        assert_eq!(grid.grid().unwrap().ad, vec![6e-5, 6e-3]);
        assert_eq!(out, Some(PathBuf::from("w/cluster")));
        assert_eq!(shard_dirs.len(), 2);
        // A merge needs its shard folders.
        assert!(error(&["sweep", "merge", "--out", "o"]).contains("SHARD_DIR"));
    }

    #[test]
    fn the_docs_point_only_into_the_repository() {
        let mut files = vec![root().join("README.md"), root().join("Cargo.toml")];
        for e in std::fs::read_dir(root().join("docs")).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "md") {
                files.push(p);
            }
        }
        for f in &files {
            let text = std::fs::read_to_string(f).unwrap();
            for bad in ["../shared", "spec/", "example.invalid"] {
                assert!(!text.contains(bad), "{} cites `{bad}`", f.display());
            }
        }
        let cff = std::fs::read_to_string(root().join("CITATION.cff")).unwrap();
        // The cited version is the workspace's.
        let version = format!("\nversion: {}\n", env!("CARGO_PKG_VERSION"));
        assert!(cff.starts_with("cff-version: 1.2.0") && cff.contains(&version));
    }

    #[test]
    fn bench_keeps_the_hand_written_sections_of_its_page() {
        // Both benches replace only their own marked sections: the hand-written
        // measurements must lie outside them.
        let ours = std::fs::read_to_string(root().join("docs/bench.md")).unwrap();
        let kept = ours
            .find("## Measurements behind design choices")
            .expect("docs/bench.md lost its hand-written section");
        for (start, end) in [
            (BENCH_START, BENCH_END),
            (bench_strains::START, bench_strains::END),
        ] {
            let (a, b) = (ours.find(start).unwrap(), ours.find(end).unwrap());
            assert!(!(a..b).contains(&kept), "the kept section is inside {start}");
        }
    }
}
