//! The candidate test of a pair-list build four candidates at a time, in AVX2 registers
//! (x86-64 with AVX2 and POPCNT but without AVX-512F, found at run time): the test of
//! [`super::avx512`] in half as many lanes, with the candidates that pass compressed by a
//! permutation looked up from their mask (AVX2 has no compress). Its operations are the
//! scalar scan's (no fused multiply-add), so the list is the same, bit for bit.

use std::arch::x86_64::*;

use floc_core::simd::COMPRESS_4_U32;
use floc_core::{DVec3, SimBox};

use super::avx512::SortedLanes;

/// Candidates per block.
const LANES: usize = 4;

/// [`super::avx512::within_reach`] in AVX2 lanes: appends to `out` the sorted slots k in
/// `range` whose position plus `shift` lies closer than √`reach2` to `xi` (minimum image
/// along the periodic axes of `sim_box` if `narrow`), in slot order. `out` must have room for
/// `range.len() + 8` more slots past `len`; returns the new length.
///
/// # Safety
/// The CPU must have AVX2 and POPCNT.
#[target_feature(enable = "avx2,popcnt")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn within_reach(
    lanes: &SortedLanes,
    range: std::ops::Range<usize>,
    shift: DVec3,
    xi: DVec3,
    sim_box: &SimBox,
    narrow: bool,
    reach2: f64,
    out: &mut [u32],
    mut len: usize,
) -> usize {
    assert!(range.end <= lanes.x.len() && lanes.x.len() == lanes.y.len() && lanes.y.len() == lanes.z.len());
    assert!(len + range.len() + 2 * LANES <= out.len() && range.end < i32::MAX as usize);
    let splat = _mm256_set1_pd;
    let l = sim_box.lengths();
    // The fold of SimBox::min_image_wrapped: ±L beyond ±L/2 along periodic axes.
    let axis = |a: usize, l: f64| {
        if narrow && sim_box.periodic[a] {
            (splat(l), splat(0.5 * l), splat(-0.5 * l))
        } else {
            (splat(0.0), splat(f64::INFINITY), splat(f64::NEG_INFINITY))
        }
    };
    let folds = [axis(0, l.x), axis(1, l.y), axis(2, l.z)];
    let fold = |d: __m256d, (l, up, down): (__m256d, __m256d, __m256d)| {
        let d = _mm256_sub_pd(d, _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(d, up), l));
        _mm256_add_pd(d, _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d, down), l))
    };
    let (sx, sy, sz) = (splat(shift.x), splat(shift.y), splat(shift.z));
    let (xx, xy, xz, reach2) = (splat(xi.x), splat(xi.y), splat(xi.z), splat(reach2));
    let iota = _mm256_setr_epi64x(0, 1, 2, 3);
    for k in range.clone().step_by(LANES) {
        // The lanes within the range (all but at its end).
        let valid = _mm256_cmpgt_epi64(_mm256_set1_epi64x((range.end - k) as i64), iota);
        // SAFETY: the masked lanes lie within range, within the arrays (asserted); masked-off
        // lanes read nothing.
        let (px, py, pz) = unsafe {
            (
                _mm256_maskload_pd(lanes.x.as_ptr().add(k), valid),
                _mm256_maskload_pd(lanes.y.as_ptr().add(k), valid),
                _mm256_maskload_pd(lanes.z.as_ptr().add(k), valid),
            )
        };
        let (dx, dy, dz) = (
            _mm256_sub_pd(_mm256_add_pd(px, sx), xx),
            _mm256_sub_pd(_mm256_add_pd(py, sy), xy),
            _mm256_sub_pd(_mm256_add_pd(pz, sz), xz),
        );
        // Without narrow axes the shift gives the image, and the folds would change nothing
        // (they took 18 of the block's 40-odd operations).
        let (dx, dy, dz) = if narrow {
            (fold(dx, folds[0]), fold(dy, folds[1]), fold(dz, folds[2]))
        } else {
            (dx, dy, dz)
        };
        let r2 = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
            _mm256_mul_pd(dz, dz),
        );
        let passed = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_LT_OQ>(r2, reach2),
            _mm256_castsi256_pd(valid),
        );
        let inside = _mm256_movemask_pd(passed) as usize;
        let slots = _mm_add_epi32(_mm_setr_epi32(0, 1, 2, 3), _mm_set1_epi32(k as i32));
        // SAFETY: the table has 16 rows of 8 indices; len + 4 ≤ out.len() (asserted, len
        // grows by at most 4 a block).
        unsafe {
            let perm = _mm256_loadu_si256(COMPRESS_4_U32[inside].as_ptr() as *const __m256i);
            let kept = _mm256_permutevar8x32_epi32(_mm256_castsi128_si256(slots), perm);
            _mm_storeu_si128(
                out.as_mut_ptr().add(len) as *mut __m128i,
                _mm256_castsi256_si128(kept),
            );
        }
        len += inside.count_ones() as usize;
    }
    len
}
