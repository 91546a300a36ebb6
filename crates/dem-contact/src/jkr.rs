//! Johnson–Kendall–Roberts adhesive normal contact (model §4).
//!
//! ```text
//! δ = a²/R − 2 √(π γ a / E)
//! F = 4 E a³ / (3R) − 2π a² √(4 γ E / (π a))   (= 4Ea³/(3R) − √(16πγE a³))
//! ```
//!
//! with E the effective modulus (Pa), R the effective radius (m), γ the surface energy (J/m²),
//! a the contact radius (m), δ the overlap (m), F repulsion positive (N).
//!
//! **Scaled form.** With the length ℓ = (πγR²/E)^{1/3}, A = a/ℓ and Δ = δR/ℓ², the relation is
//! universal, Δ = A² − 2√A, and F = πγR (4A³/3 − 4A^{3/2}). Squaring (A² − Δ)² = 4A gives the
//! quartic A⁴ − 2ΔA² − 4A + Δ² = 0 (the spec's a⁴ − 2Rδa² − 4πγR²a/E + R²δ² = 0). Ferrari's
//! method: its resolvent cubic is m³ − 2Δm² − 2 = 0, whose one positive root m gives
//!
//! ```text
//! A = ½ [ √(2m) + √(4Δ − 2m + 8/√(2m)) ],
//! ```
//!
//! the physical (largest) root. The cubic is solved by Cardano or, with three real roots, the
//! trigonometric form. Working in scaled units keeps it accurate from nano- to millimetre
//! spheres and from soft gels to glass.
//!
//! **Hysteresis.** A contact forms at δ ≥ 0 (the force then jumps to −(8/3)πγR, A = 2^{2/3})
//! and holds in tension down to δ_c = −(3π²γ²R/(16E²))^{1/3} (Δ_c = −(3/16)^{1/3},
//! A_c = (3/2)^{2/3}), where the tensile force is the pull-off force 3πγR; beyond δ_c it
//! breaks. This is the force-controlled pull-off point of Johnson (and LAMMPS's `jkr`); under
//! pure displacement control the branch would extend to Δ = −(3/4)·4^{1/3} (A = 4^{−1/3}),
//! which floc does not use (model §4).

use std::f64::consts::PI;

/// Scaling length ℓ = (πγR²/E)^{1/3} (m).
#[inline]
pub fn jkr_length(e_eff: f64, r_eff: f64, gamma: f64) -> f64 {
    (PI * gamma * r_eff * r_eff / e_eff).cbrt()
}

/// Largest real root of m³ − 2Δ m² − 2 = 0 (always positive).
fn resolvent_root(d: f64) -> f64 {
    // Depress with m = t + s, s = 2Δ/3: t³ + p t + q = 0, p = −3s², q = −2s³ − 2.
    let s = 2.0 * d / 3.0;
    let p = -3.0 * s * s;
    let q = -2.0 * s * s * s - 2.0;
    // Cardano's discriminant q²/4 + p³/27 simplifies exactly to 2s³ + 1 = 16Δ³/27 + 1; using
    // the simplified form avoids cancelling two terms of order Δ⁶.
    let disc = 2.0 * s * s * s + 1.0;
    let t = if disc >= 0.0 {
        // q < 0 here, so −q/2 + √disc adds two non-negative terms.
        let u = (-0.5 * q + disc.sqrt()).cbrt();
        u - p / (3.0 * u)
    } else {
        let rho = (-p / 3.0).sqrt();
        let cos_arg = ((-0.5 * q) / (rho * rho * rho)).clamp(-1.0, 1.0);
        2.0 * rho * (cos_arg.acos() / 3.0).cos()
    };
    let mut m = t + s;
    // One Newton step polishes the round-off of the closed form.
    let f = m * m * (m - 2.0 * d) - 2.0;
    let df = m * (3.0 * m - 4.0 * d);
    if df > 0.0 {
        m -= f / df;
    }
    m
}

/// Scaled contact radius A(Δ) on the stable JKR branch (Δ ≥ Δ_c = −(3/16)^{1/3}).
///
/// Uses m − 2Δ = 2/m² (the resolvent itself) so that the second square root,
/// 4Δ − 2m + 8/√(2m) = 8/√(2m) − 4/m², has no cancellation when Δ is large (stiff, weakly
/// adhesive contacts that approach Hertz).
pub fn jkr_scaled_radius(d: f64) -> f64 {
    let m = resolvent_root(d);
    let w = (2.0 * m).sqrt();
    let inner = (8.0 / w - 4.0 / (m * m)).max(0.0);
    0.5 * (w + inner.sqrt())
}

/// JKR contact radius a (m) at overlap `delta` (m) of a pair of effective modulus `e_eff`
/// (Pa), radius `r_eff` (m) and surface energy `gamma` (J/m²): the root on the stable branch
/// of δ = a²/R − 2√(πγa/E), in closed form (ℓ A(Δ) of the module documentation). Valid for
/// δ ≥ δ_c; Hertz's √(R δ) for γ = 0.
///
/// ```
/// use floc_dem_contact::jkr::*;
/// let (e, r, g) = (5.6e4, 1.5e-6, 1e-7);
/// let a = jkr_contact_radius(e, r, g, 1e-8);
/// let delta = a * a / r - 2.0 * (std::f64::consts::PI * g * a / e).sqrt();
/// assert!((delta - 1e-8).abs() < 1e-20);
/// ```
pub fn jkr_contact_radius(e_eff: f64, r_eff: f64, gamma: f64, delta: f64) -> f64 {
    if gamma <= 0.0 {
        return (r_eff * delta.max(0.0)).sqrt();
    }
    let l = jkr_length(e_eff, r_eff, gamma);
    l * jkr_scaled_radius(delta * r_eff / (l * l))
}

/// JKR force (N, repulsion positive) at contact radius `a` (m).
#[inline]
pub fn jkr_force_from_radius(e_eff: f64, r_eff: f64, gamma: f64, a: f64) -> f64 {
    4.0 * e_eff * a * a * a / (3.0 * r_eff) - (16.0 * PI * gamma * e_eff * a * a * a).sqrt()
}

/// JKR force (N, repulsion positive) at the scaled contact radius A = s² (a = ℓ A, see
/// [`jkr_length`]): with ℓ³ = πγR²/E the force 4E a³/(3R) − √(16πγE a³) of
/// [`jkr_force_from_radius`] is πγR ((4/3) s⁶ − 4 s³), which takes no root and no division.
#[inline]
pub fn jkr_force_from_scaled_root(gamma: f64, r_eff: f64, s: f64) -> f64 {
    let s3 = s * s * s;
    PI * gamma * r_eff * (s3 * (4.0 / 3.0 * s3 - 4.0))
}

/// JKR force and contact radius at overlap `delta` on the stable branch.
#[inline]
pub fn jkr_force(e_eff: f64, r_eff: f64, gamma: f64, delta: f64) -> (f64, f64) {
    let a = jkr_contact_radius(e_eff, r_eff, gamma, delta);
    (jkr_force_from_radius(e_eff, r_eff, gamma, a), a)
}

/// Overlap at which a JKR contact breaks, δ_c = −(3π²γ²R/(16E²))^{1/3} (m, ≤ 0).
#[inline]
pub fn jkr_critical_overlap(e_eff: f64, r_eff: f64, gamma: f64) -> f64 {
    -(3.0 * PI * PI * gamma * gamma * r_eff / (16.0 * e_eff * e_eff)).cbrt()
}

/// Surface energy γ (J/m²) at which a JKR contact of effective modulus `e_eff` (Pa) and
/// effective radius `r_eff` (m) holds in tension out to the separation `reach` = |δ_c| (m):
/// [`jkr_critical_overlap`] inverted for γ, γ = √(16 E² |δ_c|³/(3π² R)). |δ_c| grows as
/// γ^{2/3}, so a pair list with `reach` of room past touching fits every γ up to this one.
#[inline]
pub fn jkr_surface_energy_for_reach(e_eff: f64, r_eff: f64, reach: f64) -> f64 {
    (16.0 * e_eff * e_eff * reach.powi(3) / (3.0 * PI * PI * r_eff)).sqrt()
}

/// JKR pull-off force 3πγR (N, magnitude).
#[inline]
pub fn jkr_pull_off_force(gamma: f64, r_eff: f64) -> f64 {
    3.0 * PI * gamma * r_eff
}

/// Zero-force contact radius a0 = (9πγR²/E)^{1/3} (m).
#[inline]
pub fn jkr_zero_force_radius(e_eff: f64, r_eff: f64, gamma: f64) -> f64 {
    (9.0 * PI * gamma * r_eff * r_eff / e_eff).cbrt()
}

/// Scaled JKR contact radius A(Δ) by Newton's method from a nearby radius `a_start` (> 0),
/// iterating on s = √A, for which the relation s⁴ − 2s = Δ needs no square root:
/// s ← s − (s⁴ − 2s − Δ)/(4s³ − 2). On the stable branch (s ≥ (3/2)^{1/3} > 2^{−1/3}) the
/// iteration converges quadratically, with |error after| ≤ C·step², C = 6s²/(4s³ − 2) ≤ 2 on
/// that branch: a step below 1e-8 s leaves an error below round-off, so the iteration stops
/// there. Returns `None` when it has not converged within four steps (the caller then uses the
/// closed form).
#[inline]
pub fn jkr_scaled_radius_from(d: f64, a_start: f64) -> Option<f64> {
    jkr_scaled_root_from(d, a_start).map(|(s, _)| s * s)
}

/// [`jkr_scaled_radius_from`] as s = √A, the variable its iteration solves for (the force
/// in s needs no root, [`jkr_force_from_scaled_root`]), with the Newton steps it took.
#[inline]
pub fn jkr_scaled_root_from(d: f64, a_start: f64) -> Option<(f64, u32)> {
    let mut s = a_start.sqrt();
    for steps in 1..=4 {
        let s3 = s * s * s;
        let g = s3 * s - 2.0 * s - d;
        let dg = 4.0 * s3 - 2.0;
        if dg <= 0.0 {
            return None;
        }
        let step = g / dg;
        s -= step;
        if step.abs() <= 1e-8 * s {
            return Some((s, steps));
        }
    }
    None
}
