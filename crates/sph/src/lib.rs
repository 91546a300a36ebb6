//! # floc-sph
//!
//! Weakly compressible SPH for the liquid (model §3), usable on its own:
//! - [`kernel`]: the [`Kernel`] trait with [`Lucy`] (the reference) and [`WendlandC2`];
//! - [`eos`]: the Tait equation of state;
//! - [`lattice`]: the density offset of a fluid lattice whose layers shear has slid;
//! - [`pairs`]: the SPH pairs of a neighbour list, split by kind once per build;
//! - [`params`]: what every sum reads, the fluid's parameters ([`SphParams`]) and the
//!   particle data ([`SphInput`]);
//! - [`terms`]: each term of the SPH equations in a file of its own with its equation
//!   (continuity, δ-SPH density diffusion, pressure, Monaghan artificial viscosity, Morris
//!   viscosity with its correction, the no-slip of rotating solids, fluid–solid repulsion),
//!   written once over a lane type: plain `f64`, or four (AVX2) or
//!   eight (AVX-512) doubles;
//! - [`forces`]: the sums of those terms over the pairs — the continuity density rate and the
//!   forces ([`compute_rates`]), summation density and Shepard boundary density — each kind of
//!   pair interaction assembled once and its rows written once over the lanes; on CPUs with
//!   AVX-512F (found at run time) the rows run eight neighbours at a time, with AVX2 four,
//!   the scalar loop one, agreeing with each other to round-off; in a vector unit the rates
//!   take two passes, the fluid rows ([`rates_fluid_pass`], which reads nothing of the
//!   solids) and then the solid rows ([`rates_solid_pass`]), so that a caller can move the
//!   solids in between (`forces/schedule.rs` states how the rows run);
//! - [`step_bounds`]: the acoustic, viscous and body-force bounds of the time step, and the
//!   fluid–solid repulsion's stiffness and ω Δt;
//! - [`with_pool_awake`] (re-exported from `floc-neighbour`): a worker of the rayon pool kept
//!   awake through a run, which lets a small cell's pair sums run in two halves at the same
//!   time.
//!
//! Walls and solids enter the sums as boundary particles: rigid (walls: no force moves them;
//! the caller may translate a moving wall's particles with it) or moving with their DEM
//! velocity (solids), carrying a density and a Tait pressure.
//!
//! It owns SPH pair physics only. It must not integrate in time, own particle storage, build
//! neighbour lists or know about DEM contacts: it reads `floc-core` particle data and a
//! `floc-neighbour` pair list (which it only sorts by kind, [`SphPairs`]) and writes forces
//! and density rates.
//!
//! ```
//! use floc_sph::{Kernel, Lucy};
//! let w = Lucy::new(2.6e-5);
//! assert_eq!(w.value(2.6e-5), 0.0);
//! assert!(w.derivative(1.0e-5) < 0.0);
//! ```

pub mod eos;
pub mod forces;
pub mod interpolate;
pub mod kernel;
mod lanes;
pub mod lattice;
pub mod pairs;
pub mod params;
pub mod step_bounds;
pub mod terms;

pub use eos::{tait_pressure, tait_sound_speed};
pub use floc_neighbour::{join_if_awake, pool_awake, with_pool_awake};
pub use forces::{
    compute_rates, extrapolate_boundary, extrapolate_boundary_density, extrapolate_boundary_of,
    extrapolate_wall_velocity, rates_fluid_pass, rates_in_two_passes, rates_solid_pass, summation_density,
    viscous_moment, Boundary, SphScratch,
};
pub use interpolate::{linear_fits, linear_velocity_fit, LinearFit};
pub use kernel::{Kernel, Lucy, WendlandC2};
pub use pairs::SphPairs;
pub use params::{SphInput, SphParams};
pub use step_bounds::{
    acoustic_step_bound, body_force_step_bound, viscous_step_bound, REPULSION_OMEGA_DT_MAX,
};
pub use terms::repulsion::SolidRepulsion;
