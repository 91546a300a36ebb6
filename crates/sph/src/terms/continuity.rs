//! The continuity equation of SPH:
//!
//! ```text
//! dρ_i/dt = Σ_j m_j v_ij · ∇_i W_ij      kg/(m³·s)
//! ```
//!
//! The pair adds m_j v_ij·∇_i W_ij to i and m_i v_ij·∇_i W_ij to j (∇_j W_ji = −∇_i W_ij and
//! v_ji = −v_ij): it conserves mass pair by pair.

use crate::lanes::Lane;

/// The pair's share of the density rate of one particle: the other's mass `m_other` (kg)
/// times v_ij · ∇_i W_ij (1/(m³·s)).
#[inline(always)]
pub(crate) fn rate<L: Lane>(m_other: L, v_dot_grad: L) -> L {
    m_other * v_dot_grad
}
