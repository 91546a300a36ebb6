//! The world of a run and its outer step.

use floc_core::{build_particles, DVec3, Derived, ParticleKind, ParticleStore, Scene, SceneError};
use floc_neighbour::NeighbourError;
use thiserror::Error;

use crate::dem::{DemModule, DemSample};
use crate::sph::{FluidFirst, SphModule};
use crate::step_plan::StepPlan;
use crate::stokes::LiquidExchange;

/// Why a world cannot be set up.
#[derive(Debug, Error)]
pub enum WorldError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The neighbour search refuses the geometry. (Not its `source`: the message already
    /// holds it, and a report of the error chain would print it twice.)
    #[error("neighbour search: {0}")]
    Neighbour(NeighbourError),
    /// A checkpoint that cannot be resumed.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

impl From<NeighbourError> for WorldError {
    fn from(e: NeighbourError) -> Self {
        WorldError::Neighbour(e)
    }
}

/// Why a step failed. Each names the step, the particle (stable id) and the quantity.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StepError {
    /// A position or velocity became NaN or infinite.
    #[error("step {step}: {kind:?} particle {id} has a non-finite {quantity} ({value})")]
    NonFinite {
        /// Outer step at which it was detected.
        step: u64,
        /// Particle id.
        id: u64,
        /// Particle kind.
        kind: ParticleKind,
        /// `position`, `velocity` or `angular velocity`.
        quantity: &'static str,
        /// The value, as text.
        value: String,
    },
    /// A primary crossed a wall plane.
    #[error("step {step}: solid particle {id} left the channel through the {wall} wall (y = {y:e} m, channel 0 to {h:e} m)")]
    LeftChannel {
        /// Outer step.
        step: u64,
        /// Particle id.
        id: u64,
        /// `bottom` or `top`.
        wall: &'static str,
        /// Its y, m.
        y: f64,
        /// Channel height, m.
        h: f64,
    },
    /// A density left its bounds (the liquid is no longer weakly compressible).
    #[error("step {step}: {kind:?} particle {id} has density {density:e} kg/m³, outside [{lo:e}, {hi:e}] (0.5 to 2 ρ0): the step or c0 is unstable")]
    Density {
        /// Outer step.
        step: u64,
        /// Particle id.
        id: u64,
        /// Particle kind.
        kind: ParticleKind,
        /// Its density.
        density: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A fluid particle left the box through a wall.
    #[error("step {step}: fluid particle {id} left the box through the walls (y = {y:e} m)")]
    LeftBox {
        /// Outer step.
        step: u64,
        /// Particle id.
        id: u64,
        /// Its y, m.
        y: f64,
    },
    /// The neighbour search failed (a particle escaped to infinity).
    #[error("step {step}: neighbour search: {cause}")]
    Neighbour {
        /// Outer step.
        step: u64,
        /// The cause (in the message, so not a `source`: the chain would print it twice).
        cause: NeighbourError,
    },
}

/// One sample of a world.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Simulated time, s.
    pub time: f64,
    /// Outer step.
    pub step: u64,
    /// DEM measures, when there are primaries.
    pub dem: Option<DemSample>,
    /// Fluid measures, when there is a fluid.
    pub fluid: Option<FluidSample>,
}

/// Fluid measures at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct FluidSample {
    /// Kinetic energy of the fluid, J.
    pub kinetic_energy: f64,
    /// Largest fluid speed / c0.
    pub max_mach: f64,
    /// Mean x-velocity of the fluid particles, m/s.
    pub mean_velocity_x: f64,
    /// Mean fluid density / ρ0 − 1: in a closed cell it stays near 0, and a drift of it is
    /// a drift of the continuity density (the whole liquid's pressure level with it).
    pub mean_density_deviation: f64,
    /// Largest |ρ/ρ0 − 1| of a fluid particle: the local compressibility error, of order Ma²
    /// in a steady flow.
    pub max_density_deviation: f64,
}

/// The state of a run: plain data that the step advances.
#[derive(Clone, Debug)]
pub struct World {
    /// The scene.
    pub scene: Scene,
    /// Its derived quantities.
    pub derived: Derived,
    /// Its time step.
    pub step_plan: StepPlan,
    /// All particles.
    pub particles: ParticleStore,
    /// The DEM module, when the scene has primaries.
    pub dem: Option<DemModule>,
    /// The SPH module, when the scene has a fluid.
    pub sph: Option<SphModule>,
    /// Whether the fluid pass of the SPH sums runs while the solids take their sub-steps,
    /// where it can (see [`SphModule::fluid_pass_ready`]); true unless set. Off, it runs
    /// after them: the same sums, bit for bit, for tests and timings.
    pub fluid_pass_while_solids_move: bool,
    /// The exchange of the Stokes coupling between the liquid and the primaries (with a
    /// fluid, primaries and `coupling.hydrodynamics: Stokes`).
    liquid: Option<LiquidExchange>,
    time: f64,
    step: u64,
    wall_impulse: DVec3,
}

/// Kicks the primaries with their SPH force and torque over `h`.
///
/// The fluid torque is a relaxation T = −K (ω_eval − ω_f) towards the fluid's rotation ω_f,
/// with I/K (≈ 1e-7 s for a 6 µm sphere) far below any SPH step: an explicit kick would blow
/// up, so the spin is advanced exactly for that linear relaxation,
/// ω ← ω_f + (ω − ω_f) e^{−K h / I}, ω_f = ω_eval + T/K.
fn kick_solids(dem: &DemModule, sph: &SphModule, p: &mut ParticleStore, h: f64, omega_eval: &[DVec3]) {
    let (torque, stiffness) = (sph.torque(), sph.spin_stiffness());
    for (k, &i) in dem.solids.iter().enumerate() {
        if dem.is_held(k) {
            continue;
        }
        p.velocity[i] += sph.force[i] * (h / p.mass[i]);
        if dem.rotation && !torque.is_empty() && stiffness[i] > 0.0 {
            let target = omega_eval[k] + torque[i] / stiffness[i];
            let decay = (-stiffness[i] * h / dem.inertia[k]).exp();
            p.angular_velocity[i] = target + (p.angular_velocity[i] - target) * decay;
        }
    }
}

impl World {
    /// Validates the scene, builds its particles and the modules it needs.
    pub fn new(scene: &Scene) -> Result<World, WorldError> {
        let (derived, step_plan) = crate::validate(scene)?;
        let mut particles = build_particles(scene, &derived)?;
        let sph = match scene.fluid {
            Some(_) => Some(SphModule::new(scene, &derived, &step_plan, &mut particles)?),
            None => None,
        };
        let dem = if particles.count(ParticleKind::Solid) > 0 {
            Some(DemModule::new(scene, &derived, &step_plan, &particles)?)
        } else {
            None
        };
        let liquid = match (&sph, &dem) {
            (Some(_), Some(d)) if d.stokes.is_some() => Some(LiquidExchange::default()),
            _ => None,
        };
        let mut world = World {
            scene: scene.clone(),
            derived,
            step_plan,
            particles,
            dem,
            sph,
            fluid_pass_while_solids_move: true,
            liquid,
            time: 0.0,
            step: 0,
            wall_impulse: DVec3::ZERO,
        };
        world.exchange_with_liquid();
        Ok(world)
    }

    /// The Stokes coupling's exchange at the end of a step (see `crate::stokes`): the fluid
    /// takes the reaction of the drag impulses the primaries took, then the liquid at each
    /// primary is fitted for the next step. Nothing without that coupling.
    pub(crate) fn exchange_with_liquid(&mut self) {
        if let (Some(liquid), Some(sph), Some(dem)) = (&mut self.liquid, &self.sph, &mut self.dem) {
            let drag = dem.stokes.as_mut().expect("the Stokes coupling has its drag");
            let dt = self.step_plan.dt;
            liquid.exchange(
                sph,
                drag,
                &dem.solids,
                (&self.derived.sim_box, dt),
                &mut self.particles,
            );
        }
    }

    /// Sets the step counter (and the time) of a restored world.
    pub(crate) fn set_step(&mut self, step: u64) {
        self.step = step;
        self.time = step as f64 * self.step_plan.dt;
    }

    pub(crate) fn set_wall_impulse(&mut self, j: DVec3) {
        self.wall_impulse = j;
    }

    /// Outer steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Outer time step, s.
    pub fn dt(&self) -> f64 {
        self.step_plan.dt
    }

    /// Advances one outer step, as a two-level (RESPA) velocity Verlet, in four phases and
    /// the guards:
    ///
    /// ```text
    /// 1 first_half_kick   fluid: kick Δt/2 and drift     solids: kick Δt/2 with their SPH force
    /// 2 dem_substeps      solids: n velocity Verlets of Δt/n with the contact forces only
    /// 3 sph_rates         SPH sums at the new positions
    /// 4 second_half_kick  fluid: kick Δt/2               solids: kick Δt/2 with the new SPH force
    ///   guard             non-finite values, densities, particles outside the channel
    /// ```
    ///
    /// With `coupling.hydrodynamics: Stokes` the primaries take no SPH force: the liquid's drag
    /// acts within the sub-steps of phase 2, and phase 4 ends with the exchange (the
    /// reaction to the fluid, the liquid fitted at each primary for the next step).
    ///
    /// Fluid and solids receive each fluid–solid pair force with the same weights, so the
    /// momentum of fluid + solids changes only by the wall impulse.
    ///
    /// In vector lanes the SPH sums take two passes (see `floc_sph::rates_in_two_passes`):
    /// the fluid rows, which read nothing of the solids, then the solid rows. The fluid pass
    /// runs alongside phase 2 (one core each, the second joining the fluid pass when the
    /// sub-steps end; `fluid_pass_alongside_substeps`)
    /// unless the fluid and walls alone ask for a rebuild of the pair list; should the solids
    /// ask for one, the sums are redone in phase 3. Either way the sums are those of a pass
    /// after the sub-steps, bit for bit (`fluid_pass_while_solids_move` off tests it).
    pub fn step(&mut self) -> Result<(), StepError> {
        let step = self.step + 1;
        self.first_half_kick();
        let fluid_first = self.fluid_pass_alongside_substeps();
        self.dem_substeps(fluid_first)
            .map_err(|cause| StepError::Neighbour { step, cause })?;
        self.sph_rates(fluid_first)
            .map_err(|cause| StepError::Neighbour { step, cause })?;
        self.second_half_kick();
        self.step = step;
        self.time = step as f64 * self.step_plan.dt;
        self.guard()
    }

    /// Phase 1, the first half of the outer step: the fluid kicks Δt/2 with its SPH rates
    /// and drifts Δt; the primaries kick Δt/2 with their SPH force and torque (the wall
    /// impulse of that half kick counted).
    fn first_half_kick(&mut self) {
        let (b, dt) = (self.derived.sim_box, self.step_plan.dt);
        if let Some(sph) = &mut self.sph {
            self.wall_impulse += sph.wall_force() * (-0.5 * dt);
            sph.first_half(&b, &mut self.particles, dt);
            if let Some(dem) = self.dem.as_mut().filter(|d| d.stokes.is_none()) {
                kick_solids(dem, sph, &mut self.particles, 0.5 * dt, &dem.spin_at_evaluation);
            }
        }
    }

    /// Whether the fluid pass of the SPH sums, which reads nothing of the solids, runs
    /// alongside the DEM sub-steps (see [`SphModule::fluid_pass_ready`]): `Some` with what it
    /// needs to know of the fluid's moves, where it can and `fluid_pass_while_solids_move` is
    /// on; `None` leaves the whole sum to [`sph_rates`](Self::sph_rates).
    fn fluid_pass_alongside_substeps(&mut self) -> Option<FluidFirst> {
        match (&mut self.sph, &self.dem) {
            (Some(sph), Some(_)) if self.fluid_pass_while_solids_move => {
                sph.fluid_pass_ready(&self.derived.sim_box, &self.particles)
            }
            _ => None,
        }
    }

    /// Phase 2, the DEM sub-steps: the primaries' contact forces, each sub-step a velocity
    /// Verlet of Δt/n (coasting primaries far from any other move in one drift). With
    /// `fluid_first`, the fluid pass of the SPH sums runs at the same time on another core
    /// (the DEM reads neither kinds nor densities, which the fluid pass takes meanwhile).
    fn dem_substeps(&mut self, fluid_first: Option<FluidFirst>) -> Result<(), NeighbourError> {
        let b = self.derived.sim_box;
        let Some(dem) = &mut self.dem else {
            return Ok(());
        };
        match (&mut self.sph, fluid_first) {
            (Some(sph), Some(_)) => {
                let p = &mut self.particles;
                let (kind, mut density) = (std::mem::take(&mut p.kind), std::mem::take(&mut p.density));
                let (substeps, ()) = floc_neighbour::join_as_caller(
                    || dem.substeps_of_step(&b, p),
                    || sph.fluid_pass(&b, &kind, &mut density),
                );
                (p.kind, p.density) = (kind, density);
                substeps
            }
            _ => dem.substeps_of_step(&b, &mut self.particles),
        }?;
        self.wall_impulse += std::mem::take(&mut dem.wall_impulse);
        Ok(())
    }

    /// Phase 3, the SPH rates at the new positions: the solid pass after a fluid pass that
    /// ran alongside the sub-steps, else the whole sum. The fluid sees each primary move
    /// with its mean velocity over the step, the one its SPH position change was made with
    /// (see `SphModule::compute`).
    fn sph_rates(&mut self, fluid_first: Option<FluidFirst>) -> Result<(), NeighbourError> {
        let b = self.derived.sim_box;
        let Some(sph) = &mut self.sph else {
            return Ok(());
        };
        let moved = self
            .dem
            .as_ref()
            .map(|d| (&d.solids[..], &d.step_displacement[..], self.step_plan.dt));
        match fluid_first {
            Some(departed) => sph.solid_pass(&b, &mut self.particles, moved, departed),
            None => sph.compute(&b, &mut self.particles, moved),
        }
    }

    /// Phase 4, the second half: the fluid kicks Δt/2 with its new rates, the primaries with
    /// their new SPH force and torque, evaluated with the spin of this moment (kept for the
    /// next step's first half).
    fn second_half_kick(&mut self) {
        let dt = self.step_plan.dt;
        let Some(sph) = &mut self.sph else {
            return;
        };
        sph.second_half(&mut self.particles, dt);
        if let Some(dem) = self.dem.as_mut().filter(|d| d.stokes.is_none()) {
            dem.spin_at_evaluation = dem
                .solids
                .iter()
                .map(|&i| self.particles.angular_velocity[i])
                .collect();
            kick_solids(dem, sph, &mut self.particles, 0.5 * dt, &dem.spin_at_evaluation);
        }
        self.wall_impulse += sph.wall_force() * (-0.5 * dt);
        self.exchange_with_liquid();
    }

    /// Impulse that the walls have given fluid and solids since the start (SPH wall forces
    /// and solid–wall contacts, as the integrator applied them), N·s. With no body force,
    /// the momentum of fluid + solids changes by exactly this (verification case 10).
    pub fn wall_impulse(&self) -> DVec3 {
        self.wall_impulse
    }

    /// Stops on NaN or a primary outside the channel, naming the first particle (by index)
    /// that fails.
    fn guard(&self) -> Result<(), StepError> {
        use rayon::prelude::*;
        let n = self.particles.len();
        if self.all_pass_guards() {
            return Ok(());
        }
        if n >= floc_neighbour::PARALLEL_MIN {
            match (0..n)
                .into_par_iter()
                .find_first(|&i| self.guard_particle(i).is_err())
            {
                Some(i) => self.guard_particle(i),
                None => Ok(()),
            }
        } else {
            (0..n).try_for_each(|i| self.guard_particle(i))
        }
    }

    /// Whether every particle passes the guards of [`guard_particle`](Self::guard_particle):
    /// the same conditions, tested without branching out at the first failure, so that the
    /// scan runs in vector lanes.
    /// Only when some particle fails does `guard` look for the first one.
    fn all_pass_guards(&self) -> bool {
        use rayon::prelude::*;
        let n = self.particles.len();
        if n >= floc_neighbour::PARALLEL_MIN {
            // Pieces of 8 192 on the pool: every piece is scanned, in any order.
            let pieces = n.div_ceil(8192);
            (0..pieces)
                .into_par_iter()
                .all(|c| self.pass_guards(c * 8192..((c + 1) * 8192).min(n)))
        } else {
            self.pass_guards(0..n)
        }
    }

    /// [`all_pass_guards`](Self::all_pass_guards) for the particles `range`.
    fn pass_guards(&self, range: std::ops::Range<usize>) -> bool {
        let p = &self.particles;
        let walls = self.scene.walls.is_some();
        let channel = self.scene.domain.size[1];
        let b = &self.derived.sim_box;
        let (kind, x) = (&p.kind[range.clone()], &p.position[range.clone()]);
        let finite = |v: &[DVec3]| v.iter().fold(true, |ok, x| ok & x.is_finite());
        let mut ok =
            finite(x) & finite(&p.velocity[range.clone()]) & finite(&p.angular_velocity[range.clone()]);
        if let Some(sph) = &self.sph {
            let rho0 = sph.params.rest_density;
            let (lo, hi) = (0.5 * rho0, 2.0 * rho0);
            ok &= p.density[range]
                .iter()
                .fold(true, |ok, &rho| ok & (rho >= lo) & (rho <= hi));
            if walls {
                ok &= (kind.iter().zip(x)).fold(true, |ok, (&k, x)| {
                    ok & (k != ParticleKind::Fluid || ((x.y >= b.lo.y) & (x.y <= b.hi.y)))
                });
            }
        }
        if walls {
            ok &= (kind.iter().zip(x)).fold(true, |ok, (&k, x)| {
                ok & (k != ParticleKind::Solid || ((x.y >= 0.0) & (x.y <= channel)))
            });
        }
        ok
    }

    /// The guards of particle `i`.
    fn guard_particle(&self, i: usize) -> Result<(), StepError> {
        let p = &self.particles;
        let step = self.step;
        let walls = self.scene.walls.is_some();
        let h = self.scene.domain.size[1];
        for (quantity, v) in [
            ("position", p.position[i]),
            ("velocity", p.velocity[i]),
            ("angular velocity", p.angular_velocity[i]),
        ] {
            if !v.is_finite() {
                return Err(StepError::NonFinite {
                    step,
                    id: p.id[i],
                    kind: p.kind[i],
                    quantity,
                    value: format!("{v:?}"),
                });
            }
        }
        if let Some(sph) = &self.sph {
            let rho0 = sph.params.rest_density;
            let (lo, hi) = (0.5 * rho0, 2.0 * rho0);
            let rho = p.density[i];
            if !(lo..=hi).contains(&rho) {
                return Err(StepError::Density {
                    step,
                    id: p.id[i],
                    kind: p.kind[i],
                    density: rho,
                    lo,
                    hi,
                });
            }
            let y = p.position[i].y;
            let b = &self.derived.sim_box;
            if p.kind[i] == ParticleKind::Fluid && walls && (y < b.lo.y || y > b.hi.y) {
                return Err(StepError::LeftBox { step, id: p.id[i], y });
            }
        }
        if walls && p.kind[i] == ParticleKind::Solid {
            let y = p.position[i].y;
            if y < 0.0 || y > h {
                let wall = if y < 0.0 { "bottom" } else { "top" };
                return Err(StepError::LeftChannel {
                    step,
                    id: p.id[i],
                    wall,
                    y,
                    h,
                });
            }
        }
        Ok(())
    }

    /// Measures of the world now.
    pub fn sample(&self) -> Sample {
        let p = &self.particles;
        Sample {
            time: self.time,
            step: self.step,
            dem: self.dem.as_ref().map(|d| d.sample(&self.derived.sim_box, p)),
            fluid: self.sph.as_ref().map(|s| {
                let fluid = p.indices_of(ParticleKind::Fluid);
                let count = fluid.len().max(1) as f64;
                let mean = fluid.iter().map(|&i| p.velocity[i].x).sum::<f64>() / count;
                let rho0 = s.params.rest_density;
                let rho = fluid.iter().map(|&i| p.density[i]).sum::<f64>() / count;
                let max_dev = fluid
                    .iter()
                    .map(|&i| (p.density[i] / rho0 - 1.0).abs())
                    .fold(0.0, f64::max);
                FluidSample {
                    kinetic_energy: s.kinetic_energy(p),
                    max_mach: s.max_mach(p),
                    mean_velocity_x: mean,
                    mean_density_deviation: rho / rho0 - 1.0,
                    max_density_deviation: max_dev,
                }
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each guard, broken in one particle of the reference cell, stops the run naming that
    /// particle and quantity, through the scan of every particle and the search for the
    /// first failing one.
    #[test]
    fn each_guard_names_the_particle_that_breaks_it() {
        let w = World::new(&Scene::embedded_default()).unwrap();
        assert!(w.all_pass_guards() && w.guard().is_ok());
        let kind_of = |k| w.particles.kind.iter().position(|&x| x == k).unwrap();
        let (fluid, solid) = (kind_of(ParticleKind::Fluid), kind_of(ParticleKind::Solid));
        let wall = kind_of(ParticleKind::Wall);
        let h = w.scene.domain.size[1];
        type Spoil = Box<dyn Fn(&mut ParticleStore, usize)>;
        let cases: Vec<(usize, Spoil, &str)> = vec![
            (
                fluid,
                Box::new(|p, i| p.position[i].z = f64::NAN),
                "non-finite position",
            ),
            (
                wall,
                Box::new(|p, i| p.velocity[i].x = f64::INFINITY),
                "non-finite velocity",
            ),
            (
                solid,
                Box::new(|p, i| p.angular_velocity[i].y = f64::NAN),
                "non-finite angular velocity",
            ),
            (fluid, Box::new(|p, i| p.density[i] = 2.5e3), "has density"),
            (solid, Box::new(|p, i| p.density[i] = 400.0), "has density"),
            (fluid, Box::new(|p, i| p.density[i] = f64::NAN), "has density"),
            (fluid, Box::new(|p, i| p.position[i].y = -1.0), "left the box"),
            (
                solid,
                Box::new(move |p, i| p.position[i].y = h * 1.01),
                "left the channel through the top",
            ),
            (
                solid,
                Box::new(|p, i| p.position[i].y = -1e-9),
                "left the channel through the bottom",
            ),
        ];
        for (i, spoil, says) in cases {
            let mut bad = w.clone();
            spoil(&mut bad.particles, i);
            assert!(!bad.all_pass_guards(), "{says}: the scan passed");
            let e = bad.guard().unwrap_err().to_string();
            let id = bad.particles.id[i];
            assert!(
                e.contains(says) && e.contains(&format!("particle {id} ")),
                "{says}: {e}"
            );
        }
        // A cell large enough for the scan in pieces on the pool: a bad particle in the first,
        // at either side of a piece boundary and in the last.
        let scene = Scene::embedded_default()
            .with_override("domain.size=(3.0e-4, 2.0e-4, 3.0e-4)")
            .unwrap();
        let big = World::new(&scene).unwrap();
        let n = big.particles.len();
        assert!(n > 2 * 8192 && big.all_pass_guards(), "{n} particles");
        for i in [0, 8191, 8192, n - 1] {
            let mut bad = big.clone();
            bad.particles.density[i] = f64::NAN;
            assert!(!bad.all_pass_guards(), "particle {i}: the scan passed");
            let e = bad.guard().unwrap_err().to_string();
            assert!(e.contains(&format!("particle {} ", bad.particles.id[i])), "{e}");
        }
    }

    #[test]
    fn a_neighbour_error_is_told_once() {
        // The message holds the cause, so the error has no `source`: a report of the chain
        // (`{:#}` of anyhow, as `floc` prints errors) would print it a second time.
        let cause = NeighbourError::BadCutoff {
            cutoff: -1.0,
            skin: 0.0,
        };
        let set_up = WorldError::from(cause.clone());
        let stepped = StepError::Neighbour {
            step: 7,
            cause: cause.clone(),
        };
        for e in [&set_up as &dyn std::error::Error, &stepped] {
            assert!(e.source().is_none(), "{e}");
            assert_eq!(e.to_string().matches(&cause.to_string()).count(), 1, "{e}");
        }
    }
}
