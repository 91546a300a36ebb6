//! δ-SPH density diffusion (Molteni & Colagrossi 2009), added to the continuity rate of the
//! fluid–fluid pairs:
//!
//! ```text
//! D_i = δ h_s c0 Σ_fluid j 2 (ρ_j − ρ_i) (−r_ij · ∇_i W_ij)/(r_ij² + ε h²) · m_j/ρ_j    kg/(m³·s)
//! ```
//!
//! with h_s = h/2 (the smoothing length of that paper for the support h of floc's kernels),
//! δ = 0.1 by default. Without it the continuity density of a fluid particle is tied to nothing
//! but its own history, and in the sheared cell with large aggregates single particles near a
//! wall drift to 0.5 ρ0. It conserves mass pair by pair (j's term is the negative of i's,
//! weighted by the other's volume) and vanishes for a uniform density.

use crate::lanes::Lane;

/// 2 δ h_s c0 (m²/s; 0 = off) of the factor `delta` = δ, the sound speed `c0` (m/s) and the
/// support `h` (m), with h_s = h/2.
pub(crate) fn coefficient(delta: f64, c0: f64, h: f64) -> f64 {
    2.0 * delta * 0.5 * h * c0
}

/// ψ_ij = 2 δ h_s c0 (ρ_j − ρ_i) q, kg/(m⁶·s), with `q` = −r dW/dr/(r² + ε h²) (see
/// [`super::Pair::q`]): i's rate gains ψ_ij m_j/ρ_j and j's loses ψ_ij m_i/ρ_i.
#[inline(always)]
pub(crate) fn psi<L: Lane>(coefficient: L, rho_i: L, rho_j: L, q: L) -> L {
    coefficient * (rho_j - rho_i) * q
}
