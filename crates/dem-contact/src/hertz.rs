//! Hertz elastic normal contact (model §4).
//!
//! ```text
//! F = (4/3) E R^½ δ^{3/2}        a = √(R δ)
//! ```
//!
//! E the effective modulus (Pa), R the effective radius (m), δ the overlap (m), F the normal
//! force (N, repulsion positive), a the contact radius (m). Zero for δ ≤ 0.

/// Hertz force (N) at overlap `delta` (m).
#[inline]
pub fn hertz_force(e_eff: f64, r_eff: f64, delta: f64) -> f64 {
    if delta <= 0.0 {
        0.0
    } else {
        4.0 / 3.0 * e_eff * (r_eff * delta).sqrt() * delta
    }
}

/// Hertz contact radius √(R δ) (m), 0 for δ ≤ 0.
#[inline]
pub fn hertz_contact_radius(r_eff: f64, delta: f64) -> f64 {
    (r_eff * delta.max(0.0)).sqrt()
}

/// Hertz impact duration t_c = 2.868 (m²/(R E² v))^{1/5} (s) of a pair of effective mass `m`
/// (kg) meeting at speed `v` (m/s), without damping or adhesion.
pub fn hertz_contact_time(m_eff: f64, r_eff: f64, e_eff: f64, v: f64) -> f64 {
    2.868 * (m_eff * m_eff / (r_eff * e_eff * e_eff * v)).powf(0.2)
}

/// Largest overlap δ_max (m) of a head-on Hertz impact at speed `v` (m/s) of a pair of
/// effective mass `m` (kg), radius `r` (m) and modulus `e` (Pa): the work
/// ∫₀^δ (4/3) E √R x^{3/2} dx = (8/15) E √R δ^{5/2} takes the whole kinetic energy ½ m v², so
///
/// ```text
/// δ_max = (15 m v² / (16 E √R))^{2/5}
/// ```
///
/// (a sphere against a wall: m and R of the sphere, E of the sphere–wall pair).
pub fn hertz_impact_overlap(m_eff: f64, r_eff: f64, e_eff: f64, v: f64) -> f64 {
    (15.0 * m_eff * v * v / (16.0 * e_eff * r_eff.sqrt())).powf(0.4)
}
