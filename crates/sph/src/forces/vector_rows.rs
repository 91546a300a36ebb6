//! The pair rows of the vector units, written once over an instruction set ([`Isa`]): the
//! fluid–fluid and fluid–wall rows of a fluid particle, the fluid–solid rows from the solid's
//! side, and the Shepard sums of the boundary extrapolations, each block of [`Isa::LANES`]
//! neighbours through the terms of [`crate::terms`]. What stays per instruction set
//! (`avx2.rs`, `avx512.rs`) is the lane type and moving data: finding the neighbours within the
//! support (gather, fold, compress into [`NearLanes`]), loading their packed lines (transpose)
//! and adding their shares back ([`Isa::add_shares`]).
//!
//! The terms are those of the scalar loop (`scalar_rows.rs`), with fused multiply-adds where a
//! product is added and the sums onto the row's own particle kept per lane and added at the
//! end of the row: each pair's share agrees with the scalar loop's to an ulp or two, the row
//! totals in the last bits. A rotating solid's force keeps the scalar roundings (its torque is
//! a difference of nearly parallel products). The neighbours come padded to whole blocks with
//! the row's own particle at zero separation, whose terms are all exactly zero (its velocity
//! difference, gradient and r dW/dr vanish); the padding's lanes are masked off where a term
//! divides by r. Density diffusion and artificial viscosity are compiled out of the block
//! loops when off.
//!
//! Per block:
//!
//! ```text
//! load    the separations (NearLanes), the neighbours' packed lines (super::Hot: v, m, p/ρ²,
//!         m/ρ, ρ, M) transposed to one register per quantity
//! compute the pair terms, in lanes
//! store   the neighbours' shares transposed back to their lines (super::Acc), added in place
//! ```

use floc_core::DVec3;

use super::per_particle::{Hot, PaddedPosition};
use super::sums::Sums;
use crate::kernel::{derivative_over_r_of, value_of, Kernel};
use crate::lanes::{zero, Lane};
use crate::params::SphParams;
use crate::terms::repulsion::SolidRepulsion;
use crate::terms::{
    artificial_viscosity, continuity, density_diffusion, morris_viscosity, pressure, solid_spin, Pair,
    EPSILON,
};

/// The fluid neighbours of one row within the support, as a structure of arrays padded to
/// whole blocks (see the module documentation).
#[derive(Clone, Debug, Default)]
pub(super) struct NearLanes {
    /// Neighbours within the support (before the padding).
    pub(super) count: usize,
    /// The padded count of the last gather, and the particle count it checked every index of
    /// `j[..padded]` against (each below it): lanes within it need no check of their own.
    pub(super) padded: usize,
    pub(super) below: usize,
    pub(super) j: Vec<u32>,
    pub(super) dx: Vec<f64>,
    pub(super) dy: Vec<f64>,
    pub(super) dz: Vec<f64>,
    pub(super) r2: Vec<f64>,
}

/// The positions a gather reads: packed (x, y, z) or padded to 32 bytes.
pub(super) trait Positions {
    /// Whether each position takes 4 doubles (else 3).
    const PADDED: bool;
    /// The first double.
    fn base(&self) -> *const f64;
    /// How many positions.
    fn count(&self) -> usize;
    /// Position `i`, m.
    fn at(&self, i: usize) -> DVec3;
}

impl Positions for [DVec3] {
    const PADDED: bool = false;
    fn base(&self) -> *const f64 {
        self.as_ptr() as *const f64
    }
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> DVec3 {
        self[i]
    }
}

impl Positions for [PaddedPosition] {
    const PADDED: bool = true;
    fn base(&self) -> *const f64 {
        self.as_ptr() as *const f64
    }
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> DVec3 {
        let [x, y, z, _] = self[i].0;
        DVec3::new(x, y, z)
    }
}

/// The constants of the vector pair terms.
#[derive(Clone, Copy, Debug)]
pub(super) struct FluidConstants {
    /// Support h, m.
    pub h: f64,
    /// dW/dr / r = c (1 − r/h)^k: (c in 1/m⁵, 1/h in 1/m, k), see
    /// `Kernel::derivative_over_r_polynomial`.
    pub kernel: (f64, f64, u32),
    /// ε h², m².
    pub eps_h2: f64,
    /// 2 μ, Pa·s.
    pub two_mu: f64,
    /// 2 δ (h/2) c0 of the density diffusion (0 = off), m²/s.
    pub diffusion: f64,
    /// −β h of the artificial viscosity (0 = off), m.
    pub neg_beta_h: f64,
}

impl FluidConstants {
    /// The constants of `kernel` and `params` (the kernel's polynomial zero for others, which
    /// the lanes do not run).
    pub(super) fn of<K: Kernel>(kernel: &K, params: &SphParams) -> FluidConstants {
        let h = kernel.support();
        FluidConstants {
            h,
            kernel: kernel.derivative_over_r_polynomial().unwrap_or_default(),
            eps_h2: EPSILON * h * h,
            two_mu: 2.0 * params.viscosity,
            diffusion: density_diffusion::coefficient(params.density_diffusion, params.sound_speed, h),
            neg_beta_h: -(params.beta * h),
        }
    }
}

/// What a solid's row of fluid–solid lanes ([`solid_fluid`]) reads besides the packed lines.
#[derive(Clone, Copy)]
pub(super) struct SolidRow {
    /// The solid's own factors (its line of `hot`, or those at the density its row
    /// extrapolates, see `rates_solid_pass`).
    pub own: Hot,
    /// The solid's sound speed at that density, m/s (read with artificial viscosity only).
    pub sound: f64,
    /// Angular velocity ω_s (rad/s) and radius R_s (m) of a rotating solid; `None` for a
    /// non-rotating point.
    pub spin: Option<(DVec3, f64)>,
    /// The fluid–solid repulsion, if on.
    pub repulsion: Option<SolidRepulsion>,
}

/// What [`solid_fluid`] sums onto its solid: force (N), density rate (kg/(m³·s)), torque
/// (N·m) and spin stiffness (N·m·s).
pub(super) struct SolidSums {
    pub force: DVec3,
    pub density_rate: f64,
    pub torque: DVec3,
    pub stiffness: f64,
}

/// An instruction set's lanes and its data movement, for the rows of this module.
///
/// # Safety
/// A type implementing it is used only on a CPU with its unit (found at run time), inside
/// functions compiled for that unit, into which every method is inlined.
pub(super) unsafe trait Isa {
    /// The lanes.
    type V: Lane;
    /// Lanes per block.
    const LANES: usize;
    /// `x` in every lane.
    fn splat(x: f64) -> Self::V {
        Self::V::splat(x)
    }
    /// `v[b..b + LANES]`.
    ///
    /// # Safety
    /// `b + LANES ≤ v.len()`.
    unsafe fn load(v: &[f64], b: usize) -> Self::V;
    /// The indices of the neighbours of one block, read once and passed to the loads and
    /// stores below.
    type Block: Copy;
    /// The indices of the block of `near` at `b`.
    ///
    /// # Safety
    /// `b + LANES ≤ near.j.len()`.
    unsafe fn block(near: &NearLanes, b: usize) -> Self::Block;
    /// `v` at the neighbours `js`.
    ///
    /// # Safety
    /// Every index of `js` below `v.len()`.
    unsafe fn gather(v: &[f64], js: &Self::Block) -> Self::V;
    /// The vectors `v` at the neighbours `js`, one register per axis.
    ///
    /// # Safety
    /// As [`gather`](Self::gather).
    unsafe fn gather_vec3(v: &[DVec3], js: &Self::Block) -> [Self::V; 3];
    /// The neighbours' packed lines, one register per quantity of [`Hot`] (v_x, v_y, v_z, m,
    /// p/ρ², m/ρ, ρ, M).
    ///
    /// # Safety
    /// As [`gather`](Self::gather), for `hot`.
    unsafe fn neighbour_lines(hot: &[Hot], js: &Self::Block) -> [Self::V; 8];
    /// Adds the neighbours' shares (force x, y, z, density rate, moment) to their lines of
    /// `sums`, one neighbour after the other (the padding's lanes add zero).
    ///
    /// # Safety
    /// As `Sums::add` for every index of `js`.
    unsafe fn add_shares(sums: &Sums, js: &Self::Block, shares: [Self::V; 5]);
    /// The lanes of the block at `b` that hold neighbours (not padding).
    fn real_lanes(near: &NearLanes, b: usize) -> <Self::V as Lane>::Mask;
}

/// Checks what the rows rely on: a row of `padded` lanes of `near` about particle `i`, all
/// below `n` = `hot.len()` = `sums.n`.
#[inline(always)]
fn check_row<I: Isa>(hot: &[Hot], i: usize, near: &NearLanes, padded: usize, sums: &Sums) {
    let n = hot.len();
    assert!(i < n && sums.n == n);
    check_lanes::<I>(near, padded, n);
}

/// Checks that the first `padded` lanes of `near` come from its last gather (which sized
/// every array for them) and that their indices, which that gather checked, are below `n`:
/// in O(1), rather than scanning the indices again.
#[inline(always)]
fn check_lanes<I: Isa>(near: &NearLanes, padded: usize, n: usize) {
    assert!(padded.is_multiple_of(I::LANES) && padded <= near.padded && near.below <= n);
    assert!(padded <= near.j.len() && padded <= near.r2.len());
}

/// The [`Pair`]s of the block of `near` at `b` for the row particle moving at `vi`, with its
/// neighbours' velocities `vj`.
///
/// # Safety
/// `b + LANES ≤ padded` of a checked row.
#[inline(always)]
unsafe fn block_pairs<I: Isa>(
    c: &FluidConstants,
    near: &NearLanes,
    b: usize,
    vi: &[I::V; 3],
    vj: &[I::V; 3],
) -> Pair<I::V> {
    // SAFETY: the caller's contract.
    let (dx, dy, dz, r2) = unsafe {
        (
            I::load(&near.dx, b),
            I::load(&near.dy, b),
            I::load(&near.dz, b),
            I::load(&near.r2, b),
        )
    };
    let r = r2.sqrt();
    let f = derivative_over_r_of(c.kernel, c.h, r);
    Pair::new([dx, dy, dz], r2, r, f, vi, vj, I::splat(c.eps_h2))
}

/// (force N, density rate kg/(m³·s), moment) of the row's own lanes.
#[inline(always)]
fn own_sums<L: Lane>(own: &[L; 5]) -> (DVec3, f64, f64) {
    (
        DVec3::new(own[0].sum(), own[1].sum(), own[2].sum()),
        own[3].sum(),
        own[4].sum(),
    )
}

/// The fluid–fluid sums of the row of particle `i` over the `padded` lanes of `near` (sound
/// speeds `sound`, read with artificial viscosity only): adds each pair's share to the
/// neighbour through `sums` and returns particle i's own (force N, density rate kg/(m³·s),
/// viscous moment).
///
/// # Safety
/// The CPU must have `I`'s unit; `near` from its gather about `i`; `sums` must point at
/// `hot.len()` accumulators that no other thread writes at the indices of this row (see
/// `Sums`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn fluid_fluid<I: Isa>(
    c: &FluidConstants,
    hot: &[Hot],
    sound: &[f64],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    check_row::<I>(hot, i, near, padded, sums);
    let artificial = c.neg_beta_h < 0.0;
    assert!(!artificial || sound.len() == hot.len());
    // SAFETY (each): as this function's, the row checked.
    unsafe {
        match (c.diffusion > 0.0, artificial) {
            (false, false) => fluid_fluid_blocks::<I, false, false>(c, hot, sound, i, near, padded, sums),
            (true, false) => fluid_fluid_blocks::<I, true, false>(c, hot, sound, i, near, padded, sums),
            (false, true) => fluid_fluid_blocks::<I, false, true>(c, hot, sound, i, near, padded, sums),
            (true, true) => fluid_fluid_blocks::<I, true, true>(c, hot, sound, i, near, padded, sums),
        }
    }
}

/// The blocks of [`fluid_fluid`], with the density diffusion if `DIFFUSION` and the
/// artificial viscosity if `ARTIFICIAL`.
///
/// # Safety
/// As [`fluid_fluid`], the row checked.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn fluid_fluid_blocks<I: Isa, const DIFFUSION: bool, const ARTIFICIAL: bool>(
    c: &FluidConstants,
    hot: &[Hot],
    sound: &[f64],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    let s = I::splat;
    let hi = &hot[i];
    let vi = [s(hi.velocity.x), s(hi.velocity.y), s(hi.velocity.z)];
    let (mi, pri, voli, rhoi, momi) = (
        s(hi.mass),
        s(hi.p_over_rho2),
        s(hi.volume),
        s(hi.density),
        s(hi.viscous_moment),
    );
    let neg_mi = s(-hi.mass);
    let two_mu_vol_i = s(c.two_mu * hi.volume);
    let (diffusion, neg_beta_h) = (s(c.diffusion), s(c.neg_beta_h));
    let ci = s(if ARTIFICIAL { sound[i] } else { 0.0 });
    let mut own = [zero::<I::V>(); 5];
    for b in (0..padded).step_by(I::LANES) {
        // SAFETY (these calls): b + LANES ≤ padded, and the row was checked.
        let js = unsafe { I::block(near, b) };
        let [vx, vy, vz, m, pr, vol, rho, mom] = unsafe { I::neighbour_lines(hot, &js) };
        let t = unsafe { block_pairs::<I>(c, near, b, &vi, &[vx, vy, vz]) };
        let q = t.q();
        let pi = if ARTIFICIAL {
            let cj = unsafe { I::gather(sound, &js) };
            Some(artificial_viscosity::pi(
                neg_beta_h, ci, cj, rhoi, rho, &t.vij, &t.d, t.inv_reg,
            ))
        } else {
            None
        };
        let p = pressure::factor(neg_mi, m, pri, pr, pi);
        let visc = morris_viscosity::fluid_coefficient(two_mu_vol_i, momi, mom, vol, q);
        let f = [
            t.grad[0].fma(p, t.vij[0] * visc),
            t.grad[1].fma(p, t.vij[1] * visc),
            t.grad[2].fma(p, t.vij[2] * visc),
        ];
        for a in 0..3 {
            own[a] = own[a] + f[a];
        }
        let (mut rate_i, mut rate_j) = (
            continuity::rate(m, t.v_dot_grad),
            continuity::rate(mi, t.v_dot_grad),
        );
        if DIFFUSION {
            let psi = density_diffusion::psi(diffusion, rhoi, rho, q);
            rate_i = psi.fma(vol, rate_i);
            rate_j = psi.fnma(voli, rate_j);
        }
        let mt = morris_viscosity::fluid_moment(q, t.r2);
        own[3] = own[3] + rate_i;
        own[4] = vol.fma(mt, own[4]);
        // SAFETY: the row was checked.
        unsafe { I::add_shares(sums, &js, [-f[0], -f[1], -f[2], rate_j, voli * mt]) };
    }
    own_sums(&own)
}

/// The fluid–wall sums of the row of particle `i` over the `padded` lanes of `near`, with the
/// walls' velocities `viscous_velocity` in the viscous term and the fluid particle's own Morris
/// normalisation `scale_i` = 1/M_i (1 without it): adds each pair's share to the wall particle
/// through `sums` (force, density rate) and returns particle i's own (force N, density rate
/// kg/(m³·s), viscous moment).
///
/// # Safety
/// As [`fluid_fluid`]; `viscous_velocity` (and `sound`, with artificial viscosity) must have
/// `hot.len()` entries.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn fluid_wall<I: Isa>(
    c: &FluidConstants,
    viscous_velocity: &[DVec3],
    scale_i: f64,
    hot: &[Hot],
    sound: &[f64],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    check_row::<I>(hot, i, near, padded, sums);
    assert!(viscous_velocity.len() == hot.len());
    let artificial = c.neg_beta_h < 0.0;
    assert!(!artificial || sound.len() == hot.len());
    // SAFETY (each): as this function's, the row checked.
    unsafe {
        if artificial {
            fluid_wall_blocks::<I, true>(c, viscous_velocity, scale_i, hot, sound, i, near, padded, sums)
        } else {
            fluid_wall_blocks::<I, false>(c, viscous_velocity, scale_i, hot, sound, i, near, padded, sums)
        }
    }
}

/// The blocks of [`fluid_wall`], with the artificial viscosity if `ARTIFICIAL`.
///
/// # Safety
/// As [`fluid_wall`], the row checked.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn fluid_wall_blocks<I: Isa, const ARTIFICIAL: bool>(
    c: &FluidConstants,
    viscous_velocity: &[DVec3],
    scale_i: f64,
    hot: &[Hot],
    sound: &[f64],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    let artificial = ARTIFICIAL;
    let s = I::splat;
    let hi = &hot[i];
    let vi = [s(hi.velocity.x), s(hi.velocity.y), s(hi.velocity.z)];
    let (mi, pri, rhoi) = (s(hi.mass), s(hi.p_over_rho2), s(hi.density));
    let neg_mi = s(-hi.mass);
    let scaled_mu_i = s(scale_i * (c.two_mu * hi.volume));
    let neg_beta_h = s(c.neg_beta_h);
    let ci = s(if artificial { sound[i] } else { 0.0 });
    let mut own = [zero::<I::V>(); 5];
    for b in (0..padded).step_by(I::LANES) {
        // SAFETY (these calls): b + LANES ≤ padded, and the row was checked (its indices
        // below n = viscous_velocity.len() = sound.len()).
        let js = unsafe { I::block(near, b) };
        let [vx, vy, vz, m, pr, vol, rho, _] = unsafe { I::neighbour_lines(hot, &js) };
        let t = unsafe { block_pairs::<I>(c, near, b, &vi, &[vx, vy, vz]) };
        let vw = unsafe { I::gather_vec3(viscous_velocity, &js) };
        own[3] = own[3] + continuity::rate(m, t.v_dot_grad);
        own[4] = own[4] + vol * morris_viscosity::boundary_moment(t.r_dw, t.r2, t.inv_reg);
        let pi = if artificial {
            let cj = unsafe { I::gather(sound, &js) };
            Some(artificial_viscosity::pi(
                neg_beta_h, ci, cj, rhoi, rho, &t.vij, &t.d, t.inv_reg,
            ))
        } else {
            None
        };
        let p = pressure::factor(neg_mi, m, pri, pr, pi);
        let cv = morris_viscosity::boundary_coefficient(scaled_mu_i, vol, t.r_dw, t.inv_reg);
        let f = [
            (vi[0] - vw[0]).fma(cv, t.grad[0] * p),
            (vi[1] - vw[1]).fma(cv, t.grad[1] * p),
            (vi[2] - vw[2]).fma(cv, t.grad[2] * p),
        ];
        for a in 0..3 {
            own[a] = own[a] + f[a];
        }
        let shares = [-f[0], -f[1], -f[2], continuity::rate(mi, t.v_dot_grad), zero()];
        // SAFETY: the row was checked.
        unsafe { I::add_shares(sums, &js, shares) };
    }
    own_sums(&own)
}

/// The fluid–solid sums of the boundary row of solid `s` over the `padded` lanes of `near`
/// (its fluid neighbours within the support, from a gather about s): the scalar loop's
/// fluid–solid terms seen from the solid, each fluid particle f in a lane. Adds each pair's
/// share to f through `sums` (force, density rate, viscous moment) and returns the solid's
/// own.
///
/// A fluid row meets a few solids, a solid some fifty fluid particles: from the solid side
/// the lanes are fuller and the rows five times fewer.
///
/// The lanes' separations are x_s − x_f, the scalar loop's x_f − x_s reversed: the gradient
/// and the velocity difference both change sign, so v_fs · ∇W does not, and every term below
/// is the scalar loop's with the signs worked out (f_fs = −g).
///
/// # Safety
/// As [`fluid_fluid`], with `sums` writing the fluid neighbours and `s`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn solid_fluid<I: Isa>(
    c: &FluidConstants,
    row: &SolidRow,
    hot: &[Hot],
    sound: &[f64],
    s: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> SolidSums {
    check_row::<I>(hot, s, near, padded, sums);
    let artificial = c.neg_beta_h < 0.0;
    assert!(!artificial || sound.len() == hot.len());
    // SAFETY (each): as this function's, the row checked.
    unsafe {
        if artificial {
            solid_fluid_blocks::<I, true>(c, row, hot, sound, near, padded, sums)
        } else {
            solid_fluid_blocks::<I, false>(c, row, hot, sound, near, padded, sums)
        }
    }
}

/// The blocks of [`solid_fluid`], with the artificial viscosity if `ARTIFICIAL`.
///
/// # Safety
/// As [`solid_fluid`], the row checked.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn solid_fluid_blocks<I: Isa, const ARTIFICIAL: bool>(
    c: &FluidConstants,
    row: &SolidRow,
    hot: &[Hot],
    sound: &[f64],
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> SolidSums {
    let artificial = ARTIFICIAL;
    let sp = I::splat;
    let hs = &row.own;
    let vs = [sp(hs.velocity.x), sp(hs.velocity.y), sp(hs.velocity.z)];
    let (ms, prs, vols, rhos) = (sp(hs.mass), sp(hs.p_over_rho2), sp(hs.volume), sp(hs.density));
    let neg_ms = sp(-hs.mass);
    let two_mu = sp(c.two_mu);
    let (neg_beta_h, cs) = (sp(c.neg_beta_h), sp(row.sound));
    let (w, rad) = match row.spin {
        Some((w, r)) => ([sp(w.x), sp(w.y), sp(w.z)], sp(r)),
        None => ([zero(); 3], zero()),
    };
    // Force, density rate, torque and stiffness of the solid, per lane.
    let mut own = [zero::<I::V>(); 8];
    for b in (0..padded).step_by(I::LANES) {
        // Lanes of real pairs (the others are padding: the solid itself at zero distance).
        let real = I::real_lanes(near, b);
        // SAFETY (these calls): b + LANES ≤ padded, and the row was checked.
        let js = unsafe { I::block(near, b) };
        let [vx, vy, vz, mf, prf, volf, rhof, momf] = unsafe { I::neighbour_lines(hot, &js) };
        // t: d = x_s − x_f, ∇ = d dW/dr / r and v_sf = v_s − v_f, all of the scalar loop's
        // reversed; v_sf · ∇ the scalar loop's.
        let t = unsafe { block_pairs::<I>(c, near, b, &vs, &[vx, vy, vz]) };
        let pi = if artificial {
            let cf = unsafe { I::gather(sound, &js) };
            Some(artificial_viscosity::pi(
                neg_beta_h, cf, cs, rhof, rhos, &t.vij, &t.d, t.inv_reg,
            ))
        } else {
            None
        };
        let p = pressure::factor(neg_ms, mf, prf, prs, pi);
        // The fluid's own normalisation 1/M_f (M = 1 without it).
        let scaled_mu_f = morris_viscosity::scaled_two_mu_vol(two_mu, volf, momf);
        let cv = morris_viscosity::boundary_coefficient(scaled_mu_f, vols, t.r_dw, t.inv_reg);
        // g = −f_fs: ∇_s p + (v_sf − ω_s × (x_s − x_f)) c, not fused (the torque below is a
        // difference of nearly parallel products).
        let mut u = t.vij;
        if row.spin.is_some() {
            let spin = solid_spin::surface_velocity(&w, &t.d);
            for a in 0..3 {
                u[a] = u[a] - spin[a];
            }
        }
        let mut g = [
            t.grad[0] * p + u[0] * cv,
            t.grad[1] * p + u[1] * cv,
            t.grad[2] * p + u[2] * cv,
        ];
        if row.spin.is_some() {
            // The torque of the pair force on the surface, (x_f − x_s) R/r × (−f_fs)
            // = −((d R/r) × g), and the spin stiffness; the padding's lanes (r = 0) masked off.
            let torque = solid_spin::torque(&t.d, t.r, rad, &g);
            for a in 0..3 {
                own[4 + a] = own[4 + a] - torque[a].keep(real);
            }
            own[7] = own[7] + solid_spin::stiffness(cv, rad, t.r).keep(real);
        }
        if let Some(rep) = row.repulsion {
            // Central, added after the torque: k (r0 − r)/r (x_f − x_s), minus in g.
            let k = rep.factor(t.r2, t.r);
            for a in 0..3 {
                g[a] = g[a] + t.d[a] * k;
            }
        }
        for a in 0..3 {
            own[a] = own[a] + g[a];
        }
        own[3] = own[3] + continuity::rate(mf, t.v_dot_grad);
        // The fluid's shares: f_fs = −g, m_s v·∇W, (m_s/ρ_s) of its viscous moment.
        let mt = morris_viscosity::boundary_moment(t.r_dw, t.r2, t.inv_reg);
        let shares = [-g[0], -g[1], -g[2], continuity::rate(ms, t.v_dot_grad), vols * mt];
        // SAFETY: the row was checked.
        unsafe { I::add_shares(sums, &js, shares) };
    }
    SolidSums {
        force: DVec3::new(own[0].sum(), own[1].sum(), own[2].sum()),
        density_rate: own[3].sum(),
        torque: DVec3::new(own[4].sum(), own[5].sum(), own[6].sum()),
        stiffness: own[7].sum(),
    }
}

/// W of the block of `near` at `b` for a kernel of value polynomial `form` (see
/// `Kernel::value_polynomial`), zero in the padding's lanes.
///
/// # Safety
/// `b + LANES ≤ padded` of checked lanes.
#[inline(always)]
unsafe fn kernel_values<I: Isa>(form: (f64, f64, f64, u32), near: &NearLanes, b: usize) -> I::V {
    // SAFETY: the caller's contract.
    let r2 = unsafe { I::load(&near.r2, b) };
    value_of(form, r2.sqrt()).keep(I::real_lanes(near, b))
}

/// The Shepard sums (Σ_f m_f W_bf, Σ_f (m_f/ρ_f) W_bf) over the neighbours within the support
/// in the `padded` lanes of `near`, in lanes (the scalar fold's sums to round-off).
///
/// # Safety
/// The CPU must have `I`'s unit; `near` from its gather.
#[inline(always)]
pub(super) unsafe fn shepard_density<I: Isa>(
    form: (f64, f64, f64, u32),
    mass: &[f64],
    density: &[f64],
    near: &NearLanes,
    padded: usize,
) -> glam::DVec2 {
    assert!(density.len() == mass.len());
    check_lanes::<I>(near, padded, mass.len());
    let (mut sm, mut sv) = (zero::<I::V>(), zero::<I::V>());
    for b in (0..padded).step_by(I::LANES) {
        // SAFETY: b + LANES ≤ padded of checked lanes, every index below mass.len().
        let (w, m, rho) = unsafe {
            let js = I::block(near, b);
            (
                kernel_values::<I>(form, near, b),
                I::gather(mass, &js),
                I::gather(density, &js),
            )
        };
        let mw = m * w;
        sm = sm + mw;
        sv = sv + mw / rho;
    }
    glam::DVec2::new(sm.sum(), sv.sum())
}

/// The sums (Σ_f v_f W_wf, Σ_f W_wf) of the wall-velocity extrapolation over the neighbours
/// within the support in the `padded` lanes of `near`, in lanes (the scalar fold's sums to
/// round-off).
///
/// # Safety
/// As [`shepard_density`].
#[inline(always)]
pub(super) unsafe fn shepard_velocity<I: Isa>(
    form: (f64, f64, f64, u32),
    velocity: &[DVec3],
    near: &NearLanes,
    padded: usize,
) -> glam::DVec4 {
    check_lanes::<I>(near, padded, velocity.len());
    let mut sums = [zero::<I::V>(); 4];
    for b in (0..padded).step_by(I::LANES) {
        // SAFETY: as in `shepard_density`.
        let (w, v) = unsafe {
            let js = I::block(near, b);
            (kernel_values::<I>(form, near, b), I::gather_vec3(velocity, &js))
        };
        for a in 0..3 {
            sums[a] = v[a].fma(w, sums[a]);
        }
        sums[3] = sums[3] + w;
    }
    glam::DVec4::new(sums[0].sum(), sums[1].sum(), sums[2].sum(), sums[3].sum())
}

/// The entry points of the rows of this module for one unit `$isa`: functions compiled for its
/// instruction set (`$features`), into which the generic rows and every lane operation are
/// inlined. Each has the safety contract of the row it runs, and the CPU must have `$features`.
macro_rules! unit_rows {
    ($isa:ty, $features:literal) => {
        /// [`vector_rows::fluid_fluid`] in this unit's lanes.
        ///
        /// # Safety
        /// The CPU must have this unit; as [`vector_rows::fluid_fluid`].
        #[target_feature(enable = $features)]
        pub(super) unsafe fn fluid_fluid(
            c: &FluidConstants,
            hot: &[Hot],
            sound: &[f64],
            i: usize,
            near: &NearLanes,
            padded: usize,
            sums: &Sums,
        ) -> (DVec3, f64, f64) {
            // SAFETY: the caller's contract.
            unsafe { vector_rows::fluid_fluid::<$isa>(c, hot, sound, i, near, padded, sums) }
        }

        /// [`vector_rows::fluid_wall`] in this unit's lanes.
        ///
        /// # Safety
        /// The CPU must have this unit; as [`vector_rows::fluid_wall`].
        #[target_feature(enable = $features)]
        #[allow(clippy::too_many_arguments)]
        pub(super) unsafe fn fluid_wall(
            c: &FluidConstants,
            viscous_velocity: &[DVec3],
            scale_i: f64,
            hot: &[Hot],
            sound: &[f64],
            i: usize,
            near: &NearLanes,
            padded: usize,
            sums: &Sums,
        ) -> (DVec3, f64, f64) {
            // SAFETY: the caller's contract.
            unsafe {
                vector_rows::fluid_wall::<$isa>(
                    c,
                    viscous_velocity,
                    scale_i,
                    hot,
                    sound,
                    i,
                    near,
                    padded,
                    sums,
                )
            }
        }

        /// [`vector_rows::solid_fluid`] in this unit's lanes.
        ///
        /// # Safety
        /// The CPU must have this unit; as [`vector_rows::solid_fluid`].
        #[target_feature(enable = $features)]
        #[allow(clippy::too_many_arguments)]
        pub(super) unsafe fn solid_fluid(
            c: &FluidConstants,
            row: &SolidRow,
            hot: &[Hot],
            sound: &[f64],
            s: usize,
            near: &NearLanes,
            padded: usize,
            sums: &Sums,
        ) -> SolidSums {
            // SAFETY: the caller's contract.
            unsafe { vector_rows::solid_fluid::<$isa>(c, row, hot, sound, s, near, padded, sums) }
        }

        /// [`vector_rows::shepard_density`] in this unit's lanes.
        ///
        /// # Safety
        /// The CPU must have this unit; as [`vector_rows::shepard_density`].
        #[target_feature(enable = $features)]
        pub(super) unsafe fn shepard_density(
            form: (f64, f64, f64, u32),
            mass: &[f64],
            density: &[f64],
            near: &NearLanes,
            padded: usize,
        ) -> glam::DVec2 {
            // SAFETY: the caller's contract.
            unsafe { vector_rows::shepard_density::<$isa>(form, mass, density, near, padded) }
        }

        /// [`vector_rows::shepard_velocity`] in this unit's lanes.
        ///
        /// # Safety
        /// The CPU must have this unit; as [`vector_rows::shepard_velocity`].
        #[target_feature(enable = $features)]
        pub(super) unsafe fn shepard_velocity(
            form: (f64, f64, f64, u32),
            velocity: &[DVec3],
            near: &NearLanes,
            padded: usize,
        ) -> glam::DVec4 {
            // SAFETY: the caller's contract.
            unsafe { vector_rows::shepard_velocity::<$isa>(form, velocity, near, padded) }
        }
    };
}
pub(super) use unit_rows;

#[cfg(test)]
mod tests;
