//! Monaghan's artificial viscosity, added to the pressure term's p_i/ρ_i² + p_j/ρ_j²:
//!
//! ```text
//! Π_ij = − β h (c_i + c_j)/(ρ_i + ρ_j) · (v_ij · r_ij)/(r_ij² + ε h²)   if v_ij · r_ij < 0, else 0
//! ```
//!
//! in Pa·m⁶/kg² (m²/s² per density), with c the local Tait sound speed and β the factor of
//! the scene (0 = off): a bulk viscosity of approaching pairs only, which damps the acoustic
//! noise of weak compressibility. Symmetric in i and j, so its pair force is equal and
//! opposite.

use crate::lanes::{dot, zero, Lane};

/// Π_ij of a pair with velocity difference `vij` and separation `d`, from `neg_beta_h` = −β h
/// (m), the sound speeds (m/s) and densities (kg/m³) of both and 1/(r² + ε h²) (1/m²).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn pi<L: Lane>(
    neg_beta_h: L,
    c_i: L,
    c_j: L,
    rho_i: L,
    rho_j: L,
    vij: &[L; 3],
    d: &[L; 3],
    inv_reg: L,
) -> L {
    let vr = dot(vij, d);
    (neg_beta_h * (c_i + c_j) / (rho_i + rho_j) * vr * inv_reg).keep(vr.lt(zero()))
}
