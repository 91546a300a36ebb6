//! A unit the pair rows run in ([`Isa`]): its lane type and how it moves data — finding the
//! neighbours of a row within the support ([`NearLanes`]), loading their packed lines, adding
//! their shares back. The scalar loop is the unit of width one (`scalar.rs`), AVX2 and
//! AVX-512 the units of four and eight doubles (`avx2.rs`, `avx512.rs`, found at run time);
//! the rows themselves (`rows.rs`) are written once over any of them.

use floc_core::{DVec3, SimBox};

use super::per_particle::{Hot, PaddedPosition};
use super::sums::Sums;
use crate::kernel::{derivative_over_r_of, Kernel};
use crate::lanes::Lane;
use crate::terms::EPSILON;

/// The neighbours of one row within the support, as a structure of arrays (in a wide unit
/// padded to whole blocks with the row's own particle at zero separation).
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

/// The positions a gather reads: packed (x, y, z) or padded to 32 bytes (whose layout only
/// the vector gathers read).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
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

/// A unit's lanes and its data movement, for the rows of `rows.rs`.
///
/// # Safety
/// A type implementing it is used only on a CPU with its unit (found at run time), inside
/// functions compiled for that unit, into which every method but [`find_near`](Isa::find_near)
/// is inlined.
pub(super) unsafe trait Isa {
    /// The lanes.
    type V: Lane;
    /// Lanes per block.
    const LANES: usize;
    /// Whether the fluid–solid pairs run in rows of their own, from the solid's side (a solid
    /// has some fifty fluid neighbours, a fluid particle a few solids: the wide units' lanes are
    /// fuller there), in a second pass; else in the fluid rows, in the order the scalar loop
    /// has always summed them.
    const SOLID_ROWS: bool;
    /// `x` in every lane.
    #[inline(always)]
    fn splat(x: f64) -> Self::V {
        Self::V::splat(x)
    }
    /// ε h² (m²) for the support `h`, rounded as this unit's loops always have: (ε h) h.
    fn eps_h2(h: f64) -> f64 {
        EPSILON * h * h
    }
    /// dW/dr / r (1/m⁵) of `kernel` at `r`, from its polynomial form `form` (see
    /// [`Kernel::derivative_over_r_polynomial`]), 0 beyond the support `h`.
    #[inline(always)]
    fn derivative_over_r<K: Kernel>(_kernel: &K, form: (f64, f64, u32), h: f64, r: Self::V) -> Self::V {
        derivative_over_r_of(form, h, r)
    }
    /// Fills `near` with the neighbours `js` of particle `i` closer than √`h2` (minimum image
    /// in `b`, positions wrapped), in list order, and returns their count padded to whole
    /// blocks.
    ///
    /// # Safety
    /// The CPU must have this unit.
    unsafe fn find_near<P: Positions + ?Sized>(
        near: &mut NearLanes,
        b: &SimBox,
        h2: f64,
        x: &P,
        i: usize,
        js: &[u32],
    ) -> usize;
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
    /// Adds solid neighbours' torques (N·m) and spin stiffnesses (N·m·s) to their lines of
    /// `sums`: the fluid rows of a unit without [`SOLID_ROWS`](Self::SOLID_ROWS) do; the
    /// others add a solid's once, at the end of its row.
    ///
    /// # Safety
    /// As [`add_shares`](Self::add_shares).
    unsafe fn add_spin_shares(_sums: &Sums, _js: &Self::Block, _torque: [Self::V; 3], _stiffness: Self::V) {
        unreachable!("the solids' rows add their spin sums")
    }
    /// The lanes of the block at `b` that hold neighbours (not padding).
    fn real_lanes(near: &NearLanes, b: usize) -> <Self::V as Lane>::Mask;
}
