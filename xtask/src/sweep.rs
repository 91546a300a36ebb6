//! `cargo xtask sweep`: Re × Ad × α × adhesion-model grids of shear-cell runs, resumable, in
//! parallel, with the tables and regime maps of each α and model.
//!
//! Every case is a plain scene file `cases/<name>/scene-in.ron` run by `floc run`; a case whose
//! `summary.json` says `"status": "ok"` is never rerun, and an interrupted one continues from
//! its checkpoint (`floc resume`, every tenth of the case's time). α is given in the reference study's
//! per cent (its 4.2 % holds 157 primaries in the reference cell, so N = round(157 α / 4.2)).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use serde::Deserialize;

/// The shear rate γ̇ = U/H = Re μ/(ρ H²) of the reference cell at `re`, 1/s (25 Re with its
/// water and H = 0.2 mm).
pub fn shear_rate(re: f64) -> f64 {
    let scene = floc_core::Scene::embedded_default();
    let f = scene.fluid.expect("the reference cell has a fluid");
    let h = scene.domain.size[1];
    re * f.viscosity / (f.density * h * h)
}

/// One case of the grid.
#[derive(Clone, Debug)]
pub struct Case {
    /// `floc` or `reference` (docs/model.md §9).
    pub settings: String,
    pub model: String,
    pub alpha: f64,
    pub re: f64,
    pub ad: f64,
    pub seed: u64,
}

impl Case {
    pub fn name(&self) -> String {
        format!(
            "{}{}-a{}-re{}-ad{:e}-s{}",
            settings_prefix(&self.settings),
            self.model,
            self.alpha,
            self.re,
            self.ad,
            self.seed
        )
    }

    pub fn primaries(&self) -> u32 {
        (157.0 * self.alpha / 4.2).round() as u32
    }
}

/// The prefix of case names and table files of a settings bundle: none for floc's own, so
/// that a floc sweep keeps its names.
pub fn settings_prefix(settings: &str) -> &'static str {
    if settings == "reference" {
        "ref-"
    } else {
        ""
    }
}

/// Sweep settings.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Named settings, `floc` and/or `reference` (docs/model.md §9).
    pub settings: Vec<String>,
    pub re: Vec<f64>,
    pub ad: Vec<f64>,
    pub alpha: Vec<f64>,
    pub model: Vec<String>,
    pub seeds: u64,
    /// Simulated time per case, s (unless `strains` is given).
    pub time: f64,
    /// Shear strains γ̇ t per case instead of a time: the same number of strains at every Re.
    pub strains: Option<f64>,
    /// Stop a case once ⟨n⟩ is steady.
    pub until_steady: bool,
}

impl Grid {
    pub fn preset(name: &str) -> Result<Grid> {
        match name {
            // Reduced grid, 0.2 s per case: a few minutes on 2 cores.
            "quick" => Ok(Grid {
                settings: vec!["floc".into()],
                re: vec![1.5, 15.0],
                ad: vec![6e-5, 6e-4, 6e-3],
                alpha: vec![4.2],
                model: vec!["jkr".into()],
                seeds: 1,
                time: 0.2,
                strains: None,
                until_steady: false,
            }),
            // The reference study's grid, each case until steady, 1 000 shear strains at most
            // (docs/steady.md: the most adhesive Re 15 cell is steady after about 550).
            "paper" => Ok(Grid {
                settings: vec!["floc".into()],
                re: vec![1.5, 5.0, 15.0, 50.0, 150.0],
                ad: vec![6e-5, 2e-4, 6e-4, 2e-3, 6e-3],
                alpha: vec![1.2, 2.4, 4.2],
                model: vec!["jkr".into(), "dmt".into()],
                seeds: 1,
                time: 20.0,
                strains: Some(1000.0),
                until_steady: true,
            }),
            other => bail!("--preset {other}: unknown (quick or paper)"),
        }
    }

    pub fn validate(&self) -> Result<()> {
        for (key, list) in [("--re", &self.re), ("--ad", &self.ad), ("--alpha", &self.alpha)] {
            if list.is_empty() {
                bail!("{key}: the list is empty");
            }
            if let Some(v) = list.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                bail!("{key}: {v} must be > 0");
            }
        }
        if self.model.is_empty() {
            bail!("--model: the list is empty");
        }
        if self.settings.is_empty() {
            bail!("--settings: the list is empty");
        }
        if let Some(m) = self
            .settings
            .iter()
            .find(|m| !matches!(m.as_str(), "floc" | "reference"))
        {
            bail!("--settings: unknown settings `{m}` (floc or reference)");
        }
        if let Some(m) = self
            .model
            .iter()
            .find(|m| !matches!(m.as_str(), "jkr" | "dmt" | "hertz"))
        {
            bail!("--model: unknown model `{m}` (jkr, dmt or hertz)");
        }
        if self.seeds == 0 {
            bail!("--seeds: must be at least 1");
        }
        if !self.time.is_finite() || self.time <= 0.0 {
            bail!("--time: {} must be > 0 s", self.time);
        }
        if let Some(n) = self.strains {
            if !n.is_finite() || n <= 0.0 {
                bail!("--strains: {n} must be > 0");
            }
        }
        Ok(())
    }

    /// Simulated time of a case at `re`, s: `time`, or `strains` / γ̇ with γ̇ = U/H =
    /// Re μ/(ρ H²) in the reference cell.
    pub fn case_time(&self, re: f64) -> f64 {
        match self.strains {
            Some(n) => n / shear_rate(re),
            None => self.time,
        }
    }

    pub fn cases(&self) -> Vec<Case> {
        let mut v = Vec::new();
        for settings in &self.settings {
            for model in &self.model {
                for &alpha in &self.alpha {
                    for &re in &self.re {
                        for &ad in &self.ad {
                            for seed in 1..=self.seeds {
                                v.push(Case {
                                    settings: settings.clone(),
                                    model: model.clone(),
                                    alpha,
                                    re,
                                    ad,
                                    seed,
                                });
                            }
                        }
                    }
                }
            }
        }
        v
    }
}

pub(crate) fn scene_text(c: &Case, g: &Grid) -> String {
    let model = match c.model.as_str() {
        "jkr" => "Jkr",
        "dmt" => "Dmt",
        _ => "Hertz",
    };
    let (settings, sph, solids_extra) = if c.settings == "reference" {
        (
            "    // The reference study's setup as literally as floc runs it (docs/model.md §9).\n    settings: Reference,\n",
            "    sph: (sound_speed: Fixed(1.0), top_wall_particles: Frozen, wall_velocity: Prescribed),\n".to_string(),
            format!(", young_modulus: {:e}", reference_young_modulus(c)),
        )
    } else {
        (
            "",
            "    // c0 = 10 U_max keeps Ma = 0.1 at every Re (the reference c0 = 1 m/s gives Ma 0.75 at Re 150).\n    sph: (sound_speed: MachFactor(10.0)),\n".to_string(),
            String::new(),
        )
    };
    format!(
        "// Sweep case {name}: written by `cargo xtask sweep`; rerun with `floc run` on this file.\n(\n    name: \"{name}\",\n    seed: {seed},\n{settings}    walls: Some((top: Reynolds({re:?}))),\n    solids: Some((amount: Count({n}), adhesion: {model}, surface_energy: AdhesionNumber({ad:e}){solids_extra})),\n{sph}    time: (end: Time({t:?}), until_steady: {us}),\n    output: (sample_interval: {si:e}, checkpoint_interval: Some({ci:e})),\n)\n",
        name = c.name(),
        seed = 1000 + c.seed,
        re = c.re,
        n = c.primaries(),
        ad = c.ad,
        t = g.case_time(c.re),
        us = g.until_steady,
        // A sample per strain over 1 000 strains; 200 samples a case of a given time.
        si = g.case_time(c.re) / g.strains.map_or(200.0, |n| n.max(200.0)),
        ci = g.case_time(c.re) / 10.0,
    )
}

/// The solids' Young's modulus the reference settings give case `c` (it depends on the wall
/// speed, so on Re: docs/model.md §9), from floc-core's own rule.
fn reference_young_modulus(c: &Case) -> f64 {
    let mut scene = floc_core::Scene::embedded_default();
    scene.walls.as_mut().unwrap().top = floc_core::scene::TopWall::Reynolds(c.re);
    let solids = scene.solids.as_mut().unwrap();
    solids.amount = floc_core::scene::Amount::Count(c.primaries());
    floc_coupling::settings::apply(&scene, floc_core::Settings::Reference)
        .ok()
        .and_then(|s| s.solids.map(|s| s.young_modulus))
        // No decade holds: the case's own validation will say why.
        .unwrap_or(floc_core::settings::REFERENCE_YOUNG_MODULUS)
}

/// FNV-1a, 64 bits, of `bytes` (the same hash `floc run` records in summary.json as
/// `scene_file_fnv1a64`).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A case's identity: the FNV-1a 64 hash of its whole scene text, 16 hex digits.
pub(crate) fn scene_hash(text: &str) -> String {
    format!("{:016x}", fnv1a64(text.as_bytes()))
}

/// The version of summary.json's layout this sweep reads (`schema_version`).
const SUMMARY_SCHEMA_VERSION: u32 = 1;

/// The fields of a case's summary.json that the sweep reads. Every data field must be present
/// (null where floc writes null): a renamed or missing field makes the summary unreadable,
/// with the field's name, and the case counts as failed — never as a case not run. Only the
/// two fields older flocs did not write may be absent: `schema_version` (then 0, the layout
/// before versions, whose data fields are those of 1) and `scene_file_fnv1a64` (then the
/// case's identity is its scene-in.ron alone), so that a finished sweep is not rerun whole.
#[derive(Debug, Deserialize)]
struct CaseSummary {
    #[serde(default)]
    schema_version: u32,
    status: String,
    #[serde(deserialize_with = "Option::deserialize")]
    error: Option<String>,
    #[serde(deserialize_with = "Option::deserialize")]
    n_star: Option<f64>,
    #[serde(deserialize_with = "Option::deserialize")]
    rg_star: Option<f64>,
    #[serde(deserialize_with = "Option::deserialize")]
    shape: Option<String>,
    #[serde(default)]
    scene_file_fnv1a64: Option<String>,
    /// Figures of the run for the cases table (absent from older summaries).
    #[serde(default)]
    steps: Option<u64>,
    #[serde(default)]
    dt_s: Option<f64>,
    #[serde(default)]
    dem_substeps: Option<u32>,
    #[serde(default)]
    wall_time_s: Option<f64>,
    #[serde(default)]
    steady: Option<bool>,
    #[serde(default)]
    fluid_peaks: Option<FluidPeaks>,
    /// The window n* is averaged over: the steady window, or the last quarter of an unsteady run.
    #[serde(default)]
    steady_window: Option<Window>,
    #[serde(default)]
    average_window: Option<Window>,
}

/// A window of samples in summary.json.
#[derive(Clone, Copy, Debug, Deserialize)]
pub(crate) struct Window {
    pub start_time_s: f64,
    pub end_time_s: f64,
}

/// The fluid's extremes over a run's samples (summary.json `fluid_peaks`).
#[derive(Clone, Copy, Debug, serde::Deserialize)]
struct FluidPeaks {
    max_mach: f64,
    max_density_deviation: f64,
    max_mean_density_drift: f64,
    /// The drift the sheared lattice and the dynamic pressure explain (model §6).
    #[serde(default)]
    mean_density_bound: Option<f64>,
}

/// One row per case of the grid that has a summary: what it cost and how far the fluid
/// strayed from incompressibility (`cases.csv` and the cases table of index.md).
fn cases_table(grid: &Grid, out: &Path) -> Result<String> {
    let mut csv = String::from(
        "case,status,steps,dt_s,dem_substeps,max_mach,max_density_deviation,max_mean_density_drift,mean_density_bound,wall_time_s,n_star,steady\n",
    );
    let mut md = String::from(
        "\n## Cases\n\n| case | status | steps | Δt (s) | DEM sub-steps | largest Mach | largest \\|ρ/ρ0 − 1\\| | largest \\|mean ρ/ρ0 − 1\\| | its bound | wall time (s) | n* | steady |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or_else(|| "–".to_string(), f);
    for c in grid.cases() {
        let Some(Ok(s)) = read_summary(&out.join("cases").join(c.name())) else {
            continue;
        };
        let peaks = s.fluid_peaks;
        let cells = [
            s.steps.map_or("–".into(), |v| v.to_string()),
            opt(s.dt_s, &|v| format!("{v:.3e}")),
            s.dem_substeps.map_or("–".into(), |v| v.to_string()),
            opt(peaks.map(|p| p.max_mach), &|v| format!("{v:.3}")),
            opt(peaks.map(|p| p.max_density_deviation), &|v| format!("{v:.2e}")),
            opt(peaks.map(|p| p.max_mean_density_drift), &|v| format!("{v:.2e}")),
            opt(peaks.and_then(|p| p.mean_density_bound), &|v| format!("{v:.2e}")),
            opt(s.wall_time_s, &|v| format!("{v:.0}")),
            opt(s.n_star, &|v| format!("{v:.4}")),
            s.steady.map_or("–".into(), |v| v.to_string()),
        ];
        let _ = writeln!(
            csv,
            "{},{},{}",
            c.name(),
            s.status,
            cells.join(",").replace('–', "")
        );
        let _ = writeln!(md, "| {} | {} | {} |", c.name(), s.status, cells.join(" | "));
    }
    std::fs::write(out.join("cases.csv"), csv)?;
    Ok(md)
}

/// Reads `dir/summary.json`: none if there is none.
fn read_summary(dir: &Path) -> Option<Result<CaseSummary, String>> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    Some(
        serde_json::from_str::<CaseSummary>(&text)
            .map_err(|e| format!("summary.json unreadable: {e}"))
            .and_then(|s| {
                if s.schema_version <= SUMMARY_SCHEMA_VERSION {
                    Ok(s)
                } else {
                    Err(format!(
                        "summary.json has schema_version {} (this sweep reads {SUMMARY_SCHEMA_VERSION})",
                        s.schema_version
                    ))
                }
            }),
    )
}

/// Result of a finished case.
#[derive(Clone, Debug, Default)]
pub(crate) struct Outcome {
    n_star: Option<f64>,
    rg_star: Option<f64>,
    shape: Option<String>,
    /// Whether the run reached its steady state (else n* is its last quarter's mean).
    steady: bool,
    /// The window n* and R_g* are averaged over (steady, or the last quarter).
    window: Option<Window>,
    /// Standard errors of n* and R_g* within the run, batch means over `window`: filled by
    /// [`Outcome::with_errors`] where the tables need them, not by [`case_state`].
    n_star_se: Option<f64>,
    rg_star_se: Option<f64>,
}

impl Outcome {
    /// The outcome with its within-run errors, from one read of `dir/timeseries.csv`.
    fn with_errors(mut self, dir: &Path) -> Outcome {
        if let Some(w) = self.window {
            if let [n, rg] = batch_means_se(dir, &["n_star", "rg_star"], w)[..] {
                (self.n_star_se, self.rg_star_se) = (n, rg);
            }
        }
        self
    }
}

/// Batches of the batch-means standard error.
const BATCHES: usize = 10;

/// Standard errors of the means of `columns` of `dir/timeseries.csv` over `w` (one per
/// column, `None` where it is missing or the window too short), by the method of batch means:
/// the window's samples in [`BATCHES`] consecutive batches, SE = sd(batch means) / √BATCHES
/// (successive samples of ⟨n⟩ are correlated, so sd/√samples would understate it).
pub(crate) fn batch_means_se(dir: &Path, columns: &[&str], w: Window) -> Vec<Option<f64>> {
    let Ok(text) = std::fs::read_to_string(dir.join("timeseries.csv")) else {
        return vec![None; columns.len()];
    };
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let Some(it) = head.iter().position(|h| *h == "time_s") else {
        return vec![None; columns.len()];
    };
    let rows: Vec<Vec<&str>> = lines
        .map(|l| l.split(',').collect::<Vec<&str>>())
        .filter(|f| {
            f.get(it)
                .and_then(|t| t.parse::<f64>().ok())
                .is_some_and(|t| t >= w.start_time_s - 1e-12 && t <= w.end_time_s + 1e-12)
        })
        .collect();
    columns
        .iter()
        .map(|c| {
            let iv = head.iter().position(|h| h == c)?;
            let y: Vec<f64> = rows.iter().filter_map(|f| f.get(iv)?.parse().ok()).collect();
            batch_means_of(&y)
        })
        .collect()
}

/// The batch-means standard error of the mean of `y` (see [`batch_means_se`]).
fn batch_means_of(y: &[f64]) -> Option<f64> {
    let per = y.len() / BATCHES;
    if per == 0 {
        return None;
    }
    let means: Vec<f64> = y
        .chunks_exact(per)
        .take(BATCHES)
        .map(|b| b.iter().sum::<f64>() / per as f64)
        .collect();
    let (_, sd) = mean_sd(&means);
    Some(sd / (BATCHES as f64).sqrt())
}

/// Where a case folder stands against the scene the grid gives it.
#[derive(Clone, Debug)]
pub(crate) enum CaseState {
    /// No outputs.
    NotRun,
    /// Outputs of another scene (the reason says which difference).
    Stale(String),
    /// Finished, of this scene.
    Ok(Outcome),
    /// Failed (or unreadable), of this scene: the error.
    Failed(String),
    /// Stopped with a checkpoint to continue from.
    Interrupted,
}

/// The first line where two texts differ, as "`old` → `new`".
fn first_difference(old: &str, new: &str) -> String {
    let (mut a, mut b) = (old.lines(), new.lines());
    loop {
        match (a.next(), b.next()) {
            (Some(x), Some(y)) if x == y => continue,
            (None, None) => return "the same lines".into(),
            (x, y) => {
                return format!(
                    "`{}` → `{}`",
                    x.map_or("(end)", str::trim),
                    y.map_or("(end)", str::trim)
                )
            }
        }
    }
}

/// The state of case folder `dir`, whose scene should be `scene` (the text the grid writes).
pub(crate) fn case_state(dir: &Path, scene: &str) -> CaseState {
    let want = scene_hash(scene);
    let has = |f: &str| dir.join(f).exists();
    match std::fs::read_to_string(dir.join("scene-in.ron")) {
        Ok(old) if scene_hash(&old) != want => {
            return CaseState::Stale(format!(
                "its scene changed ({}, scene hash {} → {want})",
                first_difference(&old, scene),
                scene_hash(&old)
            ))
        }
        Ok(_) => {}
        Err(_) if has("summary.json") || has("checkpoint.json") || has("timeseries.csv") => {
            return CaseState::Stale("its folder holds outputs but no scene-in.ron".into())
        }
        Err(_) => return CaseState::NotRun,
    }
    match read_summary(dir) {
        Some(Ok(s)) => match s.scene_file_fnv1a64 {
            Some(h) if h != want => CaseState::Stale(format!(
                "its summary.json is of another scene (hash {h}, not {want})"
            )),
            _ if s.status == "ok" => CaseState::Ok(Outcome {
                n_star: s.n_star,
                rg_star: s.rg_star,
                shape: s.shape,
                steady: s.steady.unwrap_or(false),
                window: s.steady_window.or(s.average_window),
                ..Outcome::default()
            }),
            _ if s.status == "interrupted" && has("checkpoint.json") => CaseState::Interrupted,
            _ => CaseState::Failed(
                s.error
                    .unwrap_or_else(|| format!("summary.json says \"status\": \"{}\"", s.status)),
            ),
        },
        Some(Err(e)) => CaseState::Failed(e),
        None if has("checkpoint.json") => CaseState::Interrupted,
        None => match std::fs::read_to_string(dir.join("stderr.txt")) {
            // floc ended without a summary: its last words say why.
            Ok(err) if !err.trim().is_empty() => CaseState::Failed(format!(
                "no summary.json; stderr.txt ends: {}",
                err.lines()
                    .rev()
                    .find(|l| !l.trim().is_empty())
                    .unwrap_or("")
                    .trim()
            )),
            _ => CaseState::NotRun,
        },
    }
}

/// Runs the grid's cases (slice `shard` = (i, n): every case k with k mod n = i − 1). A case
/// is its whole scene text: one finished with that scene is kept, one of another scene (an
/// earlier sweep with other settings into the same folder) is cleared and rerun from
/// scratch, one with a checkpoint and no final summary continues from it. Fails, after the
/// tables are written, when any case failed.
pub fn run(floc: &Path, grid: &Grid, out: &Path, jobs: usize, shard: (usize, usize)) -> Result<()> {
    grid.validate()?;
    let cases: Vec<Case> = grid
        .cases()
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % shard.1 == shard.0 - 1)
        .map(|(_, c)| c)
        .collect();
    std::fs::create_dir_all(out.join("cases"))?;
    let mut todo: Vec<(Case, bool)> = Vec::new();
    for c in &cases {
        let dir = out.join("cases").join(c.name());
        match case_state(&dir, &scene_text(c, grid)) {
            CaseState::Ok(_) => {}
            CaseState::Stale(why) => {
                eprintln!(
                    "sweep: case {}: {why}; rerunning it from scratch (its old outputs removed)",
                    c.name()
                );
                std::fs::remove_dir_all(&dir)
                    .with_context(|| format!("cannot clear stale case folder {}", dir.display()))?;
                todo.push((c.clone(), false));
            }
            CaseState::Interrupted => todo.push((c.clone(), true)),
            CaseState::Failed(_) | CaseState::NotRun => todo.push((c.clone(), false)),
        }
    }
    eprintln!(
        "sweep: {} cases, {} to run, {jobs} at a time, into {}",
        cases.len(),
        todo.len(),
        out.display()
    );
    let queue = Arc::new(Mutex::new(todo.clone()));
    let done = Arc::new(Mutex::new(0usize));
    let running = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let start = Instant::now();
    let total = todo.len();
    let handles: Vec<_> = (0..jobs.max(1))
        .map(|_| {
            let running = running.clone();
            let (queue, done, floc, out, grid) = (
                queue.clone(),
                done.clone(),
                floc.to_path_buf(),
                out.to_path_buf(),
                grid.clone(),
            );
            std::thread::spawn(move || loop {
                let Some((case, resume)) = queue.lock().unwrap().pop() else {
                    break;
                };
                running.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let dir = out.join("cases").join(case.name());
                let _ = std::fs::create_dir_all(&dir);
                let scene = dir.join("scene-in.ron");
                let mut cmd = Command::new(&floc);
                if resume {
                    // An interrupted case (of this very scene) continues from its checkpoint.
                    cmd.arg("resume").arg(&dir).args(["--threads", "1"]);
                } else {
                    let _ = std::fs::write(&scene, scene_text(&case, &grid));
                    // --force: the folder may hold the outputs of this case's failed run,
                    // which floc run would otherwise refuse to replace.
                    cmd.arg("run")
                        .arg(&scene)
                        .arg("--out")
                        .arg(&dir)
                        .args(["--threads", "1", "--force"]);
                }
                let status = cmd
                    .stderr(
                        std::fs::File::create(dir.join("stderr.txt"))
                            .map(std::process::Stdio::from)
                            .unwrap_or(std::process::Stdio::null()),
                    )
                    .stdout(std::process::Stdio::null())
                    .status();
                if let Err(e) = &status {
                    // floc did not start: say why where the case's errors go.
                    let _ = std::fs::write(
                        dir.join("stderr.txt"),
                        format!("cannot start {}: {e}\n", floc.display()),
                    );
                }
                let mut d = done.lock().unwrap();
                *d += 1;
                let now_running = running.fetch_sub(1, std::sync::atomic::Ordering::SeqCst) - 1;
                let elapsed = start.elapsed().as_secs_f64();
                let eta = elapsed / *d as f64 * (total - *d) as f64;
                let ok = matches!(status, Ok(s) if s.success());
                eprintln!(
                    "sweep: {}/{total} done, {now_running} running, ETA {eta:.0} s (last: {} {})",
                    *d,
                    case.name(),
                    if ok { "ok" } else { "FAILED, see its stderr.txt" }
                );
            })
        })
        .collect();
    for h in handles {
        let _ = h.join();
    }
    let failed = report(grid, out)?;
    fail_if_any(&failed, out)
}

/// An error naming every failed case (also listed in index.md), or Ok.
fn fail_if_any(failed: &[(String, String)], out: &Path) -> Result<()> {
    if failed.is_empty() {
        return Ok(());
    }
    eprintln!("sweep: {} cases FAILED:", failed.len());
    for (name, e) in failed {
        eprintln!("  {name}: {e}");
    }
    bail!(
        "{} cases failed (listed above and in {}; each folder's stderr.txt has the details)",
        failed.len(),
        out.join("index.md").display()
    )
}

/// Quotes `s` for bash (single quotes).
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// `--emit-slurm FILE`: writes a bash script that submits the grid to SLURM as a job array of
/// `shards` tasks (task I runs `xtask sweep <grid> --shard I/shards` into `OUT/shard-I`, with
/// `cpus` cases at a time) and a merge job that runs after every task succeeded and writes the
/// tables and maps into `OUT`. `bash FILE` builds the binaries once on the submit host and
/// submits; extra sbatch options (partition, account, time) go in `FLOC_SBATCH_OPTS`.
pub fn emit_slurm(
    file: &Path,
    root: &Path,
    target: &Path,
    grid_args: &[String],
    out: &Path,
    shards: usize,
    cpus: usize,
) -> Result<()> {
    let grid: Vec<String> = grid_args.iter().map(|a| shell_quote(a)).collect();
    let script = format!(
        r#"#!/usr/bin/env bash
# floc sweep on SLURM, written by `cargo xtask sweep --emit-slurm`.
#   bash THIS_FILE             builds once, then submits {shards} array tasks and a merge job
#   FLOC_SBATCH_OPTS="--partition=p --time=2:00:00" bash THIS_FILE   adds sbatch options
# Task I runs shard I/{shards} of the grid into OUT/shard-I (resumable: resubmitting skips
# finished cases); the merge job, after every task succeeded, writes OUT/index.md, the tables
# and the maps.
set -euo pipefail
REPO={repo}
TARGET={target}
OUT={out}
SHARDS={shards}
CPUS={cpus}
GRID=({grid})
XTASK="$TARGET/release/xtask"
export FLOC_BIN="$TARGET/release/floc"
case "${{1:-submit}}" in
shard)
    exec "$XTASK" sweep "${{GRID[@]}}" --jobs "$CPUS" --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --out "$OUT/shard-$SLURM_ARRAY_TASK_ID"
    ;;
merge)
    dirs=()
    for i in $(seq 1 "$SHARDS"); do dirs+=("$OUT/shard-$i"); done
    exec "$XTASK" sweep merge "${{GRID[@]}}" --out "$OUT" "${{dirs[@]}}"
    ;;
submit)
    (cd "$REPO" && CARGO_TARGET_DIR="$TARGET" cargo build --release -p xtask -p floc)
    mkdir -p "$OUT/slurm"
    read -r -a extra <<< "${{FLOC_SBATCH_OPTS:-}}"
    array=$(sbatch --parsable "${{extra[@]}}" --job-name=floc-sweep --array="1-$SHARDS"         --cpus-per-task="$CPUS" --output="$OUT/slurm/shard-%a.out" "$0" shard)
    array=${{array%%;*}}
    merge=$(sbatch --parsable "${{extra[@]}}" --job-name=floc-merge --dependency="afterok:$array"         --output="$OUT/slurm/merge.out" "$0" merge)
    echo "submitted job array $array ($SHARDS tasks) and merge job ${{merge%%;*}}; results in $OUT/index.md"
    ;;
*)
    echo "usage: bash $0 [submit|shard|merge]" >&2
    exit 2
    ;;
esac
"#,
        repo = shell_quote(&root.display().to_string()),
        target = shell_quote(&target.display().to_string()),
        out = shell_quote(&out.display().to_string()),
        grid = grid.join(" "),
    );
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(file, script).with_context(|| format!("writing {}", file.display()))?;
    Ok(())
}

/// `sweep merge`: gathers the case folders of several shard outputs into `out` and writes the
/// tables and maps of the grid. A case is taken from the first shard where it finished ok with
/// the grid's scene, else from the first where it failed with it (so that its error shows);
/// copies of another scene are never taken. Fails when a case failed or is missing.
pub fn merge(grid: &Grid, out: &Path, shards: &[PathBuf]) -> Result<()> {
    grid.validate()?;
    if shards.is_empty() {
        bail!("sweep merge: give the shard folders to merge");
    }
    std::fs::create_dir_all(out.join("cases"))?;
    let mut missing = Vec::new();
    for case in grid.cases() {
        let scene = scene_text(&case, grid);
        let target = out.join("cases").join(case.name());
        if matches!(case_state(&target, &scene), CaseState::Ok(_)) {
            continue;
        }
        let mut failed_copy: Option<PathBuf> = None;
        let mut ok_copy: Option<PathBuf> = None;
        for shard in shards {
            let source = shard.join("cases").join(case.name());
            match case_state(&source, &scene) {
                CaseState::Ok(_) => {
                    ok_copy = Some(source);
                    break;
                }
                CaseState::Failed(_) if failed_copy.is_none() => failed_copy = Some(source),
                CaseState::Stale(why) => eprintln!("sweep merge: {} not taken: {why}", source.display()),
                _ => {}
            }
        }
        match ok_copy.or(failed_copy) {
            Some(source) => {
                if target.exists() {
                    std::fs::remove_dir_all(&target)
                        .with_context(|| format!("cannot clear {}", target.display()))?;
                }
                copy_dir(&source, &target)?;
            }
            None if matches!(case_state(&target, &scene), CaseState::Failed(_)) => {}
            None => missing.push((case.name(), "in no shard folder".to_string())),
        }
    }
    let mut failed = report(grid, out)?;
    failed.extend(missing);
    fail_if_any(&failed, out)
}

pub(crate) fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_dir(&entry.path(), &dest)?;
        } else {
            std::fs::copy(entry.path(), &dest)
                .with_context(|| format!("cannot copy {}", entry.path().display()))?;
        }
    }
    Ok(())
}

/// Upper bound of n* of the low regime (exclusive) and of the intermediate one (inclusive).
const LOW_BELOW: f64 = 0.015;
const HIGH_ABOVE: f64 = 0.1;

fn regime(n_star: f64) -> &'static str {
    if n_star < LOW_BELOW {
        "low"
    } else if n_star <= HIGH_ABOVE {
        "intermediate"
    } else {
        "high"
    }
}

/// Mean and population standard deviation.
pub(crate) fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt())
}

/// Sample standard deviation (n − 1 in the denominator); `None` below two values.
pub(crate) fn sample_sd(v: &[f64]) -> Option<f64> {
    let n = v.len();
    if n < 2 {
        return None;
    }
    let m = v.iter().sum::<f64>() / n as f64;
    Some((v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt())
}

/// A cell's estimate of one quantity over its seeds.
#[derive(Clone, Copy, Debug)]
struct Estimate {
    mean: f64,
    /// Standard error: over seeds (sample sd/√k) with two or more, else the one run's batch
    /// means; `None` when neither is known.
    se: Option<f64>,
    seeds: usize,
}

impl Estimate {
    fn of(values: &[f64], within: &[Option<f64>]) -> Option<Estimate> {
        let k = values.len();
        if k == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / k as f64;
        let se = if k >= 2 {
            sample_sd(values).map(|sd| sd / (k as f64).sqrt())
        } else {
            within.first().copied().flatten()
        };
        Some(Estimate { mean, se, seeds: k })
    }

    /// Whether mean ± 2 SE reaches across a regime threshold of n*.
    fn regime_uncertain(&self) -> bool {
        let Some(se) = self.se else { return false };
        let (lo, hi) = (self.mean - 2.0 * se, self.mean + 2.0 * se);
        [LOW_BELOW, HIGH_ABOVE].iter().any(|&t| lo < t && hi >= t)
    }

    fn cell(&self) -> String {
        match self.se {
            Some(se) => format!("{:.3e} ± {se:.1e}", self.mean),
            None => format!("{:.3e}", self.mean),
        }
    }
}

/// The most frequent entry (the first of equals).
fn most_common(v: &[String]) -> Option<String> {
    let mut best: Option<(&String, usize)> = None;
    for x in v {
        let c = v.iter().filter(|y| *y == x).count();
        if best.is_none_or(|(_, bc)| c > bc) {
            best = Some((x, c));
        }
    }
    best.map(|(x, _)| x.clone())
}

/// Table and file tag of one settings × model × α map.
fn tag(settings: &str, model: &str, alpha: f64) -> String {
    format!("{}{model}-a{alpha}", settings_prefix(settings))
}

/// Writes the tables and maps of every settings, α and model from the case folders under
/// `out`, and returns the failed cases (name, error), which index.md lists. A case folder of
/// another scene than the grid's counts as not run.
pub fn report(grid: &Grid, out: &Path) -> Result<Vec<(String, String)>> {
    let mut failed: Vec<(String, String)> = Vec::new();
    let tables = out.join("tables");
    std::fs::create_dir_all(&tables)?;
    let mut index = String::from("# Sweep results\n\nRe rows from high to low, Ad columns from low to high (the reference study's orientation). Each value is the mean over seeds ± its standard error (over seeds with two or more, else batch means within the one run); a regime is uncertain (?) when mean ± 2 SE crosses a threshold (n* 0.015 or 0.1), and † marks a cell with a run that ended before its steady state.\n\n");
    let mut res: Vec<f64> = grid.re.clone();
    res.sort_by(|a, b| b.total_cmp(a));
    let mut ads: Vec<f64> = grid.ad.clone();
    ads.sort_by(|a, b| a.total_cmp(b));
    for settings in &grid.settings {
        for model in &grid.model {
            for &alpha in &grid.alpha {
                let tag = tag(settings, model, alpha);
                let (md, regimes) = map_tables(grid, out, settings, model, alpha, &res, &ads, &mut failed)?;
                std::fs::write(tables.join(format!("{tag}.md")), &md)?;
                let title = format!("{model}, α = {alpha} %, settings {settings}");
                let svg = map_svg(&title, &res, &ads, &regimes);
                std::fs::write(tables.join(format!("{tag}-map.svg")), &svg)?;
                crate::picture::write_png(&svg, &tables.join(format!("{tag}-map.png")))?;
                let _ = writeln!(index, "- [{model}, α = {alpha} %, settings {settings}](tables/{tag}.md): map [PNG](tables/{tag}-map.png) [SVG](tables/{tag}-map.svg), CSV: [n*](tables/{tag}-n_star.csv), [R_g*](tables/{tag}-rg_star.csv), [regime and shape](tables/{tag}-regime.csv)");
            }
        }
    }
    if grid.settings.len() > 1 {
        index.push_str("\n## The settings side by side\n\n|  |");
        for st in &grid.settings {
            let _ = write!(index, " settings {st} |");
        }
        index.push_str("\n|---|");
        index.push_str(&"---|".repeat(grid.settings.len()));
        index.push('\n');
        for model in &grid.model {
            for &alpha in &grid.alpha {
                let _ = write!(index, "| {model}, α = {alpha} % |");
                for st in &grid.settings {
                    let t = tag(st, model, alpha);
                    let _ = write!(index, " ![{t}](tables/{t}-map.png) |");
                }
                index.push('\n');
            }
        }
    }
    if !failed.is_empty() {
        let _ = write!(
            index,
            "\n## Failed cases ({}; not in the tables)\n\n",
            failed.len()
        );
        for (name, e) in &failed {
            let _ = writeln!(
                index,
                "- [{name}](cases/{name}/): {} (details in its stderr.txt)",
                e.replace('\n', " ")
            );
        }
    }
    index.push_str(&cases_table(grid, out)?);
    index.push_str("\nEvery case keeps its scene, summary.json and timeseries.csv under cases/ (the table above also as cases.csv).\n");
    std::fs::write(out.join("index.md"), index)?;
    eprintln!("sweep: tables and maps in {}", out.join("index.md").display());
    Ok(failed)
}

/// The tables (markdown page and CSV files) of one settings × model × α, and its map cells.
#[allow(clippy::too_many_arguments)]
fn map_tables(
    grid: &Grid,
    out: &Path,
    settings: &str,
    model: &str,
    alpha: f64,
    res: &[f64],
    ads: &[f64],
    failed: &mut Vec<(String, String)>,
) -> Result<(String, Vec<Vec<Option<MapCell>>>)> {
    let tables = out.join("tables");
    let tag = tag(settings, model, alpha);
    // (re index, ad index) → outcomes over seeds, and the number of failed seeds
    let mut cells: BTreeMap<(usize, usize), Vec<Outcome>> = BTreeMap::new();
    let mut errors: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for (i, &re) in res.iter().enumerate() {
        for (j, &ad) in ads.iter().enumerate() {
            for seed in 1..=grid.seeds {
                let c = Case {
                    settings: settings.to_string(),
                    model: model.to_string(),
                    alpha,
                    re,
                    ad,
                    seed,
                };
                let dir = out.join("cases").join(c.name());
                match case_state(&dir, &scene_text(&c, grid)) {
                    CaseState::Ok(o) => cells.entry((i, j)).or_default().push(o.with_errors(&dir)),
                    CaseState::Failed(e) => {
                        *errors.entry((i, j)).or_default() += 1;
                        failed.push((c.name(), e));
                    }
                    _ => {}
                }
            }
        }
    }
    let estimate = |i: usize, j: usize, n: bool| -> Option<Estimate> {
        let outs = cells.get(&(i, j))?;
        let (v, se): (Vec<f64>, Vec<Option<f64>>) = outs
            .iter()
            .filter_map(|o| {
                if n {
                    o.n_star.map(|v| (v, o.n_star_se))
                } else {
                    o.rg_star.map(|v| (v, o.rg_star_se))
                }
            })
            .unzip();
        Estimate::of(&v, &se)
    };
    let unsteady = |i: usize, j: usize| cells.get(&(i, j)).is_some_and(|o| o.iter().any(|o| !o.steady));
    let mut md = format!(
        "# {model}, α = {alpha} % ({} primaries), settings {settings}\n\n![regime map]({tag}-map.png) ([SVG]({tag}-map.svg))\n\nMean over seeds ± standard error; † a run ended before its steady state.\n\n",
        (157.0 * alpha / 4.2_f64).round()
    );
    for (qname, file, is_n) in [("n*", "n_star", true), ("R_g*", "rg_star", false)] {
        let mut csv = String::from("re");
        let mut se_csv = String::from("re");
        let _ = write!(md, "## {qname}\n\n| Re \\ Ad |");
        for ad in ads {
            let _ = write!(csv, ",{ad:e}");
            let _ = write!(se_csv, ",{ad:e}");
            let _ = write!(md, " {ad:e} |");
        }
        csv.push('\n');
        se_csv.push('\n');
        md.push_str("\n|---|");
        md.push_str(&"---|".repeat(ads.len()));
        md.push('\n');
        for (i, re) in res.iter().enumerate() {
            let _ = write!(csv, "{re}");
            let _ = write!(se_csv, "{re}");
            let _ = write!(md, "| {re} |");
            for j in 0..ads.len() {
                match estimate(i, j, is_n) {
                    Some(e) => {
                        let _ = write!(csv, ",{:.5e}", e.mean);
                        let _ = write!(se_csv, ",{}", e.se.map_or(String::new(), |v| format!("{v:.3e}")));
                        let _ = write!(
                            md,
                            " {}{}{} |",
                            e.cell(),
                            if e.seeds > 1 {
                                format!(" ({} seeds)", e.seeds)
                            } else {
                                String::new()
                            },
                            if unsteady(i, j) { " †" } else { "" }
                        );
                    }
                    None => {
                        csv.push(',');
                        se_csv.push(',');
                        md.push_str(" – |");
                    }
                }
            }
            csv.push('\n');
            se_csv.push('\n');
            md.push('\n');
        }
        md.push('\n');
        std::fs::write(tables.join(format!("{tag}-{file}.csv")), csv)?;
        std::fs::write(tables.join(format!("{tag}-{file}_se.csv")), se_csv)?;
    }
    // Regime and shape tables.
    let mut csv = String::from("re,ad,n_star,n_star_se,regime,regime_uncertain,steady,shape,seeds,errors\n");
    md.push_str("## Regime and shape\n\n| Re \\ Ad |");
    for ad in ads {
        let _ = write!(md, " {ad:e} |");
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(ads.len()));
    md.push('\n');
    let mut regimes = vec![vec![None; ads.len()]; res.len()];
    for (i, re) in res.iter().enumerate() {
        let _ = write!(md, "| {re} |");
        for (j, ad) in ads.iter().enumerate() {
            let outs = cells.get(&(i, j)).cloned().unwrap_or_default();
            let errors = errors.get(&(i, j)).copied().unwrap_or(0);
            let shapes: Vec<String> = outs.iter().filter_map(|o| o.shape.clone()).collect();
            let shape = most_common(&shapes).unwrap_or_else(|| "–".into());
            match estimate(i, j, true) {
                Some(e) => {
                    let r = regime(e.mean);
                    let cell = MapCell {
                        regime: r,
                        n_star: e.mean,
                        shape: shape.clone(),
                        uncertain: e.regime_uncertain(),
                        unsteady: unsteady(i, j),
                    };
                    let _ = writeln!(
                        csv,
                        "{re},{ad:e},{:.5e},{},{r},{},{},{shape},{},{errors}",
                        e.mean,
                        e.se.map_or(String::new(), |v| format!("{v:.3e}")),
                        cell.uncertain,
                        !cell.unsteady,
                        e.seeds
                    );
                    let _ = write!(
                        md,
                        " {r}{}, {shape}{} |",
                        if cell.uncertain { "?" } else { "" },
                        if cell.unsteady { " †" } else { "" }
                    );
                    regimes[i][j] = Some(cell);
                }
                None => {
                    let _ = writeln!(csv, "{re},{ad:e},,,,,,,0,{errors}");
                    md.push_str(" – |");
                }
            }
        }
        md.push('\n');
    }
    std::fs::write(tables.join(format!("{tag}-regime.csv")), csv)?;
    Ok((md, regimes))
}

/// A map cell.
#[derive(Clone, Debug)]
struct MapCell {
    regime: &'static str,
    n_star: f64,
    shape: String,
    /// mean ± 2 SE of n* crosses a regime threshold.
    uncertain: bool,
    /// A run of the cell ended before its steady state.
    unsteady: bool,
}

/// The marker of an aggregate shape, centred at (x, y): a line for threads, a long bar for
/// cylinders, an ellipse for prolate spheroids, a flat one for oblate, a circle for compact
/// spheroids, a dot for lone primaries.
fn shape_marker(shape: &str, x: f64, y: f64) -> String {
    let style = "fill=\"#444\" stroke=\"#222\"";
    match shape {
        "thread" => format!("<path d=\"M{} {y} l6 -5 l6 10 l6 -10 l6 10 l6 -5\" fill=\"none\" stroke=\"#222\" stroke-width=\"2\"/>", x - 15.0),
        "cylinder" => format!("<rect x=\"{}\" y=\"{}\" width=\"28\" height=\"8\" rx=\"3\" {style}/>", x - 14.0, y - 4.0),
        "prolate_spheroid" => format!("<ellipse cx=\"{x}\" cy=\"{y}\" rx=\"12\" ry=\"6\" {style}/>"),
        "oblate_spheroid" => format!("<ellipse cx=\"{x}\" cy=\"{y}\" rx=\"11\" ry=\"3\" {style}/>"),
        "compact_spheroid" => format!("<circle cx=\"{x}\" cy=\"{y}\" r=\"8\" {style}/>"),
        "lone_primary" => format!("<circle cx=\"{x}\" cy=\"{y}\" r=\"2.5\" {style}/>"),
        _ => String::new(),
    }
}

/// Regime map as the reference study draws it: Ad (x, log spacing) against Re (y, log
/// spacing), regime as colour, the shape of the aggregates as a marker, n* in each cell;
/// thick lines where the regime changes between neighbouring cells, a dashed frame and "?"
/// where the regime is uncertain, "†" where a run ended before its steady state.
fn map_svg(title: &str, res: &[f64], ads: &[f64], cells: &[Vec<Option<MapCell>>]) -> String {
    let (cw, ch, left, top) = (130.0, 70.0, 90.0, 50.0);
    // Wide enough for the title and the legend however few the columns.
    let (w, h) = (
        (left + cw * ads.len() as f64 + 20.0).max(640.0),
        top + ch * res.len() as f64 + 90.0,
    );
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n");
    // An SVG without a background is transparent, and so is its PNG: white, as on paper.
    let _ = writeln!(s, "<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>");
    let _ = writeln!(s, "<text x=\"{}\" y=\"25\" font-size=\"15\" text-anchor=\"middle\">{title}: agglomeration regimes</text>", w / 2.0);
    for (i, re) in res.iter().enumerate() {
        let y = top + ch * i as f64;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">Re {re}</text>",
            left - 8.0,
            y + ch / 2.0 + 4.0
        );
        for (j, ad) in ads.iter().enumerate() {
            let x = left + cw * j as f64;
            if i == 0 {
                let _ = writeln!(
                    s,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">Ad {ad:e}</text>",
                    x + cw / 2.0,
                    top + ch * res.len() as f64 + 20.0
                );
            }
            let cell = cells[i][j].as_ref();
            let fill = match cell.map(|c| c.regime) {
                Some("low") => "#cfe3f3",
                Some("intermediate") => "#f8e2a0",
                Some(_) => "#f2a07b",
                None => "#eeeeee",
            };
            let dash = if cell.is_some_and(|c| c.uncertain) {
                " stroke-dasharray=\"6 4\" stroke-width=\"2\""
            } else {
                ""
            };
            let _ = writeln!(
                s,
                "<rect x=\"{x}\" y=\"{y}\" width=\"{cw}\" height=\"{ch}\" fill=\"{fill}\" stroke=\"#999\"{dash}/>"
            );
            match cell {
                Some(c) => {
                    let _ = writeln!(
                        s,
                        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">n* = {:.3}{}{}</text>",
                        x + cw / 2.0,
                        y + 20.0,
                        c.n_star,
                        if c.uncertain { " ?" } else { "" },
                        if c.unsteady { " †" } else { "" }
                    );
                    s.push_str(&shape_marker(&c.shape, x + cw / 2.0, y + 38.0));
                    s.push('\n');
                    let _ = writeln!(
                        s,
                        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"10\">{}</text>",
                        x + cw / 2.0,
                        y + ch - 8.0,
                        c.shape.replace('_', " ")
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">not run</text>",
                        x + cw / 2.0,
                        y + ch / 2.0 + 4.0
                    );
                }
            }
            // Regime boundaries.
            let r = cell.map(|c| c.regime);
            if j + 1 < ads.len() && r != cells[i][j + 1].as_ref().map(|c| c.regime) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{0}\" y1=\"{y}\" x2=\"{0}\" y2=\"{1}\" stroke=\"black\" stroke-width=\"3\"/>",
                    x + cw,
                    y + ch
                );
            }
            if i + 1 < res.len() && r != cells[i + 1][j].as_ref().map(|c| c.regime) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{x}\" y1=\"{0}\" x2=\"{1}\" y2=\"{0}\" stroke=\"black\" stroke-width=\"3\"/>",
                    y + ch,
                    x + cw
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">adhesion number Ad (log spacing) →</text>",
        left + cw * ads.len() as f64 / 2.0,
        top + ch * res.len() as f64 + 42.0
    );
    let _ = writeln!(
        s,
        "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">Re (log spacing) →</text>",
        top + ch * res.len() as f64 / 2.0
    );
    // Legend: regimes and their n* bounds.
    let ly = h - 22.0;
    let mut lx = left;
    for (fill, label) in [
        ("#cfe3f3", "low, n* &lt; 0.015"),
        ("#f8e2a0", "intermediate"),
        ("#f2a07b", "high, n* &gt; 0.1"),
    ] {
        let _ = writeln!(s, "<rect x=\"{lx}\" y=\"{}\" width=\"14\" height=\"14\" fill=\"{fill}\" stroke=\"#999\"/><text x=\"{}\" y=\"{}\">{label}</text>", ly - 11.0, lx + 18.0, ly);
        lx += 130.0;
    }
    let _ = writeln!(s, "<text x=\"{lx}\" y=\"{ly}\">? uncertain  † not steady</text>");
    s.push_str("</svg>\n");
    s
}

/// Default folder of a sweep.
pub fn default_out() -> PathBuf {
    PathBuf::from("runs/sweep")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stand-in for `floc run SCENE --out DIR --threads 1 --force` and `floc resume DIR
    /// --threads 1`: logs each call (`run` or `resume` and the case) and writes a summary
    /// whose n* grows with Ad (read back from the case name). While `dir/fail-6e-4` exists,
    /// the cases at Ad = 6e-4 fail as a guard-stopped run does (failed summary, exit 3).
    fn fake_floc(dir: &Path) -> (PathBuf, PathBuf) {
        let fake = dir.join("fake-floc.sh");
        let log = dir.join("calls.log");
        let script = r#"#!/bin/sh
if [ "$1" = resume ]; then dir="$2"; else dir="$4"; fi
echo "$1 $(basename "$dir")" >> 'LOG'
ad=$(basename "$dir" | sed 's/.*-ad\(.*\)-s[0-9]*$/\1/')
mkdir -p "$dir"
if [ -e 'MARKER' ] && [ "$ad" = 6e-4 ]; then
    echo '{"schema_version":1,"status":"failed","error":"step 12: Solid particle 3 left the channel","n_star":0.5,"rg_star":1.0,"shape":"thread","scene_file_fnv1a64":null}' > "$dir/summary.json"
    echo 'error: run failed: step 12: Solid particle 3 left the channel' >&2
    exit 3
fi
printf '{"schema_version":1,"status":"ok","error":null,"n_star":%s,"rg_star":1.0,"shape":"thread","scene_file_fnv1a64":null}' "$(awk "BEGIN{print $ad*10}")" > "$dir/summary.json"
"#;
        let script = script
            .replace("LOG", &log.display().to_string())
            .replace("MARKER", &dir.join("fail-6e-4").display().to_string());
        std::fs::write(&fake, script).unwrap();
        Command::new("chmod").arg("+x").arg(&fake).status().unwrap();
        (fake, log)
    }

    /// The calls logged by the stand-in, one `run CASE` or `resume CASE` each.
    fn calls(log: &Path) -> Vec<String> {
        std::fs::read_to_string(log)
            .map(|s| s.lines().map(str::to_string).collect())
            .unwrap_or_default()
    }

    fn summary_status(dir: &Path) -> String {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        s["status"].as_str().unwrap().to_string()
    }

    #[test]
    fn fnv1a64_gives_the_published_test_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
        assert_eq!(scene_hash("a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn a_case_of_another_scene_is_rerun_from_scratch_and_never_resumed() {
        let dir = std::env::temp_dir().join(format!("floc-sweep-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (fake, log) = fake_floc(&dir);
        let out = dir.join("sweep");
        let quick = Grid::preset("quick").unwrap();
        run(&fake, &quick, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(&log).len(), 6);
        let case = out.join("cases").join(quick.cases()[0].name());
        // Leftovers of the first sweep: an old file, and a checkpoint in another case.
        std::fs::write(case.join("old-output.txt"), "from the 0.2 s sweep").unwrap();
        let other = out.join("cases").join(quick.cases()[1].name());
        std::fs::write(other.join("checkpoint.json"), "{}").unwrap();
        // The same grid again: nothing to do, and the checkpoint beside an ok summary is
        // not resumed.
        run(&fake, &quick, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(&log).len(), 6);
        // Another --time into the same folder: the case names are the same, the scenes not.
        let longer = Grid {
            time: 0.4,
            ..quick.clone()
        };
        let state = case_state(&case, &scene_text(&quick.cases()[0], &longer));
        let CaseState::Stale(why) = state else {
            panic!("not stale: {state:?}")
        };
        assert!(
            why.contains("Time(0.2)") && why.contains("Time(0.4)"),
            "the reason names the change: {why}"
        );
        run(&fake, &longer, &out, 2, (1, 1)).unwrap();
        let c = calls(&log);
        assert_eq!(c.len(), 12, "every case rerun: {c:?}");
        assert!(
            c[6..].iter().all(|l| l.starts_with("run ")),
            "none resumed: {c:?}"
        );
        assert!(!case.join("old-output.txt").exists(), "old outputs cleared");
        assert!(
            !other.join("checkpoint.json").exists(),
            "the old checkpoint cleared"
        );
        assert!(std::fs::read_to_string(case.join("scene-in.ron"))
            .unwrap()
            .contains("end: Time(0.4)"));
        // --preset paper's until-steady flag alone also makes another scene.
        let steady = Grid {
            until_steady: true,
            ..longer.clone()
        };
        assert!(matches!(
            case_state(&case, &scene_text(&steady.cases()[0], &steady)),
            CaseState::Stale(_)
        ));
        // A case interrupted with a checkpoint of its own scene continues from it.
        std::fs::remove_file(other.join("summary.json")).unwrap();
        std::fs::write(other.join("checkpoint.json"), "{}").unwrap();
        run(&fake, &longer, &out, 2, (1, 1)).unwrap();
        let c = calls(&log);
        assert_eq!(&c[12..], [format!("resume {}", quick.cases()[1].name())]);
        // A summary of another scene (its recorded hash) is stale too.
        let text = std::fs::read_to_string(case.join("summary.json"))
            .unwrap()
            .replace(
                "\"scene_file_fnv1a64\":null",
                "\"scene_file_fnv1a64\":\"0123456789abcdef\"",
            );
        std::fs::write(case.join("summary.json"), text).unwrap();
        assert!(matches!(
            case_state(&case, &scene_text(&longer.cases()[0], &longer)),
            CaseState::Stale(why) if why.contains("0123456789abcdef")
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_renamed_summary_field_reads_as_a_failure_naming_it() {
        let dir = std::env::temp_dir().join(format!("floc-sweep-schema-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let grid = Grid::preset("quick").unwrap();
        let scene = scene_text(&grid.cases()[0], &grid);
        std::fs::write(dir.join("scene-in.ron"), &scene).unwrap();
        std::fs::write(
            dir.join("summary.json"),
            r#"{"schema_version":1,"status":"ok","error":null,"nstar":0.1,"rg_star":1.0,"shape":"thread","scene_file_fnv1a64":null}"#,
        )
        .unwrap();
        let state = case_state(&dir, &scene);
        assert!(
            matches!(&state, CaseState::Failed(e) if e.contains("missing field `n_star`")),
            "{state:?}"
        );
        std::fs::write(
            dir.join("summary.json"),
            r#"{"schema_version":2,"status":"ok","error":null,"n_star":0.1,"rg_star":1.0,"shape":"thread","scene_file_fnv1a64":null}"#,
        )
        .unwrap();
        let state = case_state(&dir, &scene);
        assert!(
            matches!(&state, CaseState::Failed(e) if e.contains("schema_version 2")),
            "{state:?}"
        );
        // A summary of an older floc (no schema_version, no scene hash) with every data field
        // still counts: a finished sweep is not rerun whole after an upgrade.
        std::fs::write(
            dir.join("summary.json"),
            r#"{"status":"ok","error":null,"n_star":0.1,"rg_star":1.0,"shape":"thread"}"#,
        )
        .unwrap();
        let state = case_state(&dir, &scene);
        assert!(
            matches!(&state, CaseState::Ok(o) if o.n_star == Some(0.1)),
            "{state:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn failed_cases_fail_the_sweep_are_listed_and_lose_to_an_ok_copy_in_a_merge() {
        let dir = std::env::temp_dir().join(format!("floc-sweep-fail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (fake, _) = fake_floc(&dir);
        let grid = Grid::preset("quick").unwrap();
        std::fs::write(dir.join("fail-6e-4"), "").unwrap();
        let bad = dir.join("bad");
        let e = run(&fake, &grid, &bad, 2, (1, 1)).unwrap_err().to_string();
        assert!(e.contains("2 cases failed"), "{e}");
        let index = std::fs::read_to_string(bad.join("index.md")).unwrap();
        assert!(index.contains("## Failed cases (2"), "{index}");
        for c in grid.cases().iter().filter(|c| c.ad == 6e-4) {
            assert!(
                index.contains(&format!(
                    "[{}](cases/{}/): step 12: Solid particle 3 left the channel",
                    c.name(),
                    c.name()
                )),
                "{index}"
            );
        }
        // The failed cases' n* (0.5) is not in the tables.
        let csv = std::fs::read_to_string(bad.join("tables/jkr-a4.2-n_star.csv")).unwrap();
        assert!(!csv.contains("5.00000e-1"), "{csv}");
        assert_eq!(csv.lines().nth(1).unwrap().split(',').nth(2), Some(""), "{csv}");
        // A case that ends without any summary (floc refused it, or crashed) fails too.
        let gone = bad.join("cases").join(grid.cases()[0].name());
        std::fs::remove_file(gone.join("summary.json")).unwrap();
        std::fs::write(
            gone.join("stderr.txt"),
            "error: bad input: solids.diameter = -1: must be > 0\n",
        )
        .unwrap();
        let e = report(&grid, &bad).unwrap();
        assert!(
            e.iter()
                .any(|(n, m)| *n == grid.cases()[0].name() && m.contains("solids.diameter = -1")),
            "{e:?}"
        );
        // Without the fault, the same cases succeed in another shard folder.
        std::fs::remove_file(dir.join("fail-6e-4")).unwrap();
        let good = dir.join("good");
        run(&fake, &grid, &good, 2, (1, 1)).unwrap();
        // The merge takes the ok copy even from a later folder, and succeeds.
        let merged = dir.join("merged");
        merge(&grid, &merged, &[bad.clone(), good.clone()]).unwrap();
        for c in grid.cases() {
            assert_eq!(
                summary_status(&merged.join("cases").join(c.name())),
                "ok",
                "{}",
                c.name()
            );
        }
        // Only failed copies: the merge fails and names them.
        let only_bad = dir.join("only-bad");
        std::fs::write(dir.join("fail-6e-4"), "").unwrap();
        let e = merge(&grid, &only_bad, std::slice::from_ref(&bad))
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 cases failed"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_slurm_script_is_valid_bash_with_an_array_and_a_dependent_merge() {
        let dir = std::env::temp_dir().join(format!("floc-slurm-emit-{}", std::process::id()));
        let file = dir.join("sweep.sbatch");
        let grid = vec![
            "--preset".to_string(),
            "quick".into(),
            "--re".into(),
            "1.5,15".into(),
            "--model".into(),
            "it's".into(),
        ];
        let target = Path::new("/repo dir/target");
        emit_slurm(
            &file,
            Path::new("/repo dir"),
            target,
            &grid,
            Path::new("/out"),
            3,
            2,
        )
        .unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        let syntax = Command::new("bash").arg("-n").arg(&file).status().unwrap();
        assert!(syntax.success(), "bash -n rejects the script:\n{text}");
        for want in [
            "SHARDS=3",
            "CPUS=2",
            "REPO='/repo dir'",
            "TARGET='/repo dir/target'",
            "XTASK=\"$TARGET/release/xtask\"",
            "GRID=('--preset' 'quick' '--re' '1.5,15' '--model' 'it'\\''s')",
            "--array=\"1-$SHARDS\"",
            "--dependency=\"afterok:$array\"",
            "--shard \"$SLURM_ARRAY_TASK_ID/$SHARDS\"",
        ] {
            assert!(text.contains(want), "missing `{want}` in\n{text}");
        }
        // An unknown mode is refused.
        let st = Command::new("bash")
            .arg(&file)
            .arg("bogus")
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap();
        assert_eq!(st.code(), Some(2));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_grids_are_refused_with_the_key() {
        let mut g = Grid::preset("quick").unwrap();
        g.model = vec!["sticky".into()];
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("unknown model `sticky`"));
        let mut g = Grid::preset("quick").unwrap();
        g.re = vec![15.0, 0.0];
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--re: 0 must be > 0"));
        let mut g = Grid::preset("quick").unwrap();
        g.ad.clear();
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--ad: the list is empty"));
        assert!(Grid::preset("huge").is_err());
        assert_eq!(Grid::preset("paper").unwrap().cases().len(), 5 * 5 * 3 * 2);
    }

    #[test]
    fn finished_cases_are_never_rerun_and_tables_are_written() {
        let dir = std::env::temp_dir().join(format!("floc-sweep-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (fake, log) = fake_floc(&dir);
        let grid = Grid::preset("quick").unwrap();
        let out = dir.join("sweep");
        let calls = || calls(&log).len();
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 6);
        // Interrupted and restarted: nothing finished is rerun.
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 6);
        // A case without a good summary (killed mid-way) is rerun, alone.
        std::fs::remove_file(
            out.join("cases")
                .join(grid.cases()[0].name())
                .join("summary.json"),
        )
        .unwrap();
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 7);
        let csv = std::fs::read_to_string(out.join("tables/jkr-a4.2-n_star.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows[0], "re,6e-5,6e-4,6e-3");
        assert!(
            rows[1].starts_with("15,") && rows[2].starts_with("1.5,"),
            "Re rows from high to low: {csv}"
        );
        // n* grows with Ad along each row (the stand-in's rule, read through the tables).
        for row in &rows[1..] {
            let v: Vec<f64> = row.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            assert!(v.windows(2).all(|w| w[0] < w[1]), "{row}");
        }
        let png = std::fs::read(out.join("tables/jkr-a4.2-map.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // An opaque white background, not a transparent one: the corners are white.
        let pix = resvg::tiny_skia::Pixmap::decode_png(&png).unwrap();
        for (x, y) in [(0, 0), (pix.width() - 1, pix.height() - 1)] {
            let p = pix.pixel(x, y).unwrap();
            assert_eq!(
                (p.red(), p.green(), p.blue(), p.alpha()),
                (255, 255, 255, 255),
                "pixel ({x}, {y})"
            );
        }
        assert!(std::fs::read_to_string(out.join("tables/jkr-a4.2-map.svg"))
            .unwrap()
            .contains("<svg"));
        assert!(out.join("index.md").exists());
        // Shards split the cases without overlap.
        let (a, b) = (dir.join("s1"), dir.join("s2"));
        run(&fake, &grid, &a, 1, (1, 2)).unwrap();
        run(&fake, &grid, &b, 1, (2, 2)).unwrap();
        let count = |d: &Path| std::fs::read_dir(d.join("cases")).unwrap().count();
        assert_eq!(count(&a) + count(&b), 6);
        // Their merge gives the unsharded sweep's tables.
        let merged = dir.join("merged");
        merge(&grid, &merged, &[a.clone(), b.clone()]).unwrap();
        for file in [
            "jkr-a4.2-n_star.csv",
            "jkr-a4.2-rg_star.csv",
            "jkr-a4.2-regime.csv",
            "jkr-a4.2.md",
        ] {
            let read = |d: &Path| std::fs::read_to_string(d.join("tables").join(file)).unwrap();
            assert_eq!(read(&merged), read(&out), "{file}");
        }
    }

    #[test]
    fn every_reference_case_of_the_paper_grid_is_a_valid_reference_scene() {
        let mut grid = Grid::preset("paper").unwrap();
        grid.settings = vec!["floc".into(), "reference".into()];
        let cases = grid.cases();
        assert_eq!(cases.len(), 2 * 150);
        for c in cases.iter().filter(|c| c.ad == 6e-3 && c.model == "jkr") {
            let scene = floc_core::Scene::from_ron(&scene_text(c, &grid)).unwrap();
            let (d, plan) = floc_coupling::validate(&scene).unwrap_or_else(|e| panic!("{}: {e}", c.name()));
            if c.settings == "reference" {
                assert!(c.name().starts_with("ref-"));
                assert_eq!(scene.settings, floc_core::Settings::Reference);
                assert!(plan.wall_impact_overlap.unwrap() <= 0.5, "{}", c.name());
            } else {
                assert_eq!(scene.settings, floc_core::Settings::Floc);
                assert!((d.mach.unwrap() - 0.1).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn a_cell_estimate_takes_its_error_from_the_seeds_or_the_one_run_and_flags_a_crossed_threshold() {
        // Two seeds: the sample standard deviation over √2.
        let e = Estimate::of(&[0.010, 0.014], &[Some(1e-4), Some(1e-4)]).unwrap();
        assert!((e.mean - 0.012).abs() < 1e-15);
        assert!((e.se.unwrap() - 0.002).abs() < 1e-12);
        // 0.012 ± 0.004 reaches past 0.015: the regime is uncertain.
        assert!(e.regime_uncertain());
        // One seed: its batch-means error; 0.05 ± 0.002 is surely intermediate.
        let e = Estimate::of(&[0.05], &[Some(0.002)]).unwrap();
        assert_eq!(e.se, Some(0.002));
        assert!(!e.regime_uncertain());
        assert!(Estimate::of(&[0.099], &[Some(0.001)]).unwrap().regime_uncertain());
        assert!(Estimate::of(&[], &[]).is_none());
    }

    #[test]
    fn batch_means_see_the_correlation_that_sd_over_root_samples_hides() {
        // A window of 100 samples that sits at 1 for its first half and 3 for its second: the
        // ten batch means are 1 (five) and 3 (five), sd 1, SE 1/√10; sd/√samples would be 0.1.
        let dir = std::env::temp_dir().join(format!("floc-batch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut csv = String::from("time_s,n_star\n");
        for k in 0..120 {
            let v = if k < 70 { 1.0 } else { 3.0 };
            csv.push_str(&format!("{},{v}\n", k as f64));
        }
        std::fs::write(dir.join("timeseries.csv"), csv).unwrap();
        let se = batch_means_se(
            &dir,
            &["n_star"],
            Window {
                start_time_s: 20.0,
                end_time_s: 119.0,
            },
        )[0]
        .unwrap();
        assert!((se - 1.0 / 10f64.sqrt()).abs() < 1e-12, "{se}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_strain_count_gives_every_re_the_same_shear_strain() {
        let mut grid = Grid::preset("paper").unwrap();
        assert_eq!(grid.strains, Some(1000.0));
        for c in grid.cases().iter().filter(|c| c.ad == 6e-3 && c.model == "jkr") {
            let scene = floc_core::Scene::from_ron(&scene_text(c, &grid)).unwrap();
            let d = scene.validate().unwrap();
            let floc_core::scene::End::Time(t) = scene.time.end else {
                panic!("not a time")
            };
            let strain = t * d.top_velocity / scene.domain.size[1];
            assert!((strain - 1000.0).abs() < 1e-6, "{}: {strain}", c.name());
            assert!(scene.time.until_steady);
        }
        // The reference cell: γ̇ = 25 Re per second.
        assert!((grid.case_time(15.0) - 1000.0 / 375.0).abs() < 1e-12);
        grid.strains = None;
        assert_eq!(grid.case_time(15.0), grid.time);
    }
}
