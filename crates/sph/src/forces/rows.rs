//! One row of pair sums: the pairs of a fluid particle with its fluid, wall and solid
//! neighbours within the support, in the scalar loop or (fluid and wall neighbours) in the
//! lanes of a vector unit; and a solid's row of fluid neighbours, in lanes (the vector units
//! take the fluid–solid pairs from the solid side, see `schedule.rs`). The terms are those of
//! [`crate::terms`], on `f64` here and in lanes in `vector_rows.rs`.

use floc_core::simd::Unit;
use floc_core::{DVec3, SimBox};

use super::per_particle::{Hot, PerParticle};
use super::sums::Sums;
#[cfg(target_arch = "x86_64")]
use super::vector_rows::{FluidConstants, SolidRow};
#[cfg(target_arch = "x86_64")]
use super::{avx2, avx512};
#[cfg(target_arch = "x86_64")]
use crate::eos::tait_sound_speed;
use crate::kernel::Kernel;
use crate::lanes::Lane;
use crate::pairs::SphPairs;
use crate::params::{SphInput, SphParams};
use crate::terms::{
    artificial_viscosity, continuity, density_diffusion, morris_viscosity, pressure, solid_spin, Pair,
    EPSILON,
};

/// A neighbour j of the row's particle i within the support: its index, r_ij = x_i − x_j (m)
/// and r_ij² (m²).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Near {
    pub(super) j: usize,
    pub(super) d: DVec3,
    pub(super) r2: f64,
}

/// Writes the neighbours `js` of the particle at `xi` that lie within the support to the front
/// of `near` and returns how many. Half the listed pairs are beyond the support, at random:
/// the cut is made without a branch (each pair is written, the count advances only for those
/// inside), so that the pair loops after it run without an unpredictable one.
#[inline(always)]
pub(super) fn gather_near(
    b: &SimBox,
    h2: f64,
    x: &[DVec3],
    xi: DVec3,
    js: &[u32],
    near: &mut Vec<Near>,
) -> usize {
    if near.len() < js.len() + 1 {
        near.resize(js.len() + 1, Near::default());
    }
    let fold = b.wrapped_fold();
    let mut k = 0;
    for &j in js {
        let j = j as usize;
        let d = fold.apply(xi - x[j]);
        let r2 = d.length_squared();
        near[k] = Near { j, d, r2 };
        k += (r2 < h2) as usize;
    }
    k
}

/// What the pair loops read: the kernel, the parameters, the particles, their pairs and
/// per-particle factors.
pub(super) struct PairLoop<'a, K> {
    pub(super) kernel: &'a K,
    pub(super) params: &'a SphParams,
    pub(super) input: &'a SphInput<'a>,
    pub(super) pairs: &'a SphPairs,
    pub(super) per: &'a PerParticle,
    /// The value polynomial of the kernel when the solid rows extrapolate their solids'
    /// densities (see [`rates_solid_pass`]).
    pub(super) solid_density: Option<(f64, f64, f64, u32)>,
}

/// The lanes of the vector fluid–fluid loop (none on other architectures).
#[cfg(target_arch = "x86_64")]
pub(super) type Lanes = super::vector_rows::NearLanes;
#[cfg(not(target_arch = "x86_64"))]
pub(super) type Lanes = ();

/// [`accumulate_rows`] with its fluid–fluid and fluid–wall terms in AVX2 lanes.
///
/// # Safety
/// The CPU must have AVX2, FMA and POPCNT.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,popcnt")]
pub(super) unsafe fn accumulate_rows_avx2<K: Kernel>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    near: &mut Vec<Near>,
    lanes: &mut Lanes,
) {
    accumulate_rows::<K, { Unit::Avx2 as u8 }>(lp, range, sums, near, lanes)
}

/// [`accumulate_rows`] with its fluid–fluid terms in AVX-512 lanes.
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn accumulate_rows_avx512<K: Kernel>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    near: &mut Vec<Near>,
    lanes: &mut Lanes,
) {
    accumulate_rows::<K, { Unit::Avx512 as u8 }>(lp, range, sums, near, lanes)
}

/// The pair sums of rows `range` into `sums` (see the module documentation): fluid–fluid
/// pairs, then the fluid particle's walls, then its solids, in the [`Unit`] `UNIT`. In a
/// vector unit (which only [`accumulate_rows_avx512`] and [`accumulate_rows_avx2`] set) the
/// first two run in its lanes and the solids are left to [`accumulate_solid_rows_avx512`] or
/// [`accumulate_solid_rows_avx2`], which take them from the solid side.
#[inline(always)]
pub(super) fn accumulate_rows<K: Kernel, const UNIT: u8>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    near: &mut Vec<Near>,
    lanes: &mut Lanes,
) {
    let PairLoop {
        kernel,
        params,
        input,
        pairs,
        per,
        ..
    } = *lp;
    let h = kernel.support();
    let h2 = h * h;
    let eps_h2 = EPSILON * h2;
    let two_mu = 2.0 * params.viscosity;
    let diffusion = density_diffusion::coefficient(params.density_diffusion, params.sound_speed, h);
    let neg_beta_h = -(params.beta * h);
    let (x, vv) = (input.position, input.viscous_velocity);
    let (hot, cs) = (&per.hot[..x.len()], &per.sound[..]);
    let b = input.sim_box;
    // Monaghan's Π_ij of a pair, if on.
    let artificial = |i: usize, j: usize, t: &Pair<f64>| {
        (params.beta > 0.0).then(|| {
            artificial_viscosity::pi(
                neg_beta_h,
                cs[i],
                cs[j],
                hot[i].density,
                hot[j].density,
                &t.vij,
                &t.d,
                t.inv_reg,
            )
        })
    };
    let pair = |n: &Near, vi: &[f64; 3]| {
        let r = n.r2.sqrt();
        Pair::new(
            n.d.to_array(),
            n.r2,
            r,
            kernel.derivative_over_r(r),
            vi,
            &hot[n.j].velocity.to_array(),
            eps_h2,
        )
    };
    #[cfg(target_arch = "x86_64")]
    let c = FluidConstants::of(kernel, params);
    #[cfg(target_arch = "x86_64")]
    assert!(UNIT == Unit::Scalar as u8 || kernel.derivative_over_r_polynomial().is_some());
    for row in range {
        let i = pairs.row_particle[row] as usize;
        let (xi, hi) = (x[i], hot[i]);
        let vi = hi.velocity.to_array();
        let (mi, pri, voli, rhoi) = (hi.mass, hi.p_over_rho2, hi.volume, hi.density);
        let two_mu_vol_i = two_mu * voli;
        let mut fi = DVec3::ZERO;
        let mut drho_i = 0.0;
        let mut moment_i = 0.0;
        // Fluid–fluid: continuity with density diffusion, pressure, Morris viscosity.
        #[cfg(target_arch = "x86_64")]
        if UNIT == Unit::Avx512 as u8 {
            // SAFETY: as below.
            let padded = unsafe { lanes.gather(b, h2, &per.position[..], i, pairs.fluid.of(row)) };
            // SAFETY: this unit is only set by `accumulate_rows_avx512`, whose caller found
            // AVX-512F; `sums` covers every particle (see `Sums`).
            (fi, drho_i, moment_i) = unsafe { avx512::fluid_fluid(&c, hot, cs, i, lanes, padded, sums) };
        } else if UNIT == Unit::Avx2 as u8 {
            // SAFETY: this unit is only set by `accumulate_rows_avx2`, whose caller found
            // AVX2, FMA and POPCNT; `sums` covers every particle (see `Sums`).
            (fi, drho_i, moment_i) = unsafe {
                let padded = lanes.gather_avx2(b, h2, &per.position[..], i, pairs.fluid.of(row));
                avx2::fluid_fluid(&c, hot, cs, i, lanes, padded, sums)
            };
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = &lanes;
        let k = if UNIT != Unit::Scalar as u8 {
            0
        } else {
            gather_near(b, h2, x, xi, pairs.fluid.of(row), near)
        };
        for n in &near[..k] {
            let (j, t) = (n.j, pair(n, &vi));
            let hj = &hot[j];
            let q = t.q();
            let p = pressure::factor(-mi, hj.mass, pri, hj.p_over_rho2, artificial(i, j, &t));
            let visc = morris_viscosity::fluid_coefficient(
                two_mu_vol_i,
                hi.viscous_moment,
                hj.viscous_moment,
                hj.volume,
                q,
            );
            let f = DVec3::from_array(std::array::from_fn(|a| t.grad[a].fma(p, t.vij[a] * visc)));
            let (mut rate_i, mut rate_j) = (
                continuity::rate(hj.mass, t.v_dot_grad),
                continuity::rate(mi, t.v_dot_grad),
            );
            if diffusion > 0.0 {
                let psi = density_diffusion::psi(diffusion, rhoi, hj.density, q);
                rate_i = psi.fma(hj.volume, rate_i);
                rate_j = psi.fnma(voli, rate_j);
            }
            let mt = morris_viscosity::fluid_moment(q, t.r2);
            fi += f;
            drho_i += rate_i;
            moment_i += hj.volume * mt;
            sums.add(j, -f, rate_j, voli * mt);
        }
        // The fluid particle's boundary neighbours: its own normalisation only.
        let scale_i = 1.0 / hi.viscous_moment;
        // Fluid–wall, then fluid–solid. Walls: the wall's (possibly extrapolated no-slip)
        // velocity in the viscous term. Solids: a rotating solid's rigid-body velocity at the
        // fluid particle, v_s + ω_s × (x_f − x_s), and the pair force acting on its surface.
        // The lanes take the walls here, the solids from their side (see
        // `accumulate_solid_rows`).
        #[cfg(target_arch = "x86_64")]
        if UNIT != Unit::Scalar as u8 {
            // Most fluid rows have no wall neighbour: skip the lanes' set-up.
            if !pairs.walls.of(row).is_empty() {
                let walls = pairs.walls.of(row);
                // SAFETY: as for the fluid–fluid lanes.
                let (f, d, m) = unsafe {
                    if UNIT == Unit::Avx512 as u8 {
                        let padded = lanes.gather(b, h2, &per.position[..], i, walls);
                        avx512::fluid_wall(&c, vv, scale_i, hot, cs, i, lanes, padded, sums)
                    } else {
                        let padded = lanes.gather_avx2(b, h2, &per.position[..], i, walls);
                        avx2::fluid_wall(&c, vv, scale_i, hot, cs, i, lanes, padded, sums)
                    }
                };
                fi += f;
                drho_i += d;
                moment_i += m;
            }
            sums.add(i, fi, drho_i, moment_i);
            continue;
        }
        let scaled_mu_i = scale_i * two_mu_vol_i;
        for (solid, runs) in [(false, &pairs.walls), (true, &pairs.solids)] {
            let k = gather_near(b, h2, x, xi, runs.of(row), near);
            for n in &near[..k] {
                let (j, t) = (n.j, pair(n, &vi));
                let hj = &hot[j];
                drho_i += continuity::rate(hj.mass, t.v_dot_grad);
                moment_i += hj.volume * morris_viscosity::boundary_moment(t.r_dw, t.r2, t.inv_reg);
                let p = pressure::factor(-mi, hj.mass, pri, hj.p_over_rho2, artificial(i, j, &t));
                let cv = morris_viscosity::boundary_coefficient(scaled_mu_i, hj.volume, t.r_dw, t.inv_reg);
                let mut f = if !solid {
                    let vw = vv[j].to_array();
                    DVec3::from_array(std::array::from_fn(|a| (vi[a] - vw[a]).fma(cv, t.grad[a] * p)))
                } else {
                    let mut u = t.vij;
                    if let Some((_, omega)) = input.solid_spin {
                        let spin = solid_spin::surface_velocity(&omega[j].to_array(), &t.d);
                        u = std::array::from_fn(|a| u[a] - spin[a]);
                    }
                    DVec3::from_array(std::array::from_fn(|a| t.grad[a] * p + u[a] * cv))
                };
                if solid {
                    if let Some((radius, _)) = input.solid_spin {
                        let torque = solid_spin::torque(&t.d, t.r, radius[j], &(-f).to_array());
                        sums.add_spin(
                            j,
                            DVec3::from_array(torque),
                            solid_spin::stiffness(cv, radius[j], t.r),
                        );
                    }
                    // Central: added after the torque, which it does not change.
                    if let Some(rep) = &params.repulsion {
                        f += n.d * rep.factor(t.r2, t.r);
                    }
                }
                fi += f;
                sums.add(j, -f, continuity::rate(mi, t.v_dot_grad), 0.0);
            }
        }
        sums.add(i, fi, drho_i, moment_i);
    }
}

/// The fluid–solid pair sums of the solid rows `range` of [`SphPairs::solid_rows`] into `sums`,
/// in AVX-512 lanes from the solid side (see [`avx512::solid_fluid`]).
///
/// # Safety
/// The CPU must have AVX-512F and POPCNT; `sums` as for [`accumulate_rows_avx512`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
pub(super) unsafe fn accumulate_solid_rows_avx512<K: Kernel>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    lanes: &mut Lanes,
    densities: &mut Vec<(u32, f64)>,
) {
    // SAFETY: the caller's contract.
    unsafe { accumulate_solid_rows::<K, { Unit::Avx512 as u8 }>(lp, range, sums, lanes, densities) }
}

/// [`accumulate_solid_rows_avx512`] in AVX2 lanes (see [`avx2::solid_fluid`]).
///
/// # Safety
/// The CPU must have AVX2, FMA and POPCNT; `sums` as for [`accumulate_rows_avx2`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,popcnt")]
pub(super) unsafe fn accumulate_solid_rows_avx2<K: Kernel>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    lanes: &mut Lanes,
    densities: &mut Vec<(u32, f64)>,
) {
    // SAFETY: the caller's contract.
    unsafe { accumulate_solid_rows::<K, { Unit::Avx2 as u8 }>(lp, range, sums, lanes, densities) }
}

/// The solid rows of the vector unit `UNIT` (AVX-512 or AVX2).
///
/// # Safety
/// As [`accumulate_solid_rows_avx512`] or [`accumulate_solid_rows_avx2`], by `UNIT`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn accumulate_solid_rows<K: Kernel, const UNIT: u8>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    lanes: &mut Lanes,
    densities: &mut Vec<(u32, f64)>,
) {
    let PairLoop {
        kernel,
        params,
        input,
        pairs,
        per,
        solid_density,
    } = *lp;
    let h2 = kernel.support().powi(2);
    assert!(
        kernel.derivative_over_r_polynomial().is_some(),
        "the lanes run polynomial kernels only"
    );
    let c = FluidConstants::of(kernel, params);
    for &row in &pairs.solid_rows[range] {
        let row = row as usize;
        let s = pairs.boundary_particle[row] as usize;
        let solid = |own: Hot| SolidRow {
            own,
            sound: if params.beta > 0.0 {
                tait_sound_speed(own.density, params.rest_density, params.sound_speed)
            } else {
                0.0
            },
            spin: input.solid_spin.map(|(radius, omega)| (omega[s], radius[s])),
            repulsion: params.repulsion,
        };
        let (b, x, js) = (input.sim_box, &per.position[..], pairs.boundary_fluid.of(row));
        let (m, rho) = (input.mass, input.density);
        // SAFETY: the caller's CPU has the unit's features; `sums` covers every particle.
        let own = unsafe {
            if UNIT == Unit::Avx512 as u8 {
                let padded = lanes.gather(b, h2, x, s, js);
                let sum = solid_density.map(|form| avx512::shepard_density(form, m, rho, lanes, padded));
                let solid = solid(solid_factors(params, input, per, s, sum, densities));
                avx512::solid_fluid(&c, &solid, &per.hot, &per.sound, s, lanes, padded, sums)
            } else {
                let padded = lanes.gather_avx2(b, h2, x, s, js);
                let sum = solid_density.map(|form| avx2::shepard_density(form, m, rho, lanes, padded));
                let solid = solid(solid_factors(params, input, per, s, sum, densities));
                avx2::solid_fluid(&c, &solid, &per.hot, &per.sound, s, lanes, padded, sums)
            }
        };
        sums.add(s, own.force, own.density_rate, 0.0);
        if input.solid_spin.is_some() {
            sums.add_spin(s, own.torque, own.stiffness);
        }
    }
}

/// The factors of solid `s` in its row: at the density of its Shepard sums `sum` (those of
/// `density_sums`: Σ m_f W, Σ (m_f/ρ_f) W; ρ0 without a fluid neighbour within the support),
/// noted in `densities`, or without sums as they are.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn solid_factors(
    params: &SphParams,
    input: &SphInput,
    per: &PerParticle,
    s: usize,
    sum: Option<glam::DVec2>,
    densities: &mut Vec<(u32, f64)>,
) -> Hot {
    match sum {
        Some(sum) => {
            let rho = if sum.y > 0.0 {
                sum.x / sum.y
            } else {
                params.rest_density
            };
            densities.push((s as u32, rho));
            Hot::with_density(params, input, s, rho)
        }
        None => per.hot[s],
    }
}
