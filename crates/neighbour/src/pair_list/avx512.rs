//! The candidate test of a pair-list build eight candidates at a time, in AVX-512 registers
//! (x86-64 with AVX-512F, found at run time; other CPUs take the scalar scan).
//!
//! A build tests every particle of the neighbour cells against the reach (largest cutoff plus
//! skin); about one candidate in six passes. Here the candidates of one cell are tested eight
//! at a time against the reach, with the same operations as the scalar scan (x_j + shift −
//! x_i, folded to the minimum image on narrow periodic axes, |d|² < reach²), and the ones
//! that pass are compressed to the front of a buffer; the scan then applies each pair's own
//! cutoff to those alone, so the list is the same as the scalar scan's, bit for bit.

use std::arch::x86_64::*;

use floc_core::{DVec3, SimBox};

/// Candidates per block.
const LANES: usize = 8;

/// Sorted positions as a structure of arrays, for [`within_reach`].
#[derive(Clone, Debug, Default)]
pub(crate) struct SortedLanes {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

impl SortedLanes {
    /// Refills from the sorted positions.
    pub(crate) fn fill(&mut self, sorted: &[DVec3]) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.x.extend(sorted.iter().map(|p| p.x));
        self.y.extend(sorted.iter().map(|p| p.y));
        self.z.extend(sorted.iter().map(|p| p.z));
    }
}

/// Appends to `out` the sorted slots k in `range` whose position plus `shift` lies closer
/// than √`reach2` to `xi` (minimum image along the periodic axes of `sim_box` if `narrow`),
/// in slot order. `out` must have room for `range.len() + 16` more slots past `len`; returns
/// the new length.
///
/// # Safety
/// The CPU must have AVX-512F.
#[target_feature(enable = "avx512f")]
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
    let splat = _mm512_set1_pd;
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
    let fold = |d: __m512d, (l, up, down): (__m512d, __m512d, __m512d)| {
        let d = _mm512_mask_sub_pd(d, _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d, up), d, l);
        _mm512_mask_add_pd(d, _mm512_cmp_pd_mask::<_CMP_LT_OQ>(d, down), d, l)
    };
    let (sx, sy, sz) = (splat(shift.x), splat(shift.y), splat(shift.z));
    let (xx, xy, xz, reach2) = (splat(xi.x), splat(xi.y), splat(xi.z), splat(reach2));
    let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 0, 0, 0, 0, 0, 0, 0, 0);
    for k in range.clone().step_by(LANES) {
        let rest = range.end - k;
        let m: __mmask8 = if rest >= LANES { 0xFF } else { (1u8 << rest) - 1 };
        // SAFETY: the masked lanes lie within range, within the arrays (asserted).
        let (px, py, pz) = unsafe {
            (
                _mm512_maskz_loadu_pd(m, lanes.x.as_ptr().add(k)),
                _mm512_maskz_loadu_pd(m, lanes.y.as_ptr().add(k)),
                _mm512_maskz_loadu_pd(m, lanes.z.as_ptr().add(k)),
            )
        };
        let dx = fold(_mm512_sub_pd(_mm512_add_pd(px, sx), xx), folds[0]);
        let dy = fold(_mm512_sub_pd(_mm512_add_pd(py, sy), xy), folds[1]);
        let dz = fold(_mm512_sub_pd(_mm512_add_pd(pz, sz), xz), folds[2]);
        let r2 = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
            _mm512_mul_pd(dz, dz),
        );
        let inside = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(m, r2, reach2);
        let slots = _mm512_add_epi32(iota, _mm512_set1_epi32(k as i32));
        // SAFETY: len + 16 ≤ out.len() (asserted, len grows by at most 8 a block).
        unsafe {
            _mm512_storeu_si512(
                out.as_mut_ptr().add(len) as *mut __m512i,
                _mm512_maskz_compress_epi32(inside as __mmask16, slots),
            );
        }
        len += inside.count_ones() as usize;
    }
    len
}
