//! The pair terms of [`super::accumulate_rows`] four neighbours at a time, in AVX2 registers,
//! for x86-64 CPUs with AVX2 and FMA but without AVX-512F (AMD Zen 1–3 among them; found at
//! run time, see [`floc_core::simd::avx2_enabled`]): fluid–fluid, fluid–wall, and fluid–solid
//! from the solid side. They are the terms of the AVX-512 lanes ([`super::avx512`], whose
//! module documentation gives them), in half as many lanes: the scalar loop is most of a
//! fluid step's time.
//!
//! Per block of four neighbours:
//!
//! ```text
//! load    their positions, padded to 32 bytes (4 × 4 transpose), and their packed lines
//!         (super::Hot, two 4 × 4 transposes: v, m | p/ρ², m/ρ, ρ, M)
//! compute the pair terms, in lanes
//! store   the neighbours' shares (force, density rate) transposed back and added in place;
//!         their moments one at a time
//! ```
//!
//! The neighbours within the support come in the structure of arrays of the AVX-512 lanes
//! ([`NearLanes`]), padded to whole blocks of four with the row's own particle at zero
//! separation, whose terms are all exactly zero. AVX2 has no compress: the lanes within the
//! support move to the front by a permutation looked up from their 4-bit mask.

use std::arch::x86_64::*;

use floc_core::simd::{COMPRESS_4_F64, COMPRESS_4_U32};
use floc_core::{DVec3, SimBox};

use super::avx512::{FluidConstants, NearLanes, Positions, SolidRow, SolidSums};
use super::{Hot, Sums};

/// Neighbours per block.
const LANES: usize = 4;

/// Transposes four rows of four doubles: out[c] lane r = rows[r] lane c.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn transpose(r: [__m256d; 4]) -> [__m256d; 4] {
    // unpacklo(a, b) = (a0, b0, a2, b2), unpackhi = (a1, b1, a3, b3).
    let (t0, t1) = (_mm256_unpacklo_pd(r[0], r[1]), _mm256_unpackhi_pd(r[0], r[1]));
    let (t2, t3) = (_mm256_unpacklo_pd(r[2], r[3]), _mm256_unpackhi_pd(r[2], r[3]));
    // 0x20 joins the low 128-bit halves, 0x31 the high ones.
    [
        _mm256_permute2f128_pd::<0x20>(t0, t2),
        _mm256_permute2f128_pd::<0x20>(t1, t3),
        _mm256_permute2f128_pd::<0x31>(t0, t2),
        _mm256_permute2f128_pd::<0x31>(t1, t3),
    ]
}

/// The positions of the four particles `js`, one register per axis: padded ones by aligned
/// loads, packed ones by loads of three lanes.
///
/// # Safety
/// The CPU must have AVX2; `base` must be the [`Positions::base`] of more particles than
/// every index of `js`.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn load_positions<P: Positions + ?Sized>(
    base: *const f64,
    js: &[u32; LANES],
) -> (__m256d, __m256d, __m256d) {
    let three = _mm256_setr_epi64x(-1, -1, -1, 0);
    // SAFETY: each load reads one position: padded, 32 bytes at a 32-byte boundary; packed,
    // its three doubles (the fourth lane is masked off and reads nothing).
    let rows = std::array::from_fn(|l| unsafe {
        if P::PADDED {
            _mm256_load_pd(base.add(4 * js[l] as usize))
        } else {
            _mm256_maskload_pd(base.add(3 * js[l] as usize), three)
        }
    });
    let [x, y, z, _] = transpose(rows);
    (x, y, z)
}

/// What [`NearLanes::gather_avx2`] measures the neighbours of one row against.
struct RowOrigin {
    /// The row particle's position, one axis a register.
    x: [__m256d; 3],
    /// Per axis the length L (m) and 1/L of a periodic one, zeros for one that is not.
    period: [(__m256d, __m256d); 3],
    /// Whether y is periodic (in wall scenes it is not, and its no-op fold is skipped).
    periodic_y: bool,
    h2: __m256d,
    /// The particle count, in each lane.
    count: __m128i,
}

impl NearLanes {
    /// [`NearLanes::gather`] in AVX2 lanes, padded to whole blocks of four.
    ///
    /// The minimum image is d − L round(d/L): for separations of wrapped positions, |d| < L,
    /// it folds by ±L exactly where the scalar fold does (the same single rounding of
    /// d ∓ L), but within an ulp of |d| = L/2, beyond the support (the pair list refuses a
    /// reach of half a period), where both images lie outside it alike.
    ///
    /// # Safety
    /// The CPU must have AVX2 and POPCNT.
    #[target_feature(enable = "avx2,fma,popcnt")]
    pub(super) unsafe fn gather_avx2<P: Positions + ?Sized>(
        &mut self,
        b: &SimBox,
        h2: f64,
        x: &P,
        i: usize,
        js: &[u32],
    ) -> usize {
        let n = x.count();
        assert!(i < n && n < i32::MAX as usize / 4);
        // Whole vectors are stored past the count.
        let need = js.len() + 2 * LANES;
        if self.j.len() < need {
            for v in [&mut self.dx, &mut self.dy, &mut self.dz, &mut self.r2] {
                v.resize(need, 0.0);
            }
            self.j.resize(need, 0);
        }
        let splat = _mm256_set1_pd;
        let xi = x.at(i);
        let l = b.lengths();
        let period = |a: usize, l: f64| {
            if b.periodic[a] {
                (splat(l), splat(1.0 / l))
            } else {
                (splat(0.0), splat(0.0))
            }
        };
        let origin = RowOrigin {
            x: [splat(xi.x), splat(xi.y), splat(xi.z)],
            period: [period(0, l.x), period(1, l.y), period(2, l.z)],
            periodic_y: b.periodic[1],
            h2: splat(h2),
            count: _mm_set1_epi32(n as i32),
        };
        let base = x.base();
        let full = js.len() - js.len() % LANES;
        let mut k = 0;
        for c in (0..full).step_by(LANES) {
            let block: &[u32; LANES] = js[c..c + LANES].try_into().expect("a block of LANES indices");
            // SAFETY: as this function's; k + 4 ≤ need.
            k = unsafe { self.gather_block::<P>(&origin, base, block, 0xF, k) };
        }
        if full < js.len() {
            // The lanes past the list read particle i.
            let block: [u32; LANES] = std::array::from_fn(|l| js.get(full + l).copied().unwrap_or(i as u32));
            // SAFETY: as above.
            k = unsafe { self.gather_block::<P>(&origin, base, &block, (1 << (js.len() - full)) - 1, k) };
        }
        // The padding: whole vectors from the count, of which the lanes to the next block
        // boundary count.
        let zero = _mm256_setzero_pd();
        // SAFETY: k + 4 ≤ need for each array.
        unsafe {
            _mm_storeu_si128(
                self.j.as_mut_ptr().add(k) as *mut __m128i,
                _mm_set1_epi32(i as i32),
            );
            for v in [&mut self.dx, &mut self.dy, &mut self.dz, &mut self.r2] {
                _mm256_storeu_pd(v.as_mut_ptr().add(k), zero);
            }
        }
        self.count = k;
        let padded = k.div_ceil(LANES) * LANES;
        // Every block's indices were checked against n, and the padding is i < n.
        (self.padded, self.below) = (padded, n);
        padded
    }

    /// One block of [`gather_avx2`](Self::gather_avx2): the neighbours `block` (the lanes of
    /// `valid` real), the ones within the support written from `k` on; returns the next `k`.
    ///
    /// # Safety
    /// As [`gather_avx2`](Self::gather_avx2), with k + 4 within every array.
    #[inline]
    #[target_feature(enable = "avx2,fma,popcnt")]
    unsafe fn gather_block<P: Positions + ?Sized>(
        &mut self,
        origin: &RowOrigin,
        base: *const f64,
        block: &[u32; LANES],
        valid: i32,
        k: usize,
    ) -> usize {
        // SAFETY: a block is four indices.
        let idx = unsafe { _mm_loadu_si128(block.as_ptr() as *const __m128i) };
        // Every index below n, checked four at a time (n < 2³¹, so signed compares do).
        assert!(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(origin.count, idx))) == 0xF);
        // SAFETY: every index of the block is below x.count() (asserted).
        let (gx, gy, gz) = unsafe { load_positions::<P>(base, block) };
        let fold = |d: __m256d, (l, inv_l): (__m256d, __m256d)| {
            let n =
                _mm256_round_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(_mm256_mul_pd(d, inv_l));
            _mm256_fnmadd_pd(n, l, d)
        };
        let dx = fold(_mm256_sub_pd(origin.x[0], gx), origin.period[0]);
        let dy = _mm256_sub_pd(origin.x[1], gy);
        let dy = if origin.periodic_y {
            fold(dy, origin.period[1])
        } else {
            dy
        };
        let dz = fold(_mm256_sub_pd(origin.x[2], gz), origin.period[2]);
        let r2 = _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
        let inside = (_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, origin.h2)) & valid) as usize;
        // SAFETY: the tables have 16 rows of 8 indices; k + 4 ≤ the length of every array.
        unsafe {
            let perm = _mm256_loadu_si256(COMPRESS_4_F64[inside].as_ptr() as *const __m256i);
            let compress = |v: __m256d| _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(v), perm));
            _mm256_storeu_pd(self.dx.as_mut_ptr().add(k), compress(dx));
            _mm256_storeu_pd(self.dy.as_mut_ptr().add(k), compress(dy));
            _mm256_storeu_pd(self.dz.as_mut_ptr().add(k), compress(dz));
            _mm256_storeu_pd(self.r2.as_mut_ptr().add(k), compress(r2));
            let perm = _mm256_loadu_si256(COMPRESS_4_U32[inside].as_ptr() as *const __m256i);
            _mm_storeu_si128(
                self.j.as_mut_ptr().add(k) as *mut __m128i,
                _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castsi128_si256(idx), perm)),
            );
        }
        k + inside.count_ones() as usize
    }
}

/// −x, by flipping the sign bit.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn negate(x: __m256d) -> __m256d {
    _mm256_xor_pd(x, _mm256_set1_pd(-0.0))
}

/// The sum of the four lanes.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn lane_sum(v: __m256d) -> f64 {
    let pair = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd::<1>(v));
    _mm_cvtsd_f64(_mm_add_sd(pair, _mm_unpackhi_pd(pair, pair)))
}

/// The neighbours of the block of `near` at `b`, as indices.
///
/// # Safety
/// `b + 4` must not exceed the length of `near.j`.
#[inline(always)]
unsafe fn block_indices(near: &NearLanes, b: usize) -> [usize; LANES] {
    // SAFETY: the caller's contract.
    std::array::from_fn(|l| unsafe { *near.j.get_unchecked(b + l) } as usize)
}

/// The packed lines of the neighbours `js`, transposed to one register per quantity of
/// [`Hot`] (v_x, v_y, v_z, m, p/ρ², m/ρ, ρ, M).
///
/// # Safety
/// The CPU must have AVX2; every index of `js` must be below `hot.len()`.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn neighbour_lines(hot: &[Hot], js: &[usize; LANES]) -> [__m256d; 8] {
    let base = hot.as_ptr() as *const f64;
    // SAFETY: a Hot is one aligned line of 8 doubles, and each j < hot.len().
    let line = |l: usize, half: usize| unsafe { _mm256_load_pd(base.add(8 * js[l] + 4 * half)) };
    let [vx, vy, vz, m] = transpose([line(0, 0), line(1, 0), line(2, 0), line(3, 0)]);
    let [pr, vol, rho, mom] = transpose([line(0, 1), line(1, 1), line(2, 1), line(3, 1)]);
    [vx, vy, vz, m, pr, vol, rho, mom]
}

/// What one block of four pairs shares between the fluid and the boundary terms (those of
/// the AVX-512 lanes' `BlockTerms`).
struct BlockTerms {
    d: [__m256d; 3],
    r2: __m256d,
    /// |r_ij|, m.
    r: __m256d,
    /// ∇_i W_ij, 1/m⁴.
    grad: [__m256d; 3],
    /// r dW/dr, 1/m³.
    r_dw: __m256d,
    /// 1/(r² + ε h²), 1/m².
    inv_reg: __m256d,
    /// v_i − v_j, m/s.
    vij: [__m256d; 3],
    /// v_ij · ∇_i W_ij, 1/(m³·s).
    v_dot_grad: __m256d,
}

/// The [`BlockTerms`] of the block of `near` at `b` for the row particle moving at `vi`, with
/// its neighbours' velocities `v`.
///
/// # Safety
/// The CPU must have AVX2 and FMA; `b + 4` must not exceed the length of `near`'s arrays.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn block_terms(
    c: &FluidConstants,
    near: &NearLanes,
    b: usize,
    vi: [__m256d; 3],
    v: [__m256d; 3],
) -> BlockTerms {
    let splat = _mm256_set1_pd;
    // SAFETY: the caller's contract.
    let load = |v: &Vec<f64>| unsafe { _mm256_loadu_pd(v.as_ptr().add(b)) };
    let (dx, dy, dz, r2) = (load(&near.dx), load(&near.dy), load(&near.dz), load(&near.r2));
    // dW/dr / r = coef (1 − r/h)^power within the support.
    let (coef, inv_h, power) = c.kernel;
    let one = splat(1.0);
    let r = _mm256_sqrt_pd(r2);
    let s = _mm256_fnmadd_pd(r, splat(inv_h), one);
    let mut f = _mm256_mul_pd(_mm256_mul_pd(splat(coef), s), s);
    for _ in 2..power {
        f = _mm256_mul_pd(f, s);
    }
    let f = _mm256_and_pd(f, _mm256_cmp_pd::<_CMP_LT_OQ>(r, splat(c.h)));
    let grad = [_mm256_mul_pd(dx, f), _mm256_mul_pd(dy, f), _mm256_mul_pd(dz, f)];
    let vij = [
        _mm256_sub_pd(vi[0], v[0]),
        _mm256_sub_pd(vi[1], v[1]),
        _mm256_sub_pd(vi[2], v[2]),
    ];
    let v_dot_grad = _mm256_fmadd_pd(
        vij[0],
        grad[0],
        _mm256_fmadd_pd(vij[1], grad[1], _mm256_mul_pd(vij[2], grad[2])),
    );
    BlockTerms {
        d: [dx, dy, dz],
        r2,
        r,
        grad,
        r_dw: _mm256_mul_pd(f, r2),
        inv_reg: _mm256_div_pd(one, _mm256_add_pd(r2, splat(c.eps_h2))),
        vij,
        v_dot_grad,
    }
}

/// Adds the neighbours' shares (force, density rate, moment: one register each) to their
/// [`super::Acc`] lines, one neighbour after the other (the padding's lanes, all on the
/// row's own particle, add zero).
///
/// # Safety
/// The CPU must have AVX2; as `Sums::add` for every index of `js`.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn add_shares(sums: &Sums, js: &[usize; LANES], [fx, fy, fz, rate, moment]: [__m256d; 5]) {
    let acc = sums.acc as *mut f64;
    let first = transpose([fx, fy, fz, rate]);
    let mut moments = [0.0; LANES];
    // SAFETY: four doubles into an array of four.
    unsafe { _mm256_storeu_pd(moments.as_mut_ptr(), moment) };
    for l in 0..LANES {
        // SAFETY: j < sums.n (the caller's contract), an Acc is one aligned line of 8
        // doubles (force, density rate, moment, torque), and no other thread writes
        // particle j (see `Sums`).
        unsafe {
            let line = acc.add(8 * js[l]);
            _mm256_store_pd(line, _mm256_add_pd(_mm256_load_pd(line), first[l]));
            *line.add(4) += moments[l];
        }
    }
}

/// The particle's (force N, density rate kg/(m³·s), viscous moment) from per-lane sums.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn own_sums(own: &[__m256d; 5]) -> (DVec3, f64, f64) {
    (
        DVec3::new(lane_sum(own[0]), lane_sum(own[1]), lane_sum(own[2])),
        lane_sum(own[3]),
        lane_sum(own[4]),
    )
}

/// Checks what the lane functions rely on: a row of `padded` lanes of `near` about particle
/// `i`, all below `n` = `hot.len()` = `sums.n`.
fn check_row(hot: &[Hot], i: usize, near: &NearLanes, padded: usize, sums: &Sums) {
    let n = hot.len();
    assert!(i < n && padded.is_multiple_of(LANES) && sums.n == n);
    check_lanes(near, padded, n);
}

/// Checks that the first `padded` lanes of `near` come from its last gather (which sized
/// every array for them) and that their indices, which that gather checked, are below `n`:
/// in O(1), rather than scanning the indices again.
fn check_lanes(near: &NearLanes, padded: usize, n: usize) {
    assert!(padded <= near.padded && near.below <= n);
    assert!(padded <= near.j.len() && padded <= near.r2.len());
}

/// The fluid–fluid sums of the row of particle `i` over the `padded` lanes of `near` (from
/// [`NearLanes::gather_avx2`]): adds each pair's share to the neighbour through `sums` and
/// returns particle i's own (force N, density rate kg/(m³·s), viscous moment), the terms of
/// `avx512::fluid_fluid`.
///
/// # Safety
/// The CPU must have AVX2 and FMA; `sums` must point at `hot.len()` accumulators that no
/// other thread writes at the indices of this row (see `Sums`).
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn fluid_fluid(
    c: &FluidConstants,
    hot: &[Hot],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    check_row(hot, i, near, padded, sums);
    if c.diffusion > 0.0 {
        // SAFETY: as this function's, the row checked.
        unsafe { fluid_fluid_blocks::<true>(c, hot, i, near, padded, sums) }
    } else {
        // SAFETY: as this function's, the row checked.
        unsafe { fluid_fluid_blocks::<false>(c, hot, i, near, padded, sums) }
    }
}

/// The blocks of [`fluid_fluid`], with the density diffusion's terms if `DIFFUSION`.
///
/// # Safety
/// As [`fluid_fluid`], with the row checked by [`check_row`].
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn fluid_fluid_blocks<const DIFFUSION: bool>(
    c: &FluidConstants,
    hot: &[Hot],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    let splat = _mm256_set1_pd;
    let hi = &hot[i];
    let vi = [splat(hi.velocity.x), splat(hi.velocity.y), splat(hi.velocity.z)];
    let (mi, pri, voli, rhoi, momi) = (
        splat(hi.mass),
        splat(hi.p_over_rho2),
        splat(hi.volume),
        splat(hi.density),
        splat(hi.viscous_moment),
    );
    let neg_mi = splat(-hi.mass);
    let mu_i = splat(c.two_mu * hi.volume);
    let (two, third, diffusion) = (splat(2.0), splat(1.0 / 3.0), splat(c.diffusion));
    let mut own = [_mm256_setzero_pd(); 5];
    for b in (0..padded).step_by(LANES) {
        // SAFETY (these calls): b + 4 ≤ padded, and the row was checked.
        let js = unsafe { block_indices(near, b) };
        let [vx, vy, vz, m, pr, vol, rho, mom] = unsafe { neighbour_lines(hot, &js) };
        let t = unsafe { block_terms(c, near, b, vi, [vx, vy, vz]) };
        // q = −r dW/dr / (r² + ε h²) ≥ 0.
        let q = _mm256_mul_pd(negate(t.r_dw), t.inv_reg);
        let pij = _mm256_add_pd(pri, pr);
        let mt = _mm256_mul_pd(_mm256_mul_pd(q, t.r2), third);
        let p = _mm256_mul_pd(_mm256_mul_pd(neg_mi, m), pij);
        // M = 1 without the normalisation, so the scale is then exactly 1.
        let scale = _mm256_div_pd(two, _mm256_add_pd(momi, mom));
        let visc = negate(_mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(scale, mu_i), vol), q));
        let f: [__m256d; 3] =
            std::array::from_fn(|a| _mm256_fmadd_pd(t.grad[a], p, _mm256_mul_pd(t.vij[a], visc)));
        for a in 0..3 {
            own[a] = _mm256_add_pd(own[a], f[a]);
        }
        let (mut rate_i, mut rate_j) = (_mm256_mul_pd(m, t.v_dot_grad), _mm256_mul_pd(mi, t.v_dot_grad));
        if DIFFUSION {
            let psi = _mm256_mul_pd(_mm256_mul_pd(diffusion, _mm256_sub_pd(rho, rhoi)), q);
            rate_i = _mm256_fmadd_pd(psi, vol, rate_i);
            rate_j = _mm256_fnmadd_pd(psi, voli, rate_j);
        } else {
            let _ = (rho, rhoi, diffusion);
        }
        own[3] = _mm256_add_pd(own[3], rate_i);
        own[4] = _mm256_fmadd_pd(vol, mt, own[4]);
        let shares = [
            negate(f[0]),
            negate(f[1]),
            negate(f[2]),
            rate_j,
            _mm256_mul_pd(voli, mt),
        ];
        // SAFETY: the row was checked.
        unsafe { add_shares(sums, &js, shares) };
    }
    own_sums(&own)
}

/// The fluid–wall sums of the row of particle `i` over the `padded` lanes of `near` (the
/// scalar loop's fluid–wall terms, as `avx512::fluid_wall`), with the walls' velocities
/// `viscous_velocity` in the viscous term and the fluid particle's own Morris normalisation
/// `scale_i` = 1/M_i (1 without it): adds each pair's share to the wall particle through
/// `sums` (force, density rate) and returns particle i's own (force N, density rate
/// kg/(m³·s), viscous moment).
///
/// # Safety
/// As [`fluid_fluid`]; `viscous_velocity` must have `hot.len()` entries.
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn fluid_wall(
    c: &FluidConstants,
    viscous_velocity: &[DVec3],
    scale_i: f64,
    hot: &[Hot],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    check_row(hot, i, near, padded, sums);
    assert!(viscous_velocity.len() == hot.len());
    let splat = _mm256_set1_pd;
    let hi = &hot[i];
    let vi = [splat(hi.velocity.x), splat(hi.velocity.y), splat(hi.velocity.z)];
    let (mi, pri) = (splat(hi.mass), splat(hi.p_over_rho2));
    let neg_mi = splat(-hi.mass);
    let scale_mu_i = splat(scale_i * (c.two_mu * hi.volume));
    let third = splat(1.0 / 3.0);
    let zero = _mm256_setzero_pd();
    let mut own = [zero; 5];
    for b in (0..padded).step_by(LANES) {
        // SAFETY (these calls): b + 4 ≤ padded, and the row was checked.
        let js = unsafe { block_indices(near, b) };
        let [vx, vy, vz, m, pr, vol, _, _] = unsafe { neighbour_lines(hot, &js) };
        let t = unsafe { block_terms(c, near, b, vi, [vx, vy, vz]) };
        let block = near.j[b..b + LANES].try_into().expect("a block of LANES indices");
        // SAFETY: every index is below n = viscous_velocity.len() (the row was checked).
        let (wx, wy, wz) =
            unsafe { load_positions::<[DVec3]>(viscous_velocity.as_ptr() as *const f64, block) };
        let vw = [wx, wy, wz];
        own[3] = _mm256_add_pd(own[3], _mm256_mul_pd(m, t.v_dot_grad));
        let mt = _mm256_mul_pd(
            _mm256_mul_pd(_mm256_mul_pd(negate(t.r_dw), t.r2), t.inv_reg),
            third,
        );
        own[4] = _mm256_add_pd(own[4], _mm256_mul_pd(vol, mt));
        let p = _mm256_mul_pd(_mm256_mul_pd(neg_mi, m), _mm256_add_pd(pri, pr));
        let cv = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(scale_mu_i, vol), t.r_dw), t.inv_reg);
        let f: [__m256d; 3] = std::array::from_fn(|a| {
            _mm256_fmadd_pd(_mm256_sub_pd(vi[a], vw[a]), cv, _mm256_mul_pd(t.grad[a], p))
        });
        for a in 0..3 {
            own[a] = _mm256_add_pd(own[a], f[a]);
        }
        let shares = [
            negate(f[0]),
            negate(f[1]),
            negate(f[2]),
            _mm256_mul_pd(mi, t.v_dot_grad),
            zero,
        ];
        // SAFETY: the row was checked.
        unsafe { add_shares(sums, &js, shares) };
    }
    own_sums(&own)
}

/// The fluid–solid sums of the boundary row of solid `s` over the `padded` lanes of `near`
/// (its fluid neighbours within the support, from [`NearLanes::gather_avx2`] about s), the
/// terms and signs of `avx512::solid_fluid`: adds each pair's share to the fluid particle
/// through `sums` (force, density rate, viscous moment) and returns the solid's own.
///
/// # Safety
/// As [`fluid_fluid`], with `sums` writing the fluid neighbours and `s`.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn solid_fluid(
    c: &FluidConstants,
    row: &SolidRow,
    hot: &[Hot],
    s: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> SolidSums {
    check_row(hot, s, near, padded, sums);
    let hs = &row.own;
    let splat = _mm256_set1_pd;
    let vs = [splat(hs.velocity.x), splat(hs.velocity.y), splat(hs.velocity.z)];
    let (ms, prs, vols) = (splat(hs.mass), splat(hs.p_over_rho2), splat(hs.volume));
    let neg_ms = splat(-hs.mass);
    let (one, third, two_thirds) = (splat(1.0), splat(1.0 / 3.0), splat(2.0 / 3.0));
    let two_mu = splat(c.two_mu);
    let zero = _mm256_setzero_pd();
    let (w, rad) = match row.spin {
        Some((w, r)) => ([splat(w.x), splat(w.y), splat(w.z)], splat(r)),
        None => ([zero; 3], zero),
    };
    // Force, density rate, torque and stiffness of the solid, per lane.
    let mut own = [zero; 8];
    for b in (0..padded).step_by(LANES) {
        // Lanes of real pairs (the others are padding: the solid itself at zero distance).
        let real = real_lanes(near, b);
        // SAFETY (these calls): b + 4 ≤ padded, and the row was checked.
        let js = unsafe { block_indices(near, b) };
        let [vx, vy, vz, mf, prf, volf, _, momf] = unsafe { neighbour_lines(hot, &js) };
        // t: d = x_s − x_f, ∇ = d dW/dr / r and v_sf = v_s − v_f, all of the scalar loop's
        // reversed; v_sf · ∇ the scalar loop's.
        let t = unsafe { block_terms(c, near, b, vs, [vx, vy, vz]) };
        let ([dx, dy, dz], r) = (t.d, t.r);
        let mt = _mm256_mul_pd(
            _mm256_mul_pd(_mm256_mul_pd(negate(t.r_dw), t.r2), t.inv_reg),
            third,
        );
        // The fluid's own normalisation 1/M_f (M = 1 without it).
        let scale_mu_f = _mm256_mul_pd(_mm256_div_pd(one, momf), _mm256_mul_pd(two_mu, volf));
        let p = _mm256_mul_pd(_mm256_mul_pd(neg_ms, mf), _mm256_add_pd(prf, prs));
        let cv = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(scale_mu_f, vols), t.r_dw), t.inv_reg);
        // g = −f_fs: ∇_s p + (v_sf − ω_s × (x_s − x_f)) c, not fused (the torque below is a
        // difference of nearly parallel products).
        let mut u = t.vij;
        if row.spin.is_some() {
            u[0] = _mm256_sub_pd(
                u[0],
                _mm256_sub_pd(_mm256_mul_pd(w[1], dz), _mm256_mul_pd(dy, w[2])),
            );
            u[1] = _mm256_sub_pd(
                u[1],
                _mm256_sub_pd(_mm256_mul_pd(w[2], dx), _mm256_mul_pd(dz, w[0])),
            );
            u[2] = _mm256_sub_pd(
                u[2],
                _mm256_sub_pd(_mm256_mul_pd(w[0], dy), _mm256_mul_pd(dx, w[1])),
            );
        }
        let mut g: [__m256d; 3] =
            std::array::from_fn(|a| _mm256_add_pd(_mm256_mul_pd(t.grad[a], p), _mm256_mul_pd(u[a], cv)));
        if row.spin.is_some() {
            // The torque of the pair force on the surface, (x_f − x_s) R/r × (−f_fs)
            // = −((d R/r) × g), and the isotropic part of −∂T/∂ω, (2/3)|c| R r; the
            // padding's lanes (r = 0) masked off.
            let ratio = _mm256_div_pd(rad, r);
            let (ax, ay, az) = (
                _mm256_mul_pd(dx, ratio),
                _mm256_mul_pd(dy, ratio),
                _mm256_mul_pd(dz, ratio),
            );
            let torque = [
                _mm256_sub_pd(_mm256_mul_pd(ay, g[2]), _mm256_mul_pd(g[1], az)),
                _mm256_sub_pd(_mm256_mul_pd(az, g[0]), _mm256_mul_pd(g[2], ax)),
                _mm256_sub_pd(_mm256_mul_pd(ax, g[1]), _mm256_mul_pd(g[0], ay)),
            ];
            for a in 0..3 {
                own[4 + a] = _mm256_sub_pd(own[4 + a], _mm256_and_pd(real, torque[a]));
            }
            let abs_cv = _mm256_andnot_pd(_mm256_set1_pd(-0.0), cv);
            let stiffness = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(abs_cv, rad), r), two_thirds);
            own[7] = _mm256_add_pd(own[7], _mm256_and_pd(real, stiffness));
        }
        if let Some(rep) = row.repulsion {
            // Central, added after the torque: k (r0 − r)/r (x_f − x_s) for 0 < r < r0,
            // minus in g.
            let on = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_LT_OQ>(t.r2, splat(rep.range * rep.range)),
                _mm256_cmp_pd::<_CMP_GT_OQ>(t.r2, zero),
            );
            let k = _mm256_div_pd(
                _mm256_mul_pd(splat(rep.stiffness), _mm256_sub_pd(splat(rep.range), r)),
                r,
            );
            let k = _mm256_and_pd(on, k);
            for (a, d) in [dx, dy, dz].into_iter().enumerate() {
                g[a] = _mm256_add_pd(g[a], _mm256_mul_pd(d, k));
            }
        }
        for a in 0..3 {
            own[a] = _mm256_add_pd(own[a], g[a]);
        }
        own[3] = _mm256_add_pd(own[3], _mm256_mul_pd(mf, t.v_dot_grad));
        // The fluid's shares: f_fs = −g, m_s v·∇W, (m_s/ρ_s) of its viscous moment.
        let shares = [
            negate(g[0]),
            negate(g[1]),
            negate(g[2]),
            _mm256_mul_pd(ms, t.v_dot_grad),
            _mm256_mul_pd(vols, mt),
        ];
        // SAFETY: the row was checked.
        unsafe { add_shares(sums, &js, shares) };
    }
    SolidSums {
        force: DVec3::new(lane_sum(own[0]), lane_sum(own[1]), lane_sum(own[2])),
        density_rate: lane_sum(own[3]),
        torque: DVec3::new(lane_sum(own[4]), lane_sum(own[5]), lane_sum(own[6])),
        stiffness: lane_sum(own[7]),
    }
}

/// The mask of the lanes of block `b` of `near` that hold neighbours (not padding).
#[inline]
#[target_feature(enable = "avx2,fma")]
fn real_lanes(near: &NearLanes, b: usize) -> __m256d {
    let left = near.count.saturating_sub(b) as i64;
    _mm256_castsi256_pd(_mm256_cmpgt_epi64(
        _mm256_set1_epi64x(left),
        _mm256_setr_epi64x(0, 1, 2, 3),
    ))
}

/// W(r) of the padded lanes of `near` at block `b` for a kernel w0 (1 + c q)(1 − q)^k
/// (`form` = (w0, 1/h, c, k), see `Kernel::value_polynomial`), zero in the padding's lanes.
///
/// # Safety
/// The CPU must have AVX2 and FMA; `b + 4` must not exceed the length of `near.r2`.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn kernel_values(form: (f64, f64, f64, u32), near: &NearLanes, b: usize) -> __m256d {
    let splat = _mm256_set1_pd;
    let (w0, inv_h, c, k) = form;
    // SAFETY: the caller's contract.
    let r2 = unsafe { _mm256_loadu_pd(near.r2.as_ptr().add(b)) };
    let q = _mm256_mul_pd(_mm256_sqrt_pd(r2), splat(inv_h));
    let s = _mm256_sub_pd(splat(1.0), q);
    let mut w = _mm256_mul_pd(splat(w0), _mm256_fmadd_pd(splat(c), q, splat(1.0)));
    for _ in 0..k {
        w = _mm256_mul_pd(w, s);
    }
    _mm256_and_pd(real_lanes(near, b), w)
}

/// The Shepard sums (Σ_f m_f W_bf, Σ_f (m_f/ρ_f) W_bf) over the neighbours within the support
/// in the `padded` lanes of `near` (from [`NearLanes::gather_avx2`]), in lanes (the scalar
/// fold's sums to round-off).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn shepard_density(
    form: (f64, f64, f64, u32),
    mass: &[f64],
    density: &[f64],
    near: &NearLanes,
    padded: usize,
) -> glam::DVec2 {
    let n = mass.len();
    assert!(density.len() == n && padded.is_multiple_of(LANES));
    check_lanes(near, padded, n);
    let (mut sm, mut sv) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    for b in (0..padded).step_by(LANES) {
        // SAFETY: b + 4 ≤ padded ≤ the arrays' length; every index is below n (asserted).
        let (w, m, rho) = unsafe {
            let idx = _mm_loadu_si128(near.j.as_ptr().add(b) as *const __m128i);
            (
                kernel_values(form, near, b),
                _mm256_i32gather_pd::<8>(mass.as_ptr(), idx),
                _mm256_i32gather_pd::<8>(density.as_ptr(), idx),
            )
        };
        let mw = _mm256_mul_pd(m, w);
        sm = _mm256_add_pd(sm, mw);
        sv = _mm256_add_pd(sv, _mm256_div_pd(mw, rho));
    }
    glam::DVec2::new(lane_sum(sm), lane_sum(sv))
}

/// The sums (Σ_f v_f W_wf, Σ_f W_wf) of the wall-velocity extrapolation over the neighbours
/// within the support in the `padded` lanes of `near` (from [`NearLanes::gather_avx2`]), in
/// lanes (the scalar fold's sums to round-off).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn shepard_velocity(
    form: (f64, f64, f64, u32),
    velocity: &[DVec3],
    near: &NearLanes,
    padded: usize,
) -> glam::DVec4 {
    assert!(padded.is_multiple_of(LANES));
    check_lanes(near, padded, velocity.len());
    let mut sums = [_mm256_setzero_pd(); 4];
    for b in (0..padded).step_by(LANES) {
        // SAFETY: b + 4 ≤ padded ≤ the arrays' length; every index is below velocity.len()
        // (asserted).
        let (w, (vx, vy, vz)) = unsafe {
            (
                kernel_values(form, near, b),
                load_positions::<[DVec3]>(
                    velocity.as_ptr() as *const f64,
                    near.j[b..b + LANES].try_into().expect("a block of LANES indices"),
                ),
            )
        };
        for (s, v) in sums.iter_mut().zip([vx, vy, vz]) {
            *s = _mm256_fmadd_pd(v, w, *s);
        }
        sums[3] = _mm256_add_pd(sums[3], w);
    }
    glam::DVec4::from_array(sums.map(|s| lane_sum(s)))
}
