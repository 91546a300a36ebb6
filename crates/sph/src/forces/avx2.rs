//! The AVX2 unit, four doubles a lane register, for x86-64 CPUs with AVX2 and FMA but without
//! AVX-512F (AMD Zen 1–3 among them; found at run time, see [`floc_core::simd::avx2_enabled`]):
//! the lane type [`F64x4`] and the data movement of [`Isa`] (gather and compress of the
//! neighbours within the support, 4 × 4 transposes of their packed lines and shares); the rows
//! are those of `rows.rs`, written once for every unit.
//!
//! Per block of four neighbours:
//!
//! ```text
//! load    their positions, padded to 32 bytes (4 × 4 transpose), and their packed lines
//!         (super::Hot, two 4 × 4 transposes: v, m | p/ρ², m/ρ, ρ, M)
//! compute the pair interactions, in lanes (rows.rs)
//! store   the neighbours' shares (force, density rate) transposed back and added in place;
//!         their moments one at a time
//! ```
//!
//! AVX2 has no compress: the lanes within the support move to the front by a permutation
//! looked up from their 4-bit mask.

use std::arch::x86_64::*;

use floc_core::simd::{COMPRESS_4_F64, COMPRESS_4_U32};
use floc_core::{DVec3, SimBox};

use super::per_particle::Hot;
use super::rows::unit_rows;
use super::sums::Sums;
use super::unit::{Isa, NearLanes, Positions};
use crate::lanes::{lane_ops, Lane};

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

/// What [`Avx2::find_near`](Isa::find_near) measures the neighbours of one row against.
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

/// One block of [`Avx2::find_near`](Isa::find_near): the neighbours `block` (the lanes of
/// `valid` real), the ones within the support written to `near` from `k` on; returns the
/// next `k`.
///
/// # Safety
/// As [`Avx2::find_near`](Isa::find_near), with k + 4 within every array.
#[inline]
#[target_feature(enable = "avx2,fma,popcnt")]
unsafe fn gather_block<P: Positions + ?Sized>(
    near: &mut NearLanes,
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
        let n = _mm256_round_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(_mm256_mul_pd(d, inv_l));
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
        _mm256_storeu_pd(near.dx.as_mut_ptr().add(k), compress(dx));
        _mm256_storeu_pd(near.dy.as_mut_ptr().add(k), compress(dy));
        _mm256_storeu_pd(near.dz.as_mut_ptr().add(k), compress(dz));
        _mm256_storeu_pd(near.r2.as_mut_ptr().add(k), compress(r2));
        let perm = _mm256_loadu_si256(COMPRESS_4_U32[inside].as_ptr() as *const __m256i);
        _mm_storeu_si128(
            near.j.as_mut_ptr().add(k) as *mut __m128i,
            _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castsi128_si256(idx), perm)),
        );
    }
    k + inside.count_ones() as usize
}

/// The sum of the four lanes.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn lane_sum(v: __m256d) -> f64 {
    let pair = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd::<1>(v));
    _mm_cvtsd_f64(_mm_add_sd(pair, _mm_unpackhi_pd(pair, pair)))
}

/// Four doubles in an AVX2 register.
///
/// Its operations are AVX2 and FMA instructions, inlined into the functions of this module,
/// which are compiled for AVX2 and FMA and called only where those were found (a value of this
/// type is made nowhere else).
#[derive(Clone, Copy, Debug)]
pub(crate) struct F64x4(__m256d);

lane_ops!(F64x4, _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd);

impl std::ops::Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        // SAFETY: see the type.
        F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
}

// SAFETY (each method): see the type.
impl Lane for F64x4 {
    type Mask = __m256d;
    #[inline(always)]
    fn splat(x: f64) -> F64x4 {
        F64x4(unsafe { _mm256_set1_pd(x) })
    }
    #[inline(always)]
    fn fma(self, b: F64x4, c: F64x4) -> F64x4 {
        F64x4(unsafe { _mm256_fmadd_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn fnma(self, b: F64x4, c: F64x4) -> F64x4 {
        F64x4(unsafe { _mm256_fnmadd_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn sqrt(self) -> F64x4 {
        F64x4(unsafe { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> F64x4 {
        F64x4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn lt(self, b: F64x4) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn gt(self, b: F64x4) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn and(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_and_pd(a, b) }
    }
    #[inline(always)]
    fn keep(self, m: __m256d) -> F64x4 {
        F64x4(unsafe { _mm256_and_pd(self.0, m) })
    }
    #[inline(always)]
    fn sum(self) -> f64 {
        unsafe { lane_sum(self.0) }
    }
}

/// The AVX2 unit (with FMA and POPCNT).
pub(super) struct Avx2;

// SAFETY: used only by the functions below, compiled for AVX2 and FMA and called where the
// CPU has them.
unsafe impl Isa for Avx2 {
    type V = F64x4;
    const LANES: usize = LANES;
    const SOLID_ROWS: bool = true;

    /// Padded to whole blocks of four.
    ///
    /// The minimum image is d − L round(d/L): for separations of wrapped positions, |d| < L,
    /// it folds by ±L exactly where the scalar fold does (the same single rounding of
    /// d ∓ L), but within an ulp of |d| = L/2, beyond the support (the pair list refuses a
    /// reach of half a period), where both images lie outside it alike.
    #[target_feature(enable = "avx2,fma,popcnt")]
    unsafe fn find_near<P: Positions + ?Sized>(
        near: &mut NearLanes,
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
        if near.j.len() < need {
            for v in [&mut near.dx, &mut near.dy, &mut near.dz, &mut near.r2] {
                v.resize(need, 0.0);
            }
            near.j.resize(need, 0);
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
            k = unsafe { gather_block::<P>(near, &origin, base, block, 0xF, k) };
        }
        if full < js.len() {
            // The lanes past the list read particle i.
            let block: [u32; LANES] = std::array::from_fn(|l| js.get(full + l).copied().unwrap_or(i as u32));
            // SAFETY: as above.
            k = unsafe { gather_block::<P>(near, &origin, base, &block, (1 << (js.len() - full)) - 1, k) };
        }
        // The padding: whole vectors from the count, of which the lanes to the next block
        // boundary count.
        let zero = _mm256_setzero_pd();
        // SAFETY: k + 4 ≤ need for each array.
        unsafe {
            _mm_storeu_si128(
                near.j.as_mut_ptr().add(k) as *mut __m128i,
                _mm_set1_epi32(i as i32),
            );
            for v in [&mut near.dx, &mut near.dy, &mut near.dz, &mut near.r2] {
                _mm256_storeu_pd(v.as_mut_ptr().add(k), zero);
            }
        }
        near.count = k;
        let padded = k.div_ceil(LANES) * LANES;
        // Every block's indices were checked against n, and the padding is i < n.
        (near.padded, near.below) = (padded, n);
        padded
    }

    #[inline(always)]
    unsafe fn load(v: &[f64], b: usize) -> F64x4 {
        debug_assert!(b + LANES <= v.len());
        // SAFETY: the caller's contract.
        F64x4(unsafe { _mm256_loadu_pd(v.as_ptr().add(b)) })
    }

    type Block = [u32; LANES];

    #[inline(always)]
    unsafe fn block(near: &NearLanes, b: usize) -> [u32; LANES] {
        debug_assert!(b + LANES <= near.j.len());
        // SAFETY: the caller's contract.
        unsafe { *(near.j.as_ptr().add(b) as *const [u32; LANES]) }
    }

    #[inline(always)]
    unsafe fn gather(v: &[f64], js: &[u32; LANES]) -> F64x4 {
        // SAFETY: the caller's contract: four indices below v.len().
        F64x4(unsafe { _mm256_i32gather_pd::<8>(v.as_ptr(), _mm_loadu_si128(js.as_ptr() as *const __m128i)) })
    }

    #[inline(always)]
    unsafe fn gather_vec3(v: &[DVec3], js: &[u32; LANES]) -> [F64x4; 3] {
        // SAFETY: the caller's contract: four indices below v.len().
        let (x, y, z) = unsafe { load_positions::<[DVec3]>(v.as_ptr() as *const f64, js) };
        [F64x4(x), F64x4(y), F64x4(z)]
    }

    #[inline(always)]
    unsafe fn neighbour_lines(hot: &[Hot], js: &[u32; LANES]) -> [F64x4; 8] {
        let base = hot.as_ptr() as *const f64;
        // SAFETY: a Hot is one aligned line of 8 doubles, and each j < hot.len() (the caller's
        // contract).
        unsafe {
            let (l0, l1, l2, l3) = (
                base.add(8 * js[0] as usize),
                base.add(8 * js[1] as usize),
                base.add(8 * js[2] as usize),
                base.add(8 * js[3] as usize),
            );
            let [vx, vy, vz, m] = transpose([
                _mm256_load_pd(l0),
                _mm256_load_pd(l1),
                _mm256_load_pd(l2),
                _mm256_load_pd(l3),
            ]);
            let [pr, vol, rho, mom] = transpose([
                _mm256_load_pd(l0.add(4)),
                _mm256_load_pd(l1.add(4)),
                _mm256_load_pd(l2.add(4)),
                _mm256_load_pd(l3.add(4)),
            ]);
            [
                F64x4(vx),
                F64x4(vy),
                F64x4(vz),
                F64x4(m),
                F64x4(pr),
                F64x4(vol),
                F64x4(rho),
                F64x4(mom),
            ]
        }
    }

    #[inline(always)]
    unsafe fn add_shares(sums: &Sums, js: &[u32; LANES], [fx, fy, fz, rate, moment]: [F64x4; 5]) {
        let acc = sums.acc as *mut f64;
        // SAFETY: four doubles into an array of four; j < sums.n (the caller's contract), an
        // Acc is one aligned line of 8 doubles (force, density rate, moment, torque), and no
        // other thread writes particle j (see `Sums`).
        unsafe {
            let first = transpose([fx.0, fy.0, fz.0, rate.0]);
            let mut moments = [0.0; LANES];
            _mm256_storeu_pd(moments.as_mut_ptr(), moment.0);
            for l in 0..LANES {
                let line = acc.add(8 * js[l] as usize);
                _mm256_store_pd(line, _mm256_add_pd(_mm256_load_pd(line), first[l]));
                *line.add(4) += moments[l];
            }
        }
    }

    #[inline(always)]
    fn real_lanes(near: &NearLanes, b: usize) -> __m256d {
        let left = near.count.saturating_sub(b) as i64;
        // SAFETY: see `Avx2`.
        unsafe {
            _mm256_castsi256_pd(_mm256_cmpgt_epi64(
                _mm256_set1_epi64x(left),
                _mm256_setr_epi64x(0, 1, 2, 3),
            ))
        }
    }
}

unit_rows!(Avx2, #[target_feature(enable = "avx2,fma,popcnt")]);
