//! The fluid–fluid pair terms of [`super::accumulate_rows`] four neighbours at a time, in AVX2
//! registers, for x86-64 CPUs with AVX2 and FMA but without AVX-512F (AMD Zen 1–3 among them;
//! found at run time, see [`floc_core::simd::avx2_enabled`]). They are the terms of the
//! AVX-512 lanes ([`super::avx512`], whose module documentation gives them), in half as many
//! lanes; the walls and the solids stay in the scalar loop. On the machine measured (AMD
//! EPYC, Zen 3) the scalar loop took 78 % of the fluid-only reference cell's step.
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

use floc_core::{DVec3, SimBox};

use super::avx512::{FluidConstants, NearLanes, Positions};
use super::{Hot, Sums};

/// Neighbours per block.
const LANES: usize = 4;

/// For each 4-bit mask of lanes, the `_mm256_permutevar8x32` indices that move the 32-bit
/// pieces of the kept lanes (`width` pieces a lane: 2 for doubles, 1 for indices) to the
/// front, in lane order.
const fn compress_table(width: usize) -> [[i32; 8]; 16] {
    let mut table = [[0i32; 8]; 16];
    let mut mask = 0;
    while mask < 16 {
        let (mut kept, mut lane) = (0, 0);
        while lane < LANES {
            if mask & (1 << lane) != 0 {
                let mut w = 0;
                while w < width {
                    table[mask][kept * width + w] = (lane * width + w) as i32;
                    w += 1;
                }
                kept += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
}

/// [`compress_table`] of doubles.
static COMPRESS_F64: [[i32; 8]; 16] = compress_table(2);
/// [`compress_table`] of 32-bit indices.
static COMPRESS_U32: [[i32; 8]; 16] = compress_table(1);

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

/// The positions of the four particles `js`, one register per axis.
///
/// # Safety
/// The CPU must have AVX2; `base` must be the [`Positions::base`] of padded positions of more
/// particles than every index of `js`.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn load_positions(base: *const f64, js: &[u32; LANES]) -> (__m256d, __m256d, __m256d) {
    // SAFETY: each load reads one padded position, 32 bytes at a 32-byte boundary.
    let rows = std::array::from_fn(|l| unsafe { _mm256_load_pd(base.add(4 * js[l] as usize)) });
    let [x, y, z, _] = transpose(rows);
    (x, y, z)
}

impl NearLanes {
    /// [`NearLanes::gather`] in AVX2 lanes, padded to whole blocks of four; positions padded
    /// to 32 bytes only.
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
        assert!(P::PADDED, "the AVX2 gather reads padded positions");
        let n = x.count();
        assert!(i < n && n < i32::MAX as usize / 4);
        assert!(js.iter().all(|&j| (j as usize) < n));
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
        // The fold of SimBox::min_image_wrapped: ±L beyond ±L/2 along periodic axes.
        let axis = |a: usize, l: f64| {
            if b.periodic[a] {
                (splat(l), splat(0.5 * l), splat(-0.5 * l))
            } else {
                (splat(0.0), splat(f64::INFINITY), splat(f64::NEG_INFINITY))
            }
        };
        let folds = [axis(0, l.x), axis(1, l.y), axis(2, l.z)];
        let periodic_y = b.periodic[1];
        let fold = |d: __m256d, (l, up, down): (__m256d, __m256d, __m256d)| {
            let d = _mm256_sub_pd(d, _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(d, up), l));
            _mm256_add_pd(d, _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d, down), l))
        };
        let base = x.base();
        let (xix, xiy, xiz, h2) = (splat(xi.x), splat(xi.y), splat(xi.z), splat(h2));
        let mut k = 0;
        for c in (0..js.len()).step_by(LANES) {
            let rest = js.len() - c;
            let valid = if rest >= LANES { 0xF } else { (1 << rest) - 1 };
            // The lanes past the list read particle i.
            let block: [u32; LANES] = match js.get(c..c + LANES) {
                Some(full) => full.try_into().expect("a block of LANES indices"),
                None => std::array::from_fn(|l| js.get(c + l).copied().unwrap_or(i as u32)),
            };
            // SAFETY: every index of the block is below x.count() (asserted).
            let (gx, gy, gz) = unsafe { load_positions(base, &block) };
            let dx = fold(_mm256_sub_pd(xix, gx), folds[0]);
            // Walls make y non-periodic in every wall scene: skip its no-op fold.
            let dy = _mm256_sub_pd(xiy, gy);
            let dy = if periodic_y { fold(dy, folds[1]) } else { dy };
            let dz = fold(_mm256_sub_pd(xiz, gz), folds[2]);
            let r2 = _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
            let inside = (_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, h2)) & valid) as usize;
            // SAFETY: the tables have 16 rows of 8 indices; k + 4 ≤ need for every array.
            unsafe {
                let perm = _mm256_loadu_si256(COMPRESS_F64[inside].as_ptr() as *const __m256i);
                let compress =
                    |v: __m256d| _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(v), perm));
                _mm256_storeu_pd(self.dx.as_mut_ptr().add(k), compress(dx));
                _mm256_storeu_pd(self.dy.as_mut_ptr().add(k), compress(dy));
                _mm256_storeu_pd(self.dz.as_mut_ptr().add(k), compress(dz));
                _mm256_storeu_pd(self.r2.as_mut_ptr().add(k), compress(r2));
                let perm = _mm256_loadu_si256(COMPRESS_U32[inside].as_ptr() as *const __m256i);
                let idx = _mm256_castsi128_si256(_mm_loadu_si128(block.as_ptr() as *const __m128i));
                _mm_storeu_si128(
                    self.j.as_mut_ptr().add(k) as *mut __m128i,
                    _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(idx, perm)),
                );
            }
            k += inside.count_ones() as usize;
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
        k.div_ceil(LANES) * LANES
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

/// The fluid–fluid sums of the row of particle `i` over the `padded` lanes of `near` (from
/// [`NearLanes::gather_avx2`]): adds each pair's share to the neighbour through `sums` and
/// returns particle i's own (force N, density rate kg/(m³·s), viscous moment), the terms of
/// [`super::avx512::fluid_fluid`].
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
    assert!(i < hot.len() && padded <= near.j.len() && padded.is_multiple_of(LANES) && sums.n == hot.len());
    assert!(near.j[..padded].iter().all(|&j| (j as usize) < hot.len()));
    if c.diffusion > 0.0 {
        // SAFETY: as this function's.
        unsafe { fluid_fluid_blocks::<true>(c, hot, i, near, padded, sums) }
    } else {
        // SAFETY: as this function's.
        unsafe { fluid_fluid_blocks::<false>(c, hot, i, near, padded, sums) }
    }
}

/// The blocks of [`fluid_fluid`], with the density diffusion's terms if `DIFFUSION`.
///
/// # Safety
/// As [`fluid_fluid`], whose asserts it relies on.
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
    let (vix, viy, viz) = (splat(hi.velocity.x), splat(hi.velocity.y), splat(hi.velocity.z));
    let (mi, pri, voli, rhoi, momi) = (
        splat(hi.mass),
        splat(hi.p_over_rho2),
        splat(hi.volume),
        splat(hi.density),
        splat(hi.viscous_moment),
    );
    let neg_mi = splat(-hi.mass);
    let mu_i = splat(c.two_mu * hi.volume);
    let (coef, inv_h, power) = c.kernel;
    let (one, two, third) = (splat(1.0), splat(2.0), splat(1.0 / 3.0));
    let (coef, inv_h, support, eps_h2, diffusion) = (
        splat(coef),
        splat(inv_h),
        splat(c.h),
        splat(c.eps_h2),
        splat(c.diffusion),
    );
    let hot_base = hot.as_ptr() as *const f64;
    let acc = sums.acc as *mut f64;
    let zero = _mm256_setzero_pd();
    let mut own = [zero; 5];
    for b in (0..padded).step_by(LANES) {
        // SAFETY: b + 4 ≤ padded ≤ the length of each array; every j < hot.len() = sums.n
        // (asserted by the caller); a Hot and an Acc are each one aligned line of 8 doubles.
        unsafe {
            let js: [usize; LANES] = std::array::from_fn(|l| *near.j.get_unchecked(b + l) as usize);
            let line = |l: usize, half: usize| _mm256_load_pd(hot_base.add(8 * js[l] + 4 * half));
            let [vx, vy, vz, m] = transpose([line(0, 0), line(1, 0), line(2, 0), line(3, 0)]);
            let [pr, vol, rho, mom] = transpose([line(0, 1), line(1, 1), line(2, 1), line(3, 1)]);
            let load = |v: &Vec<f64>| _mm256_loadu_pd(v.as_ptr().add(b));
            let (dx, dy, dz, r2) = (load(&near.dx), load(&near.dy), load(&near.dz), load(&near.r2));
            // dW/dr / r = coef (1 − r/h)^power within the support.
            let r = _mm256_sqrt_pd(r2);
            let s = _mm256_fnmadd_pd(r, inv_h, one);
            let mut f = _mm256_mul_pd(_mm256_mul_pd(coef, s), s);
            for _ in 2..power {
                f = _mm256_mul_pd(f, s);
            }
            let f = _mm256_and_pd(f, _mm256_cmp_pd::<_CMP_LT_OQ>(r, support));
            let (gx, gy, gz) = (_mm256_mul_pd(dx, f), _mm256_mul_pd(dy, f), _mm256_mul_pd(dz, f));
            let (wx, wy, wz) = (
                _mm256_sub_pd(vix, vx),
                _mm256_sub_pd(viy, vy),
                _mm256_sub_pd(viz, vz),
            );
            let v_dot_grad = _mm256_fmadd_pd(wx, gx, _mm256_fmadd_pd(wy, gy, _mm256_mul_pd(wz, gz)));
            let r_dw = _mm256_mul_pd(f, r2);
            let inv_reg = _mm256_div_pd(one, _mm256_add_pd(r2, eps_h2));
            // q = −r dW/dr / (r² + ε h²) ≥ 0.
            let q = _mm256_mul_pd(negate(r_dw), inv_reg);
            let pij = _mm256_add_pd(pri, pr);
            let mt = _mm256_mul_pd(_mm256_mul_pd(q, r2), third);
            let p = _mm256_mul_pd(_mm256_mul_pd(neg_mi, m), pij);
            // M = 1 without the normalisation, so the scale is then exactly 1.
            let scale = _mm256_div_pd(two, _mm256_add_pd(momi, mom));
            let visc = negate(_mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(scale, mu_i), vol), q));
            let fx = _mm256_fmadd_pd(gx, p, _mm256_mul_pd(wx, visc));
            let fy = _mm256_fmadd_pd(gy, p, _mm256_mul_pd(wy, visc));
            let fz = _mm256_fmadd_pd(gz, p, _mm256_mul_pd(wz, visc));
            own[0] = _mm256_add_pd(own[0], fx);
            own[1] = _mm256_add_pd(own[1], fy);
            own[2] = _mm256_add_pd(own[2], fz);
            let (mut rate_i, mut rate_j) = (_mm256_mul_pd(m, v_dot_grad), _mm256_mul_pd(mi, v_dot_grad));
            if DIFFUSION {
                let psi = _mm256_mul_pd(_mm256_mul_pd(diffusion, _mm256_sub_pd(rho, rhoi)), q);
                rate_i = _mm256_fmadd_pd(psi, vol, rate_i);
                rate_j = _mm256_fnmadd_pd(psi, voli, rate_j);
            } else {
                let _ = (rho, rhoi, diffusion);
            }
            own[3] = _mm256_add_pd(own[3], rate_i);
            own[4] = _mm256_fmadd_pd(vol, mt, own[4]);
            // The shares: (−f, rate) onto the first half of each neighbour's Acc line, one
            // neighbour after the other (the padding's lanes, all on particle i, add zero).
            let shares = transpose([negate(fx), negate(fy), negate(fz), rate_j]);
            let mut moment_j = [0.0; LANES];
            _mm256_storeu_pd(moment_j.as_mut_ptr(), _mm256_mul_pd(voli, mt));
            for l in 0..LANES {
                let line = acc.add(8 * js[l]);
                _mm256_store_pd(line, _mm256_add_pd(_mm256_load_pd(line), shares[l]));
                *line.add(4) += moment_j[l];
            }
        }
    }
    (
        DVec3::new(lane_sum(own[0]), lane_sum(own[1]), lane_sum(own[2])),
        lane_sum(own[3]),
        lane_sum(own[4]),
    )
}
