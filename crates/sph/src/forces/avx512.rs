//! The pair terms of [`super::accumulate_rows`] and the boundary extrapolations' Shepard sums
//! ([`shepard_density`], [`shepard_velocity`]) eight neighbours at a time, in AVX-512
//! registers (x86-64 with AVX-512F, found at run time; other CPUs take the scalar loop).
//!
//! The terms are those of the scalar loop, with fused multiply-adds where a product is added
//! (one rounding fewer) and the fluid pairs' common factor q = −r dW/dr / (r² + ε h²) taken
//! once: each pair's share agrees with the scalar loop's to an ulp or two, and the sums onto
//! the row's particle i are kept per lane and added at the end of the row, so the totals
//! differ from the scalar loop's in the last bits. A rotating solid's force keeps the scalar
//! loop's roundings (its torque is a difference of nearly parallel products). Sign flips are
//! logic operations, and the diffusion terms are left out when off. Per block of eight
//! neighbours:
//!
//! ```text
//! load    their separations (NearLanes, found by NearLanes::gather from loaded positions),
//!         their packed lines (super::Hot: v, m, p/ρ², m/ρ, ρ, M), transposed to one register
//!         per quantity (24 shuffles, which are faster than gathers)
//! compute the pair terms of the module documentation, in lanes
//! store   the neighbours' shares transposed back to one line each (super::Acc), added in place
//! ```
//!
//! The neighbours within the support come in a structure of arrays ([`NearLanes`]), padded to
//! whole blocks with the row's own particle at zero separation, whose terms are all exactly
//! zero (its velocity difference, gradient and r dW/dr vanish). Artificial viscosity is not
//! in the lanes: [`super::compute_rates`] runs the scalar loop for it.

use std::arch::x86_64::*;

use floc_core::{DVec3, SimBox};

use super::{Acc, Hot, SolidRepulsion, Sums};

/// Neighbours per block.
const LANES: usize = 8;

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

impl NearLanes {
    /// Fills the lanes with the neighbours `js` of particle `i` closer than √`h2` (minimum
    /// image in `b`, positions wrapped) and returns the padded count: eight neighbours at a
    /// time, their positions gathered, the separations folded and the ones within the
    /// support compressed to the front, in list order.
    ///
    /// # Safety
    /// The CPU must have AVX-512F and POPCNT.
    #[target_feature(enable = "avx512f,popcnt")]
    pub(super) unsafe fn gather<P: Positions + ?Sized>(
        &mut self,
        b: &SimBox,
        h2: f64,
        x: &P,
        i: usize,
        js: &[u32],
    ) -> usize {
        assert!(i < x.count() && x.count() < i32::MAX as usize / 4);
        // Whole vectors are stored past the count (16 indices, 8 doubles).
        let need = js.len() + 2 * LANES;
        if self.j.len() < need {
            for v in [&mut self.dx, &mut self.dy, &mut self.dz, &mut self.r2] {
                v.resize(need, 0.0);
            }
            self.j.resize(need, 0);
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
                _mm512_storeu_pd(self.dx.as_mut_ptr().add(k), _mm512_maskz_compress_pd(inside, dx));
                _mm512_storeu_pd(self.dy.as_mut_ptr().add(k), _mm512_maskz_compress_pd(inside, dy));
                _mm512_storeu_pd(self.dz.as_mut_ptr().add(k), _mm512_maskz_compress_pd(inside, dz));
                _mm512_storeu_pd(self.r2.as_mut_ptr().add(k), _mm512_maskz_compress_pd(inside, r2));
                _mm512_storeu_si512(
                    self.j.as_mut_ptr().add(k) as *mut __m512i,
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
                self.j.as_mut_ptr().add(k) as *mut i32,
                pad as __mmask16,
                _mm512_set1_epi32(i as i32),
            );
            for v in [&mut self.dx, &mut self.dy, &mut self.dz, &mut self.r2] {
                _mm512_mask_storeu_pd(v.as_mut_ptr().add(k), pad, zero);
            }
        }
        self.count = k;
        (self.padded, self.below) = (padded, x.count());
        padded
    }
}

/// W(r) of the padded lanes of `near` at block `b` for a kernel w0 (1 + c q)(1 − q)^k
/// (`form` = (w0, 1/h, c, k), see `Kernel::value_polynomial`), zero in the lanes past the
/// neighbours within the support.
///
/// # Safety
/// The CPU must have AVX-512F.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn kernel_values(form: (f64, f64, f64, u32), near: &NearLanes, b: usize) -> __m512d {
    assert!(b + LANES <= near.r2.len());
    let splat = _mm512_set1_pd;
    let (w0, inv_h, c, k) = form;
    // SAFETY: b + LANES ≤ the length of r2 (asserted).
    let r2 = unsafe { _mm512_loadu_pd(near.r2.as_ptr().add(b)) };
    let q = _mm512_mul_pd(_mm512_sqrt_pd(r2), splat(inv_h));
    let s = _mm512_sub_pd(splat(1.0), q);
    let mut w = _mm512_mul_pd(splat(w0), _mm512_fmadd_pd(splat(c), q, splat(1.0)));
    for _ in 0..k {
        w = _mm512_mul_pd(w, s);
    }
    let real: __mmask8 = if near.count >= b + LANES {
        0xFF
    } else {
        (1u8 << (near.count - b)) - 1
    };
    _mm512_maskz_mov_pd(real, w)
}

/// The Shepard sums (Σ_f m_f W_bf, Σ_f (m_f/ρ_f) W_bf) over the neighbours within the support
/// in the `padded` lanes of `near`, in lanes (the scalar fold's sums to round-off).
///
/// # Safety
/// The CPU must have AVX-512F; every neighbour of `near` must index `mass` and `density`.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn shepard_density(
    form: (f64, f64, f64, u32),
    mass: &[f64],
    density: &[f64],
    near: &NearLanes,
    padded: usize,
) -> glam::DVec2 {
    assert!(mass.len() == density.len() && padded <= near.j.len() && padded.is_multiple_of(LANES));
    let (mut sm, mut sv) = (_mm512_setzero_pd(), _mm512_setzero_pd());
    for b in (0..padded).step_by(LANES) {
        let js = &near.j[b..b + LANES];
        assert!(js.iter().all(|&j| (j as usize) < mass.len()));
        // SAFETY: the CPU has AVX-512F; every index is below mass.len() (asserted).
        let (w, m, rho) = unsafe {
            let idx = _mm256_loadu_si256(js.as_ptr() as *const __m256i);
            (
                kernel_values(form, near, b),
                _mm512_i32gather_pd::<8>(idx, mass.as_ptr()),
                _mm512_i32gather_pd::<8>(idx, density.as_ptr()),
            )
        };
        let mw = _mm512_mul_pd(m, w);
        sm = _mm512_add_pd(sm, mw);
        sv = _mm512_add_pd(sv, _mm512_div_pd(mw, rho));
    }
    glam::DVec2::new(_mm512_reduce_add_pd(sm), _mm512_reduce_add_pd(sv))
}

/// The sums (Σ_f v_f W_wf, Σ_f W_wf) of the wall-velocity extrapolation over the neighbours
/// within the support in the `padded` lanes of `near`, in lanes (the scalar fold's sums to
/// round-off).
///
/// # Safety
/// The CPU must have AVX-512F; every neighbour of `near` must index `velocity`.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn shepard_velocity(
    form: (f64, f64, f64, u32),
    velocity: &[DVec3],
    near: &NearLanes,
    padded: usize,
) -> glam::DVec4 {
    assert!(padded <= near.j.len() && padded.is_multiple_of(LANES));
    let zero = _mm512_setzero_pd();
    let mut sums = [zero; 4];
    for b in (0..padded).step_by(LANES) {
        let js: &[u32; LANES] = near.j[b..b + LANES].try_into().expect("a block of indices");
        assert!(js.iter().all(|&j| (j as usize) < velocity.len()));
        // SAFETY: the CPU has AVX-512F; every index is below velocity.len() (asserted).
        let (w, (vx, vy, vz)) = unsafe {
            (
                kernel_values(form, near, b),
                load_positions::<[DVec3]>(velocity.as_ptr() as *const f64, js),
            )
        };
        for (s, v) in sums.iter_mut().zip([vx, vy, vz]) {
            *s = _mm512_fmadd_pd(v, w, *s);
        }
        sums[3] = _mm512_add_pd(sums[3], w);
    }
    glam::DVec4::from_array(sums.map(|s| _mm512_reduce_add_pd(s)))
}

/// The constants of the fluid–fluid terms.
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
}

/// A particle's position padded to 32 bytes, so that one aligned load reads it whole.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub(super) struct PaddedPosition(pub [f64; 4]);

/// The positions [`NearLanes::gather`] reads: packed (x, y, z) or padded to 32 bytes.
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

/// What one block of eight pairs shares between the fluid and the boundary terms: the
/// separations, the kernel gradient and the velocity differences, with the scalar loop's
/// operations (`super::pair_terms`).
struct BlockTerms {
    dx: __m512d,
    dy: __m512d,
    dz: __m512d,
    r2: __m512d,
    /// |r_ij|, m.
    r: __m512d,
    /// ∇_i W_ij, 1/m⁴.
    grad: [__m512d; 3],
    /// r dW/dr, 1/m³.
    r_dw: __m512d,
    /// 1/(r² + ε h²), 1/m².
    inv_reg: __m512d,
    /// v_i − v_j, m/s.
    vij: [__m512d; 3],
    /// v_ij · ∇_i W_ij, 1/(m³·s).
    v_dot_grad: __m512d,
}

/// The neighbours' packed lines of the block of `near` at `b`, transposed to one register per
/// quantity of [`Hot`] (v_x, v_y, v_z, m, p/ρ², m/ρ, ρ, M).
///
/// # Safety
/// The CPU must have AVX-512F.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn neighbour_lines(hot: &[Hot], near: &NearLanes, b: usize) -> [__m512d; 8] {
    let js = &near.j[b..b + LANES];
    assert!(js.iter().all(|&j| (j as usize) < hot.len()));
    let base = hot.as_ptr() as *const f64;
    let mut rows = [_mm512_setzero_pd(); 8];
    for (row, &j) in rows.iter_mut().zip(js) {
        // SAFETY: j < hot.len() (asserted), and a Hot is one aligned line of 8 doubles.
        *row = unsafe { _mm512_load_pd(base.add(LANES * j as usize)) };
    }
    transpose(&rows)
}

/// The [`BlockTerms`] of the block of `near` at `b` for the row particle moving at `vi`, with
/// its neighbours' velocities `v`.
///
/// # Safety
/// The CPU must have AVX-512F.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn block_terms(
    c: &FluidConstants,
    near: &NearLanes,
    b: usize,
    vi: [__m512d; 3],
    v: [__m512d; 3],
) -> BlockTerms {
    assert!(b + LANES <= near.r2.len());
    let splat = _mm512_set1_pd;
    // SAFETY: b + LANES ≤ the length of each array (they have one length).
    let (dx, dy, dz, r2) = unsafe {
        (
            _mm512_loadu_pd(near.dx.as_ptr().add(b)),
            _mm512_loadu_pd(near.dy.as_ptr().add(b)),
            _mm512_loadu_pd(near.dz.as_ptr().add(b)),
            _mm512_loadu_pd(near.r2.as_ptr().add(b)),
        )
    };
    let (coef, inv_h, power) = c.kernel;
    let one = splat(1.0);
    let r = _mm512_sqrt_pd(r2);
    let s = _mm512_fnmadd_pd(r, splat(inv_h), one);
    let mut f = _mm512_mul_pd(_mm512_mul_pd(splat(coef), s), s);
    for _ in 2..power {
        f = _mm512_mul_pd(f, s);
    }
    let f = _mm512_maskz_mov_pd(_mm512_cmp_pd_mask::<_CMP_LT_OQ>(r, splat(c.h)), f);
    let grad = [_mm512_mul_pd(dx, f), _mm512_mul_pd(dy, f), _mm512_mul_pd(dz, f)];
    let vij = [
        _mm512_sub_pd(vi[0], v[0]),
        _mm512_sub_pd(vi[1], v[1]),
        _mm512_sub_pd(vi[2], v[2]),
    ];
    let v_dot_grad = _mm512_fmadd_pd(
        vij[0],
        grad[0],
        _mm512_fmadd_pd(vij[1], grad[1], _mm512_mul_pd(vij[2], grad[2])),
    );
    BlockTerms {
        dx,
        dy,
        dz,
        r2,
        r,
        grad,
        r_dw: _mm512_mul_pd(f, r2),
        inv_reg: _mm512_div_pd(one, _mm512_add_pd(r2, splat(c.eps_h2))),
        vij,
        v_dot_grad,
    }
}

/// Adds the neighbours' shares (one register per quantity in the layout of [`Acc`]: force,
/// density rate, moment, torque) to their lines, one neighbour after the other.
///
/// # Safety
/// The CPU must have AVX-512F; as `Sums::add` for the neighbours of the block.
// Always inlined (a call spilled every live register of the caller's block loop, the SysV
// convention saving no vector register), so without `target_feature` of its own, which
// `inline(always)` cannot carry: its intrinsics take the caller's AVX-512F.
#[inline(always)]
unsafe fn add_shares(sums: &Sums, near: &NearLanes, b: usize, shares: &[__m512d; 8]) {
    let js = &near.j[b..b + LANES];
    assert!(js.iter().all(|&j| (j as usize) < sums.n));
    let acc = sums.acc as *mut f64;
    for (share, &j) in transpose(shares).iter().zip(js) {
        // SAFETY: j < sums.n (asserted), an Acc is one aligned line of 8 doubles, and no
        // other thread writes particle j (see `Sums`). Lanes with the same j (the padding)
        // are added one after the other.
        unsafe {
            let line = acc.add(LANES * j as usize);
            _mm512_store_pd(line, _mm512_add_pd(_mm512_load_pd(line), *share));
        }
    }
}

/// The sums of the lanes of the row particle's own terms: (force, density rate, moment).
#[inline]
#[target_feature(enable = "avx512f")]
fn own_sums(own: &[__m512d; 5]) -> (DVec3, f64, f64) {
    (
        DVec3::new(
            _mm512_reduce_add_pd(own[0]),
            _mm512_reduce_add_pd(own[1]),
            _mm512_reduce_add_pd(own[2]),
        ),
        _mm512_reduce_add_pd(own[3]),
        _mm512_reduce_add_pd(own[4]),
    )
}

/// The fluid–fluid sums of the row of particle `i` over the `padded` lanes of `near`: adds
/// each pair's share to the neighbour through `sums` and returns particle i's own (force N,
/// density rate kg/(m³·s), viscous moment).
///
/// # Safety
/// The CPU must have AVX-512F; `sums` must point at `hot.len()` accumulators that no other
/// thread writes at the indices of this row (see `Sums`).
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn fluid_fluid(
    c: &FluidConstants,
    hot: &[Hot],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    assert!(i < hot.len() && padded <= near.j.len() && padded.is_multiple_of(LANES) && sums.n == hot.len());
    let splat = _mm512_set1_pd;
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
    if c.diffusion > 0.0 {
        // SAFETY: as this function's.
        unsafe {
            fluid_fluid_blocks::<true>(
                c,
                hot,
                near,
                padded,
                sums,
                vi,
                [mi, pri, voli, rhoi, momi, neg_mi, mu_i],
            )
        }
    } else {
        // SAFETY: as this function's.
        unsafe {
            fluid_fluid_blocks::<false>(
                c,
                hot,
                near,
                padded,
                sums,
                vi,
                [mi, pri, voli, rhoi, momi, neg_mi, mu_i],
            )
        }
    }
}

/// −x, by flipping the sign bit (a logic µop; multiplying by −1 takes the FMA unit 4 cycles).
#[inline]
#[target_feature(enable = "avx512f")]
fn negate(x: __m512d) -> __m512d {
    _mm512_castsi512_pd(_mm512_xor_si512(
        _mm512_castpd_si512(x),
        _mm512_set1_epi64(i64::MIN),
    ))
}

/// The blocks of [`fluid_fluid`], with the density diffusion's terms if `DIFFUSION`.
///
/// # Safety
/// As [`fluid_fluid`].
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn fluid_fluid_blocks<const DIFFUSION: bool>(
    c: &FluidConstants,
    hot: &[Hot],
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
    vi: [__m512d; 3],
    [mi, pri, voli, rhoi, momi, neg_mi, mu_i]: [__m512d; 7],
) -> (DVec3, f64, f64) {
    let splat = _mm512_set1_pd;
    let (two, third, diffusion) = (splat(2.0), splat(1.0 / 3.0), splat(c.diffusion));
    let zero = _mm512_setzero_pd();
    let mut own = [zero; 5];
    for b in (0..padded).step_by(LANES) {
        // SAFETY (these three calls): the CPU has AVX-512F, as this function requires.
        let [vx, vy, vz, m, pr, vol, rho, mom] = unsafe { neighbour_lines(hot, near, b) };
        let t = unsafe { block_terms(c, near, b, vi, [vx, vy, vz]) };
        // q = −r dW/dr / (r² + ε h²) ≥ 0.
        let q = _mm512_mul_pd(negate(t.r_dw), t.inv_reg);
        let pij = _mm512_add_pd(pri, pr);
        let mt = _mm512_mul_pd(_mm512_mul_pd(q, t.r2), third);
        let p = _mm512_mul_pd(_mm512_mul_pd(neg_mi, m), pij);
        // M = 1 without the normalisation, so the scale is then exactly 1.
        let scale = _mm512_div_pd(two, _mm512_add_pd(momi, mom));
        // −2μ (m_i/ρ_i) (m_j/ρ_j) s r dW/dr / (r² + ε h²) · (−1)
        let visc = negate(_mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(scale, mu_i), vol), q));
        let f: [__m512d; 3] =
            std::array::from_fn(|a| _mm512_fmadd_pd(t.grad[a], p, _mm512_mul_pd(t.vij[a], visc)));
        for a in 0..3 {
            own[a] = _mm512_add_pd(own[a], f[a]);
        }
        let (mut rate_i, mut rate_j) = (_mm512_mul_pd(m, t.v_dot_grad), _mm512_mul_pd(mi, t.v_dot_grad));
        if DIFFUSION {
            let psi = _mm512_mul_pd(_mm512_mul_pd(diffusion, _mm512_sub_pd(rho, rhoi)), q);
            rate_i = _mm512_fmadd_pd(psi, vol, rate_i);
            rate_j = _mm512_fnmadd_pd(psi, voli, rate_j);
        } else {
            let _ = (rho, rhoi, diffusion);
        }
        own[3] = _mm512_add_pd(own[3], rate_i);
        own[4] = _mm512_fmadd_pd(vol, mt, own[4]);
        let moment_j = _mm512_mul_pd(voli, mt);
        // The torque lanes add zero.
        let shares = [
            negate(f[0]),
            negate(f[1]),
            negate(f[2]),
            rate_j,
            moment_j,
            zero,
            zero,
            zero,
        ];
        unsafe { add_shares(sums, near, b, &shares) };
    }
    own_sums(&own)
}

/// Gathers one component of a slice of vectors at the eight particles `at` (3 j).
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn gather_component(v: &[DVec3], at: __m256i, component: usize) -> __m512d {
    // SAFETY: the caller checked every index against v.len().
    unsafe { _mm512_i32gather_pd::<8>(at, (v.as_ptr() as *const f64).add(component)) }
}

/// The fluid–wall sums of the row of particle `i` over the `padded` lanes of `near` (the
/// scalar loop's fluid–wall terms of [`super::accumulate_rows`]), with the walls' velocities
/// `viscous_velocity` in the viscous term and the fluid particle's own Morris normalisation
/// `scale_i` = 1/M_i (1 without it): adds each pair's share to the wall particle through
/// `sums` (force, density rate) and returns particle i's own (force N, density rate
/// kg/(m³·s), viscous moment).
///
/// # Safety
/// As [`fluid_fluid`]; `viscous_velocity` must have `hot.len()` entries.
#[target_feature(enable = "avx512f")]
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
    let n = hot.len();
    assert!(i < n && padded <= near.j.len() && padded.is_multiple_of(LANES) && sums.n == n);
    assert!(viscous_velocity.len() == n);
    let splat = _mm512_set1_pd;
    let hi = &hot[i];
    let vi = [splat(hi.velocity.x), splat(hi.velocity.y), splat(hi.velocity.z)];
    let (mi, pri) = (splat(hi.mass), splat(hi.p_over_rho2));
    let neg_mi = splat(-hi.mass);
    let scale_mu_i = splat(scale_i * (c.two_mu * hi.volume));
    let third = splat(1.0 / 3.0);
    let zero = _mm512_setzero_pd();
    let mut own = [zero; 5];
    for blk in (0..padded).step_by(LANES) {
        // SAFETY (these calls): the CPU has AVX-512F, as this function requires; the
        // neighbours were checked against n by `neighbour_lines`.
        let [vx, vy, vz, m, pr, vol, _, _] = unsafe { neighbour_lines(hot, near, blk) };
        let t = unsafe { block_terms(c, near, blk, vi, [vx, vy, vz]) };
        let idx = unsafe { _mm256_loadu_si256(near.j.as_ptr().add(blk) as *const __m256i) };
        let wide = _mm512_castsi256_si512(idx);
        let at = _mm512_castsi512_si256(_mm512_add_epi32(wide, _mm512_slli_epi32::<1>(wide)));
        own[3] = _mm512_add_pd(own[3], _mm512_mul_pd(m, t.v_dot_grad));
        let mt = _mm512_mul_pd(
            _mm512_mul_pd(_mm512_mul_pd(negate(t.r_dw), t.r2), t.inv_reg),
            third,
        );
        own[4] = _mm512_add_pd(own[4], _mm512_mul_pd(vol, mt));
        let p = _mm512_mul_pd(_mm512_mul_pd(neg_mi, m), _mm512_add_pd(pri, pr));
        let cv = _mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(scale_mu_i, vol), t.r_dw), t.inv_reg);
        let f: [__m512d; 3] = std::array::from_fn(|a| {
            // SAFETY: every index is below n = viscous_velocity.len() (asserted).
            let u = _mm512_sub_pd(vi[a], unsafe { gather_component(viscous_velocity, at, a) });
            _mm512_fmadd_pd(u, cv, _mm512_mul_pd(t.grad[a], p))
        });
        for a in 0..3 {
            own[a] = _mm512_add_pd(own[a], f[a]);
        }
        let shares = [
            negate(f[0]),
            negate(f[1]),
            negate(f[2]),
            _mm512_mul_pd(mi, t.v_dot_grad),
            zero,
            zero,
            zero,
            zero,
        ];
        unsafe { add_shares(sums, near, blk, &shares) };
    }
    own_sums(&own)
}

/// What a solid's row of fluid–solid lanes ([`solid_fluid`]) reads besides the packed lines.
#[derive(Clone, Copy)]
pub(super) struct SolidRow {
    /// The solid's own factors (its line of `hot`, or those at the density its row
    /// extrapolates, see `rates_solid_pass`).
    pub own: Hot,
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

/// The fluid–solid sums of the boundary row of solid `s` over the `padded` lanes of `near`
/// (its fluid neighbours within the support, from [`NearLanes::gather`] about s): the scalar
/// loop's fluid–solid terms of [`super::accumulate_rows`] seen from the solid, each fluid
/// particle f in a lane. Adds each pair's share to f through `sums` (force, density rate,
/// viscous moment) and returns the solid's own.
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
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn solid_fluid(
    c: &FluidConstants,
    row: &SolidRow,
    hot: &[Hot],
    s: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> SolidSums {
    let n = hot.len();
    assert!(s < n && padded <= near.j.len() && padded.is_multiple_of(LANES) && sums.n == n);
    let hs = &row.own;
    let splat = _mm512_set1_pd;
    let vs = [splat(hs.velocity.x), splat(hs.velocity.y), splat(hs.velocity.z)];
    let (ms, prs, vols) = (splat(hs.mass), splat(hs.p_over_rho2), splat(hs.volume));
    let neg_ms = splat(-hs.mass);
    let (one, third, two_thirds) = (splat(1.0), splat(1.0 / 3.0), splat(2.0 / 3.0));
    let two_mu = splat(c.two_mu);
    let zero = _mm512_setzero_pd();
    let (w, rad) = match row.spin {
        Some((w, r)) => ([splat(w.x), splat(w.y), splat(w.z)], splat(r)),
        None => ([zero; 3], zero),
    };
    // Force, density rate, torque and stiffness of the solid, per lane.
    let mut own = [zero; 8];
    for blk in (0..padded).step_by(LANES) {
        // Lanes of real pairs (the others are padding: the solid itself at zero distance).
        let real: __mmask8 = if near.count >= blk + LANES {
            0xFF
        } else {
            (1u8 << (near.count - blk)) - 1
        };
        // SAFETY (these calls): the CPU has AVX-512F, as this function requires; the
        // neighbours were checked against n by `neighbour_lines`.
        let [vx, vy, vz, mf, prf, volf, _, momf] = unsafe { neighbour_lines(hot, near, blk) };
        // t: d = x_s − x_f, ∇ = d dW/dr / r and v_sf = v_s − v_f, all of the scalar loop's
        // reversed; v_sf · ∇ the scalar loop's.
        let t = unsafe { block_terms(c, near, blk, vs, [vx, vy, vz]) };
        let (dx, dy, dz, r) = (t.dx, t.dy, t.dz, t.r);
        let inv_reg = t.inv_reg;
        let mt = _mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(negate(t.r_dw), t.r2), inv_reg), third);
        // The fluid's own normalisation 1/M_f (M = 1 without it).
        let scale_mu_f = _mm512_mul_pd(_mm512_div_pd(one, momf), _mm512_mul_pd(two_mu, volf));
        let p = _mm512_mul_pd(_mm512_mul_pd(neg_ms, mf), _mm512_add_pd(prf, prs));
        let cv = _mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(scale_mu_f, vols), t.r_dw), inv_reg);
        // g = −f_fs: ∇_s p + (v_sf − ω_s × (x_s − x_f)) c, not fused (the torque below is a
        // difference of nearly parallel products).
        let mut u = t.vij;
        if row.spin.is_some() {
            u[0] = _mm512_sub_pd(
                u[0],
                _mm512_sub_pd(_mm512_mul_pd(w[1], dz), _mm512_mul_pd(dy, w[2])),
            );
            u[1] = _mm512_sub_pd(
                u[1],
                _mm512_sub_pd(_mm512_mul_pd(w[2], dx), _mm512_mul_pd(dz, w[0])),
            );
            u[2] = _mm512_sub_pd(
                u[2],
                _mm512_sub_pd(_mm512_mul_pd(w[0], dy), _mm512_mul_pd(dx, w[1])),
            );
        }
        let mut g: [__m512d; 3] =
            std::array::from_fn(|a| _mm512_add_pd(_mm512_mul_pd(t.grad[a], p), _mm512_mul_pd(u[a], cv)));
        if row.spin.is_some() {
            // The torque of the pair force on the surface, (x_f − x_s) R/r × (−f_fs)
            // = −((d R/r) × g), and the isotropic part of −∂T/∂ω, (2/3)|c| R r.
            let ratio = _mm512_div_pd(rad, r);
            let (ax, ay, az) = (
                _mm512_mul_pd(dx, ratio),
                _mm512_mul_pd(dy, ratio),
                _mm512_mul_pd(dz, ratio),
            );
            let torque = [
                _mm512_sub_pd(_mm512_mul_pd(ay, g[2]), _mm512_mul_pd(g[1], az)),
                _mm512_sub_pd(_mm512_mul_pd(az, g[0]), _mm512_mul_pd(g[2], ax)),
                _mm512_sub_pd(_mm512_mul_pd(ax, g[1]), _mm512_mul_pd(g[0], ay)),
            ];
            for a in 0..3 {
                own[4 + a] = _mm512_mask_sub_pd(own[4 + a], real, own[4 + a], torque[a]);
            }
            let stiffness = _mm512_mul_pd(
                _mm512_mul_pd(_mm512_mul_pd(_mm512_abs_pd(cv), rad), r),
                two_thirds,
            );
            own[7] = _mm512_mask_add_pd(own[7], real, own[7], stiffness);
        }
        if let Some(rep) = row.repulsion {
            // Central, added after the torque: k (r0 − r)/r (x_f − x_s) for 0 < r < r0,
            // minus in g.
            let on = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(t.r2, splat(rep.range * rep.range))
                & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(t.r2, zero);
            let k = _mm512_maskz_mov_pd(
                on,
                _mm512_div_pd(
                    _mm512_mul_pd(splat(rep.stiffness), _mm512_sub_pd(splat(rep.range), r)),
                    r,
                ),
            );
            for (a, d) in [dx, dy, dz].into_iter().enumerate() {
                g[a] = _mm512_add_pd(g[a], _mm512_maskz_mov_pd(on, _mm512_mul_pd(d, k)));
            }
        }
        for a in 0..3 {
            own[a] = _mm512_add_pd(own[a], g[a]);
        }
        own[3] = _mm512_add_pd(own[3], _mm512_mul_pd(mf, t.v_dot_grad));
        // The fluid's shares: f_fs = −g, m_s v·∇W, (m_s/ρ_s) of its viscous moment.
        let shares = [
            negate(g[0]),
            negate(g[1]),
            negate(g[2]),
            _mm512_mul_pd(ms, t.v_dot_grad),
            _mm512_mul_pd(vols, mt),
            zero,
            zero,
            zero,
        ];
        unsafe { add_shares(sums, near, blk, &shares) };
    }
    let sum = |k: usize| _mm512_reduce_add_pd(own[k]);
    SolidSums {
        force: DVec3::new(sum(0), sum(1), sum(2)),
        density_rate: sum(3),
        torque: DVec3::new(sum(4), sum(5), sum(6)),
        stiffness: sum(7),
    }
}

const _: () = assert!(std::mem::size_of::<Hot>() == 64 && std::mem::align_of::<Hot>() == 64);
const _: () = assert!(std::mem::size_of::<Acc>() == 64 && std::mem::align_of::<Acc>() == 64);
