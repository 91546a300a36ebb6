//! The symmetric SPH pressure force (with Monaghan's artificial viscosity Π_ij, see
//! [`super::artificial_viscosity`]):
//!
//! ```text
//! F_i = − Σ_j m_i m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) ∇_i W_ij      N
//! ```
//!
//! with p the Tait pressure of ρ (`crate::eos`). Equal and opposite pair by pair, so
//! momentum is conserved.

use crate::lanes::Lane;

/// The pair's factor of ∇_i W_ij, −m_i m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) in N·m⁴, from
/// `neg_m_i` = −m_i and `m_j` (kg), p/ρ² of both (Pa·m⁶/kg²) and Π_ij, if on.
#[inline(always)]
pub(crate) fn factor<L: Lane>(neg_m_i: L, m_j: L, p_i: L, p_j: L, pi: Option<L>) -> L {
    let sum = p_i + p_j;
    let sum = match pi {
        Some(pi) => sum + pi,
        None => sum,
    };
    neg_m_i * m_j * sum
}
