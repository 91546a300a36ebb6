//! What every SPH sum reads: the fluid's properties and options ([`SphParams`]) and the
//! particle data ([`SphInput`], slices of the particle store).

use floc_core::{DVec3, ParticleKind, SimBox};

use crate::terms::repulsion::SolidRepulsion;

/// Fluid properties and SPH options entering the pair sums.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphParams {
    /// Rest density ρ0, kg/m³.
    pub rest_density: f64,
    /// Reference sound speed c0, m/s.
    pub sound_speed: f64,
    /// Dynamic viscosity μ of the Morris term, Pa·s (0 = off).
    pub viscosity: f64,
    /// Artificial-viscosity factor β (0 = off).
    pub beta: f64,
    /// Density diffusion δ (Molteni & Colagrossi 2009; 0 = off), fluid–fluid pairs only.
    pub density_diffusion: f64,
    /// Short-range fluid–solid repulsion (off = `None`).
    pub repulsion: Option<SolidRepulsion>,
}

/// Read-only particle data the sums need (slices of the particle store).
#[derive(Clone, Copy)]
pub struct SphInput<'a> {
    /// Box (minimum image).
    pub sim_box: &'a SimBox,
    /// Particle kinds.
    pub kind: &'a [ParticleKind],
    /// Positions, m (wrapped).
    pub position: &'a [DVec3],
    /// Velocities entering the sums, m/s (fluid: the SPH estimate; walls: the wall velocity;
    /// solids: their DEM velocity).
    pub velocity: &'a [DVec3],
    /// Velocities in the viscous term, m/s (the same as `velocity`, except for walls with an
    /// extrapolated no-slip velocity, see [`crate::extrapolate_wall_velocity`]).
    pub viscous_velocity: &'a [DVec3],
    /// Per-particle normalisation of the Morris term (see [`crate::viscous_moment`]); `None` = the
    /// plain Morris form.
    pub viscous_moment: Option<&'a [f64]>,
    /// Radii and angular velocities of the particles, for the no-slip of rotating solids:
    /// in a fluid–solid pair the viscous term sees the solid's rigid-body velocity at the
    /// fluid particle, v_s + ω_s × (x_f − x_s), and the solid feels the torque R_s r̂ × F of
    /// the pair force acting on its surface. `None`: solids are non-rotating points.
    pub solid_spin: Option<(&'a [f64], &'a [DVec3])>,
    /// Masses, kg.
    pub mass: &'a [f64],
    /// Densities, kg/m³.
    pub density: &'a [f64],
}

impl<'a> SphInput<'a> {
    /// The plain input: the same velocity everywhere, no viscous normalisation, no spin.
    pub fn plain(
        sim_box: &'a SimBox,
        kind: &'a [ParticleKind],
        position: &'a [DVec3],
        velocity: &'a [DVec3],
        mass: &'a [f64],
        density: &'a [f64],
    ) -> Self {
        SphInput {
            sim_box,
            kind,
            position,
            velocity,
            viscous_velocity: velocity,
            viscous_moment: None,
            solid_spin: None,
            mass,
            density,
        }
    }
}
