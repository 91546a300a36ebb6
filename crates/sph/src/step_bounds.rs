//! Time-step bounds of the weakly compressible SPH (model §6), s: each a stability number C
//! (the scene's `time.*_cfl`) times the time scale of one mechanism at the kernel support h.
//! The outer step is the tightest of them (`floc_coupling::StepPlan`).
//!
//! ```text
//! acoustic    Δt ≤ C_a h / (c0 + |v|max)
//! viscous     Δt ≤ C_v h² / ν,   ν = μ/ρ0
//! body force  Δt ≤ C_f √(h / |g|)
//! ```
//!
//! And the ω Δt of the fluid–solid repulsion ([`SolidRepulsion`]), a linear spring that
//! leapfrog integrates only for ω Δt < 2.

use crate::terms::repulsion::SolidRepulsion;

/// Acoustic (CFL) bound C_a h/(c0 + |v|max), s: a sound wave carried by the flow crosses at
/// most the fraction `cfl` of the support `h` (m) in a step; `c0` the sound speed and
/// `v_max` the largest flow speed, m/s.
pub fn acoustic_step_bound(cfl: f64, h: f64, c0: f64, v_max: f64) -> f64 {
    cfl * h / (c0 + v_max)
}

/// Viscous bound C_v h² ρ0/μ = C_v h²/ν, s: momentum diffuses over at most the fraction
/// `cfl` of the support `h` (m) in a step; `rho0` the rest density (kg/m³), `mu` the
/// dynamic viscosity (Pa·s).
pub fn viscous_step_bound(cfl: f64, h: f64, rho0: f64, mu: f64) -> f64 {
    cfl * h * h * rho0 / mu
}

/// Body-force bound C_f √(h/|g|), s: a particle accelerated by `g` (m/s², > 0) from rest
/// moves at most C_f² h/2 in a step; `h` the support, m.
pub fn body_force_step_bound(cfl: f64, h: f64, g: f64) -> f64 {
    cfl * (h / g).sqrt()
}

/// Largest ω Δt the fluid–solid repulsion may have: leapfrog is unstable on a linear spring
/// from ω Δt = 2; 1 keeps it well inside.
pub const REPULSION_OMEGA_DT_MAX: f64 = 1.0;

impl SolidRepulsion {
    /// The repulsion of a primary of radius `radius` (m) in a flow of largest speed `u_max`
    /// (m/s), against fluid particles of mass `m_fluid` (kg): range r0 = R and stiffness
    /// k = m_f U_max²/R² (N/m), so that the barrier ½ k R² equals the kinetic energy
    /// ½ m_f U_max² of a fluid particle at the largest flow speed, which is turned back
    /// before the primary's centre.
    pub fn for_flow(m_fluid: f64, u_max: f64, radius: f64) -> Self {
        SolidRepulsion {
            stiffness: m_fluid * u_max * u_max / (radius * radius),
            range: radius,
        }
    }

    /// ω Δt of this spring between a fluid particle of mass `m_fluid` and a primary of mass
    /// `m_solid` (kg) at the step `dt` (s): √(k (1/m_f + 1/m_s)) Δt.
    pub fn omega_dt(&self, m_fluid: f64, m_solid: f64, dt: f64) -> f64 {
        (self.stiffness * (1.0 / m_fluid + 1.0 / m_solid)).sqrt() * dt
    }
}
