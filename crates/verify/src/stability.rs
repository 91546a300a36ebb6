//! The stability table (verification cases 13–15): stiff and extreme settings and
//! degenerate scenes, each with the outcome floc must give — a bounded run (with the step and
//! sub-steps it chose) or a refusal whose message names the problem. Nothing may end in NaN or
//! a panic: a panic is caught and reported as a failure of the row.

use std::panic::{catch_unwind, AssertUnwindSafe};

use floc_core::scene::*;
use floc_core::Scene;
use floc_coupling::World;

use crate::timed;

/// What a row must show.
#[derive(Clone, Debug, PartialEq)]
pub enum Expect {
    /// Runs its steps with every speed finite and at most `max_speed` (m/s); when `warning`
    /// is set, validation must have warned with a message containing it.
    Bounded {
        /// Speed bound, m/s.
        max_speed: f64,
        /// A substring the warnings must contain.
        warning: Option<&'static str>,
    },
    /// Refused, with a message containing this.
    Refused(&'static str),
    /// Warned with a message containing `warning`, then either bounded by `max_speed` or
    /// stopped by a guard with its message (verification case 14: "warned, still bounded or refused
    /// with a clear message").
    WarnedThenBoundedOrStopped {
        /// Speed bound, m/s.
        max_speed: f64,
        /// A substring the warnings must contain.
        warning: &'static str,
    },
}

/// What a row did.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Ran its steps.
    Bounded {
        /// Outer step, s.
        dt: f64,
        /// The bound that set it.
        binding: String,
        /// DEM sub-steps per outer step.
        substeps: u32,
        /// Steps run.
        steps: u64,
        /// Largest speed seen, m/s.
        max_speed: f64,
        /// Validation warnings.
        warnings: Vec<String>,
    },
    /// Refused by validation or stopped by a guard, with its message.
    Refused(String),
    /// Panicked, or stopped where it should have run.
    Failed(String),
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityRow {
    /// Spec case number.
    pub case: &'static str,
    /// The setting in words.
    pub setting: String,
    /// What it must show.
    pub expect: Expect,
    /// What it showed.
    pub outcome: Outcome,
    /// Wall time, s.
    pub seconds: f64,
}

impl StabilityRow {
    /// Whether the outcome is the expected one.
    pub fn pass(&self) -> bool {
        // Every speed finite and within the bound, and the expected warning given.
        let within = |max_speed: f64, warning: Option<&str>| match &self.outcome {
            Outcome::Bounded {
                max_speed: v,
                warnings,
                ..
            } => {
                v.is_finite()
                    && *v <= max_speed
                    && warning.is_none_or(|s| warnings.iter().any(|w| w.contains(s)))
            }
            _ => false,
        };
        match (&self.expect, &self.outcome) {
            (Expect::Bounded { max_speed, warning }, _) => within(*max_speed, *warning),
            (Expect::Refused(s), Outcome::Refused(m)) => m.contains(s),
            (Expect::WarnedThenBoundedOrStopped { .. }, Outcome::Refused(m)) => {
                m.starts_with("stopped by a guard")
            }
            (Expect::WarnedThenBoundedOrStopped { max_speed, warning }, _) => {
                within(*max_speed, Some(warning))
            }
            _ => false,
        }
    }
}

/// Runs `scene` for `steps` steps (or records its refusal).
fn run(scene: &Scene, steps: u64) -> Outcome {
    let attempt = catch_unwind(AssertUnwindSafe(|| -> Outcome {
        let mut w = match World::new(scene) {
            Ok(w) => w,
            Err(e) => return Outcome::Refused(e.to_string()),
        };
        let mut vmax: f64 = 0.0;
        for _ in 0..steps {
            if let Err(e) = w.step() {
                return Outcome::Refused(format!("stopped by a guard: {e}"));
            }
            for v in &w.particles.velocity {
                let s = v.length();
                vmax = if s.is_nan() { f64::NAN } else { vmax.max(s) };
            }
        }
        Outcome::Bounded {
            dt: w.step_plan.dt,
            binding: w.step_plan.binding.clone(),
            substeps: w.step_plan.dem_substeps,
            steps,
            max_speed: vmax,
            warnings: w.derived.warnings.clone(),
        }
    }));
    attempt.unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Outcome::Failed(format!("panicked: {msg}"))
    })
}

fn reference(edit: impl FnOnce(&mut Scene)) -> Scene {
    let mut s = Scene::default();
    edit(&mut s);
    s
}

fn solids(s: &mut Scene) -> &mut Solids {
    s.solids.get_or_insert_with(Solids::default)
}

/// A dry periodic box of side `side` with the given primaries.
fn dry(side: f64, n: u32, placement: Placement, edit: impl FnOnce(&mut Solids)) -> Scene {
    let mut so = Solids {
        amount: Amount::Count(n),
        surface_energy: SurfaceEnergy::Gamma(1e-7),
        placement,
        ..Solids::default()
    };
    edit(&mut so);
    Scene {
        name: "dry".into(),
        domain: Domain {
            size: [side; 3],
            periodic: [true; 3],
        },
        fluid: None,
        walls: None,
        solids: Some(so),
        ..Scene::default()
    }
}

fn at(x: [f64; 3], v: [f64; 3]) -> Primary {
    Primary {
        position: x,
        velocity: v,
        ..Primary::default()
    }
}

/// Every row of the table, run. `quick` shortens the runs (fewer steps), never drops a row.
pub fn stability_table(quick: bool) -> Vec<StabilityRow> {
    let u_ref = Scene::default().validate().map_or(f64::NAN, |d| d.top_velocity);
    let steps = |n: u64| if quick { n / 2 } else { n };
    let mut rows: Vec<(&'static str, String, Scene, u64, Expect)> = Vec::new();
    let bounded = |max_speed: f64| Expect::Bounded {
        max_speed,
        warning: None,
    };
    // 13: Young's modulus from 1e2 to 1e9 Pa in the reference cell (sub-cycling).
    for e in [1e2, 1e5, 1e7, 1e9] {
        rows.push((
            "13",
            format!("reference cell, E = {e:.0e} Pa"),
            reference(|s| solids(s).young_modulus = e),
            steps(60),
            bounded(2.0 * u_ref),
        ));
    }
    // 13: elastic energy without damping: a dry box of 60 primaries at 2 cm/s; energy
    // conservation bounds every speed by √N v0.
    for e in [1e2, 1e5, 1e9] {
        rows.push((
            "13",
            format!("dry box, 60 primaries at 2 cm/s, no damping, E = {e:.0e} Pa"),
            dry(4e-5, 60, Placement::Random, |so| {
                so.young_modulus = e;
                so.normal_damping = 0.0;
                so.initial_speed = 2e-2;
            }),
            steps(2000),
            bounded(1.01 * 60f64.sqrt() * 2e-2),
        ));
    }
    rows.push((
        "13",
        "dry box, E = 1e9 Pa, explicit Δt = 1e-6 s".into(),
        {
            let mut s = dry(4e-5, 20, Placement::Random, |so| so.young_modulus = 1e9);
            s.time.dt = TimeStep::Fixed(1e-6);
            s
        },
        1,
        Expect::Refused("contact"),
    ));
    // 14: strong adhesion and strong shear.
    for ad in [6e-3, 6e-2] {
        rows.push((
            "14",
            format!("reference cell, Ad = {ad:.0e}"),
            reference(|s| solids(s).surface_energy = SurfaceEnergy::AdhesionNumber(ad)),
            steps(200),
            bounded(2.0 * u_ref),
        ));
    }
    // Strong shear runs 2000 steps (1000 quick): long enough for the instabilities measured at
    // Re = 1500 to show (without density diffusion the Ma 7.5 cell stopped at step 808), which
    // must end in a guard's message, not in NaN.
    rows.push((
        "14",
        format!(
            "reference cell, Re = 150 (reference c0 = 1 m/s: Ma = {:.2})",
            150.0 * u_ref / 15.0
        ),
        reference(|s| {
            if let Some(w) = s.walls.as_mut() {
                w.top = TopWall::Reynolds(150.0)
            }
        }),
        steps(2000),
        Expect::Bounded {
            max_speed: 3.0 * u_ref * 10.0,
            warning: Some("Mach"),
        },
    ));
    // Re = 1500 puts U = 7.5 m/s on the top wall: a primary of E = 1e5 Pa striking a wall at U
    // would pass through it (Hertz impact overlap 1.7 R), which validation refuses. With
    // E = 1e7 Pa the wall contact holds it (0.27 R), and the reference c0 = 1 m/s (Ma 7.5)
    // must warn, then stay bounded or end in a guard's message.
    for (name, ad) in [("", None), (" with Ad = 6e-2", Some(6e-2))] {
        rows.push((
            "14",
            format!("reference cell, Re = 1500{name}, E = 1e7 Pa (reference c0 = 1 m/s: Ma = {:.1}): warned, then bounded or stopped by a guard", 100.0 * u_ref),
            reference(|s| {
                if let Some(w) = s.walls.as_mut() {
                    w.top = TopWall::Reynolds(1500.0)
                }
                solids(s).young_modulus = 1e7;
                if let Some(ad) = ad {
                    solids(s).surface_energy = SurfaceEnergy::AdhesionNumber(ad);
                }
            }),
            steps(2000),
            Expect::WarnedThenBoundedOrStopped {
                max_speed: 3.0 * u_ref * 100.0,
                warning: "Mach",
            },
        ));
    }
    rows.push((
        "14",
        "reference cell, Re = 1500 with c0 = 10 U (Ma = 0.1) and E = 1e5 Pa: a primary striking a wall at U would pass through it, refused before it runs".into(),
        reference(|s| {
            if let Some(w) = s.walls.as_mut() {
                w.top = TopWall::Reynolds(1500.0)
            }
            s.sph.sound_speed = SoundSpeed::MachFactor(10.0);
        }),
        steps(2000),
        Expect::Refused("solids.wall_contact.young_modulus"),
    ));
    // 14: the study's extreme corners, as the sweep runs them (c0 = 10 U, 157 primaries, seed
    // 1): Re 150 and 50, Ad 6e-5 and 6e-3, JKR and DMT, over 100 shear strains (2 000 steps
    // quick). With the half-step density every one of them ended in a guard (Re 150 at step
    // 766, Re 50 near step 18 000).
    for re in [150.0, 50.0] {
        for ad in [6e-5, 6e-3] {
            for model in [AdhesionModel::Jkr, AdhesionModel::Dmt] {
                let scene = reference(|s| {
                    s.seed = 1;
                    if let Some(w) = s.walls.as_mut() {
                        w.top = TopWall::Reynolds(re)
                    }
                    s.sph.sound_speed = SoundSpeed::MachFactor(10.0);
                    let so = solids(s);
                    so.adhesion = model;
                    so.surface_energy = SurfaceEnergy::AdhesionNumber(ad);
                });
                let u = u_ref * re / 15.0;
                let dt = floc_coupling::validate(&scene).map_or(f64::NAN, |(_, p)| p.dt);
                let strains = (100.0 * scene.domain.size[1] / u / dt).round() as u64;
                let n = if quick { 2000 } else { strains };
                rows.push((
                    "14",
                    format!(
                        "the grid's corner Re = {re}, Ad = {ad:.0e}, {model:?}, c0 = 10 U, {} ({n} steps)",
                        if quick {
                            "the first 2 000 steps"
                        } else {
                            "100 shear strains"
                        }
                    ),
                    scene,
                    n,
                    bounded(2.0 * u),
                ));
            }
        }
    }
    // 15: degenerate scenes.
    rows.push((
        "15",
        "no fluid and no solids".into(),
        reference(|s| {
            s.fluid = None;
            s.solids = None;
        }),
        1,
        Expect::Refused("needs a fluid, solids, or both"),
    ));
    rows.push((
        "15",
        "a time step above every bound (Δt = 1e-3 s)".into(),
        reference(|s| s.time.dt = TimeStep::Fixed(1e-3)),
        1,
        Expect::Refused("acoustic bound"),
    ));
    rows.push((
        "15",
        "no solids (fluid alone)".into(),
        reference(|s| s.solids = None),
        steps(50),
        bounded(1.5 * u_ref),
    ));
    rows.push((
        "15",
        "no fluid (a dry box of 20 primaries at 1 cm/s)".into(),
        dry(3e-5, 20, Placement::Random, |so| so.initial_speed = 1e-2),
        steps(2000),
        bounded(1.01 * 20f64.sqrt() * 1e-2),
    ));
    rows.push((
        "15",
        "one primary exactly on a periodic face, moving at 1 mm/s".into(),
        dry(
            3e-5,
            1,
            Placement::Explicit(vec![at([3e-5, 1.5e-5, 0.0], [1e-3, 0.0, 0.0])]),
            |_| {},
        ),
        steps(100),
        bounded(1e-3 * (1.0 + 1e-12)),
    ));
    // Overlapping initial primaries (1 µm): the Hertz energy U = (8/15) E √R δ^{5/2}, shared by
    // the two, bounds each speed by √(U/m).
    let (e, r, delta): (f64, f64, f64) = (
        floc_dem_contact::effective_modulus(1e5, 0.33, 1e5, 0.33),
        1.5e-6,
        1e-6,
    );
    let m = 1000.0 * std::f64::consts::PI * 6e-6f64.powi(3) / 6.0;
    let energy_bound = (8.0 / 15.0 * e * r.sqrt() * delta.powf(2.5) / m).sqrt();
    rows.push((
        "15",
        "two primaries overlapping by 1 µm at the start".into(),
        dry(
            3e-5,
            2,
            Placement::Explicit(vec![
                at([1.2e-5, 1.5e-5, 1.5e-5], [0.0; 3]),
                at([1.7e-5, 1.5e-5, 1.5e-5], [0.0; 3]),
            ]),
            |_| {},
        ),
        steps(2000),
        Expect::Bounded {
            max_speed: 1.01 * energy_bound,
            warning: Some("overlap"),
        },
    ));
    rows.push((
        "15",
        "the reference cell with more primaries than fit (α = 60 %)".into(),
        reference(|s| solids(s).amount = Amount::VolumeFraction(0.6)),
        1,
        Expect::Refused("solids.amount"),
    ));
    rows.into_iter()
        .map(|(case, setting, scene, n, expect)| {
            let (outcome, seconds) = timed(|| run(&scene, n));
            StabilityRow {
                case,
                setting,
                expect,
                outcome,
                seconds,
            }
        })
        .collect()
}

/// A one-line summary of an outcome for the table.
pub fn describe(o: &Outcome) -> String {
    match o {
        Outcome::Bounded {
            dt,
            binding,
            substeps,
            steps,
            max_speed,
            warnings,
        } => {
            let mut s = format!(
                "bounded: Δt = {dt:.3e} s ({binding} bound), {substeps} DEM sub-steps, {steps} steps, max speed {max_speed:.3e} m/s"
            );
            if !warnings.is_empty() {
                s.push_str(&format!("; warned: {}", warnings.join(" | ")));
            }
            s
        }
        Outcome::Refused(m) => format!("refused: {m}"),
        Outcome::Failed(m) => format!("FAILED: {m}"),
    }
}
