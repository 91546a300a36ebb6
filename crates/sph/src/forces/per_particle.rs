//! What the pair loops read of each particle, computed once per evaluation: its packed line
//! ([`Hot`]: velocity, mass, p/ρ², m/ρ, ρ, M), its sound speed and its padded position.

use floc_core::{DVec3, ParticleKind};

use crate::eos::{tait_pressure, tait_sound_speed};
use crate::params::{SphInput, SphParams};

/// What the pair loops read of a particle, computed once per evaluation and packed in one
/// cache line: a pair then touches two lines of its neighbour (this and its position)
/// instead of one per array.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub(super) struct Hot {
    /// Velocity entering the sums, m/s.
    pub(super) velocity: DVec3,
    /// Mass m, kg.
    pub(super) mass: f64,
    /// p/ρ², Pa·m⁶/kg².
    pub(super) p_over_rho2: f64,
    /// Volume m/ρ, m³.
    pub(super) volume: f64,
    /// Density ρ, kg/m³.
    pub(super) density: f64,
    /// Morris normalisation M (see [`crate::viscous_moment`]); 1 without it.
    pub(super) viscous_moment: f64,
}

/// Per-particle factors of the pair terms, computed once per evaluation: [`Hot`], and the
/// local sound speed (only with artificial viscosity).
#[derive(Clone, Debug, Default)]
pub(super) struct PerParticle {
    pub(super) hot: Vec<Hot>,
    pub(super) sound: Vec<f64>,
    /// Positions padded to 32 bytes, which the rows' gathers read.
    pub(super) position: Vec<PaddedPosition>,
}

impl PerParticle {
    /// The factors of every particle of `input`, on the rayon pool if `parallel`.
    pub(super) fn compute(&mut self, params: &SphParams, input: &SphInput, parallel: bool) {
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
        self.position.clear();
        let pad = |x: &DVec3| PaddedPosition([x.x, x.y, x.z, 0.0]);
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

    /// Computes the factors of the particles `moved` again, from `input` (which gives them
    /// new positions, velocities or densities since [`compute`](Self::compute)); the
    /// [`Hot`] lines of solids only if `solid_lines` (a solid pass that extrapolates its
    /// solids' densities makes each solid's own line in its row, and no other row reads it).
    pub(super) fn refresh(
        &mut self,
        params: &SphParams,
        input: &SphInput,
        moved: &[usize],
        solid_lines: bool,
    ) {
        for &i in moved {
            if solid_lines || input.kind[i] != ParticleKind::Solid {
                self.hot[i] = Hot::of(params, input, i);
            }
            if let Some(c) = self.sound.get_mut(i) {
                *c = tait_sound_speed(input.density[i], params.rest_density, params.sound_speed);
            }
            if let Some(x) = self.position.get_mut(i) {
                let p = input.position[i];
                *x = PaddedPosition([p.x, p.y, p.z, 0.0]);
            }
        }
    }
}

impl Hot {
    /// The factors of particle `i`.
    #[inline]
    pub(super) fn of(params: &SphParams, input: &SphInput, i: usize) -> Hot {
        Hot::with_density(params, input, i, input.density[i])
    }

    /// The factors of particle `i` at density `rho` (kg/m³) rather than its input density.
    #[inline]
    pub(super) fn with_density(params: &SphParams, input: &SphInput, i: usize, rho: f64) -> Hot {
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

/// A particle's position padded to 32 bytes, so that one aligned load reads it whole.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub(super) struct PaddedPosition(pub [f64; 4]);
