//! # floc-core
//!
//! What every floc crate shares, and nothing more:
//! - [`ParticleStore`]: all particles as a struct of arrays, with stable ids;
//! - [`SimBox`]: the box, periodic along any subset of axes, with wrap and minimum image;
//! - [`Scene`]: the scene model (serde + RON, unknown keys rejected) with documented defaults;
//! - [`Derived`]: validation and derived quantities (Re, Ad, Mach, lattice, counts; the time
//!   step is `floc-coupling`'s, whose bounds are SPH and contact physics);
//! - [`build_particles`]: the fluid lattice, wall layers and seeded solid placement;
//! - [`SceneError`]: errors that name the key, the value and the bound;
//! - [`sizes`]: the bounds on a scene's particle counts and its primaries' cell grid;
//! - [`fnv1a64`], [`scene_hash`]: the stable hash that names a scene file.
//!
//! It must not know about neighbour search, forces, integration, files or terminals: those
//! belong to the crates above it (`floc-neighbour`, `floc-sph`, `floc-dem-contact`,
//! `floc-coupling`) and to the `floc` application.
//!
//! ```
//! use floc_core::Scene;
//! let scene = Scene::embedded_default();
//! let derived = scene.validate().unwrap();
//! assert!((derived.re.unwrap() - 15.0).abs() < 1e-9);
//! assert_eq!(derived.counts.total, 1333);
//! ```

pub mod builder;
pub mod derived;
pub mod error;
pub mod hash;
pub mod overrides;
pub mod particles;
pub mod rng;
pub mod scene;
pub mod settings;
pub mod sim_box;
pub mod simd;
pub mod sizes;

pub use builder::build_particles;
pub use derived::{Counts, Derived, Lattice};
pub use error::SceneError;
pub use hash::{fnv1a64, scene_hash};
pub use particles::{Particle, ParticleId, ParticleKind, ParticleStore};
pub use rng::PortableRng;
pub use scene::Scene;
pub use settings::Settings;
pub use sim_box::{SimBox, WrappedFold};

/// Re-export of the vector type used at every interface.
pub use glam::DVec3;
