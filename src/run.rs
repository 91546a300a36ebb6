//! `floc run`: the time loop with its observers (samples, progress, summary).
//!
//! Files written into the output folder:
//! - `scene.ron`: the scene as run (overrides applied), so the run can be repeated;
//! - `timeseries.csv`: one row per sample, flushed as it is written, so a killed or failed run
//!   keeps every row it had;
//! - `summary.json`: the output contract's fields, written at the end — also when the run
//!   fails, with `"status": "failed"` and the error;
//! - `profile.csv` (with a fluid): the fluid x-velocity across the channel;
//! - `snapshots/` when `output.snapshot_interval` is set: LAMMPS dumps and/or VTK files;
//! - `checkpoint.json` when `output.checkpoint_interval` is set: the whole state, from which
//!   `floc resume DIR` continues bit for bit (written atomically; the previous one is replaced),
//!   at those times and at the run's end, so that `floc resume DIR --until T` extends a
//!   finished run (a run without checkpoints writes none at its end either: a sweep of many
//!   cases should not keep a few MB each that nobody asked for); also when interrupted.
//!
//! A folder that already holds another run's outputs is refused unless `--force`, which
//! removes floc's own files there (and nothing else) before the run starts.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use floc_analysis::record::{
    DemColumns, DemPerEvaluation, FluidPeaks as PeaksRecord, Particles, RunSummary, SeriesRow, Window,
    SCHEMA_VERSION, TIMESERIES_HEADER,
};
use floc_analysis::{
    detect_steady, detect_steady_watching, last_quarter, Average, Steady, SteadyOptions, MIN_STEADY_STRAINS,
    MIN_STEADY_WINDOW_STRAINS,
};
use floc_core::scene::End;
use floc_core::Scene;
use floc_coupling::{Sample, World};
use serde::{Deserialize, Serialize};

use crate::estimate::steps_of;
use crate::exit::{classify, Input, Kind};
use crate::progress::Progress;
use crate::snapshot::{write_atomic, Snapshots};

/// The warnings to give before a run of `scene` starts (and in `floc check`): a steady state
/// that `--until-steady` (`until_steady`, or the scene's `time.until_steady`) cannot reach
/// before the end, and a run that needs more memory than the machine has.
pub fn warnings_before(
    scene: &Scene,
    derived: &floc_core::Derived,
    plan: &floc_coupling::StepPlan,
    until_steady: bool,
) -> Vec<String> {
    let mut out = Vec::new();
    let steps = steps_of(&scene.time.end, plan.dt);
    let end = steps as f64 * plan.dt;
    if until_steady || scene.time.until_steady {
        // With primaries, 50 strains before the window and a window of 200 (250 in all);
        // a fluid alone, 50.
        let needed = MIN_STEADY_STRAINS
            + if derived.solid_count > 0 {
                MIN_STEADY_WINDOW_STRAINS
            } else {
                0.0
            };
        if let Some(strains) = crate::estimate::strains(scene, derived, end) {
            if strains < needed {
                let t = end * needed / strains;
                let rule = if derived.solid_count > 0 {
                    format!(
                        "after {MIN_STEADY_STRAINS} strains, over a window of at least \
                         {MIN_STEADY_WINDOW_STRAINS} ({needed} in all)"
                    )
                } else {
                    format!("after {MIN_STEADY_STRAINS} strains")
                };
                out.push(format!(
                    "--until-steady cannot stop this run: it ends at {end:.4e} s after {strains:.1} \
                     shear strains, and a steady state is declared only {rule}; `--until {t:.3e}` \
                     or later gives it the time"
                ));
            }
        }
    }
    out.extend(crate::estimate::memory_warning(&derived.counts));
    out
}

/// Options of one run beyond the scene.
pub struct RunOptions {
    /// Stop once ⟨n⟩ is steady.
    pub until_steady: bool,
    /// Test hook: exit abruptly (no summary) right after this step, as a killed run would.
    pub stop_after: Option<u64>,
    /// Replace an earlier run's outputs in the folder (`--force`).
    pub force: bool,
    /// What started the run, for its summary.
    pub provenance: Provenance,
}

/// What a run was started from: the command line and the scene file with the FNV-1a 64 hash
/// of its text (the identity `cargo xtask sweep` checks a case's results against).
#[derive(Clone, Default, Serialize, Deserialize)]
pub struct Provenance {
    /// The `floc run` command line.
    pub command_line: String,
    /// The scene file, as given (none: the embedded reference cell).
    pub scene_file: Option<String>,
    /// FNV-1a 64 of the scene file's text, 16 hex digits.
    pub scene_file_fnv1a64: Option<String>,
}

impl Provenance {
    /// The provenance of this process's run of `scene` (its path and text), if any.
    pub fn new(scene: Option<(&Path, &str)>) -> Self {
        Self {
            command_line: command_line(),
            scene_file: scene.map(|(p, _)| p.display().to_string()),
            scene_file_fnv1a64: scene.map(|(_, text)| floc_core::scene_hash(text)),
        }
    }
}

/// This process's command line, each argument quoted for a POSIX shell where it needs it.
pub fn command_line() -> String {
    std::env::args_os()
        .map(|a| {
            let a = a.to_string_lossy().into_owned();
            let plain = !a.is_empty()
                && a.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
            if plain {
                a
            } else {
                format!("'{}'", a.replace('\'', "'\\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The files a run writes into its folder (besides `snapshots/`).
const OWN_FILES: [&str; 12] = [
    "summary.json",
    "summary.tmp",
    "checkpoint.json",
    "checkpoint.tmp",
    "timeseries.csv",
    "timeseries.tmp",
    "profile.csv",
    "profile.tmp",
    "snapshots.pvd",
    "snapshots.tmp",
    "scene.ron",
    "scene.tmp",
];

/// Is `name` (in `snapshots/`) one of the files a run writes there?
fn own_snapshot(name: &str) -> bool {
    (name.starts_with("dump.") || name.starts_with("snap."))
        && [".lammpstrj", ".vtp", ".tmp"].iter().any(|e| name.ends_with(e))
}

/// floc's own files in `out` that show an earlier run (not `scene.ron` alone, which a user
/// may have put there to run), and the whole list of them to remove.
fn earlier_outputs(out: &Path) -> (Vec<String>, Vec<PathBuf>) {
    let mut shown = Vec::new();
    let mut files = Vec::new();
    for name in OWN_FILES {
        let p = out.join(name);
        if p.is_file() {
            if name != "scene.ron" {
                shown.push(name.to_string());
            }
            files.push(p);
        }
    }
    if let Ok(entries) = std::fs::read_dir(out.join("snapshots")) {
        let mut k = 0;
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if own_snapshot(&name) && e.path().is_file() {
                files.push(e.path());
                k += 1;
            }
        }
        if k > 0 {
            shown.push(format!("snapshots/ ({k} files)"));
        }
    }
    (shown, files)
}

/// Refuses an output folder that holds another run's outputs, unless `force`: then removes
/// floc's own files there (never another file) and `snapshots/` if that leaves it empty.
fn claim_out_folder(out: &Path, force: bool) -> Result<()> {
    let (shown, files) = earlier_outputs(out);
    if shown.is_empty() {
        return Ok(());
    }
    if !force {
        return Err(anyhow!(
            "--out {}: the folder holds another run's outputs ({}); a new run would mix with \
             them (and `floc resume` would continue the old one): choose another folder, or \
             pass --force to remove floc's files there first",
            out.display(),
            shown.join(", ")
        ))
        .input();
    }
    for f in &files {
        std::fs::remove_file(f).with_context(|| format!("--force: cannot remove {}", f.display()))?;
    }
    let snaps = out.join("snapshots");
    if std::fs::read_dir(&snaps).is_ok_and(|mut d| d.next().is_none()) {
        let _ = std::fs::remove_dir(&snaps);
    }
    eprintln!(
        "--force: removed the earlier run's outputs in {} ({})",
        out.display(),
        shown.join(", ")
    );
    Ok(())
}

/// What the run loop carries from step to step besides the world (stored in checkpoints).
#[derive(Serialize, Deserialize)]
struct RunState {
    total_steps: u64,
    until_steady: bool,
    series: Series,
    profile: Profile,
    mach_warned: bool,
    /// The fluid's extremes over the samples so far (none in checkpoints written before
    /// they were kept: then over the resumed part).
    #[serde(default)]
    fluid_peaks: FluidPeaks,
    frames: Vec<(f64, String)>,
    wall_before: f64,
    /// What started the run (empty in checkpoints written before it was kept).
    #[serde(default)]
    provenance: Provenance,
}

/// The largest values a run's samples showed of the fluid's Mach number, of a fluid
/// particle's |ρ/ρ0 − 1|, and of the mean fluid density's |ρ/ρ0 − 1| (its drift).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
struct FluidPeaks {
    max_mach: f64,
    max_density_deviation: f64,
    max_mean_density_drift: f64,
    /// Whether the mean density's drift beyond Ma² was warned of.
    #[serde(default)]
    drift_warned: bool,
}

impl FluidPeaks {
    fn record(&mut self, f: &floc_coupling::FluidSample) {
        self.max_mach = self.max_mach.max(f.max_mach);
        self.max_density_deviation = self.max_density_deviation.max(f.max_density_deviation);
        self.max_mean_density_drift = self.max_mean_density_drift.max(f.mean_density_deviation.abs());
    }
}

/// How far the mean fluid density may sit from ρ0 without any drift of the liquid's mass
/// (dimensionless): twice the offset of a sheared lattice's kernel sum
/// (`floc_sph::lattice`, the density the continuity equation follows once shear has slid
/// the layers past each other: −1.7e-3 in the reference cell), plus Ma², the density of the
/// dynamic pressure ρ0 U² through the equation of state (δρ/ρ0 = p/(ρ0 c0²)). A sheared
/// cell has no mean pressure of its own beyond that. Infinite without a moving wall.
fn density_error_scale(world: &World) -> f64 {
    let (Some(ma), Some(sph)) = (world.derived.mach, world.sph.as_ref()) else {
        return f64::INFINITY;
    };
    let u = world.derived.top_velocity.abs();
    if ma <= 0.0 || u <= 0.0 {
        return f64::INFINITY;
    }
    let Some(grid) = world.derived.lattice else {
        return f64::INFINITY;
    };
    let lattice = sph.sheared_lattice_density_offset(grid.spacing);
    2.0 * lattice.abs() + ma * ma
}

/// Checkpoint file layout.
#[derive(Serialize, Deserialize)]
struct CheckpointFile {
    world: floc_coupling::WorldState,
    run: RunState,
}

/// A sample as its row of `timeseries.csv`.
fn row(s: &Sample) -> String {
    let nan = f64::NAN;
    let (dem, fluid) = (s.dem.as_ref(), s.fluid.as_ref());
    SeriesRow {
        time_s: s.time,
        step: s.step,
        dem: dem.map(|d| DemColumns {
            n_mean: d.summary.n_mean,
            n_star: d.summary.n_star,
            rg_star: d.summary.rg_star,
            aggregates: d.summary.aggregates,
            largest: d.summary.largest,
            contacts: d.contacts,
        }),
        ke_fluid_j: fluid.map_or(0.0, |f| f.kinetic_energy),
        ke_solid_j: dem.map_or(0.0, |d| d.kinetic_energy),
        ke_solid_rot_j: dem.map_or(0.0, |d| d.rotational_energy),
        max_mach: fluid.map_or(nan, |f| f.max_mach),
        u_x_mean_fluid_m_per_s: fluid.map_or(nan, |f| f.mean_velocity_x),
        rho_fluid_mean_rel: fluid.map_or(nan, |f| f.mean_density_deviation),
        rho_fluid_max_dev: fluid.map_or(nan, |f| f.max_density_deviation),
        wall_normal_spread: dem.and_then(|d| d.wall_normal_spread).unwrap_or(nan),
    }
    .to_line()
}

/// Time-averaged fluid x-velocity profile across the channel.
#[derive(Serialize, Deserialize)]
struct Profile {
    bins: Vec<(f64, usize)>,
    height: f64,
}

impl Profile {
    fn new(bins: usize, height: f64) -> Self {
        Self {
            bins: vec![(0.0, 0); bins],
            height,
        }
    }

    fn add(&mut self, world: &World) {
        let p = &world.particles;
        let n = self.bins.len();
        for i in 0..p.len() {
            if p.kind[i] == floc_core::ParticleKind::Fluid {
                let y = p.position[i].y / self.height;
                if (0.0..1.0).contains(&y) {
                    let b = ((y * n as f64) as usize).min(n - 1);
                    self.bins[b].0 += p.velocity[i].x;
                    self.bins[b].1 += 1;
                }
            }
        }
    }

    fn write(&self, path: &Path) -> Result<()> {
        let mut out = String::from("y_m,u_x_m_per_s,count\n");
        let dy = self.height / self.bins.len() as f64;
        for (k, &(sum, count)) in self.bins.iter().enumerate() {
            let u = if count > 0 { sum / count as f64 } else { f64::NAN };
            out.push_str(&format!("{:.9e},{:.9e},{count}\n", (k as f64 + 0.5) * dy, u));
        }
        write_atomic(path, &out)
    }
}

/// `timeseries.csv` open for appending rows, each written as it comes (a killed run keeps
/// every row it had); a write that fails names the file and takes back the part of the row
/// it wrote, so the file ends with a whole row.
struct Timeseries {
    file: File,
    path: PathBuf,
    /// The bytes of whole rows in the file.
    len: u64,
}

impl Timeseries {
    /// Creates `path` with the header.
    fn create(path: PathBuf) -> Result<Self> {
        let file = File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut ts = Self { file, path, len: 0 };
        ts.line(TIMESERIES_HEADER)?;
        Ok(ts)
    }

    /// Opens `path` to append rows.
    fn append(path: PathBuf) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .with_context(|| format!("cannot open {} to append to it", path.display()))?;
        let len = file.metadata().map(|m| m.len()).unwrap_or(0);
        Ok(Self { file, path, len })
    }

    /// Writes one line.
    fn line(&mut self, text: &str) -> Result<()> {
        let row = format!("{text}\n");
        match self.file.write_all(row.as_bytes()) {
            Ok(()) => {
                self.len += row.len() as u64;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.len);
                Err(e).with_context(|| format!("cannot write {}", self.path.display()))
            }
        }
    }

    /// Flushes the file to the disk.
    fn flush(&mut self) -> Result<()> {
        self.file
            .sync_data()
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

/// Why a run stopped before its end.
enum Failure {
    /// A guard stopped it (exit 3): a non-finite value, a particle leaving the channel, ...
    Guard(String),
    /// A file could not be written (exit 1): the error names it.
    Write(anyhow::Error),
}

impl Failure {
    fn message(&self) -> String {
        match self {
            Failure::Guard(m) => m.clone(),
            Failure::Write(e) => format!("{e:#}"),
        }
    }
}

/// The value of `r`, or `None` with its error kept in `failure` (the first one stays).
fn kept<T>(r: Result<T>, failure: &mut Option<Failure>) -> Option<T> {
    match r {
        Ok(v) => Some(v),
        Err(e) => {
            failure.get_or_insert(Failure::Write(e));
            None
        }
    }
}

/// The series a run watches for its steady state: ⟨n⟩ with primaries, the mean fluid
/// x-velocity without; and, with primaries between walls, their wall-normal spread, which
/// must have settled too (primaries migrating across the channel are not yet in a steady
/// state, whatever ⟨n⟩ does; docs/steady.md).
#[derive(Default, Serialize, Deserialize)]
struct Series {
    times: Vec<f64>,
    n_means: Vec<f64>,
    /// Wall-normal spread at each sample; NaN at the samples of a run resumed from a
    /// checkpoint written before floc recorded it, empty without walls.
    #[serde(default)]
    spreads: Vec<f64>,
}

impl Series {
    /// Appends a sample to `timeseries.csv` (flushed) and to the series.
    fn record(&mut self, s: &Sample, ts: &mut Timeseries) -> Result<()> {
        ts.line(&row(s))?;
        if let Some(d) = &s.dem {
            self.times.push(s.time);
            self.n_means.push(d.summary.n_mean);
            if let Some(spread) = d.wall_normal_spread {
                self.spreads.resize(self.times.len() - 1, f64::NAN);
                self.spreads.push(spread);
            }
        } else if let Some(f) = &s.fluid {
            self.times.push(s.time);
            self.n_means.push(f.mean_velocity_x);
        }
        Ok(())
    }

    fn steady(&self, opts: &SteadyOptions) -> Option<Steady> {
        if self.spreads.is_empty() {
            detect_steady(&self.times, &self.n_means, opts)
        } else {
            detect_steady_watching(&self.times, &self.n_means, &[&self.spreads], opts)
        }
    }

    /// The estimate of ⟨n⟩ for a run that ended before its steady state ([`last_quarter`]).
    fn last_quarter(&self) -> Option<Average> {
        last_quarter(&self.times, &self.n_means)
    }
}

/// Runs a scene into `out`. Returns an error (after writing the summary) when the run fails.
pub fn run(scene: &Scene, out: &Path, opts: &RunOptions) -> Result<()> {
    crate::signal::install();
    // A scene that cannot be built is bad input; so is a folder holding another run.
    let world = World::new(scene).input()?;
    claim_out_folder(out, opts.force)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create output folder {}", out.display()))?;
    if let Err(e) = write_atomic(&out.join("scene.ron"), &scene.to_ron()) {
        return Err(failed_before_start(scene, out, &opts.provenance, e));
    }
    let until_steady = opts.until_steady || scene.time.until_steady;
    for w in world.derived.warnings.iter().cloned().chain(warnings_before(
        scene,
        &world.derived,
        &world.step_plan,
        until_steady,
    )) {
        eprintln!("warning: {w}");
    }
    let total_steps = steps_of(&scene.time.end, world.dt());
    let mut state = RunState {
        total_steps,
        until_steady,
        series: Series::default(),
        profile: Profile::new(scene.output.profile_bins as usize, scene.domain.size[1]),
        mach_warned: false,
        fluid_peaks: FluidPeaks::default(),
        frames: Vec::new(),
        wall_before: 0.0,
        provenance: opts.provenance.clone(),
    };
    let first = world.sample();
    let started = (|| -> Result<(Timeseries, Option<Snapshots>)> {
        let mut ts = Timeseries::create(out.join("timeseries.csv"))?;
        state.series.record(&first, &mut ts)?;
        let mut snapshots = Snapshots::new_if(scene, out)?;
        if let Some(s) = &mut snapshots {
            s.write(&world)?;
        }
        Ok((ts, snapshots))
    })();
    let (ts, snapshots) = match started {
        Ok(v) => v,
        Err(e) => return Err(failed_before_start(scene, out, &opts.provenance, e)),
    };
    floc_coupling::with_pool_awake(|| drive(world, state, first, out, ts, snapshots, opts.stop_after, None))
}

/// A summary's identity: what wrote it and from what (the sweep checks a case's scene hash).
fn identity(scene: &Scene, provenance: &Provenance) -> RunSummary {
    RunSummary {
        command_line: Some(provenance.command_line.clone()),
        floc_commit: Some(env!("FLOC_COMMIT").into()),
        floc_version: Some(env!("CARGO_PKG_VERSION").into()),
        scene: Some(scene.name.clone()),
        scene_file: provenance.scene_file.clone(),
        scene_file_fnv1a64: provenance.scene_file_fnv1a64.clone(),
        schema_version: SCHEMA_VERSION,
        seed: Some(scene.seed),
        settings: Some(scene.settings.name().into()),
        ..RunSummary::default()
    }
}

/// The error of a run whose first files could not be written (`error` names the file), after
/// a summary saying so where one can still be written.
fn failed_before_start(
    scene: &Scene,
    out: &Path,
    provenance: &Provenance,
    error: anyhow::Error,
) -> anyhow::Error {
    let doc = RunSummary {
        status: "failed".into(),
        error: Some(format!("{error:#}")),
        steps: Some(0),
        ..identity(scene, provenance)
    };
    let summary = out.join("summary.json");
    match write_atomic(&summary, &doc.not_started_json()) {
        Ok(()) => anyhow!("run not started: {error:#} ({} says so)", summary.display()),
        Err(e) => anyhow!("run not started: {error:#}; and the summary could not be written: {e:#}"),
    }
}

/// A new end for a resumed run (`floc resume DIR --until T` / `--steps N`).
#[derive(Clone, Copy, Debug)]
pub enum NewEnd {
    /// `--until T`: the simulated time, s.
    Until(f64),
    /// `--steps N`: the total step count.
    Steps(u64),
}

/// The keys `floc resume --set` may change: how the DEM sub-steps an outer step, which the
/// checkpointed state does not fix (its contacts' springs carry over to any sub-step).
pub const RESUME_KEYS: [&str; 3] = [
    "dem.contact_step_fraction",
    "dem.impact_velocity",
    "time.dem_substeps",
];

/// `scene` with the `--set` overrides of a resumed run: only [`RESUME_KEYS`], and only while
/// the outer step stays what it was (the step count is the clock of the run).
fn with_step_overrides(scene: &Scene, sets: &[String]) -> Result<Scene> {
    let mut new = scene.clone();
    for o in sets {
        let key = o.split('=').next().unwrap_or("").trim();
        if !RESUME_KEYS.contains(&key) {
            return Err(anyhow!(
                "--set {o}: a resumed run can change only how the DEM sub-steps its step ({}); \
                 the checkpoint fixes `{key}`",
                RESUME_KEYS.join(", ")
            ));
        }
        new = new.with_override(o)?;
    }
    let (_, before) = floc_coupling::validate(scene)?;
    let (_, after) = floc_coupling::validate(&new)?;
    if after.dt != before.dt {
        return Err(anyhow!(
            "--set {}: the outer step would change from {:.6e} s to {:.6e} s (it is bound by the \
             DEM contact, a scene without fluid); a resumed run keeps its step",
            sets.join(" --set "),
            before.dt,
            after.dt
        ));
    }
    Ok(new)
}

/// `floc resume DIR`: continues the run in `dir` from its checkpoint, to its own end or to
/// `new_end`.
pub fn resume(
    dir: &Path,
    new_end: Option<NewEnd>,
    sets: &[String],
    stop_after: Option<u64>,
    command_line: String,
) -> Result<()> {
    crate::signal::install();
    let path = dir.join("checkpoint.json");
    let mut cp = read_checkpoint(&path).input()?;
    let changed = !sets.is_empty();
    if changed {
        cp.world.scene = with_step_overrides(&cp.world.scene, sets).input()?;
    }
    let mut world = World::from_state(cp.world)
        .with_context(|| format!("cannot resume from {}", path.display()))
        .input()?;
    let step = world.step_count();
    let dt = world.dt();
    if let Some(end) = new_end {
        let (flag, total, bound) = match end {
            NewEnd::Until(t) => {
                // As the number was most likely typed: the shorter of 0.02 and 2e-2.
                let (plain, sci) = (format!("{t}"), format!("{t:e}"));
                let t_text = if sci.len() < plain.len() { sci } else { plain };
                if !(t.is_finite() && t > 0.0) {
                    return Err(anyhow!("--until {t_text}: must be a finite time > 0 s")).input();
                }
                (
                    format!("--until {t_text}"),
                    steps_of(&End::Time(t), dt),
                    format!("{:.9e} s", world.time()),
                )
            }
            NewEnd::Steps(n) => (format!("--steps {n}"), n, format!("{step} steps")),
        };
        if total < step {
            return Err(anyhow!(
                "{flag}: before the checkpoint in {}, at t = {:.9e} s (step {step}); the run \
                 continues from there, so the new end must be at least {bound}",
                dir.display(),
                world.time()
            ))
            .input();
        }
        // The run goes on to the new end: no steady state stops it before.
        cp.run.total_steps = total;
        cp.run.until_steady = false;
        world.scene.time.until_steady = false;
        world.scene.time.end = match end {
            NewEnd::Until(t) => End::Time(t),
            NewEnd::Steps(n) => End::Steps(n),
        };
        // The profile is of the last fifth of the planned run: one that now starts after the
        // checkpoint has no samples yet.
        if (0.8 * total as f64) as u64 > step {
            let p = &cp.run.profile;
            cp.run.profile = Profile::new(p.bins.len(), p.height);
        }
    }
    // The scene as it now runs (its new end, its new sub-steps): written with the time series
    // below, both or neither.
    let scene_ron = (new_end.is_some() || changed).then(|| world.scene.to_ron());
    let sample_every = ((world.scene.output.sample_interval / dt).round() as u64).max(1);
    // Drop the samples written after the checkpoint (a killed run may have written some), and
    // the end's own sample when the checkpoint is of a finished run's end off the sampling
    // grid: the run samples its end again if it still ends there.
    let ts_path = dir.join("timeseries.csv");
    let old =
        std::fs::read_to_string(&ts_path).with_context(|| format!("cannot read {}", ts_path.display()))?;
    // A file written before floc recorded its last columns gets them, NaN in the old rows,
    // so that the rows appended now fit its header.
    let header = old.lines().next().unwrap_or_default();
    let missing = match TIMESERIES_HEADER.strip_prefix(header) {
        Some(rest) if rest.starts_with(',') => rest.matches(',').count(),
        _ => 0,
    };
    let mut rows = String::new();
    for (k, line) in old.lines().enumerate() {
        let row_step = line.split(',').nth(1).and_then(|v| v.parse::<u64>().ok());
        let on_grid = |s: u64| s < step || s.is_multiple_of(sample_every);
        if k == 0 && missing > 0 {
            rows.push_str(TIMESERIES_HEADER);
            rows.push('\n');
        } else if k == 0 || row_step.is_some_and(|s| s <= step && on_grid(s)) {
            rows.push_str(line);
            rows.push_str(&",nan".repeat(missing));
            rows.push('\n');
        }
    }
    // Both files are written whole beside the old ones and flushed before either replaces
    // its old one: a fault in writing (a full disk) leaves the run folder as it was, still
    // resumable.
    let staged_ts = crate::files::stage(&ts_path, rows.as_bytes())?;
    let staged_scene = scene_ron
        .map(|text| crate::files::stage(&dir.join("scene.ron"), text.as_bytes()))
        .transpose()?;
    staged_ts.commit()?;
    if let Some(s) = staged_scene {
        s.commit()?;
    }
    // Likewise the end's own snapshot off the snapshot grid.
    if let Some(k) = every(world.scene.output.snapshot_interval, dt) {
        if !step.is_multiple_of(k) {
            for name in [format!("dump.{step:09}.lammpstrj"), format!("snap.{step:09}.vtp")] {
                let _ = std::fs::remove_file(dir.join("snapshots").join(name));
            }
        }
    }
    let ts = Timeseries::append(ts_path)?;
    let snapshots = Snapshots::new_if(&world.scene, dir)?.map(|s| s.with_frames(cp.run.frames.clone()));
    eprintln!(
        "resuming {} at step {step} of {}",
        dir.display(),
        cp.run.total_steps
    );
    let last = world.sample();
    floc_coupling::with_pool_awake(|| {
        drive(
            world,
            cp.run,
            last,
            dir,
            ts,
            snapshots,
            stop_after,
            Some(command_line),
        )
    })
}

/// Reads the checkpoint file `path` (a run's `checkpoint.json`), saying what is wrong with one
/// that is missing or cannot be resumed.
fn read_checkpoint(path: &Path) -> Result<CheckpointFile> {
    let text = std::fs::read_to_string(path).with_context(|| {
        format!(
            "cannot read checkpoint {} (a run writes one with output.checkpoint_interval \
             set, at those times and at its end, or when interrupted)",
            path.display()
        )
    })?;
    parse_checkpoint(&text).with_context(|| format!("checkpoint {}", path.display()))
}

/// The world saved in the checkpoint file `path`, as `floc resume` would continue it.
pub(crate) fn checkpoint_world(path: &Path) -> Result<World> {
    let cp = read_checkpoint(path)?;
    World::from_state(cp.world).with_context(|| format!("checkpoint {}", path.display()))
}

/// Reads a checkpoint's text, saying what is wrong with one that cannot be resumed: cut
/// short, a number JSON cannot hold (NaN and infinities, written as `null`), or a layout
/// that is not a floc checkpoint.
fn parse_checkpoint(text: &str) -> Result<CheckpointFile> {
    let value: serde_json::Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) if e.classify() == serde_json::error::Category::Eof => {
            return Err(anyhow!(
                "is truncated (the JSON ends at line {}, column {})",
                e.line(),
                e.column()
            ))
        }
        Err(e) if e.to_string().contains("number out of range") => {
            return Err(anyhow!(
                "holds a number out of range (an infinity) at line {}, column {}",
                e.line(),
                e.column()
            ))
        }
        Err(e) => return Err(anyhow!("is corrupt or not a floc checkpoint: {e}")),
    };
    if let Some(at) = null_in_array(&value, "") {
        return Err(anyhow!(
            "holds a non-finite number at {at} (NaN or infinity, which JSON writes as null): \
             the state it saved had already blown up"
        ));
    }
    let cp: CheckpointFile =
        serde_json::from_value(value).map_err(|e| anyhow!("is corrupt or not a floc checkpoint: {e}"))?;
    // Before the world is built from its scene (which allocates what the scene asks for): the
    // scene must be valid and hold as many particles as the checkpoint saved.
    let derived = cp
        .world
        .scene
        .validate()
        .map_err(|e| anyhow!("holds a scene that cannot be run: {e}"))?;
    if derived.counts.total != cp.world.particles.len() {
        return Err(anyhow!(
            "holds {} particles where its scene has {}: it is corrupt",
            cp.world.particles.len(),
            derived.counts.total
        ));
    }
    Ok(cp)
}

/// The path (`world.particles.velocity[3][1]`) of the first `null` in an array of `v`: where
/// a checkpoint's arrays of numbers held a NaN or an infinity.
fn null_in_array(v: &serde_json::Value, at: &str) -> Option<String> {
    match v {
        serde_json::Value::Array(items) => items.iter().enumerate().find_map(|(k, x)| {
            let here = format!("{at}[{k}]");
            if x.is_null() {
                Some(here)
            } else {
                null_in_array(x, &here)
            }
        }),
        serde_json::Value::Object(map) => map.iter().find_map(|(key, x)| {
            null_in_array(
                x,
                &if at.is_empty() {
                    key.clone()
                } else {
                    format!("{at}.{key}")
                },
            )
        }),
        _ => None,
    }
}

impl Snapshots {
    /// The scene's snapshot writers, if it asks for snapshots.
    fn new_if(scene: &Scene, out: &Path) -> Result<Option<Snapshots>> {
        match scene.output.snapshot_interval {
            Some(_) if scene.output.lammps_dump || scene.output.vtk => Ok(Some(Snapshots::new(
                out,
                scene.output.lammps_dump,
                scene.output.vtk,
            )?)),
            _ => Ok(None),
        }
    }
}

fn every(interval: Option<f64>, dt: f64) -> Option<u64> {
    interval.map(|i| ((i / dt).round() as u64).max(1))
}

/// The time loop with its observers, then the summary and the result line on stdout.
/// `resumed_by`: the command line of a `floc resume` that continues the run.
#[allow(clippy::too_many_arguments)]
fn drive(
    mut world: World,
    mut state: RunState,
    mut last: Sample,
    out: &Path,
    mut ts: Timeseries,
    mut snapshots: Option<Snapshots>,
    stop_after: Option<u64>,
    resumed_by: Option<String>,
) -> Result<()> {
    let scene = world.scene.clone();
    let dt = world.dt();
    let total_steps = state.total_steps;
    let sample_every = ((scene.output.sample_interval / dt).round() as u64).max(1);
    let snapshot_every = every(scene.output.snapshot_interval, dt);
    let checkpoint_every = every(scene.output.checkpoint_interval, dt);
    // The profile averages the samples of the last fifth of the planned run.
    let profile_from = (0.8 * total_steps as f64) as u64;
    // No steady state before MIN_STEADY_STRAINS shear strains (γ̇ t), so that a series still
    // flat because primaries have barely met is not taken for a plateau.
    let min_steady_time = match world.derived.top_velocity.abs() {
        u if u > 0.0 => MIN_STEADY_STRAINS * scene.domain.size[1] / u,
        _ => 0.0,
    };
    // With primaries the steady window of ⟨n⟩ must span MIN_STEADY_WINDOW_STRAINS; a
    // fluid-only run watches its mean velocity, which has no slow creep.
    let steady_options = SteadyOptions {
        min_window: match world.derived.top_velocity.abs() {
            u if u > 0.0 && world.dem.is_some() => MIN_STEADY_WINDOW_STRAINS * scene.domain.size[1] / u,
            _ => 0.0,
        },
        ..SteadyOptions::default()
    };
    let watch = Watch {
        drift_bound: density_error_scale(&world),
        profile_from,
        min_steady_time,
        steady_options,
    };
    let start = Instant::now();
    let mut progress = Progress::new(total_steps, world.step_count(), state.until_steady);
    let mut warnings = Vec::new();
    // The step of the last checkpoint written (or resumed from).
    let mut checkpointed = world.step_count();
    // A fault in writing a file (a full disk) stops the run as a guard does: the summary
    // below says so, naming the file, and what was written before stays.
    let mut failure: Option<Failure> = None;
    let mut interrupted = false;
    let mut steady: Option<Steady> = None;
    // A checkpoint, or the failure that kept it from being written.
    let checkpoint =
        |world: &World, state: &mut RunState, snapshots: &Option<Snapshots>, ts: &mut Timeseries| {
            let wall = state.wall_before + start.elapsed().as_secs_f64();
            match save_checkpoint(world, state, snapshots, ts, out, wall) {
                Ok(None) => None,
                Ok(Some(bad)) => Some(Failure::Guard(bad)),
                Err(e) => Some(Failure::Write(e)),
            }
        };
    while world.step_count() < total_steps {
        if let Err(e) = world.step() {
            failure = Some(Failure::Guard(e.to_string()));
            break;
        }
        let step = world.step_count();
        if step.is_multiple_of(sample_every) {
            let sample = take_sample(&world, &mut state, &mut ts, &watch, &mut steady, &mut warnings);
            for w in warnings.drain(..) {
                progress.warn(&w);
            }
            match kept(sample, &mut failure) {
                Some(s) => last = s,
                None => break,
            }
        }
        if let (Some(k), Some(s)) = (snapshot_every, &mut snapshots) {
            if step.is_multiple_of(k) && kept(s.write(&world), &mut failure).is_none() {
                break;
            }
        }
        if let Some(k) = checkpoint_every {
            if step.is_multiple_of(k) {
                failure = checkpoint(&world, &mut state, &snapshots, &mut ts);
                if failure.is_some() {
                    break;
                }
                checkpointed = step;
            }
        }
        if crate::signal::requested() {
            // SIGINT/SIGTERM: this step is whole; keep it, then the summary.
            failure = checkpoint(&world, &mut state, &snapshots, &mut ts);
            interrupted = failure.is_none();
            break;
        }
        if stop_after == Some(step) {
            let _ = ts.flush();
            // As if killed by SIGKILL (a shell's 128 + 9).
            std::process::exit(137);
        }
        progress.tick(step, world.time(), start.elapsed().as_secs_f64());
        if steady.is_some() {
            break;
        }
    }
    progress.finish();
    if failure.is_none() && !interrupted {
        let step = world.step_count();
        // The end's checkpoint, from which `floc resume DIR --until T` extends the run: the
        // state before the end's own sample and snapshot below, which a longer run does not
        // have (`resume` drops them again).
        if checkpoint_every.is_some() && checkpointed != step {
            failure = checkpoint(&world, &mut state, &snapshots, &mut ts);
        }
        // The end, off the sampling and snapshot grids, still gets its sample and snapshot.
        if failure.is_none() && step == total_steps {
            if !step.is_multiple_of(sample_every) {
                let sample = take_sample(&world, &mut state, &mut ts, &watch, &mut steady, &mut warnings);
                for w in warnings.drain(..) {
                    progress.warn(&w);
                }
                if let Some(s) = kept(sample, &mut failure) {
                    last = s;
                }
            }
            if let (Some(k), Some(s)) = (snapshot_every, &mut snapshots) {
                if failure.is_none() && !step.is_multiple_of(k) {
                    kept(s.write(&world), &mut failure);
                }
            }
        }
    }
    kept(ts.flush(), &mut failure);
    if world.sph.is_some() {
        if state.profile.bins.iter().all(|b| b.1 == 0) {
            // Stopped early (steady or failed): the profile of the last state.
            state.profile.add(&world);
        }
        kept(state.profile.write(&out.join("profile.csv")), &mut failure);
    }
    if steady.is_none() && world.time() >= min_steady_time {
        steady = state.series.steady(&watch.steady_options);
    }
    let wall = state.wall_before + start.elapsed().as_secs_f64();
    let d = &world.derived;
    let steps = world.step_count();
    let summary = last.dem.as_ref().map(|s| &s.summary);
    // Not steady: ⟨n⟩ averaged over the last quarter of the samples.
    let tail = match (steady, summary) {
        (None, Some(_)) => state.series.last_quarter(),
        _ => None,
    };
    let n_mean = steady
        .map(|s| s.mean)
        .or(tail.map(|t| t.mean))
        .or(summary.map(|s| s.n_mean));
    let n_star = match (n_mean, summary) {
        (Some(n), Some(s)) if s.primaries > 0 => Some(n / s.primaries as f64),
        _ => None,
    };
    let doc = RunSummary {
        ad: d.ad,
        aggregates: summary.map(|s| s.aggregates),
        average_window: tail.map(Window::from),
        dem_coasted_fraction: world.dem.as_ref().map(|dem| dem.coasted_fraction()),
        // What the DEM's contact loop did per force evaluation (one a sub-step) since the run
        // began: the counts its cost per contact is read against.
        dem_per_evaluation: world.dem.as_ref().map(|dem| {
            let [listed, touching, wall, root_steps] = dem.counts.per_evaluation();
            DemPerEvaluation {
                evaluations: dem.counts.evaluations,
                jkr_newton_steps: root_steps,
                listed_pairs: listed,
                touching_pairs: touching,
                wall_contacts: wall,
            }
        }),
        dem_substeps: Some(world.step_plan.dem_substeps),
        dt_binding: Some(world.step_plan.binding.clone()),
        dt_s: Some(dt),
        error: failure.as_ref().map(Failure::message),
        // The fluid's extremes over every sample of the run.
        fluid_peaks: world.sph.as_ref().map(|_| PeaksRecord {
            max_density_deviation: state.fluid_peaks.max_density_deviation,
            max_mach: state.fluid_peaks.max_mach,
            max_mean_density_drift: state.fluid_peaks.max_mean_density_drift,
            mean_density_bound: Some(density_error_scale(&world)).filter(|b| b.is_finite()),
        }),
        largest: summary.map(|s| s.largest),
        mach: d.mach,
        n_mean,
        n_star,
        particle_steps_per_s: Some(if wall > 0.0 {
            (d.counts.total as f64 * steps as f64) / wall
        } else {
            0.0
        }),
        particles: Some(Particles {
            fluid: d.counts.fluid,
            solid: d.counts.solid,
            total: d.counts.total,
            wall: d.counts.wall,
        }),
        re: d.re,
        // None with fewer than two primaries (a lone one has n* = 1 and no regime).
        regime: n_star
            .zip(summary)
            .and_then(|(n, s)| floc_analysis::regime_of(s.primaries, n)),
        resume_command_line: resumed_by,
        rg_star: summary.map(|s| s.rg_star),
        shape: summary.map(|s| s.shape.name().to_string()),
        sim_time_s: Some(world.time()),
        solid_volume_fraction: Some(d.solid_volume_fraction),
        // Builds of the SPH pair list (this run or its last resumed part): each costs about
        // four evaluations of the sums.
        sph_pair_list_builds: world.sph.as_ref().map(|sph| sph.pairs.builds()),
        status: if failure.is_some() {
            "failed"
        } else if interrupted {
            "interrupted"
        } else {
            "ok"
        }
        .into(),
        steady: Some(steady.is_some()),
        steady_window: steady.map(Window::from),
        steps: Some(steps),
        // The pool size this run (or its last resumed part) had: the wall time depends on it,
        // the results do not.
        threads: Some(rayon::current_num_threads()),
        // The vector unit of the pair loops: the wall time depends on it, the results only to
        // round-off.
        vector_unit: Some(floc_core::simd::unit_name().into()),
        wall_normal_spread: last.dem.as_ref().and_then(|d| d.wall_normal_spread),
        wall_time_s: Some(wall),
        warnings: d.warnings.clone(),
        ..identity(&scene, &state.provenance)
    };
    let summary_path = out.join("summary.json");
    let written = write_atomic(&summary_path, &doc.to_json());
    let kept_in = match &written {
        Ok(()) => format!("outputs so far kept in {}", out.display()),
        Err(e) => format!(
            "outputs so far kept in {}, but {} could not be written: {e:#}",
            out.display(),
            summary_path.display()
        ),
    };
    match failure {
        Some(Failure::Guard(e)) => Err(classify(Kind::Guard, anyhow!("run failed: {e} ({kept_in})"))),
        Some(Failure::Write(e)) => Err(anyhow!("run failed: {e:#} ({kept_in})")),
        None if written.is_err() => Err(anyhow!("run done, but {kept_in}")),
        None if interrupted => Err(classify(
            Kind::Interrupted,
            anyhow!(
                "interrupted at step {steps} of {total_steps}: checkpoint and summary written; \
                 `floc resume {}` continues the run",
                out.display()
            ),
        )),
        None => {
            let primaries = summary.map_or(0, |s| s.primaries);
            println!(
                "{}",
                result_line(n_star, primaries, steady.is_some(), world.time(), wall, out)
            );
            Ok(())
        }
    }
}

/// What a sample is checked against.
struct Watch {
    /// The mean fluid density's bound (see [`density_error_scale`]).
    drift_bound: f64,
    /// The first step whose samples enter the velocity profile.
    profile_from: u64,
    /// The time before which no steady state is declared.
    min_steady_time: f64,
    /// The detector's settings (its shortest window).
    steady_options: SteadyOptions,
}

/// Samples the world now: a row of `timeseries.csv`, the series, the fluid's peaks, the
/// profile and (with `until_steady`) the steady state; the warnings it gives go to `warnings`.
fn take_sample(
    world: &World,
    state: &mut RunState,
    ts: &mut Timeseries,
    watch: &Watch,
    steady: &mut Option<Steady>,
    warnings: &mut Vec<String>,
) -> Result<Sample> {
    let step = world.step_count();
    let drift_bound = watch.drift_bound;
    let last = world.sample();
    state.series.record(&last, ts)?;
    if let Some(f) = &last.fluid {
        state.fluid_peaks.record(f);
        if f.mean_density_deviation.abs() > drift_bound && !state.fluid_peaks.drift_warned {
            warnings.push(format!(
                "step {step}: the mean fluid density is {:+.3e} ρ0 off ρ0, beyond the {drift_bound:.3e} that the sheared lattice and the dynamic pressure explain: the liquid's mass is drifting",
                f.mean_density_deviation,
            ));
            state.fluid_peaks.drift_warned = true;
        }
        if f.max_mach > 0.1 && !state.mach_warned {
            warnings.push(format!(
                "step {step}: the fastest fluid particle is at Mach {:.3} (above 0.1)",
                f.max_mach
            ));
            state.mach_warned = true;
        }
    }
    if world.sph.is_some() && step >= watch.profile_from {
        state.profile.add(world);
    }
    if state.until_steady && world.time() >= watch.min_steady_time {
        *steady = state.series.steady(&watch.steady_options);
    }
    Ok(last)
}

/// Writes `checkpoint.json` of the world and the run state (`wall`: the run's wall time so
/// far, all parts). Returns the failure of a state that holds a non-finite number, which is
/// not written (the last checkpoint stays).
fn save_checkpoint(
    world: &World,
    state: &mut RunState,
    snapshots: &Option<Snapshots>,
    ts: &mut Timeseries,
    out: &Path,
    wall: f64,
) -> Result<Option<String>> {
    ts.flush()?;
    let saved = world.state();
    if let Some(bad) = saved.first_non_finite() {
        return Ok(Some(format!(
            "step {}: the state to checkpoint holds a non-finite {bad} (no checkpoint written; \
             the last one stays)",
            world.step_count()
        )));
    }
    state.frames = snapshots.as_ref().map_or(Vec::new(), |s| s.frames().to_vec());
    let wall_before = state.wall_before;
    let cp = CheckpointFile {
        world: saved,
        run: RunState {
            wall_before: wall,
            ..std::mem::replace(state, placeholder())
        },
    };
    let written = serde_json::to_string(&cp)
        .map_err(anyhow::Error::from)
        .and_then(|text| write_atomic(&out.join("checkpoint.json"), &text));
    // The run goes on counting its wall time from the parts before this one (also after a
    // checkpoint that could not be written: its summary is of the run's whole state).
    *state = RunState {
        wall_before,
        ..cp.run
    };
    written.map(|()| None)
}

/// The one line a finished run prints on stdout.
fn result_line(
    n_star: Option<f64>,
    primaries: usize,
    steady: bool,
    sim_time: f64,
    wall: f64,
    out: &Path,
) -> String {
    let (n, regime) = match n_star {
        Some(n) => (
            format!("{n:.4e}"),
            floc_analysis::regime_of(primaries, n).map_or("n/a (fewer than 2 primaries)".to_string(), |r| {
                r.name().to_string()
            }),
        ),
        None => ("n/a".into(), "n/a".into()),
    };
    format!(
        "floc: done: n* = {n}, regime {regime}, {}, {sim_time:.4e} s simulated in {wall:.1} s wall; {}",
        if steady { "steady" } else { "not steady" },
        out.join("summary.json").display()
    )
}

/// An empty run state, only to move the real one through a checkpoint.
fn placeholder() -> RunState {
    RunState {
        total_steps: 0,
        until_steady: false,
        series: Series::default(),
        profile: Profile::new(1, 1.0),
        mach_warned: false,
        fluid_peaks: FluidPeaks::default(),
        frames: Vec::new(),
        wall_before: 0.0,
        provenance: Provenance::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A checkpoint of a small dry scene (two JKR primaries) after a few steps, as text.
    fn small_checkpoint() -> String {
        let scene = Scene::from_ron(include_str!("../scenes/dem-pair-jkr.ron")).unwrap();
        let mut world = World::new(&scene).unwrap();
        for _ in 0..20 {
            world.step().unwrap();
        }
        let sample = world.sample();
        let mut series = Series::default();
        if let Some(d) = &sample.dem {
            series.times.push(sample.time);
            series.n_means.push(d.summary.n_mean);
        }
        let cp = CheckpointFile {
            world: world.state(),
            run: RunState {
                total_steps: 100,
                series,
                ..placeholder()
            },
        };
        serde_json::to_string(&cp).unwrap()
    }

    /// What a mutation may put into a checkpoint: numbers no state should hold, and JSON's
    /// punctuation.
    const HOSTILE: &[&str] = &[
        "null",
        "-1",
        "0",
        "1e308",
        "-1e308",
        "18446744073709551615",
        "4294967296",
        "1.5",
        "[]",
        "{}",
        "[",
        "]",
        "{",
        "}",
        ",",
        ":",
        "\"",
        "true",
        "\"x\"",
        "[1,2,3]",
        "[[0,0,0]]",
    ];

    /// The checkpoint `text` with `changes` applied: (position, bytes to delete, text to insert).
    fn mutate(text: &str, changes: &[(usize, usize, usize)]) -> String {
        let mut b = text.as_bytes().to_vec();
        for &(at, delete, insert) in changes {
            let at = at % (b.len() + 1);
            let end = (at + delete % 24).min(b.len());
            b.splice(at..end, HOSTILE[insert % HOSTILE.len()].bytes());
        }
        String::from_utf8_lossy(&b).into_owned()
    }

    /// Every node of `v`, depth first, as a mutable reference's path of keys and indices.
    fn nodes(v: &serde_json::Value, at: &mut Vec<serde_json::Value>, out: &mut Vec<Vec<serde_json::Value>>) {
        out.push(at.clone());
        match v {
            serde_json::Value::Array(items) => {
                for (k, x) in items.iter().enumerate() {
                    at.push(k.into());
                    nodes(x, at, out);
                    at.pop();
                }
            }
            serde_json::Value::Object(map) => {
                for (key, x) in map {
                    at.push(key.clone().into());
                    nodes(x, at, out);
                    at.pop();
                }
            }
            _ => {}
        }
    }

    /// The checkpoint `text` with one of its values changed: node `which` (of all of them)
    /// replaced by a hostile value, or, in an array, one element dropped or repeated.
    fn mutate_value(text: &str, which: usize, how: usize) -> String {
        let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
        let mut all = Vec::new();
        nodes(&v, &mut Vec::new(), &mut all);
        let path = &all[which % all.len()];
        let mut node = &mut v;
        for key in path {
            node = match key {
                serde_json::Value::Number(k) => &mut node[k.as_u64().unwrap() as usize],
                serde_json::Value::String(k) => &mut node[k.as_str()],
                _ => unreachable!(),
            };
        }
        match node {
            serde_json::Value::Array(items) if how.is_multiple_of(3) && !items.is_empty() => {
                items.remove(how / 3 % items.len());
            }
            serde_json::Value::Array(items) if how % 3 == 1 && !items.is_empty() => {
                let x = items[how / 3 % items.len()].clone();
                items.push(x);
            }
            _ => {
                *node = serde_json::from_str(HOSTILE[how % HOSTILE.len()]).unwrap_or(serde_json::Value::Null)
            }
        }
        v.to_string()
    }

    /// Reads `text` as `floc resume` does, up to the world it would run: an error is fine, a
    /// panic is not.
    fn resume_from(text: &str) {
        if let Ok(cp) = parse_checkpoint(text) {
            if let Ok(mut world) = World::from_state(cp.world) {
                // And a few steps of the world it gives.
                for _ in 0..3 {
                    if world.step().is_err() {
                        break;
                    }
                }
            }
        }
    }

    #[test]
    fn the_small_checkpoint_resumes() {
        let text = small_checkpoint();
        let cp = parse_checkpoint(&text).unwrap();
        World::from_state(cp.world).unwrap();
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        #[test]
        fn a_mutated_checkpoint_is_resumed_or_refused(
            changes in prop::collection::vec((any::<usize>(), any::<usize>(), any::<usize>()), 1..4),
        ) {
            static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
            let text = TEXT.get_or_init(small_checkpoint);
            resume_from(&mutate(text, &changes));
        }

        #[test]
        fn a_checkpoint_with_a_value_changed_is_resumed_or_refused(which in any::<usize>(), how in any::<usize>()) {
            static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
            let text = TEXT.get_or_init(small_checkpoint);
            resume_from(&mutate_value(text, which, how));
        }

        #[test]
        fn a_truncated_checkpoint_is_refused(cut in any::<usize>()) {
            static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
            let text = TEXT.get_or_init(small_checkpoint);
            let cut = cut % text.len();
            prop_assert!(parse_checkpoint(&text[..cut]).is_err());
        }

        #[test]
        fn random_text_is_refused_as_a_checkpoint(text in "\\PC{0,300}") {
            resume_from(&text);
        }
    }

    #[test]
    fn only_floc_snapshot_names_count_as_its_own() {
        assert!(own_snapshot("dump.000000100.lammpstrj"));
        assert!(own_snapshot("snap.000000100.vtp"));
        assert!(!own_snapshot("notes.txt"));
        assert!(!own_snapshot("dump.py"));
    }
}
