//! Morris's laminar viscous force (Morris, Fox & Zhu 1997) with its normalisation:
//!
//! ```text
//! F_i = Σ_j s_ij m_i m_j (μ_i + μ_j)/(ρ_i ρ_j) · (r_ij · ∇_i W_ij)/(r_ij² + ε h²) · v_ij    N
//! M_i = −(1/3) Σ_j (m_j/ρ_j) (r_ij · ∇_i W_ij) r_ij²/(r_ij² + ε h²)                        1
//! ```
//!
//! with one viscosity μ, so (μ_i + μ_j)/(ρ_i ρ_j) m_i m_j = 2μ (m_i/ρ_i)(m_j/ρ_j). The
//! correction s_ij = 2/(M_i + M_j) for a fluid pair and 1/M_f for a fluid–boundary pair (1
//! without it): the continuum value of M is 1 − O(ε), but on the reference lattice the plain
//! Morris sum gives 0.93 of the true Laplacian, so the effective viscosity would be 7 % low;
//! dividing by M makes the discrete Laplacian exact for quadratic fields and keeps the pair
//! forces equal and opposite. M is summed in the same pair loop, for the next evaluation.
//!
//! A boundary particle enters with its viscous velocity: a wall's extrapolated no-slip
//! velocity, a rotating solid's surface velocity (see [`super::solid_spin`]).
//!
//! The fluid–fluid pair takes its terms from q = −r dW/dr/(r² + ε h²) (`Pair::q`),
//! the fluid–boundary pair from r dW/dr and 1/(r² + ε h²): the roundings each loop has always
//! had, so that every path keeps its results bit for bit; the two agree to an ulp.

use crate::lanes::Lane;

/// The fluid pair's coefficient of v_ij in F_i, N·s/m: −s_ij (2μ m_i/ρ_i)(m_j/ρ_j) q with
/// s_ij = 2/(M_i + M_j), from `two_mu_vol_i` = 2μ m_i/ρ_i, the M of both, m_j/ρ_j and `q`.
#[inline(always)]
pub(crate) fn fluid_coefficient<L: Lane>(two_mu_vol_i: L, moment_i: L, moment_j: L, vol_j: L, q: L) -> L {
    let scale = L::splat(2.0) / (moment_i + moment_j);
    -(scale * two_mu_vol_i * vol_j * q)
}

/// The fluid–boundary pair's coefficient of the fluid's v_fb, N·s/m: (2μ m_f/ρ_f / M_f)
/// (m_b/ρ_b) r dW/dr/(r² + ε h²), from `scaled_two_mu_vol_f` = 2μ (m_f/ρ_f)/M_f.
#[inline(always)]
pub(crate) fn boundary_coefficient<L: Lane>(scaled_two_mu_vol_f: L, vol_b: L, r_dw: L, inv_reg: L) -> L {
    scaled_two_mu_vol_f * vol_b * r_dw * inv_reg
}

/// 2μ (m_f/ρ_f)/M_f of a fluid particle in its boundary pairs, from `two_mu` = 2μ.
#[inline(always)]
pub(crate) fn scaled_two_mu_vol<L: Lane>(two_mu: L, vol_f: L, moment_f: L) -> L {
    L::splat(1.0) / moment_f * (two_mu * vol_f)
}

/// A fluid pair's term of M (before the other's m/ρ): −(1/3) r dW/dr r²/(r² + ε h²) = q r²/3.
#[inline(always)]
pub(crate) fn fluid_moment<L: Lane>(q: L, r2: L) -> L {
    q * r2 * L::splat(1.0 / 3.0)
}

/// A fluid–boundary pair's term of M (before the boundary's m/ρ).
#[inline(always)]
pub(crate) fn boundary_moment<L: Lane>(r_dw: L, r2: L, inv_reg: L) -> L {
    -r_dw * r2 * inv_reg * L::splat(1.0 / 3.0)
}
