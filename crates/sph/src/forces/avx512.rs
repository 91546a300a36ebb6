//! The pair terms of [`super::accumulate_rows`] and the boundary extrapolations' Shepard sums
//! ([`shepard_density`], [`shepard_velocity`]) eight neighbours at a time, in AVX-512
//! registers (x86-64 with AVX-512F, found at run time; other CPUs take the scalar loop). The
//! Shepard sums in lanes took the coupled reference cell's SPH evaluation from 378 to 345 µs.
//!
//! The terms are those of the scalar loop, with fused multiply-adds where a product is added
//! (one rounding fewer) and the fluid pairs' common factor q = −r dW/dr / (r² + ε h²) taken
//! once: each pair's share agrees with the scalar loop's to an ulp or two, and the sums onto
//! the row's particle i are kept per lane and added at the end of the row, so the totals
//! differ from the scalar loop's in the last bits. A rotating solid's force keeps the scalar
//! loop's roundings (its torque is a difference of nearly parallel products). The fused
//! form, the sign flips as logic operations and the diffusion terms left out when off took
//! the fluid-only reference cell's SPH evaluation from 245 to 233 µs. Per block of eight
//! neighbours:
//!
//! ```text
//! load    their separations (NearLanes, found by NearLanes::gather from loaded positions),
//!         their packed lines (super::Hot: v, m, p/ρ², m/ρ, ρ, M), transposed to one register
//!         per quantity (24 shuffles; gathers are slower on the machines measured)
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
    count: usize,
    j: Vec<u32>,
    dx: Vec<f64>,
    dy: Vec<f64>,
    dz: Vec<f64>,
    r2: Vec<f64>,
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
/// transpose (7 shuffles). Three gathers measured 4 ns each here, 12 ns a block, and took as
/// long as the loads with this transpose; on the CPUs whose gathers the 2023 microcode
/// slowed (Gather Data Sampling), they take longer.
///
/// Padded positions take an aligned load and a broadcast into the upper half (a load and a
/// blend, no shuffle); packed ones two masked loads, whose masks cost a move each.
/// Measured on the fluid-only reference cell's SPH evaluation: 250 → 244 µs.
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

/// What the fluid–boundary lanes read besides the packed lines.
#[derive(Clone, Copy)]
pub(super) struct BoundaryInput<'a> {
    /// Walls: the velocity of every particle in the viscous term (the walls' possibly
    /// extrapolated no-slip velocity). `None` for solids.
    pub viscous_velocity: Option<&'a [DVec3]>,
    /// Solids with rotation: the radius and angular velocity of every particle.
    pub spin: Option<(&'a [f64], &'a [DVec3])>,
    /// The fluid–solid repulsion, if on (solids only).
    pub repulsion: Option<SolidRepulsion>,
    /// The fluid particle's own Morris normalisation 1/M_i (1 without it).
    pub scale_i: f64,
}

/// Gathers one component of a slice of vectors at the eight particles `at` (3 j).
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn gather_component(v: &[DVec3], at: __m256i, component: usize) -> __m512d {
    // SAFETY: the caller checked every index against v.len().
    unsafe { _mm512_i32gather_pd::<8>(at, (v.as_ptr() as *const f64).add(component)) }
}

/// The fluid–wall or fluid–solid sums of the row of particle `i` over the `padded` lanes of
/// `near` (the scalar loop's boundary terms of [`super::accumulate_rows`], pair by pair in the
/// same order of operations): adds each pair's share to the boundary particle through `sums`
/// (force, density rate, and for a rotating solid its torque and spin stiffness) and returns
/// particle i's own (force N, density rate kg/(m³·s), viscous moment).
///
/// # Safety
/// As [`fluid_fluid`]; the slices of `b` must have `hot.len()` entries.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn fluid_boundary(
    c: &FluidConstants,
    b: &BoundaryInput,
    hot: &[Hot],
    i: usize,
    near: &NearLanes,
    padded: usize,
    sums: &Sums,
) -> (DVec3, f64, f64) {
    let n = hot.len();
    assert!(i < n && padded <= near.j.len() && padded.is_multiple_of(LANES) && sums.n == n);
    assert!(b.viscous_velocity.is_none_or(|v| v.len() == n));
    assert!(b.spin.is_none_or(|(r, w)| r.len() == n && w.len() == n));
    let splat = _mm512_set1_pd;
    let hi = &hot[i];
    let vi = [splat(hi.velocity.x), splat(hi.velocity.y), splat(hi.velocity.z)];
    let (mi, pri) = (splat(hi.mass), splat(hi.p_over_rho2));
    let neg_mi = splat(-hi.mass);
    let scale_mu_i = splat(b.scale_i * (c.two_mu * hi.volume));
    let (third, two_thirds) = (splat(1.0 / 3.0), splat(2.0 / 3.0));
    let zero = _mm512_setzero_pd();
    let mut own = [zero; 5];
    for blk in (0..padded).step_by(LANES) {
        // Lanes of real pairs (the others are padding).
        let real: __mmask8 = if near.count >= blk + LANES {
            0xFF
        } else {
            (1u8 << (near.count - blk)) - 1
        };
        // SAFETY (these calls): the CPU has AVX-512F, as this function requires; the
        // neighbours were checked against n by `neighbour_lines`.
        let [vx, vy, vz, m, pr, vol, _, _] = unsafe { neighbour_lines(hot, near, blk) };
        let t = unsafe { block_terms(c, near, blk, vi, [vx, vy, vz]) };
        let idx = unsafe { _mm256_loadu_si256(near.j.as_ptr().add(blk) as *const __m256i) };
        let wide = _mm512_castsi256_si512(idx);
        let at = _mm512_castsi512_si256(_mm512_add_epi32(wide, _mm512_slli_epi32::<1>(wide)));
        let (dx, dy, dz, r) = (t.dx, t.dy, t.dz, t.r);
        own[3] = _mm512_add_pd(own[3], _mm512_mul_pd(m, t.v_dot_grad));
        let mt = _mm512_mul_pd(
            _mm512_mul_pd(_mm512_mul_pd(negate(t.r_dw), t.r2), t.inv_reg),
            third,
        );
        own[4] = _mm512_add_pd(own[4], _mm512_mul_pd(vol, mt));
        let pij = _mm512_add_pd(pri, pr);
        let p = _mm512_mul_pd(_mm512_mul_pd(neg_mi, m), pij);
        let mut f = [
            _mm512_mul_pd(t.grad[0], p),
            _mm512_mul_pd(t.grad[1], p),
            _mm512_mul_pd(t.grad[2], p),
        ];
        let cv = _mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(scale_mu_i, vol), t.r_dw), t.inv_reg);
        let (mut torque, mut stiffness) = ([zero; 3], zero);
        // The velocity the viscous term sees, relative to the fluid particle.
        let mut u = t.vij;
        if let Some(vv) = b.viscous_velocity {
            // Walls: their own viscous velocity.
            for (a, u) in u.iter_mut().enumerate() {
                // SAFETY: every index is below n = vv.len() (asserted).
                *u = _mm512_sub_pd(vi[a], unsafe { gather_component(vv, at, a) });
            }
        } else if let Some((radius, omega)) = b.spin {
            // SAFETY: every index is below n = omega.len() = radius.len() (asserted).
            let (ox, oy, oz, rad) = unsafe {
                (
                    gather_component(omega, at, 0),
                    gather_component(omega, at, 1),
                    gather_component(omega, at, 2),
                    _mm512_i32gather_pd::<8>(idx, radius.as_ptr()),
                )
            };
            // Minus ω × d (glam's cross): the solid's rigid-body velocity at the fluid particle.
            u[0] = _mm512_sub_pd(u[0], _mm512_sub_pd(_mm512_mul_pd(oy, dz), _mm512_mul_pd(dy, oz)));
            u[1] = _mm512_sub_pd(u[1], _mm512_sub_pd(_mm512_mul_pd(oz, dx), _mm512_mul_pd(dz, ox)));
            u[2] = _mm512_sub_pd(u[2], _mm512_sub_pd(_mm512_mul_pd(ox, dy), _mm512_mul_pd(dx, oy)));
            // Not fused: the torque below is a difference of nearly parallel products, and
            // the scalar loop's rounding of f keeps it to the scalar loop's last bits.
            for a in 0..3 {
                f[a] = _mm512_add_pd(f[a], _mm512_mul_pd(u[a], cv));
            }
            // The torque of the pair force on the surface, (d R/r) × (−f), and the isotropic
            // part of −∂T/∂ω, (2/3)|c| R r; nothing for the padding lanes.
            let ratio = _mm512_div_pd(rad, r);
            let (ax, ay, az) = (
                _mm512_mul_pd(dx, ratio),
                _mm512_mul_pd(dy, ratio),
                _mm512_mul_pd(dz, ratio),
            );
            let (bx, by, bz) = (negate(f[0]), negate(f[1]), negate(f[2]));
            torque = [
                _mm512_maskz_mov_pd(real, _mm512_sub_pd(_mm512_mul_pd(ay, bz), _mm512_mul_pd(by, az))),
                _mm512_maskz_mov_pd(real, _mm512_sub_pd(_mm512_mul_pd(az, bx), _mm512_mul_pd(bz, ax))),
                _mm512_maskz_mov_pd(real, _mm512_sub_pd(_mm512_mul_pd(ax, by), _mm512_mul_pd(bx, ay))),
            ];
            stiffness = _mm512_maskz_mov_pd(
                real,
                _mm512_mul_pd(
                    _mm512_mul_pd(_mm512_mul_pd(_mm512_abs_pd(cv), rad), r),
                    two_thirds,
                ),
            );
        }
        if b.spin.is_none() {
            for a in 0..3 {
                f[a] = _mm512_fmadd_pd(u[a], cv, f[a]);
            }
        }
        if let (None, Some(rep)) = (b.viscous_velocity, b.repulsion) {
            // Central, added after the torque: k (r0 − r)/r d for 0 < r < r0.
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
                f[a] = _mm512_add_pd(f[a], _mm512_maskz_mov_pd(on, _mm512_mul_pd(d, k)));
            }
        }
        for a in 0..3 {
            own[a] = _mm512_add_pd(own[a], f[a]);
        }
        let density_rate_j = _mm512_mul_pd(mi, t.v_dot_grad);
        // The moment slot carries a solid's spin stiffness.
        let shares = [
            negate(f[0]),
            negate(f[1]),
            negate(f[2]),
            density_rate_j,
            stiffness,
            torque[0],
            torque[1],
            torque[2],
        ];
        unsafe { add_shares(sums, near, blk, &shares) };
    }
    own_sums(&own)
}

const _: () = assert!(std::mem::size_of::<Hot>() == 64 && std::mem::align_of::<Hot>() == 64);
const _: () = assert!(std::mem::size_of::<Acc>() == 64 && std::mem::align_of::<Acc>() == 64);
