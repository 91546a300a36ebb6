//! The no-slip of a rotating solid s of radius R_s in a fluid–solid pair (f, s): the viscous
//! term sees the solid's rigid-body velocity at the fluid particle, and the pair force acts on
//! the solid's surface,
//!
//! ```text
//! v_s(x_f) = v_s + ω_s × (x_f − x_s)                     m/s
//! T_s      = R_s r̂_fs × (−F_fs)                          N·m
//! K_s      = (2/3) |c| R_s r    (isotropic part of −∂T_s/∂ω_s = |c| R r (1 − r̂r̂))   N·m·s
//! ```
//!
//! with c the pair's Morris coefficient (see [`super::morris_viscosity`]). The fluid relaxes
//! a micron solid's spin in I/K, far below the step, so the integrator takes K implicitly.

use crate::lanes::{cross, Lane};

/// ω × d (m/s): what the surface velocity of a solid spinning at `omega` adds at the
/// separation `d` from its centre.
#[inline(always)]
pub(crate) fn surface_velocity<L: Lane>(omega: &[L; 3], d: &[L; 3]) -> [L; 3] {
    cross(omega, d)
}

/// (d R/r) × `f` (N·m): the torque about the solid's centre of `f` acting on its surface in the
/// direction `d` (|d| = `r`) from it.
#[inline(always)]
pub(crate) fn torque<L: Lane>(d: &[L; 3], r: L, radius: L, f: &[L; 3]) -> [L; 3] {
    let ratio = radius / r;
    cross(&[d[0] * ratio, d[1] * ratio, d[2] * ratio], f)
}

/// K = (2/3) |c| R r (N·m·s) of a pair with Morris coefficient `c` at distance `r`.
#[inline(always)]
pub(crate) fn stiffness<L: Lane>(c: L, radius: L, r: L) -> L {
    c.abs() * radius * r * L::splat(2.0 / 3.0)
}
