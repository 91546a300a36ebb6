//! The rows of pair sums, written once over any unit ([`Isa`]: the scalar loop is the unit of
//! width one, AVX2 and AVX-512 four and eight doubles): a fluid particle's row of fluid,
//! wall and (without solid rows) solid neighbours, a solid's row of fluid neighbours, and the
//! Shepard sums of the boundary extrapolations. Each block of [`Isa::LANES`] neighbours runs
//! the pair interactions of `interactions.rs`; what stays per unit is the lane type and how
//! it moves data (`scalar.rs`, `avx2.rs`, `avx512.rs`).
//!
//! ```text
//! load    the separations (NearLanes), the neighbours' packed lines (Hot: v, m, p/ρ², m/ρ,
//!         ρ, M) transposed to one register per quantity
//! compute the pair interaction, in lanes
//! store   the neighbours' shares transposed back to their lines (Acc), added in place
//! ```
//!
//! The row's own sums are kept per lane and summed when each kind of neighbour ends; a lane
//! of width one runs on in pair order across the kinds. The vector lanes fuse multiply-adds
//! where the scalar loop rounds twice (`crate::lanes`): each pair's share agrees with the
//! scalar loop's to an ulp or two, the row totals in the last bits. In a wide unit the
//! neighbours come padded to whole blocks with the row's own particle at zero separation,
//! whose terms are all exactly zero (its velocity difference, gradient and r dW/dr vanish);
//! the padding's lanes are masked off where a term divides by r. Density diffusion and
//! artificial viscosity are compiled out of the blocks when off (`DIFFUSION`, `ARTIFICIAL`).

use std::ops::Range;

use floc_core::DVec3;

use super::interactions::{self, Coefficients, Particle};
use super::per_particle::{Hot, PerParticle};
use super::sums::Sums;
use super::unit::{Isa, NearLanes};
use crate::eos::tait_sound_speed;
use crate::kernel::{value_of, Kernel};
use crate::lanes::{zero, Lane};
use crate::pairs::SphPairs;
use crate::params::{SphInput, SphParams};
use crate::terms::repulsion::SolidRepulsion;
use crate::terms::{density_diffusion, Pair};

/// What the pair loops read: the kernel, the parameters, the particles, their pairs and
/// per-particle factors.
pub(super) struct PairLoop<'a, K> {
    pub(super) kernel: &'a K,
    pub(super) params: &'a SphParams,
    pub(super) input: &'a SphInput<'a>,
    pub(super) pairs: &'a SphPairs,
    pub(super) per: &'a PerParticle,
    /// The value polynomial of the kernel when the solid rows extrapolate their solids'
    /// densities (see [`crate::rates_solid_pass`]).
    pub(super) solid_density: Option<(f64, f64, f64, u32)>,
}

/// The constants of the pair terms.
#[derive(Clone, Copy, Debug)]
pub(super) struct FluidConstants {
    /// Support h, m.
    pub h: f64,
    /// dW/dr / r = c (1 − r/h)^k: (c in 1/m⁵, 1/h in 1/m, k), see
    /// `Kernel::derivative_over_r_polynomial` (zero for a kernel without it).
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
    /// The constants of `kernel` and `params` in unit `I`.
    pub(super) fn of<K: Kernel, I: Isa>(kernel: &K, params: &SphParams) -> FluidConstants {
        let h = kernel.support();
        FluidConstants {
            h,
            kernel: kernel.derivative_over_r_polynomial().unwrap_or_default(),
            eps_h2: I::eps_h2(h),
            two_mu: 2.0 * params.viscosity,
            diffusion: density_diffusion::coefficient(params.density_diffusion, params.sound_speed, h),
            neg_beta_h: -(params.beta * h),
        }
    }
}

/// A row particle's own sums over its neighbours, per lane: force x, y, z (N), density rate
/// (kg/(m³·s)), viscous moment.
type Own<V> = [V; 5];

/// The sums of a row particle's lanes: force (N), density rate (kg/(m³·s)), viscous moment.
type RowSums = (DVec3, f64, f64);

/// [`RowSums`] of the lanes `own`.
#[inline(always)]
fn own_sums<L: Lane>(own: &Own<L>) -> RowSums {
    (
        DVec3::new(own[0].sum(), own[1].sum(), own[2].sum()),
        own[3].sum(),
        own[4].sum(),
    )
}

/// Ends one kind of neighbour (fluid, walls, solids) of a row: a wide unit sums its lanes
/// `own` into the kinds before (`before`, `None` for the first) and starts them again from
/// zero; a lane of width one has nothing to sum and runs on, the one running sum in pair
/// order across the kinds that the scalar loop has always added.
#[inline(always)]
fn end_kind<I: Isa>(own: &mut Own<I::V>, before: Option<RowSums>) -> Option<RowSums> {
    if I::LANES == 1 {
        return before;
    }
    let (f, d, m) = own_sums(own);
    *own = [zero(); 5];
    Some(match before {
        None => (f, d, m),
        Some((f0, d0, m0)) => (f0 + f, d0 + d, m0 + m),
    })
}

/// The solids of a fluid row, from the fluid's side: the radii and angular velocities of
/// the particles (`None`: non-rotating points) and the repulsion.
type FluidRowSolids<'a> = (Option<(&'a [f64], &'a [DVec3])>, Option<SolidRepulsion>);

/// A solid's row: the solid, its line in lanes (at the density its row extrapolates, see
/// `rates_solid_pass`), its spin (ω_s in rad/s, R_s in m; `None` for a non-rotating point)
/// and the repulsion, if on.
struct SolidRow<V> {
    particle: usize,
    line: Particle<V>,
    spin: Option<(DVec3, f64)>,
    repulsion: Option<SolidRepulsion>,
}

/// What the blocks of every row read: the kernel, the constants of the terms (and in lanes
/// the interactions' coefficients), the particles' lines and sound speeds (read with
/// artificial viscosity only), and where the shares go.
struct Rows<'a, K, I: Isa> {
    kernel: &'a K,
    c: FluidConstants,
    k: Coefficients<I::V>,
    hot: &'a [Hot],
    sound: &'a [f64],
    sums: &'a Sums,
}

impl<'a, K: Kernel, I: Isa> Rows<'a, K, I> {
    /// The rows of `lp` in unit `I`, adding into `sums`, which must cover every particle.
    #[inline(always)]
    fn new(lp: &PairLoop<'a, K>, sums: &'a Sums) -> Self {
        let c = FluidConstants::of::<K, I>(lp.kernel, lp.params);
        let (hot, sound) = (&lp.per.hot[..], &lp.per.sound[..]);
        assert!(sums.n == hot.len() && (!c.artificial() || sound.len() == hot.len()));
        let s = I::splat;
        let k = Coefficients {
            two_mu: s(c.two_mu),
            diffusion: s(c.diffusion),
            neg_beta_h: s(c.neg_beta_h),
        };
        Rows {
            kernel: lp.kernel,
            c,
            k,
            hot,
            sound,
            sums,
        }
    }

    /// Particle `i`'s line and sound speed in every lane: the row's own particle.
    #[inline(always)]
    fn particle(&self, i: usize) -> Particle<I::V> {
        let sound = if self.c.artificial() { self.sound[i] } else { 0.0 };
        in_lanes::<I>(&self.hot[i], sound)
    }

    /// Checks what the blocks rely on: `padded` lanes of `near` from its gather about
    /// particle `i`, every index below the particle count.
    #[inline(always)]
    fn check(&self, i: usize, near: &NearLanes, padded: usize) {
        assert!(i < self.hot.len());
        check_lanes::<I>(near, padded, self.hot.len());
    }

    /// The neighbours `js` as the interactions read them, with their sound speeds if
    /// `ARTIFICIAL`.
    ///
    /// # Safety
    /// `js` a block of a checked row.
    #[inline(always)]
    unsafe fn neighbours<const ARTIFICIAL: bool>(&self, js: &I::Block) -> Particle<I::V> {
        // SAFETY: the caller's contract.
        unsafe {
            let c = if ARTIFICIAL {
                I::gather(self.sound, js)
            } else {
                zero()
            };
            Particle::of_line(I::neighbour_lines(self.hot, js), c)
        }
    }

    /// The [`Pair`] of the block of `near` at `b` between particles moving at `vi` and `vj`,
    /// its separation taken as it is or, if `reversed`, negated (exactly).
    ///
    /// # Safety
    /// `b + LANES ≤ padded` of a checked row.
    #[inline(always)]
    unsafe fn pair(
        &self,
        near: &NearLanes,
        b: usize,
        reversed: bool,
        vi: &[I::V; 3],
        vj: &[I::V; 3],
    ) -> Pair<I::V> {
        // SAFETY: the caller's contract.
        let (d, r2) = unsafe {
            let d = [I::load(&near.dx, b), I::load(&near.dy, b), I::load(&near.dz, b)];
            (
                if reversed { [-d[0], -d[1], -d[2]] } else { d },
                I::load(&near.r2, b),
            )
        };
        let r = r2.sqrt();
        let f = I::derivative_over_r(self.kernel, self.c.kernel, self.c.h, r);
        Pair::new(d, r2, r, f, vi, vj, I::splat(self.c.eps_h2))
    }

    /// The fluid–fluid blocks of the row of `me` over the `padded` lanes of `near`, with the
    /// density diffusion if `DIFFUSION` and the artificial viscosity if `ARTIFICIAL`: each
    /// pair's share added to the neighbour through `sums`, me's own to `own`.
    ///
    /// # Safety
    /// The CPU must have `I`'s unit; `near` checked; no other thread writing the particles
    /// of the row (see `Sums`).
    #[inline(always)]
    unsafe fn fluid_fluid<const DIFFUSION: bool, const ARTIFICIAL: bool>(
        &self,
        me: &Particle<I::V>,
        near: &NearLanes,
        padded: usize,
        own: &mut Own<I::V>,
    ) {
        for b in (0..padded).step_by(I::LANES) {
            // SAFETY (these calls): b + LANES ≤ padded of a checked row.
            let js = unsafe { I::block(near, b) };
            let j = unsafe { self.neighbours::<ARTIFICIAL>(&js) };
            let t = unsafe { self.pair(near, b, false, &me.velocity, &j.velocity) };
            let s = interactions::fluid_fluid::<_, DIFFUSION, ARTIFICIAL>(&self.k, &t, me, &j);
            let f = s.force;
            for a in 0..3 {
                own[a] = own[a] + f[a];
            }
            own[3] = own[3] + s.rate_a;
            own[4] = j.volume.fma(s.moment, own[4]);
            let shares = [-f[0], -f[1], -f[2], s.rate_b, me.volume * s.moment];
            unsafe { I::add_shares(self.sums, &js, shares) };
        }
    }

    /// The fluid–wall blocks of the row of `me`, with the walls' velocities
    /// `viscous_velocity` in the viscous term: as [`fluid_fluid`](Self::fluid_fluid), the
    /// walls taking force and density rate.
    ///
    /// # Safety
    /// As [`fluid_fluid`](Self::fluid_fluid); `viscous_velocity` with an entry per particle.
    #[inline(always)]
    unsafe fn fluid_wall<const ARTIFICIAL: bool>(
        &self,
        viscous_velocity: &[DVec3],
        me: &Particle<I::V>,
        near: &NearLanes,
        padded: usize,
        own: &mut Own<I::V>,
    ) {
        for b in (0..padded).step_by(I::LANES) {
            // SAFETY (these calls): b + LANES ≤ padded of a checked row.
            let js = unsafe { I::block(near, b) };
            let w = unsafe { self.neighbours::<ARTIFICIAL>(&js) };
            let t = unsafe { self.pair(near, b, false, &me.velocity, &w.velocity) };
            let vw = unsafe { I::gather_vec3(viscous_velocity, &js) };
            let s = interactions::fluid_wall::<_, ARTIFICIAL>(&self.k, &t, me, &w, &vw);
            let f = s.force;
            for a in 0..3 {
                own[a] = own[a] + f[a];
            }
            own[3] = own[3] + s.rate_a;
            own[4] = own[4] + w.volume * s.moment;
            unsafe { I::add_shares(self.sums, &js, [-f[0], -f[1], -f[2], s.rate_b, zero()]) };
        }
    }

    /// The fluid–solid blocks of the row of fluid particle `me`, from its side (a unit
    /// without [`Isa::SOLID_ROWS`]): as [`fluid_wall`](Self::fluid_wall), the solids taking
    /// force, density rate and, rotating, torque and spin stiffness.
    ///
    /// # Safety
    /// As [`fluid_fluid`](Self::fluid_fluid); the spins' arrays with an entry per particle.
    #[inline(always)]
    unsafe fn fluid_solid<const ARTIFICIAL: bool>(
        &self,
        (spins, repulsion): FluidRowSolids,
        me: &Particle<I::V>,
        near: &NearLanes,
        padded: usize,
        own: &mut Own<I::V>,
    ) {
        for b in (0..padded).step_by(I::LANES) {
            // SAFETY (these calls): b + LANES ≤ padded of a checked row.
            let js = unsafe { I::block(near, b) };
            let s = unsafe { self.neighbours::<ARTIFICIAL>(&js) };
            let t = unsafe { self.pair(near, b, false, &me.velocity, &s.velocity) };
            let spin = match spins {
                Some((radius, omega)) => unsafe {
                    Some((I::gather_vec3(omega, &js), I::gather(radius, &js)))
                },
                None => None,
            };
            let spin_of = spin.as_ref().map(|(omega, radius)| (omega, *radius));
            let r = interactions::fluid_solid::<_, ARTIFICIAL>(&self.k, &t, me, &s, spin_of, repulsion);
            let f = r.force;
            if spin.is_some() {
                unsafe { I::add_spin_shares(self.sums, &js, r.torque, r.stiffness) };
            }
            for a in 0..3 {
                own[a] = own[a] + f[a];
            }
            own[3] = own[3] + r.rate_a;
            own[4] = own[4] + s.volume * r.moment;
            unsafe { I::add_shares(self.sums, &js, [-f[0], -f[1], -f[2], r.rate_b, zero()]) };
        }
    }

    /// The blocks of the row of `solid` over its fluid neighbours in the `padded` lanes of
    /// `near`, with the artificial viscosity if `ARTIFICIAL`: the fluid row's fluid–solid
    /// interaction seen from the solid, each fluid particle in a lane, its share added to it
    /// through `sums` (force, density rate, viscous moment) and the solid's own sums to the
    /// solid.
    ///
    /// A fluid row meets a few solids, a solid some fifty fluid particles: from the solid
    /// side the lanes are fuller and the rows five times fewer. The lanes' separations are
    /// x_s − x_f; the interaction takes the pair from the fluid's side, x_f − x_s and
    /// v_f − v_s, each an exact negation, so that it gives the fluid row's shares bit for bit.
    ///
    /// # Safety
    /// As [`fluid_fluid`](Self::fluid_fluid).
    #[inline(always)]
    unsafe fn solid_fluid<const ARTIFICIAL: bool>(
        &self,
        solid: &SolidRow<I::V>,
        near: &NearLanes,
        padded: usize,
    ) {
        let (me, repulsion) = (&solid.line, solid.repulsion);
        let spin = spin_in_lanes::<I>(solid.spin);
        let spin_of = spin.as_ref().map(|(omega, radius)| (omega, *radius));
        // Force, density rate, torque and stiffness of the solid, per lane.
        let mut own = [zero::<I::V>(); 8];
        for b in (0..padded).step_by(I::LANES) {
            // Lanes of real pairs (the others are padding: the solid itself at zero distance).
            let real = I::real_lanes(near, b);
            // SAFETY (these calls): b + LANES ≤ padded of a checked row.
            let js = unsafe { I::block(near, b) };
            let f = unsafe { self.neighbours::<ARTIFICIAL>(&js) };
            let t = unsafe { self.pair(near, b, true, &f.velocity, &me.velocity) };
            let r = interactions::fluid_solid::<_, ARTIFICIAL>(&self.k, &t, &f, me, spin_of, repulsion);
            let force = r.force;
            if spin.is_some() {
                // The padding's lanes (r = 0) masked off.
                for a in 0..3 {
                    own[4 + a] = own[4 + a] + r.torque[a].keep(real);
                }
                own[7] = own[7] + r.stiffness.keep(real);
            }
            for a in 0..3 {
                own[a] = own[a] - force[a];
            }
            own[3] = own[3] + r.rate_b;
            let shares = [force[0], force[1], force[2], r.rate_a, me.volume * r.moment];
            unsafe { I::add_shares(self.sums, &js, shares) };
        }
        let force = DVec3::new(own[0].sum(), own[1].sum(), own[2].sum());
        self.sums.add(solid.particle, force, own[3].sum(), 0.0);
        if spin.is_some() {
            let torque = DVec3::new(own[4].sum(), own[5].sum(), own[6].sum());
            self.sums.add_spin(solid.particle, torque, own[7].sum());
        }
    }
}

/// The line `h` and the sound speed `sound` in every lane (no closure: see
/// `interactions.rs`).
#[inline(always)]
fn in_lanes<I: Isa>(h: &Hot, sound: f64) -> Particle<I::V> {
    let s = I::splat;
    Particle {
        velocity: [s(h.velocity.x), s(h.velocity.y), s(h.velocity.z)],
        mass: s(h.mass),
        p_over_rho2: s(h.p_over_rho2),
        volume: s(h.volume),
        density: s(h.density),
        viscous_moment: s(h.viscous_moment),
        sound: s(sound),
    }
}

/// A solid's spin (ω in rad/s, R in m) in every lane.
#[inline(always)]
fn spin_in_lanes<I: Isa>(spin: Option<(DVec3, f64)>) -> Option<([I::V; 3], I::V)> {
    let (w, r) = spin?;
    Some(([I::splat(w.x), I::splat(w.y), I::splat(w.z)], I::splat(r)))
}

impl FluidConstants {
    /// Whether the artificial viscosity is on.
    #[inline(always)]
    fn artificial(&self) -> bool {
        self.neg_beta_h < 0.0
    }
}

/// Checks that the first `padded` lanes of `near` come from its last gather (which sized
/// every array for them) and that their indices, which that gather checked, are below `n`:
/// in O(1), rather than scanning the indices again.
#[inline(always)]
fn check_lanes<I: Isa>(near: &NearLanes, padded: usize, n: usize) {
    assert!(padded.is_multiple_of(I::LANES) && padded <= near.padded && near.below <= n);
    assert!(padded <= near.j.len() && padded <= near.r2.len());
}

/// The fluid rows `rows` into `sums`: each fluid particle's fluid neighbours, then its walls,
/// then (in a unit without [`Isa::SOLID_ROWS`]) its solids, and its own sums.
///
/// # Safety
/// The CPU must have `I`'s unit; `sums` must point at an accumulator per particle that no
/// other thread writes at the particles of these rows (see `Sums`).
#[inline(always)]
pub(super) unsafe fn fluid_rows<K: Kernel, I: Isa>(
    lp: &PairLoop<K>,
    rows: Range<usize>,
    sums: &Sums,
    near: &mut NearLanes,
) {
    let (input, pairs) = (lp.input, lp.pairs);
    assert!(
        I::LANES == 1 || lp.kernel.derivative_over_r_polynomial().is_some(),
        "the lanes run polynomial kernels only"
    );
    let r = Rows::<K, I>::new(lp, sums);
    let (vv, solids) = (input.viscous_velocity, (input.solid_spin, lp.params.repulsion));
    let n = r.hot.len();
    assert!(vv.len() == n);
    assert!(
        I::SOLID_ROWS
            || solids
                .0
                .is_none_or(|(radius, omega)| radius.len() == n && omega.len() == n)
    );
    let (artificial, diffusion) = (r.c.artificial(), r.c.diffusion > 0.0);
    let (b, x, h2) = (input.sim_box, &lp.per.position[..], r.c.h * r.c.h);
    for row in rows {
        let i = pairs.row_particle[row] as usize;
        let me = r.particle(i);
        let mut own = [zero(); 5];
        // SAFETY (each kind): the caller's CPU has the unit and `sums` covers every particle;
        // each kind runs on the neighbours its gather has just found, checked.
        unsafe {
            let padded = I::find_near(near, b, h2, x, i, pairs.fluid.of(row));
            r.check(i, near, padded);
            match (diffusion, artificial) {
                (false, false) => r.fluid_fluid::<false, false>(&me, near, padded, &mut own),
                (true, false) => r.fluid_fluid::<true, false>(&me, near, padded, &mut own),
                (false, true) => r.fluid_fluid::<false, true>(&me, near, padded, &mut own),
                (true, true) => r.fluid_fluid::<true, true>(&me, near, padded, &mut own),
            }
        }
        let mut kinds = end_kind::<I>(&mut own, None);
        // Most fluid rows have no wall neighbour: skip the set-up.
        let walls = pairs.walls.of(row);
        if !walls.is_empty() {
            unsafe {
                let padded = I::find_near(near, b, h2, x, i, walls);
                r.check(i, near, padded);
                match artificial {
                    false => r.fluid_wall::<false>(vv, &me, near, padded, &mut own),
                    true => r.fluid_wall::<true>(vv, &me, near, padded, &mut own),
                }
            }
            kinds = end_kind::<I>(&mut own, kinds);
        }
        let solid_neighbours = pairs.solids.of(row);
        if !I::SOLID_ROWS && !solid_neighbours.is_empty() {
            unsafe {
                let padded = I::find_near(near, b, h2, x, i, solid_neighbours);
                r.check(i, near, padded);
                match artificial {
                    false => r.fluid_solid::<false>(solids, &me, near, padded, &mut own),
                    true => r.fluid_solid::<true>(solids, &me, near, padded, &mut own),
                }
            }
            kinds = end_kind::<I>(&mut own, kinds);
        }
        let (f, d, m) = match kinds {
            Some(kinds) => kinds,
            None => own_sums(&own),
        };
        sums.add(i, f, d, m);
    }
}

/// The solid rows `rows` of [`SphPairs::solid_rows`] into `sums` (in a unit with
/// [`Isa::SOLID_ROWS`]): each solid's fluid neighbours, from the solid's side, and (with
/// `lp.solid_density`) its density extrapolated from them, noted in `densities`.
///
/// # Safety
/// As [`fluid_rows`].
#[inline(always)]
pub(super) unsafe fn solid_rows<K: Kernel, I: Isa>(
    lp: &PairLoop<K>,
    rows: Range<usize>,
    sums: &Sums,
    near: &mut NearLanes,
    densities: &mut Vec<(u32, f64)>,
) {
    let (params, input, pairs) = (lp.params, lp.input, lp.pairs);
    assert!(
        lp.kernel.derivative_over_r_polynomial().is_some(),
        "the lanes run polynomial kernels only"
    );
    let r = Rows::<K, I>::new(lp, sums);
    let artificial = r.c.artificial();
    let (b, x, h2) = (input.sim_box, &lp.per.position[..], r.c.h * r.c.h);
    for &row in &pairs.solid_rows[rows] {
        let row = row as usize;
        let s = pairs.boundary_particle[row] as usize;
        // SAFETY: the caller's CPU has the unit and `sums` covers every particle; the row
        // runs on the neighbours its gather has just found, checked.
        unsafe {
            let padded = I::find_near(near, b, h2, x, s, pairs.boundary_fluid.of(row));
            r.check(s, near, padded);
            // Not a closure, which would be compiled without the unit (see `interactions.rs`).
            #[allow(clippy::manual_map)]
            let sum = match lp.solid_density {
                Some(form) => Some(shepard_density::<I>(
                    form,
                    input.mass,
                    input.density,
                    near,
                    padded,
                )),
                None => None,
            };
            let own = solid_factors(params, input, lp.per, s, sum, densities);
            let sound = match params.beta > 0.0 {
                true => tait_sound_speed(own.density, params.rest_density, params.sound_speed),
                false => 0.0,
            };
            let solid = SolidRow {
                particle: s,
                line: in_lanes::<I>(&own, sound),
                spin: input.solid_spin.map(|(radius, omega)| (omega[s], radius[s])),
                repulsion: params.repulsion,
            };
            match artificial {
                false => r.solid_fluid::<false>(&solid, near, padded),
                true => r.solid_fluid::<true>(&solid, near, padded),
            }
        }
    }
}

/// The factors of solid `s` in its row: at the density of its Shepard sums `sum` (those of
/// `density_sums`: Σ m_f W, Σ (m_f/ρ_f) W; ρ0 without a fluid neighbour within the support),
/// noted in `densities`, or without sums as they are.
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

/// The rows compiled for one unit (by [`unit_rows!`]): the entry points, into which the rows
/// of this module and every lane operation are inlined.
///
/// # Safety
/// Each method has the safety contract of the row it runs, and the CPU must have the unit.
pub(super) unsafe trait UnitRows: Isa {
    /// [`fluid_rows`] in this unit, with its safety contract.
    unsafe fn fluid_rows<K: Kernel>(lp: &PairLoop<K>, rows: Range<usize>, sums: &Sums, near: &mut NearLanes);
    /// [`solid_rows`] in this unit, with its safety contract.
    unsafe fn solid_rows<K: Kernel>(
        lp: &PairLoop<K>,
        rows: Range<usize>,
        sums: &Sums,
        near: &mut NearLanes,
        densities: &mut Vec<(u32, f64)>,
    );
    /// [`shepard_density`] in this unit, with its safety contract.
    unsafe fn shepard_density(
        form: (f64, f64, f64, u32),
        mass: &[f64],
        density: &[f64],
        near: &NearLanes,
        padded: usize,
    ) -> glam::DVec2;
    /// [`shepard_velocity`] in this unit, with its safety contract.
    unsafe fn shepard_velocity(
        form: (f64, f64, f64, u32),
        velocity: &[DVec3],
        near: &NearLanes,
        padded: usize,
    ) -> glam::DVec4;
}

/// [`UnitRows`] of the unit `$isa`, each entry with the attributes `$compiled` (the unit's
/// `target_feature`, or `inline` for the scalar loop).
macro_rules! unit_rows {
    ($isa:ty, $(#[$compiled:meta])*) => {
        // SAFETY: each entry runs its row, with the row's contract.
        unsafe impl super::rows::UnitRows for $isa {
            $(#[$compiled])*
            unsafe fn fluid_rows<K: crate::kernel::Kernel>(
                lp: &super::rows::PairLoop<K>,
                rows: std::ops::Range<usize>,
                sums: &super::sums::Sums,
                near: &mut super::unit::NearLanes,
            ) {
                // SAFETY: the caller's contract.
                unsafe { super::rows::fluid_rows::<K, Self>(lp, rows, sums, near) }
            }

            $(#[$compiled])*
            unsafe fn solid_rows<K: crate::kernel::Kernel>(
                lp: &super::rows::PairLoop<K>,
                rows: std::ops::Range<usize>,
                sums: &super::sums::Sums,
                near: &mut super::unit::NearLanes,
                densities: &mut Vec<(u32, f64)>,
            ) {
                // SAFETY: the caller's contract.
                unsafe { super::rows::solid_rows::<K, Self>(lp, rows, sums, near, densities) }
            }

            $(#[$compiled])*
            unsafe fn shepard_density(
                form: (f64, f64, f64, u32),
                mass: &[f64],
                density: &[f64],
                near: &super::unit::NearLanes,
                padded: usize,
            ) -> glam::DVec2 {
                // SAFETY: the caller's contract.
                unsafe { super::rows::shepard_density::<Self>(form, mass, density, near, padded) }
            }

            $(#[$compiled])*
            unsafe fn shepard_velocity(
                form: (f64, f64, f64, u32),
                velocity: &[floc_core::DVec3],
                near: &super::unit::NearLanes,
                padded: usize,
            ) -> glam::DVec4 {
                // SAFETY: the caller's contract.
                unsafe { super::rows::shepard_velocity::<Self>(form, velocity, near, padded) }
            }
        }
    };
}
pub(super) use unit_rows;

#[cfg(test)]
mod tests;
