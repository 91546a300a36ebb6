//! SPH pair sums (spec physics.md §3): continuity density rate, pressure force with Monaghan
//! artificial viscosity, Morris laminar viscosity; summation density and Shepard-extrapolated
//! boundary density as options.
//!
//! With r_ij = x_i − x_j, v_ij = v_i − v_j and ∇_i W_ij = (dW/dr) r_ij/|r_ij|:
//!
//! ```text
//! dρ_i/dt = Σ_j m_j v_ij · ∇_i W_ij
//! F_i     = − Σ_j m_i m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) ∇_i W_ij
//!           + Σ_j m_i m_j (μ_i + μ_j)/(ρ_i ρ_j) · (r_ij · ∇_i W_ij)/(r_ij² + ε h²) · v_ij
//! Π_ij    = − β h (c_i + c_j)/(ρ_i + ρ_j) · (v_ij · r_ij)/(r_ij² + ε h²)   if v_ij · r_ij < 0, else 0
//! D_i     = δ (h/2) c0 Σ_fluid j 2 (ρ_j − ρ_i) (−r_ij · ∇_i W_ij)/(r_ij² + ε h²) · m_j/ρ_j   (added to dρ_i/dt)
//! ```
//!
//! D is the density diffusion of δ-SPH (Molteni & Colagrossi 2009, δ = 0.1 by default, h/2 the
//! smoothing length of that paper for the support h of floc's kernels): without it the continuity
//! density of a fluid particle is tied to nothing but its own history, and in the sheared cell
//! with large aggregates single particles near a wall drift to 0.5 ρ0 (measured: the
//! reference cell stopped at t = 0.17 s, step 57 703). It conserves mass pair by pair (the
//! term for j is the negative of the term for i, weighted by the other's volume) and vanishes
//! for a uniform density, so the verification flows are untouched.
//!
//! Every pair force is added to i and subtracted from j, so momentum is conserved pair by pair.
//! Pairs interact only when at least one of them is fluid: wall–wall, wall–solid and
//! solid–solid pairs have no SPH interaction (solids meet through DEM only, spec §5).

use floc_core::{DVec3, ParticleKind, SimBox};
use floc_neighbour::PairList;

use crate::eos::{tait_pressure, tait_sound_speed};
use crate::kernel::Kernel;

/// Regularisation ε of the 1/r² terms (spec §3).
pub const EPSILON: f64 = 0.01;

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

/// Pressure/ρ² and sound speed of every particle, computed once per evaluation.
fn per_particle(params: &SphParams, density: &[f64], p_over_rho2: &mut Vec<f64>, sound: &mut Vec<f64>) {
    p_over_rho2.clear();
    sound.clear();
    for &rho in density {
        let p = tait_pressure(rho, params.rest_density, params.sound_speed);
        p_over_rho2.push(p / (rho * rho));
        sound.push(tait_sound_speed(rho, params.rest_density, params.sound_speed));
    }
}

/// Fixed number of row chunks of [`compute_rates`]: each chunk sums into its own buffers and
/// the buffers are added in chunk order, so results do not depend on the thread count.
pub const CHUNKS: usize = 8;

/// Particle count from which [`compute_rates`] uses the rayon pool.
pub const PARALLEL_MIN: usize = 4096;

/// Partial sums of one chunk of rows.
#[derive(Clone, Debug, Default)]
struct Partial {
    force: Vec<DVec3>,
    density_rate: Vec<f64>,
    moment: Vec<f64>,
    torque: Vec<DVec3>,
    spin_stiffness: Vec<f64>,
}

/// Scratch space of [`compute_rates`], and the viscous moment M (see [`viscous_moment`]) of
/// the configuration it last saw, accumulated in the same pair loop.
#[derive(Clone, Debug, Default)]
pub struct SphScratch {
    p_over_rho2: Vec<f64>,
    sound: Vec<f64>,
    partials: Vec<Partial>,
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

/// Forces (N) and density rates (kg/(m³·s)) of every particle from the pairs of `pairs`
/// (a half list over the same particles, cutoff ≥ the kernel support). Overwrites `force`
/// and `density_rate`. Runs on the rayon thread pool, [`CHUNKS`] chunks of rows.
pub fn compute_rates<K: Kernel>(
    kernel: &K,
    params: &SphParams,
    input: &SphInput,
    pairs: &PairList,
    scratch: &mut SphScratch,
    force: &mut [DVec3],
    density_rate: &mut [f64],
) {
    use rayon::prelude::*;
    let n = input.position.len();
    per_particle(
        params,
        input.density,
        &mut scratch.p_over_rho2,
        &mut scratch.sound,
    );
    scratch.partials.resize_with(CHUNKS, Partial::default);
    let rows = pairs.rows();
    let (pr, cs) = (&scratch.p_over_rho2, &scratch.sound);
    let chunk = |(k, part): (usize, &mut Partial)| {
        part.force.clear();
        part.force.resize(n, DVec3::ZERO);
        part.density_rate.clear();
        part.density_rate.resize(n, 0.0);
        part.moment.clear();
        part.moment.resize(n, 0.0);
        part.torque.clear();
        part.torque.resize(n, DVec3::ZERO);
        part.spin_stiffness.clear();
        part.spin_stiffness.resize(n, 0.0);
        let range = (k * rows / CHUNKS)..((k + 1) * rows / CHUNKS);
        accumulate_rows(kernel, params, input, pairs, pr, cs, range, part);
    };
    // Small systems run the same chunks in order on this thread: handing work to the pool
    // costs more than it saves below a few thousand particles. The arithmetic is identical.
    if n < PARALLEL_MIN {
        scratch.partials.iter_mut().enumerate().for_each(chunk);
    } else {
        scratch.partials.par_iter_mut().enumerate().for_each(chunk);
    }
    let parts = &scratch.partials;
    let mut moment = std::mem::take(&mut scratch.moment);
    moment.resize(n, 0.0);
    let reduce = |(i, ((f, d), m)): (usize, ((&mut DVec3, &mut f64), &mut f64))| {
        let (mut fs, mut ds, mut ms) = (DVec3::ZERO, 0.0, 0.0);
        for p in parts {
            fs += p.force[i];
            ds += p.density_rate[i];
            ms += p.moment[i];
        }
        *f = fs;
        *d = ds;
        *m = if input.kind[i] != ParticleKind::Fluid || ms <= 0.0 {
            1.0
        } else {
            ms
        };
    };
    if n < PARALLEL_MIN {
        force[..n]
            .iter_mut()
            .zip(density_rate[..n].iter_mut())
            .zip(moment.iter_mut())
            .enumerate()
            .for_each(reduce);
    } else {
        force[..n]
            .par_iter_mut()
            .zip(density_rate[..n].par_iter_mut())
            .zip(moment.par_iter_mut())
            .enumerate()
            .for_each(reduce);
    }
    scratch.moment = moment;
    let mut torque = std::mem::take(&mut scratch.torque);
    torque.clear();
    torque.resize(n, DVec3::ZERO);
    let mut stiffness = std::mem::take(&mut scratch.spin_stiffness);
    stiffness.clear();
    stiffness.resize(n, 0.0);
    if input.solid_spin.is_some() {
        for i in 0..n {
            if input.kind[i] == ParticleKind::Solid {
                torque[i] = parts.iter().map(|p| p.torque[i]).sum();
                stiffness[i] = parts.iter().map(|p| p.spin_stiffness[i]).sum();
            }
        }
    }
    scratch.torque = torque;
    scratch.spin_stiffness = stiffness;
}

/// The pair sums of rows `range` into `out` (see the module documentation).
#[allow(clippy::too_many_arguments)]
fn accumulate_rows<K: Kernel>(
    kernel: &K,
    params: &SphParams,
    input: &SphInput,
    pairs: &PairList,
    pr: &[f64],
    cs: &[f64],
    range: std::ops::Range<usize>,
    out: &mut Partial,
) {
    let h = kernel.support();
    let h2 = h * h;
    let eps_h2 = EPSILON * h2;
    let two_mu = 2.0 * params.viscosity;
    // δ h_s c0 with the smoothing length h_s = h/2 of the Molteni–Colagrossi paper.
    let diffusion = params.density_diffusion * 0.5 * h * params.sound_speed;
    let vv = input.viscous_velocity;
    let (x, v, m, rho, kind) = (
        input.position,
        input.velocity,
        input.mass,
        input.density,
        input.kind,
    );
    let b = input.sim_box;
    let Partial {
        force,
        density_rate,
        moment,
        torque,
        spin_stiffness,
    } = out;
    for row in range {
        let (i, js) = pairs.row(row);
        let fluid_i = kind[i] == ParticleKind::Fluid;
        let (xi, vi, vvi, mi, rhoi, pri) = (x[i], v[i], vv[i], m[i], rho[i], pr[i]);
        let mut fi = DVec3::ZERO;
        let mut drho_i = 0.0;
        let mut moment_i = 0.0;
        for &j in js {
            let j = j as usize;
            let fluid_j = kind[j] == ParticleKind::Fluid;
            if !fluid_i && !fluid_j {
                continue;
            }
            let d = b.min_image(xi - x[j]);
            let r2 = d.length_squared();
            if r2 >= h2 || r2 == 0.0 {
                continue;
            }
            let r = r2.sqrt();
            let dw = kernel.derivative(r);
            let grad = d * (dw / r);
            let vij = vi - v[j];
            let v_dot_grad = vij.dot(grad);
            drho_i += m[j] * v_dot_grad;
            density_rate[j] += mi * v_dot_grad;
            if diffusion > 0.0 && fluid_i && fluid_j {
                let psi = 2.0 * diffusion * (rho[j] - rhoi) * -(r * dw) / (r2 + eps_h2);
                drho_i += psi * m[j] / rho[j];
                density_rate[j] -= psi * mi / rhoi;
            }
            let mut pij = pri + pr[j];
            let vr = vij.dot(d);
            if params.beta > 0.0 && vr < 0.0 {
                pij -= params.beta * h * (cs[i] + cs[j]) / (rhoi + rho[j]) * vr / (r2 + eps_h2);
            }
            let t = -(r * dw) * r2 / (r2 + eps_h2) / 3.0;
            if fluid_i {
                moment_i += m[j] / rho[j] * t;
            }
            if fluid_j {
                moment[j] += mi / rhoi * t;
            }
            let mm = mi * m[j];
            let mut f = grad * (-mm * pij);
            // A rotating solid: its rigid-body velocity at the fluid particle (d = x_i − x_j).
            let spin = match input.solid_spin {
                Some((_, omega)) if kind[i] == ParticleKind::Solid => omega[i].cross(-d),
                Some((_, omega)) if kind[j] == ParticleKind::Solid => -omega[j].cross(d),
                _ => DVec3::ZERO,
            };
            let mut visc_coeff = 0.0;
            if two_mu > 0.0 {
                let scale = match input.viscous_moment {
                    None => 1.0,
                    Some(mom) => match (fluid_i, fluid_j) {
                        (true, true) => 2.0 / (mom[i] + mom[j]),
                        (true, false) => 1.0 / mom[i],
                        _ => 1.0 / mom[j],
                    },
                };
                visc_coeff = scale * mm * two_mu / (rhoi * rho[j]) * (r * dw) / (r2 + eps_h2);
                f += (vvi - vv[j] + spin) * visc_coeff;
            }
            if let Some((radius, _)) = input.solid_spin {
                // Pair force on the solid acting at its surface, towards the fluid particle.
                // −∂T/∂ω = |c| R r (1 − r̂r̂): its isotropic part (2/3)|c| R r.
                if kind[i] == ParticleKind::Solid {
                    torque[i] += (-d * (radius[i] / r)).cross(f);
                    spin_stiffness[i] += visc_coeff.abs() * radius[i] * r * (2.0 / 3.0);
                } else if kind[j] == ParticleKind::Solid {
                    torque[j] += (d * (radius[j] / r)).cross(-f);
                    spin_stiffness[j] += visc_coeff.abs() * radius[j] * r * (2.0 / 3.0);
                }
            }
            fi += f;
            force[j] -= f;
        }
        force[i] += fi;
        density_rate[i] += drho_i;
        moment[i] += moment_i;
    }
}

/// The walk shared by the auxiliary sums below: for every listed pair (i, j), in list order,
/// whose kinds pass `keep` and whose minimum-image distance² r2 is below `h2`, calls f(i, j, r2).
fn for_near_pairs(
    input: &SphInput,
    pairs: &PairList,
    h2: f64,
    keep: impl Fn(ParticleKind, ParticleKind) -> bool,
    mut f: impl FnMut(usize, usize, f64),
) {
    for row in 0..pairs.rows() {
        let (i, js) = pairs.row(row);
        for &j in js {
            let j = j as usize;
            if !keep(input.kind[i], input.kind[j]) {
                continue;
            }
            let r2 = input
                .sim_box
                .min_image(input.position[i] - input.position[j])
                .length_squared();
            if r2 < h2 {
                f(i, j, r2);
            }
        }
    }
}

/// Summation density ρ_i = m_i W(0) + Σ_j m_j W_ij over the pairs with at least one fluid
/// particle, for every particle.
pub fn summation_density<K: Kernel>(kernel: &K, input: &SphInput, pairs: &PairList, out: &mut [f64]) {
    let w0 = kernel.value(0.0);
    for (i, o) in out.iter_mut().enumerate().take(input.position.len()) {
        *o = input.mass[i] * w0;
    }
    let any_fluid = |a, b| a == ParticleKind::Fluid || b == ParticleKind::Fluid;
    for_near_pairs(input, pairs, kernel.support().powi(2), any_fluid, |i, j, r2| {
        let w = kernel.value(r2.sqrt());
        out[i] += input.mass[j] * w;
        out[j] += input.mass[i] * w;
    });
}

/// Shepard extrapolation of the fluid density to the boundary particles (walls and solids):
/// ρ_b = Σ_f m_f W_bf / Σ_f (m_f/ρ_f) W_bf, or ρ0 without fluid neighbours. Fluid densities
/// in `density` are left as they are.
///
/// `walls` says whether wall particles are set too; solids always are.
pub fn extrapolate_boundary_density<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &PairList,
    rest_density: f64,
    walls: bool,
    density: &mut [f64],
) {
    let n = input.position.len();
    let mut num = vec![0.0; n];
    let mut den = vec![0.0; n];
    // Fluid–boundary pairs; fluid–wall ones only when walls are set too.
    let keep = |a: ParticleKind, b: ParticleKind| {
        let boundary = match (a == ParticleKind::Fluid, b == ParticleKind::Fluid) {
            (true, false) => b,
            (false, true) => a,
            _ => return false,
        };
        walls || boundary != ParticleKind::Wall
    };
    for_near_pairs(input, pairs, kernel.support().powi(2), keep, |i, j, r2| {
        let w = kernel.value(r2.sqrt());
        let (b, f) = if input.kind[i] == ParticleKind::Fluid {
            (j, i)
        } else {
            (i, j)
        };
        num[b] += input.mass[f] * w;
        den[b] += input.mass[f] / input.density[f] * w;
    });
    for i in 0..n {
        let set = match input.kind[i] {
            ParticleKind::Fluid => false,
            ParticleKind::Wall => walls,
            ParticleKind::Solid => true,
        };
        if set {
            density[i] = if den[i] > 0.0 {
                num[i] / den[i]
            } else {
                rest_density
            };
        }
    }
}

/// No-slip wall velocity for the viscous term (Adami, Hu & Adams 2012): for every wall
/// particle w, 2 v_w − ṽ_w with ṽ_w = Σ_f v_f W_wf / Σ_f W_wf the Shepard average of the
/// neighbouring fluid (its own velocity when it has none); other particles keep `velocity`.
pub fn extrapolate_wall_velocity<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &PairList,
    out: &mut Vec<DVec3>,
) {
    let n = input.position.len();
    let mut sum = vec![DVec3::ZERO; n];
    let mut weight = vec![0.0; n];
    let wall_fluid = |a, b| {
        matches!(
            (a, b),
            (ParticleKind::Wall, ParticleKind::Fluid) | (ParticleKind::Fluid, ParticleKind::Wall)
        )
    };
    for_near_pairs(input, pairs, kernel.support().powi(2), wall_fluid, |i, j, r2| {
        let (w, f) = if input.kind[i] == ParticleKind::Wall {
            (i, j)
        } else {
            (j, i)
        };
        let k = kernel.value(r2.sqrt());
        sum[w] += input.velocity[f] * k;
        weight[w] += k;
    });
    out.clear();
    out.extend((0..n).map(|i| {
        if input.kind[i] == ParticleKind::Wall && weight[i] > 0.0 {
            2.0 * input.velocity[i] - sum[i] / weight[i]
        } else {
            input.velocity[i]
        }
    }));
}

/// Normalisation of the Morris viscous term: for every fluid particle,
///
/// ```text
/// M_i = −(1/3) Σ_j (m_j/ρ_j) (r_ij · ∇_i W_ij) r_ij² / (r_ij² + ε h²)
/// ```
///
/// over all its neighbours (fluid, wall, solid); 1 for other particles. The continuum value
/// is 1 − O(ε); on a lattice with h/Δx = 2.34 (the reference) the plain Morris sum gives only
/// 0.93 of the true Laplacian (lattice sum and ε h² regularisation), so the effective
/// viscosity would be 7 % low. Dividing each pair's viscous force by the mean M of its fluid
/// particles makes the discrete Laplacian exact for quadratic fields on any lattice and
/// keeps the pair forces equal and opposite.
pub fn viscous_moment<K: Kernel>(kernel: &K, input: &SphInput, pairs: &PairList, out: &mut Vec<f64>) {
    let n = input.position.len();
    out.clear();
    out.resize(n, 0.0);
    let h = kernel.support();
    let (h2, eps_h2) = (h * h, EPSILON * h * h);
    let any_fluid = |a, b| a == ParticleKind::Fluid || b == ParticleKind::Fluid;
    for_near_pairs(input, pairs, h2, any_fluid, |i, j, r2| {
        if r2 == 0.0 {
            return;
        }
        let r = r2.sqrt();
        let t = -(r * kernel.derivative(r)) * r2 / (r2 + eps_h2) / 3.0;
        if input.kind[i] == ParticleKind::Fluid {
            out[i] += input.mass[j] / input.density[j] * t;
        }
        if input.kind[j] == ParticleKind::Fluid {
            out[j] += input.mass[i] / input.density[i] * t;
        }
    });
    for i in 0..n {
        if input.kind[i] != ParticleKind::Fluid || out[i] <= 0.0 {
            out[i] = 1.0;
        }
    }
}
