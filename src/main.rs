//! # floc
//!
//! The application layer: command line, scene loading, output files, progress. The physics
//! lives in the library crates (`floc-core`, `floc-neighbour`, `floc-sph`, `floc-dem-contact`,
//! `floc-coupling`, `floc-analysis`); this binary only wires them to files and the terminal.

mod analyse;
mod contact;
mod estimate;
mod exit;
mod files;
mod progress;
mod run;
mod signal;
mod snapshot;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use floc_core::{Derived, Scene, Settings};
use floc_coupling::StepPlan;

use crate::exit::Input;

/// Exit codes, shown by `floc --help` (and in the README).
const EXIT_CODES: &str = "\
Exit codes:
  0    done (a finished run prints one result line on stdout: n*, regime, steady, wall time)
  1    any other failure (a file that cannot be written, an internal error)
  2    bad input: a flag, scene, dump or checkpoint refused (the message names the key, the
       value and the bound), or an --out folder holding another run's outputs (see --force)
  3    a run stopped by a guard (NaN or infinity, a particle leaving the channel, a density
       outside its bound); its outputs so far are kept, summary.json says \"status\": \"failed\"
  130  a run interrupted by SIGINT or SIGTERM: it finished its step and wrote checkpoint.json
       and summary.json with \"status\": \"interrupted\"; `floc resume DIR` continues it";

/// floc: SPH–DEM simulation of adhesive microparticles agglomerating in plane Couette shear.
#[derive(Parser, Debug)]
#[command(
    name = "floc",
    version = concat!(env!("CARGO_PKG_VERSION"), " (commit ", env!("FLOC_COMMIT"), ")"),
    about,
    long_about = None,
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scene: writes summary.json and timeseries.csv into the output folder.
    Run {
        /// Scene file (RON). Without one, the embedded reference shear cell.
        scene: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "runs/latest")]
        out: PathBuf,
        /// Named settings applied over the file and the --set overrides: `reference` (the
        /// reference study's setup as literally as floc runs it) or `floc` (floc's defaults);
        /// see docs/model.md §9.
        #[arg(long, value_name = "NAME", value_parser = ["floc", "reference"])]
        settings: Option<String>,
        /// Override a key, e.g. `--set 'walls.top=Reynolds(50.0)'` (value in RON; quote it for the shell).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Run to this simulated time, s (as `--set 'time.end=Time(T)'`).
        #[arg(
            long,
            value_name = "T",
            conflicts_with = "steps",
            allow_negative_numbers = true
        )]
        until: Option<f64>,
        /// Run this many steps (as `--set 'time.end=Steps(N)'`).
        #[arg(long, value_name = "N")]
        steps: Option<u64>,
        /// Stop once ⟨n⟩ has reached its steady state (after 50 shear strains, over a window
        /// of at least 200: a run shorter than 250 strains is warned of).
        #[arg(long)]
        until_steady: bool,
        /// Threads for the step (default: all cores; results do not depend on it).
        #[arg(long)]
        threads: Option<usize>,
        /// Replace the outputs of an earlier run in the output folder (floc's own files only:
        /// summary.json, timeseries.csv, checkpoint.json, snapshots, ...; other files stay).
        #[arg(long)]
        force: bool,
        /// Test hook: exit right after this step without a summary, as if killed.
        #[arg(long, hide = true)]
        stop_after: Option<u64>,
    },
    /// Continue the run in DIR from its checkpoint.json (bit for bit as if unbroken), or
    /// extend a finished one with --until / --steps.
    #[command(
        long_about = "Continue the run in DIR from its checkpoint.json, bit for bit as if it had \
never stopped: an interrupted (exit 130) or killed run goes on to its end.\n\n\
With --until T or --steps N the run goes on to that new end instead, also a finished one: \
`floc run` writes a checkpoint at a run's end when the scene sets output.checkpoint_interval, \
so `floc run` to T1 then `floc resume DIR --until T2` gives the same timeseries.csv, summary \
(but its wall time) and snapshots as one `floc run` to T2, and the same profile.csv when \
T2 >= 1.25 T1 (it averages the last fifth of the planned run). A run without \
output.checkpoint_interval writes no checkpoint (a few MB in the reference cell), so it cannot \
be extended. The new end must not be before the checkpoint's time or step (exit 2). An \
extended run no longer stops at a steady state (--until-steady), and its scene.ron records \
the new time.end."
    )]
    Resume {
        /// The run folder.
        dir: PathBuf,
        /// Extend the run to this simulated time, s (its step count as `time.end=Time(T)`).
        #[arg(
            long,
            value_name = "T",
            conflicts_with = "steps",
            allow_negative_numbers = true
        )]
        until: Option<f64>,
        /// Extend the run to this total step count (as `time.end=Steps(N)`).
        #[arg(long, value_name = "N")]
        steps: Option<u64>,
        /// Change how the DEM sub-steps the outer step (dem.contact_step_fraction,
        /// dem.impact_velocity, time.dem_substeps), e.g. `--set
        /// dem.contact_step_fraction=0.02`; the run is then no longer the same as one that never
        /// stopped, and its scene.ron records the change.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Threads for the step.
        #[arg(long)]
        threads: Option<usize>,
        /// Test hook: exit right after this step without a summary.
        #[arg(long, hide = true)]
        stop_after: Option<u64>,
    },
    /// Quasi-static force–overlap curve of one pair of identical spheres, as CSV on stdout:
    /// `branch,overlap_m,force_n,contact_radius_m` (loading, then unloading through pull-off).
    #[command(allow_negative_numbers = true)]
    Contact {
        /// Normal law.
        #[arg(long, value_parser = ["hertz", "dmt", "jkr"])]
        model: String,
        /// Radius of each sphere, m.
        #[arg(long)]
        radius: f64,
        /// Young's modulus of each sphere, Pa.
        #[arg(long)]
        young: f64,
        /// Poisson ratio of each sphere.
        #[arg(long)]
        poisson: f64,
        /// Surface energy γ, J/m² (DMT and JKR).
        #[arg(long, default_value_t = 0.0)]
        surface_energy: f64,
        /// Largest overlap of the loading branch, m (default: 20 × the adhesive range, or 1 % of R).
        #[arg(long)]
        max_overlap: Option<f64>,
        /// Points per branch.
        #[arg(long, default_value_t = 200)]
        points: usize,
    },
    /// Validate a scene and print its derived quantities and active modules; runs nothing.
    Check {
        /// Scene file (RON). Without one, the embedded reference shear cell.
        scene: Option<PathBuf>,
        /// Named settings applied over the file and the --set overrides: `reference` (the
        /// reference study's setup as literally as floc runs it) or `floc` (floc's defaults);
        /// see docs/model.md §9.
        #[arg(long, value_name = "NAME", value_parser = ["floc", "reference"])]
        settings: Option<String>,
        /// Override a key, e.g. `--set 'walls.top=Reynolds(50.0)'` (value in RON; quote it for the shell).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Print the derived quantities as JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Measure the aggregates in LAMMPS dumps (ours or anyone's with x y z and radius or
    /// diameter; periodicity from its BOX BOUNDS flags; ITEM: UNITS / TIME and word columns
    /// such as `element` as LAMMPS writes them; `.gz` files gunzipped), or a run's
    /// checkpoint.json (any `.json` file) as the frame of the state it saved. Contacts by
    /// distance; each aggregate's range of centres along each axis (across the walls, and the
    /// shortest arc of the period along a periodic one).
    #[command(alias = "analyze")]
    Analyse {
        /// The dump files (`dump custom` text, or gzipped as `.gz`; a `.json` file is read as
        /// a floc checkpoint), or patterns with `*` and `?` in the file name (quote them:
        /// `'snapshots/dump.*.lammpstrj'`).
        #[arg(required = true)]
        dumps: Vec<PathBuf>,
        /// Frame to analyse, counted from 0; default the last (one dump, without --csv).
        #[arg(long)]
        frame: Option<usize>,
        /// One CSV row per frame of every dump, in order: time (the timestep when a frame has
        /// no ITEM: TIME), n_mean, n_star, rg_star, aggregates, largest.
        #[arg(long, conflicts_with_all = ["frame", "json"])]
        csv: bool,
        /// Spheres touch when their centres are at most (R_i + R_j)(1 + tolerance) apart.
        #[arg(long, default_value_t = floc_analysis::DEFAULT_CONTACT_TOLERANCE)]
        tolerance: f64,
        /// Only atoms of these types are primaries (default: every atom with radius > 0).
        #[arg(long = "type")]
        types: Vec<u32>,
        /// Print one JSON object (summary.json names plus the per-aggregate list).
        #[arg(long)]
        json: bool,
    },
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check {
            scene,
            settings,
            set,
            json,
        } => check(scene.as_deref(), settings.as_deref(), &set, json),
        Command::Contact {
            model,
            radius,
            young,
            poisson,
            surface_energy,
            max_overlap,
            points,
        } => {
            let model = match model.as_str() {
                "hertz" => floc_core::scene::AdhesionModel::Hertz,
                "dmt" => floc_core::scene::AdhesionModel::Dmt,
                _ => floc_core::scene::AdhesionModel::Jkr,
            };
            let opts = contact::ContactOptions {
                model,
                radius,
                young,
                poisson,
                surface_energy,
                max_overlap,
                points,
            };
            contact::curve(&opts).map(|csv| print!("{csv}")).input()
        }
        Command::Run {
            scene,
            out,
            settings,
            set,
            until,
            steps,
            until_steady,
            threads,
            force,
            stop_after,
        } => with_end(set, until, steps)
            .and_then(|set| load_scene_text(scene.as_deref(), settings.as_deref(), &set))
            .and_then(|(s, text)| {
                let provenance = run::Provenance::new(scene.as_deref().zip(text.as_deref()));
                in_pool(threads, || {
                    run::run(
                        &s,
                        &out,
                        &run::RunOptions {
                            until_steady,
                            stop_after,
                            force,
                            provenance,
                        },
                    )
                })
            }),
        Command::Resume {
            dir,
            until,
            steps,
            set,
            threads,
            stop_after,
        } => {
            let end = until.map(run::NewEnd::Until).or(steps.map(run::NewEnd::Steps));
            in_pool(threads, || {
                run::resume(&dir, end, &set, stop_after, run::command_line())
            })
        }
        Command::Analyse {
            dumps,
            frame,
            csv,
            tolerance,
            types,
            json,
        } => analyse::run(
            &dumps,
            &analyse::AnalyseOptions {
                frame,
                tolerance,
                types: &types,
                json,
                csv,
            },
        )
        .input(),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(exit::code(&e));
    }
}

/// The `--set` overrides of `floc run` with `--until T` or `--steps N` as the last one
/// (`time.end=Time(T)`, `time.end=Steps(N)`); either with a `--set time.end` is refused.
fn with_end(mut set: Vec<String>, until: Option<f64>, steps: Option<u64>) -> Result<Vec<String>> {
    let end = match (until, steps) {
        (Some(t), _) if !(t.is_finite() && t > 0.0) => {
            return Err(anyhow::anyhow!("--until {t}: must be a finite time > 0 s")).input()
        }
        (_, Some(0)) => return Err(anyhow::anyhow!("--steps 0: must be at least 1")).input(),
        (Some(t), _) => format!("time.end=Time({t:?})"),
        (_, Some(n)) => format!("time.end=Steps({n})"),
        (None, None) => return Ok(set),
    };
    if let Some(o) = set.iter().find(|o| {
        o.split('=')
            .next()
            .is_some_and(|k| k.trim().starts_with("time.end") || k.trim() == "time")
    }) {
        let flag = if until.is_some() { "--until" } else { "--steps" };
        return Err(anyhow::anyhow!(
            "{flag} and --set {o} both set the end: choose one"
        ))
        .input();
    }
    set.push(end);
    Ok(set)
}

/// Runs `job` on a thread pool of `threads` threads (`--threads`; default: all cores). The
/// job itself runs on a pool thread, so that its parallel loops start without handing work
/// across threads: the DEM sub-steps alone make hundreds of such calls per step, and from a
/// thread outside the pool each one wakes a worker and puts the caller to sleep.
fn in_pool<T: Send>(threads: Option<usize>, job: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(anyhow::anyhow!("--threads = 0: must be at least 1")).input();
        }
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .context("cannot size the thread pool")?
        .install(job)
}

/// Loads a scene file (or the embedded default), applies `--settings` and then the `--set`
/// overrides; any error is bad input.
fn load_scene(path: Option<&Path>, settings: Option<&str>, overrides: &[String]) -> Result<Scene> {
    load_scene_text(path, settings, overrides).map(|(scene, _)| scene)
}

/// [`load_scene`], also returning the scene file's text.
fn load_scene_text(
    path: Option<&Path>,
    settings: Option<&str>,
    overrides: &[String],
) -> Result<(Scene, Option<String>)> {
    let read = || -> Result<(Scene, Option<String>)> {
        let (mut scene, text) = match path {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("cannot read scene {}", p.display()))?;
                let scene = Scene::from_ron(&text).with_context(|| format!("in {}", p.display()))?;
                (scene, Some(text))
            }
            None => (Scene::embedded_default(), None),
        };
        for o in overrides {
            scene = scene.with_override(o)?;
        }
        // After the overrides, since the bundle depends on them (the reference modulus on the
        // wall speed); an override of a key the bundle fixes would be lost, so it is refused.
        if let Some(name) = settings {
            let settings = Settings::from_name(name)?;
            if let Some((o, key)) = overrides.iter().find_map(|o| {
                let path = o.split('=').next().unwrap_or("").trim();
                floc_core::settings::fixed_keys(settings)
                    .iter()
                    .find(|k| k.starts_with(path) || path.starts_with(**k))
                    .map(|k| (o, k))
            }) {
                anyhow::bail!(
                    "--set {o}: `{key}` is fixed by --settings {name} (docs/model.md §9); \
                     drop the --set, or use --settings floc to vary it"
                );
            }
            scene = floc_coupling::settings::apply(&scene, settings)?;
        }
        Ok((scene, text))
    };
    read().input()
}

fn check(path: Option<&Path>, settings: Option<&str>, overrides: &[String], json: bool) -> Result<()> {
    let scene = load_scene(path, settings, overrides)?;
    let (d, plan) = floc_coupling::validate(&scene).input()?;
    if json {
        /// The scene's derived quantities, its step and what its run will cost, as one object.
        #[derive(serde::Serialize)]
        struct Checked<'a> {
            #[serde(flatten)]
            derived: &'a Derived,
            #[serde(flatten)]
            step: &'a StepPlan,
            #[serde(flatten)]
            cost: Cost,
        }
        let checked = Checked {
            derived: &d,
            step: &plan,
            cost: Cost::of(&scene, &d, &plan),
        };
        println!("{}", serde_json::to_string_pretty(&checked)?);
    } else {
        print!("{}", describe(&scene, &d, &plan));
    }
    Ok(())
}

/// What a run of a scene will cost (`floc check`).
#[derive(serde::Serialize)]
struct Cost {
    /// Steps to `time.end` (at most, with `time.until_steady`).
    steps: u64,
    /// The simulated time at the end, s.
    end_time_s: f64,
    /// Shear strains γ̇ t to the end; null without a moving wall.
    strains: Option<f64>,
    /// The wall time at [`estimate::PARTICLE_STEPS_PER_S`], s.
    wall_time_estimate_s: f64,
    /// The run's peak memory, bytes.
    memory_estimate_bytes: f64,
}

impl Cost {
    fn of(scene: &Scene, d: &Derived, plan: &StepPlan) -> Self {
        let steps = estimate::steps_of(&scene.time.end, plan.dt);
        let end_time_s = steps as f64 * plan.dt;
        Self {
            steps,
            end_time_s,
            strains: estimate::strains(scene, d, end_time_s),
            wall_time_estimate_s: estimate::wall_seconds(&d.counts, steps),
            memory_estimate_bytes: estimate::memory_bytes(&d.counts),
        }
    }
}

fn opt(v: Option<f64>, fmt: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "n/a".to_string(), fmt)
}

/// Human-readable report of a validated scene.
fn describe(scene: &Scene, d: &Derived, plan: &StepPlan) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let b = &plan.bounds;
    let _ = writeln!(s, "scene: {} (settings: {})", scene.name, scene.settings.name());
    let _ = writeln!(s, "dimensionless groups:");
    let _ = writeln!(s, "  Re   = {}", opt(d.re, |v| format!("{v:.3}")));
    let _ = writeln!(s, "  Ad   = {}", opt(d.ad, |v| format!("{v:.3e}")));
    let _ = writeln!(s, "  Mach = {}", opt(d.mach, |v| format!("{v:.4}")));
    let _ = writeln!(s, "flow:");
    let _ = writeln!(s, "  top-wall velocity U = {:.4e} m/s", d.top_velocity);
    let _ = writeln!(
        s,
        "  sound speed c0      = {}",
        opt(d.sound_speed, |v| format!("{v:.4e} m/s"))
    );
    let _ = writeln!(
        s,
        "  kernel support h    = {}",
        opt(d.support, |v| format!("{v:.4e} m"))
    );
    if let Some(lat) = &d.lattice {
        let _ = writeln!(
            s,
            "  fluid lattice       = {} x {} x {} cells, spacing ({:.4e}, {:.4e}, {:.4e}) m",
            lat.cells[0], lat.cells[1], lat.cells[2], lat.spacing[0], lat.spacing[1], lat.spacing[2]
        );
        let _ = writeln!(s, "  wall layers         = {} per wall", d.wall_layers);
    }
    let _ = writeln!(s, "solids:");
    let _ = writeln!(
        s,
        "  count = {}, volume fraction = {:.4} %",
        d.solid_count,
        100.0 * d.solid_volume_fraction
    );
    let _ = writeln!(s, "  surface energy γ = {:.4e} J/m²", d.surface_energy);
    let _ = writeln!(s, "particles:");
    let c = &d.counts;
    let _ = writeln!(
        s,
        "  fluid = {}, wall = {}, solid = {}, total = {}",
        c.fluid, c.wall, c.solid, c.total
    );
    let _ = writeln!(s, "time-step bounds:");
    let _ = writeln!(s, "  acoustic   = {}", opt(b.acoustic, |v| format!("{v:.4e} s")));
    let _ = writeln!(s, "  viscous    = {}", opt(b.viscous, |v| format!("{v:.4e} s")));
    let _ = writeln!(
        s,
        "  body force = {}",
        opt(b.body_force, |v| format!("{v:.4e} s"))
    );
    let _ = writeln!(
        s,
        "  contact    = {}",
        opt(b.contact, |v| format!(
            "{v:.4e} s (contact time {:.4e} s)",
            b.contact_time.unwrap_or(0.0)
        ))
    );
    let _ = writeln!(s, "  dt = {:.4e} s, bound by: {}", plan.dt, plan.binding);
    let _ = writeln!(s, "  DEM sub-steps per step = {}", plan.dem_substeps);
    let cost = Cost::of(scene, d, plan);
    let at_most = if scene.time.until_steady { " at most" } else { "" };
    let _ = writeln!(s, "run:");
    let _ = writeln!(
        s,
        "  steps{at_most}    = {} to t = {:.4e} s{}",
        cost.steps,
        cost.end_time_s,
        opt(cost.strains, |v| format!(", {v:.1} shear strains"))
    );
    let _ = writeln!(
        s,
        "  wall time ≈ {} (at {:.2e} particle-steps/s, the reference cell on two cores of an AMD EPYC with its 14 DEM sub-steps a step; machines, threads and scenes with more sub-steps differ)",
        estimate::hms(cost.wall_time_estimate_s),
        estimate::PARTICLE_STEPS_PER_S
    );
    let _ = writeln!(
        s,
        "  memory    ≈ {} (peak, {} particles)",
        estimate::size(cost.memory_estimate_bytes),
        d.counts.total
    );
    let _ = writeln!(s, "active modules:");
    for m in &d.modules {
        let _ = writeln!(s, "  - {m}");
    }
    let warnings: Vec<String> = d
        .warnings
        .iter()
        .cloned()
        .chain(run::warnings_before(scene, d, plan, false))
        .collect();
    if warnings.is_empty() {
        let _ = writeln!(s, "warnings: none");
    } else {
        let _ = writeln!(s, "warnings:");
        for w in &warnings {
            let _ = writeln!(s, "  ! {w}");
        }
    }
    s
}
