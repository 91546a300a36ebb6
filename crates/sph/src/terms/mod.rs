//! The terms of the SPH equations (model §3), one file each, written once over a lane type
//! (`crate::lanes::Lane`) and assembled into the interaction of each kind of pair once
//! (`forces/interactions.rs`): the scalar loop runs them on `f64`, the AVX2 and AVX-512 loops
//! on four and eight neighbours at a time, so every term runs in every path.
//!
//! - [`continuity`]: the density rate m_j v_ij · ∇_i W_ij;
//! - [`density_diffusion`]: δ-SPH's diffusion of the density (Molteni & Colagrossi 2009);
//! - [`pressure`]: the symmetric pressure force −m_i m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) ∇_i W_ij;
//! - [`artificial_viscosity`]: Monaghan's Π_ij;
//! - [`morris_viscosity`]: the Morris laminar viscous force, its normalisation M and the
//!   moment sums M is made of;
//! - [`solid_spin`]: the no-slip of a rotating solid: its surface velocity, torque and spin
//!   stiffness;
//! - [`repulsion`]: the short-range fluid–solid repulsion.
//!
//! Each pair is taken with r_ij = x_i − x_j and v_ij = v_i − v_j of its row particle i
//! (`Pair`); the rows add what a term gives to i and its negative (or the other side's
//! share) to j.

pub mod artificial_viscosity;
pub mod continuity;
pub mod density_diffusion;
pub mod morris_viscosity;
pub mod pressure;
pub mod repulsion;
pub mod solid_spin;

use crate::lanes::{dot, Lane};

/// Regularisation ε of the 1/r² terms (model §3).
pub const EPSILON: f64 = 0.01;

/// The geometry and kinematics of a pair (i, j) within the support, that every term reads.
#[derive(Clone, Copy)]
pub(crate) struct Pair<L> {
    /// r_ij = x_i − x_j, m.
    pub d: [L; 3],
    /// |r_ij|², m².
    pub r2: L,
    /// |r_ij|, m.
    pub r: L,
    /// ∇_i W_ij = (dW/dr / r) r_ij, 1/m⁴.
    pub grad: [L; 3],
    /// r_ij · ∇_i W_ij = r dW/dr, 1/m³ (≤ 0).
    pub r_dw: L,
    /// 1/(r² + ε h²), 1/m².
    pub inv_reg: L,
    /// v_ij = v_i − v_j, m/s.
    pub vij: [L; 3],
    /// v_ij · ∇_i W_ij, 1/(m³·s).
    pub v_dot_grad: L,
}

impl<L: Lane> Pair<L> {
    /// The pair at separation `d` (|d|² = `r2`, |d| = `r`) with the kernel's dW/dr / r =
    /// `f_over_r` there (0 beyond the support), the row particle moving at `vi` and the
    /// other at `vj`; `eps_h2` = ε h².
    #[inline(always)]
    pub fn new(d: [L; 3], r2: L, r: L, f_over_r: L, vi: &[L; 3], vj: &[L; 3], eps_h2: L) -> Pair<L> {
        let grad = [d[0] * f_over_r, d[1] * f_over_r, d[2] * f_over_r];
        let vij = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
        Pair {
            d,
            r2,
            r,
            grad,
            r_dw: f_over_r * r2,
            inv_reg: L::splat(1.0) / (r2 + eps_h2),
            vij,
            v_dot_grad: dot(&vij, &grad),
        }
    }

    /// q = −r dW/dr / (r² + ε h²) ≥ 0, 1/m³: the factor the fluid–fluid terms share.
    #[inline(always)]
    pub fn q(&self) -> L {
        -self.r_dw * self.inv_reg
    }
}
