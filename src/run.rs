//! `floc run`: the time loop with its observers (samples, progress, summary).
//!
//! Files written into the output folder:
//! - `scene.ron`: the scene as run (overrides applied), so the run can be repeated;
//! - `timeseries.csv`: one row per sample, flushed as it is written, so a killed or failed run
//!   keeps every row it had;
//! - `summary.json`: the output contract's fields, written at the end — also when the run
//!   fails, with `"status": "failed"` and the error.

use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use floc_analysis::{detect_steady, Steady, SteadyOptions};
use floc_core::scene::End;
use floc_core::Scene;
use floc_coupling::{Sample, World};
use serde_json::json;

/// Options of one run beyond the scene.
pub struct RunOptions {
    /// Stop once ⟨n⟩ is steady.
    pub until_steady: bool,
}

const TIMESERIES_HEADER: &str =
    "time_s,step,n_mean,n_star,rg_star,aggregates,largest,contacts,ke_fluid_j,ke_solid_j,ke_solid_rot_j,max_mach,u_x_mean_fluid_m_per_s";

fn row(s: &Sample) -> String {
    let dem = match &s.dem {
        Some(d) => format!(
            "{:.6},{:.6e},{:.6},{},{},{}",
            d.summary.n_mean,
            d.summary.n_star,
            d.summary.rg_star,
            d.summary.aggregates,
            d.summary.largest,
            d.contacts
        ),
        None => "nan,nan,nan,0,0,0".to_string(),
    };
    let (ke_s, ke_r) = s
        .dem
        .as_ref()
        .map_or((0.0, 0.0), |d| (d.kinetic_energy, d.rotational_energy));
    let (ke_f, mach, u) = s.fluid.as_ref().map_or((0.0, f64::NAN, f64::NAN), |f| {
        (f.kinetic_energy, f.max_mach, f.mean_velocity_x)
    });
    format!(
        "{:.9e},{},{dem},{ke_f:.6e},{ke_s:.6e},{ke_r:.6e},{mach:.6e},{u:.6e}",
        s.time, s.step
    )
}

/// Time-averaged fluid x-velocity profile across the channel.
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
        std::fs::write(path, out).context("cannot write profile.csv")
    }
}

/// The series a run watches for its steady state: ⟨n⟩ with primaries, the mean fluid
/// x-velocity without.
#[derive(Default)]
struct Series {
    times: Vec<f64>,
    n_means: Vec<f64>,
}

impl Series {
    /// Appends a sample to `timeseries.csv` (flushed) and to the series.
    fn record(&mut self, s: &Sample, ts: &mut BufWriter<File>) -> Result<()> {
        writeln!(ts, "{}", row(s))?;
        ts.flush()?;
        if let Some(d) = &s.dem {
            self.times.push(s.time);
            self.n_means.push(d.summary.n_mean);
        } else if let Some(f) = &s.fluid {
            self.times.push(s.time);
            self.n_means.push(f.mean_velocity_x);
        }
        Ok(())
    }

    fn steady(&self) -> Option<Steady> {
        detect_steady(&self.times, &self.n_means, &SteadyOptions::default())
    }
}

/// Runs a scene into `out`. Returns an error (after writing the summary) when the run fails.
pub fn run(scene: &Scene, out: &Path, opts: &RunOptions) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create output folder {}", out.display()))?;
    std::fs::write(out.join("scene.ron"), scene.to_ron()).context("cannot write scene.ron")?;
    let mut world = World::new(scene)?;
    for w in &world.derived.warnings {
        eprintln!("warning: {w}");
    }
    let dt = world.dt();
    let total_steps = match scene.time.end {
        End::Steps(n) => n,
        End::Time(t) => ((t / dt) - 1e-9).ceil().max(1.0) as u64,
    };
    let sample_every = ((scene.output.sample_interval / dt).round() as u64).max(1);
    let until_steady = opts.until_steady || scene.time.until_steady;

    let ts_path = out.join("timeseries.csv");
    let mut ts = BufWriter::new(File::create(&ts_path).context("cannot create timeseries.csv")?);
    writeln!(ts, "{TIMESERIES_HEADER}")?;
    let mut series = Series::default();
    let mut profile = Profile::new(scene.output.profile_bins as usize, scene.domain.size[1]);
    // The profile averages the samples of the last fifth of the planned run.
    let profile_from = (0.8 * total_steps as f64) as u64;
    let mut last = world.sample();
    series.record(&last, &mut ts)?;

    let start = Instant::now();
    let mut progress = Progress::new(total_steps);
    let mut failure = None;
    let mut steady: Option<Steady> = None;
    let mut mach_warned = false;
    while world.step_count() < total_steps {
        if let Err(e) = world.step() {
            failure = Some(e.to_string());
            break;
        }
        if world.step_count() % sample_every == 0 || world.step_count() == total_steps {
            last = world.sample();
            series.record(&last, &mut ts)?;
            if let Some(f) = &last.fluid {
                if f.max_mach > 0.1 && !mach_warned {
                    eprintln!(
                        "warning: step {}: the fastest fluid particle is at Mach {:.3} (above 0.1)",
                        world.step_count(),
                        f.max_mach
                    );
                    mach_warned = true;
                }
            }
            if world.sph.is_some() && world.step_count() >= profile_from {
                profile.add(&world);
            }
            if until_steady {
                steady = series.steady();
                if steady.is_some() {
                    break;
                }
            }
        }
        progress.tick(world.step_count(), world.time(), start.elapsed().as_secs_f64());
    }
    progress.finish();
    ts.flush()?;
    if world.sph.is_some() {
        if profile.bins.iter().all(|b| b.1 == 0) {
            // Stopped early (steady or failed): the profile of the last state.
            profile.add(&world);
        }
        profile.write(&out.join("profile.csv"))?;
    }
    if steady.is_none() {
        steady = series.steady();
    }
    let wall = start.elapsed().as_secs_f64();
    let d = &world.derived;
    let steps = world.step_count();
    let summary = last.dem.as_ref().map(|s| &s.summary);
    let n_mean = steady.map(|s| s.mean).or(summary.map(|s| s.n_mean));
    let n_star = match (n_mean, summary) {
        (Some(n), Some(s)) if s.primaries > 0 => Some(n / s.primaries as f64),
        _ => None,
    };
    let doc = json!({
        "status": if failure.is_some() { "failed" } else { "ok" },
        "error": failure,
        "scene": scene.name,
        "seed": scene.seed,
        "steps": steps,
        "sim_time_s": world.time(),
        "wall_time_s": wall,
        "particles": {
            "fluid": d.counts.fluid,
            "wall": d.counts.wall,
            "solid": d.counts.solid,
            "total": d.counts.total,
        },
        "particle_steps_per_s": if wall > 0.0 { (d.counts.total as f64 * steps as f64) / wall } else { 0.0 },
        "re": d.re,
        "ad": d.ad,
        "mach": d.mach,
        "dt_s": dt,
        "dt_binding": d.binding,
        "dem_substeps": d.dem_substeps,
        "solid_volume_fraction": d.solid_volume_fraction,
        "n_mean": n_mean,
        "n_star": n_star,
        "rg_star": summary.map(|s| s.rg_star),
        "aggregates": summary.map(|s| s.aggregates),
        "largest": summary.map(|s| s.largest),
        "regime": n_star.map(|n| floc_analysis::regime(n).name()),
        "shape": summary.map(|s| s.shape.name()),
        "steady": steady.is_some(),
        "steady_window": steady.map(|s| json!({
            "start_time_s": s.start_time,
            "end_time_s": s.end_time,
            "mean": s.mean,
            "std": s.std,
            "samples": s.samples,
        })),
        "warnings": d.warnings,
    });
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&doc)? + "\n",
    )
    .context("cannot write summary.json")?;
    match failure {
        Some(e) => anyhow::bail!("run failed: {e} (outputs so far kept in {})", out.display()),
        None => Ok(()),
    }
}

/// Progress on stderr: a live line on a terminal, a plain line every 10 s otherwise.
struct Progress {
    total: u64,
    terminal: bool,
    last_report: f64,
}

impl Progress {
    fn new(total: u64) -> Self {
        Self {
            total,
            terminal: std::io::stderr().is_terminal(),
            last_report: 0.0,
        }
    }

    fn tick(&mut self, step: u64, time: f64, wall: f64) {
        let every = if self.terminal { 0.2 } else { 10.0 };
        if wall - self.last_report < every {
            return;
        }
        self.last_report = wall;
        let frac = step as f64 / self.total as f64;
        let eta = if frac > 0.0 {
            wall * (1.0 - frac) / frac
        } else {
            0.0
        };
        let line = format!(
            "step {step}/{} ({:.1} %), t = {time:.4e} s, {:.0} steps/s, ETA {eta:.0} s",
            self.total,
            100.0 * frac,
            step as f64 / wall
        );
        if self.terminal {
            eprint!("\r{line}   ");
        } else {
            eprintln!("{line}");
        }
    }

    fn finish(&self) {
        if self.terminal && self.last_report > 0.0 {
            eprintln!();
        }
    }
}
