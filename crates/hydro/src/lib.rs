//! # floc-hydro
//!
//! The liquid's force on a primary much smaller than the fluid's resolution (model §5b), as
//! small stateless functions, one sub-model per file:
//! - [`drag`]: Stokes drag F = 6πμa (u − v) and torque T = 8πμa³ (ω/2 − Ω) of a sphere in a
//!   locally linear flow (particle Reynolds number ≪ 1, so Stokes flow at its scale);
//! - [`relaxation`]: the exact integration of a velocity relaxing towards a target, which the
//!   stepper uses for the drag: a 6 µm primary relaxes in τ = m/(6πμa) ≈ 2 µs, far below the
//!   liquid's step, so an explicit drag would bound the step;
//! - [`lubrication`]: the squeeze-film resistance 6πμR²/h between two primaries, or a primary
//!   and a wall, at surface gap h, regularised at a minimum gap, and its exact integration.
//!
//! It owns these force laws only. It must not interpolate the liquid, search neighbours or
//! integrate a whole system (the coupling does, applying them).
//!
//! ```
//! use floc_hydro::drag::{stokes_drag_coefficient, stokes_relaxation_time};
//! let (mu, a, m) = (1e-3, 3e-6, 1.131e-13);
//! let zeta = stokes_drag_coefficient(mu, a);
//! assert!((zeta - 5.655e-8).abs() < 1e-11);
//! assert!((stokes_relaxation_time(m, mu, a) - 2.0e-6).abs() < 1e-8);
//! ```

pub mod drag;
pub mod lubrication;
pub mod relaxation;

pub use drag::{
    stokes_drag, stokes_drag_coefficient, stokes_relaxation_time, stokes_rotational_coefficient,
    stokes_spin_relaxation_time, stokes_torque,
};
pub use lubrication::{squeeze_film_resistance, Lubrication};
pub use relaxation::Relaxation;
