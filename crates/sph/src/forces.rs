//! SPH pair sums (model §3): the density rate and the forces of every particle from its SPH
//! pairs, and the summation density and boundary extrapolations beside them.
//!
//! ```text
//! dρ_i/dt = Σ_j m_j v_ij · ∇_i W_ij + D_i                                   continuity (+ δ-SPH)
//! F_i     = − Σ_j m_i m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) ∇_i W_ij             pressure (+ Monaghan)
//!           + Σ_j s_ij m_i m_j (μ_i + μ_j)/(ρ_i ρ_j) (r_ij·∇_i W_ij)/(r_ij² + ε h²) v_ij   Morris
//!           + fluid–solid repulsion
//! ```
//!
//! Each term is in a file of its own under [`crate::terms`], with its equation, written once
//! for the scalar loop and the vector lanes. Here:
//!
//! - this file: the parameters and inputs, and the per-particle factors the pair loops read
//!   (`Hot`);
//! - `schedule.rs`: how the rows run — the entry points ([`compute_rates`], and its two
//!   passes [`rates_fluid_pass`], [`rates_solid_pass`]), layouts, chunks, halves — and the
//!   accumulator the rows add into, with the invariants all of it rests on;
//! - `rows.rs`: one row of pairs — the scalar loop, or the lanes of a vector unit;
//! - `vector_rows.rs`: the rows in lanes, over any instruction set, and `avx2.rs`,
//!   `avx512.rs`: the lane types and data movement of each (found at run time);
//! - `boundary.rs`: summation density, the Shepard extrapolations to the boundary particles
//!   and the Morris normalisation M.
//!
//! Every pair force is added to i and subtracted from j, so momentum is conserved pair by pair.
//! Pairs interact only when at least one of them is fluid: wall–wall, wall–solid and
//! solid–solid pairs have no SPH interaction (solids meet through DEM only, model §5).

use floc_core::simd::Unit;
use floc_core::{DVec3, ParticleKind, SimBox};

use crate::eos::{tait_pressure, tait_sound_speed};
use crate::kernel::Kernel;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod boundary;
#[cfg(test)]
mod fixtures;
mod rows;
mod schedule;
#[cfg(target_arch = "x86_64")]
mod vector_rows;

pub use crate::terms::repulsion::SolidRepulsion;
pub use crate::terms::EPSILON;
pub use boundary::{
    extrapolate_boundary, extrapolate_boundary_density, extrapolate_boundary_of, extrapolate_wall_velocity,
    summation_density, viscous_moment, Boundary,
};
pub use schedule::{compute_rates, rates_fluid_pass, rates_in_two_passes, rates_solid_pass};
use schedule::{Acc, ChunkScratch};
#[cfg(target_arch = "x86_64")]
use vector_rows::FluidConstants;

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
    /// extrapolated no-slip velocity, see [`extrapolate_wall_velocity`]).
    pub viscous_velocity: &'a [DVec3],
    /// Per-particle normalisation of the Morris term (see [`viscous_moment`]); `None` = the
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

/// What the pair loops read of a particle, computed once per evaluation and packed in one
/// cache line: a pair then touches two lines of its neighbour (this and its position)
/// instead of one per array.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Hot {
    /// Velocity entering the sums, m/s.
    velocity: DVec3,
    /// Mass m, kg.
    mass: f64,
    /// p/ρ², Pa·m⁶/kg².
    p_over_rho2: f64,
    /// Volume m/ρ, m³.
    volume: f64,
    /// Density ρ, kg/m³.
    density: f64,
    /// Morris normalisation M (see [`viscous_moment`]); 1 without it.
    viscous_moment: f64,
}

/// Per-particle factors of the pair terms, computed once per evaluation: [`Hot`], and the
/// local sound speed (only with artificial viscosity).
#[derive(Clone, Debug, Default)]
struct PerParticle {
    hot: Vec<Hot>,
    sound: Vec<f64>,
    /// Positions padded for the vector gathers (empty without them).
    #[cfg(target_arch = "x86_64")]
    position: Vec<vector_rows::PaddedPosition>,
}

impl PerParticle {
    /// `vector`: whether vector lanes (AVX-512 or AVX2) will read the padded positions.
    fn compute(&mut self, params: &SphParams, input: &SphInput, parallel: bool, vector: bool) {
        use rayon::prelude::*;
        let (mass, density) = (input.mass, input.density);
        let n = mass.len();
        self.hot.resize(n, Hot::default());
        self.sound.resize(if params.beta > 0.0 { n } else { 0 }, 0.0);
        let one = |(i, h): (usize, &mut Hot)| *h = Hot::of(params, input, i);
        if parallel {
            self.hot.par_iter_mut().enumerate().for_each(one);
        } else {
            self.hot.iter_mut().enumerate().for_each(one);
        }
        for (c, &rho) in self.sound.iter_mut().zip(density) {
            *c = tait_sound_speed(rho, params.rest_density, params.sound_speed);
        }
        #[cfg(target_arch = "x86_64")]
        {
            self.position.clear();
            if vector {
                let pad = |x: &DVec3| vector_rows::PaddedPosition([x.x, x.y, x.z, 0.0]);
                if parallel {
                    input
                        .position
                        .par_iter()
                        .map(pad)
                        .collect_into_vec(&mut self.position);
                } else {
                    self.position.extend(input.position.iter().map(pad));
                }
            }
        }
    }

    /// Computes the factors of the particles `moved` again, from `input` (which gives them
    /// new positions, velocities or densities since [`compute`](Self::compute)); the
    /// [`Hot`] lines of solids only if `solid_lines` (a solid pass that extrapolates its
    /// solids' densities makes each solid's own line in its row, and no other row reads it).
    fn refresh(&mut self, params: &SphParams, input: &SphInput, moved: &[usize], solid_lines: bool) {
        for &i in moved {
            if solid_lines || input.kind[i] != ParticleKind::Solid {
                self.hot[i] = Hot::of(params, input, i);
            }
            if let Some(c) = self.sound.get_mut(i) {
                *c = tait_sound_speed(input.density[i], params.rest_density, params.sound_speed);
            }
            #[cfg(target_arch = "x86_64")]
            if let Some(x) = self.position.get_mut(i) {
                let p = input.position[i];
                *x = vector_rows::PaddedPosition([p.x, p.y, p.z, 0.0]);
            }
        }
    }
}

impl Hot {
    /// The factors of particle `i`.
    #[inline]
    fn of(params: &SphParams, input: &SphInput, i: usize) -> Hot {
        Hot::with_density(params, input, i, input.density[i])
    }

    /// The factors of particle `i` at density `rho` (kg/m³) rather than its input density.
    #[inline]
    fn with_density(params: &SphParams, input: &SphInput, i: usize, rho: f64) -> Hot {
        let p = tait_pressure(rho, params.rest_density, params.sound_speed);
        let inv = 1.0 / rho;
        Hot {
            velocity: input.velocity[i],
            mass: input.mass[i],
            p_over_rho2: p * inv * inv,
            volume: input.mass[i] * inv,
            density: rho,
            viscous_moment: input.viscous_moment.map_or(1.0, |m| m[i]),
        }
    }
}

/// Scratch space of [`compute_rates`], and the viscous moment M (see [`viscous_moment`]) of
/// the configuration it last saw, accumulated in the same pair loop.
#[derive(Clone, Debug, Default)]
pub struct SphScratch {
    per: PerParticle,
    acc: Vec<Acc>,
    /// The second half's accumulator of a split cell (see `schedule::Layout::Halves`).
    second_acc: Vec<Acc>,
    near: Vec<ChunkScratch>,
    /// M of every particle at the positions of the last [`compute_rates`] call.
    pub moment: Vec<f64>,
    /// Torque of the fluid on every solid of the last call (zero elsewhere, and without
    /// [`SphInput::solid_spin`]), N·m.
    pub torque: Vec<DVec3>,
    /// d|T|/d|ω| of that torque, N·m·s (isotropic part of −∂T/∂ω): the fluid relaxes a
    /// solid's spin with the time I/K, far below the step for micron spheres, so the
    /// integrator must treat it implicitly.
    pub spin_stiffness: Vec<f64>,
}

/// Which unit [`compute_rates`] runs its pair terms in: for kernels of polynomial form,
/// AVX-512 where [`floc_core::simd::avx512_enabled`], else AVX2 where
/// [`floc_core::simd::avx2_enabled`]; the scalar loop otherwise. Every term runs in every
/// unit, and the units agree to round-off (a few ulps of the largest term).
fn vector_unit<K: Kernel>(kernel: &K) -> Unit {
    if kernel.derivative_over_r_polynomial().is_none() {
        Unit::Scalar
    } else {
        Unit::of_this_cpu()
    }
}

/// The constants of the vector pair terms (the kernel's polynomial zero for others, which
/// the lanes do not run).
#[cfg(target_arch = "x86_64")]
fn fluid_constants<K: Kernel>(kernel: &K, params: &SphParams) -> FluidConstants {
    let h = kernel.support();
    FluidConstants {
        h,
        kernel: kernel.derivative_over_r_polynomial().unwrap_or_default(),
        eps_h2: EPSILON * h * h,
        two_mu: 2.0 * params.viscosity,
        diffusion: crate::terms::density_diffusion::coefficient(params, h),
        neg_beta_h: -(params.beta * h),
    }
}
