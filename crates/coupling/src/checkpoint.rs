//! Checkpoints: every state that the next step reads, so that a resumed run equals an
//! unbroken one bit for bit (positions, velocities, densities, angular velocities, forces and
//! density rates of the last evaluation, the SPH velocity estimate and viscous moment, contact
//! histories, and the positions at which each pair list was last built, so that the resumed
//! run rebuilds the very same lists and sums in the same order).

use floc_core::{DVec3, ParticleStore, Scene};
use floc_dem_contact::{ContactHistory, ContactState, PairKey};
use floc_sph::LinearFit;
use serde::{Deserialize, Serialize};

use crate::dem::ContactCounts;
use crate::world::{World, WorldError};

/// Format tag of a checkpoint.
pub const CHECKPOINT_FORMAT: &str = "floc-checkpoint";
/// Version of the checkpoint layout.
pub const CHECKPOINT_VERSION: u32 = 1;

/// DEM state beyond the particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemState {
    /// Contact force on each primary, N.
    pub force: Vec<DVec3>,
    /// Contact torque on each primary, N·m.
    pub torque: Vec<DVec3>,
    /// Solid–wall contact force of the last evaluation, N.
    pub wall_force: DVec3,
    /// Spin of each primary at the last fluid-torque evaluation, rad/s.
    pub spin_at_evaluation: Vec<DVec3>,
    /// Contact histories in key order.
    pub history: Vec<(PairKey, ContactState)>,
    /// Primary positions at the last pair-list build.
    pub pair_reference: Vec<DVec3>,
    /// Time since that build, s (the list's flow-aware rebuild test reads it). Checkpoints
    /// written before it was kept have none: the resumed run then uses the half-skin test
    /// until its next build.
    #[serde(default)]
    pub pair_age: Option<f64>,
    /// Primary-steps coasted and outer steps taken so far (see `DemModule::coasted`); 0 in
    /// checkpoints written before they were kept.
    #[serde(default)]
    pub coasted: u64,
    /// See `coasted`.
    #[serde(default)]
    pub outer_steps: u64,
    /// What the contact loop did so far (see `DemModule::counts`); zero in checkpoints
    /// written before they were kept, and then counted from the resumption.
    #[serde(default)]
    pub counts: ContactCounts,
    /// The Stokes coupling's state (`coupling.hydrodynamics: Stokes`): none otherwise.
    #[serde(default)]
    pub stokes: Option<StokesState>,
}

/// The Stokes coupling's state beyond the particles: the liquid each primary sees during the
/// next step (velocity and gradient, 12 numbers each: u0 then ∇u column by column), and the
/// disturbance of the reactions still in each fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StokesState {
    /// The liquid at each primary.
    pub liquid: Vec<[f64; 12]>,
    /// The disturbance of the reactions in each fit.
    pub disturbance: Vec<[f64; 12]>,
}

/// SPH state beyond the particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SphState {
    /// SPH force on every particle, N.
    pub force: Vec<DVec3>,
    /// Density rate of every particle.
    pub density_rate: Vec<f64>,
    /// The density rate of the evaluation before (the density predictor reads it).
    /// Checkpoints written before it was kept have none: the resumed run's first step then
    /// predicts with Euler's rule, as a run's first step does.
    #[serde(default)]
    pub previous_density_rate: Option<Vec<f64>>,
    /// Velocity estimate of the fluid.
    pub v_est: Vec<DVec3>,
    /// Viscous moment of the last evaluation.
    pub moment: Vec<f64>,
    /// Fluid torque on the solids of the last evaluation.
    pub torque: Vec<DVec3>,
    /// Its spin stiffness.
    pub spin_stiffness: Vec<f64>,
    /// Positions at the last pair-list build.
    pub pair_reference: Vec<DVec3>,
    /// Time since that build, s (the list's shear-aware rebuild test reads it). Checkpoints
    /// written before it was kept have none: the resumed run then uses the plain half-skin
    /// test until its next build.
    #[serde(default)]
    pub pair_age: Option<f64>,
}

/// A whole world, serialisable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldState {
    /// Always [`CHECKPOINT_FORMAT`].
    pub format: String,
    /// Always [`CHECKPOINT_VERSION`].
    pub version: u32,
    /// The scene.
    pub scene: Scene,
    /// Outer steps taken.
    pub step: u64,
    /// Wall impulse so far, N·s.
    pub wall_impulse: DVec3,
    /// Particles.
    pub particles: ParticleStore,
    /// DEM state.
    pub dem: Option<DemState>,
    /// SPH state.
    pub sph: Option<SphState>,
}

impl WorldState {
    /// The first NaN or infinite number among the particles' and modules' arrays, named with
    /// its index (`particles.velocity[12]`): such a state cannot be resumed, and JSON would
    /// store the number as `null`.
    pub fn first_non_finite(&self) -> Option<String> {
        fn vecs(name: &str, v: &[DVec3]) -> Option<String> {
            let i = v.iter().position(|x| !x.is_finite())?;
            Some(format!("{name}[{i}] = {}", v[i]))
        }
        fn nums(name: &str, v: &[f64]) -> Option<String> {
            let i = v.iter().position(|x| !x.is_finite())?;
            Some(format!("{name}[{i}] = {}", v[i]))
        }
        let p = &self.particles;
        vecs("particles.position", &p.position)
            .or_else(|| vecs("particles.velocity", &p.velocity))
            .or_else(|| vecs("particles.angular_velocity", &p.angular_velocity))
            .or_else(|| nums("particles.mass", &p.mass))
            .or_else(|| nums("particles.radius", &p.radius))
            .or_else(|| nums("particles.density", &p.density))
            .or_else(|| nums("particles.density_rate", &p.density_rate))
            .or_else(|| vecs("wall_impulse", &[self.wall_impulse]))
            .or_else(|| {
                let d = self.dem.as_ref()?;
                vecs("dem.force", &d.force)
                    .or_else(|| vecs("dem.torque", &d.torque))
                    .or_else(|| vecs("dem.wall_force", &[d.wall_force]))
                    .or_else(|| vecs("dem.spin_at_evaluation", &d.spin_at_evaluation))
                    .or_else(|| vecs("dem.pair_reference", &d.pair_reference))
            })
            .or_else(|| {
                let s = self.sph.as_ref()?;
                vecs("sph.force", &s.force)
                    .or_else(|| nums("sph.density_rate", &s.density_rate))
                    .or_else(|| vecs("sph.v_est", &s.v_est))
                    .or_else(|| nums("sph.moment", &s.moment))
                    .or_else(|| vecs("sph.torque", &s.torque))
                    .or_else(|| nums("sph.spin_stiffness", &s.spin_stiffness))
                    .or_else(|| vecs("sph.pair_reference", &s.pair_reference))
            })
    }
}

impl World {
    /// The state a checkpoint stores.
    pub fn state(&self) -> WorldState {
        WorldState {
            format: CHECKPOINT_FORMAT.into(),
            version: CHECKPOINT_VERSION,
            scene: self.scene.clone(),
            step: self.step_count(),
            wall_impulse: self.wall_impulse(),
            particles: self.particles.clone(),
            dem: self.dem.as_ref().map(|d| DemState {
                force: d.force.clone(),
                torque: d.torque.clone(),
                wall_force: d.wall_force,
                spin_at_evaluation: d.spin_at_evaluation.clone(),
                history: d.history.sorted(),
                pair_reference: d.pairs.reference_positions().to_vec(),
                pair_age: Some(d.pair_age),
                coasted: d.coasted,
                outer_steps: d.outer_steps,
                counts: d.counts,
                stokes: d.stokes.as_ref().map(|st| StokesState {
                    liquid: st.liquid.iter().map(|f| f.to_array()).collect(),
                    disturbance: st.disturbance.iter().map(|f| f.to_array()).collect(),
                }),
            }),
            sph: self.sph.as_ref().map(|s| SphState {
                force: s.force.clone(),
                density_rate: s.density_rate.clone(),
                previous_density_rate: Some(s.previous_density_rate.clone()),
                v_est: s.v_est.clone(),
                moment: s.moment.clone(),
                torque: s.torque().to_vec(),
                spin_stiffness: s.spin_stiffness().to_vec(),
                pair_reference: s.pairs.reference_positions().to_vec(),
                pair_age: Some(s.pair_age),
            }),
        }
    }

    /// A world from a checkpoint's state. Refuses a foreign or inconsistent state with an
    /// error that says what does not fit.
    pub fn from_state(state: WorldState) -> Result<World, WorldError> {
        let bad = |m: String| WorldError::Checkpoint(m);
        if state.format != CHECKPOINT_FORMAT {
            return Err(bad(format!("not a floc checkpoint (format `{}`)", state.format)));
        }
        if state.version != CHECKPOINT_VERSION {
            return Err(bad(format!(
                "checkpoint version {} (this floc reads {CHECKPOINT_VERSION})",
                state.version
            )));
        }
        if let Some(bad_value) = state.first_non_finite() {
            return Err(bad(format!(
                "non-finite {bad_value}: the saved state had already blown up"
            )));
        }
        let mut world = World::new(&state.scene)?;
        let n = world.particles.len();
        if state.particles.len() != n
            || !state.particles.is_consistent()
            || state.particles.kind != world.particles.kind
        {
            return Err(bad(format!(
                "the checkpoint holds {} particles that do not match its scene ({n})",
                state.particles.len()
            )));
        }
        world.particles = state.particles;
        let b = world.derived.sim_box;
        match (&mut world.dem, state.dem) {
            (Some(dem), Some(s)) => {
                let ns = dem.solids.len();
                if [
                    s.force.len(),
                    s.torque.len(),
                    s.pair_reference.len(),
                    s.spin_at_evaluation.len(),
                ]
                .iter()
                .any(|&l| l != ns)
                {
                    return Err(bad("DEM arrays do not match the primaries".into()));
                }
                dem.pair_age = checked_age("DEM", s.pair_age)?;
                dem.force = s.force;
                dem.torque = s.torque;
                dem.wall_force = s.wall_force;
                dem.spin_at_evaluation = s.spin_at_evaluation;
                dem.history = ContactHistory::from_sorted(&s.history);
                dem.coasted = s.coasted;
                dem.outer_steps = s.outer_steps;
                dem.counts = s.counts;
                match (&mut dem.stokes, s.stokes) {
                    (Some(st), Some(saved))
                        if [saved.liquid.len(), saved.disturbance.len()]
                            .iter()
                            .all(|&l| l == ns) =>
                    {
                        st.liquid = saved.liquid.iter().map(LinearFit::from_array).collect();
                        st.disturbance = saved.disturbance.iter().map(LinearFit::from_array).collect();
                    }
                    (None, None) => {}
                    _ => return Err(bad("the Stokes coupling's state does not match the scene".into())),
                }
                let cutoff = dem.cutoff;
                dem.pairs.build(&b, &s.pair_reference, cutoff, |_, _| cutoff)?;
            }
            (None, None) => {}
            _ => return Err(bad("DEM state does not match the scene".into())),
        }
        match (&mut world.sph, state.sph) {
            (Some(sph), Some(s)) => {
                // The moment is empty until the first normalised evaluation; the torque and its
                // stiffness are written by every evaluation.
                if [
                    s.force.len(),
                    s.density_rate.len(),
                    s.v_est.len(),
                    s.pair_reference.len(),
                    s.torque.len(),
                    s.spin_stiffness.len(),
                ]
                .iter()
                .any(|&l| l != n)
                    || !(s.moment.is_empty() || s.moment.len() == n)
                    || s.previous_density_rate.as_ref().is_some_and(|r| r.len() != n)
                {
                    return Err(bad("SPH arrays do not match the particles".into()));
                }
                sph.pair_age = checked_age("SPH", s.pair_age)?;
                sph.force = s.force;
                sph.previous_density_rate = s.previous_density_rate.unwrap_or_else(|| s.density_rate.clone());
                sph.density_rate = s.density_rate;
                sph.v_est = s.v_est;
                sph.moment = s.moment;
                sph.set_torque(s.torque, s.spin_stiffness);
                sph.rebuild_pairs_at(&b, &s.pair_reference)?;
            }
            (None, None) => {}
            _ => return Err(bad("SPH state does not match the scene".into())),
        }
        world.set_step(state.step);
        world.set_wall_impulse(state.wall_impulse);
        Ok(world)
    }
}

/// A checkpoint's time since the `module`'s pair-list build: refused unless finite and ≥ 0;
/// none (an older checkpoint) reads as infinitely old, which leaves only the half-skin test.
fn checked_age(module: &str, age: Option<f64>) -> Result<f64, WorldError> {
    match age {
        Some(a) if !(a.is_finite() && a >= 0.0) => Err(WorldError::Checkpoint(format!(
            "{module} pair_age {a} s is not a time since a build (finite, ≥ 0)"
        ))),
        Some(a) => Ok(a),
        None => Ok(f64::INFINITY),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_holding_nan_or_infinity_is_refused_naming_the_value() {
        let scene = Scene::from_ron(include_str!("../../../scenes/dem-pair-jkr.ron")).unwrap();
        let world = World::new(&scene).unwrap();
        assert_eq!(world.state().first_non_finite(), None);
        let mut state = world.state();
        state.particles.velocity[1].y = f64::NAN;
        let Err(e) = World::from_state(state) else {
            panic!("a NaN velocity was resumed")
        };
        let e = e.to_string();
        assert!(
            e.contains("non-finite particles.velocity[1]") && e.contains("NaN"),
            "{e}"
        );
        let mut state = world.state();
        state.dem.as_mut().unwrap().force[0].x = f64::INFINITY;
        assert!(state.first_non_finite().unwrap().starts_with("dem.force[0]"));
    }
}
