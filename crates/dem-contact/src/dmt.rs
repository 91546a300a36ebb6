//! Derjaguin–Muller–Toporov adhesive normal contact (model §4).
//!
//! ```text
//! F = (4/3) E R^½ δ^{3/2} − 4πγR        a = √(R δ)
//! ```
//!
//! γ the surface energy (J/m²). The contact exists for δ ≥ 0 (no hysteresis); at δ = 0 the
//! force is the pull-off force −4πγR and beyond it (δ < 0) the contact is broken.

use std::f64::consts::PI;

use crate::hertz::hertz_force;

/// DMT pull-off force 4πγR (N, magnitude).
#[inline]
pub fn dmt_pull_off_force(gamma: f64, r_eff: f64) -> f64 {
    4.0 * PI * gamma * r_eff
}

/// Overlap at which the DMT force vanishes, δ0 = (3πγ√R/E)^{2/3} (m): the Hertz
/// repulsion (4/3) E √R δ^{3/2} then equals the pull-off force 4πγR.
#[inline]
pub fn dmt_zero_force_overlap(e_eff: f64, r_eff: f64, gamma: f64) -> f64 {
    (3.0 * PI * gamma * r_eff.sqrt() / e_eff).powf(2.0 / 3.0)
}

/// DMT force (N, repulsion positive) at overlap `delta` ≥ 0.
#[inline]
pub fn dmt_force(e_eff: f64, r_eff: f64, gamma: f64, delta: f64) -> f64 {
    hertz_force(e_eff, r_eff, delta) - dmt_pull_off_force(gamma, r_eff)
}
