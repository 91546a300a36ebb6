//! Where the pair loops add their sums: one cache line per particle ([`Acc`]), written
//! through raw pointers ([`Sums`]) so that chunks of rows can add from several threads.

use floc_core::DVec3;

/// What the pair loops add into a particle, in one cache line of its own: two threads then
/// never write one line (the solids' torques in arrays of their own, whose lines
/// neighbouring solids share, made two threads slower than one).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub(super) struct Acc {
    /// Force, N.
    pub(super) force: DVec3,
    /// Density rate, kg/(m³·s).
    pub(super) density_rate: f64,
    /// A fluid particle's viscous moment M; a solid's spin stiffness d|T|/d|ω| (N·m·s),
    /// since a solid has no M of its own.
    pub(super) moment: f64,
    /// Torque of the fluid on a solid, N·m.
    pub(super) torque: DVec3,
}

/// Where the pair loops add their sums: the output arrays, written through raw pointers so
/// that chunks of rows can add into them from several threads at once.
///
/// Safety rests on how the rows are chunked ([`crate::SphPairs::chunk_start`]): the chunks
/// running at the same time lie more than twice the pair list's reach apart along z, and a
/// pair joins particles closer than the reach, so no particle is written by two of them. The
/// two halves of a split cell (see [`floc_neighbour::parallel::SPLIT_MIN`]) write accumulators
/// of their own. Every index is bounds-checked.
pub(super) struct Sums {
    pub(super) n: usize,
    pub(super) acc: *mut Acc,
}

// The pointers are only written through at indices no other thread writes (see `Sums`).
unsafe impl Sync for Sums {}

impl Sums {
    #[inline(always)]
    pub(super) fn add(&self, i: usize, f: DVec3, density_rate: f64, moment: f64) {
        assert!(i < self.n);
        // SAFETY: in bounds, and no other thread writes particle i (see `Sums`).
        let a = unsafe { &mut *self.acc.add(i) };
        a.force += f;
        a.density_rate += density_rate;
        a.moment += moment;
    }

    #[inline(always)]
    pub(super) fn add_spin(&self, i: usize, torque: DVec3, stiffness: f64) {
        assert!(i < self.n);
        // SAFETY: as in `add`.
        let a = unsafe { &mut *self.acc.add(i) };
        a.torque += torque;
        a.moment += stiffness;
    }
}
