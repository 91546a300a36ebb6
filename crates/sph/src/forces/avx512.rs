//! The AVX-512 unit, eight doubles a lane register (x86-64 with AVX-512F, found at run time;
//! see [`floc_core::simd::avx512_enabled`]): the lane type [`F64x8`] and the data movement of
//! [`Isa`] (gather, fold and compress of the neighbours within the support, 8 × 8 transposes of
//! their packed lines and shares); the rows are those of `rows.rs`, written once for every
//! unit.
//!
//! Per block of eight neighbours:
//!
//! ```text
//! load    their separations (NearLanes, found by find_near from loaded positions),
//!         their packed lines (super::Hot: v, m, p/ρ², m/ρ, ρ, M), transposed to one register
//!         per quantity (24 shuffles, which are faster than gathers)
//! compute the pair interactions, in lanes (rows.rs)
//! store   the neighbours' shares transposed back to one line each (super::Acc), added in place
//! ```

use std::arch::x86_64::*;

use floc_core::{DVec3, SimBox};

use super::per_particle::Hot;
use super::rows::unit_rows;
use super::sums::{Acc, Sums};
use super::unit::{Isa, NearLanes, Positions};
use crate::lanes::{lane_ops, Lane};

/// Neighbours per block.
const LANES: usize = 8;

/// The positions of the eight particles `js`, one register per axis: two particles' (x, y, z) per register and a 4 × 8
/// transpose (7 shuffles). Three gathers would take as long at best, and longer on the CPUs
/// whose gathers the 2023 microcode slowed (Gather Data Sampling).
///
/// Padded positions take an aligned load and a broadcast into the upper half (a load and a
/// blend, no shuffle); packed ones two masked loads, whose masks cost a move each.
///
/// # Safety
/// The CPU must have AVX-512F; `base` must be the [`Positions::base`] of more particles than
/// every index of `js`.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn load_positions<P: Positions + ?Sized>(
    base: *const f64,
    js: &[u32; LANES],
) -> (__m512d, __m512d, __m512d) {
    let stride = if P::PADDED { 4 } else { 3 };
    let at = |l: usize| base.wrapping_add(stride * js[l] as usize);
    // (x, y, z) of particle `lo` in lanes 0–2 and of `hi` in lanes 4–6.
    let pair = |lo: usize, hi: usize| {
        // SAFETY: each load reads the position of a particle (the caller's contract): padded,
        // four doubles at a 32-byte boundary; packed, the three unmasked lanes (the upper
        // load starts four lanes early, and masked-off lanes read nothing).
        unsafe {
            if P::PADDED {
                let low = _mm512_castpd256_pd512(_mm256_load_pd(at(lo)));
                _mm512_mask_broadcast_f64x4(low, 0xF0, _mm256_load_pd(at(hi)))
            } else {
                let low = _mm512_maskz_loadu_pd(0x07, at(lo));
                _mm512_mask_loadu_pd(low, 0x70, at(hi).wrapping_sub(4))
            }
        }
    };
    // a0 = (p0 | p2), a1 = (p1 | p3), a2 = (p4 | p6), a3 = (p5 | p7) in 256-bit halves.
    let (a0, a1, a2, a3) = (pair(0, 2), pair(1, 3), pair(4, 6), pair(5, 7));
    // Per 128-bit lane: lo01 = (x0 x1 | z0 z1 | x2 x3 | z2 z3), hi01 = (y0 y1 | · | y2 y3 | ·).
    let (lo01, hi01) = (_mm512_unpacklo_pd(a0, a1), _mm512_unpackhi_pd(a0, a1));
    let (lo45, hi45) = (_mm512_unpacklo_pd(a2, a3), _mm512_unpackhi_pd(a2, a3));
    // 0x88 takes 128-bit lanes (a0, a2, b0, b2), 0xDD takes (a1, a3, b1, b3).
    (
        _mm512_shuffle_f64x2::<0x88>(lo01, lo45),
        _mm512_shuffle_f64x2::<0x88>(hi01, hi45),
        _mm512_shuffle_f64x2::<0xDD>(lo01, lo45),
    )
}

/// Transposes eight rows of eight doubles: out[c] lane r = rows[r] lane c.
#[inline]
#[target_feature(enable = "avx512f")]
fn transpose(r: &[__m512d; 8]) -> [__m512d; 8] {
    // unpacklo(a, b) per 128-bit lane: (a0, b0); unpackhi: (a1, b1).
    let lo = [
        _mm512_unpacklo_pd(r[0], r[1]),
        _mm512_unpacklo_pd(r[2], r[3]),
        _mm512_unpacklo_pd(r[4], r[5]),
        _mm512_unpacklo_pd(r[6], r[7]),
    ];
    let hi = [
        _mm512_unpackhi_pd(r[0], r[1]),
        _mm512_unpackhi_pd(r[2], r[3]),
        _mm512_unpackhi_pd(r[4], r[5]),
        _mm512_unpackhi_pd(r[6], r[7]),
    ];
    // 0x88 takes 128-bit lanes (a0, a2, b0, b2), 0xDD takes (a1, a3, b1, b3).
    let half = |p: &[__m512d; 4]| {
        let s0 = _mm512_shuffle_f64x2::<0x88>(p[0], p[1]);
        let s1 = _mm512_shuffle_f64x2::<0xDD>(p[0], p[1]);
        let s2 = _mm512_shuffle_f64x2::<0x88>(p[2], p[3]);
        let s3 = _mm512_shuffle_f64x2::<0xDD>(p[2], p[3]);
        [
            _mm512_shuffle_f64x2::<0x88>(s0, s2),
            _mm512_shuffle_f64x2::<0x88>(s1, s3),
            _mm512_shuffle_f64x2::<0xDD>(s0, s2),
            _mm512_shuffle_f64x2::<0xDD>(s1, s3),
        ]
    };
    // From the low unpacks: columns 0, 2, 4, 6; from the high ones: 1, 3, 5, 7.
    let (e, o) = (half(&lo), half(&hi));
    [e[0], o[0], e[1], o[1], e[2], o[2], e[3], o[3]]
}

/// Eight doubles in an AVX-512 register.
///
/// Its operations are AVX-512F instructions, inlined into the functions of this module, which
/// are compiled for AVX-512F and called only where it was found (a value of this type is made
/// nowhere else).
#[derive(Clone, Copy, Debug)]
pub(crate) struct F64x8(__m512d);

lane_ops!(F64x8, _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd, _mm512_div_pd);

impl std::ops::Neg for F64x8 {
    type Output = F64x8;
    /// A flip of the sign bit (a logic µop; multiplying by −1 takes the FMA unit 4 cycles).
    #[inline(always)]
    fn neg(self) -> F64x8 {
        // SAFETY: see the type.
        F64x8(unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(self.0),
                _mm512_set1_epi64(i64::MIN),
            ))
        })
    }
}

// SAFETY (each method): see the type.
impl Lane for F64x8 {
    type Mask = __mmask8;
    #[inline(always)]
    fn splat(x: f64) -> F64x8 {
        F64x8(unsafe { _mm512_set1_pd(x) })
    }
    #[inline(always)]
    fn fma(self, b: F64x8, c: F64x8) -> F64x8 {
        F64x8(unsafe { _mm512_fmadd_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn fnma(self, b: F64x8, c: F64x8) -> F64x8 {
        F64x8(unsafe { _mm512_fnmadd_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn sqrt(self) -> F64x8 {
        F64x8(unsafe { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> F64x8 {
        F64x8(unsafe { _mm512_abs_pd(self.0) })
    }
    #[inline(always)]
    fn lt(self, b: F64x8) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn gt(self, b: F64x8) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn and(a: __mmask8, b: __mmask8) -> __mmask8 {
        a & b
    }
    #[inline(always)]
    fn keep(self, m: __mmask8) -> F64x8 {
        F64x8(unsafe { _mm512_maskz_mov_pd(m, self.0) })
    }
    #[inline(always)]
    fn sum(self) -> f64 {
        unsafe { _mm512_reduce_add_pd(self.0) }
    }
}

/// The AVX-512F unit (with POPCNT).
pub(super) struct Avx512;

// SAFETY: used only by the functions below, compiled for AVX-512F and called where the CPU
// has it.
unsafe impl Isa for Avx512 {
    type V = F64x8;
    const LANES: usize = LANES;
    const SOLID_ROWS: bool = true;

    /// Eight neighbours at a time: their positions gathered, the separations folded and the
    /// ones within the support compressed to the front.
    #[target_feature(enable = "avx512f,popcnt")]
    unsafe fn find_near<P: Positions + ?Sized>(
        near: &mut NearLanes,
        b: &SimBox,
        h2: f64,
        x: &P,
        i: usize,
        js: &[u32],
    ) -> usize {
        assert!(i < x.count() && x.count() < i32::MAX as usize / 4);
        // Whole vectors are stored past the count (16 indices, 8 doubles).
        let need = js.len() + 2 * LANES;
        if near.j.len() < need {
            for v in [&mut near.dx, &mut near.dy, &mut near.dz, &mut near.r2] {
                v.resize(need, 0.0);
            }
            near.j.resize(need, 0);
        }
        let splat = _mm512_set1_pd;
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
        let fold = |d: __m512d, (l, up, down): (__m512d, __m512d, __m512d)| {
            let d = _mm512_mask_sub_pd(d, _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d, up), d, l);
            _mm512_mask_add_pd(d, _mm512_cmp_pd_mask::<_CMP_LT_OQ>(d, down), d, l)
        };
        let base = x.base();
        let count = _mm512_set1_epi32(x.count() as i32);
        let (xix, xiy, xiz, h2) = (splat(xi.x), splat(xi.y), splat(xi.z), splat(h2));
        let mut k = 0;
        for c in (0..js.len()).step_by(LANES) {
            let rest = js.len() - c;
            let m: __mmask8 = if rest >= LANES { 0xFF } else { (1u8 << rest) - 1 };
            // SAFETY: the masked lanes lie within js.
            let idx = unsafe { _mm512_maskz_loadu_epi32(m as __mmask16, js.as_ptr().add(c) as *const i32) };
            assert!(_mm512_mask_cmplt_epu32_mask(m as __mmask16, idx, count) == m as __mmask16);
            // SAFETY: every masked index is below x.count() (asserted), and so is i, which
            // the lanes past the list read.
            let block: [u32; LANES] = match js.get(c..c + LANES) {
                Some(full) => full.try_into().expect("a block of LANES indices"),
                None => std::array::from_fn(|l| js.get(c + l).copied().unwrap_or(i as u32)),
            };
            let (gx, gy, gz) = unsafe { load_positions::<P>(base, &block) };
            let dx = fold(_mm512_sub_pd(xix, gx), folds[0]);
            // Walls make y non-periodic in every wall scene: skip its no-op fold.
            let dy = _mm512_sub_pd(xiy, gy);
            let dy = if periodic_y { fold(dy, folds[1]) } else { dy };
            let dz = fold(_mm512_sub_pd(xiz, gz), folds[2]);
            let r2 = _mm512_add_pd(
                _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                _mm512_mul_pd(dz, dz),
            );
            let inside = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(m, r2, h2);
            // SAFETY: k + 16 ≤ need for the indices and k + 8 ≤ need for the doubles.
            unsafe {
                _mm512_storeu_pd(near.dx.as_mut_ptr().add(k), _mm512_maskz_compress_pd(inside, dx));
                _mm512_storeu_pd(near.dy.as_mut_ptr().add(k), _mm512_maskz_compress_pd(inside, dy));
                _mm512_storeu_pd(near.dz.as_mut_ptr().add(k), _mm512_maskz_compress_pd(inside, dz));
                _mm512_storeu_pd(near.r2.as_mut_ptr().add(k), _mm512_maskz_compress_pd(inside, r2));
                _mm512_storeu_si512(
                    near.j.as_mut_ptr().add(k) as *mut __m512i,
                    _mm512_maskz_compress_epi32(inside as __mmask16, idx),
                );
            }
            k += inside.count_ones() as usize;
        }
        let padded = k.div_ceil(LANES) * LANES;
        // The padding, in one masked store per array (a loop of scalar stores ended at a
        // count that varies from row to row, and its exit was mispredicted).
        let pad: __mmask8 = ((1u16 << (padded - k)) - 1) as u8;
        let zero = _mm512_setzero_pd();
        // SAFETY: k + 8 ≤ need for each array (k + padding ≤ js.len() + 7).
        unsafe {
            _mm512_mask_storeu_epi32(
                near.j.as_mut_ptr().add(k) as *mut i32,
                pad as __mmask16,
                _mm512_set1_epi32(i as i32),
            );
            for v in [&mut near.dx, &mut near.dy, &mut near.dz, &mut near.r2] {
                _mm512_mask_storeu_pd(v.as_mut_ptr().add(k), pad, zero);
            }
        }
        near.count = k;
        (near.padded, near.below) = (padded, x.count());
        padded
    }

    #[inline(always)]
    unsafe fn load(v: &[f64], b: usize) -> F64x8 {
        debug_assert!(b + LANES <= v.len());
        // SAFETY: the caller's contract.
        F64x8(unsafe { _mm512_loadu_pd(v.as_ptr().add(b)) })
    }

    type Block = [u32; LANES];

    #[inline(always)]
    unsafe fn block(near: &NearLanes, b: usize) -> [u32; LANES] {
        debug_assert!(b + LANES <= near.j.len());
        // SAFETY: the caller's contract.
        unsafe { *(near.j.as_ptr().add(b) as *const [u32; LANES]) }
    }

    #[inline(always)]
    unsafe fn gather(v: &[f64], js: &[u32; LANES]) -> F64x8 {
        // SAFETY: the caller's contract: eight indices below v.len().
        F64x8(unsafe {
            _mm512_i32gather_pd::<8>(_mm256_loadu_si256(js.as_ptr() as *const __m256i), v.as_ptr())
        })
    }

    #[inline(always)]
    unsafe fn gather_vec3(v: &[DVec3], js: &[u32; LANES]) -> [F64x8; 3] {
        // SAFETY: the caller's contract: eight indices below v.len().
        let (x, y, z) = unsafe { load_positions::<[DVec3]>(v.as_ptr() as *const f64, js) };
        [F64x8(x), F64x8(y), F64x8(z)]
    }

    #[inline(always)]
    unsafe fn neighbour_lines(hot: &[Hot], js: &[u32; LANES]) -> [F64x8; 8] {
        let base = hot.as_ptr() as *const f64;
        // SAFETY: each j < hot.len() (the caller's contract), and a Hot is one aligned line of
        // 8 doubles.
        unsafe {
            let mut rows = [_mm512_setzero_pd(); 8];
            for (row, &j) in rows.iter_mut().zip(js) {
                *row = _mm512_load_pd(base.add(LANES * j as usize));
            }
            let [a, b, c, d, e, f, g, h] = transpose(&rows);
            [
                F64x8(a),
                F64x8(b),
                F64x8(c),
                F64x8(d),
                F64x8(e),
                F64x8(f),
                F64x8(g),
                F64x8(h),
            ]
        }
    }

    #[inline(always)]
    unsafe fn add_shares(sums: &Sums, js: &[u32; LANES], [fx, fy, fz, rate, moment]: [F64x8; 5]) {
        let acc = sums.acc as *mut f64;
        // SAFETY: j < sums.n (the caller's contract), an Acc is one aligned line of 8 doubles,
        // and no other thread writes particle j (see `Sums`). Lanes with the same j (the
        // padding) are added one after the other; the torque lanes add zero.
        unsafe {
            let zero = _mm512_setzero_pd();
            let shares = transpose(&[fx.0, fy.0, fz.0, rate.0, moment.0, zero, zero, zero]);
            for (share, &j) in shares.iter().zip(js) {
                let line = acc.add(LANES * j as usize);
                _mm512_store_pd(line, _mm512_add_pd(_mm512_load_pd(line), *share));
            }
        }
    }

    #[inline(always)]
    fn real_lanes(near: &NearLanes, b: usize) -> __mmask8 {
        if near.count >= b + LANES {
            0xFF
        } else {
            ((1u16 << near.count.saturating_sub(b)) - 1) as u8
        }
    }
}

unit_rows!(Avx512, #[target_feature(enable = "avx512f,popcnt")]);

const _: () = assert!(std::mem::size_of::<Hot>() == 64 && std::mem::align_of::<Hot>() == 64);
const _: () = assert!(std::mem::size_of::<Acc>() == 64 && std::mem::align_of::<Acc>() == 64);
