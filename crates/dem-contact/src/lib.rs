//! # floc-dem-contact
//!
//! DEM contact mechanics between solid spheres (model §4), usable on its own:
//! - normal laws, one file each: [`hertz`], [`dmt`], [`jkr`] (closed-form contact radius,
//!   hysteresis, pull-off);
//! - [`ContactLaw`]: the normal law with viscoelastic damping, Mindlin tangential friction with
//!   history, optional rolling resistance, torques to the contact plane;
//! - [`ContactHistory`]: the per-pair state (touch flag, tangential displacement) keyed by
//!   stable particle ids, so it survives neighbour-list rebuilds, wraps and reordering;
//! - [`WallPlane`]: solid–wall contact against wall planes given as parry3d-f64 shapes;
//! - [`ContactLaws`]: the laws of a scene's primaries (between them, and against the walls),
//!   the one builder of a [`ContactLaw`] from a scene; [`ContactLaw::contact_time`] is the
//!   duration the DEM step must resolve.
//!
//! It owns contact laws and contact history. It must not integrate in time, own particle
//! storage, search neighbours or know about SPH.
//!
//! ```
//! use floc_dem_contact::{Body, ContactLaw, ContactState, NormalModel};
//! use glam::DVec3;
//! let law = ContactLaw { model: NormalModel::Jkr, e_eff: 5.6e4, gamma: 1e-7, damping: 0.0,
//!     friction: 0.5, tangential_stiffness: 8.0 * 2.1e4, rolling_friction: 0.0, jkr_reference: None };
//! let body = Body { velocity: DVec3::ZERO, angular_velocity: DVec3::ZERO, radius: 3e-6, mass: 1.13e-13 };
//! let mut state = ContactState::default();
//! // Touching (δ = 0): JKR pulls the spheres together with (8/3)πγR, R = 1.5 µm.
//! let f = law.pair_forces(&mut state, DVec3::new(6e-6, 0.0, 0.0), &body, &body, 1e-8);
//! let want = 8.0 / 3.0 * std::f64::consts::PI * 1e-7 * 1.5e-6;
//! assert!((f.force.x - want).abs() < 1e-9 * want); // on i, toward j (+x)
//! assert!(state.touching);
//! ```

pub mod dmt;
pub mod hertz;
pub mod history;
pub mod jkr;
pub mod jkr_table;
pub mod law;
pub mod scene;
pub mod wall;

pub use history::{ContactHistory, ContactState, PairKey, WALL_BASE};
pub use law::{
    effective_modulus, effective_shear_modulus, harmonic, Body, ContactLaw, JkrScale, NormalModel,
    PairConstants, PairForces,
};
pub use scene::ContactLaws;
pub use wall::WallPlane;
