//! The SPH interaction of each kind of pair, assembled once from the terms of
//! [`crate::terms`] over a lane type: fluid–fluid, fluid–wall, fluid–solid. Every unit's rows
//! (`rows.rs`) run them, the scalar loop on `f64`, the vector units on four or eight pairs at a
//! time; what a row does with the result (which particle it sums onto, in which order) is
//! the row's.
//!
//! A pair (a, b) is taken from a's side ([`Pair`]: r_ab = x_a − x_b, v_ab = v_a − v_b), a the
//! fluid particle: a feels `force`, b its negative, so momentum is conserved pair by pair.
//!
//! No closure runs a lane operation here: a closure is a function of its own, compiled
//! without the unit's instructions (only the unit's entry points are, `rows::UnitRows`), so
//! its lane operations could become calls.

use crate::lanes::{zero, Lane};
use crate::terms::repulsion::SolidRepulsion;
use crate::terms::{
    artificial_viscosity, continuity, density_diffusion, morris_viscosity, pressure, solid_spin, Pair,
};

/// One particle of a pair as the interactions read it, in lanes: its packed line (`Hot`) and
/// its sound speed.
#[derive(Clone, Copy)]
pub(super) struct Particle<L> {
    /// Velocity entering the sums, m/s.
    pub velocity: [L; 3],
    /// Mass m, kg.
    pub mass: L,
    /// p/ρ², Pa·m⁶/kg².
    pub p_over_rho2: L,
    /// Volume m/ρ, m³.
    pub volume: L,
    /// Density ρ, kg/m³.
    pub density: L,
    /// Morris normalisation M (1 without it).
    pub viscous_moment: L,
    /// Local sound speed c, m/s (read with artificial viscosity only).
    pub sound: L,
}

impl<L: Lane> Particle<L> {
    /// From the lines (v_x, v_y, v_z, m, p/ρ², m/ρ, ρ, M) and the sound speed `sound`.
    #[inline(always)]
    pub fn of_line(
        [vx, vy, vz, mass, p_over_rho2, volume, density, viscous_moment]: [L; 8],
        sound: L,
    ) -> Self {
        Particle {
            velocity: [vx, vy, vz],
            mass,
            p_over_rho2,
            volume,
            density,
            viscous_moment,
            sound,
        }
    }
}

/// The fluid's coefficients the interactions read, in lanes.
#[derive(Clone, Copy)]
pub(super) struct Coefficients<L> {
    /// 2μ, Pa·s.
    pub two_mu: L,
    /// 2 δ (h/2) c0 of the density diffusion (0 = off), m²/s.
    pub diffusion: L,
    /// −β h of the artificial viscosity (0 = off), m.
    pub neg_beta_h: L,
}

/// What a pair interaction gives its particles a and b.
#[derive(Clone, Copy)]
pub(super) struct Shares<L> {
    /// Force on a, N (b feels its negative).
    pub force: [L; 3],
    /// Density rate of a, kg/(m³·s).
    pub rate_a: L,
    /// Density rate of b, kg/(m³·s).
    pub rate_b: L,
    /// The pair's term of the Morris normalisation M, before the other's m/ρ.
    pub moment: L,
    /// Of a rotating solid b, the torque of the pair force on its surface (N·m) and its spin
    /// stiffness (N·m·s); zero otherwise.
    pub torque: [L; 3],
    pub stiffness: L,
}

/// Monaghan's Π_ab of the pair, if `ARTIFICIAL`.
#[inline(always)]
fn artificial<L: Lane, const ARTIFICIAL: bool>(
    c: &Coefficients<L>,
    t: &Pair<L>,
    a: &Particle<L>,
    b: &Particle<L>,
) -> Option<L> {
    if ARTIFICIAL {
        Some(artificial_viscosity::pi(
            c.neg_beta_h,
            a.sound,
            b.sound,
            a.density,
            b.density,
            &t.vij,
            &t.d,
            t.inv_reg,
        ))
    } else {
        None
    }
}

/// The fluid–fluid pair (i, j): pressure with Π_ij if `ARTIFICIAL`, Morris viscosity
/// normalised by (M_i + M_j)/2, continuity with δ-SPH's diffusion if `DIFFUSION`, and the
/// term q r²/3 of both particles' M.
#[inline(always)]
pub(super) fn fluid_fluid<L: Lane, const DIFFUSION: bool, const ARTIFICIAL: bool>(
    c: &Coefficients<L>,
    t: &Pair<L>,
    i: &Particle<L>,
    j: &Particle<L>,
) -> Shares<L> {
    let q = t.q();
    let pi = artificial::<L, ARTIFICIAL>(c, t, i, j);
    let p = pressure::factor(-i.mass, j.mass, i.p_over_rho2, j.p_over_rho2, pi);
    let visc = morris_viscosity::fluid_coefficient(
        c.two_mu * i.volume,
        i.viscous_moment,
        j.viscous_moment,
        j.volume,
        q,
    );
    let force = [
        t.grad[0].fma(p, t.vij[0] * visc),
        t.grad[1].fma(p, t.vij[1] * visc),
        t.grad[2].fma(p, t.vij[2] * visc),
    ];
    let (mut rate_a, mut rate_b) = (
        continuity::rate(j.mass, t.v_dot_grad),
        continuity::rate(i.mass, t.v_dot_grad),
    );
    if DIFFUSION {
        let psi = density_diffusion::psi(c.diffusion, i.density, j.density, q);
        rate_a = psi.fma(j.volume, rate_a);
        rate_b = psi.fnma(i.volume, rate_b);
    }
    Shares {
        force,
        rate_a,
        rate_b,
        moment: morris_viscosity::fluid_moment(q, t.r2),
        torque: [zero(); 3],
        stiffness: zero(),
    }
}

/// The fluid–wall pair (f, w): pressure with Π_fw if `ARTIFICIAL`, Morris viscosity against
/// the wall's (possibly extrapolated no-slip) velocity `wall_velocity`, normalised by M_f,
/// continuity, and the term of f's M.
#[inline(always)]
pub(super) fn fluid_wall<L: Lane, const ARTIFICIAL: bool>(
    c: &Coefficients<L>,
    t: &Pair<L>,
    f: &Particle<L>,
    w: &Particle<L>,
    wall_velocity: &[L; 3],
) -> Shares<L> {
    let pi = artificial::<L, ARTIFICIAL>(c, t, f, w);
    let p = pressure::factor(-f.mass, w.mass, f.p_over_rho2, w.p_over_rho2, pi);
    let scaled_mu_f = morris_viscosity::scaled_two_mu_vol(c.two_mu, f.volume, f.viscous_moment);
    let cv = morris_viscosity::boundary_coefficient(scaled_mu_f, w.volume, t.r_dw, t.inv_reg);
    let (v, vw) = (&f.velocity, wall_velocity);
    Shares {
        force: [
            (v[0] - vw[0]).fma(cv, t.grad[0] * p),
            (v[1] - vw[1]).fma(cv, t.grad[1] * p),
            (v[2] - vw[2]).fma(cv, t.grad[2] * p),
        ],
        rate_a: continuity::rate(w.mass, t.v_dot_grad),
        rate_b: continuity::rate(f.mass, t.v_dot_grad),
        moment: morris_viscosity::boundary_moment(t.r_dw, t.r2, t.inv_reg),
        torque: [zero(); 3],
        stiffness: zero(),
    }
}

/// The fluid–solid pair (f, s): pressure with Π_fs if `ARTIFICIAL`, Morris viscosity
/// normalised by M_f against the solid's rigid-body velocity at f (`spin` = (ω_s, R_s) of a
/// rotating solid), the torque of that force on the solid's surface and its spin stiffness,
/// the repulsion (central, added after the torque), continuity, and the term of f's M. Not
/// fused: the torque is a difference of nearly parallel products.
#[inline(always)]
pub(super) fn fluid_solid<L: Lane, const ARTIFICIAL: bool>(
    c: &Coefficients<L>,
    t: &Pair<L>,
    f: &Particle<L>,
    s: &Particle<L>,
    spin: Option<(&[L; 3], L)>,
    repulsion: Option<SolidRepulsion>,
) -> Shares<L> {
    let pi = artificial::<L, ARTIFICIAL>(c, t, f, s);
    let p = pressure::factor(-f.mass, s.mass, f.p_over_rho2, s.p_over_rho2, pi);
    let scaled_mu_f = morris_viscosity::scaled_two_mu_vol(c.two_mu, f.volume, f.viscous_moment);
    let cv = morris_viscosity::boundary_coefficient(scaled_mu_f, s.volume, t.r_dw, t.inv_reg);
    let mut u = t.vij;
    if let Some((omega, _)) = spin {
        let surface = solid_spin::surface_velocity(omega, &t.d);
        u = [u[0] - surface[0], u[1] - surface[1], u[2] - surface[2]];
    }
    let mut force = [
        t.grad[0] * p + u[0] * cv,
        t.grad[1] * p + u[1] * cv,
        t.grad[2] * p + u[2] * cv,
    ];
    let (torque, stiffness) = match spin {
        Some((_, radius)) => (
            solid_spin::torque(&t.d, t.r, radius, &[-force[0], -force[1], -force[2]]),
            solid_spin::stiffness(cv, radius, t.r),
        ),
        None => ([zero(); 3], zero()),
    };
    if let Some(rep) = repulsion {
        let k = rep.factor(t.r2, t.r);
        force = [
            force[0] + t.d[0] * k,
            force[1] + t.d[1] * k,
            force[2] + t.d[2] * k,
        ];
    }
    Shares {
        force,
        rate_a: continuity::rate(s.mass, t.v_dot_grad),
        rate_b: continuity::rate(f.mass, t.v_dot_grad),
        moment: morris_viscosity::boundary_moment(t.r_dw, t.r2, t.inv_reg),
        torque,
        stiffness,
    }
}
