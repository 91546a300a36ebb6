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
//! for the scalar loop and the vector lanes; the parameters and particle data they read are
//! in [`crate::params`]. Here:
//!
//! - `per_particle.rs`: what the pair loops read of each particle, once per evaluation (`Hot`);
//! - `sums.rs`: the accumulator the rows add into, one cache line per particle;
//! - `schedule.rs`: how the rows run — the entry points ([`compute_rates`], and its two
//!   passes [`rates_fluid_pass`], [`rates_solid_pass`]), layouts, chunks, halves, the unit
//!   they run in — with the invariants all of it rests on;
//! - `interactions.rs`: the interaction of each kind of pair (fluid–fluid, fluid–wall,
//!   fluid–solid), assembled once from the terms over lanes;
//! - `rows.rs`: the rows of pairs, written once over any unit, with the interactions;
//! - `unit.rs`: what a unit is — its lanes and data movement (`Isa`) — and `scalar.rs`,
//!   `avx2.rs`, `avx512.rs`: the units of one, four and eight lanes (the vector units found at
//!   run time);
//! - `boundary.rs`: summation density, the Shepard extrapolations to the boundary particles
//!   and the Morris normalisation M.
//!
//! Every pair force is added to i and subtracted from j, so momentum is conserved pair by pair.
//! Pairs interact only when at least one of them is fluid: wall–wall, wall–solid and
//! solid–solid pairs have no SPH interaction (solids meet through DEM only, model §5).

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod boundary;
#[cfg(test)]
mod fixtures;
mod interactions;
mod per_particle;
mod rows;
mod scalar;
mod schedule;
mod sums;
mod unit;

pub use boundary::{
    extrapolate_boundary, extrapolate_boundary_density, extrapolate_boundary_of, extrapolate_wall_velocity,
    summation_density, viscous_moment, Boundary,
};
pub use schedule::{compute_rates, rates_fluid_pass, rates_in_two_passes, rates_solid_pass, SphScratch};
