//! # floc-coupling
//!
//! The stepper. A [`World`] holds the state of a run (particles, time, the active modules'
//! state) and composes only the modules its scene needs: a DEM-only scene has no SPH fields,
//! a scene without solids has no contact code on its path. [`World::step`] advances one outer
//! step (DEM sub-cycled inside it, model §6) and guards stability: NaN, a primary
//! leaving the channel, a broken neighbour search each stop the run with a [`StepError`] that
//! names the step, the particle and the quantity. Where the SPH sums take two passes (the
//! vector lanes), the fluid pass runs on one core while the DEM sub-steps run on the other.
//!
//! [`StepPlan`] picks the outer step and the DEM sub-steps of a scene from the bounds the
//! SPH and contact crates give; [`validate`] checks a scene whole (what it says, and the step).
//!
//! It owns the time loop and the composition of modules. It must not implement pair physics
//! (that is `floc-sph` and `floc-dem-contact`), nor write files or talk to a terminal (the
//! `floc` application does, by sampling the world between steps).
//!
//! ```
//! use floc_core::Scene;
//! use floc_coupling::World;
//! let scene = Scene::from_ron(include_str!("../../../scenes/dem-pair-jkr.ron")).unwrap();
//! let mut world = World::new(&scene).unwrap();
//! for _ in 0..10 {
//!     world.step().unwrap();
//! }
//! assert_eq!(world.step_count(), 10);
//! ```

mod checkpoint;
mod dem;
mod pair_reach;
pub mod settings;
mod sph;
mod step_plan;
mod stokes;
mod validation;
mod world;

pub use checkpoint::{DemState, SphState, StokesState, WorldState, CHECKPOINT_FORMAT, CHECKPOINT_VERSION};
pub use dem::{ContactCounts, DemModule, DemSample};
pub use floc_sph::with_pool_awake;
pub use sph::{density_predictor, FluidFirst, SphModule};
pub use step_plan::{Repulsion, StepBounds, StepPlan};
pub use stokes::{
    self_disturbance_radius, LiquidExchange, StokesDrag, SELF_DISTURBANCE_RADIUS_LUCY,
    SELF_DISTURBANCE_RADIUS_WENDLAND, STABLE_FEEDBACK,
};
pub use validation::validate;
pub use world::{FluidSample, Sample, StepError, World, WorldError};
